"""The decay-aware upper bound (aiotlib.model.bounds): the integral, its shape, the comparison with
the paper's bound, and the bound against the real energy simulator and coverage kernel."""

import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from scipy.integrate import quad

from aiotlib.errors import ConfigError
from aiotlib.model.bounds import (
    activation_budget,
    decay_aware_upper_bound,
    interpolated_detection_integral,
    realised_upper_bound,
    sector_detection_integral,
)
from aiotlib.model.coverage import Layout, evaluate_counts, footprints, paper_upper_bound
from aiotlib.model.energy import EnergyModel, draw_harvests, periodic_requests, simulate_energy, window_counts
from aiotlib.model.geometry import EvaluationGrid, Sensor

sensors = st.builds(
    Sensor,
    st.floats(1.0, 360.0),
    st.floats(0.1, 5.0),
    st.one_of(st.just(0.0), st.floats(0.01, 5.0)),
)


# ----------------------------------------------------------------------------------------------
# G(n): closed form, quadrature, shape
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("fov,r_max,eta", [(60.0, 3.0, 1.0), (180.0, 3.0, 1.0), (360.0, 3.0, 1.0), (90.0, 1.5, 0.2),
                                           (360.0, 4.0, 7.0), (30.0, 2.0, 0.0)])
def test_g1_closed_form(fov, r_max, eta):
    s = Sensor(fov, r_max, eta)
    a = math.radians(fov)
    exact = a * r_max**2 / 2 if eta == 0 else a * (1 - math.exp(-eta * r_max) * (1 + eta * r_max)) / eta**2
    assert sector_detection_integral(1, s) == pytest.approx(exact, rel=1e-13)
    assert sector_detection_integral(0, s) == 0.0


@pytest.mark.parametrize("n", [2, 3, 17, 250, 10**4])
def test_g_against_adaptive_quadrature(n):
    s = Sensor(180.0, 3.0, 1.3)
    f = lambda r: -math.expm1(n * math.log1p(-math.exp(-1.3 * r))) * r  # noqa: E731
    ref = math.pi * quad(f, 0, 3, points=[min(2.9, math.log(n) / 1.3)], limit=400, epsabs=1e-14, epsrel=1e-13)[0]
    assert sector_detection_integral(n, s) == pytest.approx(ref, rel=1e-11)
    # vectorised over n, any shape, same values
    got = sector_detection_integral(np.array([[n, 1], [0, n]]), s)
    assert got.shape == (2, 2) and got[0, 0] == got[1, 1] == sector_detection_integral(n, s) and got[1, 0] == 0


@given(sensors, st.sampled_from([0.0, 0.01, 0.2]))
def test_g_increasing_and_concave_on_integers(sensor, delta):
    n = np.arange(0, 41)
    g = sector_detection_integral(n, sensor, delta)
    d1 = np.diff(g)
    scale = max(1e-300, float(g[-1]))
    assert np.all(d1 >= -1e-12 * scale)
    assert np.all(np.diff(d1) <= 1e-12 * scale)
    # the interpolation is concave too (midpoints above chords) and equals G on the integers
    x = np.linspace(0, 40, 161)
    gh = interpolated_detection_integral(x, sensor, delta)
    np.testing.assert_allclose(gh[::4], g, rtol=1e-14, atol=0)
    assert np.all(gh[1:-1] >= 0.5 * (gh[:-2] + gh[2:]) - 1e-12 * scale)


@given(sensors)
def test_g_tends_to_the_sector_area(sensor):
    area = sensor.sector_area_m2
    g = sector_detection_integral(np.array([1, 10, 10**3, 10**12]), sensor)
    assert np.all(g <= area * (1 + 1e-12))
    if sensor.eta_per_m * sensor.r_max_m <= 20:  # (1 - e^{-eta R})^(1e12) underflows to 0
        assert g[-1] == pytest.approx(area, rel=1e-9)


def test_g_hand_limits():
    s = Sensor(60.0, 3.0, 1.0)
    a = s.sector_area_m2
    assert sector_detection_integral(10**6, s) == pytest.approx(a, rel=1e-14)
    assert sector_detection_integral(1, s) / a == pytest.approx(0.17797, abs=1e-5)  # eta R = 3
    # the grid allowance of a disc is the disc of radius R + delta with q shifted by delta
    disc = Sensor(360.0, 3.0, 0.0)
    assert sector_detection_integral(5, disc, 0.1) == pytest.approx(math.pi * 3.1**2, rel=1e-13)
    # without decay, the allowance of a convex sector is Steiner's dilation |S^d| = A + Per d + pi d^2
    half = Sensor(180.0, 3.0, 0.0)
    d = 0.05
    steiner = half.sector_area_m2 + (math.pi * 3 + 6) * d + math.pi * d * d
    assert sector_detection_integral(7, half, d) == pytest.approx(steiner, rel=1e-13)
    # with decay, the strips along the radii and the arc-end caps are weighted by q_n
    s = Sensor(60.0, 3.0, 1.0)
    i0 = 1 - math.exp(-3)  # int_0^3 e^{-s} ds, the strip weight at n = 1
    alpha = math.pi / 3
    expected = (alpha * (d * d / 2 + (1 - 4 * math.exp(-3)) + d * i0) + 2 * d * (d + i0)
                + math.pi / 2 * d * d * math.exp(-(3 - d)) + (math.pi - alpha) / 2 * d * d)
    assert sector_detection_integral(1, s, d) == pytest.approx(expected, rel=1e-13)


@given(st.floats(1.0, 360.0), st.floats(0.05, 4.0), st.one_of(st.just(0.0), st.floats(0.01, 6.0)),
       st.sampled_from([0.1, 0.25, 0.5, 1.0]), st.integers(0, 2**31),
       st.sampled_from(["free", "on_point", "on_corner"]), st.booleans())
def test_grid_sum_of_one_device_below_its_allowance(fov, r_max, eta, h, seed, where, snap_angle):
    """Step 5 directly: h^2 sum_{i in S} q_n(r_i) <= G_h(n), adversarial placements included
    (device on a grid point, on a cell corner, sector edges along the grid lines)."""
    sensor = Sensor(fov, r_max, eta)
    g = np.random.default_rng(seed)
    region = 4 * math.ceil(r_max + 1)  # the whole sector fits: no help from the boundary
    grid = EvaluationGrid(float(region), h)
    centre = region / 2 + (g.random(2) - 0.5) * h
    if where == "on_point":
        centre = (np.floor(centre / h) + 0.5) * h
    elif where == "on_corner":
        centre = np.round(centre / h) * h
    orient = float(g.integers(8) * 45.0 + (0.0 if snap_angle else g.random() * 45.0)) - fov / 2 * snap_angle
    from aiotlib.model.geometry import detection_probability

    ax = grid.axis_m()
    p = detection_probability(ax[None, :] - centre[0], ax[:, None] - centre[1], orient, sensor)
    delta = h / math.sqrt(2) * (1 + 1e-6) + 1e-8 * r_max
    for n in (1, 2, 5, 50):
        grid_sum = h * h * float(np.sum(1.0 - (1.0 - p) ** n))
        assert grid_sum <= sector_detection_integral(n, sensor, delta) * (1 + 1e-12) + 1e-15, (n, grid_sum)


# ----------------------------------------------------------------------------------------------
# The bound: variants, energy budget, comparison with the paper's bound, validation
# ----------------------------------------------------------------------------------------------


@given(st.integers(0, 500), st.floats(1e-4, 1.0), st.integers(1, 3000), st.integers(1, 12), st.integers(0, 2999),
       sensors, st.sampled_from([0.05, 0.1, 0.25, 0.5]))
def test_grid_aware_bound_is_above_the_continuous_one(n, f, w, k, tail, sensor, h):
    t = k * w + tail % w
    cont = decay_aware_upper_bound(n, f, w, t, sensor, 20.0)
    grid = decay_aware_upper_bound(n, f, w, t, sensor, 20.0, resolution_m=h)
    assert 0.0 <= cont <= grid <= 1.0
    assert np.all(sector_detection_integral(np.arange(6), sensor, h / math.sqrt(2))
                  >= sector_detection_integral(np.arange(6), sensor))


@given(st.integers(0, 2000), st.floats(1e-4, 1.0), st.integers(1, 5000), st.integers(1, 12), st.integers(0, 4999),
       sensors, st.floats(1.0, 50.0))
def test_decay_bound_never_above_the_paper_bound(n, f, w, k, tail, sensor, region):
    """UB_decay <= UB_paper at f_j = f_max, for every horizon (multiple of W or not)."""
    t = k * w + tail % w
    ours = decay_aware_upper_bound(n, f, w, t, sensor, region)
    paper = paper_upper_bound(np.full(n, f), w, sensor, region)
    assert ours <= paper * (1 + 1e-12) + 1e-15


@given(st.integers(1, 300), st.sampled_from([1e-3, 1e-2, 1e-1, 1.0]), st.sampled_from([10, 100, 1000]),
       st.sampled_from([60.0, 180.0, 360.0]), st.sampled_from([0.1, 0.25, 0.5]))
def test_grid_aware_decay_bound_below_grid_aware_paper_bound(n, f, w, fov, h):
    """Where the paper's bound is below 1 (at 1 both bounds saturate and the comparison says nothing;
    ``n`` is scaled down with ``f`` so that most draws stay below)."""
    n = max(1, round(n * min(1.0, 0.05 / f)))
    s = Sensor(fov, 3.0, 1.0)
    paper = paper_upper_bound(np.full(n, f), w, s, 20.0, resolution_m=h)
    assume(paper < 1.0)
    ours = decay_aware_upper_bound(n, f, w, 10 * w, s, 20.0, resolution_m=h)
    assert ours <= paper * (1 + 1e-9)


def test_activation_budget_and_hand_value():
    # c = min(W, f (K W - 1) / K): the tail's harvests come after every counted activation
    assert activation_budget(0.01, 1000, 10_000) == pytest.approx(0.01 * 9999 / 10)
    assert activation_budget(0.01, 1000, 10_999) == pytest.approx(0.01 * 9999 / 10)  # same K, tail ignored
    assert activation_budget(1.0, 10, 100) == pytest.approx(10 - 0.1)
    assert activation_budget(1.0, 10, 100, initial_battery_e_act=5) == 10.0  # capped at W
    s = Sensor(60.0, 3.0, 1.0)
    c = 0.01 * 9999 / 10
    g_lo, g_hi = sector_detection_integral([9, 10], s)
    expected = 100 * (g_lo + (c - 9) * (g_hi - g_lo)) / 400
    assert decay_aware_upper_bound(100, 0.01, 1000, 10_000, s, 20.0) == pytest.approx(expected, rel=1e-14)
    assert decay_aware_upper_bound(0, 0.01, 1000, 10_000, s, 20.0) == 0.0


@pytest.mark.parametrize("kwargs,match", [
    ({"n_devices": -1}, "n_devices"), ({"n_devices": 2.5}, "n_devices"), ({"f_max": 0.0}, "f_max"),
    ({"f_max": 1.5}, "f_max"), ({"window_tti": 0}, "window_tti"), ({"horizon_tti": 5}, "horizon_tti"),
    ({"region_m": -1.0}, "region_m"), ({"resolution_m": 0.3}, "resolution_m"), ({"sensor": "s"}, "sensor"),
    ({"initial_battery_e_act": -1.0}, "initial_battery_e_act"),
])
def test_bad_inputs_name_the_parameter(kwargs, match):
    args = {"n_devices": 10, "f_max": 0.01, "window_tti": 10, "horizon_tti": 100,
            "sensor": Sensor(60.0, 3.0, 1.0), "region_m": 20.0, **kwargs}
    with pytest.raises(ConfigError, match=match):
        decay_aware_upper_bound(**args)


def test_bad_integral_arguments():
    s = Sensor(60.0, 3.0, 1.0)
    for bad in (-1, 1.5, np.nan, True):
        with pytest.raises(ConfigError, match="n="):
            sector_detection_integral(bad, s)
    with pytest.raises(ConfigError, match="delta_m"):
        sector_detection_integral(1, s, -0.1)
    with pytest.raises(ConfigError, match="x="):
        interpolated_detection_integral(-0.5, s)
    with pytest.raises(ConfigError, match="counts"):
        realised_upper_bound(-np.ones((2, 2)), s, 20.0)
    for bad in ("abc", None, float("nan"), float("inf")):
        with pytest.raises(ConfigError, match="must be a finite number >= 0"):
            sector_detection_integral(1, s, bad)
    for shape in ((3,), (3, 0)):
        with pytest.raises(ConfigError, match=r"counts must have shape \(N, K\) with K >= 1, got \(3,"):
            realised_upper_bound(np.ones(shape), s, 20.0)


# ----------------------------------------------------------------------------------------------
# Against the simulator: real energy model, static and greedy schedules, adversarial layouts
# ----------------------------------------------------------------------------------------------

N_DEV = 6
MC_RUNS = 24
LAYOUTS = ("random", "stacked", "centre_fan", "spread", "corner")


def make_layout(kind: str, region: float, sensor: Sensor, g: np.random.Generator) -> Layout:
    n = N_DEV
    if kind == "random":
        x, y, o = g.random(n) * region, g.random(n) * region, g.random(n) * 360 - 180
    elif kind == "stacked":  # all on one point, one orientation: maximal overlap
        p = g.random(2) * region
        x, y, o = np.full(n, p[0]), np.full(n, p[1]), np.full(n, g.random() * 360)
    elif kind == "centre_fan":  # all at the centre, FoVs side by side: no overlap where the FoV allows
        x, y = np.full(n, region / 2), np.full(n, region / 2)
        o = np.arange(n) * sensor.fov_deg
    elif kind == "spread":  # a 3 x 2 lattice, the best a handful of devices can do without stacking
        gx, gy = np.meshgrid((np.arange(3) + 0.5) * region / 3, (np.arange(2) + 0.5) * region / 2)
        x, y, o = gx.ravel(), gy.ravel(), np.arange(n) * 60.0
    elif kind == "corner":  # stacked on a corner: most of every sector outside the region
        x, y, o = np.zeros(n), np.zeros(n), np.full(n, 45.0)
    else:
        raise ValueError(kind)
    return Layout(np.asarray(x, float), np.asarray(y, float), np.asarray(o, float), sensor)


def simulated_counts(f_max: float, window: int, greedy: bool, seed: int):
    """Window counts of MC_RUNS independent runs of N_DEV devices (stacked as MC_RUNS * N_DEV
    columns of one energy simulation), through the real eq. (4) simulator from empty batteries."""
    g = np.random.default_rng(seed)
    horizon = 3 * window + window // 2  # three full windows and a dropped tail
    m = MC_RUNS * N_DEV
    if greedy:  # asks every TTI: the most energy-hungry schedule there is
        requests = np.ones((horizon, m), dtype=bool)
    else:
        requests = periodic_requests(np.full(m, f_max), g.random(m), horizon)
    energy = EnergyModel(0.1, f_max, 10)
    harvests = draw_harvests(energy, horizon, m, g)
    trace = simulate_energy(requests, energy, harvests=harvests)
    counts = window_counts(trace.sensed, window)  # (m, K)
    k = counts.shape[1]
    # pathwise energy accounting behind step 4: activations of the full windows <= harvests before them
    q_act, q_h = energy.quanta
    assert np.all(counts.sum(axis=1) * q_act <= q_h * harvests[: k * window - 1].sum(axis=0))
    return counts.reshape(MC_RUNS, N_DEV, k), horizon


def _per_run_bounds(counts: np.ndarray, sensor: Sensor, region: float, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Per-window and realised-nbar grid-aware bounds of every run, from one table of G_h."""
    delta = h / math.sqrt(2) * (1 + 1e-6)  # a hair above the library's delta (tolerance included)
    table = sector_detection_integral(np.arange(int(counts.max()) + 2), sensor, delta)
    per_window = np.minimum(1.0, table[counts].sum(axis=1) / region**2).mean(axis=1)  # (runs,)
    nbar = counts.mean(axis=2)
    lo = np.floor(nbar).astype(int)
    ghat = table[lo] + (nbar - lo) * (table[lo + 1] - table[lo])
    realised = np.minimum(1.0, ghat.sum(axis=1) / region**2)
    return per_window, realised


@pytest.mark.parametrize("f_max", [1e-3, 1e-2, 1e-1, 1.0])
@pytest.mark.parametrize("window", [10, 100, 1000])
def test_simulated_coverage_never_exceeds_the_bound(f_max, window):
    """Every run below its realised bound (exactly), every MC mean below UB_decay (3 SE), for
    periodic schedules at f_max and the greedy schedule, 5 layouts, 3 FoVs, 2 region sizes."""
    ratios = []  # (MC mean / bound, scenario)
    for greedy in (False, True):
        counts, horizon = simulated_counts(f_max, window, greedy, seed=int(1e6 * f_max) + window + greedy)
        nbar_mean = counts.mean(axis=2).mean(axis=0)  # per device, over runs
        c = activation_budget(f_max, window, horizon)
        se = counts.mean(axis=2).std(axis=0, ddof=1) / math.sqrt(MC_RUNS)
        assert np.all(nbar_mean - 3 * se <= c + 1e-12)
        flat = counts.transpose(1, 0, 2).reshape(N_DEV, -1)  # (N, runs * K): every run's windows as columns
        for fov in (60.0, 180.0, 360.0):
            sensor = Sensor(fov, 3.0, 1.0)
            for region, h in ((6.0, 0.25), (10.0, 0.5)):
                grid = EvaluationGrid(region, h)
                ub = decay_aware_upper_bound(N_DEV, f_max, window, horizon, sensor, region, resolution_m=h)
                per_window, realised = _per_run_bounds(counts, sensor, region, h)
                for i, kind in enumerate(LAYOUTS):
                    layout = make_layout(kind, region, sensor, np.random.default_rng(1000 * i + int(fov)))
                    eff = evaluate_counts(layout, flat, grid, fps=footprints(layout, grid)).window_effective_coverage
                    per_run = eff.reshape(MC_RUNS, -1).mean(axis=1)
                    assert np.all(per_run <= per_window + 1e-12), (kind, fov, region)
                    assert np.all(per_window <= realised + 1e-12), (kind, fov, region)
                    mean, sem = per_run.mean(), per_run.std(ddof=1) / math.sqrt(MC_RUNS)
                    assert mean - 3 * sem <= ub, (kind, fov, region, greedy, mean, sem, ub)
                    ratios.append((mean / ub if ub > 0 else 0.0, kind, fov, region, greedy))
        # the library's realised bound agrees with the table-based one (first run, one sensor)
        sensor = Sensor(180.0, 3.0, 1.0)
        _, realised = _per_run_bounds(counts[:1], sensor, 6.0, 0.25)
        assert realised_upper_bound(counts[0], sensor, 6.0, 0.25) == pytest.approx(realised[0], rel=1e-5)
    # not vacuous: where a device can afford about one activation per window, some layout and
    # schedule reach at least 40 % of the bound (the rest is the start from empty batteries,
    # overlap and boundary loss of six devices)
    if activation_budget(f_max, window, 3 * window + window // 2) >= 0.9:
        assert max(ratios)[0] >= 0.4, max(ratios)


@given(n=st.integers(1, 12), sensor=sensors, region=st.sampled_from([2.0, 5.0, 8.0]), h=st.sampled_from([0.1, 0.25, 0.5]),
       window=st.integers(1, 50), k=st.integers(1, 4), seed=st.integers(0, 2**32 - 1))
def test_any_layout_and_counts_stay_below_the_realised_bound(n, sensor, region, h, window, k, seed):
    """Whatever the positions (edges and corners included), orientations and window counts, a run's
    mean effective coverage on the grid is at most its realised bound, per window and averaged, and
    the averaged bound is at least the per-window one (the bound's steps 1-3 hold for every realisation)."""
    g = np.random.default_rng(seed)
    snap = g.random((n, 2)) < 0.2  # some devices exactly on the border
    xy = np.where(snap, g.choice([0.0, region], size=(n, 2)), g.uniform(0.0, region, (n, 2)))
    layout = Layout(xy[:, 0], xy[:, 1], g.uniform(-360.0, 360.0, n), sensor)
    counts = g.integers(0, window + 1, size=(n, k)) * (g.random((n, 1)) < 0.8)  # a few devices never sense
    cov = evaluate_counts(layout, counts, EvaluationGrid(region, h)).mean_effective_coverage
    per_window = realised_upper_bound(counts, sensor, region, h, per_window=True)
    averaged = realised_upper_bound(counts, sensor, region, h)
    assert 0.0 <= cov <= per_window * (1 + 1e-12) + 1e-15
    assert per_window <= averaged * (1 + 1e-12) + 1e-15


def test_bound_is_nearly_attained_by_one_omni_device():
    """Hand case: one 360 deg device in the centre of a 2 x 2 m region, r_max = 1 m, eta = 1 /m,
    one activation per window: coverage is the grid mean of e^{-r} over the disc, and the
    continuous bound G(1) / L^2 = 2 pi (1 - 2 / e) / 4 is within 1 % of it."""
    s = Sensor(360.0, 1.0, 1.0)
    grid = EvaluationGrid(2.0, 0.1)
    layout = Layout(np.array([1.0]), np.array([1.0]), np.array([0.0]), s)
    counts = np.ones((1, 4), dtype=np.int64)
    cov = evaluate_counts(layout, counts, grid).mean_effective_coverage
    ax = grid.axis_m()
    r = np.hypot(ax[None, :] - 1.0, ax[:, None] - 1.0)
    hand = float(np.where(r <= 1.0, np.exp(-r), 0.0).sum() / grid.n_points)
    assert cov == pytest.approx(hand, rel=1e-12)
    cont = 2 * math.pi * (1 - 2 / math.e) / 4
    assert realised_upper_bound(counts, s, 2.0) == pytest.approx(cont, rel=1e-13)
    assert abs(cov - cont) < 0.01 * cont
    # the grid-aware bound holds, and its cell allowance is modest at h = 0.1 m
    grid_bound = realised_upper_bound(counts, s, 2.0, 0.1)
    assert cov <= grid_bound < 1.25 * cov
    # an energy budget of exactly one activation per window (f = 1e-3, W = 1000, long horizon)
    # gives nearly the same bound: c = 1 - 1e-3 / K
    assert decay_aware_upper_bound(1, 1e-3, 1000, 10**6, s, 2.0) == pytest.approx(cont, rel=1e-5)


# Properties a manual mutation audit (2026-12-24) found unasserted: each test below fails on a
# plausible bug (a changed comparison, constant or formula) that the rest of the suite let through.


def test_realised_bound_per_window_takes_min_before_the_mean():
    """FoV 360, r = 1, eta = 0: G(1) = pi on a 1 x 1 region. counts [[1, 0]]: window 0 saturates
    (min(1, pi) = 1), window 1 holds nothing, so the per-window bound is 0.5; the nbar form is
    min(1, Ghat(0.5)) = min(1, pi / 2) = 1."""
    from aiotlib.model.bounds import realised_upper_bound

    s = Sensor(360.0, 1.0, 0.0)
    counts = np.array([[1, 0]])
    assert realised_upper_bound(counts, s, 1.0, per_window=True) == pytest.approx(0.5, abs=1e-15)
    assert realised_upper_bound(counts, s, 1.0) == 1.0


@pytest.mark.parametrize("fov,r_max,eta", [(360.0, 1000.0, 2.0), (60.0, 50.0, 10.0)])
def test_g1_closed_form_at_large_eta_r(fov, r_max, eta):
    """The composite rule must refine with eta R (the integrand lives on 1 / eta)."""
    from aiotlib.model.bounds import sector_detection_integral

    s = Sensor(fov, r_max, eta)
    a = math.radians(fov)
    exact = a * (1 - math.exp(-eta * r_max) * (1 + eta * r_max)) / eta**2
    assert sector_detection_integral(1, s) == pytest.approx(exact, rel=1e-12)
