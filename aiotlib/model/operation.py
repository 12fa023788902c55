"""Operating a deployment: static duty-cycled schedule -> energy simulation -> window counts."""

from __future__ import annotations

import numpy as np

from typing import TYPE_CHECKING

from aiotlib.model.coverage import CoverageResult, evaluate_counts
from aiotlib.model.energy import (
    EnergyModel,
    EnergyTrace,
    periodic_request_times,
    periodic_requests,
    simulate_energy,
    static_window_counts,
    window_counts,
)
from aiotlib.model.geometry import EvaluationGrid

if TYPE_CHECKING:
    from aiotlib.model.deployment import Deployment


def draw_phases(n_devices: int, mode: str, rng: np.random.Generator) -> np.ndarray:
    """Phases of the static patterns, fractions of each device's period in [0, 1).

    Modes: ``random`` (independent uniform), ``aligned`` (all 0), ``staggered`` (``j / N``).
    """
    if mode == "random":
        return rng.random(n_devices)
    if mode == "aligned":
        return np.zeros(n_devices)
    if mode == "staggered":
        return np.arange(n_devices, dtype=np.float64) / max(1, n_devices)
    raise ValueError(f"unknown phase mode {mode!r}; allowed: random, aligned, staggered")


def operate_static_schedule(
    duty_cycle: np.ndarray,
    energy: EnergyModel,
    horizon_tti: int,
    rng: np.random.Generator,
    *,
    t_on_tti: int = 1,
    phase_mode: str = "random",
    policy: str = "static",
) -> EnergyTrace:
    """Run the static periodic pattern of each device through the energy model from empty.

    Draws the phases first, then the harvests, both from ``rng`` (so the same generator state
    gives the same trace). ``policy="deferred"`` keeps the pattern but serves a refused request as
    soon as the battery allows; ``policy="energy_greedy"`` replaces the pattern by a request in every
    TTI (the phases are drawn all the same, so every policy consumes ``rng`` alike).
    """
    duty_cycle = np.asarray(duty_cycle, dtype=np.float64)
    phases = draw_phases(duty_cycle.shape[0], phase_mode, rng)
    if policy == "energy_greedy":  # ask every TTI: sense whenever the battery allows
        requests = np.ones((horizon_tti, duty_cycle.shape[0]), dtype=bool)
    elif policy in ("static", "deferred"):
        requests = periodic_requests(duty_cycle, phases, horizon_tti, t_on_tti)
    else:
        raise ValueError(f"unknown schedule policy {policy!r}; allowed: static, deferred, energy_greedy")
    return simulate_energy(requests, energy, rng=rng, defer=policy == "deferred")


def simulate_trace(dep: "Deployment", rng: np.random.Generator, phase_mode: str = "random") -> EnergyTrace:
    """The TTI-level operation of a deployment (static duty cycles, eq. 4, batteries from empty).

    ``trace.sensed[t, j]`` is ``delta_j(t)``, the input of ``s(x, y, t)`` (eq. 8) and ``Cov(t)``
    (eq. 9, :func:`~aiotlib.model.coverage.instantaneous_coverage`). :func:`simulate_counts` is
    exactly this trace summed per window, so the same generator state gives the TTIs whose window
    counts a coverage figure evaluated. Needs ``dep.energy``; the horizon is ``dep.horizon_tti``
    (default: 10 windows).
    """
    from aiotlib.errors import ConfigError

    if dep.energy is None:
        raise ConfigError("deployment has no 'energy' block, which is needed to simulate (or give 'activity_counts')")
    horizon = dep.horizon_tti if dep.horizon_tti is not None else 10 * dep.window_tti
    return operate_static_schedule(dep.duty_cycle, dep.energy, horizon, rng, t_on_tti=dep.t_on_tti, phase_mode=phase_mode,
                                   policy=dep.schedule_policy)


def requested_counts(duty_cycle: np.ndarray, phase: np.ndarray, n_tti: int, window_tti: int, t_on_tti: int = 1) -> np.ndarray:
    """The requests of :func:`~aiotlib.model.energy.periodic_requests` per aligned window, int64 (N, K)."""
    times = periodic_request_times(duty_cycle, phase, n_tti, t_on_tti)
    n_win = n_tti // window_tti
    n_dev = times.shape[0]
    win = np.minimum(times // window_tti, n_win)  # column n_win collects the tail and the padding
    flat = (np.arange(n_dev)[:, None] * (n_win + 1) + win).ravel()
    out = np.bincount(flat, minlength=n_dev * (n_win + 1)).reshape(n_dev, n_win + 1)
    return out[:, :n_win].astype(np.int64)


def simulate_counts(dep: "Deployment", rng: np.random.Generator, phase_mode: str = "random",
                    with_requests: bool = False):
    """``n_j(w)`` of a deployment operated with its static duty cycles from empty batteries.

    Exactly :func:`simulate_trace` summed per window (the same generator state gives the same
    counts, bit for bit); for the ``static`` policy without building the ``T x N`` trace
    (:func:`~aiotlib.model.energy.static_window_counts`). Needs ``dep.energy``; the horizon is
    ``dep.horizon_tti`` (default: 10 windows). With ``with_requests``, returns ``(counts, requests)``,
    ``requests`` the counts the periodic pattern asked for per window (:func:`requested_counts`;
    ``static`` and ``deferred`` policies, None for another), which lets the coverage kernel share
    baselines between windows.
    """
    if dep.schedule_policy not in ("static", "deferred") or dep.energy is None:
        counts = window_counts(simulate_trace(dep, rng, phase_mode).sensed, dep.window_tti)
        return (counts, None) if with_requests else counts
    horizon = dep.horizon_tti if dep.horizon_tti is not None else 10 * dep.window_tti
    duty = np.asarray(dep.duty_cycle, dtype=np.float64)
    phases = draw_phases(duty.shape[0], phase_mode, rng)  # the draws of operate_static_schedule, in its order
    if dep.schedule_policy == "static":
        counts = static_window_counts(duty, phases, horizon, dep.window_tti, dep.energy, rng, dep.t_on_tti)
        requests = requested_counts(duty, phases, horizon, dep.window_tti, dep.t_on_tti) if with_requests else None
    else:  # deferred: the TTI loop (a refused request waits for energy), as operate_static_schedule runs it
        asked = periodic_requests(duty, phases, horizon, dep.t_on_tti)
        counts = window_counts(simulate_energy(asked, dep.energy, rng=rng, defer=True).sensed, dep.window_tti)
        requests = window_counts(asked, dep.window_tti) if with_requests else None
    return (counts, requests) if with_requests else counts


def evaluate_deployment(dep: "Deployment", grid: EvaluationGrid, rng: np.random.Generator | None = None,
                        precision: str = "float64") -> CoverageResult:
    """Effective coverage of a deployment: exact on its ``activity_counts``, else simulated with ``rng``.

    ``precision``: the kernel's arithmetic (:func:`~aiotlib.model.coverage.evaluate_counts`).
    """
    counts = dep.activity_counts
    if counts is None:
        if rng is None:
            raise ValueError("evaluate_deployment needs rng to simulate a deployment without activity_counts")
        counts = simulate_counts(dep, rng)
    return evaluate_counts(dep.layout, counts, grid, precision=precision)
