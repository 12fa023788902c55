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
from aiotlib.methods.lp import make_candidates
from aiotlib.model.coverage import sparse_footprints
from aiotlib.model.deployment import Deployment
from aiotlib.model.geometry import EvaluationGrid

# ----------------------------------------------------------------------------------------------
# Candidates and their per-point miss factors
# ----------------------------------------------------------------------------------------------


def candidates(scenario: ScenarioConfig, method: DecayGreedyMethodConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Lattice cell centres x orientations (the LP's candidate builder, with our defaults):
    ``(x_m, y_m, orientation_deg, site)``, each ``(C,)``."""
    step = scenario.fov_deg / 4.0 if method.orientation_step_deg is None else method.orientation_step_deg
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

    def report(self) -> dict:
        return {"greedy_objective": self.greedy_objective, "final_objective": self.final_objective,
                "swaps": self.swaps}


def optimize_decay_greedy(scenario: ScenarioConfig, method: DecayGreedyMethodConfig,
                          rng: np.random.Generator) -> DecayGreedyResult:
    """Place N devices by lazy greedy + swaps on the decay-aware objective; schedule ``method.schedule``.

    ``rng`` is unused (the method is deterministic); it is accepted for a uniform interface.
    """
    del rng
    t0 = time.perf_counter()
    grid = EvaluationGrid(scenario.region_m, method.optimisation_resolution_m)
    x, y, o, site = candidates(scenario, method)
    bank = sparse_footprints(x, y, o, scenario.sensor, grid)
    m = expected_activations(scenario)
    log_d = window_miss_log(bank.log_miss, m)
    gain_weight = -np.expm1(log_d)  # 1 - d_c(i)
    n_sites = int(site.max()) + 1
    n = scenario.devices
    if method.one_per_site and n > n_sites:
        from aiotlib.errors import ConfigError

        raise ConfigError(f"method.one_per_site: {n} devices but only {n_sites} candidate sites; "
                          "use a smaller method.candidate_spacing_m or one_per_site=false")
    t1 = time.perf_counter()
    chosen = lazy_greedy(n, bank.ptr, bank.index, log_d, gain_weight, site, grid.n_points, n_sites,
                         method.one_per_site)
    greedy_obj = expected_coverage(chosen, bank.ptr, bank.index, log_d, grid.n_points)
    t2 = time.perf_counter()
    radius = math.inf if method.swap_radius_m is None else float(method.swap_radius_m)
    chosen, swaps = swap_rounds(chosen.copy(), method.local_search_rounds, bank.ptr, bank.index, log_d,
                                gain_weight, site, grid.n_points, n_sites, method.one_per_site, x, y, radius)
    final_obj = expected_coverage(chosen, bank.ptr, bank.index, log_d, grid.n_points)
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
        runtime_breakdown_s={"footprints_s": t1 - t0, "greedy_s": t2 - t1, "swaps_s": t3 - t2},
        greedy_objective=float(greedy_obj), final_objective=float(final_obj), swaps=int(swaps),
    )
