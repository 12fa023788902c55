"""Battery dynamics (eq. 4), f_max (eq. 5) and the static schedule, against a plain reference."""

from fractions import Fraction

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from aiotlib.errors import ConfigError
from aiotlib.model.energy import EnergyModel, periodic_requests, simulate_energy, window_counts


def reference_simulation(requests, harvests, lam, f_max, cap_e_act):
    """TTI by TTI with exact rationals, straight from MODEL.md (independent of the fast code)."""
    e_h = Fraction(f_max).limit_denominator(10**6) / Fraction(lam).limit_denominator(10**6)
    cap = Fraction(cap_e_act)
    n_tti, n_dev = requests.shape
    sensed = np.zeros_like(requests, dtype=bool)
    levels = []
    for j in range(n_dev):
        b = Fraction(0)
        trace = [b]
        for t in range(n_tti):
            consume = 0
            if requests[t, j] and b >= 1:
                sensed[t, j] = True
                consume = 1
            b = min(cap, max(b - consume, Fraction(0)) + (e_h if harvests[t, j] else 0))
            trace.append(b)
        levels.append(trace)
    return sensed, levels


def test_ten_harvests_of_a_tenth_pay_one_activation():
    # f_max / lambda = 0.01 / 0.1 = 0.1 E_act per harvest; 10 * (0.01 / 0.1) < 1 in floating point.
    assert 10 * (0.01 / 0.1) < 1.0
    e = EnergyModel(0.1, 0.01, 10)
    assert e.quanta == (10, 1)
    req = np.zeros((12, 1), dtype=bool)
    req[10, 0] = True
    req[11, 0] = True
    harv = np.zeros((12, 1), dtype=bool)
    harv[:10, 0] = True
    tr = simulate_energy(req, e, harvests=harv)
    assert tr.sensed[:, 0].tolist() == [False] * 10 + [True, False]
    assert tr.final_battery_e_act[0] == 0.0


def test_hand_trace():
    # f_max = lambda: one harvest = one activation; capacity 2.
    e = EnergyModel(0.5, 0.5, 2)
    harv = np.array([1, 1, 1, 0, 0, 0, 1, 0], dtype=bool)[:, None]
    req = np.array([1, 0, 1, 1, 1, 1, 0, 1], dtype=bool)[:, None]
    # B: 0 ->(t0 req, no energy; +1) 1 ->(t1 +1) 2 ->(t2 sense, +1) 2 ->(t3 sense) 1 ->(t4 sense) 0
    #    ->(t5 req, empty) 0 ->(t6 +1) 1 ->(t7 sense) 0
    tr = simulate_energy(req, e, harvests=harv)
    assert tr.sensed[:, 0].astype(int).tolist() == [0, 0, 1, 1, 1, 0, 0, 1]
    assert tr.max_battery_quanta[0] == 2 * e.quanta[0]
    assert tr.min_battery_quanta[0] == 0


@given(
    st.integers(1, 400),  # long enough that most examples sense (E_H = f_max / lambda E_act per harvest)
    st.integers(1, 4),
    st.sampled_from([0.05, 0.1, 0.5, 1.0]),
    st.sampled_from([0.01, 0.05, 0.1, 0.3, 1.0]),
    st.sampled_from([1.0, 2.0, 10.0]),
    st.integers(0, 2**31),
)
def test_battery_matches_reference_and_invariants(n_tti, n_dev, lam, f_max, cap, seed):
    g = np.random.default_rng(seed)
    e = EnergyModel(lam, f_max, cap)
    req = g.random((n_tti, n_dev)) < g.random()
    harv = g.random((n_tti, n_dev)) < lam
    tr = simulate_energy(req, e, harvests=harv)
    ref_sensed, levels = reference_simulation(req, harv, lam, f_max, cap)
    assert np.array_equal(tr.sensed, ref_sensed)
    q_act, _ = e.quanta
    for j in range(n_dev):
        assert min(levels[j]) >= 0 and max(levels[j]) <= cap  # never negative, never above E_max
        assert Fraction(int(tr.max_battery_quanta[j]), q_act) == max(levels[j])
        assert tr.final_battery_e_act[j] == pytest.approx(float(levels[j][-1]))
    assert tr.min_battery_quanta.min() >= 0
    assert tr.max_battery_quanta.max() <= e.capacity_quanta
    assert not np.any(tr.sensed & ~req)  # no sensing without a request
    # no sensing without energy: what was spent never exceeds what was harvested
    _, q_h = e.quanta
    assert np.all(tr.sensed.sum(axis=0) * q_act <= harv.sum(axis=0) * q_h)


@pytest.mark.parametrize("f_max", [0.001, 0.01, 0.1])
def test_long_run_sensed_fraction_at_most_f_max(f_max):
    e = EnergyModel(0.1, f_max, 10)
    n_tti, n_dev = 200_000, 20
    req = np.ones((n_tti, n_dev), dtype=bool)  # greedy: ask every TTI
    tr = simulate_energy(req, e, rng=np.random.default_rng(7))
    frac = tr.sensed.mean()
    # the harvested energy per TTI is f_max on average: sd of the mean of n Bernoulli harvests
    sd = f_max * np.sqrt((1 - 0.1) / (0.1 * n_tti * n_dev))
    assert frac <= f_max + 4 * sd
    assert frac >= f_max - 4 * sd - 10 / n_tti  # greedy use wastes only the final battery


def test_periodic_requests_exact_counts():
    f = np.array([0.1, 0.01, 0.25, 0.0, 1.0, 0.3])
    ph = np.array([0.0, 0.5, 0.99, 0.2, 0.0, 0.7])
    req = periodic_requests(f, ph, 1000, t_on_tti=1)
    assert req[:, 0].sum() == 100 and req[:, 1].sum() == 10 and req[:, 2].sum() == 250
    assert req[:, 3].sum() == 0 and req[:, 4].sum() == 1000
    assert abs(req[:, 5].sum() - 300) <= 1
    # every window of one period holds exactly one request when the period is an integer
    c = window_counts(req[:, :1], 10)
    assert np.all(c == 1)
    burst = periodic_requests(np.array([0.1]), np.array([0.0]), 100, t_on_tti=5)
    assert burst[:, 0].sum() == 10 and burst[:5, 0].all() and not burst[5:50, 0].any()


def test_window_counts_shape_and_tail():
    s = np.ones((2500, 3), dtype=bool)
    c = window_counts(s, 1000)
    assert c.shape == (3, 2) and np.all(c == 1000)
    with pytest.raises(ConfigError):
        window_counts(s[:10], 1000)


@pytest.mark.parametrize(
    "lam,f,match",
    [(0.0, 0.1, "harvest_probability"), (1.5, 0.1, "harvest_probability"), (0.1, 0.0, "f_max"), (0.1, 1.2, "f_max")],
)
def test_energy_model_rejects_bad_values(lam, f, match):
    with pytest.raises(ConfigError, match=match):
        EnergyModel(lam, f, 10)


def two_sample_chi2_p(a: np.ndarray, b: np.ndarray, min_expected: float = 5.0) -> float:
    """p-value of the two-sample chi-square test that integer samples ``a`` and ``b`` (the same size)
    come from one distribution; values are pooled into bins of at least ``min_expected`` per sample."""
    from scipy.stats import chi2

    top = int(max(a.max(), b.max()))
    ca, cb = np.bincount(a, minlength=top + 1), np.bincount(b, minlength=top + 1)
    bins, acc_a, acc_b = [], 0, 0
    for x, y in zip(ca, cb):  # merge neighbouring values until both expectations reach min_expected
        acc_a, acc_b = acc_a + x, acc_b + y
        if (acc_a + acc_b) / 2 >= min_expected:
            bins.append((acc_a, acc_b))
            acc_a = acc_b = 0
    if bins and acc_a + acc_b:
        bins[-1] = (bins[-1][0] + acc_a, bins[-1][1] + acc_b)
    if len(bins) < 2:
        return 1.0  # one bin: nothing to compare beyond the means
    o = np.array(bins, dtype=float)
    e = o.sum(axis=1, keepdims=True) / 2
    stat = float(((o - e) ** 2 / e).sum())
    return float(chi2.sf(stat, len(bins) - 1))


@pytest.mark.parametrize("f_max,duty,t_on", [(0.1, 0.1, 1), (0.01, 0.01, 1), (0.1, 0.05, 3), (0.001, 0.001, 1)])
def test_binomial_gap_simulator_has_the_same_distribution(f_max, duty, t_on):
    """simulate_periodic_counts vs the TTI-level simulator: per window, the same mean, the same
    variance and the same histogram of the counts (two-sample chi-square over the pooled bins)."""
    from aiotlib.model.energy import simulate_periodic_counts

    e = EnergyModel(0.1, f_max, 10)
    n_dev, n_tti, w = 400, 4000, 500
    g = np.random.default_rng(11)
    ph = g.random(n_dev)
    f = np.full(n_dev, duty)
    fast = simulate_periodic_counts(f, ph, n_tti, w, e, g, t_on_tti=t_on)
    req = periodic_requests(f, ph, n_tti, t_on)
    slow = window_counts(simulate_energy(req, e, rng=g).sensed, w)
    assert fast.shape == slow.shape == (n_dev, n_tti // w)
    assert np.all(fast <= window_counts(req, w))  # never more than requested
    for k in range(fast.shape[1]):
        a, b = fast[:, k], slow[:, k]
        se = np.sqrt((a.var() + b.var()) / n_dev) + 1e-9
        assert abs(a.mean() - b.mean()) < 4.5 * se + 1e-9, (k, a.mean(), b.mean())
        se_var = np.sqrt(2 * (a.var() ** 2 + b.var() ** 2) / (n_dev - 1)) + 1e-9  # near-normal counts
        assert abs(a.var() - b.var()) < 4.5 * se_var + 1e-9, (k, a.var(), b.var())
        assert two_sample_chi2_p(a, b) > 1e-4, (k, np.bincount(a), np.bincount(b))


def test_deferred_requests_are_served_late_never_early():
    """Hand trace, E_act = E_H = 1, one harvest (end of TTI 1), requests at t = 0 and 4.

    Lost: t = 0 is refused (empty battery), t = 4 is paid by the harvest. Deferred: t = 0 is served at
    t = 2, the first TTI with energy, so nothing is left for t = 4 (refused, pending to the end)."""
    e = EnergyModel(1.0, 1.0, 3)
    requests = np.zeros((6, 1), dtype=bool)
    requests[0, 0] = requests[4, 0] = True
    harvests = np.zeros((6, 1), dtype=bool)
    harvests[1, 0] = True  # paid at the end of TTI 1: available from TTI 2
    lost = simulate_energy(requests, e, harvests=harvests).sensed[:, 0]
    late = simulate_energy(requests, e, harvests=harvests, defer=True).sensed[:, 0]
    assert lost.tolist() == [False, False, False, False, True, False]
    assert late.tolist() == [False, False, True, False, False, False]
    # with energy to spare at every request (none at t = 0, when every battery is empty), deferring changes nothing
    rich = np.ones((6, 1), dtype=bool)
    later = np.zeros((6, 1), dtype=bool)
    later[2, 0] = later[5, 0] = True
    np.testing.assert_array_equal(simulate_energy(later, e, harvests=rich).sensed,
                                  simulate_energy(later, e, harvests=rich, defer=True).sensed)


def test_harvest_times_are_bernoulli_harvests():
    """Geometric gaps give Bernoulli(lambda) harvests: rate lambda per TTI, independent TTIs (the
    number of harvests of a device in T TTIs is Binomial(T, lambda): mean and variance), the
    matrix and the times agree, and a small block (top-up draws) changes nothing but the stream."""
    from aiotlib.model.energy import draw_harvest_times, draw_harvests

    e = EnergyModel(0.1, 0.1, 10)
    n_tti, n_dev = 2000, 3000
    times = draw_harvest_times(e, n_tti, n_dev, np.random.default_rng(1))
    assert times.min() >= 0 and times.max() <= n_tti and np.all(np.diff(times, axis=1) >= 0)
    real = times < n_tti
    assert np.all(np.diff(np.where(real, times, -1), axis=1)[real[:, 1:]] > 0)  # one harvest per TTI at most
    per_device = real.sum(axis=1)
    mean, var = n_tti * 0.1, n_tti * 0.1 * 0.9
    assert abs(per_device.mean() - mean) < 4.5 * np.sqrt(var / n_dev)
    assert abs(per_device.var() / var - 1) < 4.5 * np.sqrt(2 / (n_dev - 1))  # s.e. of a variance ratio: 0.026
    matrix = draw_harvests(e, n_tti, n_dev, np.random.default_rng(1))
    assert matrix.shape == (n_tti, n_dev) and np.array_equal(matrix.sum(axis=0), per_device)
    assert np.array_equal(np.sort(np.nonzero(matrix.T)[1]), np.sort(times[real]))
    by_tti = matrix.mean(axis=1)  # every TTI has rate lambda, the first and the last included
    se_tti = np.sqrt(0.1 * 0.9 / n_dev)  # 0.0055
    for t in (0, 1, n_tti - 2, n_tti - 1):  # an off-by-one at either end shows here
        assert abs(by_tti[t] - 0.1) < 4.5 * se_tti, (t, by_tti[t])
    assert abs(by_tti[:100].mean() - 0.1) < 4.5 * se_tti / 10 and abs(by_tti[-100:].mean() - 0.1) < 4.5 * se_tti / 10
    # independent TTIs: consecutive TTIs of a device are uncorrelated (s.e. of the correlation 1/sqrt(n))
    x = matrix[:-1].ravel().astype(float), matrix[1:].ravel().astype(float)
    assert abs(np.corrcoef(*x)[0, 1]) < 4.5 / np.sqrt(x[0].size)
    small = draw_harvest_times(e, n_tti, 50, np.random.default_rng(2), block=7)
    assert np.all(np.diff(small, axis=1) >= 0)
    assert abs((small < n_tti).sum(axis=1).mean() - mean) < 4.5 * np.sqrt(var / 50)  # s.e. 1.9


@given(
    n_dev=st.integers(1, 6), n_tti=st.integers(1, 3000), window=st.integers(1, 400), t_on=st.integers(1, 3),
    lam=st.sampled_from([0.05, 0.1, 0.5, 1.0]), f_max=st.sampled_from([0.001, 0.01, 0.1, 0.3]),
    capacity=st.sampled_from([1.0, 3.0, 10.0]), seed=st.integers(0, 2**32 - 1),
)
def test_event_counts_equal_the_tti_loop(n_dev, n_tti, window, t_on, lam, f_max, capacity, seed):
    """static_window_counts == window_counts(simulate_energy(periodic_requests)) from the same
    generator state, bit for bit (duty cycles from 0 to f_max, device 0 at f_max, any horizon and
    window). Only cases where something is sensed count: two all-zero arrays would compare nothing."""
    from aiotlib.model.energy import static_window_counts

    if window > n_tti:
        window = n_tti
    e = EnergyModel(lam, f_max, capacity)
    g = np.random.default_rng(seed)
    f = g.choice([0.0, f_max / 2, f_max], size=n_dev)
    f[0] = f_max
    ph = g.random(n_dev)
    req = periodic_requests(f, ph, n_tti, t_on)
    slow = window_counts(simulate_energy(req, e, rng=np.random.default_rng(seed + 1)).sensed, window)
    assume(slow.any())
    fast = static_window_counts(f, ph, n_tti, window, e, np.random.default_rng(seed + 1), t_on_tti=t_on)
    np.testing.assert_array_equal(fast, slow)


def test_phase_modes():
    """``phase``: aligned (all 0: devices of one duty cycle ask in the same TTIs), staggered (j / N:
    evenly spread over the period), random (uniform in [0, 1), from the generator)."""
    from aiotlib.model.operation import draw_phases

    np.testing.assert_array_equal(draw_phases(4, "aligned", np.random.default_rng(0)), np.zeros(4))
    np.testing.assert_array_equal(draw_phases(4, "staggered", np.random.default_rng(0)), [0.0, 0.25, 0.5, 0.75])
    r = draw_phases(1000, "random", np.random.default_rng(3))
    np.testing.assert_array_equal(r, np.random.default_rng(3).random(1000))
    assert r.min() >= 0 and r.max() < 1
    with pytest.raises(ValueError, match="aligned, staggered"):
        draw_phases(3, "sync", np.random.default_rng(0))
    f = np.full(4, 0.25)  # period 4 TTIs
    aligned = periodic_requests(f, draw_phases(4, "aligned", None), 16)
    assert np.all(aligned == aligned[:, :1])  # every device asks in the same TTIs
    staggered = periodic_requests(f, draw_phases(4, "staggered", None), 16)
    assert np.all(staggered.sum(axis=1) == 1)  # one request per TTI: the four phases tile the period
    assert np.all(staggered.sum(axis=0) == 4)


@pytest.mark.parametrize("call, message", [
    (lambda e: simulate_energy(np.zeros(5, bool), e, rng=np.random.default_rng(0)), r"requests must have shape \(T, N\), got \(5,\)"),
    (lambda e: simulate_energy(np.zeros((5, 2), bool), e), "simulate_energy needs rng or harvests"),
    (lambda e: simulate_energy(np.zeros((5, 2), bool), e, harvests=np.zeros((5, 3), bool)),
     r"harvests shape \(5, 3\) != requests shape \(5, 2\)"),
    (lambda e: periodic_requests(np.array([1.5]), np.array([0.0]), 10), r"duty_cycle must be in \[0, 1\]"),
    (lambda e: periodic_requests(np.array([np.nan]), np.array([0.0]), 10), r"duty_cycle must be in \[0, 1\]"),
    (lambda e: periodic_requests(np.array([0.1, 0.2]), np.array([0.0]), 10), r"phase shape \(1,\) != duty_cycle shape \(2,\)"),
    (lambda e: periodic_requests(np.array([0.1]), np.array([1.0]), 10), r"phase must be in \[0, 1\)"),
    (lambda e: periodic_requests(np.array([0.1]), np.array([0.0]), 10, t_on_tti=0), "t_on_tti=0 must be"),
])
def test_bad_energy_inputs_are_refused_naming_them(call, message):
    """The simulator's and the static schedule's inputs (eqs. 4-5, Sec. IV-A) are checked before any
    work: a ConfigError that names the input, not a numpy error from inside the compiled loop."""
    with pytest.raises(ConfigError, match=message):
        call(EnergyModel(0.1, 0.1, 10))


# Properties a manual mutation audit (2026-12-24) found unasserted: each test below fails on a
# plausible bug (a changed comparison, constant or formula) that the rest of the suite let through.


def _small_deployment(horizon_tti):
    from aiotlib.model.deployment import Deployment
    from aiotlib.model.geometry import Sensor

    rng = np.random.default_rng(7)
    n = 6
    return Deployment(region_m=10.0, sensor=Sensor(60.0, 3.0, 1.0), window_tti=20, x_m=rng.uniform(0, 10, n),
                      y_m=rng.uniform(0, 10, n), orientation_deg=rng.uniform(0, 360, n),
                      duty_cycle=np.full(n, 0.1), energy=EnergyModel(0.1, 0.1, 10.0), horizon_tti=horizon_tti)


def test_default_horizon_is_ten_windows_for_trace_and_counts():
    from aiotlib.model.operation import simulate_counts, simulate_trace

    dep = _small_deployment(None)
    trace = simulate_trace(dep, np.random.default_rng(3))
    assert trace.sensed.shape == (10 * dep.window_tti, dep.n_devices)
    np.testing.assert_array_equal(window_counts(trace.sensed, dep.window_tti),
                                  simulate_counts(dep, np.random.default_rng(3)))


def test_requested_counts_drop_the_tail_like_window_counts():
    from aiotlib.model.operation import requested_counts

    f = np.array([0.1, 0.25, 0.5, 1.0])
    ph = np.array([0.0, 0.3, 0.6, 0.9])
    for n_tti in (200, 205, 219):
        np.testing.assert_array_equal(requested_counts(f, ph, n_tti, 20),
                                      window_counts(periodic_requests(f, ph, n_tti), 20))


# Properties a third manual mutation audit (2026-12-24) found unasserted: deployment files, seeds and
# streams, optimize and evaluate, config bounds, code_tokens, eq. (5) and the phase modes.


def test_derive_rng_streams_follow_the_whole_key_path_in_order():
    """Same (seed, keys): same stream; another seed, another key, or the same keys in another
    order (a path, e.g. run 1 of training 2 vs run 2 of training 1): another stream."""
    from aiotlib.rng import derive_rng

    def draw(*args):
        return derive_rng(*args).random(8)

    np.testing.assert_array_equal(draw(0, "fig", 3), draw(0, "fig", 3))
    np.testing.assert_array_equal(draw(0, "fig", np.int64(3)), draw(0, "fig", 3))
    streams = [draw(0, "fig", 3), draw(1, "fig", 3), draw(0, "fig", 4), draw(0, "fag", 3), draw(0, 3, "fig"),
               draw(0, "a", 1, 2), draw(0, "a", 2, 1), draw(0, "fig"), draw(0, "fig", 3, "operation")]
    for i in range(len(streams)):
        for j in range(i):
            assert not np.array_equal(streams[i], streams[j]), (i, j)
    assert draw(0, "run", 0).shape == (8,)  # key 0 (the first run) is a valid key
    with pytest.raises(ValueError, match=">= 0"):
        derive_rng(0, -1)


def test_harvest_quantum_is_f_max_over_lambda():
    """Eq. (5): lambda E_H = f_max E_act, so E_H = f_max / lambda in units of E_act."""
    from aiotlib.model.energy import EnergyModel

    assert EnergyModel(0.5, 0.1).harvest_e_act == pytest.approx(0.2)
    assert EnergyModel(0.1, 0.001).harvest_e_act == pytest.approx(0.01)
    assert EnergyModel(0.25, 0.25).harvest_e_act == 1.0


@pytest.mark.parametrize("phase_mode", ["aligned", "staggered"])
def test_simulate_trace_operates_the_phase_mode_it_is_given(phase_mode):
    """lambda = f_max = 1: one E_act harvested every TTI, from an empty battery. At f = 0.25 (period
    4 TTIs), aligned phases ask at t = 0, 4, 8, ... (t = 0 refused: empty battery); staggered phases
    j / 4 ask at t = -j mod 4, and device j senses at its first request from t = 1 on."""
    from aiotlib.model.deployment import Deployment
    from aiotlib.model.energy import EnergyModel
    from aiotlib.model.geometry import Sensor
    from aiotlib.model.operation import simulate_trace

    n, horizon = 4, 40
    dep = Deployment(region_m=4.0, sensor=Sensor(90.0, 1.5, 1.0), window_tti=10, x_m=np.full(n, 2.0),
                     y_m=np.full(n, 2.0), orientation_deg=np.zeros(n), duty_cycle=np.full(n, 0.25),
                     energy=EnergyModel(1.0, 1.0, 10.0), horizon_tti=horizon)
    sensed = simulate_trace(dep, np.random.default_rng(0), phase_mode).sensed
    t = np.arange(horizon)
    for j in range(n):
        offset = 0 if phase_mode == "aligned" else (-j) % 4
        expected = (t % 4 == offset) & (t >= 1)
        np.testing.assert_array_equal(sensed[:, j], expected, err_msg=f"device {j}")


# ----------------------------------------------------------------------------------------------
# window_chain: one draw per window from the window's exact law
# ----------------------------------------------------------------------------------------------


def brute_force_window_law(period, n_requests, lam, q_act, q_h, cap):
    """(activations, battery after) of n requests P TTIs apart from each battery before, by summing
    over every Bernoulli harvest sequence of the n P TTIs (independent of the recursion)."""
    from itertools import product

    law = np.zeros((cap + 1, n_requests + 1, cap + 1))
    for b0 in range(cap + 1):
        for seq in product((0, 1), repeat=period * n_requests):
            prob = float(np.prod([lam if s else 1 - lam for s in seq]))
            battery, count = b0, 0
            for r in range(n_requests):
                for s in seq[r * period:(r + 1) * period]:  # TTI by TTI, capped each time (eq. 4)
                    battery = min(cap, battery + s * q_h)
                if battery >= q_act:
                    battery -= q_act
                    count += 1
            law[b0, count, battery] += prob
    return law


@pytest.mark.parametrize("period,n,lam,f_max,cap", [(2, 3, 0.3, 0.3, 2), (3, 3, 0.5, 0.25, 2), (1, 6, 0.1, 0.1, 3),
                                                    (2, 4, 1.0, 0.5, 3)])
def test_window_chain_law_is_the_brute_force_law(period, n, lam, f_max, cap):
    from aiotlib.model.energy import window_chain_law

    e = EnergyModel(lam, f_max, cap)
    q_act, q_h = e.quanta
    before, last = window_chain_law(period, n, e)
    np.testing.assert_allclose(last, brute_force_window_law(period, n, lam, q_act, q_h, e.capacity_quanta), atol=1e-14)
    np.testing.assert_allclose(before[:, :n], brute_force_window_law(period, n - 1, lam, q_act, q_h, e.capacity_quanta),
                               atol=1e-14)
    assert not before[:, n].any()  # n - 1 requests: at most n - 1 activations
    np.testing.assert_allclose(last.sum(axis=(1, 2)), 1.0, atol=1e-13)  # a law from every battery level


def test_chain_devices_are_integer_periods_dividing_the_window():
    from aiotlib.model.energy import chain_devices

    e = EnergyModel(0.1, 0.1, 10)
    f = np.array([0.0, 0.1, 0.05, 0.025, 0.075, 0.3, 0.001, 1 / 64])
    # P = inf, 10, 20, 40, 13.3 (not whole), 3.33, 1000 (one request per window), 64 (whole, does not divide 1000)
    assert chain_devices(f, 3000, 1000, 1, 20, e).tolist() == [False, True, True, True, False, False, False, False]
    assert chain_devices(f, 3000, 1000, 1, 30, e).tolist() == [False, True, True, False, False, False, False, False]
    assert not chain_devices(f, 3000, 1000, 2, 20, e).any()  # bursts of two TTIs
    assert not chain_devices(f, 999, 1000, 1, 20, e).any()  # no full window
    big = EnergyModel(0.1, 0.1, 10_000)  # 10,001 battery levels: the law would take too long to build
    assert not chain_devices(f, 3000, 1000, 1, 20, big).any()


def test_window_chain_is_the_request_sampler_where_harvests_are_certain():
    """lambda = 1: both samplers are deterministic and must agree exactly (mixed eligible and not)."""
    from aiotlib.model.energy import chain_devices, simulate_periodic_counts

    e = EnergyModel(1.0, 0.5, 3)
    g = np.random.default_rng(5)
    f = g.choice([0.0, 0.1, 0.05, 0.075, 0.5], 60)
    ph = g.random(60)
    assert chain_devices(f, 600, 100, 1, 2, e).sum() > 20
    a = simulate_periodic_counts(f, ph, 650, 100, e, np.random.default_rng(1), chain_laws={}, chain_min_requests=2)
    b = simulate_periodic_counts(f, ph, 650, 100, e, np.random.default_rng(2))
    np.testing.assert_array_equal(a, b)


def test_window_chain_without_eligible_devices_is_the_request_sampler_bit_for_bit():
    from aiotlib.model.energy import simulate_periodic_counts

    e = EnergyModel(0.1, 0.1, 10)
    f = np.full(30, 0.075)  # P = 13.3: no device of the chain
    ph = np.random.default_rng(0).random(30)
    a = simulate_periodic_counts(f, ph, 3000, 1000, e, np.random.default_rng(4), chain_laws={})
    b = simulate_periodic_counts(f, ph, 3000, 1000, e, np.random.default_rng(4))
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("lam,f_max,cap,duty,w", [(0.1, 0.1, 10, 0.1, 1000), (0.1, 0.025, 10, 0.025, 1000),
                                                  (0.5, 0.5, 2, 0.5, 40), (0.1, 0.01, 3, 0.05, 500)])
def test_window_chain_has_the_tti_simulators_distribution(lam, f_max, cap, duty, w):
    """Against the TTI-level simulator (independent of both samplers): per window the same mean,
    variance and histogram, and the same covariance of consecutive windows (the battery between them)."""
    from aiotlib.model.energy import chain_devices, simulate_periodic_counts

    e = EnergyModel(lam, f_max, cap)
    n_dev, n_tti = 3000, 3 * w + 17
    g = np.random.default_rng(21)
    ph = g.random(n_dev)
    f = np.full(n_dev, duty)
    assert chain_devices(f, n_tti, w, 1, 20, e).all()
    laws = {}
    fast = simulate_periodic_counts(f, ph, n_tti, w, e, g, chain_laws=laws)
    assert len(laws) == 3  # one period: its law, their stack and the table of the first harvests, kept for the next call
    stack = laws[("stack", (round(1 / duty),), w, e)]
    again = simulate_periodic_counts(f, ph, n_tti, w, e, np.random.default_rng(5), chain_laws=laws)
    assert len(laws) == 3 and laws[("stack", (round(1 / duty),), w, e)] is stack and again.shape == (n_dev, 3)
    slow = window_counts(simulate_energy(periodic_requests(f, ph, n_tti, 1), e, rng=g).sensed, w)
    assert fast.shape == slow.shape == (n_dev, 3)
    assert np.all(fast <= window_counts(periodic_requests(f, ph, n_tti, 1), w))
    for k in range(3):
        a, b = fast[:, k], slow[:, k]
        se = np.sqrt((a.var() + b.var()) / n_dev) + 1e-9
        assert abs(a.mean() - b.mean()) < 4.5 * se, (k, a.mean(), b.mean())
        se_var = np.sqrt(2 * (a.var() ** 2 + b.var() ** 2) / (n_dev - 1)) + 1e-9
        assert abs(a.var() - b.var()) < 4.5 * se_var, (k, a.var(), b.var())
        assert two_sample_chi2_p(a, b) > 1e-4, (k, np.bincount(a), np.bincount(b))
    for k in range(2):
        ca, cb = np.corrcoef(fast[:, k], fast[:, k + 1])[0, 1], np.corrcoef(slow[:, k], slow[:, k + 1])[0, 1]
        assert abs(ca - cb) < 4.5 * np.sqrt(2.0 / n_dev), (k, ca, cb)
