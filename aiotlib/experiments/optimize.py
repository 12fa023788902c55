"""``python -m aiotlib optimize ...``: compose the config, run one method, evaluate, write the file."""

from __future__ import annotations

import copy
import tempfile
from pathlib import Path

from dataclasses import dataclass, field

from aiotlib.config import compose, config_hash, evaluation_grid, method_from, profile_from, resolved_dict, scenario_from
from aiotlib.errors import ConfigError, require_int
from aiotlib.methods import is_deterministic, method_function
from aiotlib.model.coverage import (
    DEFAULT_MEMORY_BUDGET,
    SPARSE_MAX_POINTS,
    CoverageResult,
    evaluate_counts,
    footprint_bytes,
    footprints,
    pack_footprints,
)
from aiotlib.model.deployment import Deployment, save_deployment, write_target
from aiotlib.model.operation import simulate_counts
from aiotlib.rng import derive_rng


@dataclass(frozen=True)
class OptimizeOutcome:
    """A method's deployment with its evaluation over the horizon."""

    deployment: Deployment
    coverage: CoverageResult
    runtime_s: float
    runtime_breakdown_s: dict[str, float] = field(default_factory=dict)
    method_report: dict = field(default_factory=dict)


def optimize_and_evaluate(
    scenario, method, resolution_m: float, seed: int, *keys: object, footprint_cache: dict | None = None,
    result_cache: dict | None = None, method_keys: tuple | None = None,
) -> OptimizeOutcome:
    """Run ``method`` on ``scenario`` and evaluate it at ``resolution_m`` from empty batteries.

    Randomness: the method draws from ``derive_rng(seed, *method_keys, "method")`` (``method_keys``
    defaults to ``keys``) and the operation (phases, harvests) from
    ``derive_rng(seed, *keys, "operation")``. ``footprint_cache`` (a dict) lets Monte Carlo runs
    of an identical layout share the sector footprints; ``result_cache`` (a dict, one per scenario
    and method) lets runs share an optimisation: always for a deterministic method
    (``DETERMINISTIC``), and for the others between runs with the same ``method_keys`` (a
    profile's ``training_runs``). Neither cache changes a number.
    """
    mkeys = tuple(keys) if method_keys is None else tuple(method_keys)
    cache_key = "deterministic" if is_deterministic(method) else mkeys
    if result_cache is not None and cache_key in result_cache:
        result = result_cache[cache_key]
    else:
        result = method_function(method.name)(scenario, method, derive_rng(seed, *mkeys, "method"))
        if result_cache is not None:
            result_cache[cache_key] = result
    dep = copy.copy(result.deployment)
    phase_mode = getattr(method, "phase", "random")
    counts, requests = simulate_counts(dep, derive_rng(seed, *keys, "operation"), phase_mode=phase_mode,
                                       with_requests=True)
    grid = evaluation_grid(scenario.region_m, resolution_m, "profile.resolution_m")
    fps = packed = None
    layout = dep.layout
    if footprint_cache is not None and footprint_bytes(layout, grid) <= DEFAULT_MEMORY_BUDGET:
        key = (resolution_m, layout.x_m.tobytes(), layout.y_m.tobytes(), layout.orientation_deg.tobytes())
        if key not in footprint_cache:
            footprint_cache.clear()
            fps = footprints(layout, grid)  # the window kernel reads the packed form, the tiled one the list
            footprint_cache[key] = (None, pack_footprints(fps)) if grid.n_points <= SPARSE_MAX_POINTS else (fps, None)
        fps, packed = footprint_cache[key]
    coverage = evaluate_counts(layout, counts, grid, fps=fps, packed=packed, requests=requests)
    dep.activity_counts = counts
    return OptimizeOutcome(deployment=dep, coverage=coverage, runtime_s=result.runtime_s,
                           runtime_breakdown_s=dict(getattr(result, "runtime_breakdown_s", {})),
                           method_report=result.report() if hasattr(result, "report") else {})


def run_optimize(overrides: list[str]) -> tuple[OptimizeOutcome, str]:
    """Compose ``conf/optimize.yaml`` with ``overrides``, optimise, evaluate and write ``output``."""
    cfg = compose("optimize", overrides)
    scenario = scenario_from(cfg.scenario)
    method = method_from(cfg.method, scenario.region_m)
    profile = profile_from(cfg.profile, scenario.region_m, sweep=False)  # only its resolution is used
    seed = cfg.seed
    require_int(seed, "seed", 0)
    output = cfg.output
    if isinstance(output, int) and not isinstance(output, bool):  # output=123: Hydra reads a number
        output = str(output)
    elif isinstance(output, (float, bool)):
        kind = "a boolean" if isinstance(output, bool) else "a number"
        raise ConfigError(f"output={output!r} is read as {kind}, not a file name: quote it, e.g. output='{output}.json'")
    if not isinstance(output, str) or not output.strip():
        raise ConfigError(f"output={output!r} must be a file name, e.g. output=deployment.json")
    out_path = Path(output)  # relative to the working directory, as the file is written
    if out_path.is_dir():
        raise ConfigError(f"output={output!r} is a folder; give a file name, e.g. output={output.rstrip('/')}/deployment.json")
    try:  # a symbolic link: its target is written (and must be writable); /dev/null or a FIFO: refused
        out_path = write_target(out_path)
    except ConfigError as exc:
        raise ConfigError(f"output={exc}") from None
    if not out_path.parent.is_dir():
        what = "is not a folder" if out_path.parent.exists() else "does not exist"
        raise ConfigError(f"output={output!r}: {out_path.parent} {what}")
    try:  # before optimising: a long run must not be lost to a folder it cannot write in
        with tempfile.TemporaryFile(dir=out_path.parent):
            pass
    except OSError as exc:
        raise ConfigError(f"output={output!r}: cannot write in the folder {out_path.parent} "
                          f"({exc.strerror or type(exc).__name__})") from None
    outcome = optimize_and_evaluate(scenario, method, profile.resolution_m, seed, "optimize")
    dep = outcome.deployment
    resolved = resolved_dict(cfg)
    dep.config = resolved
    dep.reported = {
        "mean_effective_coverage": outcome.coverage.mean_effective_coverage,
        "window_effective_coverage": [float(v) for v in outcome.coverage.window_effective_coverage],
        "resolution_m": profile.resolution_m,
        "runtime_s": outcome.runtime_s,
        "runtime_breakdown_s": outcome.runtime_breakdown_s,
        "method": outcome.method_report,
        "seed": seed,
        "config_hash": config_hash({k: v for k, v in resolved.items() if k != "output"}),
    }
    save_deployment(dep, output)
    return outcome, output

