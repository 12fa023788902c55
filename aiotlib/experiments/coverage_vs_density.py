"""Paper Fig. "results1": mean effective coverage vs device density, FoV x f_max panels.

One *part* of the sweep is one (FoV, f_max, density) scenario: every method's Monte Carlo runs
and the paper's upper bound. Rows of the tidy table::

    figure, fov_deg, f_max, density, n_devices, t_ev_s, method, run,
    mean_effective_coverage, runtime_s, resolution_m
"""

from __future__ import annotations

from typing import Any

import pandas as pd
from omegaconf import DictConfig, OmegaConf

from aiotlib.config import (
    compose,
    profile_from,
    profile_method,
    resolve_path,
    resolved_dict,
    scenario_from,
)
from aiotlib.experiments.optimize import optimize_and_evaluate
from aiotlib.experiments.store import ResultStore, compute_parts, store_for
from aiotlib.model.coverage import paper_upper_bound

FIGURE = "coverage_vs_density"


def figure_config(profile: str = "quick", overrides: list[str] | None = None) -> DictConfig:
    """Compose ``conf/figures.yaml`` exactly as the driver does (used by the notebook)."""
    return compose("figures", [f"profile={profile}", *(overrides or [])])


def _section(cfg: DictConfig) -> dict[str, Any]:
    """The part of the resolved config this figure's numbers depend on."""
    fig = cfg.figure_configs[FIGURE]
    return {
        "scenario": resolved_dict(cfg.scenario),
        "profile": resolved_dict(cfg.profile),
        "figure": resolved_dict(fig),
        "methods": {m: resolved_dict(cfg.methods[m]) for m in fig.methods},  # profile overrides are in "profile"
        "seed": int(cfg.seed),
    }


def validate(cfg: DictConfig) -> None:
    """Fail early, naming the parameter, before any work starts."""
    fig = cfg.figure_configs[FIGURE]
    base = scenario_from(cfg.scenario)
    profile_from(cfg.profile, base.region_m)
    for m in fig.methods:
        profile_method(cfg.methods, cfg.profile, m, base.region_m)
    for fov in fig.fov_deg:
        for f_max in fig.f_max:
            scenario_from(OmegaConf.merge(cfg.scenario, {"fov_deg": fov, "f_max": f_max}))


def _part_ids(cfg: DictConfig) -> list[str]:
    fig = cfg.figure_configs[FIGURE]
    return [
        f"fov{fov:g}_fmax{f_max:g}_rho{rho:g}"
        for fov in fig.fov_deg
        for f_max in fig.f_max
        for rho in cfg.profile.densities
    ]


def _part_params(cfg: DictConfig) -> dict[str, tuple[float, float, float]]:
    fig = cfg.figure_configs[FIGURE]
    ids = _part_ids(cfg)
    params = [(float(fov), float(f), float(rho)) for fov in fig.fov_deg for f in fig.f_max for rho in cfg.profile.densities]
    return dict(zip(ids, params))


def compute_part(cfg: DictConfig, fov: float, f_max: float, density: float) -> pd.DataFrame:
    """All Monte Carlo runs of every method, and the bound, at one (FoV, f_max, density)."""
    fig = cfg.figure_configs[FIGURE]
    scenario = scenario_from(OmegaConf.merge(cfg.scenario, {"fov_deg": fov, "f_max": f_max, "density": density}))
    profile = profile_from(cfg.profile, scenario.region_m)
    rows: list[dict[str, Any]] = []
    common = {
        "figure": FIGURE,
        "fov_deg": fov,
        "f_max": f_max,
        "density": density,
        "n_devices": scenario.devices,
        "t_ev_s": scenario.t_ev_s,
        "resolution_m": profile.resolution_m,
    }
    for name in fig.methods:
        method = profile_method(cfg.methods, cfg.profile, name, scenario.region_m)
        fps_cache: dict = {}
        result_cache: dict = {}
        for run in range(profile.mc_runs):
            # a run redraws phases and harvests; a learning method is trained profile.training_runs times
            out = optimize_and_evaluate(
                scenario, method, profile.resolution_m, int(cfg.seed), FIGURE, fov, f_max, density, name, run,
                footprint_cache=fps_cache, result_cache=result_cache,
                method_keys=(FIGURE, fov, f_max, density, name, "training", run % profile.training_runs),
            )
            rows.append({**common, "method": name, "run": run,
                         "mean_effective_coverage": out.coverage.mean_effective_coverage,
                         "runtime_s": out.runtime_s})
    # The bound holds for every energy-neutral schedule (f_j <= f_max), hence at f_j = f_max.
    bound = paper_upper_bound([f_max] * scenario.devices, scenario.window_tti, scenario.sensor, scenario.region_m)
    rows.append({**common, "method": "upper_bound", "run": 0, "mean_effective_coverage": bound, "runtime_s": 0.0})
    return pd.DataFrame(rows)


def results_store(cfg: DictConfig) -> ResultStore:
    return store_for(resolve_path(cfg.paths.data_dir), FIGURE, _section(cfg))


def load_or_compute(cfg: DictConfig, progress: bool = True, expected_key: str | None = None) -> pd.DataFrame:
    """The figure's tidy table: read from ``data/`` when this config was computed, else computed.

    ``expected_key`` (passed by the figure driver) makes sure a notebook resolved exactly the
    config the driver computed; a mismatch is an error, not a silent recomputation.
    """
    validate(cfg)
    if expected_key and results_store(cfg).key != expected_key:
        from aiotlib.errors import ConfigError

        raise ConfigError(
            f"the notebook's config resolves to results key {results_store(cfg).key}, "
            f"but the driver computed {expected_key}: parameters differ"
        )
    params = _part_params(cfg)
    return compute_parts(
        results_store(cfg),
        list(params),
        lambda pid: compute_part(cfg, *params[pid]),
        desc=f"{FIGURE} [{cfg.profile.name}]",
        progress=progress,
    )


def summarise(df: pd.DataFrame) -> pd.DataFrame:
    """Monte Carlo mean, standard deviation and count per (FoV, f_max, density, method)."""
    keys = ["fov_deg", "f_max", "density", "n_devices", "method"]
    out = df.groupby(keys, as_index=False)["mean_effective_coverage"].agg(["mean", "std", "count"])
    out["std"] = out["std"].fillna(0.0)
    return out


def plot(df: pd.DataFrame, cfg: DictConfig):
    """The 3 x 3 figure (columns FoV, rows f_max) as a matplotlib Figure."""
    from aiotlib.plotting import plot_density_panels

    fig_cfg = cfg.figure_configs[FIGURE]
    return plot_density_panels(
        summarise(df),
        fovs=[float(v) for v in fig_cfg.fov_deg],
        f_maxs=[float(v) for v in fig_cfg.f_max],
        methods=list(fig_cfg.methods),
        ylabel="Mean effective coverage",
        caption_note=f"profile {cfg.profile.name}: {cfg.profile.mc_runs} runs, h = {cfg.profile.resolution_m} m",
    )


def save(fig, cfg: DictConfig) -> list:
    """Write ``figures/coverage_vs_density.{pdf,png,json}`` with provenance."""
    from aiotlib.plotting import provenance, save_figure

    store = results_store(cfg)
    prov = provenance(store.key, str(cfg.profile.name), {"figure": FIGURE, "results": str(store.results_path.name),
                                                         "results_key": store.folder.name})
    return save_figure(fig, resolve_path(cfg.paths.figures_dir) / FIGURE, prov)
