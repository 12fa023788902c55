"""Paper Fig. "results1": mean effective coverage vs device density, FoV x f_max panels.

One *part* of the sweep is one (FoV, f_max, density) scenario: every method's Monte Carlo runs
and the paper's upper bound. Rows of the tidy table::

    figure, fov_deg, f_max, density, n_devices, t_ev_s, method, run,
    mean_effective_coverage, runtime_s, resolution_m
"""

from __future__ import annotations

from typing import Any

import pandas as pd
from omegaconf import DictConfig

from aiotlib.config import figure_scenario, profile_from, profile_method, scenario_from
from aiotlib.experiments.common import experiment_api, figure_config, standard_section  # noqa: F401  (notebook API)
from aiotlib.experiments.monte_carlo import scenario_rows

FIGURE = "coverage_vs_density"


def section(cfg: DictConfig) -> dict[str, Any]:
    """The part of the resolved config this figure's numbers depend on."""
    return standard_section(cfg, FIGURE)


def validate(cfg: DictConfig) -> None:
    """Fail early, naming the parameter, before any work starts."""
    fig = cfg.figure_configs[FIGURE]
    base = scenario_from(cfg.scenario)
    profile_from(cfg.profile, base.region_m)
    for m in fig.methods:
        profile_method(cfg.methods, cfg.profile, m, base.region_m)
    for fov in fig.fov_deg:
        for f_max in fig.f_max:
            figure_scenario(cfg.scenario, {"fov_deg": fov, "f_max": f_max}, f"figure_configs.{FIGURE}")


def part_params(cfg: DictConfig) -> dict[str, tuple[float, float, float]]:
    """One part per (FoV, f_max, density): ``{"fov60_fmax0.1_rho0.25": (60.0, 0.1, 0.25), ...}``."""
    fig = cfg.figure_configs[FIGURE]
    return {
        f"fov{fov:g}_fmax{f_max:g}_rho{rho:g}": (float(fov), float(f_max), float(rho))
        for fov in fig.fov_deg
        for f_max in fig.f_max
        for rho in cfg.profile.densities
    }


def compute_part(cfg: DictConfig, fov: float, f_max: float, density: float) -> pd.DataFrame:
    """All Monte Carlo runs of every method, and the bound, at one (FoV, f_max, density)."""
    fig = cfg.figure_configs[FIGURE]
    scenario = figure_scenario(cfg.scenario, {"fov_deg": fov, "f_max": f_max, "density": density},
                               f"figure_configs.{FIGURE}")
    profile = profile_from(cfg.profile, scenario.region_m)
    common = {
        "figure": FIGURE,
        "fov_deg": fov,
        "f_max": f_max,
        "density": density,
        "n_devices": scenario.devices,
        "t_ev_s": scenario.t_ev_s,
        "resolution_m": profile.resolution_m,
    }
    # a run redraws phases and harvests; a learning method is trained profile.training_runs times
    return pd.DataFrame(scenario_rows(cfg, scenario, profile, fig.methods, (FIGURE, fov, f_max, density), common))


def summarise(df: pd.DataFrame) -> pd.DataFrame:
    """Monte Carlo mean, standard deviation and count per (FoV, f_max, density, method)."""
    keys = ["fov_deg", "f_max", "density", "n_devices", "method"]
    out = df.groupby(keys, as_index=False)["mean_effective_coverage"].agg(["mean", "std", "count"])
    out["std"] = out["std"].fillna(0.0)
    return out


results_store, load_or_compute, save, plot = experiment_api(__name__)
