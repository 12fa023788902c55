"""One scenario's Monte Carlo runs, shared by the figure modules.

``coverage_vs_density``, ``min_density`` and ``mu_sensitivity`` all evaluate some methods at one
scenario the same way: each method is optimised (a learning method ``profile.training_runs``
times), each of the ``profile.mc_runs`` runs re-operates a deployment (new phases and harvests)
and is evaluated on the profile's grid. The random streams are

* operation of run ``r``:       ``derive_rng(seed, *keys, method, r, "operation")``
* training of run ``r``:        ``derive_rng(seed, *keys, method, "training", r % training_runs, "method")``

with ``keys`` the figure's own scenario keys (e.g. ``(FIGURE, fov, f_max, density)``), so any one
point of any figure can be recomputed alone.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from omegaconf import DictConfig

from aiotlib.config import ProfileConfig, ScenarioConfig, profile_method
from aiotlib.experiments.optimize import optimize_and_evaluate
from aiotlib.model.bounds import decay_aware_upper_bound
from aiotlib.model.coverage import paper_upper_bound

#: Methods of the tidy tables that are reference bounds, not simulated methods.
BOUND_METHODS = ("upper_bound", "decay_bound")


def method_rows(
    cfg: DictConfig, scenario: ScenarioConfig, profile: ProfileConfig, name: str, method: Any,
    keys: Sequence[object], common: dict[str, Any], training_coverage: bool = False,
) -> list[dict[str, Any]]:
    """The ``profile.mc_runs`` rows of one method (a validated method dataclass) at ``scenario``.

    Each row: ``common``, ``method``, ``run``, ``mean_effective_coverage`` (profile grid, horizon
    from empty batteries) and ``runtime_s`` (the optimisation's). With ``training_coverage``, also
    ``training_coverage``: for a learning method the mean effective coverage of its last
    ``final_window`` training episodes (training grid and horizon, sampled policy), NaN otherwise.
    """
    keys = tuple(keys)
    fps_cache: dict = {}
    result_cache: dict = {}
    rows: list[dict[str, Any]] = []
    # runs of one training (one layout) in a row, so that they share the footprint cache; the
    # numbers do not depend on the order (every run has its own streams), the rows come out by run
    for run in sorted(range(profile.mc_runs), key=lambda r: (r % profile.training_runs, r)):
        mkeys = (*keys, name, "training", run % profile.training_runs)
        out = optimize_and_evaluate(
            scenario, method, profile.resolution_m, int(cfg.seed), *keys, name, run,
            footprint_cache=fps_cache, result_cache=result_cache, method_keys=mkeys,
        )
        row = {**common, "method": name, "run": run,
               "mean_effective_coverage": out.coverage.mean_effective_coverage, "runtime_s": out.runtime_s}
        if training_coverage:
            result = result_cache.get(mkeys, result_cache.get("deterministic"))
            episodes = np.asarray(getattr(result, "episode_coverage", np.zeros(0)), dtype=float)
            window = int(getattr(method, "final_window", 1))
            row["training_coverage"] = float(episodes[-window:].mean()) if episodes.size else float("nan")
        rows.append(row)
    return sorted(rows, key=lambda row: row["run"])


def bound_row(scenario: ScenarioConfig, common: dict[str, Any]) -> dict[str, Any]:
    """The paper's upper bound at ``scenario`` as a ``method == "upper_bound"`` row.

    The bound holds for every energy-neutral schedule (f_j <= f_max), hence at f_j = f_max.
    """
    bound = paper_upper_bound([scenario.f_max] * scenario.devices, scenario.window_tti, scenario.sensor,
                              scenario.region_m)
    return {**common, "method": "upper_bound", "run": 0, "mean_effective_coverage": bound, "runtime_s": 0.0}


def decay_bound_row(scenario: ScenarioConfig, common: dict[str, Any], resolution_m: float | None = None) -> dict[str, Any]:
    """The decay-aware bound (:func:`~aiotlib.model.bounds.decay_aware_upper_bound`) at ``scenario`` as a
    ``method == "decay_bound"`` row; it holds for every schedule from empty batteries. With
    ``resolution_m`` it is the grid-aware variant: a bound on coverage *measured on that grid*, which
    is what the figures plot (on a coarse grid a device covers its own cell with probability 1)."""
    bound = decay_aware_upper_bound(scenario.devices, scenario.f_max, scenario.window_tti, scenario.horizon_tti,
                                    scenario.sensor, scenario.region_m, resolution_m=resolution_m)
    return {**common, "method": "decay_bound", "run": 0, "mean_effective_coverage": bound, "runtime_s": 0.0}


def scenario_rows(
    cfg: DictConfig, scenario: ScenarioConfig, profile: ProfileConfig, methods: Sequence[str],
    keys: Sequence[object], common: dict[str, Any],
) -> list[dict[str, Any]]:
    """Every method of ``methods`` (``cfg.methods`` with the profile's overrides), then the two bounds."""
    rows: list[dict[str, Any]] = []
    for name in methods:
        method = profile_method(cfg.methods, cfg.profile, name, scenario.region_m)
        rows.extend(method_rows(cfg, scenario, profile, name, method, keys, common))
    rows.append(bound_row(scenario, common))
    rows.append(decay_bound_row(scenario, common, profile.resolution_m))
    return rows
