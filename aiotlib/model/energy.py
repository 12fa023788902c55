"""Energy harvesting, battery dynamics and duty-cycled schedules (paper Sec. II-B, eqs. 4-5).

Model (``shared/MODEL.md``):

* Energy unit ``E_act = E_sense + E_Tx = 1``; an active TTI spends ``E_act``.
* Harvest: each TTI, independently, a quantum ``E_H`` with probability ``lambda``, where
  ``E_H = f_max E_act / lambda`` (eq. 5 solved for ``E_H``).
* Battery, eq. (4): ``B(t+1) = min(E_max, max(B(t) - E_C(t), 0) + E_H(t))`` from ``B(0) = 0``.
* A schedule asks for activity ``a_j(t)``; the device senses (``delta_j(t) = 1``) only if
  ``a_j(t) = 1`` and ``B_j(t) >= E_act``; then ``E_C(t) = E_act``. Harvesting happens in every
  state.

Arithmetic is exact: energies are integers counted in quanta of ``1 / Q`` E_act, with
``E_act = Q`` and ``E_H = q`` chosen so that ``q / Q = f_max / lambda`` exactly (as rationals of
the decimal values given), so ten harvests of 0.1 always pay for one activation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from functools import cached_property

import numpy as np

from aiotlib.errors import ConfigError, check_memory, require_instance, require_int, require_real
from aiotlib.model.jit import (battery_trace, binomial_cdf_table, chain_law_recursion, chain_window_counts,
                               event_window_counts, periodic_window_counts)

#: Largest denominator used to read a float such as 0.001 as the rational 1/1000.
_MAX_DENOMINATOR = 10**6


def _as_fraction(value: float, name: str) -> Fraction:
    frac = Fraction(value).limit_denominator(_MAX_DENOMINATOR)
    if frac <= 0:
        raise ConfigError(f"{name}={value!r} must be > 0 and at least 1e-6 (energies are kept as exact fractions "
                          f"with denominators up to {_MAX_DENOMINATOR})")
    return frac


@dataclass(frozen=True)
class EnergyModel:
    """Bernoulli harvester and finite battery of one device (all devices are identical).

    Attributes:
        harvest_probability: ``lambda``, probability of a harvest in a TTI, in (0, 1].
        f_max: maximum energy-neutral duty cycle ``f_max = lambda E_H / E_act`` (eq. 5), in (0, 1].
        battery_capacity_e_act: ``E_max`` in units of ``E_act`` (>= 1, so one activation fits).
    """

    harvest_probability: float
    f_max: float
    battery_capacity_e_act: float = 10.0

    def __post_init__(self) -> None:
        for name in ("harvest_probability", "f_max", "battery_capacity_e_act"):
            require_real(getattr(self, name), name)
        lam, f = self.harvest_probability, self.f_max
        if not (math.isfinite(lam) and 0.0 < lam <= 1.0):
            raise ConfigError(f"harvest_probability={lam!r} is outside the allowed range (0, 1]")
        if not (math.isfinite(f) and 0.0 < f <= 1.0):
            raise ConfigError(f"f_max={f!r} is outside the allowed range (0, 1]")
        cap = self.battery_capacity_e_act
        if not (math.isfinite(cap) and 1.0 <= cap <= 1e6):
            raise ConfigError(f"battery_capacity_e_act={cap!r} must be a finite number in [1, 1e6]")
        q_act, q_harvest = self.quanta
        cap_quanta = Fraction(cap).limit_denominator(_MAX_DENOMINATOR) * q_act
        if cap_quanta.denominator != 1:
            raise ConfigError(
                f"battery_capacity_e_act={cap!r} is not a whole number of energy quanta: with these f_max and "
                f"harvest_probability one quantum is 1/{q_act} E_act"
            )

    @cached_property
    def quanta(self) -> tuple[int, int]:
        """``(Q, q)``: ``E_act`` and ``E_H`` in integer quanta, ``q / Q = f_max / lambda`` exactly
        (computed once per model: the simulators ask for it at every call)."""
        ratio = _as_fraction(self.f_max, "f_max") / _as_fraction(self.harvest_probability, "harvest_probability")
        return ratio.denominator, ratio.numerator

    @cached_property
    def capacity_quanta(self) -> int:
        """``E_max`` in quanta."""
        q_act, _ = self.quanta
        return int(Fraction(self.battery_capacity_e_act).limit_denominator(_MAX_DENOMINATOR) * q_act)

    @property
    def harvest_e_act(self) -> float:
        """``E_H`` in units of ``E_act`` (eq. 5): ``f_max / lambda``."""
        return self.f_max / self.harvest_probability


@dataclass(frozen=True)
class EnergyTrace:
    """Result of :func:`simulate_energy`.

    Attributes:
        sensed: ``delta_j(t)``, bool array of shape ``(T, N)``: device ``j`` sensed in TTI ``t``.
        final_battery_e_act: ``B_j(T)`` in units of E_act, shape ``(N,)``.
        min_battery_quanta: the lowest battery level of each device over the horizon, ``B(0) = 0``
            included (quanta), shape ``(N,)``: 0 for every trace from empty batteries, so it checks
            that the level never went negative rather than saying how low it went later.
        max_battery_quanta: the highest, shape ``(N,)``.
    """

    sensed: np.ndarray
    final_battery_e_act: np.ndarray
    min_battery_quanta: np.ndarray
    max_battery_quanta: np.ndarray


def _check_memory(n_elements: float, what: str, name: str) -> None:
    """Refuse, naming ``name``, an array of ``n_elements`` 8-byte entries (with two working copies)
    that would need more than half this machine's memory."""
    check_memory(3.0 * 8.0 * float(n_elements), f"{name}: the simulation holds {what}",
                 "use a shorter horizon, fewer devices or fewer requests")


def _devices(n: int) -> str:
    return f"{n} device" if n == 1 else f"{n} devices"


def _check_rng(rng: object) -> None:
    require_instance(rng, np.random.Generator, "rng", "numpy Generator (aiotlib.rng.derive_rng)")


def _check_energy(energy: object) -> None:
    require_instance(energy, EnergyModel, "energy")


def _geometric(lam: float, shape: tuple[int, int], rng: np.random.Generator) -> np.ndarray:
    """``Geometric(lam)`` on {1, 2, ...} by inversion, ``1 + floor(log(U) / log(1 - lam))`` with U in
    (0, 1] (``P(G > m) = (1 - lam)^m``); one uniform per draw, several times faster than
    ``Generator.geometric``. ``lam = 1`` gives 1."""
    u = 1.0 - rng.random(shape)  # (0, 1]
    if lam >= 1.0:
        return np.ones(shape, dtype=np.int64)
    return 1 + np.floor(np.log(u) / math.log1p(-lam)).astype(np.int64)


def draw_harvest_times(energy: EnergyModel, n_tti: int, n_devices: int, rng: np.random.Generator,
                       block: int | None = None) -> np.ndarray:
    """The TTIs in which each device harvests, ascending per device, padded with the sentinel ``T``.

    Independent Bernoulli(lambda) harvests in every TTI (Sec. II-B) are drawn as their inter-arrival
    times, ``Geometric(lambda)`` (the same law, about ``lambda T`` draws per device instead of
    ``T``): device j's k-th harvest is in TTI ``g_1 + ... + g_k - 1``. The draws fill an
    ``(N, M)`` block (``M = block``, by default the mean count plus 8 standard deviations), then
    further blocks until every device has passed ``T`` (deterministic for a given generator state
    and ``block``).

    Returns:
        int64 array of shape ``(N, H)``, ``H`` the largest number of harvests of a device in ``[0, T)``.
    """
    _check_energy(energy)
    require_int(n_tti, "n_tti (horizon_tti)", 0)
    require_int(n_devices, "n_devices", 0)
    _check_rng(rng)
    lam = float(energy.harvest_probability)
    if n_tti <= 0 or n_devices == 0:
        return np.full((n_devices, 0), n_tti, dtype=np.int64)
    mean = lam * n_tti
    if block is None:
        block = int(math.ceil(mean + 8.0 * math.sqrt(mean * (1.0 - lam)) + 16))
    _check_memory(float(n_devices) * block, f"the harvest times of {_devices(n_devices)} over {n_tti} TTIs",
                  "horizon_tti")
    times = np.cumsum(_geometric(lam, (n_devices, block), rng), axis=1) - 1
    while times[:, -1].min() < n_tti:  # some device has not reached T yet: one more block for all
        times = np.concatenate([times, times[:, -1:] + np.cumsum(_geometric(lam, (n_devices, block), rng), axis=1)],
                               axis=1)
    times = np.where(times < n_tti, times, n_tti)
    width = int((times < n_tti).sum(axis=1).max())
    return times[:, :width]


def draw_harvests(energy: EnergyModel, n_tti: int, n_devices: int, rng: np.random.Generator) -> np.ndarray:
    """Bernoulli harvest indicators ``E_H(t) > 0``, bool array of shape ``(T, N)``
    (from :func:`draw_harvest_times`: the same draws give the same harvests)."""
    times = draw_harvest_times(energy, n_tti, n_devices, rng)
    out = np.zeros((n_tti, n_devices), dtype=bool)
    rows, cols = np.nonzero(times < n_tti)
    out[times[rows, cols], rows] = True
    return out


def simulate_energy(
    requests: np.ndarray,
    energy: EnergyModel,
    rng: np.random.Generator | None = None,
    harvests: np.ndarray | None = None,
    defer: bool = False,
) -> EnergyTrace:
    """Turn a schedule into the TTIs each device really sensed (eq. 4, battery from empty).

    Args:
        requests: ``a_j(t)``, bool array of shape ``(T, N)``.
        energy: the harvesting/battery model.
        rng: generator for the harvests (ignored when ``harvests`` is given).
        harvests: optional precomputed harvest indicators of shape ``(T, N)``.
        defer: a request refused for lack of energy is served as soon as the battery allows
            (the ``deferred`` schedule policy); by default it is lost.

    Returns:
        An :class:`EnergyTrace`; ``sensed[t, j]`` implies ``requests[t, j]`` and a battery of at
        least ``E_act`` at the start of TTI ``t``.

    The loop over TTIs and devices is compiled (:func:`aiotlib.model.jit.battery_trace`,
    integer arithmetic, exact).
    """
    _check_energy(energy)
    requests = np.asarray(requests, dtype=bool)
    if requests.ndim != 2:
        raise ConfigError(f"requests must have shape (T, N), got {requests.shape}")
    n_tti, n_dev = requests.shape
    if harvests is None:
        if rng is None:
            raise ConfigError("simulate_energy needs rng or harvests")
        _check_rng(rng)
        harvests = draw_harvests(energy, n_tti, n_dev, rng)
    elif harvests.shape != requests.shape:
        raise ConfigError(f"harvests shape {harvests.shape} != requests shape {requests.shape}")
    q_act, q_h = energy.quanta
    sensed, battery, low, high = battery_trace(np.ascontiguousarray(requests), np.ascontiguousarray(harvests, dtype=bool),
                                               int(q_act), int(q_h), int(energy.capacity_quanta), bool(defer))
    return EnergyTrace(
        sensed=sensed,
        final_battery_e_act=battery / q_act,
        min_battery_quanta=low,
        max_battery_quanta=high,
    )


#: Longest static burst accepted: the longest horizon a scenario may have (``config.MAX_HORIZON_TTI``).
MAX_T_ON_TTI = 10**9


def check_t_on_tti(t_on_tti: int, name: str = "t_on_tti") -> None:
    """A static burst length (TTIs on per period, Sec. IV-A): an integer from 1 to ``MAX_T_ON_TTI``;
    errors name ``name`` (``method.t_on_tti``, ``schedule.t_on_tti``)."""
    require_int(t_on_tti, name, 1)
    if t_on_tti > MAX_T_ON_TTI:
        raise ConfigError(f"{name}={t_on_tti} must be at most {MAX_T_ON_TTI} (a burst as long as the longest horizon)")


def _check_schedule(duty_cycle, phase, t_on_tti: int) -> tuple[np.ndarray, np.ndarray]:
    f = np.asarray(duty_cycle, dtype=np.float64)
    ph = np.asarray(phase, dtype=np.float64)
    check_t_on_tti(t_on_tti)
    # (one min and one max per array: NaN fails both comparisons, and +-inf one of them)
    if f.size and not (f.min() >= 0.0 and f.max() <= 1.0):
        raise ConfigError("duty_cycle must be in [0, 1]")
    if f.shape != ph.shape:
        raise ConfigError(f"phase shape {ph.shape} != duty_cycle shape {f.shape}")
    if ph.size and not (ph.min() >= 0.0 and ph.max() < 1.0):
        raise ConfigError("phase must be in [0, 1)")
    return f, ph


def periodic_requests(
    duty_cycle: np.ndarray, phase: np.ndarray, n_tti: int, t_on_tti: int = 1
) -> np.ndarray:
    """Static periodic active/sleep pattern ``(t_on, t_off)`` (paper Sec. IV-A).

    Device ``j`` has period ``P_j = t_on / f_j`` TTIs (real-valued) and asks to be active in the
    ``t_on`` TTIs ``t`` in ``[k P_j - phase_j P_j, k P_j - phase_j P_j + t_on)`` for every integer
    ``k`` (equivalently ``(t + phase_j P_j) mod P_j < t_on``). Every period holds exactly ``t_on``
    requests, so the long-run fraction is ``f_j`` and the pattern never asks for more.

    Args:
        duty_cycle: ``f_j`` in [0, 1], shape ``(N,)``.
        phase: ``phase_j`` in [0, 1), fraction of the period, shape ``(N,)``.
        n_tti: horizon ``T``.
        t_on_tti: length of each active burst, TTIs (>= 1).

    Returns:
        Bool array ``a_j(t)`` of shape ``(T, N)``.
    """
    f, ph = _check_schedule(duty_cycle, phase, t_on_tti)
    require_int(n_tti, "n_tti (horizon_tti)", 0)
    n_dev = f.shape[0]
    _check_memory(float(n_tti) * n_dev / 8, f"the request matrix of {_devices(n_dev)} over {n_tti} TTIs", "horizon_tti")
    req = np.zeros((n_tti, n_dev), dtype=bool)
    times = periodic_request_times(f, ph, n_tti, t_on_tti)
    rows, cols = np.nonzero(times < n_tti)
    req[times[rows, cols], rows] = True
    return req


def burst_start_tti(period_tti: np.ndarray, phase: np.ndarray, k) -> np.ndarray:
    """``ceil(k P - phase P)``: the first TTI of burst ``k`` of :func:`periodic_requests` (float64,
    broadcast), the one expression :func:`periodic_request_times` and the window-chain sampler share."""
    with np.errstate(invalid="ignore"):  # inf periods of silent devices
        return np.ceil(k * period_tti - phase * period_tti)


def periodic_request_times(duty_cycle: np.ndarray, phase: np.ndarray, n_tti: int, t_on_tti: int = 1) -> np.ndarray:
    """The TTIs of :func:`periodic_requests`, per device, ascending, padded with the sentinel ``T``.

    Returns an int64 array of shape ``(N, R)`` (R the largest number of requests of a device).
    Inputs are not re-validated here; :func:`periodic_requests` and the simulators check them.
    """
    f = np.asarray(duty_cycle, dtype=np.float64)
    ph = np.asarray(phase, dtype=np.float64)
    n_dev = f.shape[0]
    active = f > 0
    if not active.any() or n_tti == 0:
        return np.full((n_dev, 0), n_tti, dtype=np.int64)
    period = np.where(active, t_on_tti / np.where(active, f, 1.0), np.inf)
    n_periods = int(np.ceil(n_tti / period.min())) + 2
    _check_memory(float(n_dev) * n_periods * t_on_tti, f"the request times of {_devices(n_dev)} over {n_tti} TTIs "
                  f"(t_on_tti={t_on_tti})", "horizon_tti / t_on_tti")
    k = np.arange(n_periods, dtype=np.float64)[None, :]
    first = burst_start_tti(period[:, None], ph[:, None], k)  # (N, K) first TTI of each burst
    t = first[:, :, None] + np.arange(t_on_tti)[None, None, :]
    t = t.reshape(n_dev, -1)
    ok = active[:, None] & (t >= 0) & (t < n_tti)
    times = np.where(ok, t, n_tti).astype(np.int64)
    times.sort(axis=1)
    width = int(ok.sum(axis=1).max())
    return times[:, :width]


def simulate_periodic_counts(
    duty_cycle: np.ndarray, phase: np.ndarray, n_tti: int, window_tti: int, energy: EnergyModel,
    rng: np.random.Generator, t_on_tti: int = 1, chain_laws: dict | None = None, chain_min_requests: int = 8,
) -> np.ndarray:
    """``n_j(w)`` of a static periodic schedule through eq. (4), without a T x N matrix.

    Same model as :func:`periodic_requests` + :func:`simulate_energy` + :func:`window_counts`, but
    the harvests between two consecutive requests of a device are drawn at once as
    ``Binomial(gap, lambda)`` (the sum of ``gap`` independent Bernoulli harvests), which is the
    same distribution with far fewer draws. Used where only window counts are needed (RL
    training); the evaluation path keeps the TTI-level harvests. The loop over each device's
    requests is compiled (:func:`aiotlib.model.jit.periodic_window_counts`); the randomness is one
    ``Uniform[0, 1)`` per request, drawn here from ``rng``.

    With ``chain_laws`` (a dict, kept by the caller between calls as a cache of
    :func:`window_chain_law`), the devices of :func:`chain_devices` instead draw one uniform per
    window from the law of a whole window (:func:`aiotlib.model.jit.chain_window_counts`), the
    same distribution again with ``W / P`` times fewer draws; they draw first, the others after.
    The dict keeps the request sampler's binomial CDF table too.

    Returns:
        int64 array of shape ``(N, K)``, ``K = floor(T / W)``.
    """
    f, ph = _check_schedule(duty_cycle, phase, t_on_tti)
    require_int(n_tti, "n_tti (horizon_tti)", 0)
    require_int(window_tti, "window_tti", 1)
    _check_energy(energy)
    _check_rng(rng)
    if chain_laws is not None:
        chain, chain_period = _chain_periods(f, n_tti, window_tti, t_on_tti, chain_min_requests, energy)
        if chain.any():
            out = np.empty((f.shape[0], n_tti // window_tti), dtype=np.int64)
            out[chain] = _chain_counts(chain_period[chain], ph[chain], n_tti, window_tti, energy, rng, chain_laws)
            rest = ~chain
            if rest.any():  # (none: no uniforms to draw either)
                out[rest] = _request_counts(f[rest], ph[rest], n_tti, window_tti, energy, rng, t_on_tti, chain_laws)
            return out
    return _request_counts(f, ph, n_tti, window_tti, energy, rng, t_on_tti, chain_laws)


def _request_counts(f: np.ndarray, ph: np.ndarray, n_tti: int, window_tti: int, energy: EnergyModel,
                    rng: np.random.Generator, t_on_tti: int, tables: dict | None) -> np.ndarray:
    """:func:`simulate_periodic_counts`' request sampler on inputs it has checked; the binomial CDF
    table kept in ``tables`` (the caller's ``chain_laws``) where there is one."""
    n_dev = f.shape[0]
    active = f > 0
    period = np.where(active, t_on_tti / np.where(active, f, 1.0), np.inf)
    n_win = n_tti // window_tti
    # requests of a device: t_on per burst, bursts k = 0 .. ceil(T / P) (the first may start before 0)
    n_req = t_on_tti * (int(np.ceil(n_tti / period.min())) + 2) if active.any() and n_tti > 0 else 0
    _check_memory(float(n_dev) * n_req, f"the uniforms of the requests of {_devices(n_dev)} over {n_tti} TTIs",
                  "horizon_tti / t_on_tti")
    uniforms = rng.random((n_dev, n_req))
    q_act, q_h = energy.quanta
    lam = float(energy.harvest_probability)
    longest_gap = min(n_tti, int(np.ceil(period[active].max())) + 1) if active.any() else 0
    key = ("gap harvests", longest_gap, lam)
    table = tables.get(key) if tables is not None else None
    if table is None:
        table = binomial_cdf_table(longest_gap, lam)
        if tables is not None:
            tables[key] = table
    return periodic_window_counts(period, ph, int(n_tti), int(t_on_tti), int(window_tti), int(n_win), int(q_act),
                                  int(q_h), int(energy.capacity_quanta), lam, uniforms, table)


#: :func:`chain_devices` leaves to the request sampler a period whose law would take more than this
#: many steps of :func:`aiotlib.model.jit.chain_law_recursion` (``(C + 1)^2 n^2 / 2 (P + 1)``, about 1 ns each).
_CHAIN_MAX_WORK = 5e7


def chain_devices(duty_cycle: np.ndarray, n_tti: int, window_tti: int, t_on_tti: int, min_requests: int,
                  energy: EnergyModel) -> np.ndarray:
    """The devices whose window counts :func:`window_chain_law` can draw: one-TTI bursts, a period
    ``P = 1 / f`` that is an integer (exactly, in floating point) dividing ``W``, at least
    ``min_requests`` (>= 2) requests per window, at least one full window in the horizon, and a law
    of at most ``_CHAIN_MAX_WORK`` steps to build. Shape (N,) bool."""
    return _chain_periods(duty_cycle, n_tti, window_tti, t_on_tti, min_requests, energy)[0]


def _chain_periods(duty_cycle: np.ndarray, n_tti: int, window_tti: int, t_on_tti: int, min_requests: int,
                   energy: EnergyModel) -> tuple[np.ndarray, np.ndarray]:
    """:func:`chain_devices`' mask and the integer period ``P = 1 / f`` of each device (int64, 1 where it is not one)."""
    f = np.asarray(duty_cycle, dtype=np.float64)
    if t_on_tti != 1 or n_tti < window_tti:
        return np.zeros(f.shape, dtype=bool), np.ones(f.shape, dtype=np.int64)
    period = np.divide(1.0, f, out=np.full(f.shape, np.inf), where=f > 0)
    whole = np.isfinite(period) & (period == np.round(period)) & (period <= window_tti)
    p = np.where(whole, period, 1.0).astype(np.int64)
    n = window_tti // p
    work = float(energy.capacity_quanta + 1) ** 2 * n.astype(np.float64) ** 2 / 2 * (p + 1)
    return whole & (window_tti % p == 0) & (n >= max(2, min_requests)) & (work <= _CHAIN_MAX_WORK), p


def window_chain_law(period_tti: int, n_requests: int, energy: EnergyModel) -> tuple[np.ndarray, np.ndarray]:
    """Joint law of (activations, battery after) of ``n`` requests ``P`` TTIs apart, given the battery before.

    Each request follows ``Binomial(P, lambda)`` harvests of ``q`` quanta, capped at ``E_max``
    (eq. 4), and is served (``-Q`` quanta, one activation) when the battery holds ``Q``: the
    window of a device of integer period ``P`` dividing ``W`` (``n = W / P``) from its second
    request on. Forward recursion over the requests on the exact distribution, from each
    battery level before (:func:`aiotlib.model.jit.chain_law_recursion`); float64 probabilities.

    Returns:
        ``(law_{n-1}, law_n)``, each of shape ``(C + 1, n + 1, C + 1)``: ``[b, c, b']`` is the
        probability of ``c`` activations and battery ``b'`` after ``n - 1`` (or ``n``) requests from ``b``.
    """
    q_act, q_h = energy.quanta
    lam = float(energy.harvest_probability)
    if lam >= 1.0:
        pmf = np.zeros(period_tti + 1)
        pmf[period_tti] = 1.0
    else:
        pmf = np.diff(binomial_cdf_table(period_tti, lam, k_max=period_tti + 1)[period_tti], prepend=0.0)
    return chain_law_recursion(pmf, int(n_requests), int(q_act), int(q_h), int(energy.capacity_quanta))


def _law_cdf(law: np.ndarray) -> np.ndarray:
    """Rows of CDFs over ``count * (C + 1) + battery``, each ending at exactly 1."""
    cdf = np.cumsum(law.reshape(law.shape[0], -1), axis=1)
    cdf /= cdf[:, -1:]
    cdf[:, -1] = 1.0
    return cdf


def _chain_cdfs(periods: np.ndarray, window_tti: int, energy: EnergyModel, laws: dict) -> tuple[np.ndarray, np.ndarray]:
    """The CDFs of :func:`window_chain_law` of each period (ascending), stacked and padded with 1 to
    shape ``(periods, C + 1, (max n + 1)(C + 1))``; each law and each stack built once per ``laws``."""
    stack_key = ("stack", tuple(int(p) for p in periods), window_tti, energy)
    if stack_key in laws:
        return laws[stack_key]
    cap = energy.capacity_quanta
    size = max(window_tti // int(p) + 1 for p in periods) * (cap + 1)
    first = np.ones((periods.size, cap + 1, size))
    full = np.ones((periods.size, cap + 1, size))
    for i, p in enumerate(periods):
        key = (int(p), window_tti, energy)
        if key not in laws:
            law_first, law_full = window_chain_law(int(p), window_tti // int(p), energy)
            laws[key] = (_law_cdf(law_first), _law_cdf(law_full))
        a, b = laws[key]
        first[i, :, :a.shape[1]] = a
        full[i, :, :b.shape[1]] = b
    laws[stack_key] = (first, full)
    return first, full


def _chain_counts(period: np.ndarray, ph: np.ndarray, n_tti: int, window_tti: int, energy: EnergyModel,
                  rng: np.random.Generator, laws: dict) -> np.ndarray:
    """Window counts of :func:`chain_devices` (integer periods ``period``, int64) from :func:`window_chain_law`."""
    periods = np.unique(period)  # (a handful of duty levels: unique and searchsorted beat return_inverse's sort)
    law_index = np.searchsorted(periods, period)
    q_act, q_h = energy.quanta
    cap = energy.capacity_quanta
    first, full = _chain_cdfs(periods, window_tti, energy, laws)
    start = burst_start_tti(period, ph, 0.0)  # the device's first request: burst 0, or burst 1 where 0 is before t = 0
    first_tti = np.where(start >= 0, start, burst_start_tti(period, ph, 1.0)).astype(np.int64)
    n_win = n_tti // window_tti
    uniforms = rng.random((period.shape[0], 1 + n_win))
    key = ("first harvests", int(periods.max()), float(energy.harvest_probability))
    if key not in laws:
        laws[key] = binomial_cdf_table(key[1], key[2])
    return chain_window_counts(first_tti, law_index.astype(np.int64), first, full, n_win, int(q_act), int(q_h),
                               int(cap), float(energy.harvest_probability), uniforms, laws[key])


def static_window_counts(
    duty_cycle: np.ndarray, phase: np.ndarray, n_tti: int, window_tti: int, energy: EnergyModel,
    rng: np.random.Generator, t_on_tti: int = 1,
) -> np.ndarray:
    """``n_j(w)`` of :func:`periodic_requests` through :func:`simulate_energy`, without a T x N matrix.

    Draws exactly what :func:`simulate_energy` draws (:func:`draw_harvest_times`), so the same
    generator state gives the same counts as ``window_counts(simulate_energy(periodic_requests(...),
    energy, rng).sensed, W)``, bit for bit (tested); the battery recursion runs over the requests
    and harvests only (:func:`aiotlib.model.jit.event_window_counts`).

    Returns:
        int64 array of shape ``(N, K)``, ``K = floor(T / W)``.
    """
    f, ph = _check_schedule(duty_cycle, phase, t_on_tti)
    require_int(n_tti, "n_tti (horizon_tti)", 0)
    require_int(window_tti, "window_tti", 1)
    harvests = draw_harvest_times(energy, n_tti, f.shape[0], rng)
    active = f > 0
    period = np.where(active, t_on_tti / np.where(active, f, 1.0), np.inf)
    q_act, q_h = energy.quanta
    return event_window_counts(period, ph, int(n_tti), int(t_on_tti), int(window_tti), int(n_tti // window_tti),
                               int(q_act), int(q_h), int(energy.capacity_quanta), np.ascontiguousarray(harvests))


def window_counts(sensed: np.ndarray, window_tti: int) -> np.ndarray:
    """``n_j(w)``: TTIs sensed by each device in each aligned window; tail shorter than W dropped.

    Args:
        sensed: ``delta_j(t)``, shape ``(T, N)``.
        window_tti: W.

    Returns:
        int64 array of shape ``(N, K)`` with ``K = floor(T / W)``.
    """
    sensed = np.asarray(sensed)
    if sensed.ndim != 2:
        raise ConfigError(f"sensed must have shape (T, N), got {sensed.shape}")
    n_tti, n_dev = sensed.shape
    require_int(window_tti, "window_tti", 1)
    k = n_tti // window_tti
    if k == 0:
        raise ConfigError(f"horizon of {n_tti} TTIs holds no full window of window_tti={window_tti}")
    trimmed = sensed[: k * window_tti].reshape(k, window_tti, n_dev)
    return trimmed.sum(axis=1, dtype=np.int64).T.copy()
