"""Region, evaluation grid and directional sensing (paper Sec. II-A, eqs. 1-3).

Conventions (``shared/MODEL.md``):

* The region is the square ``[0, L] x [0, L]`` (metres).
* Evaluation points are the centres ``((i + 1/2) h, (k + 1/2) h)`` of a square grid of spacing
  ``h``; ``L / h`` must be an integer.
* A point at distance ``r`` and bearing ``beta`` from device ``j`` lies in its sector iff
  ``r <= r_max`` and (``fov = 360`` or the wrapped angle ``|beta - phi_j| <= fov / 2``).
  Boundaries are inclusive, up to a tolerance that absorbs rounding: ``r_max (1 + 1e-9)`` and
  ``fov / 2 + 1e-9`` rad (:func:`angular_cos_limit`).
* Detection probability in one TTI of an active device, eq. (3):
  ``p(r, theta) = psi(r) I(theta)`` with ``psi(r) = exp(-eta r)`` (eq. 2) and the indicator
  ``I`` of the FoV (eq. 1).

Angles are in degrees in every public signature (``orientation_deg``, ``fov_deg``), measured
counter-clockwise from the +x axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from aiotlib.errors import ConfigError, require_real

#: Tolerance that makes the sector boundaries inclusive despite floating-point rounding: relative on
#: the range (``r_max (1 + BOUNDARY_TOL)``), in radians on the half-FoV (:func:`angular_cos_limit`).
BOUNDARY_TOL = 1e-9


def angular_cos_limit(fov_deg: float) -> float:
    """``cos(min(pi, fov / 2 + BOUNDARY_TOL))``: a point at bearing ``beta`` is in the FoV (eq. 1)
    iff ``cos(beta - phi) >= `` this, i.e. ``|wrap(beta - phi)| <= fov / 2`` up to ``1e-9`` rad.

    The tolerance is an angle, so it is the same for every FoV (a tolerance on the cosine would
    widen a FoV of 0.001 deg several times over).
    """
    return math.cos(min(math.pi, math.radians(fov_deg) / 2.0 + BOUNDARY_TOL))


#: Longest sensing range (its square, the sector's area, must stay a float; 1e300 overflowed).
MAX_RANGE_M = 1e6


@dataclass(frozen=True)
class Sensor:
    """Directional sensing model shared by all devices (paper Table III).

    Attributes:
        fov_deg: FoV width ``Delta theta`` in degrees, in (0, 360].
        r_max_m: maximum sensing radius ``r_max`` in metres, > 0.
        eta_per_m: distance decay ``eta`` of ``psi(r) = exp(-eta r)`` in 1/m, >= 0.
    """

    fov_deg: float
    r_max_m: float
    eta_per_m: float

    def __post_init__(self) -> None:
        for name in ("fov_deg", "r_max_m", "eta_per_m"):
            require_real(getattr(self, name), f"sensor.{name}")
        if not (math.isfinite(self.fov_deg) and 0.0 < self.fov_deg <= 360.0):
            raise ConfigError(f"sensor.fov_deg={self.fov_deg!r} is outside the allowed range (0, 360]")
        if not (math.isfinite(self.r_max_m) and self.r_max_m > 0.0):
            raise ConfigError(f"sensor.r_max_m={self.r_max_m!r} must be a finite number > 0")
        if self.r_max_m > MAX_RANGE_M:
            raise ConfigError(f"sensor.r_max_m={self.r_max_m!r} must be at most {MAX_RANGE_M:g} m")
        if not (math.isfinite(self.eta_per_m) and self.eta_per_m >= 0.0):
            raise ConfigError(f"sensor.eta_per_m={self.eta_per_m!r} must be a finite number >= 0")

    @property
    def sector_area_m2(self) -> float:
        """Area of one sensing sector, ``(Delta theta / 2) r_max^2`` (Delta theta in radians)."""
        return 0.5 * math.radians(self.fov_deg) * self.r_max_m**2


def whole_cells(region_m: float, step_m: float, name: str) -> int:
    """Number of cells ``L / step`` of spacing ``step_m`` (metres, > 0) along a side ``region_m``
    (metres), which must be an integer (to within 1e-9 relative).

    Raises:
        ConfigError: naming ``name``, with the two nearest spacings that do divide the region,
            e.g. "0.3 ... use 0.298507 (67 cells) or 0.30303 (66 cells)".
    """
    n = region_m / step_m
    if abs(n - round(n)) > 1e-9 * max(1.0, n):
        nearest = dict.fromkeys((math.ceil(n), max(1, math.floor(n))))  # one entry where n < 1
        use = " or ".join(f"{region_m / k:.6g} ({k} cell{'s' if k > 1 else ''})" for k in nearest)
        raise ConfigError(f"{name}={step_m!r} does not divide the region ({region_m} m into {n:.6g} cells); use {use}")
    return int(round(n))


@dataclass(frozen=True)
class EvaluationGrid:
    """Square grid of evaluation points over ``[0, L]^2`` with spacing ``h``.

    Attributes:
        region_m: side ``L`` of the square region, metres.
        resolution_m: grid spacing ``h``, metres; ``L / h`` must be an integer.
    """

    region_m: float
    resolution_m: float

    def __post_init__(self) -> None:
        require_real(self.region_m, "region_m")
        require_real(self.resolution_m, "resolution_m")
        if not (math.isfinite(self.region_m) and self.region_m > 0):
            raise ConfigError(f"region_m={self.region_m!r} must be a finite number > 0")
        h = self.resolution_m
        if not (math.isfinite(h) and 0 < h <= self.region_m):
            raise ConfigError(f"resolution_m={h!r} must be in (0, region_m={self.region_m}]")
        whole_cells(self.region_m, h, "resolution_m")

    @property
    def n_side(self) -> int:
        """Number of points along each axis, ``L / h``."""
        return int(round(self.region_m / self.resolution_m))

    @property
    def n_points(self) -> int:
        """Total number of evaluation points ``P = (L / h)^2``."""
        return self.n_side**2

    def axis_m(self) -> np.ndarray:
        """Point-centre coordinates along one axis, shape ``(n_side,)``, metres."""
        return (np.arange(self.n_side, dtype=np.float64) + 0.5) * self.resolution_m

    def index_ranges(self, lo_m: np.ndarray, hi_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Half-open index ranges ``[i0, i1)`` of the point centres inside ``[lo_m, hi_m]`` (arrays)."""
        h = self.resolution_m
        i0 = np.maximum(0, np.ceil(np.asarray(lo_m, dtype=np.float64) / h - 0.5 - 1e-9)).astype(np.int64)
        i1 = np.minimum(self.n_side, np.floor(np.asarray(hi_m, dtype=np.float64) / h - 0.5 + 1e-9) + 1).astype(np.int64)
        return i0, np.maximum(i0, i1)

    def index_range(self, lo_m: float, hi_m: float) -> tuple[int, int]:
        """:meth:`index_ranges` for one interval."""
        i0, i1 = self.index_ranges(np.array([lo_m]), np.array([hi_m]))
        return int(i0[0]), int(i1[0])


#: Most orientations an optimiser may consider per position (every 0.1 degree).
MAX_ORIENTATIONS = 3600


def orientation_set(fov_deg: float, step_deg: float, name: str = "method.orientation_step_deg") -> np.ndarray:
    """``360 / step`` evenly spaced FoV centres from 0 degrees (a single one for FoV 360), degrees.

    At most ``MAX_ORIENTATIONS``; a finer step (or, with a default step derived from the FoV, a tiny
    FoV) raises :class:`ConfigError` naming ``name`` (the config key of the step) and the FoV."""
    n = 1 if fov_deg >= 360.0 else max(1, int(round(360.0 / step_deg)))
    if n > MAX_ORIENTATIONS:
        raise ConfigError(f"{name}={step_deg:g} (scenario.fov_deg={fov_deg:g}) gives {n:,} orientations per "
                          f"position; at most {MAX_ORIENTATIONS:,} (a step of at least 0.1 deg)")
    return np.arange(n) * (360.0 / n)


def wrap_angle_deg(angle_deg: np.ndarray | float) -> np.ndarray:
    """Wrap angles to ``[-180, 180)`` degrees."""
    return (np.asarray(angle_deg, dtype=np.float64) + 180.0) % 360.0 - 180.0


def in_sector(
    dx_m: np.ndarray, dy_m: np.ndarray, orientation_deg: float, sensor: Sensor
) -> np.ndarray:
    """FoV-and-range indicator ``I(theta) 1[r <= r_max]`` (eq. 1 and the support of eq. 2).

    Args:
        dx_m, dy_m: offsets of the points from the device, metres (broadcastable arrays).
        orientation_deg: centre ``phi_j`` of the device's FoV, degrees.
        sensor: the sensing model.

    Returns:
        Boolean array of the broadcast shape. A point at the device itself (r = 0) is inside.

    The angular test uses ``cos(angle(v, u)) >= cos(fov / 2)``, i.e. ``v . u >= r cos(fov / 2)``,
    which equals ``|wrap(beta - phi)| <= fov / 2`` for every fov in (0, 360] and needs no
    arctan2; a tolerance of ``1e-9`` rad keeps the boundary inclusive (:func:`angular_cos_limit`).
    """
    dx, dy = _float_offsets(dx_m, dy_m)
    if sensor.fov_deg >= 360.0:
        return dx * dx + dy * dy <= _range_limit_sq(sensor)
    return sector_distance(dx, dy, orientation_deg, sensor)[0]


def sector_distance(
    dx_m: np.ndarray, dy_m: np.ndarray, orientation_deg: float, sensor: Sensor
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`in_sector` and the distance ``r = sqrt(dx^2 + dy^2)`` (metres) of the same points,
    computed together (one ``dx^2 + dy^2``, one square root; the footprints need both).

    Returns:
        ``(inside, r)``: a boolean and a new float array (float32 for float32 offsets, else
        float64), both of the broadcast shape; ``inside`` is exactly :func:`in_sector`'s.
    """
    dx, dy = _float_offsets(dx_m, dy_m)
    range_sq, angular, ux, uy, cos_limit = sector_test(orientation_deg, sensor)
    r = np.asarray(dx * dx + dy * dy)  # an array even for scalar offsets (sqrt below is in place)
    inside = r <= range_sq
    np.sqrt(r, out=r)
    if angular:
        inside &= dx * ux + dy * uy >= r * cos_limit
    return inside, r


def sector_test(orientation_deg: float, sensor: Sensor) -> tuple[float, bool, float, float, float]:
    """The numbers of the sector test of :func:`sector_distance` (and so of :func:`in_sector`):
    ``(range_sq, angular, ux, uy, cos_limit)``. A point at offset ``(dx, dy)`` (metres) with
    ``r = sqrt(dx^2 + dy^2)`` is inside iff ``dx^2 + dy^2 <= range_sq`` and, where ``angular``
    (FoV < 360), ``dx ux + dy uy >= r cos_limit``: ``u = (cos phi, sin phi)`` the FoV's centre,
    ``cos_limit = cos(FoV / 2 + BOUNDARY_TOL)`` (:func:`angular_cos_limit`). The compiled footprint builders
    (:mod:`aiotlib.model.jit`) take these numbers, so their test is this one to the bit."""
    phi = math.radians(orientation_deg)
    return (_range_limit_sq(sensor), sensor.fov_deg < 360.0, math.cos(phi), math.sin(phi),
            angular_cos_limit(sensor.fov_deg))


def _float_offsets(dx_m: np.ndarray, dy_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The offsets as float64 arrays, or as they are when both are float32 (``precision="float32"``)."""
    dx, dy = np.asarray(dx_m), np.asarray(dy_m)
    if not (dx.dtype == np.float32 and dy.dtype == np.float32):
        dx, dy = dx.astype(np.float64, copy=False), dy.astype(np.float64, copy=False)
    return dx, dy


def _range_limit_sq(sensor: Sensor) -> float:
    """``(r_max (1 + BOUNDARY_TOL))^2``: the squared range test, inclusive at ``r_max``."""
    return (sensor.r_max_m * (1.0 + BOUNDARY_TOL)) ** 2


def detection_probability(
    dx_m: np.ndarray, dy_m: np.ndarray, orientation_deg: float, sensor: Sensor
) -> np.ndarray:
    """Per-TTI detection probability of an active device, eq. (3): ``exp(-eta r) I(theta)``.

    Shapes as in :func:`in_sector`; values in [0, 1], 0 outside the sector.
    """
    dx = np.asarray(dx_m, dtype=np.float64)
    dy = np.asarray(dy_m, dtype=np.float64)
    r = np.sqrt(dx * dx + dy * dy)
    return np.where(in_sector(dx, dy, orientation_deg, sensor), np.exp(-sensor.eta_per_m * r), 0.0)


def sector_bounding_box(
    x_m: float, y_m: float, orientation_deg: float, sensor: Sensor
) -> tuple[float, float, float, float]:
    """Axis-aligned bounding box ``(x_lo, x_hi, y_lo, y_hi)`` of one device's sensing sector, metres."""
    box = sector_bounding_boxes(np.array([x_m]), np.array([y_m]), np.array([orientation_deg]), sensor)[0]
    return float(box[0]), float(box[1]), float(box[2]), float(box[3])


def sector_bounding_boxes(
    x_m: np.ndarray, y_m: np.ndarray, orientation_deg: np.ndarray, sensor: Sensor
) -> np.ndarray:
    """Bounding boxes of the sensing sectors of N devices; shape ``(N, 4)``: x_lo, x_hi, y_lo, y_hi, metres.

    The box of a sector is spanned by its apex, the two arc end points and the arc's extreme
    points in the axis directions that fall inside the FoV; the kernels only touch grid points in
    this box (never a dense points x devices matrix).
    """
    x = np.asarray(x_m, dtype=np.float64)
    y = np.asarray(y_m, dtype=np.float64)
    o = np.asarray(orientation_deg, dtype=np.float64)
    r = sensor.r_max_m * (1.0 + BOUNDARY_TOL)
    if sensor.fov_deg >= 360.0:
        return np.stack([x - r, x + r, y - r, y + r], axis=1)
    half = sensor.fov_deg / 2.0
    angles = [o - half, o + half]
    inside = [np.ones_like(o, dtype=bool)] * 2
    for axis_deg in (0.0, 90.0, 180.0, 270.0):
        angles.append(np.full_like(o, axis_deg))
        inside.append(np.abs(wrap_angle_deg(axis_deg - o)) <= half)
    a = np.radians(np.stack(angles, axis=1))
    ok = np.stack(inside, axis=1)
    px = np.where(ok, x[:, None] + r * np.cos(a), x[:, None])
    py = np.where(ok, y[:, None] + r * np.sin(a), y[:, None])
    return np.stack([np.minimum(px.min(axis=1), x), np.maximum(px.max(axis=1), x),
                     np.minimum(py.min(axis=1), y), np.maximum(py.max(axis=1), y)], axis=1)
