"""Coverage metrics (paper eqs. 7-9) and the paper's upper bound, on a sparse sector kernel.

For a deployment of N devices and ``n_j(w)``, the number of TTIs device j sensed in window w,
the probability that an event at point i lasting the whole window is detected is

    EffCov_i(w) = 1 - prod_{t in w} prod_j (1 - delta_j(t) p_j(i))
                = 1 - exp( sum_j n_j(w) log(1 - p_j(i)) )                       (MODEL.md)

with ``p_j`` the per-TTI detection probability of eq. (3). With ``W = 1`` and
``n_j = delta_j(t)`` the same expression is the per-TTI sensing probability ``s(x, y, t)`` of
eq. (8), and its spatial mean is ``Cov(t)`` of eq. (9).

The kernel cuts the grid into tiles, visits in each tile only the devices whose sector bounding box
meets it, and accumulates ``n_j(w) log(1 - p_j(i))`` into a small per-tile buffer that stays in
cache. It never builds a points x devices matrix.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from numba import typed

from aiotlib.errors import ConfigError, check_memory, count_text, require_instance, require_vector
from aiotlib.model.geometry import EvaluationGrid, Sensor, sector_bounding_boxes, sector_distance, sector_test
from aiotlib.model.jit import (accumulate_tile, accumulate_tile_computed, log_miss_fill, nonzero_spans, row_modes, row_spans,
                               sparse_log_miss, spans_within, window_miss_sums)

#: log(1 - p) is clamped here so that p = 1 (a device exactly on a point) stays finite and exact
#: enough: exp(n * -745) is 1.0 for n = 0, the smallest subnormal (5e-324, so a coverage of 1.0
#: to the bit) for n = 1, and 0.0 for n >= 2.
LOG_FLOOR = -745.0

#: Default memory budget of the tile accumulator (and of cached footprints), bytes.
DEFAULT_MEMORY_BUDGET = 512 * 2**20


@dataclass(frozen=True)
class Layout:
    """Positions and orientations of N devices (the geometric part of a deployment).

    Attributes:
        x_m, y_m: device positions, metres, shape ``(N,)``.
        orientation_deg: FoV centres ``phi_j``, degrees, shape ``(N,)``.
        sensor: the shared sensing model.
    """

    x_m: np.ndarray
    y_m: np.ndarray
    orientation_deg: np.ndarray
    sensor: Sensor

    def __post_init__(self) -> None:
        """1-D arrays of finite numbers, all of one length, and a :class:`Sensor` (the arrays are
        neither copied nor converted)."""
        require_instance(self.sensor, Sensor, "layout.sensor")
        n = require_vector(self.x_m, "layout.x_m").shape[0]
        require_vector(self.y_m, "layout.y_m", n)
        require_vector(self.orientation_deg, "layout.orientation_deg", n)

    @property
    def n_devices(self) -> int:
        return int(np.asarray(self.x_m).shape[0])


@dataclass(frozen=True)
class Footprint:
    """``log(1 - p_j(i))`` of one device over the grid points of its sector's bounding box.

    Attributes:
        iy0, iy1, ix0, ix1: half-open index ranges of the box (rows are y, columns are x).
        log_miss: float64 array of shape ``(iy1 - iy0, ix1 - ix0)``; 0 outside the sector.
        spans: int64 array of shape ``(iy1 - iy0, 2)``: row r's non-zero entries lie in its columns
            ``[spans[r, 0], spans[r, 1])`` (the builders record where the sector is); None: not
            recorded (the tiled kernel then finds them).
    """

    iy0: int
    iy1: int
    ix0: int
    ix1: int
    log_miss: np.ndarray
    spans: np.ndarray | None = None

    def __post_init__(self) -> None:
        # the compiled kernels read each row inside its span unchecked (numba does not bounds-check)
        if self.spans is not None and not spans_fit(self.spans, self.iy1 - self.iy0, self.ix1 - self.ix0):
            raise ConfigError(f"Footprint: its spans are not ({self.iy1 - self.iy0}, 2) integer column ranges "
                              f"0 <= lo <= hi <= {self.ix1 - self.ix0} of its box's rows; build footprints with "
                              f"footprints(layout, grid)")


def spans_fit(spans: object, rows: int, cols: int) -> bool:
    """Whether ``spans`` can be a :class:`Footprint`'s ``spans`` of a ``rows`` x ``cols`` box: an integer
    array of shape (rows, 2) of column ranges ``0 <= lo <= hi <= cols``."""
    if not (isinstance(spans, np.ndarray) and spans.shape == (rows, 2) and spans.dtype.kind in "iu"):
        return False
    return bool(spans_within(spans[:, 0], spans[:, 1], np.full(rows, cols, dtype=np.int64)))


def device_boxes(x_m: np.ndarray, y_m: np.ndarray, orientation_deg: np.ndarray, sensor: Sensor,
                 grid: EvaluationGrid) -> np.ndarray:
    """Half-open index ranges ``(iy0, iy1, ix0, ix1)`` of the grid points in each sector's bounding
    box, int64 array of shape ``(N, 4)``."""
    b = sector_bounding_boxes(x_m, y_m, orientation_deg, sensor)
    ix0, ix1 = grid.index_ranges(b[:, 0], b[:, 1])
    iy0, iy1 = grid.index_ranges(b[:, 2], b[:, 3])
    return np.stack([iy0, iy1, ix0, ix1], axis=1).reshape(-1, 4)


def device_box(x_m: float, y_m: float, orientation_deg: float, sensor: Sensor, grid: EvaluationGrid) -> tuple[int, int, int, int]:
    """:func:`device_boxes` for one device."""
    box = device_boxes(np.array([x_m]), np.array([y_m]), np.array([orientation_deg]), sensor, grid)[0]
    return int(box[0]), int(box[1]), int(box[2]), int(box[3])


def log_miss_box(
    x_m: float, y_m: float, orientation_deg: float, sensor: Sensor, grid: EvaluationGrid,
    iy0: int, iy1: int, ix0: int, ix1: int, dtype: type = np.float64,
) -> np.ndarray:
    """``log(1 - p_j(i))`` (eqs. 1-3) on the grid points ``[iy0, iy1) x [ix0, ix1)``; 0 outside the sector.

    The numpy form, whole arrays at a time (libm's ``exp`` and ``log1p``): the float32 kernel's
    builder, and the reference the compiled float64 builders (:func:`device_footprint`,
    :func:`sparse_footprints` and the tiled kernel's pieces, all
    :func:`aiotlib.model.jit.row_log_miss`'s arithmetic) are tested against: the same sector
    points, to the bit, and values within a few ulp. ``dtype`` (float64, or float32 for
    ``precision="float32"``) is the arithmetic of every step after the offsets from the device, which are computed in float64 and then rounded (so a float32
    point is misplaced by at most 6e-8 of its distance from the device, not of its coordinate).
    """
    h = grid.resolution_m
    dx = ((np.arange(ix0, ix1, dtype=np.float64) + 0.5) * h - x_m).astype(dtype, copy=False)[None, :]
    dy = ((np.arange(iy0, iy1, dtype=np.float64) + 0.5) * h - y_m).astype(dtype, copy=False)[:, None]
    mask, r = sector_distance(dx, dy, orientation_deg, sensor)
    _log_miss(r, sensor.eta_per_m)
    r *= mask
    return r


def _log_miss(r: np.ndarray, eta_per_m: float) -> np.ndarray:
    """``max(log(1 - exp(-eta r)), LOG_FLOOR)`` of the distances ``r`` (metres), in place
    (r -> -eta r -> exp -> negate -> log1p in float64; r -> -eta r -> exp -> 1 - e -> log in
    float32); every footprint builder uses this one sequence."""
    r *= -eta_per_m
    np.exp(r, out=r)
    with np.errstate(divide="ignore"):  # p = 1 (a device on a point): log(0) = -inf, floored below
        if r.dtype == np.float32:
            # float32: ``log(1 - e)`` is as accurate as ``log1p(-e)`` here (for e >= 1/2 the difference
            # 1 - e is exact; below, it is rounded by at most half an ulp of a number in [1/2, 1)), and
            # numpy vectorises float32 ``log`` on CPUs where it does not vectorise ``log1p``
            np.subtract(np.float32(1.0), r, out=r)
            np.log(r, out=r)
        else:
            np.negative(r, out=r)
            np.log1p(r, out=r)
    np.maximum(r, LOG_FLOOR, out=r)
    return r


def device_footprint(x_m: float, y_m: float, orientation_deg: float, sensor: Sensor, grid: EvaluationGrid) -> Footprint:
    """Footprint of one device on ``grid`` (eqs. 1-3 evaluated on its sector's bounding box):
    :func:`log_miss_box`'s sector to the bit and its values within a few ulp, compiled
    (:func:`aiotlib.model.jit.log_miss_fill`, the transcendentals only inside the sector)."""
    box = device_box(x_m, y_m, orientation_deg, sensor, grid)
    return _filled_footprint(box, x_m, y_m, sensor, grid, sector_test(orientation_deg, sensor))


def _filled_footprint(box, x_m: float, y_m: float, sensor: Sensor, grid: EvaluationGrid, test: tuple) -> Footprint:
    """The :class:`Footprint` of a device at ``(x_m, y_m)`` on its box ``(iy0, iy1, ix0, ix1)``, with
    :func:`aiotlib.model.geometry.sector_test`'s numbers ``test = (range_sq, angular, ux, uy,
    cos_limit)`` (:func:`aiotlib.model.jit.log_miss_fill`)."""
    iy0, iy1, ix0, ix1 = (int(v) for v in box)
    range_sq, angular, ux, uy, cos_limit = test
    log_miss = np.empty((iy1 - iy0, ix1 - ix0), dtype=np.float64)
    spans = np.empty((iy1 - iy0, 2), dtype=np.int64)
    log_miss_fill(log_miss, spans, float(x_m), float(y_m), grid.resolution_m, iy0, ix0, range_sq, -sensor.eta_per_m,
                  angular, float(ux), float(uy), cos_limit, LOG_FLOOR)
    return Footprint(iy0, iy1, ix0, ix1, log_miss, spans)


def sector_directions(orientation_deg: np.ndarray, sensor: Sensor) -> tuple[np.ndarray, np.ndarray]:
    """:func:`aiotlib.model.geometry.sector_test`'s ``(ux, uy)`` of each orientation (N,), as the
    compiled builders take them (``math``'s ``cos`` and ``sin``, once per distinct orientation)."""
    o = np.asarray(orientation_deg, dtype=np.float64)
    ux, uy = np.empty(o.shape[0]), np.empty(o.shape[0])
    for angle in np.unique(o):
        _, _, ux[o == angle], uy[o == angle], _ = sector_test(float(angle), sensor)
    return ux, uy


def iter_footprints(layout: Layout, grid: EvaluationGrid) -> Iterator[Footprint]:
    """Footprints of all devices of ``layout``, one at a time (device order; each
    :func:`device_footprint`'s, the boxes and directions computed for all devices at once)."""
    sensor = layout.sensor
    xs, ys, os_ = (np.asarray(v, dtype=np.float64) for v in (layout.x_m, layout.y_m, layout.orientation_deg))
    boxes = device_boxes(xs, ys, os_, sensor, grid)
    range_sq, angular, _, _, cos_limit = sector_test(0.0, sensor)
    ux, uy = sector_directions(os_, sensor)
    for j in range(layout.n_devices):
        yield _filled_footprint(boxes[j], xs[j], ys[j], sensor, grid, (range_sq, angular, ux[j], uy[j], cos_limit))


def footprints(layout: Layout, grid: EvaluationGrid) -> list[Footprint]:
    """All footprints, kept in memory so that many count matrices can reuse them."""
    return list(iter_footprints(layout, grid))


def footprint_bytes(layout: Layout, grid: EvaluationGrid) -> int:
    """Upper estimate of the memory :func:`footprints` needs, bytes."""
    side = min(grid.n_side, 2 * math.ceil(layout.sensor.r_max_m / grid.resolution_m) + 2)
    return layout.n_devices * side * side * 8


def check_grid_memory(grid: EvaluationGrid, budget_bytes: int | None = None, name: str = "resolution_m") -> None:
    """Raise :class:`ConfigError` if one window of ``grid`` does not fit the machine's memory.

    The kernels need at least two float64 arrays of P points (the accumulator of one window and a
    temporary); anything beyond half of the physical memory is refused up front.
    """
    check_memory(2 * 8 * grid.n_points, f"{name}={grid.resolution_m!r} gives {count_text(grid.n_points)} evaluation points",
                 f"use a coarser {name}", budget_bytes)


@dataclass(frozen=True)
class SparseFootprint:
    """The non-zero ``log(1 - p_j(i))`` of one device: flat point indices and values (coarse grids)."""

    index: np.ndarray  # int64, row-major point index
    log_miss: np.ndarray  # float64, same length


def sparse_footprint(x_m: float, y_m: float, orientation_deg: float, sensor: Sensor, grid: EvaluationGrid) -> SparseFootprint:
    """:func:`device_footprint` as flat non-zero entries."""
    fp = device_footprint(x_m, y_m, orientation_deg, sensor, grid)
    ry, rx = np.nonzero(fp.log_miss)
    return SparseFootprint((ry + fp.iy0) * grid.n_side + (rx + fp.ix0), fp.log_miss[ry, rx])


@dataclass(frozen=True)
class SparseFootprints:
    """Many devices' sparse footprints in one CSR bank: entries of device ``s`` are
    ``index[ptr[s]:ptr[s + 1]]`` (flat point indices, row-major) and ``log_miss[...]``."""

    ptr: np.ndarray  # int64, (S + 1,)
    index: np.ndarray  # int64, (E,)
    log_miss: np.ndarray  # float64, (E,)


def sparse_footprints(
    x_m: np.ndarray, y_m: np.ndarray, orientation_deg: np.ndarray, sensor: Sensor, grid: EvaluationGrid,
) -> SparseFootprints:
    """:func:`sparse_footprint` of many devices at once, compiled (same values, bit for bit).

    Each device's sector box is visited once (:func:`aiotlib.model.jit.sparse_log_miss`): the
    points inside its sector (eqs. 1-3) with ``log(1 - p) != 0``, in row-major order, as
    :func:`log_miss_box` computes them.
    """
    x = np.ascontiguousarray(x_m, dtype=np.float64)
    y = np.ascontiguousarray(y_m, dtype=np.float64)
    o = np.asarray(orientation_deg, dtype=np.float64)
    boxes = device_boxes(x, y, o, sensor, grid)  # (S, 4): iy0, iy1, ix0, ix1
    range_sq, angular, _, _, cos_limit = sector_test(0.0, sensor)
    ux, uy = sector_directions(o, sensor)
    ptr, index, values = sparse_log_miss(x, y, boxes, grid.resolution_m, grid.n_side, range_sq, -sensor.eta_per_m,
                                         angular, ux, uy, cos_limit, LOG_FLOOR)
    return SparseFootprints(ptr, index, values)


@dataclass(frozen=True)
class SectorTable:
    """What :func:`sparse_footprints` computes per orientation, for a fixed set of orientations: each
    sector's bounding box relative to its apex, metres, ``(K, 4)`` (x_lo - x, x_hi - x, y_lo - y,
    y_hi - y: :func:`~aiotlib.model.geometry.sector_bounding_boxes` of an apex at the origin) and the
    directions ``ux``, ``uy`` (K,) of :func:`sector_directions`. Built once by :func:`sector_table`."""

    orientations_deg: np.ndarray
    box_offsets_m: np.ndarray
    ux: np.ndarray
    uy: np.ndarray
    sensor: Sensor


def sector_table(orientations_deg: np.ndarray, sensor: Sensor) -> SectorTable:
    """:class:`SectorTable` of ``orientations_deg`` (K,) for ``sensor``."""
    o = np.ascontiguousarray(orientations_deg, dtype=np.float64)
    origin = np.zeros(o.shape[0])
    ux, uy = sector_directions(o, sensor)
    return SectorTable(o, sector_bounding_boxes(origin, origin, o, sensor), ux, uy, sensor)


def sparse_footprints_of(x_m: np.ndarray, y_m: np.ndarray, orientation_index: np.ndarray, table: SectorTable,
                         grid: EvaluationGrid) -> SparseFootprints:
    """:func:`sparse_footprints` of devices oriented at ``table.orientations_deg[orientation_index]``,
    their boxes and directions looked up (RL's footprint bank calls it once per batch): the same
    footprints, bit for bit (tested). A box bound is ``x + offset``: rounding is monotone and
    ``x + 0 = x``, so ``fl(x + min(0, c))`` is ``min(x, fl(x + c))``, the bound
    :func:`~aiotlib.model.geometry.sector_bounding_boxes` takes over the sector's extreme points."""
    x = np.ascontiguousarray(x_m, dtype=np.float64)
    y = np.ascontiguousarray(y_m, dtype=np.float64)
    k = np.asarray(orientation_index, dtype=np.int64)
    offsets = table.box_offsets_m[k]
    ix0, ix1 = grid.index_ranges(x + offsets[:, 0], x + offsets[:, 1])
    iy0, iy1 = grid.index_ranges(y + offsets[:, 2], y + offsets[:, 3])
    boxes = np.stack([iy0, iy1, ix0, ix1], axis=1).reshape(-1, 4)
    sensor = table.sensor
    range_sq, angular, _, _, cos_limit = sector_test(0.0, sensor)
    ptr, index, values = sparse_log_miss(x, y, boxes, grid.resolution_m, grid.n_side, range_sq, -sensor.eta_per_m,
                                         angular, table.ux[k], table.uy[k], cos_limit, LOG_FLOOR)
    return SparseFootprints(ptr, index, values)


def effective_coverage_sparse(fps: list[SparseFootprint], counts: np.ndarray, n_points: int) -> np.ndarray:
    """``EffCov(w)`` from sparse footprints: one ``bincount`` per window over all devices' entries.

    Same quantity as :func:`evaluate_counts` (tests check it); the plain numpy reference of the
    compiled batch kernel RL training uses (:func:`aiotlib.model.jit.batched_sparse_coverage`).
    """
    counts = np.asarray(counts)
    index = np.concatenate([fp.index for fp in fps])
    values = np.concatenate([fp.log_miss for fp in fps])
    owner = np.repeat(np.arange(len(fps)), [fp.index.size for fp in fps])
    out = np.empty(counts.shape[1])
    for k in range(counts.shape[1]):
        s = np.bincount(index, weights=values * counts[owner, k], minlength=n_points)
        out[k] = 1.0 - np.exp(s).sum() / n_points
    return out


#: Side of the square tiles of grid points the kernel works on (the tile accumulator stays in cache).
TILE = 128


def _tiled_miss_sums(
    layout: Layout,
    counts: np.ndarray,
    grid: EvaluationGrid,
    fps: list[Footprint] | None,
    with_map: bool,
    memory_budget_bytes: int,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Sum over points of the miss probability ``exp(S_k(i))`` per window, and per-point map sums.

    ``S_k(i) = sum_j n_j(k) log(1 - p_j(i))``. The grid is cut into ``TILE x TILE`` tiles; for each
    tile only the devices whose sector box meets it are visited, and ``S`` lives in a small
    ``(K_chunk, tile)`` accumulator, so memory traffic stays in cache and nothing of size
    points x devices is ever built. Each tile's pieces of ``log(1 - p)`` come from the cached
    footprints ``fps`` (:func:`aiotlib.model.jit.accumulate_tile`), or are computed row by row where
    they are added (:func:`aiotlib.model.jit.accumulate_tile_computed`; the rows of the footprints,
    computed again for each chunk of windows where the budget cuts the windows into several). Both
    add a tile row by row, within a point in device order, so the result does not depend on the
    tiling or on the cache. Then each point's miss probability ``exp(S)`` (0 where it would be
    subnormal, below 2.2e-308: :func:`aiotlib.model.jit.vector_exp`).
    """
    n = grid.n_side
    n_dev, n_win = counts.shape
    sensor = layout.sensor
    xs, ys, os_ = (np.asarray(v, dtype=np.float64) for v in (layout.x_m, layout.y_m, layout.orientation_deg))
    if fps is not None:
        boxes = np.array([(fp.iy0, fp.iy1, fp.ix0, fp.ix1) for fp in fps], dtype=np.int64).reshape(-1, 4)
        arrays = typed.List([np.ascontiguousarray(fp.log_miss, dtype=np.float64).reshape(-1) for fp in fps])
        spans = np.concatenate([np.zeros((0, 2), dtype=np.int64)] + [
            nonzero_spans(np.ascontiguousarray(fp.log_miss, dtype=np.float64)) if fp.spans is None else fp.spans
            for fp in fps])
        first_span = np.concatenate(([0], np.cumsum(boxes[:, 1] - boxes[:, 0])[:-1])).astype(np.int64)
    else:
        boxes = device_boxes(xs, ys, os_, sensor, grid)
        range_sq, angular, _, _, cos_limit = sector_test(0.0, sensor)
        ux, uy = sector_directions(os_, sensor)
    active = counts.any(axis=1)
    miss_sum = np.zeros(n_win, dtype=np.float64)
    map_sum = np.zeros((n, n), dtype=np.float64) if with_map else None
    k_chunk = max(1, min(n_win, memory_budget_bytes // (8 * TILE * TILE)))
    acc_buf = np.empty(k_chunk * TILE * TILE, dtype=np.float64)
    counts_c = np.ascontiguousarray(counts, dtype=np.int64)
    for ty0 in range(0, n, TILE):
        ty1 = min(n, ty0 + TILE)
        rows = active & (boxes[:, 0] < ty1) & (boxes[:, 1] > ty0)
        for tx0 in range(0, n, TILE):
            tx1 = min(n, tx0 + TILE)
            hit = np.flatnonzero(rows & (boxes[:, 2] < tx1) & (boxes[:, 3] > tx0))  # device order
            n_pts = (ty1 - ty0) * (tx1 - tx0)
            if hit.size == 0:
                miss_sum += n_pts  # nobody covers this tile: every point misses (map stays 0)
                continue
            b = boxes[hit]
            iy0, iy1 = np.maximum(ty0, b[:, 0]), np.minimum(ty1, b[:, 1])  # each piece: the box inside the tile
            ix0, ix1 = np.maximum(tx0, b[:, 2]), np.minimum(tx1, b[:, 3])
            piece_rows, piece_cols = iy1 - iy0, ix1 - ix0
            if fps is not None:  # piece p: rows iy0.. of device hit[p]'s cached footprint, from column ix0
                which, stride, col0 = hit, b[:, 3] - b[:, 2], ix0 - b[:, 2]
                row0 = (iy0 - b[:, 0]) * stride
                span_at = first_span[hit] + (iy0 - b[:, 0])
            for k0 in range(0, n_win, k_chunk):
                k1 = min(n_win, k0 + k_chunk)
                acc = acc_buf[: (k1 - k0) * n_pts].reshape(k1 - k0, ty1 - ty0, tx1 - tx0)
                acc.fill(0.0)
                if fps is not None:
                    accumulate_tile(acc, arrays, which, row0, stride, col0, spans[:, 0], spans[:, 1], span_at,
                                    iy0 - ty0, ix0 - tx0, piece_rows, piece_cols, counts_c, hit, k0)
                else:  # each piece row computed where it is added
                    accumulate_tile_computed(acc, xs[hit], ys[hit], iy0, ix0, iy0 - ty0, ix0 - tx0, piece_rows,
                                             piece_cols, grid.resolution_m, range_sq, -sensor.eta_per_m, angular,
                                             ux[hit], uy[hit], cos_limit, LOG_FLOOR, counts_c, hit, k0)
                # acc is now exp(S): each point's miss probability in each window
                miss_sum[k0:k1] += acc.reshape(k1 - k0, -1).sum(axis=1)
                if map_sum is not None:
                    map_sum[ty0:ty1, tx0:tx1] += (k1 - k0) - acc.sum(axis=0)
    return miss_sum, map_sum


#: Arithmetic of :func:`evaluate_counts`: ``"float64"`` (the default, every result of the artefact) or
#: ``"float32"`` (opt-in, differences of order 1e-6; twice as fast at fine resolution while the float64
#: path took numpy's ``exp`` and ``log1p``, no faster since it takes ``jit.vector_exp``: ``make bench``).
PRECISIONS = ("float64", "float32")

#: float32 represents every integer count up to this exactly.
FLOAT32_MAX_COUNT = 2**24


def _tiled_miss_sums_float32(
    layout: Layout,
    counts: np.ndarray,
    grid: EvaluationGrid,
    with_map: bool,
    memory_budget_bytes: int,
) -> tuple[np.ndarray, np.ndarray | None]:
    """:func:`_tiled_miss_sums` in float32, with ``S`` of a tile as one matrix product.

    Same sums, other arithmetic: per band of ``TILE`` grid rows, each device's strip of
    ``log(1 - p_j(i))`` (eqs. 1-3) is computed in float32 (numpy's vectorised float32 ``exp`` and
    ``log``, as ``log(1 - e)``: see :func:`_log_miss`; twice the lanes of float64); per tile, the pieces of the J devices that meet it are
    gathered into a dense ``L`` (J, tile points) and ``S_k(i) = sum_j n_j(k) L_j(i)`` (EffCov's exponent) is the
    float32 product ``n^T L`` (BLAS), whose order of summation is BLAS's, not the device order.
    The miss probabilities ``exp(S)`` are summed per window in float64. Deterministic on a machine
    (BLAS splits a product over its outputs, never over the sum; 1 and 2 BLAS threads gave the
    same bits here).

    Memory, each part within ``memory_budget_bytes``: the ``(K_chunk, tile)`` accumulator (windows
    in chunks), ``L`` (devices in groups, their products summed), and the strips of one band (40 MB
    at h = 1 cm, N = 400; where a band's would not fit, the band is cut into column chunks of whole
    tiles).
    """
    n = grid.n_side
    n_dev, n_win = counts.shape
    sensor = layout.sensor
    xs, ys, os_ = (np.asarray(v, dtype=np.float64) for v in (layout.x_m, layout.y_m, layout.orientation_deg))
    boxes = device_boxes(xs, ys, os_, sensor, grid)
    active = counts.any(axis=1)
    weights = np.ascontiguousarray(counts, dtype=np.float32)  # exact: counts < FLOAT32_MAX_COUNT
    miss_sum = np.zeros(n_win, dtype=np.float64)
    map_sum = np.zeros((n, n), dtype=np.float64) if with_map else None
    tile_bytes = 4 * TILE * TILE
    k_chunk = max(1, min(n_win, memory_budget_bytes // tile_bytes))
    group = max(1, memory_budget_bytes // tile_bytes)  # devices per product
    acc_buf = np.empty(k_chunk * TILE * TILE, dtype=np.float32)
    gather_buf = np.empty(0, dtype=np.float32)
    # column chunk of a band (whole tiles) such that its strips fit the budget
    starts = np.arange(0, n, TILE)
    rows_in = np.clip(np.minimum(starts[:, None] + TILE, boxes[None, :, 1]) - np.maximum(starts[:, None], boxes[None, :, 0]),
                      0, None)
    band_bytes = float((4 * rows_in * (boxes[:, 3] - boxes[:, 2]) * active).sum(axis=1).max(initial=0))
    n_tiles_x = -(-n // TILE)
    chunk = TILE * max(1, min(n_tiles_x, int(n_tiles_x * memory_budget_bytes // max(band_bytes, 1.0))))
    for ty0 in range(0, n, TILE):
        ty1 = min(n, ty0 + TILE)
        band = np.flatnonzero(active & (boxes[:, 0] < ty1) & (boxes[:, 1] > ty0))
        for c0 in range(0, n, chunk):
            c1 = min(n, c0 + chunk)
            sel = band[(boxes[band, 2] < c1) & (boxes[band, 3] > c0)]
            strips = {}  # device -> (first column, its box's rows inside the band and columns inside the chunk)
            for j in sel:
                iy0, iy1 = max(ty0, boxes[j, 0]), min(ty1, boxes[j, 1])
                ix0, ix1 = max(c0, boxes[j, 2]), min(c1, boxes[j, 3])
                strip = log_miss_box(float(xs[j]), float(ys[j]), float(os_[j]), sensor, grid,
                                     int(iy0), int(iy1), int(ix0), int(ix1), dtype=np.float32)
                strips[int(j)] = (int(ix0), strip)
            for tx0 in range(c0, c1, TILE):
                tx1 = min(c1, tx0 + TILE)
                th, tw = ty1 - ty0, tx1 - tx0
                hit = sel[(boxes[sel, 2] < tx1) & (boxes[sel, 3] > tx0)]
                if hit.size == 0:
                    miss_sum += th * tw  # nobody covers this tile: every point misses (map stays 0)
                    continue
                groups = [hit[g : g + group] for g in range(0, hit.size, group)]
                if gather_buf.size < min(hit.size, group) * th * tw:
                    gather_buf = np.empty(min(hit.size, group) * TILE * TILE, dtype=np.float32)
                gathered = None
                for k0 in range(0, n_win, k_chunk):
                    k1 = min(n_win, k0 + k_chunk)
                    acc = acc_buf[: (k1 - k0) * th * tw].reshape(k1 - k0, th * tw)
                    for g, sub in enumerate(groups):
                        if gathered is None or len(groups) > 1:
                            gathered = _gather_pieces(gather_buf, sub, strips, boxes, ty0, ty1, tx0, tx1)
                        if g == 0:
                            np.matmul(weights[sub, k0:k1].T, gathered, out=acc)  # S_k(i), EffCov's exponent, (K_chunk, tile)
                        else:
                            acc += weights[sub, k0:k1].T @ gathered
                    np.exp(acc, out=acc)  # miss probability of each point in each window
                    miss_sum[k0:k1] += acc.sum(axis=1, dtype=np.float64)
                    if map_sum is not None:
                        map_sum[ty0:ty1, tx0:tx1] += ((k1 - k0) - acc.sum(axis=0, dtype=np.float64)).reshape(th, tw)
    return miss_sum, map_sum


def _gather_pieces(buf: np.ndarray, devices: np.ndarray, strips: dict, boxes: np.ndarray,
                   ty0: int, ty1: int, tx0: int, tx1: int) -> np.ndarray:
    """``L`` (len(devices), tile points): each device's float32 piece of the tile, 0 elsewhere."""
    th, tw = ty1 - ty0, tx1 - tx0
    log_miss = buf[: devices.size * th * tw].reshape(devices.size, th, tw)
    log_miss.fill(0.0)
    for q, j in enumerate(devices):
        col0, strip = strips[int(j)]
        iy0, iy1 = max(ty0, boxes[j, 0]), min(ty1, boxes[j, 1])
        ix0, ix1 = max(tx0, boxes[j, 2]), min(tx1, boxes[j, 3])
        log_miss[q, iy0 - ty0 : iy1 - ty0, ix0 - tx0 : ix1 - tx0] = strip[:, ix0 - col0 : ix1 - col0]
    return log_miss.reshape(devices.size, th * tw)


@dataclass(frozen=True)
class CoverageResult:
    """Output of :func:`evaluate_counts`.

    Attributes:
        window_effective_coverage: ``EffCov(w)`` for each window, shape ``(K,)``.
        time_coverage_map: per-point mean over windows of the detection probability in the
            window, shape ``(n_side, n_side)`` (rows are y, columns are x), or None if not asked.
    """

    window_effective_coverage: np.ndarray
    time_coverage_map: np.ndarray | None

    @property
    def mean_effective_coverage(self) -> float:
        """Mean of ``EffCov`` over the windows of the horizon."""
        return float(np.mean(self.window_effective_coverage))


#: The window-by-window kernel needs a whole-grid accumulator; up to this many points (h >= 2 cm on
#: 20 m) it stays in cache and that kernel may be used, above it the tiled one always is.
SPARSE_MAX_POINTS = 1_000_000

#: Without precomputed packed footprints, the window-by-window kernel is used only while at most
#: this fraction of the (device, window) pairs deviate from the device's modal count: above it,
#: packing the footprints (two exp per footprint point) costs more than the tiled kernel's whole
#: evaluation (README, "The model", Coverage). With packed footprints given (Monte Carlo runs of one
#: layout) the window kernel is always used below ``SPARSE_MAX_POINTS``.
WINDOW_MAX_DEVIATING = 0.5


def window_baseline(
    counts: np.ndarray, grid: EvaluationGrid, requests: np.ndarray | None = None,
    box_sizes: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray] | None:
    """Baselines for the window-by-window kernel (:func:`aiotlib.model.jit.window_miss_sums`), or
    None where the tiled kernel is used (grids of more than ``SPARSE_MAX_POINTS`` points).

    Returns ``(base (G, N), group (K,))``: window k is computed from the baseline counts
    ``base[group[k]]``, visiting only the devices whose count differs. Two candidates, the one with
    the smaller estimated work is returned:

    * each device's modal window count (G = 1): few deviate where few devices sense (short t_ev or
      small f_max; the mode is then 0) or few requests are refused (a static period that divides
      the window: the mode is the number of requests);
    * with ``requests`` (the counts the schedule asked for, ``(N, K)``), one baseline per distinct
      request pattern: only the refused requests deviate. Periodic schedules repeat their pattern
      (t_ev = 10 ms, f = 0.01: every 10 windows), so G is small where the mode is 0 and the
      sensing devices change from window to window.

    The work of a candidate is estimated as ``sum over deviating (device, window) pairs of the
    device's box size`` plus, per baseline, its devices' boxes and the grid (``box_sizes`` (N,),
    entries per device; all 1 if not given).
    """
    if grid.n_points > SPARSE_MAX_POINTS:
        return None
    return choose_baseline(counts, requests, box_sizes, grid.n_points)


def choose_baseline(counts: np.ndarray, requests: np.ndarray | None, box_sizes: np.ndarray | None,
                    n_points: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`window_baseline`'s choice for counts ``(N, K)`` on a grid of ``n_points`` points."""
    counts = np.ascontiguousarray(counts, dtype=np.int64)
    n_dev, n_win = counts.shape
    size = np.ones(n_dev) if box_sizes is None else np.asarray(box_sizes, dtype=np.float64)
    mode = row_modes(counts)
    best = (mode[None, :], np.zeros(n_win, dtype=np.int64))
    work = float(size @ (counts != mode[:, None]).sum(axis=1)) + float(size @ (mode > 0)) + n_points
    if requests is not None:
        requests = np.asarray(requests, dtype=np.int64)
        if requests.shape != counts.shape:
            raise ConfigError(f"requests has shape {requests.shape}, counts {counts.shape}")
        patterns, group = distinct_columns(requests)
        work_r = float(size @ (counts != requests).sum(axis=1)) + float(((patterns > 0) @ size).sum()) \
            + patterns.shape[0] * n_points
        if work_r < work:
            best = (patterns, group)
    return best


def distinct_columns(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct columns of an int64 ``(N, K)`` array, as rows ``(G, N)``, and each column's index
    ``(K,)`` among them (``rows[index].T == a``), in order of first appearance.

    Columns are grouped by two independent 64-bit hashes and the grouping is verified exactly; on
    a collision (never seen) :func:`numpy.unique` on the columns themselves decides."""
    a = np.ascontiguousarray(a, dtype=np.int64)
    weights = np.random.default_rng(0x5EED).integers(1, 2**62, size=(2, a.shape[0]), dtype=np.int64)
    with np.errstate(over="ignore"):
        keys = (weights @ a).T  # (K, 2); int64 arithmetic wraps: a hash, not a number
    for by in (keys, a.T):
        _, first, index = np.unique(by, axis=0, return_index=True, return_inverse=True)
        rank = np.empty(first.size, dtype=np.int64)
        rank[np.argsort(first, kind="stable")] = np.arange(first.size)  # groups by first appearance
        index = rank[index.reshape(-1)]
        rows = np.ascontiguousarray(a[:, np.sort(first)].T)
        if np.array_equal(rows[index].T, a):
            break
    return rows, index


def deviating_fraction(counts: np.ndarray, baseline: tuple[np.ndarray, np.ndarray]) -> float:
    """Fraction of the (device, window) pairs whose count differs from its window's baseline."""
    counts = np.asarray(counts)
    base, group = baseline
    return float(np.count_nonzero(counts != base[group].T)) / max(1, counts.size)


@dataclass(frozen=True)
class PackedFootprints:
    """Footprints of N devices in one flat array, with what the window kernel multiplies by.

    Attributes:
        boxes: int64 (N, 4), each device's box ``iy0, iy1, ix0, ix1``.
        offsets: int64 (N + 1,); device j's row-major box is ``log_miss[offsets[j]:offsets[j + 1]]``.
        log_miss: ``log(1 - p_j(i))`` (0 outside the sector); ``miss`` = ``1 - p_j(i)`` and
            ``inverse`` = ``1 / (1 - p_j(i))`` (inf where ``p = 1``), same shape.
        deepest: ``-min_i log(1 - p_j(i))`` per device, (N,).
        first, span_lo, span_hi: where each footprint row is non-zero
            (:func:`aiotlib.model.jit.row_spans`), computed once per layout.
    """

    boxes: np.ndarray
    offsets: np.ndarray
    log_miss: np.ndarray
    miss: np.ndarray
    inverse: np.ndarray
    deepest: np.ndarray
    first: np.ndarray
    span_lo: np.ndarray
    span_hi: np.ndarray

    def __post_init__(self) -> None:
        # the compiled kernels read each row inside its span unchecked (numba does not bounds-check)
        if not packed_spans_fit(self, np.asarray(self.boxes).reshape(-1, 4)):
            raise ConfigError("PackedFootprints: its miss, inverse, deepest, first, span_lo or span_hi arrays do not "
                              "fit its boxes; build it with pack_footprints(footprints(layout, grid))")

    def arrays(self) -> tuple[np.ndarray, ...]:
        """The first nine arguments of :func:`aiotlib.model.jit.window_miss_sums`."""
        return (self.boxes, self.offsets, self.log_miss, self.miss, self.inverse, self.deepest,
                self.first, self.span_lo, self.span_hi)


def product_factors(log_miss: np.ndarray, offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """What the window kernels' product path multiplies by, from footprints stored back to back.

    Args:
        log_miss: ``log(1 - p)`` of S footprints, device s at ``log_miss[offsets[s]:offsets[s + 1]]``.
        offsets: int64 (S + 1,).

    Returns:
        ``miss = exp(log_miss)``, ``inverse = exp(-log_miss)`` (inf where ``p = 1``), both shaped
        like ``log_miss``, and ``deepest`` (S,), ``-min log_miss`` of each footprint (0 if empty).
    """
    with np.errstate(over="ignore"):
        miss, inverse = np.exp(log_miss), np.exp(-log_miss)
    sizes = np.diff(offsets)
    deepest = np.zeros(sizes.shape[0])
    nonempty = sizes > 0
    if nonempty.any():
        deepest[nonempty] = -np.minimum.reduceat(log_miss, offsets[:-1][nonempty])
    return miss, inverse, np.maximum(deepest, 0.0)


def pack_footprints(fps: list[Footprint]) -> PackedFootprints:
    """:class:`PackedFootprints` of a list of footprints (compute once per layout, reuse across runs)."""
    boxes = np.array([(fp.iy0, fp.iy1, fp.ix0, fp.ix1) for fp in fps], dtype=np.int64).reshape(-1, 4)
    sizes = np.array([fp.log_miss.size for fp in fps], dtype=np.int64)
    offsets = np.concatenate(([0], np.cumsum(sizes))).astype(np.int64)
    flat = np.concatenate([fp.log_miss.ravel() for fp in fps]) if fps else np.zeros(0)
    return PackedFootprints(boxes, offsets, flat, *product_factors(flat, offsets), *row_spans(boxes, offsets, flat))


#: Largest activity count accepted: far above any window (10^6 TTIs is 1000 s at 1 ms), far below int64's range.
MAX_COUNT = 2**40


def check_counts(counts: np.ndarray, n_devices: int) -> np.ndarray:
    """``n_j(w)`` as an array of shape ``(N, K)``, K >= 1, of whole numbers in ``[0, MAX_COUNT]``
    (integers, or floats with integral values); else :class:`ConfigError` naming ``counts``."""
    counts = np.asarray(counts)
    if counts.dtype.kind not in "iuf":
        raise ConfigError(f"counts must be integers, got dtype {counts.dtype}")
    if counts.ndim != 2 or counts.shape[0] != n_devices:
        raise ConfigError(f"counts must have shape (N={n_devices}, K), got {counts.shape}")
    if counts.shape[1] == 0:
        raise ConfigError("counts has no window (K = 0): the horizon must hold at least one event window")
    if counts.dtype.kind == "f" and not (np.all(np.isfinite(counts)) and np.all(counts == np.floor(counts))):
        raise ConfigError("counts must be whole numbers (no NaN, inf or fractions)")
    if np.any(counts < 0):
        raise ConfigError("counts must be >= 0")
    if counts.size and counts.max() > MAX_COUNT:
        raise ConfigError(f"counts must be at most {MAX_COUNT} (got {counts.max()})")
    return counts


def check_in_region(layout: Layout, region_m: float) -> None:
    """Every device inside the region ``[0, L]^2``; else :class:`ConfigError` naming the first one outside."""
    x, y = np.asarray(layout.x_m), np.asarray(layout.y_m)
    outside = (x < 0) | (x > region_m) | (y < 0) | (y > region_m)
    if np.any(outside):
        j = int(np.flatnonzero(outside)[0])
        raise ConfigError(f"layout: device {j} at ({float(x[j]):g}, {float(y[j]):g}) m lies outside the region "
                          f"[0, {region_m:g}]^2 ({int(outside.sum())} devices outside)")


def evaluate_counts(
    layout: Layout,
    counts: np.ndarray,
    grid: EvaluationGrid,
    *,
    with_map: bool = False,
    fps: list[Footprint] | None = None,
    memory_budget_bytes: int = DEFAULT_MEMORY_BUDGET,
    packed: PackedFootprints | None = None,
    requests: np.ndarray | None = None,
    precision: str = "float64",
) -> CoverageResult:
    """Effective coverage of each window from the per-window activity counts (MODEL.md; eq. 9's Cov(t) is the case W = 1).

    Args:
        layout: positions and orientations of the N devices.
        counts: ``n_j(w)`` >= 0, integer array of shape ``(N, K)``.
        grid: evaluation grid.
        with_map: also return the time-coverage map (mean over windows per point).
        fps: precomputed :func:`footprints` of ``layout`` on ``grid`` (reused across calls).
        packed: :func:`pack_footprints` of ``fps`` (reused across calls; the window kernel's input).
        requests: optional ``(N, K)`` counts the schedule asked for (the window kernel may then
            share one baseline between windows with the same request pattern; no effect on the result).
        memory_budget_bytes: bound on the tile accumulator; windows are processed in chunks.
        precision: ``"float64"`` (default) or ``"float32"``: the footprints and sums in float32 and
            each tile's sums as one matrix product (:func:`_tiled_miss_sums_float32`); about twice
            as fast at fine resolution, results within about 1e-6 of float64 (``fps`` and ``packed``,
            float64, are not taken).

    Two kernels give the same numbers (tested): the tiled one (every window, tile by tile) and,
    on a grid of at most ``SPARSE_MAX_POINTS`` points, the compiled window-by-window one, which
    visits per window only the devices whose count differs from their modal count
    (:func:`window_baseline`, :func:`aiotlib.model.jit.window_miss_sums`): always with ``packed``,
    else where at most ``WINDOW_MAX_DEVIATING`` of the pairs deviate.

    Returns:
        A :class:`CoverageResult`.
    """
    require_instance(layout, Layout, "layout")
    require_instance(grid, EvaluationGrid, "grid")
    counts = check_counts(counts, layout.n_devices)
    check_in_region(layout, grid.region_m)
    check_grid_memory(grid)
    if precision not in PRECISIONS:
        raise ConfigError(f"precision={precision!r} must be one of {', '.join(PRECISIONS)}")
    if precision == "float32":
        if fps is not None or packed is not None:
            raise ConfigError("precision='float32' computes its own float32 footprints; fps and packed are float64")
        if counts.size and counts.max() >= FLOAT32_MAX_COUNT:
            raise ConfigError(f"precision='float32' needs counts below 2**24 (got {int(counts.max())}); use float64")
        miss_sum, map_sum = _tiled_miss_sums_float32(layout, counts, grid, with_map, memory_budget_bytes)
    else:
        miss_sum, map_sum = _float64_miss_sums(layout, counts, grid, with_map, fps, memory_budget_bytes, packed,
                                               requests)
    eff = 1.0 - miss_sum / grid.n_points
    cmap = None if map_sum is None else map_sum / counts.shape[1]
    return CoverageResult(window_effective_coverage=eff, time_coverage_map=cmap)


def check_footprints_match(fps: list[Footprint] | PackedFootprints, boxes: np.ndarray, grid: EvaluationGrid) -> None:
    """Raise :class:`ConfigError` unless precomputed footprints (a :func:`footprints` list or
    :func:`pack_footprints`) belong to the layout whose sector boxes on ``grid`` are ``boxes``
    (int64 (N, 4), :func:`device_boxes`): same number of devices, same boxes, arrays of the boxes' sizes.
    Footprints of another layout or another grid would otherwise give a wrong coverage silently."""
    n = boxes.shape[0]
    packed = isinstance(fps, PackedFootprints)
    name = "packed" if packed else "fps"
    if packed:
        given = np.asarray(fps.boxes)
    else:
        given = np.array([(fp.iy0, fp.iy1, fp.ix0, fp.ix1) for fp in fps], dtype=np.int64).reshape(-1, 4)
    if given.shape[0] != n:
        raise ConfigError(f"{name} has {given.shape[0]} footprints for N={n} devices")
    if not np.array_equal(given, boxes):
        raise ConfigError(f"{name} does not belong to this layout on this grid (h={grid.resolution_m:g} m): its "
                          f"sector boxes differ from the layout's; compute it with footprints(layout, grid)")
    if packed:  # the flat array's segments must be the boxes' areas, and tile the whole array
        area = (boxes[:, 1] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 2])
        offsets = np.asarray(fps.offsets)
        shaped = (offsets.shape == (n + 1,) and offsets[0] == 0 and offsets[-1] == np.size(fps.log_miss)
                  and np.array_equal(np.diff(offsets), area))
    else:  # each array must have its own box's shape (the boxes being the layout's, checked above)
        shaped = all(fp.log_miss.shape == (fp.iy1 - fp.iy0, fp.ix1 - fp.ix0) for fp in fps)
    if not shaped:
        raise ConfigError(f"{name}: a footprint's array does not have its box's shape")


def packed_spans_fit(packed: PackedFootprints, boxes: np.ndarray) -> bool:
    """Whether the arrays of ``packed`` beside its ``log_miss`` fit the boxes (int64 (N, 4)): ``miss`` and
    ``inverse`` of its size, ``deepest`` (N,), ``first`` the running sum of the boxes' rows and
    ``span_lo``/``span_hi`` column ranges of those rows within each box's width."""
    rows = np.maximum(boxes[:, 1] - boxes[:, 0], 0)  # as row_spans counts them
    widths = boxes[:, 3] - boxes[:, 2]
    size = np.size(packed.log_miss)
    first = np.asarray(packed.first)
    lo, hi = np.asarray(packed.span_lo), np.asarray(packed.span_hi)
    if (np.size(packed.miss) != size or np.size(packed.inverse) != size or np.shape(packed.deepest) != rows.shape
            or not np.array_equal(first, np.concatenate(([0], np.cumsum(rows))))
            or lo.shape != (int(rows.sum()),) or hi.shape != lo.shape or lo.dtype.kind not in "iu"
            or hi.dtype.kind not in "iu"):
        return False
    return bool(spans_within(lo, hi, np.repeat(widths, rows)))


def _float64_miss_sums(layout: Layout, counts: np.ndarray, grid: EvaluationGrid, with_map: bool,
                       fps: list[Footprint] | None, memory_budget_bytes: int, packed: PackedFootprints | None,
                       requests: np.ndarray | None) -> tuple[np.ndarray, np.ndarray | None]:
    """The float64 kernels of :func:`evaluate_counts`: the window kernel where it pays, else the tiled one."""
    bx = device_boxes(np.asarray(layout.x_m, dtype=np.float64), np.asarray(layout.y_m, dtype=np.float64),
                      np.asarray(layout.orientation_deg, dtype=np.float64), layout.sensor, grid)
    if fps is not None:
        check_footprints_match(fps, bx, grid)
    if packed is not None:
        check_footprints_match(packed, bx, grid)
    sizes = (bx[:, 1] - bx[:, 0]) * (bx[:, 3] - bx[:, 2])
    baseline = window_baseline(counts, grid, requests, sizes)
    if baseline is not None and (packed is not None or (
            deviating_fraction(counts, baseline) <= WINDOW_MAX_DEVIATING
            and (fps is not None or footprint_bytes(layout, grid) <= memory_budget_bytes))):
        if packed is None:
            packed = pack_footprints(footprints(layout, grid) if fps is None else fps)
        miss_sum, flat_map = window_miss_sums(*packed.arrays(), np.ascontiguousarray(counts, dtype=np.int64),
                                              *baseline, grid.n_side, with_map)
        map_sum = flat_map.reshape(grid.n_side, grid.n_side) if with_map else None
    else:
        miss_sum, map_sum = _tiled_miss_sums(layout, counts, grid, fps, with_map, memory_budget_bytes)
    return miss_sum, map_sum


def instantaneous_coverage(
    layout: Layout, sensed: np.ndarray, grid: EvaluationGrid, fps: list[Footprint] | None = None
) -> np.ndarray:
    """``Cov(t)`` of eq. (9) for each TTI of ``sensed`` (shape ``(T, N)``), returns shape ``(T,)``.

    This is :func:`evaluate_counts` with windows of one TTI; use it on a short stretch (the
    paper's figure shows 200 ms).
    """
    return evaluate_counts(layout, np.asarray(sensed).T.astype(np.int64), grid, fps=fps).window_effective_coverage


def paper_upper_bound(
    duty_cycle: np.ndarray, window_tti: int, sensor: Sensor, region_m: float, resolution_m: float | None = None
) -> float:
    """The paper's duty-cycle-aware upper bound (Sec. V, MODEL.md "Bounds").

    ``UB = min(1, sum_j min(1, f_j W) (Delta theta / 2) r_max^2 / L^2)``: every device's sector
    placed without overlap or boundary loss and weighted by its chance of being active in a
    window; it ignores the distance decay.

    With ``resolution_m = h`` the bound is for coverage *measured on the evaluation grid*: a
    grid point inside a sector owns an ``h x h`` cell lying within ``delta = h / sqrt(2)`` of the
    sector, so the cells of a sector cover at most the area of the sector dilated by ``delta``,
    which is at most ``A + 2 P delta + pi delta^2`` (``P`` the sector's perimeter). The paper's
    figures use the continuous bound (``resolution_m=None``); tests compare simulated grid
    coverage with the grid-aware one.
    """
    f = np.asarray(duty_cycle, dtype=np.float64)
    weight = np.minimum(1.0, f * window_tti)
    area = sensor.sector_area_m2
    if resolution_m is not None:
        delta = resolution_m / math.sqrt(2.0)
        arc = math.radians(sensor.fov_deg) * sensor.r_max_m
        perimeter = arc + (0.0 if sensor.fov_deg >= 360.0 else 2.0 * sensor.r_max_m)
        area += 2.0 * perimeter * delta + math.pi * delta**2
    return float(min(1.0, weight.sum() * area / region_m**2))
