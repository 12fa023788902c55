"""``make bench``: timings of the hot paths and of every method, next to the paper's runtimes.

Writes ``BENCHMARKS.md``, ``BENCHMARKS.json`` and ``BENCHMARKS.scaling.json`` at the repository root
and ``figures/scaling.{pdf,png}``. Timings are medians over repeats on this machine, never asserted
in tests. Cases:

* the effective-coverage kernel for N in {25, 100, 400}, FoV {60, 360}, 10 windows, at
  h = 1, 2, 5, 10 cm, with its throughput (point-updates per second: sector-box points times
  windows, summed over devices), beside a dense numpy reference (a P x N matrix of
  ``log(1 - p)`` and one matrix product) timed in the same run where its matrix fits in 1 GiB;
* the energy simulator for N = 400 over 10,000 TTIs;
* each method end to end on the paper's representative scenario (N = 100, FoV 60 deg,
  f_max = 0.1), with the ratio to the paper's reported time (``conf/table/runtime.yaml``);
* the scaling study (also alone: ``bench scaling``, ``make bench-scaling``): the kernel and each
  method in N and in the points P of the grid it optimises on, with fitted exponents beside those of
  the paper's complexity analysis (Sec. IV-E), kept in ``BENCHMARKS.scaling.json`` with its own
  machine reference, plotted in ``figures/scaling``.

``python -m aiotlib.experiments.bench estimate`` (``make bench-paper``) estimates a profile's
figure sweeps from a measured fraction: it computes every ``stride``-th part of each figure (in
``part_params`` order) in this process, times each, and scales the sum by (parts / sampled parts).
The default stride 9 takes each of the paper profile's 16 densities once (9 panels x 16 densities
= 144 parts; part ``9k`` has density index ``9k mod 16``), since a part's cost grows with N. The
result goes to ``BENCHMARKS.estimate.json`` and into ``BENCHMARKS.md``.

``bench candidates`` (``make bench-candidates``) and ``bench budget`` (``make bench-budget``) are
studies of coverage as much as of time: the LP's coarse candidate set against its fine one over the
quick coverage grid, and RL's and LP+RL's coverage, training objective and time against their episode
budget at N = 100. Both resume an interrupted run from their cells under ``data/bench/``.

``BENCHMARKS.md`` opens with where each target of the benchmark issue stands, computed from the
records it renders (:func:`targets_markdown`).
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import OmegaConf

from aiotlib.config import REPO_DIR, code_version, compose, config_hash, method_from, profile_from, scenario_from
from aiotlib.errors import ConfigError
from aiotlib.model.coverage import Layout, device_boxes, evaluate_counts, footprint_bytes, footprints
from aiotlib.model.deployment import atomic_write_text
from aiotlib.model.energy import EnergyModel, window_counts
from aiotlib.model.geometry import EvaluationGrid, Sensor, detection_probability
from aiotlib.model.operation import operate_static_schedule
from aiotlib.rng import derive_rng

DENSE_LIMIT_BYTES = 2**30
#: The kernel is also timed with the footprints computed beforehand where they take at most this much.
CACHED_LIMIT_BYTES = 2**31


def cpu_model(cpuinfo: str | None = None) -> str:
    """The CPU's model name with its family, model and stepping (Linux ``/proc/cpuinfo``, or the
    text ``cpuinfo``), else what ``platform`` knows.

    A VM's model name can be generic ("Intel(R) Xeon(R) Processor"): the numbers tell two hosts
    apart, and with them two records timed on different CPUs (this project's VM of 2026-12-18, a
    slow day, was "Intel(R) Xeon(R) Processor @ 2.00GHz", family 6, model 85, stepping 4).
    """
    if cpuinfo is None:
        try:
            with open("/proc/cpuinfo") as fh:
                cpuinfo = fh.read()
        except OSError:
            cpuinfo = ""
    fields: dict[str, str] = {}
    for line in cpuinfo.splitlines():
        if not line.strip():
            break  # the first processor's block
        key, _, value = line.partition(":")
        fields.setdefault(key.strip(), value.strip())
    name = fields.get("model name")
    if not name:
        return platform.processor() or "unknown CPU"
    numbers = [f"{label} {fields[key]}" for key, label in (("cpu family", "family"), ("model", "model"),
                                                           ("stepping", "stepping")) if fields.get(key)]
    return f"{name} ({', '.join(numbers)})" if numbers else name


def timed(fn: Callable[[], Any], repeat: int) -> tuple[list[float], Any]:
    """Wall times of ``repeat`` calls of ``fn`` and the last call's result (to check, not to recompute)."""
    times, result = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return times, result


#: The machine reference workload: ``log1p(-exp(-r))`` (the footprints' arithmetic, eqs. 2-3) of this
#: many doubles, timed ``REFERENCE_CALLS`` times with every timing that is recorded.
REFERENCE_POINTS = 4_000_000
REFERENCE_CALLS = 15


def simulator_workload() -> Any:
    """The energy simulator on N = 400 devices over 10,000 TTIs (the simulator case of ``make bench``):
    compiled scalar loops and random draws, where slow days of this VM show and numpy's vectorised
    ``exp`` may not (2026-12-17: 0.095 s against 0.049 s on a normal day; the numpy workload, 35 ms)."""
    return operate_static_schedule(np.full(400, 0.1), EnergyModel(0.1, 0.1, 10), 10_000, derive_rng(0, "bench", "sim"))


def machine_reference(calls: int = REFERENCE_CALLS) -> dict[str, Any]:
    """Min and median wall time (s) of two fixed workloads on this machine, now.

    The same code on the same shared VM has run up to three times slower on one day than on
    another; a record that carries this reference says which kind of day it was measured on. A
    higher min than another record's means a slower CPU; a median well above its own min means
    the CPU was throttled or shared. ``min_s``/``median_s``: numpy ``log1p(-exp(-r))``;
    ``simulator_min_s``/``simulator_median_s``: :func:`simulator_workload` (library code: compare
    it between records of the same code version); ``processor``: :func:`cpu_model`.
    """
    if calls < 1:
        raise ValueError(f"calls={calls} must be >= 1")
    r = np.linspace(0.01, 3.0, REFERENCE_POINTS)
    t, _ = timed(lambda: np.log1p(-np.exp(-r)), calls)
    simulator_workload()  # compiled on first use
    ts, _ = timed(simulator_workload, calls)
    return {"min_s": min(t), "median_s": statistics.median(t), "calls": calls, "points": REFERENCE_POINTS,
            "simulator_min_s": min(ts), "simulator_median_s": statistics.median(ts), "processor": cpu_model()}


def merge_references(*refs: dict[str, Any]) -> dict[str, Any]:
    """One reference from several taken in the same run (before and after it): the min of the mins,
    the larger median, the calls added (the simulator's where every reference has it), the
    processors named in order ("A, then B" if the VM changed host during the run)."""
    merged = {"min_s": min(r["min_s"] for r in refs), "median_s": max(r["median_s"] for r in refs),
              "calls": sum(r["calls"] for r in refs), "points": refs[0]["points"]}
    if all("simulator_min_s" in r for r in refs):
        merged["simulator_min_s"] = min(r["simulator_min_s"] for r in refs)
        merged["simulator_median_s"] = max(r["simulator_median_s"] for r in refs)
    processors = list(dict.fromkeys(r["processor"] for r in refs if r.get("processor")))
    if processors:  # more than one: the VM moved to another host during the run
        merged["processor"] = ", then ".join(processors)
    return merged


def reference_line(ref: dict[str, Any] | None, when: str) -> str:
    """The sentence of ``BENCHMARKS.md`` that gives a record's machine reference (``when``: the
    sentence saying when it was timed, given only where it was)."""
    if ref is None:
        return ("Machine reference: not recorded with this timing (a record older than the reference), so "
                "it cannot be told whether the VM was slow that day.")
    simulator = ("; the energy simulator (N = 400, 10,000 TTIs) "
                 f"min {ref['simulator_min_s'] * 1e3:.0f} ms, median {ref['simulator_median_s'] * 1e3:.0f} ms"
                 if "simulator_min_s" in ref else "; the energy simulator: not timed with this reference")
    host = f" on {ref['processor']}" if ref.get("processor") else ""
    return (f"Machine reference, timed with this record{host}: `log1p(-exp(-r))` of {ref['points']:,} doubles, "
            f"min {ref['min_s'] * 1e3:.0f} ms, median {ref['median_s'] * 1e3:.0f} ms over {ref['calls']} calls"
            f"{simulator} (compare it between records before comparing their times; a median well above the min: "
            f"the CPU was throttled or shared; another processor: another host). {when}")


def dense_reference(layout: Layout, counts: np.ndarray, grid: EvaluationGrid) -> np.ndarray:
    """EffCov per window from a dense P x N matrix of log(1 - p): the simple baseline."""
    axis = grid.axis_m()
    px, py = np.meshgrid(axis, axis)
    px, py = px.ravel(), py.ravel()
    cols = []
    for j in range(layout.n_devices):
        p = detection_probability(px - layout.x_m[j], py - layout.y_m[j], layout.orientation_deg[j], layout.sensor)
        with np.errstate(divide="ignore"):
            cols.append(np.maximum(np.log1p(-p), -745.0))
    log_miss = np.stack(cols, axis=1)  # (P, N)
    return 1.0 - np.exp(log_miss @ counts).mean(axis=0)


def bench_layout(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The kernel benchmarks' input for ``n`` devices on 20 x 20 m: positions ``xy`` (2, n) in metres,
    orientations (n,) in degrees, and the sensing counts (n, 10) of 10 windows of 1,000 TTIs under
    duty cycle 0.1, all drawn from the seed of ``n``."""
    g = derive_rng(0, "bench", "layout", n)
    xy = g.random((2, n)) * 20.0
    orient = g.random(n) * 360.0
    counts = window_counts(operate_static_schedule(np.full(n, 0.1), EnergyModel(0.1, 0.1, 10), 10_000, g).sensed, 1000)
    return xy, orient, counts


def kernel_cases(repeat: int, resolutions: list[float]) -> list[dict[str, Any]]:
    rows = []
    for n in (25, 100, 400):
        xy, orient, counts = bench_layout(n)
        for fov in (60.0, 360.0):
            layout = Layout(xy[0], xy[1], orient, Sensor(fov, 3.0, 1.0))
            for h in resolutions:
                grid = EvaluationGrid(20.0, h)
                boxes = device_boxes(layout.x_m, layout.y_m, layout.orientation_deg, layout.sensor, grid)
                updates = int(((boxes[:, 1] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 2])).sum()) * counts.shape[1]
                reps = repeat if grid.n_points * n < 4e8 else 1
                t, computed = timed(lambda: evaluate_counts(layout, counts, grid), reps)
                row = {"n_devices": n, "fov_deg": fov, "resolution_m": h, "points": grid.n_points,
                       "median_s": statistics.median(t), "repeats": reps,
                       "point_updates_per_s": updates / statistics.median(t)}
                ours = computed.window_effective_coverage  # what the checks below compare
                if footprint_bytes(layout, grid) <= CACHED_LIMIT_BYTES:
                    # as an optimiser calls it: the layout's footprints computed once and reused
                    fps = footprints(layout, grid)
                    tc, cached = timed(lambda: evaluate_counts(layout, counts, grid, fps=fps), reps)
                    if not np.array_equal(cached.window_effective_coverage, ours):
                        raise AssertionError(f"cached footprints change the coverage (N={n}, FoV {fov}, h={h})")
                    row["cached_median_s"] = statistics.median(tc)
                    del fps
                # the opt-in float32 arithmetic (precision="float32"), against float64 on the same input
                t32, fast = timed(lambda: evaluate_counts(layout, counts, grid, precision="float32"), reps)
                row["float32_median_s"] = statistics.median(t32)
                row["float32_max_abs_diff"] = float(np.abs(fast.window_effective_coverage - ours).max())
                if grid.n_points * n * 8 * 2 <= DENSE_LIMIT_BYTES:
                    td, ref = timed(lambda: dense_reference(layout, counts, grid), reps)
                    row["dense_median_s"] = statistics.median(td)
                    row["dense_max_abs_diff"] = float(np.abs(ref - ours).max())
                rows.append(row)
    return rows


def warm_up_rl() -> None:
    """A 4-episode RL run, so that a process's first-use costs are not timed as the method's: the RL
    environment's compiled kernels load from numba's cache (about 0.3 s). (With ``method.learner=torch``,
    ``optimize_rl`` imports ``torch._dynamo`` before its clock, ``aiotlib.methods.rl.import_torch_lazy_modules``.)"""
    from aiotlib.methods import METHODS

    warm = compose("optimize", ["method=rl", "scenario.n_devices=4", "method.episodes=4", "method.batch_episodes=2"])
    METHODS["rl"](scenario_from(warm.scenario), method_from(warm.method, 20.0), derive_rng(0, "warm-up"))


#: The methods table's rows on the representative scenario: (label, method, overrides). The LP's
#: candidate set follows a rule (``candidate_spacing_m`` null, README "LP method"): at FoV 60 deg on the
#: paper's region the coarse set, a 2 m lattice with orientations every 60 deg. The rows with overrides
#: time the fine set there, the defaults until 2026-12-24 (1 m lattice, orientations every 30 deg), for
#: the LP and for LP+RL's start (``method.init.*``): "our own slower settings" of the speed target.
METHOD_ROWS: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("grid", "grid", ()),
    ("lp", "lp", ()),
    ("lp, 1 m lattice, 30° step (the former defaults)", "lp", ("method.candidate_spacing_m=1.0",)),
    ("rl", "rl", ()),
    ("lp_rl", "lp_rl", ()),
    ("lp_rl, its LP on the 1 m lattice, 30° step (the former defaults)", "lp_rl", ("method.init.candidate_spacing_m=1.0",)),
    ("decay_greedy", "decay_greedy", ()),
)
#: Each row's coverage: one more optimisation per seed (not timed), evaluated once on this grid (m).
COVERAGE_SEEDS = (0, 1, 2)
COVERAGE_RESOLUTION_M = 0.1


def method_cases(repeat: int, rows: tuple = METHOD_ROWS,
                 coverage_seeds: tuple[int, ...] = COVERAGE_SEEDS) -> tuple[list[dict[str, Any]], dict[str, float]]:
    """Time each row of ``rows`` (label, method, overrides) on the representative scenario (N = 100,
    FoV 60 deg, f_max = 0.1), beside the paper's time of its method, and give the coverage its
    settings reach: the mean, min and max effective coverage at ``COVERAGE_RESOLUTION_M`` over one
    optimisation and one operation run per seed of ``coverage_seeds`` (as the figures evaluate a run),
    so that a faster setting is read beside what it covers."""
    from aiotlib.experiments.optimize import optimize_and_evaluate
    from aiotlib.methods import METHODS

    paper = {k: float(v) for k, v in compose("figures", []).table_configs.runtime.paper_runtime_s.items()}
    warm_up_rl()
    out = []
    for label, name, overrides in rows:
        cfg = compose("optimize", [f"method={name}", "scenario.n_devices=100", "scenario.fov_deg=60",
                                   "scenario.f_max=0.1", *overrides])
        scenario = scenario_from(cfg.scenario)
        method = method_from(cfg.method, scenario.region_m)
        if name == "decay_greedy":  # compile its kernels first (cached on disk after the first run ever)
            METHODS[name](scenario, method, derive_rng(0, "warm-up"))
        t, res = timed(lambda: METHODS[name](scenario, method, derive_rng(0, "bench", label)), repeat)
        row = {"method": label, "median_s": statistics.median(t), "repeats": repeat, "paper_s": paper.get(name),
               "speedup_vs_paper": paper[name] / statistics.median(t) if name in paper else None,
               "breakdown_s": dict(getattr(res, "runtime_breakdown_s", {})), "overrides": list(overrides)}
        if hasattr(res, "report"):
            row["report"] = res.report()
        cov = [optimize_and_evaluate(scenario, method, COVERAGE_RESOLUTION_M, seed, "bench-coverage")
               .coverage.mean_effective_coverage for seed in coverage_seeds]
        if cov:
            row.update(coverage_mean=statistics.mean(cov), coverage_min=min(cov), coverage_max=max(cov),
                       coverage_runs=len(cov), coverage_resolution_m=COVERAGE_RESOLUTION_M)
        out.append(row)
    return out, paper


#: The methods' scaling (paper Sec. IV-E) on the representative scenario (FoV 60 deg, f_max = 0.1): the
#: number of devices N at each method's default grid, and the number of points P of the grid each method
#: optimises on (the LP's rows of a_{i,m}, RL's training grid) at N = 100, through its spacing (m).
SCALING_DEVICES = (25, 100, 400)
SCALING_RESOLUTIONS_M = (1.0, 0.5, 0.25)
SCALING_METHODS = ("grid", "lp", "rl", "lp_rl")
#: The settings that set a method's P (the grid baseline optimises nothing on a grid).
RESOLUTION_KEYS = {"lp": ("method.optimisation_resolution_m",), "rl": ("method.training_resolution_m",),
                   "lp_rl": ("method.training_resolution_m", "method.init.optimisation_resolution_m")}
#: Sec. IV-E's complexities as exponents of N and P: Grid O(N), LP O(PM + NPM), RL O(N_ep N) (P not
#: counted), LP+RL O(NPM + N_ep N). M (candidate configurations) is fixed by the lattice, not by N or P.
PAPER_EXPONENTS = {"grid": {"N": 1.0}, "lp": {"N": 1.0, "P": 1.0}, "rl": {"N": 1.0}, "lp_rl": {"N": 1.0, "P": 1.0}}


#: A scaling point whose first call takes longer than this is timed once (the LP at 0.25 m takes 10-40 s).
SCALING_SLOW_S = 5.0


def timed_unless_slow(fn: Callable[[], Any], repeat: int, slow_s: float = SCALING_SLOW_S) -> list[float]:
    """Wall times of ``repeat`` calls of ``fn``, or of the first alone where it took more than ``slow_s``."""
    first, _ = timed(fn, 1)
    return first if first[0] > slow_s or repeat == 1 else first + timed(fn, repeat - 1)[0]


def method_scaling_cases(repeat: int, methods=SCALING_METHODS, devices=SCALING_DEVICES,
                         resolutions_m=SCALING_RESOLUTIONS_M) -> list[dict[str, Any]]:
    """Median optimisation time of each method vs N (at its default grid) and vs P (N = 100).

    Rows: ``method``, ``axis`` (``"N"`` or ``"P"``), ``n_devices``, ``points`` (the grid the method
    optimises on; ``None`` for grid), ``resolution_m``, ``median_s``, ``repeats`` (``repeat``, or 1
    where the first call took over ``SCALING_SLOW_S``). Pays the RL environment's first use before timing.
    """
    from aiotlib.methods import METHODS

    if any(m in ("rl", "lp_rl") for m in methods):
        warm_up_rl()
    rows = []
    for name in methods:
        cases = [("N", n, None, [f"scenario.n_devices={n}"]) for n in devices]
        if name in RESOLUTION_KEYS:
            cases += [("P", 100, h, ["scenario.n_devices=100", *(f"{k}={h}" for k in RESOLUTION_KEYS[name])])
                      for h in resolutions_m]
        for axis, n, h, overrides in cases:
            cfg = compose("optimize", [f"method={name}", "scenario.fov_deg=60", "scenario.f_max=0.1", *overrides])
            scenario, method = scenario_from(cfg.scenario), method_from(cfg.method, 20.0)
            t = timed_unless_slow(lambda: METHODS[name](scenario, method, derive_rng(0, "bench", "scaling", name)), repeat)
            if h is None and name in RESOLUTION_KEYS:  # the method's default grid
                h = float(OmegaConf.select(cfg, RESOLUTION_KEYS[name][0]))
            rows.append({"method": name, "axis": axis, "n_devices": n, "resolution_m": h,
                         "points": None if h is None else EvaluationGrid(scenario.region_m, h).n_points,
                         "median_s": statistics.median(t), "repeats": len(t)})
    return rows


#: The kernel's scaling cases (FoV 360 deg, 10 windows): N at h = 5 cm, and h (so P) at N = 100.
KERNEL_SCALING_DEVICES = (25, 100, 400)
KERNEL_SCALING_RESOLUTIONS_M = (0.1, 0.05, 0.02, 0.01)


def kernel_scaling_cases(repeat: int, devices=KERNEL_SCALING_DEVICES,
                         resolutions_m=KERNEL_SCALING_RESOLUTIONS_M) -> list[dict[str, Any]]:
    """The coverage kernel (``evaluate_counts``, footprints computed in the call, float64) on the
    layouts of :func:`kernel_cases`: rows ``n_devices``, ``fov_deg``, ``resolution_m``, ``points``,
    ``median_s``, the same keys as ``kernel_cases``'s, so :func:`scaling_series` reads either."""
    rows = []
    cases = [(n, 0.05) for n in devices] + [(100, h) for h in resolutions_m if h != 0.05 or 100 not in devices]
    layouts = {}
    for n, h in cases:
        if n not in layouts:
            xy, orient, counts = bench_layout(n)
            layouts[n] = (Layout(xy[0], xy[1], orient, Sensor(360.0, 3.0, 1.0)), counts)
        layout, counts = layouts[n]
        grid = EvaluationGrid(20.0, h)
        t = timed_unless_slow(lambda: evaluate_counts(layout, counts, grid), repeat)
        rows.append({"n_devices": n, "fov_deg": 360.0, "resolution_m": h, "points": grid.n_points,
                     "median_s": statistics.median(t), "repeats": len(t)})
    return rows


#: Where ``bench scaling`` (and ``make bench``) keep the scaling study (read by :func:`write_markdown`).
SCALING_RECORD = "BENCHMARKS.scaling.json"


def scaling_study(repeat: int) -> dict[str, Any]:
    """Time the kernel's and the methods' scaling, plot ``figures/scaling`` and return the record:
    ``kernel``, ``methods`` (rows), ``fits`` (:func:`scaling_plot`), ``reference``, ``code_version``.
    The kernel is timed here again, not taken from ``make bench``'s kernel table, so that the record
    and its machine reference belong to one run."""
    before = machine_reference()
    kernel = kernel_scaling_cases(repeat)
    methods = method_scaling_cases(repeat)
    reference = merge_references(before, machine_reference())
    fits = scaling_plot(kernel, REPO_DIR / "figures" / "scaling", methods)
    return {"kernel": kernel, "methods": methods, "fits": fits, "repeat": repeat, "reference": reference,
            "code_version": code_version()}


def fitted_exponent(x, y) -> float:
    """Slope of log(y) on log(x) by least squares (``nan`` with fewer than two distinct x)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if np.unique(x).size < 2:
        return float("nan")
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


def scaling_series(kernel: list[dict[str, Any]], methods: list[dict[str, Any]]) -> dict[str, dict[str, list]]:
    """``{axis: {series: [[x, seconds], ...]}}`` for ``axis`` in N, P: the kernel (FoV 360: N at
    h = 5 cm, P at N = 100) and each method of :func:`method_scaling_cases`."""
    series: dict[str, dict[str, list]] = {"N": {}, "P": {}}
    series["N"]["kernel"] = sorted([r["n_devices"], r["median_s"]] for r in kernel
                                   if r["fov_deg"] == 360 and r["resolution_m"] == 0.05)
    series["P"]["kernel"] = sorted([r["points"], r["median_s"]] for r in kernel
                                   if r["fov_deg"] == 360 and r["n_devices"] == 100)
    for r in methods:
        x = r["n_devices"] if r["axis"] == "N" else r["points"]
        series[r["axis"]].setdefault(r["method"], []).append([x, r["median_s"]])
    return {axis: {k: sorted(v) for k, v in s.items() if v} for axis, s in series.items()}


def annotate_ends(ax, ends: list[tuple[float, float, str, str]], min_gap_pt: float = 7.0) -> None:
    """Write each ``(x, y, text, colour)`` just right of its point; a label that would come closer than
    ``min_gap_pt`` points to the one below it (curves that end close together) moves up."""
    to_pt = 72.0 / ax.figure.dpi
    placed = sorted((ax.transData.transform((x, y))[1] * to_pt, x, y, text, color) for x, y, text, color in ends)
    at = [p[0] for p in placed]
    for i in range(1, len(at)):
        at[i] = max(at[i], at[i - 1] + min_gap_pt)
    for (y_pt, x, y, text, color), target in zip(placed, at):
        ax.annotate(text, (x, y), xytext=(4, target - y_pt), textcoords="offset points", va="center", ha="left",
                    fontsize=6, color=color)


def scaling_plot(kernel: list[dict[str, Any]], path_stem, methods: list[dict[str, Any]] | None = None) -> dict[str, Any]:
    """Time vs N and vs P, log-log, for the kernel and (where timed) each method, with the fitted
    exponent at each curve's end and a slope-1 guide (Sec. IV-E's O(N) and O(P)). Returns the fits:
    ``exponent_N``, ``exponent_P`` (the kernel's) and ``methods: {method: {"N": e, "P": e}}``."""
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    from aiotlib.plotting import COLUMN_WIDTH_IN, METHOD_STYLE, journal_style, provenance, save_figure

    series = scaling_series(kernel, methods or [])
    fits: dict[str, Any] = {"methods": {}}
    all_ends: list[list] = []
    with journal_style():
        fig, axes = plt.subplots(1, 2, figsize=(2 * COLUMN_WIDTH_IN, 0.9 * COLUMN_WIDTH_IN))
        for ax, axis, label in ((axes[0], "N", "devices N (kernel: h = 5 cm; methods: default grids)"),
                                (axes[1], "P", "grid points P (N = 100)")):
            ends: list = []
            all_ends.append(ends)
            for name, data in series[axis].items():
                x, y = np.array(data, dtype=float).T
                slope = fitted_exponent(x, y)
                if name == "kernel":
                    fits[f"exponent_{axis}"] = slope
                    style = {"color": "0.3", "marker": "o", "linestyle": "-", "label": "coverage kernel (FoV 360°)"}
                else:
                    fits["methods"].setdefault(name, {})[axis] = slope
                    st = METHOD_STYLE[name]
                    style = {"color": st["color"], "marker": st["marker"], "linestyle": st.get("linestyle", "-"),
                             "fillstyle": st.get("fillstyle", "full"), "label": st["label"]}
                ax.loglog(x, y, **style)
                ends.append((x[-1], y[-1], f"{axis}$^{{{slope:.2f}}}$", style["color"]))
            ax.margins(x=0.15, y=0.1)  # room for the exponents at the curves' ends
            lo, hi = ax.get_xlim()
            ylo, yhi = ax.get_ylim()
            xs = np.array([lo, hi])
            ax.loglog(xs, math.sqrt(ylo * yhi) * xs / math.sqrt(lo * hi), color="0.6", linewidth=0.6,
                      linestyle=(0, (1, 2)), label="slope 1 (Sec. IV-E: O(N), O(P))")
            ax.set_xlim(lo, hi)
            ax.set_ylim(ylo, yhi)
            ax.xaxis.set_minor_formatter(NullFormatter())
            if axis == "N":  # a few device counts: label them, not the decades
                ticks = sorted({n for data in series["N"].values() for n, _ in data})
                ax.set_xticks(ticks, [f"{n:g}" for n in ticks])
            ax.set_xlabel(label)
            ax.set_ylabel("time (s)")
        fig.tight_layout(rect=(0, 0, 1, 0.86))
        fig.canvas.draw()  # the final layout, to place the exponents in points
        for ax, ends in zip(axes, all_ends):
            annotate_ends(ax, ends)
        handles = {}
        for ax in axes:  # one legend for both panels, each series once
            for h, lab in zip(*ax.get_legend_handles_labels()):
                handles.setdefault(lab, h)
        fig.legend(handles.values(), handles.keys(), loc="upper center", ncol=min(len(handles), 4), frameon=False,
                   bbox_to_anchor=(0.5, 1.0), title="labels at the curves' ends: fitted exponents", title_fontsize=6)
        save_figure(fig, path_stem, provenance("bench", "bench", {"figure": "scaling", **{
            k: v for k, v in fits.items() if k != "methods"}}))
        plt.close(fig)
    return fits


def scaling_markdown(record: dict[str, Any] | None, old_kernel_fits: dict[str, float] | None = None) -> list[str]:
    """The scaling section of ``BENCHMARKS.md`` from :data:`SCALING_RECORD` (``bench scaling``): the
    kernel's exponents and each method's time vs N and P with its fitted exponents beside Sec. IV-E's.
    Without a record, the kernel exponents of an older ``BENCHMARKS.json`` (``old_kernel_fits``)."""
    lines = ["", "## Scaling (`figures/scaling.png`)", ""]
    kernel_text = ("The paper's analysis (Sec. IV-E) counts O(P M) for the coverage matrix; the kernel touches only "
                   "sector boxes, so its work grows with N times the points per sector (∝ P at fixed N), not with "
                   "P times N.")
    if record is None:
        if old_kernel_fits is None:
            return lines + ["Not measured yet: `make bench-scaling`."]
        return lines + [f"Coverage kernel (FoV 360°): time ∝ N^{old_kernel_fits['exponent_N']:.2f} at h = 5 cm and "
                        f"∝ P^{old_kernel_fits['exponent_P']:.2f} at N = 100. " + kernel_text, "",
                        "Methods: not measured yet (`make bench-scaling`)."]
    f = record["fits"]
    rows = record["methods"]
    series = scaling_series([], rows)
    lines += [
        f"`make bench-scaling` (also run by `make bench`), {record['repeat']} call(s) per point, one where the first "
        f"took over {SCALING_SLOW_S:g} s (median reported).",
        "",
        f"Coverage kernel (FoV 360°, 10 windows): time ∝ N^{f['exponent_N']:.2f} at h = 5 cm and "
        f"∝ P^{f['exponent_P']:.2f} at N = 100 (h = 10 to 1 cm). " + kernel_text,
        "",
        "Each method on the representative scenario (FoV 60°, f_max = 0.1): vs N at its default grid, and vs the "
        "number of points P of the grid it optimises on at N = 100 (LP: the rows of a_{i,m}, "
        "`method.optimisation_resolution_m`; RL: `method.training_resolution_m`; LP+RL: both). The paper's exponents "
        "come from Sec. IV-E: Grid O(N), LP O(NPM), RL O(N_ep N), LP+RL O(NPM + N_ep N), with M (candidate "
        "configurations) and N_ep (episodes) fixed here. Its analysis leaves out the LP relaxation, which is most "
        "of our LP time; a fitted exponent summarises three points and says nothing where the times do not "
        "follow a power law.",
        "",
        "| method | time vs N (s) | exponent in N | paper | time vs P (s) | exponent in P | paper |",
        "|---|---|---|---|---|---|---|",
    ]

    def cell(points):
        return ", ".join(f"{x:,}: {y:.3g}" for x, y in points) if points else "—"

    for name in dict.fromkeys(r["method"] for r in rows):
        paper = PAPER_EXPONENTS.get(name, {})
        fit = f["methods"].get(name, {})
        exps = [f"{fit[a]:.2f}" if a in fit else "—" for a in ("N", "P")]
        papers = [f"{paper[a]:g}" if a in paper else "not stated" for a in ("N", "P")]
        if name not in RESOLUTION_KEYS:  # a method that optimises on no grid has no P to state
            papers[1] = "— (no grid)"
        lines.append(f"| {name} | {cell(series['N'].get(name))} | {exps[0]} | {papers[0]} | "
                     f"{cell(series['P'].get(name))} | {exps[1]} | {papers[1]} |")
    lines += ["", *provenance_lines(record, "It was timed before and after the study.", "`make bench-scaling`")]
    return lines


#: The benchmark issue's targets: every method of the paper this many times faster than the paper's
#: time on the representative scenario; the kernel case below under ``TARGET_KERNEL_S`` on one core; the
#: paper profile's ``make figures`` within ``TARGET_PAPER_PROFILE_S`` on 2 cores.
TARGET_SPEEDUP = 10.0
#: The kernel case of the target: (N, FoV in degrees, h in metres), 10 windows.
TARGET_KERNEL_CASE = (400, 360.0, 0.01)
TARGET_KERNEL_S = 1.0
TARGET_PAPER_PROFILE_S = 2 * 3600.0


def _status(met: bool) -> str:
    return "met" if met else "**not met**"


def targets_markdown(data: dict[str, Any], sweep: dict[str, Any] | None) -> list[str]:
    """The section of ``BENCHMARKS.md`` that says where each target of the benchmark issue stands,
    computed from the records it renders: the kernel case ``TARGET_KERNEL_CASE`` and the methods table
    of ``make bench`` (``data``), and the measured paper-profile sweep (``sweep``, or None). "At equal or
    better coverage than our own slower settings": a method's row meets the speed target only at a mean
    coverage at least that of each slower row of the same method with overrides (the former LP candidate
    set), and a faster row with overrides (an option) only at its defaults' row's coverage or better."""
    lines = ["", "## Where each target of the benchmark issue stands", "",
             "Computed from the records of this file (each section below says which code and machine it measured).",
             "", "| target | measured | status |", "|---|---|---|"]
    n, fov, h = TARGET_KERNEL_CASE
    case = next((r for r in data["kernel"] if r["n_devices"] == n and r["fov_deg"] == fov
                 and math.isclose(r["resolution_m"], h)), None)
    target = (f"coverage kernel, N = {n}, FoV {fov:g}°, h = {h * 100:g} cm, 10 windows: under "
              f"{TARGET_KERNEL_S:g} s on one core")
    if case is None:
        lines.append(f"| {target} | not in this record | not measured |")
    else:
        variants = [("footprints computed in the call", case["median_s"]),
                    ("cached footprints", case.get("cached_median_s")),
                    ("float32, opt-in", case.get("float32_median_s"))]
        timed_ = [(name, t) for name, t in variants if t is not None]
        met = [name for name, t in timed_ if t < TARGET_KERNEL_S]
        status = _status(bool(met)) + (f" with {', '.join(met)} only" if met and len(met) < len(timed_) else "")
        lines.append(f"| {target} | {'; '.join(f'{name}: {t:.2f} s' for name, t in timed_)} | {status} |")
    rows = {r["method"]: r for r in data["methods"]}
    variants: dict[str, list[dict[str, Any]]] = {}  # the rows with overrides of each method's row
    for r in data["methods"]:
        base = r["method"].split(",")[0]
        if r["method"] != base and base in rows:
            variants.setdefault(base, []).append(r)
    for r in data["methods"]:
        if r.get("paper_s") is None or r.get("speedup_vs_paper") is None:
            continue  # not a method of the paper
        base = r["method"].split(",")[0]
        fast = r["speedup_vs_paper"] >= TARGET_SPEEDUP
        measured = f"{r['median_s']:.3g} s against {r['paper_s']:g} s: {r['speedup_vs_paper']:.1f}×"
        if r["method"] == base or base not in rows:
            slower = [v for v in variants.get(base, []) if v["median_s"] > r["median_s"]]
            target = f"{base}: at least {TARGET_SPEEDUP:g}× faster than the paper"
            if not slower:
                lines.append(f"| {target} | {measured} | {_status(fast)} |")
                continue
            # "at equal or better coverage than our own slower settings": its slower variants' rows
            target += ", at the coverage of our slower settings or better"
            own, others = r.get("coverage_mean"), [v.get("coverage_mean") for v in slower]
            if own is None or None in others:
                lines.append(f"| {target} | {measured}; coverage not measured | not measured |")
                continue
            measured += "; mean coverage " + f"{own:.4f} against " + ", ".join(
                f"{v['coverage_mean']:.4f} ({v['method'].split(', ', 1)[1]}, {v['median_s']:.3g} s)" for v in slower)
            lines.append(f"| {target} | {measured} | {_status(fast and all(own >= c for c in others))} |")
            continue
        if r["median_s"] > rows[base]["median_s"]:
            continue  # a slower variant: the reference of its method's row above
        default, option = rows[base].get("coverage_mean"), r.get("coverage_mean")
        target = f"{r['method']} (an option): at least {TARGET_SPEEDUP:g}×, at the defaults' coverage or better"
        if default is None or option is None:
            lines.append(f"| {target} | {measured}; coverage not measured | not measured |")
            continue
        measured += f"; mean coverage {option:.4f} against the defaults' {default:.4f}"
        lines.append(f"| {target} | {measured} | {_status(fast and option >= default)} |")
    target = f"the paper profile's `make figures` within {TARGET_PAPER_PROFILE_S / 3600:g} h on 2 cores"
    if sweep is None or sweep.get("profile") != "paper" or sweep.get("total_wall_s") is None:
        lines.append(f"| {target} | no measured paper-profile sweep with its driver recorded | not measured |")
    else:
        total = sweep["total_wall_s"]
        lines.append(f"| {target} | {int(total // 3600)} h {round(total % 3600 / 60):.0f} min, sweep and driver, "
                     f"{sweep.get('processes', '?')} processes (the measured sweep below) | "
                     f"{_status(total <= TARGET_PAPER_PROFILE_S)} |")
    return lines


def write_markdown(data: dict[str, Any]) -> str:
    m = data["machine"]
    sweep_path = REPO_DIR / SWEEP_RECORD
    sweep = json.loads(sweep_path.read_text()) if sweep_path.exists() else None  # the targets and its own section
    lines = [
        "# Benchmarks",
        "",
        f"Generated by `make bench` on {m['machine']} ({m['processor']}, {m['cores']} cores), "
        f"Python {m['python']}, numpy {m['numpy']}. Medians over repeats; one core (no parallelism). "
        "The paper's times are MATLAB R2023a on an i7-12700H laptop (Sec. V-D), so ratios compare orders of magnitude.",
        *targets_markdown(data, sweep),
        "",
        "## Methods on the representative scenario (N = 100, FoV 60°, f_max = 0.1)",
        "",
        "`decay_greedy` is this project's method (not in the paper).",
        "",
        *provenance_lines(data, "It was timed at the start and at the end of the run.", "`make bench`"),
        "",
        "`coverage`: mean effective coverage (min-max) of the row's settings over one more optimisation and "
        "one operation run per seed (not timed), evaluated on a grid of the spacing given; — in a record from "
        "before it was measured.",
        "",
        "| method | ours (s) | paper (s) | paper / ours | coverage | where the time goes (s) |",
        "|---|---|---|---|---|---|",
    ]
    for r in data["methods"]:
        brk = ", ".join(f"{k} {v:.3f}" for k, v in r["breakdown_s"].items()) or "—"
        paper = "—" if r["paper_s"] is None else f"{r['paper_s']:.3f}"
        ratio = "—" if r["speedup_vs_paper"] is None else f"{r['speedup_vs_paper']:.1f}×"
        cov = "—"
        if "coverage_mean" in r:
            cov = (f"{r['coverage_mean']:.4f} ({r['coverage_min']:.4f}-{r['coverage_max']:.4f}; "
                   f"{r['coverage_runs']} runs, h = {r['coverage_resolution_m'] * 100:g} cm)")
        lines.append(f"| {r['method']} | {r['median_s']:.4f} | {paper} | {ratio} | {cov} | {brk} |")
    lines += [
        "",
        f"Energy simulator, N = 400, T = 10,000 TTIs: {data['simulator_median_s']:.3f} s.",
        "",
        "## Effective-coverage kernel (10 windows)",
        "",
        "`ours`: `evaluate_counts` from the layout (footprints computed inside); `cached footprints`: the "
        "same call with the layout's footprints computed beforehand, as the optimisers and the Monte Carlo "
        "runs of one deployment reuse them (same numbers, checked); point-updates/s is for `ours`; "
        "`float32`: the same call with `precision=\"float32\"` (opt-in; float32 footprints, each tile's sums "
        f"one BLAS product, BLAS threads: {m.get('blas_threads', 'not recorded')}) and its largest difference "
        "from `ours` over the windows; `max abs diff`: the dense numpy reference against `ours`.",
        "",
        "| N | FoV | h (m) | points | ours (s) | cached footprints (s) | float32 (s) | float32 diff | "
        "point-updates/s | dense numpy (s) | max abs diff |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in data["kernel"]:
        dense = f"{r['dense_median_s']:.3f}" if "dense_median_s" in r else "— (matrix > 1 GiB)"
        diff = f"{r['dense_max_abs_diff']:.1e}" if "dense_max_abs_diff" in r else "—"
        cached = f"{r['cached_median_s']:.4f}" if "cached_median_s" in r else "—"
        f32 = f"{r['float32_median_s']:.4f}" if "float32_median_s" in r else "—"
        f32_diff = f"{r['float32_max_abs_diff']:.1e}" if "float32_max_abs_diff" in r else "—"
        lines.append(f"| {r['n_devices']} | {r['fov_deg']:g}° | {r['resolution_m']} | {r['points']:,} | "
                     f"{r['median_s']:.4f} | {cached} | {f32} | {f32_diff} | {r['point_updates_per_s']:.2e} | "
                     f"{dense} | {diff} |")
    scaling = REPO_DIR / SCALING_RECORD
    lines += scaling_markdown(json.loads(scaling.read_text()) if scaling.exists() else None, data.get("scaling"))
    figures_record = REPO_DIR / FIGURES_RECORD
    if figures_record.exists():
        lines += figures_markdown(json.loads(figures_record.read_text()))
    if sweep is not None:
        lines += sweep_markdown(sweep)
    candidates = REPO_DIR / CANDIDATES_RECORD
    if candidates.exists():
        lines += candidates_markdown(json.loads(candidates.read_text()))
    budget = REPO_DIR / BUDGET_RECORD
    if budget.exists():
        lines += budget_markdown(json.loads(budget.read_text()))
    estimate = REPO_DIR / ESTIMATE_RECORD
    if estimate.exists():
        lines += estimate_markdown(json.loads(estimate.read_text()))
    return "\n".join(lines) + "\n"


def render_benchmarks() -> str | None:
    """``BENCHMARKS.md`` as :func:`write_markdown` renders it now from the last ``make bench``
    (``BENCHMARKS.json``) and the records beside it, timing nothing; None without a ``BENCHMARKS.json``.
    Each section's code line compares its record's code version with the code of this call, so the
    committed file is re-rendered after every change of the library (``make bench-render``, tested)."""
    data_path = REPO_DIR / "BENCHMARKS.json"
    if not data_path.exists():
        return None
    return write_markdown(json.loads(data_path.read_text()))


def keep_record(name: str, record: dict[str, Any]) -> str:
    """Write a timing record (``BENCHMARKS.<what>.json``, read by :func:`write_markdown`) and rewrite
    ``BENCHMARKS.md`` from the last ``make bench`` (``BENCHMARKS.json``) and the records beside it,
    timing nothing, so that the new record shows at once; returns what was done."""
    atomic_write_text(REPO_DIR / name, json.dumps(record, indent=1) + "\n")
    text = render_benchmarks()
    if text is None:
        return f"recorded in {name}; BENCHMARKS.md not written (no BENCHMARKS.json yet): `make bench` writes both"
    atomic_write_text(REPO_DIR / "BENCHMARKS.md", text)
    return f"recorded in {name}; BENCHMARKS.md re-rendered with it (the other sections as the last `make bench` measured them)"


#: Where ``bench estimate`` (``make bench-paper``) keeps its estimate (read by :func:`write_markdown`).
ESTIMATE_RECORD = "BENCHMARKS.estimate.json"

#: Where ``bench figures-time`` keeps its measurement (read by :func:`write_markdown`).
FIGURES_RECORD = "BENCHMARKS.figures.json"


def figures_markdown(record: dict[str, Any]) -> list[str]:
    """The section of ``BENCHMARKS.md`` on a timed ``make figures`` (``bench figures-time``)."""
    lines = [
        "",
        f"## `make figures PROFILE={record['profile']}`: measured",
        "",
        f"Every figure, table and notebook of the `{record['profile']}` profile from an empty results folder "
        f"(nothing cached), one process: **{record['wall_s'] / 60:.1f} min** wall.",
        "",
        *provenance_lines(record, "It was timed before and after the run.", "`make bench-figures`"),
    ]
    return lines


def time_figures(profile: str, figures_dir: Path | None = None, overrides: tuple[str, ...] = ()) -> dict[str, Any]:
    """Run ``run_figures profile=PROFILE [overrides]`` in a fresh process with an empty temporary
    results folder (so every part is computed) and return its wall time. The figures go to
    ``figures_dir`` (default: a temporary folder, so the repository's figures are left as they are)."""
    import subprocess
    import tempfile

    reference = machine_reference()
    with tempfile.TemporaryDirectory(prefix="aiot-figures-time-") as tmp:
        out = Path(tmp) / "figures" if figures_dir is None else figures_dir
        cmd = [sys.executable, "-m", "aiotlib.experiments.run_figures", f"profile={profile}",
               f"paths.data_dir={Path(tmp) / 'data'}", f"paths.figures_dir={out}", *overrides]
        t0 = time.perf_counter()
        done = subprocess.run(cmd, cwd=REPO_DIR)
        wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise RuntimeError(f"run_figures profile={profile} failed (exit {done.returncode}); nothing recorded")
    return {"profile": profile, "wall_s": wall, "code_version": code_version(), "overrides": list(overrides),
            "reference": merge_references(reference, machine_reference())}


def figures_time_main(argv: list[str]) -> int:
    """``bench figures-time [--profile quick]``: time the profile's ``make figures`` from scratch and
    keep it in ``BENCHMARKS.figures.json`` and re-render ``BENCHMARKS.md`` with it."""
    parser = argparse.ArgumentParser(prog="python -m aiotlib.experiments.bench figures-time")
    parser.add_argument("--profile", default="quick")
    parser.add_argument("--figures-dir", default=None,
                        help="where the timed run writes its figures (default: a temporary folder, the "
                             "repository's figures/ left as they are; 'figures' regenerates them while timing)")
    args = parser.parse_args(argv)
    record = time_figures(args.profile, None if args.figures_dir is None else Path(args.figures_dir).resolve())
    print(f"make figures PROFILE={args.profile}: {record['wall_s'] / 60:.1f} min; " + keep_record(FIGURES_RECORD, record))
    return 0


#: Where ``bench sweep-times DIR --record`` keeps a measured multirun (read by :func:`write_markdown`).
SWEEP_RECORD = "BENCHMARKS.sweep.json"


def sweep_markdown(record: dict[str, Any]) -> list[str]:
    """The section of ``BENCHMARKS.md`` on a measured sweep (``bench sweep-times DIR --record``)."""
    lines = [
        "",
        f"## `{record.get('profile', '?')}` profile: measured",
        "",
        f"A multirun's own record (`{record['sweep_dir']}`, {record['parts']} parts in {record['processes']} "
        f"processes): sweep wall time **{record['wall_s'] / 60:.1f} min**, sum of part times "
        f"{record['sum_s'] / 60:.1f} min; the longest part {record['longest_part']['figure']} "
        f"{record['longest_part']['part']}, {record['longest_part']['seconds']:.0f} s.",
    ]
    if record.get("total_wall_s") is not None:
        lines.append("")
        lines.append(f"The whole command, `{record.get('command', '?')}`, sweep and driver (remaining figures, "
                     f"tables, notebooks): **{record['total_wall_s'] / 60:.1f} min** wall.")
    lines += ["", "| figure | wall (min) | part time (min) |", "|---|---|---|"]
    walls = record.get("wall_by_figure_s", {})
    for figure, seconds in sorted(record["sum_by_figure_s"].items(), key=lambda kv: -kv[1]):
        wall = f"{walls[figure] / 60:.1f}" if figure in walls else "—"
        lines.append(f"| {figure} | {wall} | {seconds / 60:.1f} |")
    lines += ["", *provenance_lines(record, "It was timed when the record was kept, after the sweep.",
                                    "the sweep and `bench sweep-times DIR --record`")]
    return lines


def estimate_profile(profile: str, figures: list[str], stride: int, progress: bool = True,
                     overrides: list[str] | None = None) -> dict[str, Any]:
    """Time every ``stride``-th part of each figure under ``profile``; scale to all parts.

    Each sampled part is computed into the figure's results store (as a sweep shard would write
    it), so the work counts towards the real sweep: ``make sweep`` / ``make figures`` later skip
    those parts. A sampled part that is already in the store is not recomputed and not timed
    (``skipped``); the estimate scales the timed parts by ``parts / timed``. The machine reference
    is timed just before the first timed part and after the last (``reference``, merged); it is
    ``None`` when no part was timed, so that an estimate of nothing costs no reference either.
    """
    from tqdm import tqdm

    from aiotlib.experiments.common import results_store
    from aiotlib.experiments.run_figures import FIGURES
    from aiotlib.experiments.store import compute_parts

    cfg = compose("figures", [f"profile={profile}", *(overrides or [])])
    rows, before = [], None
    for name in figures:
        module = FIGURES[name]
        module.validate(cfg)
        params = module.part_params(cfg)
        ids = list(params)
        store = results_store(module, cfg)
        sample, timed_ids, times, skipped = ids[::stride], [], [], []
        for pid in tqdm(sample, desc=f"estimate {name} [{profile}]", unit="part", disable=not progress):
            if store.part_path(pid).exists():
                skipped.append(pid)
                continue
            if before is None:
                before = machine_reference()
            t0 = time.perf_counter()
            compute_parts(store, ids, lambda p: module.compute_part(cfg, *params[p]), progress=False,
                          only=[pid], assemble=False)
            times.append(time.perf_counter() - t0)
            timed_ids.append(pid)
        rows.append({"figure": name, "parts": len(ids), "sampled": timed_ids, "sampled_s": times,
                     "skipped": skipped,  # the results folder below the data folder (no path of this machine)
                     "store": f"{store.folder.parent.name}/{store.folder.name}",
                     "estimate_s": sum(times) * len(ids) / len(times) if times else float("nan")})
    reference = None if before is None else merge_references(before, machine_reference())
    return {"profile": profile, "stride": stride, "figures": rows, "code_version": code_version(),
            "total_estimate_s": sum(r["estimate_s"] for r in rows), "reference": reference}


def estimate_markdown(est: dict[str, Any]) -> list[str]:
    lines = [
        "",
        f"## `{est['profile']}` profile: estimated from a measured fraction",
        "",
        f"`make bench-paper` computed every {est['stride']}-th part (scenario) of each figure below in one "
        "process, timed each, and scaled the sum by parts / sampled parts. One process on one core; "
        "`make sweep JOBS=k` divides the wall time by about k. "
        + ("The sampled parts were timed in a temporary results store (`--fresh`) and discarded."
           if est.get("fresh") else
           "The sampled parts are kept in the figure's results store, so a later sweep of the same code "
           "and config skips them."),
        "",
        "| figure | parts | sampled | sampled time (s) | estimate, all parts (h) |",
        "|---|---|---|---|---|",
    ]
    for r in est["figures"]:
        lines.append(f"| {r['figure']} | {r['parts']} | {len(r['sampled'])} | {sum(r['sampled_s']):.0f} | "
                     f"{r['estimate_s'] / 3600:.2f} |")
    lines += ["", f"Total of these figures: about {est['total_estimate_s'] / 3600:.1f} h in one process.",
              "", reference_line(est.get("reference"), "It was timed before and after the estimate."),
              "", code_line(est.get("code_version"), "Timed", "`make bench-paper`")]
    return lines


# ----------------------------------------------------------------------------------------------
# The candidate-set study (make bench-candidates): the LP's coarse candidate set against its fine one
# ----------------------------------------------------------------------------------------------

#: Where ``bench candidates`` (``make bench-candidates``) keeps its study (read by :func:`write_markdown`).
CANDIDATES_RECORD = "BENCHMARKS.candidates.json"
#: The two candidate sets of the LP's rule (README "LP method", "The candidate set") as overrides of
#: each method's LP, so that the study does not depend on which one the rule picks: the coarse set, a
#: 2 m lattice with one orientation per FoV (``{fov}``: the scenario's FoV in degrees), and the fine
#: set, a 1 m lattice with orientations every FoV / 2 (the defaults until 2026-12-24).
COARSE_CANDIDATES: dict[str, tuple[str, ...]] = {
    "lp": ("method.candidate_spacing_m=2.0", "method.orientation_step_deg={fov}"),
    "lp_rl": ("method.init.candidate_spacing_m=2.0", "method.init.orientation_step_deg={fov}"),
}
FINE_CANDIDATES: dict[str, tuple[str, ...]] = {
    "lp": ("method.candidate_spacing_m=1.0",),
    "lp_rl": ("method.init.candidate_spacing_m=1.0",),
}
CANDIDATE_SETTINGS = {"fine": FINE_CANDIDATES, "coarse": COARSE_CANDIDATES}
#: Each method's random keys (those of the README's studies, which the study therefore reproduces).
CANDIDATE_KEYS = {"lp": "lpset", "lp_rl": "lprlset"}
CANDIDATE_SEEDS = (0, 1)
#: A scenario's coverage change beyond this margin counts as lower or higher in the summary.
CANDIDATE_MARGIN = 0.005
#: The paper's representative scenario in the study's grid: (FoV in degrees, f_max, density); N = 100.
REPRESENTATIVE_SCENARIO = (60.0, 0.1, 0.25)


def candidate_scenarios(profile: str = "quick") -> list[tuple[float, float, float]]:
    """(FoV, f_max, density) of every part of ``profile``'s coverage figure (81 for ``quick``)."""
    from aiotlib.experiments import coverage_vs_density

    return list(coverage_vs_density.part_params(compose("figures", [f"profile={profile}"])).values())


def candidate_cell(method_name: str, setting: str, fov_deg: float, f_max: float, density: float, seed: int,
                   resolution_m: float = COVERAGE_RESOLUTION_M) -> dict[str, Any]:
    """One cell of the study: ``method_name`` ("lp" or "lp_rl") with the fine (``setting="fine"``,
    :data:`FINE_CANDIDATES`) or the coarse candidate set (``"coarse"``, :data:`COARSE_CANDIDATES`) on one scenario, optimised with
    ``seed`` and evaluated once at ``resolution_m`` from empty batteries (the operation's draws depend
    on the seed and density only, so both settings of a scenario see the same). A set with fewer
    candidates M than devices N, which the LP refuses, is not run (``refused``)."""
    from aiotlib.experiments.optimize import optimize_and_evaluate
    from aiotlib.methods.lp import candidate_set, relaxation_size

    if setting not in CANDIDATE_SETTINGS:
        raise ValueError(f"setting={setting!r} must be 'fine' or 'coarse'")
    extra = [o.format(fov=f"{fov_deg:g}") for o in CANDIDATE_SETTINGS[setting][method_name]]
    cfg = compose("optimize", [f"method={method_name}", f"scenario.density={density}", f"scenario.fov_deg={fov_deg}",
                               f"scenario.f_max={f_max}", *extra])
    scenario = scenario_from(cfg.scenario)
    method = method_from(cfg.method, scenario.region_m)
    lp = method_from(method.init, scenario.region_m) if hasattr(method, "init") else method  # LP+RL's LP start
    _, m, _, _ = relaxation_size(scenario, *candidate_set(scenario, lp), lp.optimisation_resolution_m)  # M, not built
    cell = {"method": method_name, "setting": setting, "fov_deg": float(fov_deg), "f_max": float(f_max),
            "density": float(density), "seed": int(seed), "n_devices": scenario.devices, "candidates": m}
    if m < scenario.devices:
        return {**cell, "refused": True}
    out = optimize_and_evaluate(scenario, method, resolution_m, seed, CANDIDATE_KEYS[method_name], density)
    return {**cell, "refused": False, "coverage": out.coverage.mean_effective_coverage, "runtime_s": out.runtime_s}


def candidate_summary(cells: list[dict[str, Any]], margin: float = CANDIDATE_MARGIN,
                      representative: tuple[float, float, float] = REPRESENTATIVE_SCENARIO) -> dict[str, dict[str, Any]]:
    """Per method: the scenarios where both settings ran (each setting's mean over the seeds), those
    refused, the coverage change (coarse minus fine) per scenario as mean, min and max, how many
    changes are below ``-margin`` and above ``margin``, the median of the time ratios coarse / fine,
    and both settings' coverage and time at ``representative`` (None where it was not run)."""
    out: dict[str, dict[str, Any]] = {}
    for name in sorted({c["method"] for c in cells}):
        by: dict[tuple, dict[str, list]] = {}
        for c in cells:
            if c["method"] == name:
                by.setdefault((c["fov_deg"], c["f_max"], c["density"]), {"fine": [], "coarse": []})[c["setting"]].append(c)
        refused = {k for k, d in by.items() if any(c["refused"] for s in d.values() for c in s)}
        changes, ratios, rep = [], [], None
        for key, d in sorted(by.items()):
            if key in refused or not d["fine"] or not d["coarse"]:
                continue
            cov = {s: statistics.fmean(c["coverage"] for c in d[s]) for s in d}
            sec = {s: statistics.fmean(c["runtime_s"] for c in d[s]) for s in d}
            changes.append(cov["coarse"] - cov["fine"])
            ratios.append(sec["coarse"] / sec["fine"])
            if key == tuple(float(v) for v in representative):
                rep = {"coverage": cov, "runtime_s": sec, "runs": len(d["fine"])}
        out[name] = {"compared": len(changes), "refused": len(refused),
                     "mean_change": statistics.fmean(changes) if changes else None,
                     "min_change": min(changes, default=None), "max_change": max(changes, default=None),
                     "lower": sum(c < -margin for c in changes), "higher": sum(c > margin for c in changes),
                     "margin": margin, "median_time_ratio": statistics.median(ratios) if ratios else None,
                     "representative": rep}
    return out


def candidate_study(methods: tuple[str, ...] = ("lp", "lp_rl"), seeds: tuple[int, ...] = CANDIDATE_SEEDS,
                    resolution_m: float = COVERAGE_RESOLUTION_M, profile: str = "quick",
                    scenarios: list[tuple[float, float, float]] | None = None, partial: Path | None = None,
                    progress: bool = True) -> dict[str, Any]:
    """Every cell of ``methods`` x ``scenarios`` (default: ``profile``'s coverage grid) x ``seeds`` x both
    settings, in one process, and the :func:`candidate_summary`; resumable from ``partial``
    (:func:`resumable_cells`)."""
    scenarios = candidate_scenarios(profile) if scenarios is None else [tuple(map(float, s)) for s in scenarios]
    todo = [(name, setting, *s, int(seed)) for name in methods for s in scenarios for seed in seeds
            for setting in CANDIDATE_SETTINGS]
    cells = resumable_cells(todo, lambda key: candidate_cell(*key, resolution_m=resolution_m), partial,
                            ("method", "setting", "fov_deg", "f_max", "density", "seed"), "candidate study",
                            progress, warm_up=warm_up_rl if "lp_rl" in methods else None)
    return {"cells": cells, "summary": candidate_summary(cells), "methods": list(methods), "seeds": list(seeds),
            "scenarios": len(scenarios), "profile": profile, "resolution_m": resolution_m,
            "coarse": {k: list(COARSE_CANDIDATES[k]) for k in methods},
            "fine": {k: list(FINE_CANDIDATES[k]) for k in methods},
            "code_version": code_version()}


def resumable_cells(todo: list[tuple], cell: Callable[[tuple], dict[str, Any]], partial: Path | None,
                    key_fields: tuple[str, ...], desc: str, progress: bool = True,
                    warm_up: Callable[[], None] | None = None) -> list[dict[str, Any]]:
    """``cell(key)`` for every key of ``todo``, in order, with a progress bar. With ``partial`` (a
    JSON-lines file), each finished cell is appended there at once, and a rerun with the same file
    skips the cells it holds (a cell's key is its ``key_fields``, in order), so an interrupted study
    resumes where it stopped; a torn last line is recomputed. ``warm_up`` runs once before the first
    cell computed, so that a process's first-use costs are not timed as a cell's."""
    from tqdm import tqdm

    done: dict[tuple, dict[str, Any]] = {}
    if partial is not None and partial.exists():
        for line in partial.read_text().splitlines():
            try:
                c = json.loads(line)
            except json.JSONDecodeError:  # the line being written when the study was stopped
                continue
            done[tuple(c[f] for f in key_fields)] = c
    if warm_up is not None and any(key not in done for key in todo):
        warm_up()
    sink = None
    if partial is not None:
        partial.parent.mkdir(parents=True, exist_ok=True)
        sink = partial.open("a")
    try:
        for key in tqdm(todo, desc=desc, unit="cell", disable=not progress):
            if key not in done:
                done[key] = cell(key)
                if sink is not None:
                    sink.write(json.dumps(done[key]) + "\n")
                    sink.flush()
    finally:
        if sink is not None:
            sink.close()
    return [done[key] for key in todo]


def candidates_markdown(record: dict[str, Any]) -> list[str]:
    """The section of ``BENCHMARKS.md`` for :data:`CANDIDATES_RECORD` (``make bench-candidates``)."""
    seeds = ", ".join(str(s) for s in record["seeds"])
    lines = [
        "",
        "## The coarse LP candidate set over the coverage grid (`make bench-candidates`)",
        "",
        f"The LP method and LP+RL with the fine LP candidate set (1 m lattice, orientations every FoV/2: the defaults "
        f"until 2026-12-24, and the candidate-set rule's choice at FoV 180° and 360° on the paper's region) and "
        f"with the coarse set (2 m lattice, one orientation per FoV: the rule's choice at FoV 60°; for LP+RL its LP "
        f"start), on the "
        f"{record['scenarios']} scenarios of the `{record['profile']}` profile's coverage figure, each optimised "
        f"with seeds {seeds} and evaluated once at h = {record['resolution_m'] * 100:g} cm from empty batteries, "
        "both settings on the same operation draws, in one process. "
        "A change is a scenario's coverage with the coarse set minus the fine set's (means over the seeds); "
        "a scenario where the coarse set has fewer candidates than devices is not run (the LP refuses it).",
        "",
        *provenance_lines(record, "It was timed before and after the study.", "`make bench-candidates`"),
        "",
        "| method | scenarios compared | not run (M < N) | coverage change: mean (min … max) | "
        "lower / higher by more than the margin | time coarse / fine (median) | "
        "N = 100, FoV 60°, f_max = 0.1: fine → coarse |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, s in record["summary"].items():
        if not s["compared"]:
            lines.append(f"| {name} | 0 | {s['refused']} | — | — | — | — |")
            continue
        rep = s["representative"]
        rep_text = "—" if rep is None else (
            f"{rep['coverage']['fine']:.4f} in {rep['runtime_s']['fine']:.2f} s → "
            f"{rep['coverage']['coarse']:.4f} in {rep['runtime_s']['coarse']:.2f} s ({rep['runs']} runs each)")
        lines.append(f"| {name} | {s['compared']} | {s['refused']} | {s['mean_change']:+.4f} "
                     f"({s['min_change']:+.4f} … {s['max_change']:+.4f}) | {s['lower']} / {s['higher']} "
                     f"(margin {s['margin']:g}) | {s['median_time_ratio']:.2f} | {rep_text} |")
    return lines


def candidates_main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m aiotlib.experiments.bench candidates",
                                     description="The LP's coarse candidate set against its fine one over a profile's "
                                                 f"coverage grid -> {CANDIDATES_RECORD} and BENCHMARKS.md (resumable).")
    parser.add_argument("--methods", nargs="+", default=["lp", "lp_rl"], choices=sorted(COARSE_CANDIDATES))
    parser.add_argument("--seeds", type=int, nargs="+", default=list(CANDIDATE_SEEDS))
    parser.add_argument("--profile", default="quick", help="whose coverage grid (scenarios) the study runs")
    parser.add_argument("--resolution-m", type=float, default=COVERAGE_RESOLUTION_M, help="evaluation grid (m)")
    args = parser.parse_args(argv)
    if min(args.seeds) < 0:
        parser.error(f"--seeds: {min(args.seeds)} is negative; seeds are integers >= 0")
    try:  # before any work: the grid of scenarios, and an evaluation grid that divides the region
        candidate_scenarios(args.profile)
        cfg = compose("optimize", [f"profile.resolution_m={args.resolution_m}"])
        profile_from(cfg.profile, scenario_from(cfg.scenario).region_m, sweep=False)
    except ConfigError as exc:
        parser.error(str(exc).replace("profile.resolution_m=", "--resolution-m=", 1))
    settings = {"methods": args.methods, "seeds": args.seeds, "profile": args.profile, "resolution_m": args.resolution_m}
    return keep_resumable_study("candidates", settings, CANDIDATES_RECORD, lambda partial: candidate_study(
        tuple(args.methods), tuple(args.seeds), args.resolution_m, args.profile, partial=partial))


def keep_resumable_study(name: str, settings: dict[str, Any], record_name: str,
                         study: Callable[[Path], dict[str, Any]]) -> int:
    """Run ``study(partial)`` between two machine references and keep its record as ``record_name``.
    Its finished cells wait in ``data/bench/<name>-<hash of settings and the code version>.jsonl``
    (git-ignored), so the same command resumes an interrupted run; the file goes once the record is kept."""
    key = config_hash({**settings, "code_version": code_version()})
    partial = REPO_DIR / "data" / "bench" / f"{name}-{key}.jsonl"
    before = machine_reference()
    record = study(partial)
    record["reference"] = merge_references(before, machine_reference())
    print(keep_record(record_name, record))
    partial.unlink()
    return 0


# ----------------------------------------------------------------------------------------------
# The episode-budget study (make bench-budget): RL's and LP+RL's coverage and time against episodes
# ----------------------------------------------------------------------------------------------

#: Where ``bench budget`` (``make bench-budget``) keeps its study (read by :func:`write_markdown`).
BUDGET_RECORD = "BENCHMARKS.budget.json"
#: Training budgets (episodes; multiples of the default 16 episodes per gradient step). 0 is the start.
BUDGET_EPISODES = (0, 16, 48, 96, 192, 480, 960)
BUDGET_SEEDS = (0, 1, 2, 3, 4)
#: (FoV in degrees, f_max) at density 0.25 (N = 100 on 20 x 20 m): the representative scenario first.
BUDGET_SCENARIOS = tuple((fov, f_max) for fov in (60.0, 180.0, 360.0) for f_max in (0.1, 0.01, 0.001))
BUDGET_DENSITY = 0.25
#: Operation runs over which a deployment's training objective is averaged.
BUDGET_OBJECTIVE_RUNS = 20


def training_objective(deployment, method, scenario, seed: int, runs: int = BUDGET_OBJECTIVE_RUNS) -> dict[str, float]:
    """What the policy is trained on, for one fixed deployment: the discounted return of eq. (11) read
    per window (``Σ_w γ^w [(1 − mean_j n_j(w)/W) + μ EffCov(w)]``), its mean ``EffCov`` and mean energy
    term, averaged over ``runs`` operations of ``method.training_horizon_s`` from empty batteries on the
    ``method.training_resolution_m`` grid: the episode of ``aiotlib.methods.rl.run_episodes`` with every
    action at the deployment's own configuration. Only ``reward_step: window`` (the default)."""
    import dataclasses

    from aiotlib.config import evaluation_grid
    from aiotlib.methods.rl import discounted_return
    from aiotlib.model.operation import simulate_counts

    if method.reward_step != "window":
        raise ConfigError(f"method.reward_step={method.reward_step!r}: the budget study scores the window reading only")
    dep = dataclasses.replace(deployment, horizon_tti=int(round(method.training_horizon_s / scenario.tti_s)))
    grid = evaluation_grid(dep.region_m, method.training_resolution_m, "method.training_resolution_m")
    fps = footprints(dep.layout, grid)
    returns, coverage, energy = [], [], []
    for run in range(runs):
        counts, requests = simulate_counts(dep, derive_rng(seed, "budget-objective", run), phase_mode=method.phase,
                                           with_requests=True)
        cov = evaluate_counts(dep.layout, counts, grid, fps=fps, requests=requests).window_effective_coverage
        term = 1.0 - counts.mean(axis=0) / dep.window_tti
        returns.append(float(discounted_return(term, cov, method.mu, method.gamma)))
        coverage.append(float(cov.mean()))
        energy.append(float(term.mean()))
    return {"objective": statistics.fmean(returns), "objective_coverage": statistics.fmean(coverage),
            "objective_energy": statistics.fmean(energy)}


def layout_key(deployment) -> str:
    """A short hash of a deployment's positions, orientations and duty cycles (equal iff identical)."""
    import hashlib

    parts = (deployment.x_m, deployment.y_m, deployment.orientation_deg, deployment.duty_cycle)
    return hashlib.sha256(b"".join(np.ascontiguousarray(a, dtype=np.float64).tobytes() for a in parts)).hexdigest()[:16]


def budget_cell(method_name: str, fov_deg: float, f_max: float, seed: int, episodes: int,
                density: float = BUDGET_DENSITY, resolution_m: float = COVERAGE_RESOLUTION_M,
                objective_runs: int = BUDGET_OBJECTIVE_RUNS, overrides: tuple[str, ...] = ()) -> dict[str, Any]:
    """One cell of the study: ``method_name`` ("rl" or "lp_rl") trained for ``episodes`` with ``seed``
    (0: its starting method, the grid or the LP, run with the same generator as the training's start),
    evaluated once at ``resolution_m`` from empty batteries (the operation's draws depend on the seed, the
    FoV and f_max only, so every budget and setting of a scenario and seed sees the same) and scored on its training
    objective (:func:`training_objective`). A training with E episodes is the first E episodes of a longer
    one of the same seed, so the cells of a seed read one training at checkpoints. ``overrides`` are
    more config overrides of the method (``method.learning_rate=0.03``, say), for a study beside the
    default's."""
    from aiotlib.experiments.optimize import optimize_and_evaluate
    from aiotlib.methods import method_function

    if method_name not in ("rl", "lp_rl"):
        raise ValueError(f"method_name={method_name!r} must be 'rl' or 'lp_rl'")
    scenario_overrides = [f"method={method_name}", f"scenario.density={density}", f"scenario.fov_deg={fov_deg}",
                          f"scenario.f_max={f_max}"]
    cfg = compose("optimize", [*scenario_overrides, *overrides] + ([f"method.episodes={episodes}"] if episodes else []))
    scenario = scenario_from(cfg.scenario)
    method = method_from(cfg.method, scenario.region_m)
    keys = ("budget", float(fov_deg), float(f_max))
    run = method_from(method.init, scenario.region_m) if episodes == 0 else method
    result = method_function(run.name)(scenario, run, derive_rng(seed, *keys, "method"))
    out = optimize_and_evaluate(scenario, run, resolution_m, seed, *keys, result_cache={keys: result, "deterministic": result})
    start = result.deployment if episodes == 0 else result.start
    dep = result.deployment
    cell = {"method": method_name, "fov_deg": float(fov_deg), "f_max": float(f_max), "seed": int(seed),
            "episodes": int(episodes), "n_devices": dep.n_devices, "coverage": out.coverage.mean_effective_coverage,
            "runtime_s": result.runtime_s, "start_key": layout_key(start),
            **training_objective(dep, method, scenario, seed, objective_runs)}
    if episodes:
        returns = result.episode_returns
        cell.update({
            "convergence_episode": result.convergence_episode,
            "first_batch_return": float(returns[:method.batch_episodes].mean()),
            "last_batch_return": float(returns[-method.batch_episodes:].mean()),
            "moved": int(np.sum((dep.x_m != start.x_m) | (dep.y_m != start.y_m))),
            "turned": int(np.sum(dep.orientation_deg != start.orientation_deg)),
            "lower_duty": int(np.sum(dep.duty_cycle < start.duty_cycle)),
        })
    return cell


def budget_summary(cells: list[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    """Per method, one row per (FoV, f_max, episodes): means over the seeds of the coverage, of its
    change from the start (paired by seed) and of the training objective (and of the last batch's sample
    return, the devices moved, turned and with a lower duty cycle), the coverage's min and max, and the
    median time and convergence episode. Raises if the cells of one seed did not start from the same
    deployment (the study's pairing)."""
    out: dict[str, list[dict[str, Any]]] = {}
    starts: dict[tuple, dict[str, Any]] = {}
    for c in cells:
        key = (c["method"], c["fov_deg"], c["f_max"], c["seed"])
        if c["episodes"] == 0:
            starts[key] = c
    for c in cells:
        key = (c["method"], c["fov_deg"], c["f_max"], c["seed"])
        if key not in starts:
            raise ValueError(f"budget study: no start (episodes=0) cell for {key}")
        if c["start_key"] != starts[key]["start_key"]:
            raise ValueError(f"budget study: the training of {key} with {c['episodes']} episodes did not start "
                             "from its starting method's deployment")
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for c in cells:
        groups.setdefault((c["method"], c["fov_deg"], c["f_max"], c["episodes"]), []).append(c)
    for (name, fov, f_max, episodes), group in sorted(groups.items()):
        change = [c["coverage"] - starts[(name, fov, f_max, c["seed"])]["coverage"] for c in group]
        row = {"fov_deg": fov, "f_max": f_max, "episodes": episodes, "runs": len(group),
               "coverage": statistics.fmean(c["coverage"] for c in group),
               "min_coverage": min(c["coverage"] for c in group), "max_coverage": max(c["coverage"] for c in group),
               "coverage_change": statistics.fmean(change),
               "objective": statistics.fmean(c["objective"] for c in group),
               "runtime_s": statistics.median(c["runtime_s"] for c in group)}
        if episodes:
            conv = [c["convergence_episode"] for c in group if c["convergence_episode"] is not None]
            row.update({"convergence_episode": statistics.median(conv) if conv else None,
                        **{k: statistics.fmean(c[k] for c in group)
                           for k in ("last_batch_return", "first_batch_return", "moved", "turned", "lower_duty")}})
        out.setdefault(name, []).append(row)
    return out


def budget_study(methods: tuple[str, ...] = ("rl", "lp_rl"), seeds: tuple[int, ...] = BUDGET_SEEDS,
                 episodes: tuple[int, ...] = BUDGET_EPISODES, scenarios: tuple = BUDGET_SCENARIOS,
                 resolution_m: float = COVERAGE_RESOLUTION_M, objective_runs: int = BUDGET_OBJECTIVE_RUNS,
                 partial: Path | None = None, progress: bool = True) -> dict[str, Any]:
    """Every cell of ``methods`` x ``scenarios`` x ``seeds`` x ``episodes`` (0 is added: the start), in
    one process, and the :func:`budget_summary`; resumable from ``partial`` (:func:`resumable_cells`)."""
    budgets = tuple(sorted({0, *map(int, episodes)}))
    todo = [(name, float(fov), float(f_max), int(seed), e) for name in methods for fov, f_max in scenarios
            for seed in seeds for e in budgets]
    cells = resumable_cells(
        todo, lambda key: budget_cell(*key, resolution_m=resolution_m, objective_runs=objective_runs), partial,
        ("method", "fov_deg", "f_max", "seed", "episodes"), "budget study", progress, warm_up=warm_up_rl)
    return {"cells": cells, "summary": budget_summary(cells), "methods": list(methods), "seeds": list(seeds),
            "episodes": list(budgets), "scenarios": [list(map(float, s)) for s in scenarios], "density": BUDGET_DENSITY,
            "resolution_m": resolution_m, "objective_runs": objective_runs, "code_version": code_version()}


def budget_markdown(record: dict[str, Any]) -> list[str]:
    """The section of ``BENCHMARKS.md`` for :data:`BUDGET_RECORD` (``make bench-budget``)."""
    budgets = [e for e in record["episodes"] if e]
    seeds = len(record["seeds"])
    lines = [
        "",
        "## RL and LP+RL against their episode budget (`make bench-budget`)",
        "",
        f"Each method trained with seeds {', '.join(map(str, record['seeds']))} for each budget on N = "
        f"{round(record['density'] * 400)} (density {record['density']:g}), every FoV × f_max below; a "
        "training with fewer episodes is the start of a longer one of the same seed. Each result is evaluated "
        f"once at h = {record['resolution_m'] * 100:g} cm from empty batteries, every budget of a seed on the "
        "same operation draws; budget 0 is the starting method (the grid for RL, the LP for LP+RL). "
        f"*J* is the training objective of the final (most likely) deployment: eq. (11) read per window over "
        f"the training horizon on the training grid, mean of {record['objective_runs']} operations. "
        f"Coverage changes from the start are means over the {seeds} seeds.",
        "",
        *provenance_lines(record, "It was timed before and after the study.", "`make bench-budget`"),
    ]
    for name, rows in record["summary"].items():
        by: dict[tuple, dict[int, dict[str, Any]]] = {}
        for r in rows:
            by.setdefault((r["fov_deg"], r["f_max"]), {})[r["episodes"]] = r
        last = max(budgets, default=0)
        lines += ["", f"**{name}: coverage change from the start** (the start's coverage; then per budget in "
                  f"episodes; last, *J* of the start and of the deployment after {last} episodes)", "",
                  "| FoV | f_max | start | " + " | ".join(str(e) for e in budgets) + f" | *J*: start → {last} |",
                  "|---|---|---|" + "---|" * len(budgets) + "---|"]
        for (fov, fm), row in by.items():
            cells = " | ".join(f"{row[e]['coverage_change']:+.4f}" if e in row else "—" for e in budgets)
            j = f"{row[0]['objective']:.4f} → {row[last]['objective']:.4f}" if last in row else "—"
            lines.append(f"| {fov:g}° | {fm:g} | {row[0]['coverage']:.4f} | {cells} | {j} |")
        rep = by.get(REPRESENTATIVE_SCENARIO[:2])
        if rep is None:
            continue
        lines += ["", f"**{name} at N = 100, FoV 60°, f_max = 0.1, in detail** (means over the seeds; time and "
                  "convergence episode: medians)", "",
                  "| episodes | coverage (min … max) | *J* of the deployment | last batch's sample return | "
                  "time (s) | convergence episode (eq. 16) | devices moved / turned / lower duty |",
                  "|---|---|---|---|---|---|---|"]
        for e, r in sorted(rep.items()):
            if e:
                conv = "—" if r["convergence_episode"] is None else f"{r['convergence_episode']:g}"
                extra = (f"{r['last_batch_return']:.4f} | {r['runtime_s']:.3f} | {conv} | "
                         f"{r['moved']:.1f} / {r['turned']:.1f} / {r['lower_duty']:.1f}")
            else:
                extra = f"— | {r['runtime_s']:.3f} | — | —"
            lines.append(f"| {e} | {r['coverage']:.4f} ({r['min_coverage']:.4f} … {r['max_coverage']:.4f}) | "
                         f"{r['objective']:.4f} | {extra} |")
    return lines


def budget_main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m aiotlib.experiments.bench budget",
                                     description="RL's and LP+RL's coverage, training objective and time against "
                                                 f"their episode budget -> {BUDGET_RECORD} and BENCHMARKS.md (resumable).")
    parser.add_argument("--methods", nargs="+", default=["rl", "lp_rl"], choices=["lp_rl", "rl"])
    parser.add_argument("--seeds", type=int, nargs="+", default=list(BUDGET_SEEDS))
    parser.add_argument("--episodes", type=int, nargs="+", default=[e for e in BUDGET_EPISODES if e],
                        help="training budgets (0, the start, is always added)")
    parser.add_argument("--objective-runs", type=int, default=BUDGET_OBJECTIVE_RUNS,
                        help="operations over which each deployment's training objective is averaged")
    args = parser.parse_args(argv)
    if min(args.seeds) < 0:
        parser.error(f"--seeds: {min(args.seeds)} is negative; seeds are integers >= 0")
    if min(args.episodes) < 0:
        parser.error(f"--episodes: {min(args.episodes)} is negative")
    batch = int(compose("optimize", ["method=rl"]).method.batch_episodes)
    uneven = [e for e in args.episodes if e % batch]
    if uneven:  # a training runs whole gradient steps: 20 episodes would train 32
        parser.error(f"--episodes: {uneven[0]} is not a multiple of method.batch_episodes={batch}, the episodes "
                     "of one gradient step")
    if args.objective_runs < 1:
        parser.error(f"--objective-runs={args.objective_runs} must be >= 1")
    settings = {"methods": args.methods, "seeds": args.seeds, "episodes": sorted(set(args.episodes)),
                "objective_runs": args.objective_runs}
    return keep_resumable_study("budget", settings, BUDGET_RECORD, lambda partial: budget_study(
        tuple(args.methods), tuple(args.seeds), tuple(args.episodes), objective_runs=args.objective_runs,
        partial=partial))


def provenance_lines(record: dict[str, Any], when: str, rerun: str) -> list[str]:
    """A measured record's machine reference (``when`` it was timed) and its code line, a blank line
    between: what every timed section of ``BENCHMARKS.md`` says of where and with what it was measured."""
    return [reference_line(record.get("reference"), when), "", code_line(record.get("code_version"), "Measured", rerun)]


def code_line(version: str | None, verb: str, rerun: str) -> str:
    """Which code a recorded timing measured, against the current code (``verb``: "Timed" or
    "Measured"; ``rerun``: what to run again to time the current code)."""
    current = code_version()
    if version is None:
        return f"{verb} with code whose version was not recorded: rerun {rerun} to time the current code (`{current}`)."
    if version == current:
        return f"{verb} with the current code (version `{version}`)."
    return f"{verb} with code version `{version}`, **not the current** `{current}`: rerun {rerun}."


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["estimate"]:
        return estimate_main(argv[1:])
    if argv[:1] == ["sweep-times"]:
        return sweep_times_main(argv[1:])
    if argv[:1] == ["figures-time"]:
        return figures_time_main(argv[1:])
    if argv[:1] == ["reference"]:
        return reference_main(argv[1:])
    if argv[:1] == ["scaling"]:
        return scaling_main(argv[1:])
    if argv[:1] == ["render"]:
        return render_main(argv[1:])
    if argv[:1] == ["candidates"]:
        return candidates_main(argv[1:])
    if argv[:1] == ["budget"]:
        return budget_main(argv[1:])
    parser = argparse.ArgumentParser(
        prog="python -m aiotlib.experiments.bench",
        description="The benchmark suite (make bench): kernel, energy simulator and methods -> BENCHMARKS.md/json.",
        epilog="other commands (each with its own --help): estimate (make bench-paper: a profile's sweep time "
               "from a timed fraction), sweep-times DIR (a multirun's recorded part times; --record keeps them), "
               "figures-time (make bench-figures: the quick profile's make figures from empty), "
               "scaling (make bench-scaling: the kernel's and the methods' scaling in N and P, Sec. IV-E), "
               "render (make bench-render: BENCHMARKS.md re-rendered from the records, timing nothing), "
               "candidates (make bench-candidates: the LP's coarse candidate set against its fine one over the "
               "coverage grid, resumable), "
               "budget (make bench-budget: RL's and LP+RL's coverage and time against their episode budget, "
               "resumable), "
               "reference (the machine reference alone, a few seconds: is the VM slow today?)")
    parser.add_argument("--repeat", type=int, default=3, help="timed calls per case (median reported)")
    parser.add_argument("--resolutions", type=float, nargs="+", default=[0.01, 0.02, 0.05, 0.1],
                        help="kernel grid spacings h in metres")
    parser.add_argument("--scaling-repeat", type=int, default=3,
                        help=f"timed calls per point of the scaling study (one where the first takes over "
                             f"{SCALING_SLOW_S:g} s; median reported)")
    args = parser.parse_args(argv)
    for flag in ("repeat", "scaling_repeat"):
        if getattr(args, flag) < 1:
            parser.error(f"--{flag.replace('_', '-')}={getattr(args, flag)} must be >= 1")
    before = machine_reference()
    sim, _ = timed(simulator_workload, args.repeat)
    kernel = kernel_cases(args.repeat, sorted(args.resolutions))
    methods, _ = method_cases(args.repeat)
    reference = merge_references(before, machine_reference())
    import os

    data = {
        "machine": {"machine": platform.machine(), "processor": cpu_model(), "cores": os.cpu_count(),
                    "python": platform.python_version(), "numpy": np.__version__,
                    "blas_threads": os.environ.get("OPENBLAS_NUM_THREADS", "OpenBLAS default (all cores)")},
        "reference": reference,
        "simulator_median_s": statistics.median(sim),
        "kernel": kernel,
        "methods": methods,
        "code_version": code_version(),
    }
    atomic_write_text(REPO_DIR / "BENCHMARKS.json", json.dumps(data, indent=1) + "\n")
    atomic_write_text(REPO_DIR / SCALING_RECORD, json.dumps(scaling_study(args.scaling_repeat), indent=1) + "\n")
    text = write_markdown(data)
    atomic_write_text(REPO_DIR / "BENCHMARKS.md", text)
    print(text)
    return 0


def scaling_main(argv: list[str]) -> int:
    """``bench scaling [--repeat R]`` (``make bench-scaling``, a few minutes): the scaling study alone,
    kept in ``BENCHMARKS.scaling.json`` with ``figures/scaling``, and ``BENCHMARKS.md`` re-rendered."""
    parser = argparse.ArgumentParser(prog="python -m aiotlib.experiments.bench scaling")
    parser.add_argument("--repeat", type=int, default=3,
                        help=f"timed calls per point (one where the first takes over {SCALING_SLOW_S:g} s)")
    args = parser.parse_args(argv)
    if args.repeat < 1:
        parser.error(f"--repeat={args.repeat} must be >= 1")
    record = scaling_study(args.repeat)
    print("\n".join(scaling_markdown(record)) + "\n" + keep_record(SCALING_RECORD, record))
    return 0


def render_main(argv: list[str]) -> int:
    """``bench render`` (``make bench-render``, a second): re-render ``BENCHMARKS.md`` from the kept
    records with the current code version in its code lines, timing nothing."""
    argparse.ArgumentParser(prog="python -m aiotlib.experiments.bench render",
                            description="Re-render BENCHMARKS.md from BENCHMARKS*.json, timing nothing "
                                        "(after a change of the library: its code lines then say which "
                                        "records are not the current code's).").parse_args(argv)
    text = render_benchmarks()
    if text is None:
        print("error: no BENCHMARKS.json: run make bench first", file=sys.stderr)
        return 2
    atomic_write_text(REPO_DIR / "BENCHMARKS.md", text)
    print(f"BENCHMARKS.md re-rendered for the code {code_version()}")
    return 0


def reference_main(argv: list[str]) -> int:
    """``bench reference [--calls C]``: time the machine reference alone and print it as one JSON line
    (records nothing): before a long timing or sweep, compare it with the one in ``BENCHMARKS.md``."""
    parser = argparse.ArgumentParser(prog="python -m aiotlib.experiments.bench reference")
    parser.add_argument("--calls", type=int, default=REFERENCE_CALLS, help="timed calls (min and median reported)")
    args = parser.parse_args(argv)
    try:
        reference = machine_reference(args.calls)
    except ValueError as exc:  # calls < 1
        parser.error(f"--{exc}")
    print(json.dumps(reference))
    return 0


def estimate_main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m aiotlib.experiments.bench estimate")
    parser.add_argument("--profile", default="paper")
    parser.add_argument("--stride", type=int, default=9)
    parser.add_argument("--figures", nargs="+", default=["coverage_vs_density", "min_density"])
    parser.add_argument("--merge", action="store_true",
                        help="add these figures to BENCHMARKS.estimate.json instead of replacing it")
    parser.add_argument("--fresh", action="store_true",
                        help="time the sampled parts in a temporary results store (discarded afterwards), so "
                             "that parts already in the repository's store (after a sweep of this code) are "
                             "timed too instead of skipped")
    args = parser.parse_args(argv)
    if args.stride < 1:
        parser.error(f"--stride={args.stride} must be >= 1")
    if args.fresh:
        with tempfile.TemporaryDirectory(prefix="aiot-estimate-") as tmp:
            est = estimate_profile(args.profile, args.figures, args.stride,
                                   overrides=[f"paths.data_dir={Path(tmp) / 'data'}"])
    else:
        est = estimate_profile(args.profile, args.figures, args.stride)
    est["fresh"] = bool(args.fresh)
    untimed = [r for r in est["figures"] if not r["sampled"]]
    if untimed:  # an estimate of nothing would replace the record with NaN
        print(f"bench estimate: no part of {', '.join(r['figure'] for r in untimed)} was timed: every sampled "
              f"part is already in the results store ({'; '.join(r['store'] for r in untimed)}), "
              f"computed earlier with this code and config. Nothing recorded; {ESTIMATE_RECORD} is left as "
              f"it was. Rerun with --fresh (make bench-paper ESTIMATE_FLAGS=--fresh) to time them in a "
              f"temporary store.", file=sys.stderr)
        return 2
    path = REPO_DIR / ESTIMATE_RECORD
    if args.merge and path.exists():  # keep the other figures of an earlier estimate of this profile
        old = json.loads(path.read_text())
        if old.get("profile") == est["profile"] and old.get("stride") == est["stride"]:
            rows = {r["figure"]: r for r in old["figures"]}
            rows.update({r["figure"]: r for r in est["figures"]})
            est["figures"] = list(rows.values())
            est["total_estimate_s"] = sum(r["estimate_s"] for r in est["figures"])
    keep_record(ESTIMATE_RECORD, est)
    print("\n".join(estimate_markdown(est)))
    return 0


def sweep_times_main(argv: list[str]) -> int:
    """``bench sweep-times DIR``: what a multirun's jobs recorded (``make paper`` or ``make sweep``):
    its wall time, the sum of its part times per figure, its processes and its longest part."""
    from aiotlib.experiments.sweep import part_times, summarize_part_times

    parser = argparse.ArgumentParser(prog="python -m aiotlib.experiments.bench sweep-times")
    parser.add_argument("sweep_dir", help="a multirun's folder, data/hydra/<date>/<time>")
    parser.add_argument("--record", action="store_true",
                        help=f"keep the summary in {SWEEP_RECORD} for BENCHMARKS.md (with the current code version)")
    parser.add_argument("--profile", default="paper", help="the profile the sweep ran (for --record)")
    parser.add_argument("--total-wall-s", type=float, default=None,
                        help="the whole command's measured wall time, sweep and driver (for --record)")
    parser.add_argument("--command", default="make paper JOBS=2 COMMIT=true", help="the command timed (for --record)")
    args = parser.parse_args(argv)
    if args.total_wall_s is not None and args.total_wall_s <= 0:
        parser.error(f"--total-wall-s={args.total_wall_s} must be > 0")
    if not Path(args.sweep_dir).is_dir():
        parser.error(f"sweep_dir={args.sweep_dir!r} is not a folder")
    try:
        summary = summarize_part_times(part_times(Path(args.sweep_dir)))
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    longest = summary["longest_part"]
    print(f"{summary['parts']} parts in {summary['processes']} processes: wall {summary['wall_s'] / 60:.1f} min, "
          f"sum of part times {summary['sum_s'] / 60:.1f} min "
          f"(longest: {longest['figure']} {longest['part']}, {longest['seconds']:.0f} s)")
    for figure, seconds in sorted(summary["sum_by_figure_s"].items(), key=lambda kv: -kv[1]):
        print(f"  {figure}: {seconds / 60:.1f} min of part time")
    print(json.dumps(summary))
    if args.record:
        sweep_dir = Path(args.sweep_dir).resolve()
        if sweep_dir.is_relative_to(REPO_DIR.resolve()):  # no path of this machine in the record
            sweep_dir = sweep_dir.relative_to(REPO_DIR.resolve())
        record = {**summary, "sweep_dir": sweep_dir.as_posix(), "profile": args.profile,
                  "code_version": code_version(), "total_wall_s": args.total_wall_s, "command": args.command,
                  "reference": machine_reference()}
        print(keep_record(SWEEP_RECORD, record))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
