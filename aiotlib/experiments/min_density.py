"""Paper Fig. "min_density": the minimum device density reaching each mean-effective-coverage target.

FoV 180 deg; rows t_ev in {1 s, 100 ms, 10 ms}, columns f_max in {1e-3, 1e-2, 1e-1}. One *part*
of the sweep is one (t_ev, f_max, density) scenario: every method's Monte Carlo runs and the
bounds (the paper's and the project's decay-aware one), exactly as a part of ``coverage_vs_density``
(the shared :func:`aiotlib.experiments.monte_carlo.scenario_rows`). Rows of the tidy table::

    figure, fov_deg, t_ev_s, f_max, density, n_devices, method, run,
    mean_effective_coverage, runtime_s, resolution_m

The t_ev = 1 s row is the same scenario as ``coverage_vs_density``'s FoV 180 column; it is
computed again here (its own store and random streams, keyed by this figure's name), so its
numbers agree with that figure's only within Monte Carlo noise.

The minimum densities are then read off the Monte Carlo mean coverage curves by
:func:`min_density` (the rule is documented there and in ``conf/figure/min_density.yaml``); the
targets and the interpolation are not part of the results key, so changing them recomputes nothing.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf

from aiotlib.config import figure_scenario, profile_from, profile_method, resolved_dict
from aiotlib.errors import ConfigError
from aiotlib.experiments.common import experiment_api, figure_config, standard_section  # noqa: F401  (notebook API)
from aiotlib.experiments.monte_carlo import BOUND_METHODS, scenario_rows  # noqa: F401  (BOUND_METHODS: notebook API)

FIGURE = "min_density"
INTERPOLATIONS = ("linear", "none")
#: configuration keys that only post-process the sweep (not in the results key)
DERIVED_KEYS = ("targets", "interpolation")
#: bound rows of the shared scenario table (:mod:`aiotlib.experiments.monte_carlo`), drawn as curves too


# ----------------------------------------------------------------------------------------------
# The rule
# ----------------------------------------------------------------------------------------------


def min_density(densities: Sequence[float], coverage: Sequence[float], target: float,
                interpolation: str = "linear") -> float:
    """The smallest density at which the mean coverage curve reaches ``target``; NaN if never.

    ``densities`` (any order, no repeats) and ``coverage`` (the Monte Carlo mean at each) define
    the curve. Let ``rho_k`` be the smallest sweep density with ``c(rho_k) >= target`` (the
    *first* crossing: a curve that is not monotone, e.g. one that dips again at higher density,
    counts as reaching the target where it first does). Then

    * ``interpolation="none"``: ``rho_k``;
    * ``interpolation="linear"``: where the segment from ``(rho_{k-1}, c_{k-1})`` to
      ``(rho_k, c_k)`` meets the target (``c_{k-1} < target <= c_k`` by construction); at
      ``k = 0`` (reached at the smallest density) ``rho_0``, never an extrapolation below it.

    A target the curve never reaches gives NaN ("not reached within the sweep"). If one curve
    lies pointwise at or above another on the sweep, its minimum density is <= the other's for
    every target under either rule (the bound's property, tested).
    """
    if interpolation not in INTERPOLATIONS:
        raise ConfigError(f"interpolation={interpolation!r} must be one of {list(INTERPOLATIONS)}")
    rho = np.asarray(densities, dtype=float)
    cov = np.asarray(coverage, dtype=float)
    if rho.ndim != 1 or rho.shape != cov.shape or rho.size == 0:
        raise ValueError(f"densities {rho.shape} and coverage {cov.shape} must be 1-D of the same length >= 1")
    if not (np.all(np.isfinite(rho)) and np.all(np.isfinite(cov))):
        raise ValueError("densities and coverage must be finite")
    order = np.argsort(rho, kind="stable")
    rho, cov = rho[order], cov[order]
    if np.any(np.diff(rho) <= 0):
        raise ValueError(f"densities must not repeat: {rho.tolist()}")
    hit = np.flatnonzero(cov >= target)
    if hit.size == 0:
        return math.nan
    k = int(hit[0])
    if interpolation == "none" or k == 0:
        return float(rho[k])
    r0, r1, c0, c1 = rho[k - 1], rho[k], cov[k - 1], cov[k]
    return float(min(r1, r0 + (target - c0) * (r1 - r0) / (c1 - c0)))


# ----------------------------------------------------------------------------------------------
# The figure protocol (aiotlib.experiments.common)
# ----------------------------------------------------------------------------------------------


def densities(cfg: DictConfig) -> list[float]:
    """This figure's density sweep: ``densities_for_profile[<profile>]``, else ``profile.densities``."""
    fig = cfg.figure_configs[FIGURE]
    per_profile = fig.get("densities_for_profile") or {}
    chosen = per_profile.get(str(cfg.profile.name))
    return [float(d) for d in (cfg.profile.densities if chosen is None else chosen)]


def _profile_node(cfg: DictConfig) -> DictConfig:
    return OmegaConf.merge(cfg.profile, {"densities": densities(cfg)})


def section(cfg: DictConfig) -> dict[str, Any]:
    """The part of the resolved config this figure's numbers depend on (targets excluded)."""
    figure = {k: v for k, v in resolved_dict(cfg.figure_configs[FIGURE]).items() if k not in DERIVED_KEYS}
    return standard_section(cfg, FIGURE, profile=_profile_node(cfg), figure_node=figure)


def validate(cfg: DictConfig) -> None:
    """Fail early, naming the parameter, before any work starts."""
    fig = cfg.figure_configs[FIGURE]
    where = f"figure_configs.{FIGURE}"
    targets = list(fig.targets)
    if not targets:
        raise ConfigError(f"{where}.targets must list at least one coverage target")
    for t in targets:
        if not (isinstance(t, (int, float)) and math.isfinite(t) and 0 < t <= 1):
            raise ConfigError(f"{where}.targets has {t}; every target must be in the range (0, 1]")
    if len(set(targets)) != len(targets):
        raise ConfigError(f"{where}.targets={targets} repeats a target")
    if fig.interpolation not in INTERPOLATIONS:
        raise ConfigError(f"{where}.interpolation={fig.interpolation!r} must be one of {list(INTERPOLATIONS)}")
    if not list(fig.t_ev_s) or not list(fig.f_max):
        raise ConfigError(f"{where}.t_ev_s and {where}.f_max must each list at least one value")
    base = figure_scenario(cfg.scenario, {"fov_deg": fig.fov_deg}, where)
    try:
        profile_from(_profile_node(cfg), base.region_m)
    except ConfigError as exc:
        if str(cfg.profile.name) in (fig.get("densities_for_profile") or {}):
            raise ConfigError(str(exc).replace("profile.densities",
                                               f"{where}.densities_for_profile.{cfg.profile.name}", 1)) from None
        raise
    for m in fig.methods:
        profile_method(cfg.methods, cfg.profile, m, base.region_m)
    for t_ev in fig.t_ev_s:
        for f_max in fig.f_max:
            figure_scenario(cfg.scenario, {"fov_deg": fig.fov_deg, "t_ev_s": t_ev, "f_max": f_max}, where)


def part_params(cfg: DictConfig) -> dict[str, tuple[float, float, float]]:
    """One part per (t_ev, f_max, density): ``{"tev0.1_fmax0.01_rho0.3": (0.1, 0.01, 0.3), ...}``."""
    fig = cfg.figure_configs[FIGURE]
    return {
        f"tev{t_ev:g}_fmax{f_max:g}_rho{rho:g}": (float(t_ev), float(f_max), float(rho))
        for t_ev in fig.t_ev_s
        for f_max in fig.f_max
        for rho in densities(cfg)
    }


def compute_part(cfg: DictConfig, t_ev: float, f_max: float, density: float) -> pd.DataFrame:
    """All Monte Carlo runs of every method, and the bound, at one (t_ev, f_max, density)."""
    fig = cfg.figure_configs[FIGURE]
    fov = float(fig.fov_deg)
    scenario = figure_scenario(cfg.scenario, {"fov_deg": fov, "t_ev_s": t_ev, "f_max": f_max, "density": density},
                               f"figure_configs.{FIGURE}")
    profile = profile_from(_profile_node(cfg), scenario.region_m)
    common = {
        "figure": FIGURE,
        "fov_deg": fov,
        "t_ev_s": t_ev,
        "f_max": f_max,
        "density": density,
        "n_devices": scenario.devices,
        "resolution_m": profile.resolution_m,
    }
    keys = (FIGURE, fov, t_ev, f_max, density)
    return pd.DataFrame(scenario_rows(cfg, scenario, profile, fig.methods, keys, common))


# ----------------------------------------------------------------------------------------------
# Derived tables
# ----------------------------------------------------------------------------------------------


def summarise(df: pd.DataFrame) -> pd.DataFrame:
    """Monte Carlo mean, standard deviation and count per (t_ev, f_max, density, method)."""
    keys = ["t_ev_s", "f_max", "density", "n_devices", "method"]
    out = df.groupby(keys, as_index=False)["mean_effective_coverage"].agg(["mean", "std", "count"])
    out["std"] = out["std"].fillna(0.0)
    return out


def min_density_table(df: pd.DataFrame, targets: Sequence[float], interpolation: str = "linear") -> pd.DataFrame:
    """One row per (t_ev, f_max, method, target) from the tidy results.

    Columns: ``t_ev_s, f_max, method, target, min_density`` (NaN: not reached), ``reached``,
    ``at_sweep_min`` (reached already at the smallest density of the sweep, so ``min_density``
    is only an upper estimate), ``sweep_min``, ``sweep_max``.
    """
    summary = summarise(df)
    rows = []
    for (t_ev, f_max, method), g in summary.groupby(["t_ev_s", "f_max", "method"], sort=True):
        g = g.sort_values("density")
        lo, hi = float(g.density.iloc[0]), float(g.density.iloc[-1])
        for t in targets:
            rho = min_density(g.density.to_numpy(), g["mean"].to_numpy(), float(t), interpolation)
            rows.append({"t_ev_s": float(t_ev), "f_max": float(f_max), "method": method, "target": float(t),
                         "min_density": rho, "reached": not math.isnan(rho),
                         "at_sweep_min": (not math.isnan(rho)) and rho <= lo, "sweep_min": lo, "sweep_max": hi})
    return pd.DataFrame(rows)


def derived(df: pd.DataFrame, cfg: DictConfig) -> pd.DataFrame:
    """:func:`min_density_table` with the figure config's targets and interpolation."""
    fig = cfg.figure_configs[FIGURE]
    return min_density_table(df, [float(t) for t in fig.targets], str(fig.interpolation))


def provenance_extra(cfg: DictConfig) -> dict[str, Any]:
    """What the saved figure adds to the results key: targets, interpolation, the density sweep."""
    fig_cfg = cfg.figure_configs[FIGURE]
    return {"targets": [float(t) for t in fig_cfg.targets], "interpolation": str(fig_cfg.interpolation),
            "densities": densities(cfg)}


results_store, load_or_compute, save, plot = experiment_api(__name__)
