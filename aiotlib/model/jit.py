"""Compiled (numba) inner loops of the model: the battery recursion, the footprints, and the coverage kernels.

Each kernel here is the loop form of a numpy function elsewhere in :mod:`aiotlib.model` (named in
its docstring) and is tested against it. They exist because those loops are sequential in time
(eq. 4), gather-heavy, or made of transcendentals, where numpy pays per call and libm per value;
numba runs them at C speed, and :func:`vector_exp` and :func:`vector_log` in SIMD lanes. They are
single-threaded on purpose: a sweep runs one process per core (the joblib launcher), and
threads inside each would only fight over the same cores. Compiled once per machine
(``cache=True`` keeps the machine code in ``__pycache__``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: Below this log-probability ``exp`` underflows; the binomial inversion then works in logs.
_LOG_UNDERFLOW = -700.0
#: ``window_miss_sums`` multiplies miss probabilities in a window only while the deviating devices'
#: factors together cannot move a point's miss probability by more than exp(+-this): no product
#: then under- or overflows (a base miss that underflowed to 0 is off by at most exp(-745 + 600)).
_PRODUCT_REACH = 600.0
#: ``row_modes`` counts a row in a histogram when its values are below this (else it sorts the row).
_MODE_HISTOGRAM = 64
#: ``row_modes`` compares the values of a row this short pairwise (before either).
_MODE_PAIRWISE = 8
#: ``window_miss_sums`` multiplies (instead of exponentiating) where no count deviates by more than this.
_PRODUCT_MAX_POWER = 8
#: ``log`` of the smallest normal double (2.2e-308): :func:`vector_exp` gives 0 below it, where ``exp``
#: is subnormal (libm computes those about 20 times slower: a microcode assist per value).
_EXP_NORMAL_MIN = math.log(2.2250738585072014e-308)


@njit(cache=True)
def binomial_inverse(u: float, n: int, p: float) -> int:
    """``F^{-1}(u)`` of Binomial(n, p) by sequential inversion: the smallest k with ``u < F(k)``.

    ``u`` is Uniform[0, 1); the result has the Binomial(n, p) law (up to float rounding of the
    CDF); expected work ``1 + n p`` steps. Where ``(1 - p)^n`` is below the smallest normal
    double the recursion runs on logarithms.
    """
    if n <= 0:
        return 0
    if p >= 1.0:
        return n
    log_q = math.log1p(-p)
    log_ratio = math.log(p) - log_q
    log_pk = n * log_q
    if log_pk > _LOG_UNDERFLOW:
        pk = math.exp(log_pk)
        ratio = math.exp(log_ratio)
        cdf = pk
        k = 0
        while u >= cdf and k < n:
            pk *= (n - k) / (k + 1.0) * ratio
            k += 1
            cdf += pk
        return k
    cdf = math.exp(log_pk)
    k = 0
    while u >= cdf and k < n:
        log_pk += math.log((n - k) / (k + 1.0)) + log_ratio
        k += 1
        cdf += math.exp(log_pk)
    return k


def binomial_cdf_table(n_max: int, p: float, k_max: int = 16) -> np.ndarray:
    """``F_n(k) = P(Binomial(n, p) <= k)`` for ``n = 0 .. n_max``, ``k < k_max``; shape (n_max + 1, k_max).

    Built with the same recursion as :func:`binomial_inverse`, vectorised over n. Rows whose
    last entry is below 1 send the sampler to :func:`binomial_inverse` for the tail.
    """
    n = np.arange(n_max + 1, dtype=np.float64)
    table = np.empty((n_max + 1, k_max))
    if p >= 1.0:
        table[:] = 0.0
        return table
    ratio = math.exp(math.log(p) - math.log1p(-p))
    pk = np.exp(n * math.log1p(-p))
    cdf = pk.copy()
    table[:, 0] = cdf
    for k in range(1, k_max):
        pk = pk * (np.maximum(n - (k - 1), 0.0) / k) * ratio
        cdf = cdf + pk
        table[:, k] = cdf
    return table


@njit(cache=True, inline="always")
def binomial_sample(u: float, n: int, p: float, cdf_table: np.ndarray) -> int:
    """Binomial(n, p) from one uniform: a table lookup for the common small cases, else inversion."""
    if n <= 0:
        return 0
    if p >= 1.0:
        return n
    if n < cdf_table.shape[0]:
        for k in range(min(n + 1, cdf_table.shape[1])):
            if u < cdf_table[n, k]:
                return k
    return binomial_inverse(u, n, p)


@njit(cache=True)
def periodic_window_counts(
    period: np.ndarray, phase: np.ndarray, n_tti: int, t_on_tti: int, window_tti: int, n_windows: int,
    q_act: int, q_harvest: int, capacity: int, harvest_probability: float, uniforms: np.ndarray,
    cdf_table: np.ndarray,
) -> np.ndarray:
    """``n_j(w)`` of static periodic schedules through eq. (4).

    Loop form of :func:`aiotlib.model.energy.simulate_periodic_counts`. Device ``j`` asks for the
    TTIs ``t = ceil(k P_j - phase_j P_j) + b``, ``b < t_on``, ``0 <= t < T`` (the same float
    expression as :func:`~aiotlib.model.energy.periodic_request_times`); between two requests its
    battery gains ``q_harvest`` per harvest, ``Binomial(gap, lambda)`` harvests drawn from
    ``uniforms[j, r]`` (the r-th request of device j), capped at ``capacity``; it senses when the
    battery holds ``q_act``. Energies are integers (quanta), so the recursion is exact.

    Args:
        period: ``P_j = t_on / f_j`` in TTIs, ``inf`` for a device that never asks, shape (N,).
        phase: ``phase_j`` in [0, 1), shape (N,).
        uniforms: Uniform[0, 1) draws, shape (N, R) with R at least the requests of any device.
        cdf_table: :func:`binomial_cdf_table` of ``lambda``.

    Returns:
        int64 array (N, n_windows).
    """
    n_dev = period.shape[0]
    out = np.zeros((n_dev, n_windows), dtype=np.int64)
    end = n_windows * window_tti  # a TTI at or after this lies in no full window
    rows, cols = cdf_table.shape
    for j in range(n_dev):
        p_j = period[j]
        if not p_j < np.inf:
            continue
        offset = phase[j] * p_j
        battery = 0
        prev = 0
        r = 0
        k = 0
        w = 0  # the window being counted, its first TTI after it, its count so far
        w_end = window_tti
        count = 0
        while True:
            start = int(math.ceil(k * p_j - offset))
            if start >= n_tti:
                break
            k += 1
            t = max(start, 0)
            stop = min(start + t_on_tti, n_tti)
            while t < stop:
                # Binomial(t - prev, lambda) harvests: binomial_sample's answer without its branches
                # (the smallest k with u < F(k) is the number of table entries <= u, F being non-decreasing)
                gap = t - prev
                u = uniforms[j, r]
                r += 1
                n_table = min(gap + 1, cols) - 1  # the table entries below the last one the row holds
                if gap <= 0:
                    harvests = 0
                elif gap < rows and u < cdf_table[gap, n_table]:
                    harvests = 0
                    cdf_row = cdf_table[gap, :n_table]  # a slice indexed from 0: the count vectorises
                    for i in range(n_table):
                        harvests += u >= cdf_row[i]
                else:
                    harvests = binomial_inverse(u, gap, harvest_probability)
                battery = min(capacity, battery + harvests * q_harvest)
                sensed = battery >= q_act  # branch-free: the outcome is a coin flip near an empty battery
                battery -= sensed * q_act
                if w_end <= t < end:  # into a later full window: store the finished ones
                    while w_end <= t:
                        out[j, w] = count
                        count = 0
                        w += 1
                        w_end += window_tti
                count += sensed * (t < end)
                prev = t
                t += 1
        if w < n_windows:
            out[j, w] = count
    return out


@njit(cache=True)
def batched_sparse_coverage(
    slots: np.ndarray, ptr: np.ndarray, index: np.ndarray, log_miss: np.ndarray, miss: np.ndarray,
    inverse: np.ndarray, deepest: np.ndarray, counts: np.ndarray, n_points: int,
) -> np.ndarray:
    """``EffCov_b(w)`` of B configurations at once from a bank of sparse footprints.

    Loop form of :func:`aiotlib.model.coverage.effective_coverage_sparse` (EffCov of :mod:`aiotlib.model.coverage`):
    ``S_b,w(i) = sum_j n_bj(w) log(1 - p_{s_bj}(i))``, ``EffCov = 1 - mean_i exp(S(i))``; device j
    of configuration b uses footprint ``s_bj = slots[b, j]``, whose entries are
    ``index[ptr[s]:ptr[s+1]]`` (flat point indices) and ``log_miss[...]``, with ``miss = exp(log_miss)``,
    ``inverse = exp(-log_miss)`` and ``deepest[s] = -min log_miss[...]`` beside them (computed once
    per footprint by the bank, :class:`aiotlib.methods.rl.FootprintBank`).

    As in :func:`window_miss_sums`, each configuration starts from its devices' modal counts
    ``c_j`` (:func:`row_modes`): ``S_c`` and ``sum_i exp(S_c(i))`` once, then per window only the
    devices with ``n_bj(w) != c_j``, by multiplying miss probabilities where every deviation is
    ``+-1`` (and the factors stay within ``exp(+-_PRODUCT_REACH)``), else by adding logs and
    exponentiating the touched points. Every exponential is :func:`vector_exp`'s (SIMD lanes, within
    an ulp of libm's; 0 where ``exp`` is subnormal): the base's over all points, and a window's over
    its touched points gathered side by side.

    Args:
        slots: int64 (B, N). counts: int (B, N, K). Returns float64 (B, K).
    """
    n_batch, n_dev, n_win = counts.shape
    out = np.empty((n_batch, n_win))
    s_base = np.empty(n_points)
    miss_base = np.empty(n_points)
    s = np.empty(n_points)
    factor = np.ones(n_points)
    touched = np.zeros(n_points, dtype=np.bool_)
    stack = np.empty(n_points, dtype=np.int64)
    gathered = np.empty(n_points)  # S(i) of a window's touched points, then exp(S(i))
    work = np.empty((2, n_points))
    deviating = np.empty(n_dev, dtype=np.int64)
    for e in range(n_batch):
        base = row_modes(np.ascontiguousarray(counts[e]))
        s_base[:] = 0.0
        for j in range(n_dev):
            if base[j] == 0:
                continue
            cf = float(base[j])
            sl = slots[e, j]
            idx = index[ptr[sl]:ptr[sl + 1]]
            lm = log_miss[ptr[sl]:ptr[sl + 1]]
            for t in range(idx.size):
                s_base[idx[t]] += cf * lm[t]
        vector_exp(s_base, miss_base, work)
        base_total = 0.0
        for i in range(n_points):
            base_total += miss_base[i]
        s[:] = s_base
        window_counts = np.ascontiguousarray(counts[e].T)  # (K, N): one window's counts side by side
        for w in range(n_win):
            reach = 0.0
            n_deviating = 0
            sensing = False
            for j in range(n_dev):
                sensing |= window_counts[w, j] > 0
                d = window_counts[w, j] - base[j]
                if d != 0:
                    reach += deepest[slots[e, j]] if (d == 1 or d == -1) else np.inf
                    deviating[n_deviating] = j
                    n_deviating += 1
            change = 0.0
            if reach <= _PRODUCT_REACH:
                # slices indexed from 0: numba drops its negative-index check on the loop counter
                for a in range(n_deviating):
                    j = deviating[a]
                    sl = slots[e, j]
                    idx = index[ptr[sl]:ptr[sl + 1]]
                    src = (miss if window_counts[w, j] - base[j] == 1 else inverse)[ptr[sl]:ptr[sl + 1]]
                    for t in range(idx.size):
                        factor[idx[t]] *= src[t]
                for a in range(n_deviating):  # a point met twice adds (factor - 1) = 0 the second time
                    sl = slots[e, deviating[a]]
                    idx = index[ptr[sl]:ptr[sl + 1]]
                    for t in range(idx.size):
                        i = idx[t]
                        change += miss_base[i] * (factor[i] - 1.0)
                        factor[i] = 1.0
            else:
                top = 0
                for a in range(n_deviating):
                    j = deviating[a]
                    cf = float(window_counts[w, j] - base[j])
                    sl = slots[e, j]
                    for q in range(ptr[sl], ptr[sl + 1]):
                        i = index[q]
                        if not touched[i]:
                            touched[i] = True
                            stack[top] = i
                            top += 1
                        s[i] += cf * log_miss[q]
                for t in range(top):
                    gathered[t] = s[stack[t]]
                vector_exp(gathered[:top], gathered[:top], work)
                for t in range(top):
                    i = stack[t]
                    change += gathered[t] - miss_base[i]
                    s[i] = s_base[i]
                    touched[i] = False
            # a sum of n_points probabilities, clamped to [0, n_points] against rounding; a window without
            # sensing is exactly 0 (base + change gave -4e-16 and 2e-16 there)
            miss_total = min(float(n_points), max(0.0, base_total + change)) if sensing else float(n_points)
            out[e, w] = 1.0 - miss_total / n_points
    return out


@njit(cache=True)
def event_window_counts(period: np.ndarray, phase: np.ndarray, n_tti: int, t_on_tti: int, window_tti: int,
                        n_windows: int, q_act: int, q_harvest: int, capacity: int,
                        harvest_times: np.ndarray) -> np.ndarray:
    """``n_j(w)`` of static periodic schedules through eq. (4), from each device's harvest TTIs.

    Event-driven form of :func:`battery_trace` (no deferral) from an empty battery. Device ``j``
    asks for the TTIs ``t = ceil(k P_j - phase_j P_j) + b``, ``b < t_on``, ``0 <= t < T`` (the same
    float expression as :func:`~aiotlib.model.energy.periodic_request_times`), visited in order;
    before the request at TTI t the battery gains ``q_harvest`` (capped at ``capacity``) for each
    harvest of a TTI ``< t`` not yet counted (a harvest in TTI t itself arrives after that TTI's
    consumption, as in the TTI loop); the device senses when the battery holds ``q_act``. Work is
    proportional to the requests and harvests, not to ``T N``; the counts equal the TTI loop's
    (tested).

    Args:
        period: ``P_j = t_on / f_j`` in TTIs, ``inf`` for a device that never asks, shape (N,).
        phase: ``phase_j`` in [0, 1), shape (N,).
        harvest_times: int64 (N, H), ascending, padded with the sentinel ``n_tti``.

    Returns:
        int64 (N, n_windows).
    """
    n_dev = period.shape[0]
    n_harv = harvest_times.shape[1]
    out = np.zeros((n_dev, n_windows), dtype=np.int64)
    for j in range(n_dev):
        p_j = period[j]
        if not p_j < np.inf:
            continue
        offset = phase[j] * p_j
        battery = 0
        h = 0
        k = 0
        while True:
            start = int(math.ceil(k * p_j - offset))
            if start >= n_tti:
                break
            k += 1
            stop = min(start + t_on_tti, n_tti)
            for t in range(max(start, 0), stop):
                while h < n_harv and harvest_times[j, h] < t:
                    battery = min(capacity, battery + q_harvest)
                    h += 1
                if battery >= q_act:
                    battery -= q_act
                    w = t // window_tti
                    if w < n_windows:
                        out[j, w] += 1
    return out


@njit(cache=True)
def battery_trace(requests: np.ndarray, harvests: np.ndarray, q_act: int, q_harvest: int, capacity: int,
                  defer: bool = False):
    """Eq. (4) TTI by TTI for N devices: who senses, and the battery's final, lowest and highest level.

    Loop form of :func:`aiotlib.model.energy.simulate_energy`. In TTI ``t`` device ``j`` senses if it
    asks (``requests[t, j]``) and holds ``q_act``; it then spends ``q_act``; the TTI's harvest
    (``q_harvest`` if ``harvests[t, j]``) arrives at its end, capped at ``capacity``:
    ``B(t+1) = min(cap, B(t) - E_C(t) + E_H(t))``, from ``B(0) = 0``: eq. (4), whose ``max(., 0)``
    never binds here because a device senses only when ``B(t) >= q_act``. Integer quanta, exact.

    With ``defer``, a request refused for lack of energy stays pending and is served in the first
    later TTI whose battery holds ``q_act`` (one pending request at most; a new request while one is
    pending merges with it).

    Args:
        requests, harvests: bool arrays (T, N), row-major (the inner loop runs over devices).

    Returns:
        ``(sensed (T, N) bool, final (N,), lowest (N,), highest (N,))``, levels in quanta.
    """
    n_tti, n_dev = requests.shape
    sensed = np.zeros((n_tti, n_dev), dtype=np.bool_)
    battery = np.zeros(n_dev, dtype=np.int64)
    low = np.zeros(n_dev, dtype=np.int64)
    high = np.zeros(n_dev, dtype=np.int64)
    pending = np.zeros(n_dev, dtype=np.bool_)
    for t in range(n_tti):
        for j in range(n_dev):
            b = battery[j]
            if requests[t, j] or pending[j]:
                if b >= q_act:
                    sensed[t, j] = True
                    b -= q_act
                    pending[j] = False
                    if b < low[j]:
                        low[j] = b
                elif defer:
                    pending[j] = True
            if harvests[t, j]:
                b = min(capacity, b + q_harvest)
                if b > high[j]:
                    high[j] = b
            battery[j] = b
    return sensed, battery, low, high



@njit(cache=True)
def row_modes(counts: np.ndarray) -> np.ndarray:
    """The most frequent value of each row of a non-negative integer array (the smallest on a tie).

    A row of at most ``_MODE_PAIRWISE`` values is compared pairwise (no allocation: RL's episodes
    have a few windows); else a row whose largest value is below ``_MODE_HISTOGRAM`` is counted in a
    histogram (one pass), and any other row is sorted. All give the same answer (tested against ``np.unique``).

    Args:
        counts: int64 (N, K). Returns int64 (N,).
    """
    n_dev, n_win = counts.shape
    out = np.zeros(n_dev, dtype=np.int64)
    hist = np.zeros(_MODE_HISTOGRAM, dtype=np.int64)
    for j in range(n_dev):
        row = counts[j]
        if n_win <= _MODE_PAIRWISE:
            best, best_count = 0, 0
            for k in range(n_win):
                c = 0
                for q in range(n_win):
                    c += row[q] == row[k]
                if c > best_count or (c == best_count and row[k] < best):
                    best, best_count = row[k], c
            out[j] = best
            continue
        top = 0
        for k in range(n_win):
            top = max(top, row[k])
        if top < _MODE_HISTOGRAM:
            hist[:top + 1] = 0
            for k in range(n_win):
                hist[row[k]] += 1
            best = 0
            for v in range(1, top + 1):
                if hist[v] > hist[best]:
                    best = v
            out[j] = best
            continue
        row = np.sort(row)
        best, best_run, run = row[0] if n_win else 0, 0, 0
        for k in range(n_win):
            run = run + 1 if k > 0 and row[k] == row[k - 1] else 1
            if run > best_run:
                best_run, best = run, row[k]
        out[j] = best
    return out


@njit(cache=True, inline="always")
def _span_without(values: np.ndarray, outside: float) -> tuple[int, int]:
    """``(a, b)``: ``values[a:b]`` holds every entry of the 1-d ``values`` other than ``outside``
    (``a == b``: none)."""
    a = 0
    while a < values.size and values[a] == outside:
        a += 1
    b = values.size
    while b > a and values[b - 1] == outside:
        b -= 1
    return a, b


@njit(cache=True, inline="always")
def _nonzero_span(values: np.ndarray) -> tuple[int, int]:
    """``(a, b)``: ``values[a:b]`` holds every non-zero entry of the 1-d ``values`` (``a == b``: none)."""
    return _span_without(values, 0.0)


@njit(cache=True, inline="always")
def _in_sector(dx: float, dy: float, range_sq: float, angular: bool, ux: float, uy: float,
               cos_limit: float) -> tuple[bool, float]:
    """:func:`aiotlib.model.geometry.sector_distance`'s test of one point at offset ``(dx, dy)``
    (metres) from the device, to the bit: ``(inside, r)``, ``inside = r^2 <= range_sq`` and, where
    ``angular``, ``dx ux + dy uy >= r cos_limit``; ``r`` the distance."""
    r2 = dx * dx + dy * dy
    r = math.sqrt(r2)
    return (r2 <= range_sq) & ((not angular) | (dx * ux + dy * uy >= r * cos_limit)), r


# ----------------------------------------------------------------------------------------------
# exp and log over a row, in SIMD lanes
# ----------------------------------------------------------------------------------------------
# libm's exp and log1p are scalar calls (5-11 ns each here); the kernels need one exp per point and
# window and one exp and one log per footprint point. These two are the classic reductions with
# fdlibm's constants, written so that LLVM vectorises them (no branch, no division check:
# error_model="numpy"; the exponent moved through integer views of float scratch arrays): about
# 2 ns a value, within 1 ulp of libm (tests/test_jit.py checks both on 10^6 values of their ranges).

_LN2_HI = 6.93147180369123816490e-01  # ln 2, its high part (the low 32 bits zero: k * _LN2_HI is exact)
_LN2_LO = 1.90821492927058770002e-10  # ln 2 - _LN2_HI
_ROUND = 6755399441055744.0  # 1.5 * 2^52: x + _ROUND - _ROUND rounds x to an integer (|x| < 2^51)
_EXP_BITS = 0x4338000000000000  # the bits of _ROUND: (bits of x + _ROUND) - _EXP_BITS = that integer


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def vector_exp(x: np.ndarray, out: np.ndarray, work: np.ndarray) -> None:
    """``out[i] = exp(x[i])`` for ``x[i] >= _EXP_NORMAL_MIN`` (up to 709), 0 below (where ``exp`` is
    subnormal, below 2.2e-308); ``x`` and ``out`` 1-d float64 of one length (may be the same array),
    ``work`` float64 scratch (2, at least that length).

    ``exp(x) = 2^k exp(r)``, ``k = round(x / ln 2)``, ``r = x - k ln 2`` (in two parts, so exact to
    2^-60) in ``[-ln 2 / 2, ln 2 / 2]``, ``exp(r)`` by its Taylor polynomial to degree 13 (truncation
    below 5e-18), ``2^k`` built from its bits. ``exp(0) = 1`` exactly."""
    n = x.shape[0]
    t = work[0]
    p = work[1]
    for i in range(n):
        v = x[i]
        keep = v >= _EXP_NORMAL_MIN
        v = v if keep else 0.0
        tv = v * 1.4426950408889634 + _ROUND
        k = tv - _ROUND
        r = (v - k * _LN2_HI) - k * _LN2_LO
        q = 1.0 / 6227020800.0
        q = q * r + 1.0 / 479001600.0
        q = q * r + 1.0 / 39916800.0
        q = q * r + 1.0 / 3628800.0
        q = q * r + 1.0 / 362880.0
        q = q * r + 1.0 / 40320.0
        q = q * r + 1.0 / 5040.0
        q = q * r + 1.0 / 720.0
        q = q * r + 1.0 / 120.0
        q = q * r + 1.0 / 24.0
        q = q * r + 1.0 / 6.0
        q = q * r + 0.5
        q = q * r + 1.0
        q = q * r + 1.0
        t[i] = tv
        p[i] = q if keep else 0.0
    bits = t[:n].view(np.int64)
    for i in range(n):
        bits[i] = (bits[i] - _EXP_BITS + 1023) << 52  # 2^k
    for i in range(n):
        out[i] = p[i] * t[i]


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def vector_log(y: np.ndarray, out: np.ndarray, work: np.ndarray) -> None:
    """``out[i] = log(y[i])`` for positive normal ``y[i]`` (``y`` and ``out`` 1-d float64 of one
    length, may be the same array; ``work`` float64 scratch (2, at least that length)); ``log(1) = 0``
    exactly.

    ``y = 2^k m``, ``m`` in ``[sqrt(2)/2, sqrt(2))`` from ``y``'s bits, and fdlibm's ``log``: ``f = m - 1``,
    ``s = f / (2 + f)``, ``log(m) = f - s (f - R(s^2))`` with its minimax ``R`` (Lg1-Lg7)."""
    n = y.shape[0]
    mant = work[0]
    expo = work[1]
    y_bits = y[:n].view(np.int64)
    m_bits = mant[:n].view(np.int64)
    e_bits = expo[:n].view(np.int64)
    for i in range(n):
        b = y_bits[i]
        m_bits[i] = (b & 0x000FFFFFFFFFFFFF) | 0x3FF0000000000000  # m in [1, 2)
        e_bits[i] = (b >> 52) | 0x4330000000000000  # 2^52 + biased exponent, as a double
    for i in range(n):
        m = mant[i]
        big = 1.0 if m > 1.4142135623730951 else 0.0
        m = m * (1.0 - 0.5 * big)
        k = expo[i] - 4503599627371519.0 + big  # - (2^52 + 1023)
        f = m - 1.0
        s = f / (2.0 + f)
        z = s * s
        w = z * z
        t1 = w * (3.999999999940941908e-01 + w * (2.222219843214978396e-01 + w * 1.531383769920937332e-01))
        t2 = z * (6.666666666666735130e-01 + w * (2.857142874366239149e-01
                                                  + w * (1.818357216161805012e-01 + w * 1.479819860511658591e-01)))
        hfsq = 0.5 * f * f
        out[i] = k * _LN2_HI - ((hfsq - (s * (hfsq + (t2 + t1)) + k * _LN2_LO)) - f)


@njit(cache=True)
def column_offsets(ix0: int, cols: int, h: float, x_m: float) -> np.ndarray:
    """``(ix0 + x + 0.5) h - x_m`` for x < ``cols``: the x offsets (metres) of a box's columns from a
    device at ``x_m``, float64 (cols,), as :func:`aiotlib.model.coverage.log_miss_box` computes them."""
    dx = np.empty(cols, dtype=np.float64)
    for x in range(cols):
        dx[x] = (float(ix0 + x) + 0.5) * h - x_m
    return dx


@njit(cache=True, error_model="numpy")
def row_log_miss(out: np.ndarray, work: np.ndarray, dx: np.ndarray, dy: float, range_sq: float, neg_eta: float,
                 angular: bool, ux: float, uy: float, cos_limit: float, floor: float) -> tuple[int, int]:
    """``out[x] = max(log(1 - exp(-eta r)), floor)`` (eqs. 1-3) on one grid row, 0 outside the sector.

    The row's points are at offsets ``(dx[x], dy)`` from the device (:func:`column_offsets`), x <
    ``out.shape[0]``; ``work`` is float64 scratch (4, at least that). Returns ``(lo, hi)``: the
    points inside the sector lie in ``[lo, hi)`` (``lo == hi``: none). The sector test is
    :func:`aiotlib.model.geometry.sector_distance`'s, to the bit (``r^2 <= range_sq``, and
    ``dx ux + dy uy >= r cos_limit`` where ``angular``); then, over ``[lo, hi)``, ``e = exp(-eta r)``
    (:func:`vector_exp`) and ``log1p(-e)`` as ``log(y) + (-e - (y - 1)) / y`` with ``y = 1 - e``
    rounded (:func:`vector_log`; the second term is the first order of the rounding error of
    ``y``, which ``y - 1`` gives exactly: accurate as ``log1p`` is, also where ``e`` is tiny), and
    ``floor`` where ``e = 1`` (a device on a point). Within a few ulp of the numpy
    :func:`aiotlib.model.coverage.log_miss_box` (tested).
    """
    cols = out.shape[0]
    dist = work[2]
    for x in range(cols):  # the sector test, every point of the row (vectorised); out = -eta r inside, else 0
        inside, r = _in_sector(dx[x], dy, range_sq, angular, ux, uy, cos_limit)
        dist[x] = r if inside else -1.0
        out[x] = r * neg_eta if inside else 0.0
    lo, hi = _span_without(dist[:cols], -1.0)  # r >= 0 inside; work may be wider than the row
    if lo == hi:
        return lo, hi
    vals = out[lo:hi]
    span = dist[lo:hi]
    vector_exp(vals, vals, work)
    correction = work[3]
    for x in range(hi - lo):
        e = vals[x]
        y = 1.0 - e  # rounded (exact for e >= 1/2); y - 1 is exact, so -e - (y - 1) is the rounding error
        positive = y > 0.0
        correction[x] = (-e - (y - 1.0)) / (y if positive else 1.0) if positive else -math.inf  # -inf: e = 1
        vals[x] = y if positive else 1.0
    vector_log(vals, vals, work)
    for x in range(hi - lo):
        v = vals[x] + correction[x]  # log(1 - e) = log(y) + log(1 + err / y), about log(y) + err / y
        v = floor if v < floor else v
        vals[x] = v if span[x] >= 0.0 else 0.0
    return lo, hi


@njit(cache=True)
def log_miss_fill(out: np.ndarray, spans: np.ndarray, x_m: float, y_m: float, h: float, iy0: int, ix0: int,
                  range_sq: float, neg_eta: float, angular: bool, ux: float, uy: float, cos_limit: float,
                  floor: float) -> None:
    """``out[y, x] = log(1 - p(i))`` of grid point ``i = (iy0 + y, ix0 + x)``, for a device at
    ``(x_m, y_m)``; 0 outside its sector. ``out`` is float64, shape (rows, columns); a point's
    centre is at ``(i + 0.5) h`` metres. ``spans`` (rows, 2) int64 receives each row's span of
    points inside the sector, columns ``[spans[y, 0], spans[y, 1])`` (``0, 0``: none).

    The compiled form of :func:`aiotlib.model.coverage.log_miss_box` (float64), row by row
    (:func:`row_log_miss`; the same sector, values within a few ulp, tested). ``range_sq, angular, ux, uy, cos_limit``
    are :func:`aiotlib.model.geometry.sector_test`'s numbers, ``neg_eta = -eta``, ``floor = LOG_FLOOR``."""
    rows, cols = out.shape
    work = np.empty((4, cols), dtype=np.float64)
    dx = column_offsets(ix0, cols, h, x_m)
    for y in range(rows):
        spans[y, 0], spans[y, 1] = row_log_miss(out[y], work, dx, (float(iy0 + y) + 0.5) * h - y_m, range_sq, neg_eta,
                                                angular, ux, uy, cos_limit, floor)
        if spans[y, 0] == spans[y, 1]:
            spans[y, 0] = spans[y, 1] = 0


@njit(cache=True)
def spans_within(lo: np.ndarray, hi: np.ndarray, width: np.ndarray) -> bool:
    """Whether every row ``r`` of ``lo``, ``hi`` and ``width`` (R,) is a column range
    ``0 <= lo[r] <= hi[r] <= width[r]`` (a :class:`aiotlib.model.coverage.Footprint`'s spans, one width
    for all rows, or a :class:`aiotlib.model.coverage.PackedFootprints`' spans, each row its box's)."""
    for r in range(lo.shape[0]):
        if lo[r] < 0 or lo[r] > hi[r] or hi[r] > width[r]:
            return False
    return True


@njit(cache=True)
def nonzero_spans(log_miss: np.ndarray) -> np.ndarray:
    """Each row's span of non-zero entries of a 2-d array, ``(rows, 2)`` int64 (``0, 0``: none): the
    :class:`aiotlib.model.coverage.Footprint` ``spans`` of a footprint built without them."""
    rows, cols = log_miss.shape
    boxes = np.array([[0, rows, 0, cols]], dtype=np.int64)  # one box: row_spans of a packing of one footprint
    _, lo, hi = row_spans(boxes, np.zeros(1, dtype=np.int64), np.ascontiguousarray(log_miss).reshape(-1))
    spans = np.zeros((rows, 2), dtype=np.int64)
    for y in range(rows):
        if lo[y] < hi[y]:
            spans[y, 0], spans[y, 1] = lo[y], hi[y]
    return spans


@njit(cache=True)
def sparse_log_miss(x_m: np.ndarray, y_m: np.ndarray, boxes: np.ndarray, h: float, n_side: int, range_sq: float,
                    neg_eta: float, angular: bool, ux: np.ndarray, uy: np.ndarray, cos_limit: float,
                    floor: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The non-zero ``log(1 - p)`` (:func:`row_log_miss`) of S devices' boxes ``(iy0, iy1, ix0, ix1)`` (S, 4), as a CSR
    bank ``(ptr (S + 1,), index (E,), log_miss (E,))``: device s's entries at ``ptr[s]:ptr[s + 1]``,
    row-major point indices ascending; the values are those of
    :func:`aiotlib.model.coverage.device_footprint` (tested). A first pass counts the points
    inside the sectors (geometry only), the second computes them."""
    n_dev = x_m.shape[0]
    cap = 0
    widest = 0
    for s in range(n_dev):
        widest = max(widest, boxes[s, 3] - boxes[s, 2])
        for iy in range(boxes[s, 0], boxes[s, 1]):
            dy = (float(iy) + 0.5) * h - y_m[s]
            for ix in range(boxes[s, 2], boxes[s, 3]):
                inside, _ = _in_sector((float(ix) + 0.5) * h - x_m[s], dy, range_sq, angular, ux[s], uy[s], cos_limit)
                cap += inside
    ptr = np.zeros(n_dev + 1, dtype=np.int64)
    index = np.empty(cap, dtype=np.int64)
    values = np.empty(cap, dtype=np.float64)
    row = np.empty(widest, dtype=np.float64)
    work = np.empty((4, widest), dtype=np.float64)
    q = 0
    for s in range(n_dev):
        ix0, width = boxes[s, 2], boxes[s, 3] - boxes[s, 2]
        dx = column_offsets(ix0, width, h, x_m[s])
        for iy in range(boxes[s, 0], boxes[s, 1]):
            lo, hi = row_log_miss(row[:width], work, dx, (float(iy) + 0.5) * h - y_m[s], range_sq, neg_eta, angular,
                                  ux[s], uy[s], cos_limit, floor)
            for t in range(lo, hi):
                if row[t] != 0.0:  # inside the sector, and exp did not underflow
                    index[q] = iy * n_side + ix0 + t
                    values[q] = row[t]
                    q += 1
        ptr[s + 1] = q
    return ptr, index[:q].copy(), values[:q].copy()


@njit(cache=True, inline="always")
def _add_piece_row(acc: np.ndarray, y: int, x_start: int, src: np.ndarray, counts: np.ndarray, j: int,
                   k0: int) -> None:
    """``acc[k, y, x_start + x] += n_j(k0 + k) * src[x]`` for every window k of ``acc`` whose count is
    not 0: one row of one device's piece, ``acc + (n * v)`` (a product rounded, then a sum)."""
    for k in range(acc.shape[0]):
        n = counts[j, k0 + k]
        if n == 0:
            continue
        cf = float(n)
        dst = acc[k, y, x_start:x_start + src.shape[0]]
        for x in range(src.shape[0]):
            dst[x] += cf * src[x]


@njit(cache=True)
def accumulate_tile(acc: np.ndarray, arrays, which: np.ndarray, row0: np.ndarray, stride: np.ndarray,
                    col0: np.ndarray, span_lo: np.ndarray, span_hi: np.ndarray, span_at: np.ndarray,
                    y0: np.ndarray, x0: np.ndarray, rows: np.ndarray, cols: np.ndarray, counts: np.ndarray,
                    device: np.ndarray, k0: int) -> None:
    """Add the P pieces of one tile into the tile's sums, then make those the miss probabilities.

    ``acc[k, y0[p] + y, x0[p] + x] += n_{device[p]}(k0 + k) * L_p[y, x]``, for every window k of the
    accumulator ``acc`` (K, tile_y, tile_x) with a non-zero count; ``counts`` (N, windows) int64.
    Piece p, ``L_p`` (``rows[p] x cols[p]``), is row y at ``a[row0[p] + y * stride[p] + col0[p] + x]``
    of ``a = arrays[which[p]]`` (1-d float64 arrays: whole footprints, or a buffer of pieces); the
    non-zero entries of that row of ``a`` lie in ``[span_lo[q], span_hi[q])``, ``q = span_at[p] + y``,
    in the row's own columns (from ``-col0[p]`` in the piece's), and only those are visited
    (``acc + 0 * n`` would change no bit).

    The inner step of the tiled kernel (:func:`aiotlib.model.coverage._tiled_miss_sums`): row by row
    of the tile, and within a row piece by piece in the given (device) order, so each point's
    ``S_k(i) = sum_j n_j(k) log(1 - p_j(i))`` (EffCov's exponent) is summed in device order while
    the row stays in cache. Each entry is ``acc + (n * v)``, a product rounded and then a sum (no
    FMA without fastmath): the same bits as numpy's ``tmp = v * n; acc += tmp``.

    Once a row of the tile holds its sums, it is replaced by the miss probabilities ``exp(S_k(i))``
    (:func:`vector_exp`: within 1 ulp of libm's ``exp``, and 0 where the sum is below
    ``_EXP_NORMAL_MIN``, where ``exp`` would be subnormal: a point's miss probability is then off
    by less than 2.2e-308).
    """
    n_win = acc.shape[0]
    work = np.empty((2, acc.shape[2]), dtype=np.float64)
    for y in range(acc.shape[1]):
        for p in range(which.shape[0]):
            yy = y - y0[p]
            if yy < 0 or yy >= rows[p]:
                continue
            q = span_at[p] + yy
            a = max(span_lo[q] - col0[p], 0)
            b = min(span_hi[q] - col0[p], cols[p])
            if a >= b:
                continue
            start = row0[p] + yy * stride[p] + col0[p]
            _add_piece_row(acc, y, x0[p] + a, arrays[which[p]][start + a:start + b], counts, device[p], k0)
        for k in range(n_win):  # the row is complete: its miss probabilities, while it is in cache
            vector_exp(acc[k, y], acc[k, y], work)


@njit(cache=True)
def accumulate_tile_computed(acc: np.ndarray, x_m: np.ndarray, y_m: np.ndarray, iy0: np.ndarray, ix0: np.ndarray,
                             y0: np.ndarray, x0: np.ndarray, rows: np.ndarray, cols: np.ndarray, h: float,
                             range_sq: float, neg_eta: float, angular: bool, ux: np.ndarray, uy: np.ndarray,
                             cos_limit: float, floor: float, counts: np.ndarray, device: np.ndarray, k0: int) -> None:
    """:func:`accumulate_tile` with each piece's rows computed where they are added (footprints not
    cached): piece p covers ``rows[p] x cols[p]`` grid points from ``(iy0[p], ix0[p])``, a device at
    ``(x_m[p], y_m[p])`` with direction ``(ux[p], uy[p])``, placed at ``(y0[p], x0[p])`` in the tile;
    each of its rows is :func:`row_log_miss`'s (so the same numbers as the cached footprints', and
    the same sums), added into the tile's K windows while it is in cache."""
    n_win = acc.shape[0]
    n_pieces = x_m.shape[0]
    widest = max(1, cols.max()) if n_pieces else 1
    work = np.empty((4, max(widest, acc.shape[2])), dtype=np.float64)
    row = np.empty(widest, dtype=np.float64)
    dxs = np.empty((n_pieces, widest), dtype=np.float64)
    for p in range(n_pieces):
        dxs[p, :cols[p]] = column_offsets(ix0[p], cols[p], h, x_m[p])
    for y in range(acc.shape[1]):
        for p in range(n_pieces):
            yy = y - y0[p]
            if yy < 0 or yy >= rows[p]:
                continue
            c = cols[p]
            a, b = row_log_miss(row[:c], work, dxs[p, :c], (float(iy0[p] + yy) + 0.5) * h - y_m[p], range_sq, neg_eta,
                                angular, ux[p], uy[p], cos_limit, floor)
            if a >= b:
                continue
            _add_piece_row(acc, y, x0[p] + a, row[a:b], counts, device[p], k0)
        for k in range(n_win):  # the row is complete: its miss probabilities, while it is in cache
            vector_exp(acc[k, y], acc[k, y], work)


@njit(cache=True, inline="always")
def _add_box(acc: np.ndarray, flat: np.ndarray, q: int, iy0: int, iy1: int, ix0: int, ix1: int, n_side: int,
             cf: float) -> None:
    """``acc[y * n_side + x] += cf * flat[q + ...]`` over the row-major box ``[iy0, iy1) x [ix0, ix1)``.

    Row by row through slices indexed from 0, so that numba drops its negative-index check and the
    loop vectorises (element by element the same arithmetic as a plain double loop)."""
    width = ix1 - ix0
    for y in range(iy0, iy1):
        dst = acc[y * n_side + ix0:y * n_side + ix1]
        src = flat[q:q + width]
        for x in range(width):
            dst[x] += cf * src[x]
        q += width


@njit(cache=True, inline="always")
def _sort_by_first_row(devs: np.ndarray, signs: np.ndarray, nd: int, boxes: np.ndarray) -> None:
    """Sort ``devs[:nd]`` (and ``signs`` with it) by their boxes' first row ``boxes[j, 0]``
    (insertion, stable: device order within a row; few entries), as :func:`_product_change` needs."""
    for a in range(1, nd):
        j, d = devs[a], signs[a]
        u = a
        while u > 0 and boxes[devs[u - 1], 0] > boxes[j, 0]:
            devs[u] = devs[u - 1]
            signs[u] = signs[u - 1]
            u -= 1
        devs[u] = j
        signs[u] = d


@njit(cache=True, inline="always")
def _scatter_box(s: np.ndarray, touched: np.ndarray, stack: np.ndarray, top: int, flat: np.ndarray, q: int,
                 iy0: int, iy1: int, ix0: int, ix1: int, n_side: int, cf: float) -> int:
    """``s[i] += cf * flat[...]`` over the non-zero entries of a row-major box, pushing each point
    touched for the first time on ``stack``; returns the new stack height. Slices indexed from 0,
    as in :func:`_add_box`."""
    width = ix1 - ix0
    for y in range(iy0, iy1):
        base_i = y * n_side + ix0
        dst = s[base_i:base_i + width]
        seen = touched[base_i:base_i + width]
        src = flat[q:q + width]
        for x in range(width):
            v = src[x]
            if v == 0.0:
                continue
            if not seen[x]:
                seen[x] = True
                stack[top] = base_i + x
                top += 1
            dst[x] += cf * v
        q += width
    return top


@njit(cache=True)
def row_spans(boxes: np.ndarray, offsets: np.ndarray, flat: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where each row of each packed footprint is non-zero: ``(first, lo, hi)``.

    Row ``r`` of device j's box (grid row ``boxes[j, 0] + r``) holds its non-zero ``flat`` entries
    (``log(1 - p_j) < 0``: inside the sector) at local columns ``lo[first[j] + r] <= x < hi[...]``
    (``lo == hi``: none); outside them ``1 - p_j = 1``. ``first`` is int64 (N + 1,), ``lo`` and ``hi``
    int64 (total box rows,).
    """
    n_dev = boxes.shape[0]
    first = np.zeros(n_dev + 1, dtype=np.int64)
    for j in range(n_dev):
        first[j + 1] = first[j] + max(boxes[j, 1] - boxes[j, 0], 0)
    lo = np.zeros(first[n_dev], dtype=np.int64)
    hi = np.zeros(first[n_dev], dtype=np.int64)
    for j in range(n_dev):
        width = boxes[j, 3] - boxes[j, 2]
        q = offsets[j]
        for r in range(first[j + 1] - first[j]):
            lo[first[j] + r], hi[first[j] + r] = _nonzero_span(flat[q:q + width])
            q += width
    return first, lo, hi


@njit(cache=True)
def _product_change(miss: np.ndarray, inverse: np.ndarray, boxes: np.ndarray, offsets: np.ndarray,
                    first: np.ndarray, span_lo: np.ndarray, span_hi: np.ndarray, devs: np.ndarray,
                    signs: np.ndarray, nd: int, miss_base: np.ndarray, row_factor: np.ndarray,
                    map_sum: np.ndarray, n_side: int, with_map: bool, seg_lo: np.ndarray,
                    seg_hi: np.ndarray) -> float:
    """``sum_i exp(S_b(i)) (prod_j m_j(i)^(d_j) - 1)`` over the points of the ``nd`` deviating devices
    ``devs[:nd]`` (sorted by first box row, deviations ``d_j = signs[:nd]``, ``|d_j| <= _PRODUCT_MAX_POWER``),
    row by row.

    Each grid row multiplies the non-zero spans (:func:`row_spans`) of the devices that cross it
    into ``row_factor`` (n_side,), which stays in cache and is 1 elsewhere, then sums over the
    union of those spans, each point once, and resets ``row_factor`` to 1; the map, if asked,
    loses the same terms. ``seg_lo``/``seg_hi``: scratch of length >= nd.
    """
    y_lo, y_hi = n_side, 0
    for a in range(nd):
        j = devs[a]
        y_lo = min(y_lo, boxes[j, 0])
        y_hi = max(y_hi, boxes[j, 1])
    change = 0.0
    for y in range(y_lo, y_hi):
        n_seg = 0
        for a in range(nd):
            j = devs[a]
            if boxes[j, 0] > y:
                break  # sorted by first row: no later device reaches row y
            if boxes[j, 1] <= y:
                continue
            r = y - boxes[j, 0]
            lo = span_lo[first[j] + r]
            hi = span_hi[first[j] + r]
            if hi <= lo:
                continue
            x0 = boxes[j, 2]
            q = offsets[j] + r * (boxes[j, 3] - x0) - x0
            src = miss if signs[a] > 0 else inverse
            power = abs(signs[a])
            # slices, indexed from 0: numba then drops its negative-index check and the loop vectorises
            dst = row_factor[x0 + lo:x0 + hi]
            fac = src[q + x0 + lo:q + x0 + hi]
            if power == 1:
                for t in range(hi - lo):
                    dst[t] *= fac[t]
            else:
                for t in range(hi - lo):
                    f = fac[t]
                    for _ in range(power):
                        dst[t] *= f
            # keep the spans sorted by start (insertion), to merge them below
            u = n_seg
            while u > 0 and seg_lo[u - 1] > x0 + lo:
                seg_lo[u] = seg_lo[u - 1]
                seg_hi[u] = seg_hi[u - 1]
                u -= 1
            seg_lo[u] = x0 + lo
            seg_hi[u] = x0 + hi
            n_seg += 1
        row = y * n_side
        u = 0
        while u < n_seg:
            start, stop = seg_lo[u], seg_hi[u]
            u += 1
            while u < n_seg and seg_lo[u] <= stop:
                stop = max(stop, seg_hi[u])
                u += 1
            base_row = miss_base[row + start:row + stop]
            fac_row = row_factor[start:stop]
            map_row = map_sum[row + start:row + stop] if with_map else map_sum
            width = stop - start
            c0 = c1 = c2 = c3 = 0.0  # four partial sums, so that the additions do not wait for one another
            for t4 in range(width // 4):
                t = 4 * t4
                d0 = base_row[t] * (fac_row[t] - 1.0)
                d1 = base_row[t + 1] * (fac_row[t + 1] - 1.0)
                d2 = base_row[t + 2] * (fac_row[t + 2] - 1.0)
                d3 = base_row[t + 3] * (fac_row[t + 3] - 1.0)
                c0 += d0
                c1 += d1
                c2 += d2
                c3 += d3
                if with_map:
                    map_row[t] -= d0
                    map_row[t + 1] -= d1
                    map_row[t + 2] -= d2
                    map_row[t + 3] -= d3
            for t in range(width - width % 4, width):
                d0 = base_row[t] * (fac_row[t] - 1.0)
                c0 += d0
                if with_map:
                    map_row[t] -= d0
            for t in range(width):
                fac_row[t] = 1.0
            change += (c0 + c1) + (c2 + c3)
    return change


@njit(cache=True)
def window_miss_sums(boxes: np.ndarray, offsets: np.ndarray, flat: np.ndarray, miss: np.ndarray,
                     inverse: np.ndarray, deepest: np.ndarray, first: np.ndarray, span_lo: np.ndarray,
                     span_hi: np.ndarray, counts: np.ndarray, base: np.ndarray,
                     group: np.ndarray, n_side: int, with_map: bool) -> tuple[np.ndarray, np.ndarray]:
    """``sum_i exp(S_k(i))`` per window and, optionally, ``sum_k (1 - exp(S_k(i)))`` per point, window by
    window over the devices whose count *differs from a baseline* only.

    Same quantity as the tiled numpy kernel of :func:`aiotlib.model.coverage.evaluate_counts`
    (EffCov's exponent, ``S_k(i) = sum_j n_j(k) log(1 - p_j(i))``). Window k has the baseline counts
    ``b_j = base[group[k], j]`` (G baselines; see :func:`aiotlib.model.coverage.window_baseline`:
    each device's modal count, G = 1, or the counts the schedule requested, one baseline per
    distinct request pattern), and

        S_k(i) = S_b(i) + sum_j (n_j(k) - b_j) log(1 - p_j(i)),   S_b(i) = sum_j b_j log(1 - p_j(i)),

    so ``S_b`` and ``sum_i exp(S_b(i))`` are computed once per baseline, and window k only touches
    the points in the boxes of the devices with ``n_j(k) != b_j``: with the mode, the devices that
    sense where most do not (short t_ev, small f_max) or the few whose battery refused a request; with
    the requests, exactly the refused ones. Device j's footprint is the row-major box
    ``boxes[j] = (iy0, iy1, ix0, ix1)`` stored at ``flat[offsets[j]:offsets[j + 1]]``, with
    ``miss = exp(flat)``, ``inverse = exp(-flat)``, ``deepest[j] = -min flat[...]`` and the rows'
    non-zero spans ``first, span_lo, span_hi`` (:func:`row_spans`) beside it
    (:class:`aiotlib.model.coverage.PackedFootprints`, computed once per layout).

    Three paths, the same quantity (tests compare each with the tiled kernel):

    * a window whose deviations are all small (``|n_j(k) - b_j| <= _PRODUCT_MAX_POWER``) multiplies
      instead of exponentiating: ``exp(S_k(i)) = exp(S_b(i)) prod_j m_j(i)^(n_j(k) - b_j)`` with
      ``m_j = 1 - p_j`` (and ``1 / m_j``, both computed once per device), so a point costs a few
      multiplications and no ``exp``; used while the deviating factors together stay within
      ``exp(+-_PRODUCT_REACH)`` (no under- or overflow), which excludes a device sitting on a point
      (``p = 1``). It goes row by row (:func:`_product_change`): only the non-zero span of each
      footprint row (:func:`row_spans`), multiplied into one grid row held in cache, summed once per
      point;
    * any other window adds ``(n_j(k) - b_j) log m_j(i)`` to ``S_b(i)`` (devices in device order)
      and exponentiates each touched point once, then resets it to ``S_b(i)`` exactly;
    * where the deviating boxes together hold at least as many entries as the grid has points, the
      latter adds them densely and makes one pass over the whole grid.

    Args:
        counts: int64 (N, K). base: int64 (G, N). group: int64 (K,), values in [0, G).

    Returns:
        ``(miss_sum (K,), map_sum (n_side * n_side,) or (0,))``.
    """
    n_dev, n_win = counts.shape
    n_pts = n_side * n_side
    s_base = np.zeros(n_pts)
    miss_base = np.empty(n_pts)
    s = np.empty(n_pts)
    touched = np.zeros(n_pts, dtype=np.bool_)
    stack = np.empty(n_pts, dtype=np.int64)
    # the product path: exp(S_k(i)) = exp(S_b(i)) * prod_j m_j(i)^(n_j(k) - b_j), m_j = 1 - p_j, for
    # windows whose deviations are small (deepest[j]: how far one factor moves a product, log scale)
    row_factor = np.ones(n_side)
    devs = np.empty(n_dev, dtype=np.int64)
    signs = np.empty(n_dev, dtype=np.int64)
    seg_lo = np.empty(n_dev, dtype=np.int64)
    seg_hi = np.empty(n_dev, dtype=np.int64)
    miss_sum = np.zeros(n_win)
    map_sum = np.zeros(n_pts if with_map else 0)
    order = np.argsort(group, kind="mergesort")
    start = 0
    while start < n_win:
        g = group[order[start]]
        stop = start
        while stop < n_win and group[order[stop]] == g:
            stop += 1
        s_base[:] = 0.0
        for j in range(n_dev):
            if base[g, j] == 0:
                continue
            _add_box(s_base, flat, offsets[j], boxes[j, 0], boxes[j, 1], boxes[j, 2], boxes[j, 3], n_side,
                     float(base[g, j]))
        base_total = 0.0
        for i in range(n_pts):
            miss_base[i] = math.exp(s_base[i])
            base_total += miss_base[i]
        s[:] = s_base
        if with_map:
            for i in range(n_pts):
                map_sum[i] += (stop - start) * (1.0 - miss_base[i])
        for o in range(start, stop):
            k = order[o]
            # one pass over the window's counts: the deviating devices in device order, with how far
            # and how much they reach
            reach = 0.0
            work = 0
            nd = 0
            sensing = False
            for j in range(n_dev):
                sensing |= counts[j, k] > 0
                d = counts[j, k] - base[g, j]
                if d == 0:
                    continue
                reach += abs(d) * deepest[j] if abs(d) <= _PRODUCT_MAX_POWER else np.inf
                work += offsets[j + 1] - offsets[j]
                devs[nd] = j
                signs[nd] = d
                nd += 1
            change = 0.0
            if reach <= _PRODUCT_REACH:
                _sort_by_first_row(devs, signs, nd, boxes)
                change = _product_change(miss, inverse, boxes, offsets, first, span_lo, span_hi, devs, signs, nd,
                                         miss_base, row_factor, map_sum, n_side, with_map, seg_lo, seg_hi)
            else:  # the other two paths add in device order (their sums are then the tiled kernel's)
                if work >= n_pts:  # dense: add every deviating box, then one pass over the whole grid
                    for u in range(nd):
                        j = devs[u]
                        _add_box(s, flat, offsets[j], boxes[j, 0], boxes[j, 1], boxes[j, 2], boxes[j, 3], n_side,
                                 float(signs[u]))
                    for i in range(n_pts):
                        e = math.exp(s[i])
                        change += e - miss_base[i]
                        if with_map:
                            map_sum[i] += miss_base[i] - e
                        s[i] = s_base[i]
                else:
                    top = 0
                    for u in range(nd):
                        j = devs[u]
                        top = _scatter_box(s, touched, stack, top, flat, offsets[j], boxes[j, 0], boxes[j, 1],
                                           boxes[j, 2], boxes[j, 3], n_side, float(signs[u]))
                    for t in range(top):
                        i = stack[t]
                        e = math.exp(s[i])
                        change += e - miss_base[i]
                        if with_map:
                            map_sum[i] += miss_base[i] - e
                        s[i] = s_base[i]
                        touched[i] = False
            # a sum of n_pts probabilities, clamped to [0, n_pts] against rounding; a window without sensing
            # misses everywhere, exactly (base + change gave coverage -4e-16 there)
            miss_sum[k] = min(float(n_pts), max(0.0, base_total + change)) if sensing else float(n_pts)
        start = stop
    return miss_sum, map_sum


@njit(cache=True)
def chain_window_counts(
    first_tti: np.ndarray, law_index: np.ndarray, first_cdf: np.ndarray, window_cdf: np.ndarray, n_windows: int,
    q_act: int, q_harvest: int, capacity: int, harvest_probability: float, uniforms: np.ndarray,
    cdf_table: np.ndarray,
) -> np.ndarray:
    """``n_j(w)`` of devices with an integer period ``P`` dividing ``W``, one draw per window.

    Sampling form of :func:`periodic_window_counts` for such devices (``t_on = 1``): device ``j``
    asks at ``t0_j + k P``. Its first request follows ``Binomial(t0_j, lambda)`` harvests from an
    empty battery (``uniforms[j, 0]``); the rest of window 0, ``W / P - 1`` requests each after
    ``Binomial(P, lambda)`` harvests, is one draw (``uniforms[j, 1]``) of the joint law of
    (activations, battery after) given the battery before, :func:`aiotlib.model.energy.window_chain_law`;
    every later window, ``W / P`` such requests, is one draw (``uniforms[j, 1 + w]``) of that law.
    Exact in law: the battery at a window's start is all the past the window depends on (eq. 4).

    Args:
        first_tti: ``t0_j`` in ``[0, P)``, shape (N,).
        law_index: the law of each device (its period), shape (N,).
        first_cdf, window_cdf: the laws' CDFs over ``count * (C + 1) + battery`` per battery before,
            shape (n_laws, C + 1, L), each row ending at exactly 1.
        uniforms: Uniform[0, 1) draws, shape (N, 1 + n_windows).

    Returns:
        int64 array (N, n_windows).
    """
    n_dev = first_tti.shape[0]
    out = np.zeros((n_dev, n_windows), dtype=np.int64)
    states = capacity + 1
    for j in range(n_dev):
        harvests = binomial_sample(uniforms[j, 0], first_tti[j], harvest_probability, cdf_table)
        battery = min(capacity, harvests * q_harvest)
        sensed = battery >= q_act
        battery -= sensed * q_act
        a = law_index[j]
        for w in range(n_windows):
            row = first_cdf[a, battery] if w == 0 else window_cdf[a, battery]
            u = uniforms[j, 1 + w]
            lo, hi = 0, row.shape[0] - 1  # the smallest i with u < row[i]; row[-1] = 1 > u
            while lo < hi:
                mid = (lo + hi) // 2
                if u < row[mid]:
                    hi = mid
                else:
                    lo = mid + 1
            out[j, w] = lo // states + (sensed if w == 0 else 0)
            battery = lo % states
    return out


@njit(cache=True)
def chain_law_recursion(pmf: np.ndarray, n_requests: int, q_act: int, q_harvest: int, capacity: int):
    """Loop form of :func:`aiotlib.model.energy.window_chain_law`: ``(law_{n-1}, law_n)``, each
    ``[b, c, b']`` of shape ``(C + 1, n + 1, C + 1)``, ``pmf[h]`` the probability of ``h`` harvests
    before a request. After ``s`` requests at most ``s`` activations, so count ``c`` runs to ``s``."""
    states = capacity + 1
    n_h = pmf.shape[0]
    before = np.zeros((states, n_requests + 1, states))
    last = np.zeros((states, n_requests + 1, states))
    for b0 in range(states):
        law = np.zeros((n_requests + 1, states))
        law[0, b0] = 1.0
        for step in range(n_requests):
            new = np.zeros((n_requests + 1, states))
            for c in range(step + 1):
                for b in range(states):
                    mass = law[c, b]
                    if mass == 0.0:
                        continue
                    for h in range(n_h):
                        p = mass * pmf[h]
                        if p == 0.0:
                            continue
                        level = min(capacity, b + h * q_harvest)
                        if level >= q_act:
                            new[c + 1, level - q_act] += p
                        else:
                            new[c, level] += p
            law = new
            if step == n_requests - 2:
                before[b0] = law
        last[b0] = law
    return before, last
