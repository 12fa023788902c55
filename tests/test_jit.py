"""The compiled loops against their numpy definitions and against exact distributions."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import binom, chisquare

from aiotlib.model.coverage import (
    Layout,
    effective_coverage_sparse,
    evaluate_counts,
    sparse_footprint,
    sparse_footprints,
)
from aiotlib.model.energy import (
    EnergyModel,
    periodic_requests,
    simulate_energy,
    simulate_periodic_counts,
    window_counts,
)
from aiotlib.model.geometry import EvaluationGrid, Sensor
from aiotlib.model.jit import batched_sparse_coverage, binomial_cdf_table, binomial_inverse, binomial_sample


def random_layout(g, n, fov, region=4.0, r_max=1.5, eta=1.0):
    return Layout(g.random(n) * region, g.random(n) * region, g.random(n) * 360 - 180, Sensor(fov, r_max, eta))


@pytest.mark.parametrize("n,p", [(1, 0.1), (10, 0.1), (11, 0.3), (40, 0.1), (1000, 0.1), (8000, 0.1), (25, 0.9)])
def test_binomial_samplers_have_the_binomial_law(n, p):
    """Inversion (and the table path) against scipy's pmf: chi-square on 20,000 draws."""
    u = np.random.default_rng(n).random(20_000)
    table = binomial_cdf_table(min(n, 64), p)
    for sampler in (lambda v: binomial_inverse(v, n, p), lambda v: binomial_sample(v, n, p, table)):
        draws = np.array([sampler(v) for v in u])
        assert draws.min() >= 0 and draws.max() <= n
        lo, hi = binom.ppf(1e-4, n, p), binom.ppf(1 - 1e-4, n, p)
        ks = np.arange(int(lo), int(hi) + 1)
        expected = binom.pmf(ks, n, p) * u.size
        expected[0] += binom.cdf(lo - 1, n, p) * u.size
        expected[-1] += binom.sf(hi, n, p) * u.size
        observed = np.array([np.sum(np.clip(draws, lo, hi) == k) for k in ks])
        assert chisquare(observed, expected * observed.sum() / expected.sum()).pvalue > 1e-3


def test_binomial_inverse_is_the_quantile_function():
    n, p = 12, 0.25
    cdf = binom.cdf(np.arange(n + 1), n, p)
    for k in range(n + 1):
        below = cdf[k - 1] if k else 0.0
        assert binomial_inverse(below + 0.5 * (cdf[k] - below), n, p) == k
    assert binomial_inverse(0.999, 5, 1.0) == 5 and binomial_inverse(0.3, 0, 0.5) == 0


def test_cdf_table_matches_scipy():
    table = binomial_cdf_table(30, 0.1, k_max=8)
    expected = binom.cdf(np.arange(8)[None, :], np.arange(31)[:, None], 0.1)
    np.testing.assert_allclose(table, expected, rtol=1e-12, atol=1e-15)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31), t_on=st.integers(1, 3), duty=st.sampled_from([0.01, 0.1, 0.25, 0.5, 1.0]))
def test_periodic_counts_equal_the_tti_simulator_when_harvests_are_certain(seed, t_on, duty):
    """lambda = 1 makes harvesting deterministic: both simulators must then agree exactly."""
    e = EnergyModel(1.0, 0.5, 3)  # E_H = 0.5 E_act per TTI
    g = np.random.default_rng(seed)
    n_dev, n_tti, w = 7, 600, 50
    f = np.where(g.random(n_dev) < 0.2, 0.0, duty)
    ph = g.random(n_dev)
    fast = simulate_periodic_counts(f, ph, n_tti, w, e, g, t_on_tti=t_on)
    req = periodic_requests(f, ph, n_tti, t_on)
    slow = window_counts(simulate_energy(req, e, harvests=np.ones_like(req)).sensed, w)
    np.testing.assert_array_equal(fast, slow)


def periodic_counts_reference(period, phase, n_tti, t_on, w, n_win, q_act, q_h, cap, lam, uniforms, table):
    """The recursion of periodic_window_counts in plain Python, one binomial_sample per request."""
    out = np.zeros((period.size, n_win), dtype=np.int64)
    for j, p_j in enumerate(period):
        if not p_j < np.inf:
            continue
        battery = prev = r = k = 0
        while (start := int(math.ceil(k * p_j - phase[j] * p_j))) < n_tti:
            k += 1
            for t in range(max(start, 0), min(start + t_on, n_tti)):
                battery = min(cap, battery + binomial_sample(uniforms[j, r], t - prev, lam, table) * q_h)
                r += 1
                if battery >= q_act:
                    battery -= q_act
                    if t // w < n_win:
                        out[j, t // w] += 1
                prev = t
    return out


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31), t_on=st.integers(1, 3), f_max=st.sampled_from([0.01, 0.1, 0.5]),
       lam=st.sampled_from([0.05, 0.1, 0.3, 1.0]), n_tti=st.integers(1, 700), w=st.integers(1, 90),
       cap=st.integers(1, 4))
def test_periodic_window_counts_equal_the_per_request_recursion(seed, t_on, f_max, lam, n_tti, w, cap):
    """The branch-free kernel gives the plain recursion's counts bit for bit (same uniforms, same table),
    including long gaps past the table, tails shorter than a window and devices that never ask."""
    from aiotlib.model.jit import periodic_window_counts

    e = EnergyModel(lam, min(f_max, lam), cap)
    g = np.random.default_rng(seed)
    f = e.f_max * g.choice([0.0, 0.01, 0.25, 0.5, 1.0], 9)
    active = f > 0
    period = np.where(active, t_on / np.where(active, f, 1.0), np.inf)
    n_req = t_on * (int(np.ceil(n_tti / period.min())) + 2) if active.any() else 0
    uniforms = g.random((9, n_req))
    longest = min(n_tti, int(np.ceil(period[active].max())) + 1) if active.any() else 0
    table = binomial_cdf_table(longest, lam, k_max=int(g.integers(2, 17)))
    q_act, q_h = e.quanta
    args = (period, g.random(9), n_tti, t_on, w, n_tti // w, q_act, q_h, e.capacity_quanta, lam, uniforms, table)
    np.testing.assert_array_equal(periodic_window_counts(*args), periodic_counts_reference(*args))


def test_periodic_counts_are_seeded_and_respect_energy():
    """Requests at duty 0.1 with f_max = 0.01: energy, not the pattern, limits the activations. From
    empty, a device senses floor(harvested / E_act) times or one less (a request every 10 TTIs takes
    an E_act within 10 TTIs of its arrival): on average f_max T - 0.45 (the floor's mean loss: the
    harvested tenths of an E_act are about uniform) - a little, within the harvests' noise."""
    e = EnergyModel(0.1, 0.01, 10)
    n_dev, n_tti = 400, 5000
    f, ph = np.full(n_dev, 0.1), np.random.default_rng(1).random(n_dev)
    a = simulate_periodic_counts(f, ph, n_tti, 1000, e, np.random.default_rng(4))
    b = simulate_periodic_counts(f, ph, n_tti, 1000, e, np.random.default_rng(4))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, simulate_periodic_counts(f, ph, n_tti, 1000, e, np.random.default_rng(5)))
    assert a.min() >= 0 and np.all(a <= 100)  # at most the 100 requests of a 1000-TTI window
    per_device = a.sum(axis=1)
    # harvested E_act per device: 0.1 * Binomial(5000, 0.1): mean 50, s.d. 2.12
    sd = 0.1 * np.sqrt(n_tti * 0.1 * 0.9)
    assert abs(per_device.mean() - (n_tti * 0.01 - 0.5)) < 4 * sd / np.sqrt(n_dev) + 0.2
    assert per_device.max() <= n_tti * 0.01 + 6 * sd  # far below the 500 requests: energy limits
    assert abs(per_device.std() / sd - 1) < 0.25


def numpy_footprint(x, y, o, sensor, grid):
    """The numpy reference: ``log_miss_box`` on the device's box."""
    from aiotlib.model.coverage import device_box, log_miss_box

    box = device_box(x, y, o, sensor, grid)
    return box, log_miss_box(x, y, o, sensor, grid, *box)


def close_to_numpy(compiled, reference, sensor, dist_m):
    """Compiled ``log(1 - p)`` against numpy's: a few ulp, plus the conditioning of ``log(1 - e)``
    (both round ``e``; an ulp of ``e`` moves the log by ``2.2e-16 e / (1 - e)``, large at small
    ``eta r``); relative where ``e`` is tiny (log(1 - e) about -e)."""
    e = np.exp(-sensor.eta_per_m * dist_m)
    one_minus_e = -np.expm1(-sensor.eta_per_m * dist_m)
    tol = 8 * 2.2e-16 * np.abs(reference) + 4 * 2.2e-16 * e / np.maximum(one_minus_e, 1e-300)
    return np.all(np.abs(compiled - reference) <= tol)


def test_sparse_footprints_equal_one_at_a_time_and_the_numpy_reference():
    """The compiled bank: each device's entries are its own sparse footprint's, and those of the
    numpy ``log_miss_box`` (the same points, in row-major order; values within a few ulp)."""
    g = np.random.default_rng(3)
    grid = EvaluationGrid(8.0, 0.25)
    for fov in (60.0, 180.0, 300.0, 360.0):
        layout = random_layout(g, 30, fov, region=8.0)
        o = np.round(layout.orientation_deg / 30.0) * 30.0  # repeated orientations
        bank = sparse_footprints(layout.x_m, layout.y_m, o, layout.sensor, grid)
        assert bank.ptr.dtype == bank.index.dtype == np.int64 and bank.ptr[0] == 0 and bank.ptr[-1] == bank.index.size
        for j in range(30):
            one = sparse_footprint(layout.x_m[j], layout.y_m[j], o[j], layout.sensor, grid)
            sl = slice(bank.ptr[j], bank.ptr[j + 1])
            np.testing.assert_array_equal(bank.index[sl], one.index)
            np.testing.assert_array_equal(bank.log_miss[sl], one.log_miss)
            (iy0, _, ix0, _), ref = numpy_footprint(layout.x_m[j], layout.y_m[j], o[j], layout.sensor, grid)
            ry, rx = np.nonzero(ref)
            np.testing.assert_array_equal(bank.index[sl], (ry + iy0) * grid.n_side + rx + ix0)
            dist = np.hypot((rx + ix0 + 0.5) * grid.resolution_m - layout.x_m[j],
                            (ry + iy0 + 0.5) * grid.resolution_m - layout.y_m[j])
            assert close_to_numpy(bank.log_miss[sl], ref[ry, rx], layout.sensor, dist)


@settings(max_examples=40, deadline=None)
@given(st.sampled_from([1.0, 30.0, 60.0, 179.0, 180.0, 300.0, 360.0]), st.sampled_from([0.1, 0.25, 0.5]),
       st.integers(0, 2**31 - 1))
def test_sparse_footprints_of_a_sector_table_are_sparse_footprints_to_the_bit(fov, h, seed):
    """RL's bank looks each orientation's box and direction up (sparse_footprints_of): the very
    entries of sparse_footprints, apexes on the region's edges and corners included."""
    from aiotlib.model.coverage import sector_table, sparse_footprints_of
    from aiotlib.model.geometry import Sensor, orientation_set

    g = np.random.default_rng(seed)
    sensor = Sensor(fov, float(g.choice([0.7, 3.0, 5.5])), 1.0)
    grid = EvaluationGrid(8.0, h)
    orientations = orientation_set(fov, max(fov / 2, 1.0)) + float(g.choice([0.0, 7.3]))
    n = 40
    x = np.where(g.random(n) < 0.2, g.choice([0.0, 8.0], n), g.random(n) * 8.0)
    y = np.where(g.random(n) < 0.2, g.choice([0.0, 8.0], n), g.random(n) * 8.0)
    k = g.integers(0, orientations.size, n)
    table = sector_table(orientations, sensor)
    mine, ref = sparse_footprints_of(x, y, k, table, grid), sparse_footprints(x, y, orientations[k], sensor, grid)
    for a, b in ((mine.ptr, ref.ptr), (mine.index, ref.index), (mine.log_miss, ref.log_miss)):
        np.testing.assert_array_equal(a, b)
    assert ref.index.size > 0


@settings(max_examples=60, deadline=None)
@given(st.sampled_from([1.0, 30.0, 60.0, 179.0, 180.0, 300.0, 360.0]), st.sampled_from([0.05, 0.1, 0.25]),
       st.sampled_from([0.5, 1.0, 30.0, 400.0]), st.booleans(), st.integers(0, 2**31 - 1))
def test_compiled_footprints_are_the_numpy_footprints(fov, h, eta, on_point, seed):
    """``device_footprint`` (compiled) against the numpy ``log_miss_box``: the same sector points
    (the same test, to the bit), values within a few ulp, and the row spans it records: every
    non-zero entry inside its row's span, and the span's ends inside the sector. Includes a device
    on a grid point (p = 1: the floor, exactly), eta = 400 (``exp(-eta r)`` down to 1e-209),
    narrow and reflex FoVs."""
    from aiotlib.model.coverage import LOG_FLOOR, device_footprint
    from aiotlib.model.geometry import in_sector

    g = np.random.default_rng(seed)
    sensor = Sensor(fov, 1.2, eta)
    grid = EvaluationGrid(4.0, h)
    x, y = (np.floor(g.random(2) * 4.0 / h) + 0.5) * h if on_point else g.random(2) * 4.0
    o = float(g.random() * 360.0 - 180.0)
    fp = device_footprint(float(x), float(y), o, sensor, grid)
    box, ref = numpy_footprint(float(x), float(y), o, sensor, grid)
    assert (fp.iy0, fp.iy1, fp.ix0, fp.ix1) == box and fp.log_miss.shape == ref.shape
    np.testing.assert_array_equal(fp.log_miss != 0.0, ref != 0.0)
    dy, dx = np.meshgrid((np.arange(fp.iy0, fp.iy1) + 0.5) * h - y, (np.arange(fp.ix0, fp.ix1) + 0.5) * h - x,
                         indexing="ij")
    assert close_to_numpy(fp.log_miss, ref, sensor, np.hypot(dx, dy))
    np.testing.assert_array_equal(fp.log_miss == LOG_FLOOR, ref == LOG_FLOOR)
    if on_point:
        assert fp.log_miss.min() == LOG_FLOOR
    cols = np.arange(fp.ix1 - fp.ix0)
    for r in range(fp.iy1 - fp.iy0):
        lo, hi = fp.spans[r]
        nz = np.flatnonzero(fp.log_miss[r])
        assert 0 <= lo <= hi <= cols.size and (nz.size == 0 or (lo <= nz.min() and nz.max() < hi))
        if hi > lo:  # the span's ends are sector points (they may be 0 where exp underflowed)
            dy = (fp.iy0 + r + 0.5) * h - y
            ends = (np.array([lo, hi - 1]) + fp.ix0 + 0.5) * h - x
            assert in_sector(ends, np.full(2, dy), o, sensor).all()


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 6), st.integers(1, 3), st.integers(0, 2**31 - 1))
def test_accumulate_tile_is_numpy_multiply_then_add_then_exp(n_pieces, n_win, seed):
    """The tiled kernel's compiled step against numpy: for each piece in order ``tmp = v * n;
    acc += tmp`` on its part of the tile (pieces taken from larger arrays, rows zero at either
    end or throughout, zero counts), then ``exp`` of every entry (within 1 ulp of numpy's), with
    0 where the sum is below the smallest normal's log (within 2.3e-308 of numpy's ``exp``)."""
    from numba import typed

    from aiotlib.model.jit import _EXP_NORMAL_MIN, accumulate_tile, nonzero_spans

    g = np.random.default_rng(seed)
    ty, tx = int(g.integers(2, 9)), int(g.integers(2, 9))
    acc = np.zeros((n_win, ty, tx))
    expected = acc.copy()
    arrays, fields = [], []
    spans = [np.zeros((0, 2), dtype=np.int64)]
    counts = g.integers(0, 4, size=(n_pieces + 2, n_win + 1))
    devices = np.sort(g.choice(n_pieces + 2, size=n_pieces, replace=False))
    span_total = 0
    for p, j in enumerate(devices):
        h, w = int(g.integers(1, ty + 1)), int(g.integers(1, tx + 1))
        big = np.log1p(-g.random((h + 2, w + 3)) * 0.999)
        big[g.random(big.shape) < 0.4] = 0.0
        big[:, 0] = 0.0
        r0, c0 = int(g.integers(0, 3)), int(g.integers(0, 4))
        if p == 0:  # 1000 x -0.72: a sum whose exp would be subnormal (about 2e-313), flushed to 0
            big[r0, c0] = -0.72
            counts[j, 1] = 1000
        arrays.append(big.reshape(-1))
        spans.append(nonzero_spans(big))
        y0, x0 = int(g.integers(0, ty - h + 1)), int(g.integers(0, tx - w + 1))
        fields.append((p, r0 * (w + 3), w + 3, c0, span_total + r0, y0, x0, h, w))
        span_total += h + 2
        piece = big[r0:r0 + h, c0:c0 + w]
        for k in range(n_win):
            if counts[j, 1 + k]:
                expected[k, y0:y0 + h, x0:x0 + w] += piece * float(counts[j, 1 + k])
    sp = np.concatenate(spans)
    which, row0, stride, col0, span_at, y0s, x0s, hs, ws = (np.array(c, dtype=np.int64) for c in zip(*fields))
    accumulate_tile(acc, typed.List(arrays), which, row0, stride, col0, sp[:, 0], sp[:, 1], span_at, y0s, x0s, hs, ws,
                    counts.astype(np.int64), devices.astype(np.int64), 1)
    with np.errstate(under="ignore"):
        exact = np.exp(expected)
    flushed = np.where(expected < _EXP_NORMAL_MIN, 0.0, exact)
    assert (expected < _EXP_NORMAL_MIN).any()
    np.testing.assert_allclose(acc, flushed, rtol=2.3e-16, atol=0)
    assert np.abs(acc - exact)[expected < _EXP_NORMAL_MIN].max() < 2.3e-308


def test_vector_exp_and_log_are_within_an_ulp_of_libm():
    """The SIMD ``exp`` and ``log`` of the kernels on 10^6 values of their ranges: within 1 ulp of
    numpy's (libm's here); ``exp(0) = 1`` and ``log(1) = 0`` exactly; ``exp`` is 0 below
    ``_EXP_NORMAL_MIN`` (where libm's would be subnormal) and normal just above it."""
    from aiotlib.model.jit import _EXP_NORMAL_MIN, vector_exp, vector_log

    g = np.random.default_rng(11)
    x = np.concatenate([-g.uniform(0, 1e-3, 10_000), -g.uniform(0, 4, 500_000), -g.uniform(0, 708.39, 490_000),
                        [0.0, -0.0, _EXP_NORMAL_MIN, np.nextafter(_EXP_NORMAL_MIN, 0), -1000.0, -1e300, 1.0, 700.0]])
    work = np.empty((2, x.size))
    out = np.empty_like(x)
    vector_exp(x, out, work)
    with np.errstate(under="ignore"):
        ref = np.exp(x)
    normal = x >= _EXP_NORMAL_MIN
    assert np.all(np.abs(out - ref)[normal] <= np.spacing(ref[normal]))
    assert np.all(out[~normal] == 0.0) and out[x.size - 8] == out[x.size - 7] == 1.0
    assert out[x.size - 6] >= 2.2250738585072014e-308
    y = np.concatenate([g.uniform(0, 1, 500_000), np.exp(-g.uniform(0, 700, 400_000)), g.uniform(1, 1e6, 100_000),
                        [1.0, 0.5, 2.0, 1.1e-16, 2.2250738585072014e-308, np.nextafter(1.0, 0), np.nextafter(1.0, 2)]])
    y = y[y > 0]
    out = np.empty_like(y)
    vector_log(y, out, np.empty((2, y.size)))
    ref = np.log(y)
    assert np.all(np.abs(out - ref) <= np.spacing(np.abs(ref)))
    assert out[-7] == 0.0 and out[-6] == ref[-6] and out[-5] == ref[-5]
    same = y.copy()
    vector_exp(-same, same, np.empty((2, y.size)))  # in place
    assert np.all(np.abs(same - np.exp(-y)) <= np.spacing(np.exp(-y)) + (y > -_EXP_NORMAL_MIN) * 2.3e-308)


def test_tiled_kernel_flushes_only_subnormal_miss_probabilities():
    """A point whose miss probability would be subnormal counts as 0 in the tiled kernel: EffCov
    differs from the unflushed sum by less than 2.3e-308 per point (here: not at all in float64)."""
    from aiotlib.model.coverage import _tiled_miss_sums, log_miss_box

    sensor = Sensor(360.0, 1.0, 1.0)
    grid = EvaluationGrid(2.0, 0.5)
    layout = Layout(np.array([1.1]), np.array([0.9]), np.array([0.0]), sensor)
    lm = log_miss_box(1.1, 0.9, 0.0, sensor, grid, 0, 4, 0, 4)
    n = int(720.0 / -lm.min())  # its deepest point: exp(n log(1 - p)) about exp(-720), subnormal
    counts = np.array([[1, n, 3000]])
    miss, _ = _tiled_miss_sums(layout, counts, grid, None, False, 2**26)
    with np.errstate(under="ignore"):
        exact = np.exp(lm[None] * counts[0, :, None, None]).reshape(3, -1)
    assert ((exact > 0) & (exact < 2.2250738585072014e-308)).any()  # some would be subnormal
    np.testing.assert_allclose(miss, exact.sum(axis=1), rtol=1e-15, atol=16 * 2.3e-308)


@pytest.mark.parametrize("counts_kind", ["random", "near_mode"])
def test_batched_sparse_coverage_equals_the_tiled_kernel(counts_kind):
    """Random counts (exact path) and counts near their modes (one request per window, a few
    refused: the +-1 product path, with one -2 deviation) against the tiled and numpy kernels."""
    g = np.random.default_rng(9)
    grid = EvaluationGrid(6.0, 0.25)
    layouts = [random_layout(g, 6, 90.0, region=6.0) for _ in range(3)]
    xs = np.concatenate([lay.x_m for lay in layouts])
    ys = np.concatenate([lay.y_m for lay in layouts])
    os_ = np.concatenate([lay.orientation_deg for lay in layouts])
    bank = sparse_footprints(xs, ys, os_, layouts[0].sensor, grid)
    slots = np.arange(18).reshape(3, 6)
    if counts_kind == "random":
        counts = g.integers(0, 5, size=(3, 6, 4))
    else:
        counts = np.full((3, 6, 8), 2, dtype=np.int64)
        counts += (g.random((3, 6, 8)) < 0.2).astype(np.int64) - (g.random((3, 6, 8)) < 0.2).astype(np.int64)
        counts[1, 2, 5] = 0
    from aiotlib.model.coverage import product_factors

    out = batched_sparse_coverage(slots, bank.ptr, bank.index, bank.log_miss, *product_factors(bank.log_miss, bank.ptr),
                                  counts, grid.n_points)
    for b, lay in enumerate(layouts):
        ref = evaluate_counts(lay, counts[b], grid).window_effective_coverage
        np.testing.assert_allclose(out[b], ref, rtol=1e-12, atol=1e-14)
        fps = [sparse_footprint(lay.x_m[j], lay.y_m[j], lay.orientation_deg[j], lay.sensor, grid) for j in range(6)]
        np.testing.assert_allclose(out[b], effective_coverage_sparse(fps, counts[b], grid.n_points), rtol=1e-12)
    assert math.isfinite(out.sum()) and np.all((out >= 0) & (out <= 1))


@pytest.mark.parametrize("baseline", ["zero", "mode", "arbitrary", "grouped"])
@pytest.mark.parametrize("fov,f_max,window", [(60.0, 0.001, 10), (180.0, 0.01, 100), (360.0, 0.1, 10)])
def test_window_kernel_equals_the_tiled_kernel(fov, f_max, window, baseline):
    """The window-by-window kernel (only devices whose count differs from a baseline are visited)
    against the tiled one, coverage and map, whatever the baseline: the identity
    S_k = S_b + sum_j (n_j(k) - b_j) log(1 - p_j) holds for every b."""
    from aiotlib.model.coverage import _tiled_miss_sums, footprints, pack_footprints
    from aiotlib.model.jit import row_modes, window_miss_sums
    from aiotlib.model.operation import operate_static_schedule

    g = np.random.default_rng(int(fov) + window)
    grid = EvaluationGrid(8.0, 0.1)
    layout = random_layout(g, 25, fov, region=8.0)
    counts = window_counts(operate_static_schedule(np.full(25, f_max), EnergyModel(0.1, f_max, 10), 3000, g).sensed,
                           window)
    group = np.zeros(counts.shape[1], dtype=np.int64)
    if baseline == "grouped":  # three arbitrary baselines, windows assigned at random
        base = g.integers(0, 4, size=(3, 25))
        group = g.integers(0, 3, size=counts.shape[1])
    else:
        base = {"zero": np.zeros(25, np.int64), "mode": row_modes(counts),
                "arbitrary": g.integers(0, 4, size=25)}[baseline][None, :]
    fps = footprints(layout, grid)
    miss, flat_map = window_miss_sums(*pack_footprints(fps).arrays(), counts, base, group, grid.n_side, True)
    ref_miss, ref_map = _tiled_miss_sums(layout, counts, grid, fps, True, 2**26)
    np.testing.assert_allclose(miss, ref_miss, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(flat_map.reshape(grid.n_side, -1), ref_map, rtol=1e-12, atol=1e-9)
    # evaluate_counts agrees (whichever kernel it picks for these counts)
    res = evaluate_counts(layout, counts, grid, with_map=True)
    np.testing.assert_allclose(res.window_effective_coverage, 1 - ref_miss / grid.n_points, rtol=1e-12, atol=1e-14)


def test_row_modes_by_hand():
    from aiotlib.model.jit import row_modes

    counts = np.array([[1, 1, 0, 2], [0, 0, 0, 0], [3, 2, 2, 3], [5, 4, 4, 4], [7, 0, 9, 8]], dtype=np.int64)
    assert row_modes(counts).tolist() == [1, 0, 2, 4, 0]  # ties -> the smallest value


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 6), st.integers(0, 12), st.sampled_from([3, 40, 200]), st.integers(0, 2**31 - 1))
def test_row_modes_equal_the_most_frequent_value(n_dev, n_win, top, seed):
    """Pairwise rows (at most 8 values), histogram rows (values < 64) and sorted rows (larger values)
    all give the most frequent value, the smallest on a tie (the reference: np.unique's counts)."""
    from aiotlib.model.jit import row_modes

    counts = np.random.default_rng(seed).integers(0, top, size=(n_dev, n_win)).astype(np.int64)
    want = []
    for row in counts:
        values, freq = np.unique(row, return_counts=True)
        want.append(int(values[np.argmax(freq)]) if row.size else 0)
    assert row_modes(counts).tolist() == want


@pytest.mark.parametrize("fov", [60.0, 180.0, 360.0])
def test_row_spans_hold_every_nonzero_entry(fov):
    """Each footprint row's span [lo, hi) starts and ends on a non-zero log(1 - p) and nothing
    outside it is non-zero (the product path multiplies only there)."""
    from aiotlib.model.coverage import footprints, pack_footprints
    from aiotlib.model.jit import row_spans

    g = np.random.default_rng(int(fov))
    grid = EvaluationGrid(6.0, 0.1)
    layout = random_layout(g, 15, fov, region=6.0)
    packed = pack_footprints(footprints(layout, grid))
    first, lo, hi = row_spans(packed.boxes, packed.offsets, packed.log_miss)
    assert first[-1] == int((packed.boxes[:, 1] - packed.boxes[:, 0]).sum())
    for j, (iy0, iy1, ix0, ix1) in enumerate(packed.boxes):
        box = packed.log_miss[packed.offsets[j]:packed.offsets[j + 1]].reshape(iy1 - iy0, ix1 - ix0)
        for r, row in enumerate(box):
            nz = np.flatnonzero(row)
            a, b = lo[first[j] + r], hi[first[j] + r]
            if nz.size:
                assert (a, b) == (nz[0], nz[-1] + 1)
            else:
                assert a == b


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_product_path_with_many_overlapping_deviations(seed):
    """Many deviations of up to 8 per window over overlapping boxes (the row-by-row product path
    merges the spans of a row, and multiplies a factor up to eight times): coverage and map equal
    the tiled kernel."""
    from aiotlib.model.coverage import _tiled_miss_sums, footprints, pack_footprints
    from aiotlib.model.jit import window_miss_sums

    g = np.random.default_rng(seed)
    grid = EvaluationGrid(6.0, 0.1)
    layout = random_layout(g, 60, 180.0, region=6.0)
    base = g.integers(3, 5, size=60)
    counts = base[:, None] + g.choice([-3, -1, 0, 0, 0, 1, 2, 8], size=(60, 40))
    fps = footprints(layout, grid)
    miss, flat_map = window_miss_sums(*pack_footprints(fps).arrays(), counts.astype(np.int64), base[None, :],
                                      np.zeros(40, dtype=np.int64), grid.n_side, True)
    ref_miss, ref_map = _tiled_miss_sums(layout, counts, grid, fps, True, 2**26)
    np.testing.assert_allclose(miss, ref_miss, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(flat_map.reshape(grid.n_side, -1), ref_map, rtol=1e-12, atol=1e-9)


def test_evaluate_counts_uses_the_mode_when_few_requests_are_refused():
    """f_max = 0.1, t_ev = 10 TTIs: one request per window and period, so the mode is 1 and only the
    refused requests deviate; evaluate_counts takes the window kernel and agrees with the tiled one."""
    from aiotlib.model.coverage import _tiled_miss_sums, footprints, window_baseline
    from aiotlib.model.operation import operate_static_schedule

    g = np.random.default_rng(5)
    grid = EvaluationGrid(8.0, 0.1)
    layout = random_layout(g, 25, 180.0, region=8.0)
    counts = window_counts(operate_static_schedule(np.full(25, 0.1), EnergyModel(0.1, 0.1, 10), 3000, g).sensed, 10)
    base, group = window_baseline(counts, grid)
    assert base.shape == (1, 25) and np.all(base == 1) and np.all(group == 0) and (counts > 0).mean() > 0.5
    res = evaluate_counts(layout, counts, grid, with_map=True)
    ref_miss, ref_map = _tiled_miss_sums(layout, counts, grid, footprints(layout, grid), True, 2**26)
    np.testing.assert_allclose(res.window_effective_coverage, 1 - ref_miss / grid.n_points, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(res.time_coverage_map, ref_map / counts.shape[1], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("on_a_point", [False, True])
def test_window_kernel_product_and_exact_paths(on_a_point):
    """Deviations of at most 8 take the product path, other windows (and a device on a grid point, p = 1, whose
    factor would underflow) the exact one, sparse (touched points) or dense (a pass over the grid
    where the deviating boxes hold at least as many entries as the grid has points); all equal the
    tiled kernel, windows mixed in one call."""
    from aiotlib.model.coverage import _tiled_miss_sums, footprints, pack_footprints
    from aiotlib.model.jit import window_miss_sums

    g = np.random.default_rng(11)
    grid = EvaluationGrid(6.0, 0.2)
    layout = random_layout(g, 12, 180.0, region=6.0)
    if on_a_point:  # device 0 exactly on the centre of cell (7, 9): log m = LOG_FLOOR there
        layout = Layout(np.r_[9.5 * 0.2, layout.x_m[1:]], np.r_[7.5 * 0.2, layout.y_m[1:]],
                        layout.orientation_deg, layout.sensor)
    base = np.full(12, 2, dtype=np.int64)
    counts = np.repeat(base[:, None], 7, axis=1)
    counts[[0, 3, 5], 1] += 1           # +1: product path
    counts[[0, 1, 2], 2] -= 1           # -1: product path
    counts[0, 3], counts[4, 3] = 1, 3   # mixed +-1 in one window
    counts[0, 4] = 11                   # +9: exact path (sparse: one box, fewer entries than points)
    counts[:, 5] = g.integers(11, 14, size=12)  # +9..+11 for all: exact path, dense (boxes >= points)
    counts[[1, 2, 6], 6] = 0, 4, 10     # -2, +2, +8: product path, powers
    fps = footprints(layout, grid)
    assert sum(fp.log_miss.size for fp in fps) >= grid.n_points  # the dense branch is reached
    if on_a_point:
        assert fps[0].log_miss.min() <= -700
    miss, flat_map = window_miss_sums(*pack_footprints(fps).arrays(), counts, base[None, :], np.zeros(counts.shape[1], dtype=np.int64),
                                      grid.n_side, True)
    ref_miss, ref_map = _tiled_miss_sums(layout, counts, grid, fps, True, 2**26)
    np.testing.assert_allclose(miss, ref_miss, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(flat_map.reshape(grid.n_side, -1), ref_map, rtol=1e-12, atol=1e-9)


def test_request_baselines_where_the_sensing_devices_change():
    """t_ev = 10 TTIs, f = 0.01: a device asks once every 10 windows, so the mode is 0 and a tenth of
    the devices deviate in every window; the request patterns repeat every 10 windows, and with
    them only the refused requests deviate. window_baseline picks the request baselines, and the
    kernel (coverage and map) equals the tiled one. requested_counts are the request matrix's
    window sums, and a static schedule never senses more than it asked."""
    from aiotlib.model.coverage import _tiled_miss_sums, deviating_fraction, footprints, pack_footprints, window_baseline
    from aiotlib.model.deployment import Deployment
    from aiotlib.model.energy import periodic_requests
    from aiotlib.model.operation import draw_phases, requested_counts, simulate_counts

    g = np.random.default_rng(21)
    n = 40
    dep = Deployment(region_m=8.0, sensor=Sensor(180.0, 3.0, 1.0), window_tti=10, x_m=g.uniform(0, 8, n),
                     y_m=g.uniform(0, 8, n), orientation_deg=g.uniform(0, 360, n), duty_cycle=np.full(n, 0.01),
                     energy=EnergyModel(0.1, 0.01, 10.0), horizon_tti=3000)
    counts, requests = simulate_counts(dep, np.random.default_rng(4), with_requests=True)
    assert np.array_equal(counts, simulate_counts(dep, np.random.default_rng(4)))
    phases = draw_phases(n, "random", np.random.default_rng(4))
    req = periodic_requests(dep.duty_cycle, phases, 3000, 1)
    assert np.array_equal(requests, window_counts(req, 10)) and np.all(counts <= requests)
    grid = EvaluationGrid(8.0, 0.1)
    packed = pack_footprints(footprints(dep.layout, grid))
    base, group = window_baseline(counts, grid, requests, np.diff(packed.offsets))
    assert base.shape[0] == 10 and np.array_equal(base[group].T, requests)
    assert deviating_fraction(counts, (base, group)) < 0.5 * deviating_fraction(counts, window_baseline(counts, grid))
    res = evaluate_counts(dep.layout, counts, grid, with_map=True, packed=packed, requests=requests)
    ref_miss, ref_map = _tiled_miss_sums(dep.layout, counts, grid, footprints(dep.layout, grid), True, 2**26)
    np.testing.assert_allclose(res.window_effective_coverage, 1 - ref_miss / grid.n_points, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(res.time_coverage_map, ref_map / counts.shape[1], rtol=1e-12, atol=1e-12)


# Properties a second manual mutation audit (2026-12-24) found unasserted: each test below fails on
# a plausible bug in the experiments, claims, store, sweep or kernel code that the rest of the suite let through.


def test_vector_exp_is_zero_exactly_where_exp_is_subnormal():
    """Below log(2.2250738585072014e-308) the result is 0, at it the smallest normal (J07)."""
    from aiotlib.model import jit

    lo = jit._EXP_NORMAL_MIN
    x = np.array([lo - 0.5, lo - 1e-9, lo, lo + 1.0, 0.0, -1.0])
    out = np.empty_like(x)
    jit.vector_exp(x, out, np.empty((2, x.size)))
    assert out[0] == 0.0 and out[1] == 0.0
    assert out[2] == pytest.approx(2.2250738585072014e-308, rel=1e-12) and out[3] == pytest.approx(math.exp(lo + 1))
    assert out[4] == 1.0 and out[5] == pytest.approx(math.exp(-1.0), rel=1e-15)
