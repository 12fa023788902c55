"""Decay-aware greedy placement with battery-aware sensing: this project's own method (issue #7).

One file, top to bottom. Why it is built this way:

* **Schedule first.** More sensing never lowers coverage (each activation can only add
  detections), so every device should sense as often as energy allows. The paper's static
  pattern at ``f_max`` asks at fixed times and a request is refused whenever the random harvests
  have not yet paid for it (eq. 4); the activation is then lost. Our default schedule,
  ``deferred``, keeps the pattern (so activations stay evenly spread over the windows, which
  matters because detection is concave in the number of activations) but serves a refused request
  as soon as the battery holds ``E_act``. ``energy_greedy`` asks in every TTI instead (it spends
  every harvest at once; better by up to about 0.003 where a window holds a single activation on
  average at t_ev = 1 s, worse by about 0.006 at t_ev = 10 ms, f_max = 0.1, where its counts
  per window vary more). Both are energy-neutral by construction (no sensing without energy,
  batteries from empty) and run through exactly the same simulator
  (:func:`aiotlib.model.energy.simulate_energy`) as the paper's methods.
* **Placement on the true objective.** With ``m = f_max W`` expected activations per window, a
  device's chance of missing an event at point ``i`` is ``d_c(i) = E[(1 - p_c(i))^n]``, ``n``
  taking the two integers around ``m`` with mean ``m`` (eqs. 2-3 with the decay, not the binary
  coverage of the LP). The expected coverage ``F(S) = sum_i [1 - prod_{c in S} d_c(i)]`` of a
  set ``S`` of (position, orientation) choices is monotone submodular, and allowing one device per
  site makes the feasible sets a partition matroid, on which greedy is a 1/2-approximation
  (Fisher, Nemhauser and Wolsey, 1978). We run the lazy greedy (stale gains are upper bounds,
  Minoux's accelerated greedy), then ``local_search_rounds`` rounds of 1-swaps: each device in
  turn is taken out and put back at the best free candidate, kept only if coverage increases,
  so the result is never below the greedy's.
* **Never below the grid.** With ``grid_start`` the paper's grid layout joins the candidates and the
  swaps run a second time from it. The two local optima and the grid layout itself are ranked by
  the same objective; those within ``selection_margin`` of the best are ranked again on the finer
  ``selection_resolution_m`` grid, because where coverage saturates (FoV 360, f_max 0.1) layouts
  differ by less than the 0.25 m grid's error on a disk's area (at N = 20 the coarse objective
  preferred ours by 0.004 while 1 cm points preferred the grid by 0.0002 before this step).
* **Speed.** Candidates' footprints are sparse (only the points each sector covers, on the coarse
  optimisation grid); the greedy and the swaps are compiled loops over those entries.

The result record follows the other methods (``deployment``, ``runtime_s``,
``runtime_breakdown_s``, ``report()``).
"""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from aiotlib.config import DecayGreedyMethodConfig, ScenarioConfig
from aiotlib.methods.grid import lattice_orientations, lattice_positions
from aiotlib.methods.lp import check_model_size, make_candidates
from aiotlib.model.coverage import sparse_footprints
from aiotlib.model.deployment import Deployment
from aiotlib.model.geometry import EvaluationGrid

#: Peak memory of this method per expected non-zero of the candidates' coverage (``lp.relaxation_size``):
#: the sparse miss factors and the greedy's gains. Measured 64-67 bytes (40-120 m regions, 12-104
#: million non-zeros), so 80 leaves a margin.
DECAY_GREEDY_BYTES_PER_NONZERO = 80.0

# ----------------------------------------------------------------------------------------------
# Candidates and their per-point miss factors
# ----------------------------------------------------------------------------------------------


def candidates(scenario: ScenarioConfig, method: DecayGreedyMethodConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Lattice cell centres x orientations (the LP's candidate builder, with our defaults):
    ``(x_m, y_m, orientation_deg, site)``, each ``(C,)``."""
    step = scenario.fov_deg / 4.0 if method.orientation_step_deg is None else method.orientation_step_deg
    check_model_size(scenario, method.candidate_spacing_m, step, method.optimisation_resolution_m,
                     DECAY_GREEDY_BYTES_PER_NONZERO)
    c = make_candidates(scenario.region_m, method.candidate_spacing_m, scenario.fov_deg, step)
    return c.x_m, c.y_m, c.orientation_deg, c.position_id


def expected_activations(scenario: ScenarioConfig) -> float:
    """``m``: mean activations per window an energy-neutral schedule at ``f_max`` sustains, ``f_max W`` (eq. 5)."""
    return scenario.f_max * scenario.window_tti


def window_miss_log(log_one_minus_p: np.ndarray, m: float) -> np.ndarray:
    """``log E[(1 - p)^n]`` with ``n`` in ``{floor(m), floor(m) + 1}`` and mean ``m``; elementwise."""
    k0 = math.floor(m)
    frac = m - k0
    lo = np.exp(k0 * log_one_minus_p)
    hi = np.exp((k0 + 1) * log_one_minus_p)
    return np.log(np.maximum((1.0 - frac) * lo + frac * hi, 1e-300))


# ----------------------------------------------------------------------------------------------
# Compiled greedy and swaps on sparse footprints
# ----------------------------------------------------------------------------------------------


@njit(cache=True)
def _gain(c: int, ptr: np.ndarray, index: np.ndarray, gain_weight: np.ndarray, miss: np.ndarray) -> float:
    """``F(S + c) - F(S) = sum_i miss(i) (1 - d_c(i))`` over the entries of candidate c."""
    g = 0.0
    for q in range(ptr[c], ptr[c + 1]):
        g += miss[index[q]] * gain_weight[q]
    return g


@njit(cache=True)
def _apply(c: int, sign: float, ptr, index, log_d, log_miss, miss) -> None:
    """Add (sign 1) or remove (sign -1) candidate c from the miss state ``log_miss``/``miss``."""
    for q in range(ptr[c], ptr[c + 1]):
        i = index[q]
        log_miss[i] += sign * log_d[q]
        miss[i] = math.exp(log_miss[i])


@njit(cache=True)
def lazy_greedy(n_select: int, ptr, index, log_d, gain_weight, site, n_points: int, n_sites: int,
                one_per_site: bool) -> np.ndarray:
    """Accelerated greedy: stale gains bound the true ones (submodularity); returns candidate ids.

    A max-heap of ``(-bound, candidate)``: the top is recomputed until a fresh gain stays on top
    (ties: the lower candidate index, so the result is deterministic).
    """
    n_cand = ptr.size - 1
    log_miss = np.zeros(n_points)
    miss = np.ones(n_points)
    heap = [(-_gain(c, ptr, index, gain_weight, miss), c) for c in range(n_cand)]
    heapq.heapify(heap)
    fresh = np.zeros(n_cand, dtype=np.int64)  # step at which the heap entry of c was computed
    used_site = np.zeros(n_sites, dtype=np.bool_)
    chosen = np.empty(n_select, dtype=np.int64)
    step = 0
    while step < n_select and len(heap) > 0:
        neg, c = heapq.heappop(heap)
        if one_per_site and used_site[site[c]]:
            continue
        if fresh[c] != step:
            fresh[c] = step
            heapq.heappush(heap, (-_gain(c, ptr, index, gain_weight, miss), c))
            continue
        chosen[step] = c
        _apply(c, 1.0, ptr, index, log_d, log_miss, miss)
        used_site[site[c]] = True
        step += 1
    return chosen[:step]


@njit(cache=True)
def swap_rounds(chosen: np.ndarray, rounds: int, ptr, index, log_d, gain_weight, site, n_points: int,
                n_sites: int, one_per_site: bool, cx, cy, radius_m: float) -> tuple[np.ndarray, int]:
    """1-swap local search: take each device out, put it back at the best free candidate if better.

    Only candidates within ``radius_m`` of the device's position are tried (``inf``: all).
    """
    n_cand = ptr.size - 1
    log_miss = np.zeros(n_points)
    miss = np.ones(n_points)
    taken = np.zeros(n_cand, dtype=np.bool_)
    site_count = np.zeros(n_sites, dtype=np.int64)
    for c in chosen:
        _apply(c, 1.0, ptr, index, log_d, log_miss, miss)
        taken[c] = True
        site_count[site[c]] += 1
    moves = 0
    for _ in range(rounds):
        improved = False
        for j in range(chosen.size):
            old = chosen[j]
            _apply(old, -1.0, ptr, index, log_d, log_miss, miss)
            taken[old] = False
            site_count[site[old]] -= 1
            best, best_gain = old, _gain(old, ptr, index, gain_weight, miss)
            r2 = radius_m * radius_m
            for c in range(n_cand):
                if taken[c] or (one_per_site and site_count[site[c]] > 0):
                    continue
                if (cx[c] - cx[old]) ** 2 + (cy[c] - cy[old]) ** 2 > r2:
                    continue
                g = _gain(c, ptr, index, gain_weight, miss)
                if g > best_gain * (1.0 + 1e-12) + 1e-15:
                    best, best_gain = c, g
            if best != old:
                moves += 1
                improved = True
            chosen[j] = best
            _apply(best, 1.0, ptr, index, log_d, log_miss, miss)
            taken[best] = True
            site_count[site[best]] += 1
        if not improved:
            break
    return chosen, moves


@njit(cache=True)
def expected_coverage(chosen: np.ndarray, ptr, index, log_d, n_points: int) -> float:
    """``F(S) / P``: the surrogate objective of a selection (mean expected window coverage)."""
    log_miss = np.zeros(n_points)
    for c in chosen:
        for q in range(ptr[c], ptr[c + 1]):
            log_miss[index[q]] += log_d[q]
    total = 0.0
    for i in range(n_points):
        total += math.exp(log_miss[i])
    return 1.0 - total / n_points


# ----------------------------------------------------------------------------------------------
# The method
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class DecayGreedyResult:
    """Output of :func:`optimize_decay_greedy`."""

    deployment: Deployment
    runtime_s: float
    runtime_breakdown_s: dict[str, float] = field(default_factory=dict)
    greedy_objective: float = math.nan
    final_objective: float = math.nan
    swaps: int = 0
    grid_objective: float = math.nan  # the grid layout's objective (``grid_start``), NaN otherwise
    start: str = "greedy"             # which starting point the result's local search began from

    def report(self) -> dict:
        out = {"greedy_objective": self.greedy_objective, "final_objective": self.final_objective,
               "swaps": self.swaps, "start": self.start}
        if not math.isnan(self.grid_objective):
            out["grid_objective"] = self.grid_objective
        return out


def grid_start_candidates(scenario: ScenarioConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The paper's grid layout (square lattice, centred last row, aligned FoVs, Sec. IV-A) as
    ``(x_m, y_m, orientation_deg)``, each ``(N,)``: extra candidates and a second starting point."""
    x, y, row, col = lattice_positions(scenario.devices, scenario.region_m, "square", "centered")
    return x, y, lattice_orientations(x, y, row, col, scenario.region_m, scenario.fov_deg, "aligned", None)


def _with_grid_start(scenario, x, y, o, site):
    """Append the grid layout's configurations to the candidates; a grid position that coincides with
    a lattice site shares that site's id (so ``one_per_site`` still holds), others get new ids.
    Returns the extended ``(x, y, o, site)`` and the indices of the grid candidates."""
    gx, gy, go = grid_start_candidates(scenario)
    key = {(round(float(a), 9), round(float(b), 9)): int(c) for a, b, c in zip(x, y, site)}
    next_site = int(site.max()) + 1
    gsite = np.empty(gx.size, dtype=site.dtype)
    for j, (a, b) in enumerate(zip(gx, gy)):
        k = (round(float(a), 9), round(float(b), 9))
        if k not in key:
            key[k] = next_site
            next_site += 1
        gsite[j] = key[k]
    start = np.arange(x.size, x.size + gx.size, dtype=np.int64)
    return (np.concatenate([x, gx]), np.concatenate([y, gy]), np.concatenate([o, go]),
            np.concatenate([site, gsite]), start)


def layout_objective(x_m: np.ndarray, y_m: np.ndarray, orientation_deg: np.ndarray, scenario: ScenarioConfig,
                     grid: EvaluationGrid, m: float) -> float:
    """The objective ``F(S) / P`` of one layout (arrays ``(N,)``) on ``grid``, ``m`` activations per window."""
    bank = sparse_footprints(x_m, y_m, orientation_deg, scenario.sensor, grid)
    log_d = window_miss_log(bank.log_miss, m)
    return float(expected_coverage(np.arange(x_m.size, dtype=np.int64), bank.ptr, bank.index, log_d, grid.n_points))


def _finalists(options: list, x: np.ndarray, y: np.ndarray, o: np.ndarray, margin: float) -> list:
    """The options ``(name, chosen, swaps, objective)`` worth ranking on the fine grid: distinct
    layouts whose objective is within ``margin`` of the best; just the best (first) one where the
    best covers every point of the coarse grid (objective 1) or none is that close."""
    best = max(obj for *_, obj in options)
    first_best = next(opt for opt in options if opt[3] == best)
    if best >= 1.0 - 1e-12:
        return [first_best]
    out, seen = [], set()
    for opt in options:
        c = opt[1]
        layout = tuple(sorted(zip(x[c].round(9), y[c].round(9), o[c].round(9))))
        if opt[3] >= best - margin and layout not in seen:
            seen.add(layout)
            out.append(opt)
    return out


def optimize_decay_greedy(scenario: ScenarioConfig, method: DecayGreedyMethodConfig,
                          rng: np.random.Generator) -> DecayGreedyResult:
    """Place N devices by lazy greedy + swaps on the decay-aware objective; schedule ``method.schedule``.

    With ``method.grid_start`` the grid layout's configurations are candidates too and the swaps
    also run from the grid layout; the best of the two local optima and the grid layout itself, by
    the objective on ``method.selection_resolution_m`` (a tie keeps the greedy's), is the result,
    so it is never below the grid's objective.
    ``rng`` is unused (the method is deterministic); it is accepted for a uniform interface.
    """
    del rng
    t0 = time.perf_counter()
    grid = EvaluationGrid(scenario.region_m, method.optimisation_resolution_m)
    x, y, o, site = candidates(scenario, method)
    n = scenario.devices
    if method.one_per_site and n > int(site.max()) + 1:
        from aiotlib.errors import ConfigError

        raise ConfigError(f"method.one_per_site: {n} devices but only {int(site.max()) + 1} candidate sites; "
                          "use a smaller method.candidate_spacing_m or one_per_site=false")
    grid_chosen = None
    if method.grid_start:
        x, y, o, site, grid_chosen = _with_grid_start(scenario, x, y, o, site)
    if n > x.size:  # each (site, orientation) is chosen at most once
        from aiotlib.errors import ConfigError

        raise ConfigError(f"method.candidate_spacing_m={method.candidate_spacing_m!r} gives {x.size} candidate "
                          f"configurations for N={n} devices, and each is chosen at most once; use a smaller "
                          "method.candidate_spacing_m" + ("" if scenario.fov_deg >= 360 else
                                                          " or a smaller method.orientation_step_deg"))
    n_sites = int(site.max()) + 1
    bank = sparse_footprints(x, y, o, scenario.sensor, grid)
    m = expected_activations(scenario)
    log_d = window_miss_log(bank.log_miss, m)
    gain_weight = -np.expm1(log_d)  # 1 - d_c(i)
    t1 = time.perf_counter()
    chosen = lazy_greedy(n, bank.ptr, bank.index, log_d, gain_weight, site, grid.n_points, n_sites,
                         method.one_per_site)
    greedy_obj = expected_coverage(chosen, bank.ptr, bank.index, log_d, grid.n_points)
    t2 = time.perf_counter()
    radius = math.inf if method.swap_radius_m is None else float(method.swap_radius_m)

    def local_search(start: np.ndarray) -> tuple[np.ndarray, int, float]:
        out, moves = swap_rounds(start.copy(), method.local_search_rounds, bank.ptr, bank.index, log_d,
                                 gain_weight, site, grid.n_points, n_sites, method.one_per_site, x, y, radius)
        return out, int(moves), float(expected_coverage(out, bank.ptr, bank.index, log_d, grid.n_points))

    chosen, swaps, final_obj = local_search(chosen)
    start, grid_obj, selection_s = "greedy", math.nan, 0.0
    if grid_chosen is not None and final_obj < 1.0 - 1e-12:  # at 1 every coarse point is covered already
        grid_obj = float(expected_coverage(grid_chosen, bank.ptr, bank.index, log_d, grid.n_points))
        from_grid, grid_swaps, from_grid_obj = local_search(grid_chosen)
        options = [("greedy", chosen, swaps, final_obj), ("grid", from_grid, grid_swaps, from_grid_obj),
                   ("grid_unchanged", grid_chosen, 0, grid_obj)]
        t_sel = time.perf_counter()
        options = _finalists(options, x, y, o, method.selection_margin)
        if len(options) > 1 and method.selection_resolution_m is not None:
            # Rank the near-tied local optima on a finer grid: on the coarse one a sector's area is
            # off by more than such layouts differ (README "Beyond the paper").
            fine = EvaluationGrid(scenario.region_m, method.selection_resolution_m)
            score = [layout_objective(x[c], y[c], o[c], scenario, fine, m) for _, c, _, _ in options]
        else:
            score = [obj for *_, obj in options]
        best = int(np.argmax(score))  # first maximum: a tie keeps the greedy's
        start, chosen, swaps, final_obj = options[best]
        selection_s = time.perf_counter() - t_sel
    t3 = time.perf_counter()
    dep = Deployment(
        region_m=scenario.region_m, sensor=scenario.sensor, window_tti=scenario.window_tti,
        x_m=x[chosen].astype(np.float64), y_m=y[chosen].astype(np.float64),
        orientation_deg=o[chosen].astype(np.float64), duty_cycle=np.full(n, scenario.f_max),
        energy=scenario.energy, horizon_tti=scenario.horizon_tti, t_on_tti=method.t_on_tti,
        schedule_policy=method.schedule, method=method.name,
    )
    return DecayGreedyResult(
        deployment=dep, runtime_s=time.perf_counter() - t0,
        runtime_breakdown_s={"footprints_s": t1 - t0, "greedy_s": t2 - t1, "swaps_s": t3 - t2 - selection_s,
                             "selection_s": selection_s},
        greedy_objective=float(greedy_obj), final_objective=float(final_obj), swaps=swaps,
        grid_objective=grid_obj, start=start,
    )
