"""Coverage kernel (eqs. 8-9, effective coverage) against hand cases and brute-force Monte Carlo."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from aiotlib.errors import ConfigError
from aiotlib.model.coverage import (
    Layout,
    check_grid_memory,
    evaluate_counts,
    footprints,
    instantaneous_coverage,
    paper_upper_bound,
)
from aiotlib.model.energy import EnergyModel, window_counts
from aiotlib.model.geometry import EvaluationGrid, Sensor, in_sector
from aiotlib.model.operation import operate_static_schedule


def point_probability(px, py, x, y, orient, fov, r_max, eta):
    """Independent per-TTI detection probability (arctan2 bearing), MODEL.md."""
    r = math.hypot(px - x, py - y)
    if r > r_max * (1 + 1e-9):
        return 0.0
    if fov < 360 and r > 0:
        diff = (math.degrees(math.atan2(py - y, px - x)) - orient + 180) % 360 - 180
        if abs(diff) > fov / 2 + 1e-7:
            return 0.0
    return math.exp(-eta * r)


def direct_eff_cov(layout, counts, grid):
    """mean_i [1 - prod_j (1 - p_j(i))^{n_j(w)}] by plain loops over points and devices."""
    axis = grid.axis_m()
    s = layout.sensor
    out = []
    for w in range(counts.shape[1]):
        tot = 0.0
        for py in axis:
            for px in axis:
                miss = 1.0
                for j in range(layout.n_devices):
                    p = point_probability(px, py, layout.x_m[j], layout.y_m[j], layout.orientation_deg[j],
                                          s.fov_deg, s.r_max_m, s.eta_per_m)
                    miss *= (1 - p) ** counts[j, w]
                tot += 1 - miss
        out.append(tot / axis.size**2)
    return np.array(out)


def random_layout(g, n, fov, region=4.0, r_max=1.5, eta=1.0):
    return Layout(g.random(n) * region, g.random(n) * region, g.random(n) * 360 - 180, Sensor(fov, r_max, eta))


@pytest.mark.parametrize("fov", [60.0, 180.0, 360.0])
def test_kernel_equals_direct_formula(fov):
    g = np.random.default_rng(int(fov))
    grid = EvaluationGrid(4.0, 0.25)
    layout = random_layout(g, 5, fov)
    counts = g.integers(0, 4, size=(5, 3))
    got = evaluate_counts(layout, counts, grid).window_effective_coverage
    np.testing.assert_allclose(got, direct_eff_cov(layout, counts, grid), rtol=1e-12, atol=1e-14)


def test_single_omni_device_hand_value():
    # one 360 deg device at the centre of a 2 x 2 region, grid of 4 points at distance sqrt(0.5)
    grid = EvaluationGrid(2.0, 1.0)
    layout = Layout(np.array([1.0]), np.array([1.0]), np.array([0.0]), Sensor(360.0, 3.0, 1.0))
    p = math.exp(-math.sqrt(0.5))
    res = evaluate_counts(layout, np.array([[1, 2, 0]]), grid, with_map=True)
    np.testing.assert_allclose(res.window_effective_coverage, [p, 1 - (1 - p) ** 2, 0.0], rtol=1e-13)
    np.testing.assert_allclose(res.time_coverage_map, np.full((2, 2), (p + 1 - (1 - p) ** 2) / 3), rtol=1e-13)


def test_device_on_a_point_is_exact():
    grid = EvaluationGrid(1.0, 0.5)  # point centres at 0.25, 0.75
    layout = Layout(np.array([0.25]), np.array([0.25]), np.array([0.0]), Sensor(360.0, 0.1, 1.0))
    res = evaluate_counts(layout, np.array([[0, 1, 5]]), grid)
    np.testing.assert_array_equal(res.window_effective_coverage, [0.0, 0.25, 0.25])


@pytest.mark.parametrize("fov", [60.0, 180.0, 360.0])
def test_effective_coverage_matches_brute_force_monte_carlo(fov):
    """Events at random points and windows, Bernoulli detection per active device-TTI."""
    g = np.random.default_rng(100 + int(fov))
    grid = EvaluationGrid(6.0, 0.2)
    layout = random_layout(g, 8, fov, region=6.0, r_max=2.0, eta=0.7)
    energy = EnergyModel(0.1, 0.05, 10)
    window = 20
    trace = operate_static_schedule(np.full(8, 0.05), energy, 200, g)
    counts = window_counts(trace.sensed, window)
    kernel = evaluate_counts(layout, counts, grid).mean_effective_coverage
    axis = grid.axis_m()
    n_events = 30000
    hits = 0
    s = layout.sensor
    for _ in range(n_events):
        px, py = axis[g.integers(axis.size)], axis[g.integers(axis.size)]
        w = g.integers(counts.shape[1])
        detected = False
        for t in range(w * window, (w + 1) * window):
            for j in np.flatnonzero(trace.sensed[t]):
                p = point_probability(px, py, layout.x_m[j], layout.y_m[j], layout.orientation_deg[j],
                                      s.fov_deg, s.r_max_m, s.eta_per_m)
                if g.random() < p:
                    detected = True
                    break
            if detected:
                break
        hits += detected
    mc = hits / n_events
    sd = math.sqrt(max(kernel * (1 - kernel), 1e-4) / n_events)
    assert abs(mc - kernel) < 4.5 * sd, (mc, kernel, sd)
    assert 0.05 < kernel < 0.95  # the check is not vacuous


@given(st.integers(1, 6), st.sampled_from([30.0, 60.0, 180.0, 360.0]), st.integers(0, 2**31))
def test_coverage_in_unit_interval_and_monotone_in_devices(n, fov, seed):
    g = np.random.default_rng(seed)
    grid = EvaluationGrid(4.0, 0.2)
    layout = random_layout(g, n + 1, fov)
    counts = g.integers(0, 5, size=(n + 1, 2))
    full = evaluate_counts(layout, counts, grid).window_effective_coverage
    fewer = Layout(layout.x_m[:n], layout.y_m[:n], layout.orientation_deg[:n], layout.sensor)
    part = evaluate_counts(fewer, counts[:n], grid).window_effective_coverage
    assert np.all((full >= 0) & (full <= 1)) and np.all((part >= 0) & (part <= 1))
    assert np.all(full >= part - 1e-15)  # adding a device never lowers coverage


def test_chunking_and_footprint_reuse_are_bit_identical():
    """Within a kernel, chunking windows and reusing footprints (as a list or packed) change no bit;
    the two kernels agree."""
    from aiotlib.model.coverage import Footprint, _tiled_miss_sums, pack_footprints

    g = np.random.default_rng(3)
    grid = EvaluationGrid(4.0, 0.1)
    layout = random_layout(g, 6, 60.0)
    counts = g.integers(0, 7, size=(6, 9))
    fps = footprints(layout, grid)
    a = evaluate_counts(layout, counts, grid, with_map=True)
    c = evaluate_counts(layout, counts, grid, with_map=True, fps=fps)
    d = evaluate_counts(layout, counts, grid, with_map=True, packed=pack_footprints(fps))  # window kernel
    e = evaluate_counts(layout, counts, grid, with_map=True, packed=pack_footprints(footprints(layout, grid)))
    for one, other in ((a, c), (d, e)):
        np.testing.assert_array_equal(one.window_effective_coverage, other.window_effective_coverage)
        np.testing.assert_array_equal(one.time_coverage_map, other.time_coverage_map)
    np.testing.assert_allclose(a.window_effective_coverage, d.window_effective_coverage, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(a.time_coverage_map, d.time_coverage_map, rtol=1e-12, atol=1e-12)
    bare = [Footprint(f.iy0, f.iy1, f.ix0, f.ix1, f.log_miss) for f in fps]  # no recorded row spans
    tiled = [_tiled_miss_sums(layout, counts, grid, f, True, budget)
             for f in (None, fps, bare) for budget in (2**26, 8 * 128 * 128 * 2)]
    for miss, cmap in tiled[1:]:
        np.testing.assert_array_equal(tiled[0][0], miss)
        np.testing.assert_allclose(tiled[0][1], cmap, rtol=1e-14)
    b = evaluate_counts(layout, counts, grid, with_map=True, memory_budget_bytes=8 * grid.n_points * 2)  # tiled
    np.testing.assert_array_equal(b.window_effective_coverage, 1 - tiled[0][0] / grid.n_points)
    np.testing.assert_allclose(a.window_effective_coverage, b.window_effective_coverage, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(a.time_coverage_map, b.time_coverage_map, rtol=1e-12, atol=1e-12)
    # the map's spatial mean is the mean effective coverage
    assert a.time_coverage_map.mean() == pytest.approx(a.mean_effective_coverage, rel=1e-12)


@pytest.mark.parametrize("deviating", ["few", "most"])
def test_kernel_choice_follows_the_deviating_fraction(deviating, monkeypatch):
    """Without packed footprints the window kernel runs where at most WINDOW_MAX_DEVIATING of the
    (device, window) pairs differ from the device's modal count, the tiled one elsewhere; with
    packed footprints always the window kernel. Same numbers whichever runs."""
    from aiotlib.model import coverage as cov

    g = np.random.default_rng(11)
    grid = EvaluationGrid(4.0, 0.1)
    layout = random_layout(g, 8, 180.0)
    counts = np.tile(g.integers(0, 5, size=(8, 1)), (1, 10))
    if deviating == "few":
        counts[0, 3] += 2  # 1 of 80 pairs
    else:
        counts = counts + g.integers(1, 4, size=counts.shape) * (g.random(counts.shape) < 0.8)
    base = cov.window_baseline(counts, grid)
    assert (cov.deviating_fraction(counts, base) <= cov.WINDOW_MAX_DEVIATING) == (deviating == "few")
    fps = footprints(layout, grid)
    packed = cov.pack_footprints(fps)
    miss, cmap = cov._tiled_miss_sums(layout, counts, grid, fps, True, 2**26)
    calls = []
    real = cov.window_miss_sums
    monkeypatch.setattr(cov, "window_miss_sums", lambda *a: (calls.append(1), real(*a))[1])
    for kwargs in ({}, {"fps": fps}, {"packed": packed}):
        calls.clear()
        res = evaluate_counts(layout, counts, grid, with_map=True, **kwargs)
        assert bool(calls) == (deviating == "few" or "packed" in kwargs), kwargs
        np.testing.assert_allclose(res.window_effective_coverage, 1 - miss / grid.n_points, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(res.time_coverage_map, cmap / counts.shape[1], rtol=1e-12, atol=1e-12)


def test_instantaneous_coverage_is_eq9():
    g = np.random.default_rng(4)
    grid = EvaluationGrid(4.0, 0.25)
    layout = random_layout(g, 4, 180.0)
    sensed = g.random((5, 4)) < 0.5
    got = instantaneous_coverage(layout, sensed, grid)
    np.testing.assert_allclose(got, direct_eff_cov(layout, sensed.T.astype(int), grid), rtol=1e-12)


@pytest.mark.parametrize("fov,f_max", [(60.0, 0.001), (60.0, 0.1), (180.0, 0.01), (360.0, 0.001), (360.0, 0.1)])
def test_paper_bound_above_simulation(fov, f_max):
    """Few enough devices (5) that the bound stays below 1 in every case, so it can fail."""
    g = np.random.default_rng(int(fov / f_max))
    n = 5
    layout = Layout(g.random(n) * 20, g.random(n) * 20, g.random(n) * 360, Sensor(fov, 3.0, 1.0))
    energy = EnergyModel(0.1, f_max, 10)
    trace = operate_static_schedule(np.full(n, f_max), energy, 10_000, g)
    cov = evaluate_counts(layout, window_counts(trace.sensed, 1000), EvaluationGrid(20.0, 0.1)).mean_effective_coverage
    bound = paper_upper_bound(np.full(n, f_max), 1000, layout.sensor, 20.0, resolution_m=0.1)
    assert 0 < cov <= bound < 1


def test_paper_bound_hand_value():
    s = Sensor(60.0, 3.0, 1.0)
    # 10 devices, f = 1e-3, W = 100: weight 0.1 each; sector area = (pi/3)/2 * 9
    assert paper_upper_bound(np.full(10, 1e-3), 100, s, 20.0) == pytest.approx(10 * 0.1 * 1.5 * math.pi / 400)
    assert paper_upper_bound(np.full(1000, 0.1), 1000, s, 20.0) == 1.0


def test_grid_aware_bound_holds_for_sparse_saturated_discs():
    """Omni devices far apart at f = 0.1: coverage is the disc area, the continuous bound's case."""
    s = Sensor(360.0, 3.0, 1.0)
    for h in (0.5, 0.25, 0.1):
        grid = EvaluationGrid(20.0, h)
        for off in (0.0, 0.13, 0.37):
            layout = Layout(np.array([4.0, 16.0, 4.0, 16.0]) + off, np.array([4.0, 4.0, 16.0, 16.0]) - off,
                            np.zeros(4), s)
            cov = evaluate_counts(layout, np.full((4, 1), 100_000), grid).mean_effective_coverage
            assert cov <= paper_upper_bound(np.full(4, 0.1), 1000, s, 20.0, resolution_m=h)


def test_bad_counts_and_memory_guard():
    layout = Layout(np.array([1.0]), np.array([1.0]), np.array([0.0]), Sensor(60.0, 3.0, 1.0))
    grid = EvaluationGrid(4.0, 0.5)
    with pytest.raises(ConfigError, match="shape"):
        evaluate_counts(layout, np.zeros((2, 3)), grid)
    with pytest.raises(ConfigError, match=">= 0"):
        evaluate_counts(layout, -np.ones((1, 3)), grid)
    with pytest.raises(ConfigError, match="resolution_m"):
        check_grid_memory(EvaluationGrid(20.0, 0.001), budget_bytes=2**30)


@given(st.integers(0, 2**31), st.sampled_from([30.0, 60.0, 180.0, 300.0, 360.0]))
def test_device_boxes_hold_every_sector_point(seed, fov):
    """Brute force over the whole grid: each in-sector point lies in its device's index box."""
    from aiotlib.model.coverage import device_box, device_boxes

    g = np.random.default_rng(seed)
    s = Sensor(fov, 3.0, 1.0)
    grid = EvaluationGrid(20.0, 0.25)
    x, y, o = g.random(12) * 20, g.random(12) * 20, g.random(12) * 720 - 360
    o[:4] = [0.0, 90.0, -180.0, 45.0]
    boxes = device_boxes(x, y, o, s, grid)
    axis = grid.axis_m()
    px, py = np.meshgrid(axis, axis)
    for j in range(12):
        rows, cols = np.nonzero(in_sector(px - x[j], py - y[j], o[j], s))
        iy0, iy1, ix0, ix1 = boxes[j]
        assert device_box(x[j], y[j], o[j], s, grid) == tuple(boxes[j])
        if rows.size == 0:  # a narrow sector facing out of the region may hold no grid point
            continue
        assert rows.min() >= iy0 and rows.max() < iy1 and cols.min() >= ix0 and cols.max() < ix1
        assert (iy1 - iy0) * (ix1 - ix0) <= (2 * 3.0 / 0.25 + 2) ** 2


def test_sparse_kernel_equals_tiled_kernel():
    from aiotlib.model.coverage import effective_coverage_sparse, sparse_footprint

    g = np.random.default_rng(8)
    grid = EvaluationGrid(6.0, 0.25)
    layout = random_layout(g, 7, 60.0, region=6.0)
    counts = g.integers(0, 6, size=(7, 4))
    fps = [sparse_footprint(layout.x_m[j], layout.y_m[j], layout.orientation_deg[j], layout.sensor, grid)
           for j in range(7)]
    np.testing.assert_allclose(effective_coverage_sparse(fps, counts, grid.n_points),
                               evaluate_counts(layout, counts, grid).window_effective_coverage, rtol=1e-12, atol=1e-15)


def test_tiled_kernel_equals_the_dense_benchmark_baseline():
    from aiotlib.experiments.bench import dense_reference

    g = np.random.default_rng(21)
    grid = EvaluationGrid(6.0, 0.2)
    for fov in (60.0, 360.0):
        layout = random_layout(g, 9, fov, region=6.0)
        counts = g.integers(0, 50, size=(9, 5))
        np.testing.assert_allclose(evaluate_counts(layout, counts, grid).window_effective_coverage,
                                   dense_reference(layout, counts, grid), rtol=1e-12, atol=1e-14)


def test_distinct_columns_by_hand_and_on_a_collision(monkeypatch):
    from aiotlib.model import coverage as cov

    a = np.array([[1, 0, 1, 2, 0], [3, 3, 3, 3, 3]])
    rows, index = cov.distinct_columns(a)
    assert rows.tolist() == [[1, 3], [0, 3], [2, 3]] and index.tolist() == [0, 1, 0, 2, 1]
    # a hash that maps everything to one key: the exact check falls back to the columns themselves
    real = np.random.default_rng
    monkeypatch.setattr(cov.np.random, "default_rng", lambda seed=None: type("G", (), {
        "integers": lambda self, lo, hi, size, dtype: np.zeros(size, dtype=dtype)})() if seed == 0x5EED else real(seed))
    rows2, index2 = cov.distinct_columns(a)
    assert rows2.tolist() == rows.tolist() and index2.tolist() == index.tolist()


@pytest.mark.parametrize("fov", [60.0, 180.0, 360.0])
def test_float32_precision_against_the_direct_formula_and_float64(fov):
    """precision="float32" (float32 footprints, each tile's sums as a matrix product): within
    float32 accuracy of the direct formula and of float64, over several tiles, with window chunks."""
    g = np.random.default_rng(int(fov) + 7)
    grid = EvaluationGrid(4.0, 0.25)
    layout = random_layout(g, 5, fov)
    counts = g.integers(0, 4, size=(5, 3))
    got = evaluate_counts(layout, counts, grid, precision="float32").window_effective_coverage
    np.testing.assert_allclose(got, direct_eff_cov(layout, counts, grid), rtol=0, atol=2e-6)
    big = EvaluationGrid(12.8, 0.05)  # 256 x 256 points: 2 x 2 tiles, boxes across tile edges
    layout = random_layout(g, 30, fov, region=12.8, r_max=2.0)
    counts = g.integers(0, 9, size=(30, 7))
    a = evaluate_counts(layout, counts, big, with_map=True)
    b = evaluate_counts(layout, counts, big, with_map=True, precision="float32")
    np.testing.assert_allclose(b.window_effective_coverage, a.window_effective_coverage, rtol=0, atol=2e-6)
    np.testing.assert_allclose(b.time_coverage_map, a.time_coverage_map, rtol=0, atol=2e-5)
    # a budget of 2 float32 tiles: windows in chunks of 2, devices in groups of 2 per product (their
    # products summed), bands cut into column chunks of one tile
    d = evaluate_counts(layout, counts, big, with_map=True, precision="float32", memory_budget_bytes=4 * 128 * 128 * 2)
    np.testing.assert_allclose(d.window_effective_coverage, a.window_effective_coverage, rtol=0, atol=2e-6)
    np.testing.assert_allclose(d.time_coverage_map, a.time_coverage_map, rtol=0, atol=2e-5)
    np.testing.assert_array_equal(b.time_coverage_map, evaluate_counts(  # same call, same bits
        layout, counts, big, with_map=True, precision="float32").time_coverage_map)
    assert np.all((b.time_coverage_map >= 0) & (b.time_coverage_map <= 1))
    assert not np.array_equal(a.window_effective_coverage, b.window_effective_coverage)  # really float32


def test_float32_precision_bad_input():
    layout = Layout(np.array([1.0]), np.array([1.0]), np.array([0.0]), Sensor(60.0, 3.0, 1.0))
    grid = EvaluationGrid(4.0, 0.5)
    with pytest.raises(ConfigError, match="precision='float16' must be one of float64, float32"):
        evaluate_counts(layout, np.ones((1, 3)), grid, precision="float16")
    with pytest.raises(ConfigError, match="fps and packed are float64"):
        evaluate_counts(layout, np.ones((1, 3)), grid, precision="float32", fps=footprints(layout, grid))
    with pytest.raises(ConfigError, match="below 2\\*\\*24"):
        evaluate_counts(layout, np.full((1, 3), 2**24), grid, precision="float32")
    empty = Layout(np.zeros(0), np.zeros(0), np.zeros(0), Sensor(60.0, 3.0, 1.0))
    assert np.all(evaluate_counts(empty, np.zeros((0, 2), dtype=int), grid, precision="float32")
                  .window_effective_coverage == 0.0)
    # a device that never senses, and a grid no sector reaches, in float32 as in float64
    far = Layout(np.array([1.0, 3.0]), np.array([1.0, 3.0]), np.array([0.0, 0.0]), Sensor(60.0, 0.4, 1.0))
    counts = np.array([[0, 2], [0, 0]])
    np.testing.assert_allclose(evaluate_counts(far, counts, grid, precision="float32").window_effective_coverage,
                               evaluate_counts(far, counts, grid).window_effective_coverage, atol=1e-7)


# Properties a manual mutation audit (2026-12-24) found unasserted: each test below fails on a
# plausible bug (a changed comparison, constant or formula) that the rest of the suite let through.


@pytest.mark.parametrize("fov", [360.0, 90.0])
def test_device_boxes_hold_points_in_the_boundary_tolerance_band(fov):
    """in_sector keeps a point up to r_max (1 + 1e-9) away; the device's box (and so its footprint)
    must hold such a point too, here straight ahead on the +x axis at r_max (1 + 5e-10)."""
    from aiotlib.model.coverage import device_box, device_footprint

    grid = EvaluationGrid(10.0, 1.0)  # point centres at 0.5, 1.5, ..., 9.5
    s = Sensor(fov, 3.0, 0.5)
    x, y = 6.5 - 3.0 * (1 + 5e-10), 5.5  # grid point (col 6, row 5) lies just beyond r_max
    assert bool(in_sector(np.array(6.5 - x), np.array(0.0), 0.0, s))
    iy0, iy1, ix0, ix1 = device_box(x, y, 0.0, s, grid)
    assert iy0 <= 5 < iy1 and ix0 <= 6 < ix1
    fp = device_footprint(x, y, 0.0, s, grid)
    assert fp.log_miss[5 - fp.iy0, 6 - fp.ix0] < 0.0


# Properties a second manual mutation audit (2026-12-24) found unasserted: each test below fails on
# a plausible bug in the experiments, claims, store, sweep or kernel code that the rest of the suite let through.


@pytest.mark.parametrize("precision", ["float64", "float32"])
def test_tiled_kernel_counts_the_tiles_nobody_reaches_as_misses(precision):
    """256 x 256 points (2 x 2 tiles of 128), every device in the lower-left tile: the tiled kernel
    against the plain formula (each point's miss probability prod_j (1 - p_j)^n_j), and coverage at
    most the quarter of the region the devices can reach (J01 / J02: an unreached tile not added to
    the misses)."""
    from aiotlib.model.coverage import Layout, _tiled_miss_sums, evaluate_counts
    from aiotlib.model.geometry import EvaluationGrid, Sensor

    g = np.random.default_rng(5)
    grid = EvaluationGrid(6.4, 0.025)
    assert grid.n_side == 256
    n = 6
    layout = Layout(g.uniform(1.0, 2.2, n), g.uniform(1.0, 2.2, n), g.uniform(-180, 180, n), Sensor(360.0, 0.9, 1.0))
    counts = g.integers(0, 4, size=(n, 5))
    axis = grid.axis_m()
    px, py = np.meshgrid(axis, axis)
    log_miss = np.zeros((counts.shape[1], *px.shape))
    for j in range(n):
        r = np.hypot(px - layout.x_m[j], py - layout.y_m[j])
        p = np.where(r <= 0.9, np.exp(-r), 0.0)
        log_miss += counts[j][:, None, None] * np.log1p(-p)[None]
    direct = 1.0 - np.exp(log_miss).mean(axis=(1, 2))
    assert np.all(direct <= 0.25)  # nothing beyond 2.2 + 0.9 < 3.2 m is reachable
    budget = 8 * grid.n_points * 2  # the tiled kernel (evaluate_counts' window kernel needs more)
    got = evaluate_counts(layout, counts, grid, with_map=True, memory_budget_bytes=budget, precision=precision)
    tol = 1e-12 if precision == "float64" else 2e-6
    np.testing.assert_allclose(got.window_effective_coverage, direct, rtol=0, atol=tol)
    assert np.all(got.window_effective_coverage <= 0.25 + tol)
    assert np.all(got.time_coverage_map[128:, :] == 0) and np.all(got.time_coverage_map[:, 128:] == 0)
    if precision == "float64":
        miss, _ = _tiled_miss_sums(layout, counts, grid, None, False, 2**26)
        np.testing.assert_allclose(1.0 - miss / grid.n_points, direct, rtol=0, atol=1e-12)


def test_no_sensing_is_coverage_zero_in_every_kernel_not_minus_a_rounding_error():
    """Review finding: the window kernel's modal base plus a change gave Cov = -4.4e-16 in a window
    in which the one device was idle (a battery from empty), outside eq. (8)-(9)'s [0, 1]."""
    from aiotlib.model.coverage import Layout, evaluate_counts

    grid, sensor = EvaluationGrid(4.0, 0.25), Sensor(60.0, 3.0, 1.0)
    layout = Layout(np.array([0.0]), np.array([0.0]), np.array([45.0]), sensor)
    counts = np.array([[0, 1, 1, 1, 1]])
    for budget in (None, 1):  # the window kernel, the tiled one
        kw = {} if budget is None else {"memory_budget_bytes": budget}
        eff = evaluate_counts(layout, counts, grid, **kw).window_effective_coverage
        assert eff[0] == 0.0 and np.all((eff >= 0) & (eff <= 1)) and eff[1] > 0
