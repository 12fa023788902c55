"""Paper Fig. "temp2": instantaneous coverage ``Cov(t)`` (eqs. 8-9) over a 200 ms stretch.

``Cov(t)`` is the spatial mean of ``s(x, y, t) = 1 - prod_j (1 - delta_j(t) p_j)``, the chance that
an event in TTI ``t`` is sensed by a device active in that TTI (expectation over detection, the
sensing states ``delta_j(t)`` as simulated). Each method's deployment is the one of Fig. "temp1" at
this f_max (same training keys as :mod:`~aiotlib.experiments.layouts_time_maps`), operated
through eq. (4) from empty batteries by :func:`~aiotlib.experiments.optimize.optimize_and_evaluate`
(``profile.mc_runs`` runs, phases and harvests redrawn); the TTIs ``[start_s, start_s +
duration_s)`` of that very operation (:func:`~aiotlib.model.operation.simulate_trace` with the same
generator, checked against the evaluated window counts) give the trace.

One *part* is one method. Rows of the tidy table::

    figure, fov_deg, f_max, n_devices, method, run, tti, t_s, coverage, active_devices,
    mean_effective_coverage, resolution_m

one row per (method, run, TTI of the stretch); ``coverage`` is ``Cov(t)``, ``active_devices`` the
number of devices sensing in that TTI, and ``mean_effective_coverage`` the run's evaluation over
the whole horizon (repeated on the run's rows).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd
from omegaconf import DictConfig

from aiotlib.config import evaluation_grid, figure_scenario, profile_from, profile_method, scenario_from
from aiotlib.errors import ConfigError
from aiotlib.experiments import layouts_time_maps
from aiotlib.experiments.common import experiment_api, figure_config, standard_section  # noqa: F401  (notebook API)
from aiotlib.experiments.optimize import optimize_and_evaluate
from aiotlib.model.coverage import footprints, instantaneous_coverage
from aiotlib.model.energy import window_counts
from aiotlib.model.operation import simulate_trace
from aiotlib.rng import derive_rng

FIGURE = "instantaneous_trace"


def section(cfg: DictConfig) -> dict[str, Any]:
    """The part of the resolved config this figure's numbers depend on."""
    return standard_section(cfg, FIGURE)


def scenario_for(cfg: DictConfig):
    fig = cfg.figure_configs[FIGURE]
    return figure_scenario(cfg.scenario, {
        "fov_deg": float(fig.fov_deg), "f_max": float(fig.f_max), "n_devices": int(fig.n_devices), "density": None,
    }, f"figure_configs.{FIGURE}")


def stretch_tti(cfg: DictConfig) -> tuple[int, int]:
    """``[t0, t1)``, the TTIs of the stretch; errors name the parameter."""
    fig = cfg.figure_configs[FIGURE]
    scenario = scenario_for(cfg)
    tti = scenario.tti_s
    start, duration = float(fig.start_s), float(fig.duration_s)
    where = f"figure_configs.{FIGURE}"
    if not (math.isfinite(start) and start >= 0):
        raise ConfigError(f"{where}.start_s={start!r} must be >= 0")
    if not (math.isfinite(duration) and duration > 0):
        raise ConfigError(f"{where}.duration_s={duration!r} must be > 0")
    t0, t1 = round(start / tti), round((start + duration) / tti)
    for name, value, t in (("start_s", start, t0), ("duration_s", start + duration, t1)):
        if abs(t * tti - value) > 1e-9 * max(1.0, value):
            raise ConfigError(f"{where}.{name}={getattr(fig, name)!r} is not a whole number of TTIs ({tti} s)")
    horizon = round(scenario.horizon_s / tti)
    if t1 > horizon:
        raise ConfigError(f"{where}: start_s + duration_s = {start + duration:g} s is beyond "
                          f"scenario.horizon_s={scenario.horizon_s:g}")
    return t0, t1


def validate(cfg: DictConfig) -> None:
    """Fail early, naming the parameter, before any work starts."""
    fig = cfg.figure_configs[FIGURE]
    base = scenario_from(cfg.scenario)
    profile = profile_from(cfg.profile, base.region_m)
    for m in fig.methods:
        profile_method(cfg.methods, cfg.profile, m, base.region_m)
    scenario_for(cfg)
    stretch_tti(cfg)
    if not 0 <= int(fig.plot_run) < profile.mc_runs:
        raise ConfigError(f"figure_configs.{FIGURE}.plot_run={fig.plot_run} must be in [0, profile.mc_runs={profile.mc_runs})")


def part_params(cfg: DictConfig) -> dict[str, tuple[str]]:
    """One part per method: ``{"lp_rl": ("lp_rl",), ...}``."""
    return {str(m): (str(m),) for m in cfg.figure_configs[FIGURE].methods}


def compute_part(cfg: DictConfig, name: str) -> pd.DataFrame:
    """``Cov(t)`` over the stretch for every Monte Carlo run of one method."""
    fig = cfg.figure_configs[FIGURE]
    scenario = scenario_for(cfg)
    f_max = float(fig.f_max)
    profile = profile_from(cfg.profile, scenario.region_m)
    method = profile_method(cfg.methods, cfg.profile, name, scenario.region_m)
    grid = evaluation_grid(scenario.region_m, profile.resolution_m, "profile.resolution_m")
    t0, t1 = stretch_tti(cfg)
    seed = int(cfg.seed)
    result_cache: dict = {}
    frames = []
    fps = None
    for run in range(profile.mc_runs):
        keys = (FIGURE, name, run)
        out = optimize_and_evaluate(
            scenario, method, profile.resolution_m, seed, *keys, result_cache=result_cache,
            method_keys=(layouts_time_maps.FIGURE, f_max, name, "training", 0),  # the deployments of Fig. temp1
        )
        dep = out.deployment
        # the same generator as the evaluation's operation: the TTIs whose window counts were evaluated
        trace = simulate_trace(dep, derive_rng(seed, *keys, "operation"), getattr(method, "phase", "random"))
        if not np.array_equal(window_counts(trace.sensed, dep.window_tti), dep.activity_counts):
            raise RuntimeError("the TTI trace does not reproduce the evaluated operation")  # a broken invariant
        if fps is None:
            fps = footprints(dep.layout, grid)
        sensed = trace.sensed[t0:t1]
        cov = instantaneous_coverage(dep.layout, sensed, grid, fps=fps)
        t = np.arange(t0, t1)
        frames.append(pd.DataFrame({
            "figure": FIGURE, "fov_deg": float(fig.fov_deg), "f_max": f_max, "n_devices": scenario.devices,
            "method": name, "run": run, "tti": t, "t_s": t * scenario.tti_s, "coverage": cov,
            "active_devices": sensed.sum(axis=1), "mean_effective_coverage": out.coverage.mean_effective_coverage,
            "resolution_m": profile.resolution_m,
        }))
    return pd.concat(frames, ignore_index=True)


def summarise(df: pd.DataFrame) -> pd.DataFrame:
    """Per method: mean, peak and lowest ``Cov(t)`` over the stretch (pooled over runs), the mean of each
    run's peak, the mean number of devices sensing per TTI, and the mean effective coverage of the runs."""
    g = df.groupby("method", sort=False)
    out = pd.DataFrame({
        "mean_cov": g.coverage.mean(),
        "peak_cov": g.coverage.max(),
        "min_cov": g.coverage.min(),
        "mean_run_peak": df.groupby(["method", "run"], sort=False).coverage.max().groupby(level=0, sort=False).mean(),
        "std_cov": g.coverage.std(),
        "active_per_tti": g.active_devices.mean(),
        "mean_effective_coverage": df.drop_duplicates(["method", "run"]).groupby("method", sort=False)
        .mean_effective_coverage.mean(),
    })
    return out.reset_index()


def periodicity(df: pd.DataFrame, lag_tti: int) -> pd.DataFrame:
    """Per method, means over runs of the autocorrelation of ``Cov(t)`` at ``lag_tti`` and of the
    peak-to-mean ratio over the stretch: how periodic and how peaked each trace is."""
    def one(c: pd.Series) -> pd.Series:
        v = c.to_numpy(dtype=float)
        x = v - v.mean()
        den = float(x @ x)
        ac = float(x[:-lag_tti] @ x[lag_tti:]) / den if den > 0 and 0 < lag_tti < v.size else float("nan")
        return pd.Series({"autocorr": ac, "peak_to_mean": float(v.max() / v.mean()) if v.mean() > 0 else float("nan")})

    per_run = df.sort_values("tti").groupby(["method", "run"], sort=False).coverage.apply(one).unstack()
    out = per_run.groupby(level=0).mean().reindex(pd.unique(df.method))
    return out.rename(columns={"autocorr": f"autocorr_lag{lag_tti}"}).rename_axis("method").reset_index()


results_store, load_or_compute, save, plot = experiment_api(__name__)
