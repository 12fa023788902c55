r"""A decay-aware upper bound on the mean effective coverage, with its proof.

Notation (``shared/MODEL.md``). ``N`` devices share one :class:`~aiotlib.model.geometry.Sensor`:
FoV ``Delta theta`` (radians below), range ``R = r_max``, decay ``eta``; a point at distance ``r``
inside device ``j``'s sector ``S_j`` is detected by one active TTI with probability
``p = exp(-eta r)`` (eqs. 1-3), and ``p = 0`` outside. The region is ``[0, L]^2``; windows hold
``W`` TTIs, the horizon ``T`` TTIs, and only the ``K = floor(T / W)`` full windows count. Device
``j`` senses ``n_j(w)`` TTIs of window ``w``; point ``i`` is detected in window ``w`` with
probability ``1 - prod_j (1 - p_ij)^{n_j(w)}`` (eqs. 7-8 over the window), and

    EffCov(w) = mean_i [1 - prod_j (1 - p_ij)^{n_j(w)}],
    MEC       = E[ (1 / K) sum_w EffCov(w) ]

(the mean over points is the integral of eq. 9 divided by ``|xi| = L^2``, or the mean over the
``P = (L / h)^2`` cell centres of the evaluation grid). The expectation is over everything random:
harvests, phases, a randomised schedule or deployment.

Per-device detection integral
-----------------------------
``q_n(r) = 1 - (1 - e^{-eta r})^n`` is the probability that ``n`` active TTIs of one device detect
an event at distance ``r`` of its sector, and

    G(n) = int_{S_j} q_n(|y - x_j|) dy = Delta theta * int_0^R q_n(r) r dr,

the same for every position and orientation. ``G(0) = 0``, ``G(1) = Delta theta (1 - e^{-eta R}
(1 + eta R)) / eta^2`` and ``G(n) -> A = Delta theta R^2 / 2`` (the sector area) as
``n -> inf`` (for ``eta = 0``, ``G(n) = A`` for every ``n >= 1``).

Theorem (decay-aware bound)
---------------------------
For any deployment, any orientations and ANY schedule whatsoever (static or adaptive, randomised,
battery-aware, requesting every TTI), operated through eq. (4) from empty batteries,

    MEC <= UB_decay = min(1, N * Ghat(c) / L^2),    c = min(W, f_max (K W - 1) / K),

where ``Ghat`` is the piecewise-linear interpolation of ``G`` between the integers. Realisation by
realisation (no expectation), with the realised ``nbar_j = (1 / K) sum_w n_j(w)``,

    (1 / K) sum_w EffCov(w) <= (1 / K) sum_w min(1, sum_j G(n_j(w)) / L^2)          (per window)
                            <= min(1, sum_j Ghat(nbar_j) / L^2).                     (realised)

Proof.

1. *Union bound over devices.* For ``a_j in [0, 1]``, ``1 - prod_j (1 - a_j) <= min(1, sum_j a_j)``
   (induction: ``1 - (1 - s)(1 - a) = s + a - s a <= s + a``). With
   ``a_j = 1 - (1 - p_ij)^{n_j} = q_{n_j}(r_ij) 1[i in S_j]`` this bounds the detection
   probability of point ``i`` in a window by ``min(1, sum_j q_{n_j(w)}(r_ij) 1[i in S_j])``.

2. *Integrate over the region.* ``mean_i min(1, .) <= min(1, mean_i .)`` (``min`` is concave,
   or simply: both terms of the ``min`` bound the mean). Continuous region:
   ``(1 / L^2) int_{[0,L]^2} q_{n_j}(|y - x_j|) 1[y in S_j] dy <= G(n_j) / L^2``, the part of
   the sector outside the region only being dropped (a sector never gains by sticking out). So
   ``EffCov(w) <= min(1, sum_j G(n_j(w)) / L^2)``, the *per-window* bound.

3. *Concavity and Jensen.* ``G(n + 1) - G(n) = Delta theta int p (1 - p)^n r dr >= 0`` decreases
   in ``n`` (``(1 - p)^n`` does), so ``G`` is increasing with decreasing increments on the
   integers and ``Ghat`` is concave, increasing, ``Ghat(0) = 0``, ``Ghat = G`` on the integers.
   ``F(x) = min(1, sum_j Ghat(x_j) / L^2)`` is then concave on ``[0, inf)^N`` (a sum of concave
   functions, and the minimum of two concave functions) and non-decreasing in every ``x_j``.
   Jensen over the ``K`` windows: ``(1 / K) sum_w F(n(w)) <= F(nbar)``, the *realised* bound.
   Jensen over the randomness: ``E[F(nbar)] <= F(E[nbar])``.

4. *Energy.* Eq. (4) with ``E_C(t) <= B(t)`` (a device senses only when ``B(t) >= E_act``) gives
   ``B(t + 1) <= B(t) - E_C(t) + E_H(t)`` (the cap ``E_max`` only lowers it), hence, telescoping
   from ``B(0) = 0`` and using ``B(s) - E_C(s) >= 0``: ``sum_{t <= s} E_C(t) <= sum_{t < s} E_H(t)``
   for every TTI ``s``: *an activation in TTI ``s`` is paid by energy harvested before ``s``*. The
   full windows end at TTI ``K W - 1``, so, for every realisation and every schedule,
   ``sum_w n_j(w) <= (E_H / E_act) #{harvests of j in TTIs 0 .. K W - 2}``, whose expectation is
   ``(K W - 1) lambda E_H / E_act = f_max (K W - 1)`` by eq. (5). Together with ``n_j(w) <= W``:
   ``E[nbar_j] <= c``. ``F`` non-decreasing gives ``F(E[nbar]) <= F(c, ..., c) = UB_decay``.  QED

   The harvests of the dropped tail ``[K W, T)`` come after every counted activation, so they
   never enter; ``f_max T / K`` (the total harvest of the horizon per window, ``>= f_max W``)
   would also be a valid but weaker ``c``. With an initial charge ``B(0) = b`` E_act the same
   argument gives ``c = min(W, (f_max (K W - 1) + b) / K)`` (``initial_battery_e_act``).

Grid-aware variant (``resolution_m = h``)
-----------------------------------------
The simulator measures coverage as the mean over the ``P = (L / h)^2`` cell centres, i.e.
``(h^2 / L^2) sum_i``, and a sum over grid points can exceed the integral (a point next to a
device carries ``q = 1`` over a whole cell). Each point ``i`` owns its ``h x h`` cell ``C_i``;
the cells are disjoint and every ``y in C_i`` is within ``delta = h / sqrt(2)`` of ``i``. For a
point ``i in S_j`` at distance ``r_i``: ``|y - x_j| - delta <= r_i`` on ``C_i`` and ``q_n`` is
non-increasing, so ``h^2 q_n(r_i) <= int_{C_i} qt(|y - x_j|) dy`` with
``qt(r) = q_n(max(0, r - delta))``; and ``C_i`` lies in the ``delta``-dilation ``S^delta`` of the
sector. Summing over the disjoint cells,

    h^2 sum_{i in S_j} q_n(r_i) <= int_{S^delta} qt(|y - x_j|) dy  =  (wedge part) + (outside part).

*Wedge part.* Inside the FoV wedge, ``S^delta`` is exactly the wedge cut at radius ``R + delta``
(a wedge point beyond ``R`` is at distance ``r - R`` from the arc), so this part is
``Delta theta int_0^{R + delta} qt(r) r dr = Delta theta [delta^2 / 2 + int_0^R q_n(s) (s + delta) ds]``.

*Outside part.* A point ``y`` outside the wedge has its nearest point of ``S`` on one of the two
radii (a nearest point on the arc's interior would make ``y`` radial to it, hence in the wedge), so
``y`` lies in one of: (a) the ``R x delta`` strip along the outer side of a radius, where
``|y| >= s`` (``s`` the projection on the radius), so ``qt(|y|) <= q_n((s - delta)+)`` and the
strip carries at most ``delta min(R, delta + I0(n))``, ``I0(n) = int_0^R q_n``; (b) the quarter
disc of radius ``delta`` beyond an arc end (the normal cone there is a right angle), where
``|y| >= R``: at most ``(pi / 4) delta^2 q_n((R - delta)+)``; (c) for ``Delta theta <= pi``
only, the normal cone of the apex, a sector of angle ``pi - Delta theta`` and radius ``delta``,
weight at most 1 (for a reflex sector no outside point projects onto the apex). Hence

    G_h(n) = Delta theta [delta^2 / 2 + I1(n) + delta I0(n)]
             + 2 delta min(R, delta + I0(n)) + (pi / 2) delta^2 q_n((R - delta)+)
             + max(0, pi - Delta theta) delta^2 / 2                     (n >= 1;  G_h(0) = 0),

``I1(n) = int_0^R q_n(s) s ds``; for the full disc (360 deg) only the first line remains. At
``q = 1`` the outside part is ``2 R delta + (pi / 2 + max(0, pi - Delta theta) / 2) delta^2``,
which for a convex sector is exactly Steiner's ``|S^delta \ S| = Per delta + pi delta^2`` minus
the annulus piece; the ``2 Per delta + pi delta^2`` of
:func:`~aiotlib.model.coverage.paper_upper_bound` is valid too (for ``R`` not tiny against
``h``), but about twice as large and blind to the decay. Every term of ``G_h`` is concave and
non-decreasing in ``n`` on ``n >= 1`` (``q_n(r)``, ``I0``, ``I1`` are; a minimum of concave
functions is concave), and ``G_h(2) - G_h(1) <= G_h(1) - G_h(0)`` term by term, so ``G_h`` is
increasing with decreasing increments from ``G_h(0) = 0`` and steps 3-4 go through unchanged.
``delta`` is enlarged by the tolerances with which :func:`~aiotlib.model.geometry.in_sector`
makes the sector boundary inclusive (``1e-9`` relative on the range, ``1e-9`` rad on the half-FoV).

Comparison with the paper's bound
---------------------------------
The paper's bound (Sec. V, MODEL.md "Bounds") at the energy-neutral maximum ``f_j = f_max`` is
``UB_paper = min(1, N min(1, f_max W) A / L^2)``. Since ``Ghat`` is concave with ``Ghat(0) = 0``
it is linear on ``[0, 1]``: ``Ghat(x) = x G(1) <= x A``, and ``Ghat(x) <= sup G = A``; so
``Ghat(x) <= min(1, x) A``. With ``c <= f_max W`` and ``c <= W`` (``W >= 1``):
``Ghat(c) <= min(1, f_max W) A``, i.e. **UB_decay <= UB_paper always**, for every ``T`` (thanks to
``c <= f_max W``; with the weaker ``c = f_max T / K`` this could fail when ``T`` is not a multiple
of ``W`` and ``eta R`` is small). They coincide only when both saturate at 1, or when ``eta = 0``
and ``c >= 1``. The gain is two-fold: (i) the weight ``Ghat(c) / A`` replaces
``min(1, f W)``: with the decay one active TTI detects an event at ``r`` only with probability
``e^{-eta r}`` (``G(1) / A = 0.178`` for ``eta R = 3``), and a device must spend many TTIs to
approach the sector area (``G(n) -> A`` only logarithmically: ``q_n(r) ~ 1`` for
``r < ln(n) / eta``); (ii) it holds for every schedule, including adaptive, battery-aware ones.
The paper's bound evaluated at a method's own duty cycles ``f_j < f_max`` can be smaller than
``UB_decay``, but then it bounds only that method; ``UB_decay`` bounds every energy-neutral
operation. The grid-aware variants are ordered the same way whenever ``R >= h``: ``G_h`` is at most
its ``q = 1`` value ``A + Per delta + (pi / 2 + max(pi / 2, Delta theta / 2)) delta^2``, which is
below the paper's grid allowance ``A + 2 Per delta + pi delta^2`` once ``Per >= pi delta / 2``.
"""

from __future__ import annotations

import math
import numbers
from functools import lru_cache

import numpy as np

from aiotlib.errors import ConfigError
from aiotlib.model.geometry import BOUNDARY_TOL, EvaluationGrid, Sensor, angular_cos_limit

#: Gauss-Legendre nodes per panel of the composite rule.
_GL_NODES = 20


@lru_cache(maxsize=None)
def _legendre(n_nodes: int) -> tuple[np.ndarray, np.ndarray]:
    x, w = np.polynomial.legendre.leggauss(n_nodes)
    return x, w


def _panels(sensor: Sensor) -> int:
    """Panels of the composite rule on ``[0, R]``: at least 4 per decay length ``1 / eta``.

    ``q_n`` changes on the scale ``1 / eta`` whatever ``n`` (around ``r = ln(n) / eta``), and
    ``q_n`` is entire in ``r``, so 20 nodes per quarter decay length integrate it to rounding.
    """
    return int(min(2**16, max(16, math.ceil(4.0 * sensor.eta_per_m * sensor.r_max_m))))


def _radial_integrals(n: np.ndarray, sensor: Sensor) -> tuple[np.ndarray, np.ndarray]:
    """``I1(n) = int_0^R q_n(s) s ds`` and ``I0(n) = int_0^R q_n(s) ds`` for integer ``n >= 1``."""
    x, w = _legendre(_GL_NODES)
    m = _panels(sensor)
    r_max = sensor.r_max_m
    edges = np.linspace(0.0, r_max, m + 1)
    half = 0.5 * (edges[1:] - edges[:-1])
    s = (edges[:-1] + half)[:, None] + half[:, None] * x[None, :]  # (m, nodes)
    weights = (half[:, None] * w[None, :]).ravel()
    s = s.ravel()
    with np.errstate(divide="ignore"):
        log_miss = np.log1p(-np.exp(-sensor.eta_per_m * s))  # log(1 - p), -inf only where p == 1
    q = -np.expm1(np.asarray(n, dtype=np.float64)[:, None] * log_miss[None, :])  # (len(n), nodes); n >= 1
    # row-wise sums (not a matrix product), so G(n) does not depend on which other n share the call
    return np.sum(q * (weights * s)[None, :], axis=1), np.sum(q * weights[None, :], axis=1)


def _check_sensor(sensor: object) -> Sensor:
    if not isinstance(sensor, Sensor):
        raise ConfigError(f"sensor must be a Sensor, got {type(sensor).__name__}")
    return sensor


def _check_delta(delta_m: float) -> float:
    try:
        d = float(delta_m)
    except (TypeError, ValueError):
        raise ConfigError(f"delta_m={delta_m!r} must be a finite number >= 0") from None
    if not (math.isfinite(d) and d >= 0.0):
        raise ConfigError(f"delta_m={delta_m!r} must be a finite number >= 0")
    return d


def sector_detection_integral(n, sensor: Sensor, delta_m: float = 0.0) -> np.ndarray | float:
    """``G(n) = Delta theta int_0^R (1 - (1 - e^{-eta r})^n) r dr`` for integers ``n >= 0``, m^2.

    With ``delta_m = delta > 0`` it is the grid allowance ``G_h(n)`` of the module docstring: the
    bound on ``h^2 sum_{i in S} q_n(r_i)`` over the cell centres ``i`` of a grid with
    ``h = delta sqrt(2)`` (0 for ``n = 0``).

    Vectorised over ``n`` (any shape; a scalar gives a float); deterministic (a fixed composite
    Gauss-Legendre rule, 20 nodes on each of ``max(16, 4 eta R)`` panels, accurate to rounding;
    each ``n`` gives the same value whichever other ``n`` share the call).
    """
    sensor = _check_sensor(sensor)
    d = _check_delta(delta_m)
    arr = np.asarray(n)
    if arr.dtype == bool or not (np.issubdtype(arr.dtype, np.integer) or np.issubdtype(arr.dtype, np.floating)):
        raise ConfigError(f"n={n!r} must be integers >= 0")
    flat = arr.astype(np.float64).ravel()
    if np.any(~np.isfinite(flat)) or np.any(flat < 0) or np.any(flat != np.round(flat)):
        raise ConfigError(f"n={n!r} must be integers >= 0")
    alpha = math.radians(sensor.fov_deg)
    r_max = sensor.r_max_m
    out = np.zeros(flat.shape, dtype=np.float64)
    pos = flat >= 1
    if pos.any():
        uniq, inv = np.unique(flat[pos], return_inverse=True)
        i1, i0 = _radial_integrals(uniq, sensor)
        g = alpha * (0.5 * d * d + i1 + d * i0)
        if d > 0.0 and sensor.fov_deg < 360.0:
            p_end = math.exp(-sensor.eta_per_m * max(0.0, r_max - d))
            q_end = -np.expm1(uniq * math.log1p(-p_end)) if p_end < 1.0 else np.ones_like(uniq)
            g = (g + 2.0 * d * np.minimum(r_max, d + i0) + 0.5 * math.pi * d * d * q_end
                 + 0.5 * max(0.0, math.pi - alpha) * d * d)
        out[pos] = g[inv]
    out = out.reshape(arr.shape)
    return float(out) if out.ndim == 0 else out


def interpolated_detection_integral(x, sensor: Sensor, delta_m: float = 0.0) -> np.ndarray | float:
    """``Ghat(x)``: :func:`sector_detection_integral` linearly interpolated between integers, ``x >= 0``.

    Concave, non-decreasing, ``Ghat(0) = 0`` (module docstring, step 3). Only ``floor(x)`` and
    ``ceil(x)`` of each argument are integrated.
    """
    arr = np.asarray(x, dtype=np.float64)
    if np.any(~np.isfinite(arr)) or np.any(arr < 0):
        raise ConfigError(f"x={x!r} must be finite numbers >= 0")
    lo = np.floor(arr)
    frac = arr - lo
    both = sector_detection_integral(np.stack([lo, lo + 1.0]), sensor, delta_m)
    g_lo, g_hi = both[0], both[1]
    out = g_lo + frac * (g_hi - g_lo)
    return float(out) if out.ndim == 0 else out


def _grid_delta(sensor: Sensor, region_m: float, resolution_m: float | None) -> float:
    """``delta`` of the grid-aware variant: ``h / sqrt 2`` plus the sector-boundary tolerance."""
    if resolution_m is None:
        return 0.0
    EvaluationGrid(region_m, resolution_m)  # validates resolution_m (divides region_m)
    r = sensor.r_max_m * (1.0 + BOUNDARY_TOL)
    slack = sensor.r_max_m * BOUNDARY_TOL
    if sensor.fov_deg < 360.0:
        half = math.radians(sensor.fov_deg) / 2.0
        eps = math.acos(max(-1.0, angular_cos_limit(sensor.fov_deg))) - half  # angular slack of in_sector
        slack += r * max(0.0, eps)
    return (resolution_m / math.sqrt(2.0) + slack) * (1.0 + 1e-12)


def _check_positive_int(value, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or int(value) < minimum:
        raise ConfigError(f"{name}={value!r} must be an integer >= {minimum}")
    return int(value)


def _check_region(region_m) -> float:
    if isinstance(region_m, bool) or not isinstance(region_m, numbers.Real) or not (
        math.isfinite(region_m) and region_m > 0
    ):
        raise ConfigError(f"region_m={region_m!r} must be a finite number > 0")
    return float(region_m)


def activation_budget(f_max: float, window_tti: int, horizon_tti: int, initial_battery_e_act: float = 0.0) -> float:
    """``c = min(W, (f_max (K W - 1) + b) / K)``: the largest expected mean activations per window
    of one device (module docstring, step 4), ``K = floor(T / W)``, ``b`` the initial charge."""
    if isinstance(f_max, bool) or not isinstance(f_max, numbers.Real) or not (math.isfinite(f_max) and 0 < f_max <= 1):
        raise ConfigError(f"f_max={f_max!r} is outside the allowed range (0, 1]")
    w = _check_positive_int(window_tti, "window_tti", 1)
    t = _check_positive_int(horizon_tti, "horizon_tti", 1)
    if t < w:
        raise ConfigError(f"horizon_tti={horizon_tti!r} holds no full window of window_tti={window_tti!r}")
    b = float(initial_battery_e_act)
    if not (math.isfinite(b) and b >= 0):
        raise ConfigError(f"initial_battery_e_act={initial_battery_e_act!r} must be a finite number >= 0")
    k = t // w
    return min(float(w), (float(f_max) * (k * w - 1) + b) / k)


def decay_aware_upper_bound(
    n_devices: int, f_max: float, window_tti: int, horizon_tti: int, sensor: Sensor, region_m: float,
    resolution_m: float | None = None, *, initial_battery_e_act: float = 0.0,
) -> float:
    """``UB_decay = min(1, N Ghat(c) / L^2)``, ``c = min(W, f_max (K W - 1) / K)`` (module docstring).

    Bounds the mean effective coverage of every schedule of ``n_devices`` devices operated through
    eq. (4) from empty batteries (``initial_battery_e_act`` for another start), in expectation.
    With ``resolution_m = h`` it bounds coverage measured on the cell centres of a grid of spacing
    ``h`` (``G_h``), the variant the figures draw (``monte_carlo.decay_bound_row`` passes the
    profile's resolution); ``None`` gives the continuous bound (area integral, eq. 9), which the
    grid-aware one can exceed slightly on a coarse grid.
    """
    n = _check_positive_int(n_devices, "n_devices", 0)
    sensor = _check_sensor(sensor)
    region = _check_region(region_m)
    c = activation_budget(f_max, window_tti, horizon_tti, initial_battery_e_act)
    delta = _grid_delta(sensor, region, resolution_m)
    return float(min(1.0, n * interpolated_detection_integral(c, sensor, delta) / region**2))


def realised_upper_bound(
    counts: np.ndarray, sensor: Sensor, region_m: float, resolution_m: float | None = None, *, per_window: bool = False,
) -> float:
    """The bound of one realisation, from its window counts ``n_j(w)`` (shape ``(N, K)``).

    ``min(1, sum_j Ghat(nbar_j) / L^2)`` with the realised ``nbar_j = mean_w n_j(w)``, or with
    ``per_window=True`` the sharper ``mean_w min(1, sum_j G(n_j(w)) / L^2)``. Either holds for the
    realised mean effective coverage of that very run (no expectation; module docstring, steps
    1-3), whatever the positions, orientations and schedule.
    """
    counts = np.asarray(counts)
    if counts.ndim != 2 or counts.shape[1] == 0:
        raise ConfigError(f"counts must have shape (N, K) with K >= 1, got {counts.shape}")
    if np.any(counts < 0):
        raise ConfigError("counts must be >= 0")
    sensor = _check_sensor(sensor)
    region = _check_region(region_m)
    delta = _grid_delta(sensor, region, resolution_m)
    if per_window:
        g = sector_detection_integral(counts.astype(np.int64), sensor, delta)
        return float(np.mean(np.minimum(1.0, np.asarray(g).sum(axis=0) / region**2)))
    nbar = counts.mean(axis=1)
    return float(min(1.0, np.sum(interpolated_detection_integral(nbar, sensor, delta)) / region**2))
