"""Paper Fig. "sens_cov": mean effective coverage vs the reward weight mu (eq. 11), RL and LP+RL.

N = 100, FoV 60 deg, f_max = 0.1 (``conf/figure/mu_sensitivity.yaml``). One *part* is one
(method, mu): the method's :func:`training_runs` policies (``profile.training_runs``, raised to
the figure's ``min_training_runs`` so the error bars see training seeds) and ``profile.mc_runs``
evaluation runs, run ``r`` re-operating policy ``r % training_runs``, as in ``coverage_vs_density``. The
starting methods of RL and LP+RL (grid and LP, ``references``) are evaluated once each as
reference lines; they do not depend on mu.

Random streams do not depend on mu (common random numbers): the policy of training run ``r`` at
every mu starts from the same generator, and evaluation run ``r`` redraws the same phases and
harvests, so a difference between two mu values is the effect of mu, not of another seed. Rows::

    figure, role, fov_deg, f_max, n_devices, t_ev_s, method, mu, run, mean_effective_coverage,
    training_coverage, runtime_s, resolution_m

``training_coverage``: mean effective coverage of the last ``final_window`` training episodes
(training grid and horizon, sampled policy); NaN for the references. ``mu`` is NaN for them.
"""

from __future__ import annotations

import math
from typing import Any

import pandas as pd
from omegaconf import DictConfig, OmegaConf

from aiotlib.config import ProfileConfig, ScenarioConfig, profile_from, profile_method, scenario_from
from aiotlib.errors import ConfigError
from aiotlib.experiments.common import experiment_api, figure_config, standard_section  # noqa: F401  (notebook API)
from aiotlib.experiments.monte_carlo import method_rows

FIGURE = "mu_sensitivity"
LEARNING = ("rl", "lp_rl")
#: the method each learning method starts from (its reference line)
STARTS = {"rl": "grid", "lp_rl": "lp"}


def _fig(cfg: DictConfig) -> DictConfig:
    return cfg.figure_configs[FIGURE]


def scenario(cfg: DictConfig) -> ScenarioConfig:
    """The figure's one scenario: ``cfg.scenario`` with the figure's ``scenario`` block merged in."""
    return scenario_from(OmegaConf.merge(cfg.scenario, _fig(cfg).get("scenario") or {}))


def training_runs(cfg: DictConfig) -> int:
    """Policies trained per (method, mu): ``min(mc_runs, max(profile.training_runs, min_training_runs))``.

    The error bars are the spread across runs; with one trained policy (the quick profile's
    ``training_runs``) they would show only the operation's randomness, which at f_max = 0.1 and
    t_ev = 1 s (about 100 activations per device and window) is nearly nil.
    """
    floor = _fig(cfg).get("min_training_runs")
    runs = int(cfg.profile.training_runs)
    return min(int(cfg.profile.mc_runs), max(runs, int(floor))) if floor is not None else runs


def profile(cfg: DictConfig, region_m: float) -> ProfileConfig:
    """The profile, with this figure's :func:`training_runs`."""
    return profile_from(OmegaConf.merge(cfg.profile, {"training_runs": training_runs(cfg)}), region_m)


def method(cfg: DictConfig, name: str, mu: float | None, region_m: float) -> Any:
    """Method ``name`` with the profile's overrides and, for a learning method, ``mu``."""
    node = cfg.methods[name] if mu is None else OmegaConf.merge(cfg.methods[name], {"mu": float(mu)})
    return profile_method({name: node}, cfg.profile, name, region_m)


def section(cfg: DictConfig) -> dict[str, Any]:
    """The part of the resolved config this figure's numbers depend on."""
    fig = _fig(cfg)
    return standard_section(cfg, FIGURE, methods=[*fig.methods, *(fig.get("references") or [])])


def validate(cfg: DictConfig) -> None:
    """Fail early, naming the parameter, before any work starts."""
    fig = _fig(cfg)
    where = f"figure_configs.{FIGURE}"
    mus = list(fig.mu)
    if not mus:
        raise ConfigError(f"{where}.mu must list at least one reward weight")
    for mu in mus:
        if not (isinstance(mu, (int, float)) and not isinstance(mu, bool) and math.isfinite(mu) and mu > 0):
            raise ConfigError(f"{where}.mu has {mu}; every reward weight must be > 0 (eq. 11)")
    if len(set(mus)) != len(mus):
        raise ConfigError(f"{where}.mu={mus} repeats a value")
    if not list(fig.methods):
        raise ConfigError(f"{where}.methods must list at least one method")
    for name in fig.methods:
        if name not in LEARNING:
            raise ConfigError(f"{where}.methods has {name!r}; mu is the reward weight of {list(LEARNING)} only")
        if "mu" in ((cfg.profile.get("method_overrides") or {}).get(name) or {}):
            raise ConfigError(f"profile.method_overrides.{name}.mu would override {where}.mu")
    floor = fig.get("min_training_runs")
    if floor is not None and (not isinstance(floor, int) or isinstance(floor, bool) or floor < 1):
        raise ConfigError(f"{where}.min_training_runs={floor} must be an integer >= 1 (or null: profile.training_runs)")
    try:
        sc = scenario(cfg)
    except ConfigError as exc:
        raise ConfigError(str(exc).replace("scenario.", f"{where}.scenario.", 1)) from None
    profile(cfg, sc.region_m)
    for name in fig.methods:
        for mu in mus:
            method(cfg, name, mu, sc.region_m)
    for name in fig.get("references") or []:
        if name in LEARNING:
            raise ConfigError(f"{where}.references has {name!r}; references are the mu-free starting methods")
        method(cfg, name, None, sc.region_m)


def part_params(cfg: DictConfig) -> dict[str, tuple[str, float | None]]:
    """One part per (method, mu), ``{"rl_mu0.5": ("rl", 0.5), ...}``, and one per reference."""
    fig = _fig(cfg)
    parts: dict[str, tuple[str, float | None]] = {
        f"{name}_mu{float(mu):g}": (str(name), float(mu)) for name in fig.methods for mu in fig.mu
    }
    parts.update({f"ref_{name}": (str(name), None) for name in fig.get("references") or []})
    return parts


def compute_part(cfg: DictConfig, name: str, mu: float | None) -> pd.DataFrame:
    """The Monte Carlo runs of method ``name`` at reward weight ``mu`` (None: a reference)."""
    sc = scenario(cfg)
    prof = profile(cfg, sc.region_m)
    m = method(cfg, name, mu, sc.region_m)
    common = {
        "figure": FIGURE,
        "role": "reference" if mu is None else "learning",
        "fov_deg": sc.fov_deg,
        "f_max": sc.f_max,
        "n_devices": sc.devices,
        "t_ev_s": sc.t_ev_s,
        "mu": math.nan if mu is None else float(mu),
        "resolution_m": prof.resolution_m,
    }
    keys = (FIGURE, sc.fov_deg, sc.f_max, sc.devices)  # mu is not a key: common random numbers
    return pd.DataFrame(method_rows(cfg, sc, prof, name, m, keys, common, training_coverage=True))


def summarise(df: pd.DataFrame) -> pd.DataFrame:
    """Mean and standard deviation across runs per (method, mu): evaluation and training coverage."""
    learning = df[df.role == "learning"]
    out = learning.groupby(["method", "mu"], as_index=False).agg(
        mean=("mean_effective_coverage", "mean"), std=("mean_effective_coverage", "std"),
        count=("mean_effective_coverage", "count"), training_mean=("training_coverage", "mean"),
        training_std=("training_coverage", "std"))
    return out.fillna({"std": 0.0, "training_std": 0.0})


def references(df: pd.DataFrame) -> pd.DataFrame:
    """Mean and standard deviation across runs of each reference (starting) method."""
    ref = df[df.role == "reference"]
    out = ref.groupby("method", as_index=False)["mean_effective_coverage"].agg(["mean", "std", "count"])
    return out.fillna({"std": 0.0})


results_store, load_or_compute, save, plot = experiment_api(__name__)
