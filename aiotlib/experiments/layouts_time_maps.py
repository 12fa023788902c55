"""Paper Fig. "temp1": each method's deployment (top row) and its time-coverage maps (MODEL.md).

The time-coverage map of a point is its detection probability in an event window (an event lasting
the whole ``t_ev``), averaged over the windows of the horizon and over Monte Carlo runs; its
spatial mean is the method's mean effective coverage (the y-axis of Fig. "results1").

One *part* is one (f_max, method): the method is optimised once for that f_max (training key
``(FIGURE, f_max, method, "training", 0)``) and ``profile.mc_runs`` runs re-operate that one
deployment (phases and harvests redrawn), so every map belongs to one layout. The top row draws the
deployment optimised for ``layout_f_max``. Rows of the tidy table, told apart by ``kind``::

    kind=map      x_m, y_m, coverage, cell_m       the map, block means on a cell_m grid
    kind=device   device, x_m, y_m, orientation_deg, duty_cycle
    kind=run      run, mean_effective_coverage     the project's evaluation of each run

with the common columns ``figure, fov_deg, f_max, n_devices, t_ev_s, method, resolution_m``.
Maps are stored as block means on ``map_resolution_m`` (a multiple of the profile's ``h``; the
profile's ``h`` itself when coarser): the quick profile's 40,000 points per map become 10,000, and
block means of equal blocks keep the map's mean exactly.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd
from omegaconf import DictConfig

from aiotlib.config import evaluation_grid, figure_scenario, profile_from, profile_method, scenario_from
from aiotlib.errors import ConfigError
from aiotlib.experiments.common import experiment_api, figure_config, standard_section  # noqa: F401  (notebook API)
from aiotlib.experiments.optimize import optimize_and_evaluate
from aiotlib.model.coverage import evaluate_counts, footprints

FIGURE = "layouts_time_maps"


def section(cfg: DictConfig) -> dict[str, Any]:
    """The part of the resolved config this figure's numbers depend on."""
    return standard_section(cfg, FIGURE)


def scenario_for(cfg: DictConfig, f_max: float):
    """The figure's scenario at ``f_max`` (N and FoV from the figure config)."""
    fig = cfg.figure_configs[FIGURE]
    return figure_scenario(cfg.scenario, {
        "fov_deg": float(fig.fov_deg), "f_max": float(f_max), "n_devices": int(fig.n_devices), "density": None,
    }, f"figure_configs.{FIGURE}")


def map_block(cfg: DictConfig) -> tuple[int, float]:
    """``(k, cell_m)``: maps are stored as means of ``k x k`` blocks of evaluation points."""
    fig = cfg.figure_configs[FIGURE]
    h = float(cfg.profile.resolution_m)
    want = float(fig.map_resolution_m)
    if not (math.isfinite(want) and want > 0):
        raise ConfigError(f"figure_configs.{FIGURE}.map_resolution_m={want!r} must be > 0")
    if want <= h:
        return 1, h
    k = round(want / h)
    n_side = round(float(cfg.scenario.region_m) / h)
    if abs(k * h - want) > 1e-9 * want or n_side % k:
        raise ConfigError(
            f"figure_configs.{FIGURE}.map_resolution_m={want!r} must be a whole multiple of "
            f"profile.resolution_m={h!r} that divides the region ({n_side} points a side)"
        )
    return k, k * h


def validate(cfg: DictConfig) -> None:
    """Fail early, naming the parameter, before any work starts."""
    fig = cfg.figure_configs[FIGURE]
    base = scenario_from(cfg.scenario)
    profile_from(cfg.profile, base.region_m)
    for m in fig.methods:
        profile_method(cfg.methods, cfg.profile, m, base.region_m)
    if not fig.f_max:
        raise ConfigError(f"figure_configs.{FIGURE}.f_max must list at least one f_max")
    for f_max in fig.f_max:
        scenario_for(cfg, f_max)
    if float(fig.layout_f_max) not in [float(f) for f in fig.f_max]:
        raise ConfigError(f"figure_configs.{FIGURE}.layout_f_max={fig.layout_f_max} must be one of f_max={list(fig.f_max)}")
    map_block(cfg)


def part_params(cfg: DictConfig) -> dict[str, tuple[float, str]]:
    """One part per (f_max, method): ``{"fmax0.1_lp_rl": (0.1, "lp_rl"), ...}``."""
    fig = cfg.figure_configs[FIGURE]
    return {f"fmax{f:g}_{m}": (float(f), str(m)) for f in fig.f_max for m in fig.methods}


def block_mean(grid_map: np.ndarray, k: int) -> np.ndarray:
    """Means of the ``k x k`` blocks of a square map (rows y, columns x)."""
    n = grid_map.shape[0] // k
    return grid_map.reshape(n, k, n, k).mean(axis=(1, 3))


def compute_part(cfg: DictConfig, f_max: float, name: str) -> pd.DataFrame:
    """Deployment, per-run mean effective coverage and the run-averaged map of one (f_max, method)."""
    fig = cfg.figure_configs[FIGURE]
    scenario = scenario_for(cfg, f_max)
    profile = profile_from(cfg.profile, scenario.region_m)
    method = profile_method(cfg.methods, cfg.profile, name, scenario.region_m)
    grid = evaluation_grid(scenario.region_m, profile.resolution_m, "profile.resolution_m")
    k, cell = map_block(cfg)
    common = {"figure": FIGURE, "fov_deg": float(fig.fov_deg), "f_max": f_max, "n_devices": scenario.devices,
              "t_ev_s": scenario.t_ev_s, "method": name, "resolution_m": profile.resolution_m}
    fps_cache: dict = {}
    result_cache: dict = {}
    map_sum = np.zeros((grid.n_side, grid.n_side))
    rows: list[dict[str, Any]] = []
    dep0 = None
    for run in range(profile.mc_runs):
        out = optimize_and_evaluate(
            scenario, method, profile.resolution_m, int(cfg.seed), FIGURE, f_max, name, run,
            footprint_cache=fps_cache, result_cache=result_cache,
            method_keys=(FIGURE, f_max, name, "training", 0),
        )
        dep = out.deployment
        if dep0 is None:
            dep0 = dep
            fps = footprints(dep.layout, grid)
        # the project's evaluation (optimize_and_evaluate) on the same counts, with the per-point map
        cov = evaluate_counts(dep.layout, dep.activity_counts, grid, with_map=True, fps=fps)
        if not np.allclose(cov.window_effective_coverage, out.coverage.window_effective_coverage, rtol=0, atol=1e-12):
            raise RuntimeError("the map's evaluation differs from optimize_and_evaluate's")  # a broken invariant
        map_sum += cov.time_coverage_map
        rows.append({**common, "kind": "run", "run": run,
                     "mean_effective_coverage": out.coverage.mean_effective_coverage})
    for j in range(dep0.n_devices):
        rows.append({**common, "kind": "device", "device": j, "x_m": float(dep0.x_m[j]), "y_m": float(dep0.y_m[j]),
                     "orientation_deg": float(dep0.orientation_deg[j]), "duty_cycle": float(dep0.duty_cycle[j])})
    cmap = block_mean(map_sum / profile.mc_runs, k)
    axis = np.round((np.arange(cmap.shape[0]) + 0.5) * cell, 9)  # cell centres; short in the CSV
    yy, xx = np.meshgrid(axis, axis, indexing="ij")
    maps = pd.DataFrame({"kind": "map", "x_m": xx.ravel(), "y_m": yy.ravel(), "coverage": cmap.ravel(), "cell_m": cell})
    for key, value in common.items():
        maps[key] = value
    return pd.concat([pd.DataFrame(rows), maps], ignore_index=True)


def summarise(df: pd.DataFrame) -> pd.DataFrame:
    """Per (f_max, method): mean effective coverage over runs, the map's mean, its blind share, duty."""
    keys = ["f_max", "method"]
    runs = df[df.kind == "run"].groupby(keys, sort=False)["mean_effective_coverage"].agg(["mean", "std", "count"])
    maps = df[df.kind == "map"].assign(below_half=lambda d: d.coverage < 0.5, blind=lambda d: d.coverage < 0.05)
    dev = df[df.kind == "device"].assign(duty_share=lambda d: d.duty_cycle / d.f_max, idle=lambda d: d.duty_cycle == 0)
    out = runs.rename(columns={"mean": "mean_effective_coverage", "std": "std_over_runs", "count": "runs"})
    out["std_over_runs"] = out["std_over_runs"].fillna(0.0)
    m = maps.groupby(keys, sort=False)
    out["map_mean"] = m.coverage.mean()
    out["share_below_0.5"] = m.below_half.mean()
    out["share_below_0.05"] = m.blind.mean()
    d = dev.groupby(keys, sort=False)
    out["mean_duty_over_f_max"] = d.duty_share.mean()
    out["idle_devices"] = d.idle.sum().astype(int)
    return out.reset_index()


def map_array(maps: pd.DataFrame) -> np.ndarray:
    """The long ``kind=map`` rows of one (f_max, method) as a square array (rows y, columns x)."""
    m = maps.sort_values(["y_m", "x_m"])
    n = math.isqrt(len(m))
    if n * n != len(m):
        raise ValueError(f"{len(m)} map rows are not a square grid")
    return m.coverage.to_numpy().reshape(n, n)


results_store, load_or_compute, save, plot = experiment_api(__name__)
