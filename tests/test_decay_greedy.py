"""This project's method: greedy and swaps against transcriptions and brute force, energy, determinism."""

import itertools
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aiotlib.config import compose, method_from, scenario_from
from aiotlib.errors import ConfigError
from aiotlib.experiments.optimize import optimize_and_evaluate, run_optimize
from aiotlib.methods import decay_greedy as dg
from aiotlib.model.energy import EnergyModel
from aiotlib.model.geometry import EvaluationGrid
from aiotlib.model.operation import operate_static_schedule


def tiny_bank(seed, n_cand=9, n_points=30, sites=None, levels=None):
    """A random instance: candidates with random sparse miss factors on a few points (drawn from
    ``levels`` when given: few distinct values, so that exact ties between gains occur)."""
    g = np.random.default_rng(seed)
    lists = [np.sort(g.choice(n_points, size=g.integers(1, 8), replace=False)) for _ in range(n_cand)]
    ptr = np.concatenate(([0], np.cumsum([a.size for a in lists]))).astype(np.int64)
    index = np.concatenate(lists).astype(np.int64)
    d = g.uniform(0.05, 0.95, size=index.size) if levels is None else g.choice(levels, size=index.size)
    log_d = np.log(d)
    site = np.arange(n_cand, dtype=np.int64) // 2 if sites is None else sites
    return ptr, index, log_d, -np.expm1(log_d), site


def objective(sel, ptr, index, log_d, n_points):
    return dg.expected_coverage(np.asarray(sel, dtype=np.int64), ptr, index, log_d, n_points)


def naive_greedy(k, ptr, index, log_d, site, n_points, one_per_site=True):
    """Plain greedy, line by line: best marginal objective, lowest index on ties, one per site."""
    chosen = []
    for _ in range(k):
        base = objective(chosen, ptr, index, log_d, n_points)
        best, best_gain = None, -1.0
        for c in range(ptr.size - 1):
            if c in chosen or (one_per_site and site[c] in {site[x] for x in chosen}):
                continue
            gain = objective([*chosen, c], ptr, index, log_d, n_points) - base
            if gain > best_gain + 1e-12:
                best, best_gain = c, gain
        if best is None:  # every site taken: fewer than k
            break
        chosen.append(best)
    return chosen


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), k=st.integers(1, 6), one_per_site=st.booleans(), ties=st.booleans())
def test_lazy_greedy_equals_plain_greedy(seed, k, one_per_site, ties):
    """``ties``: miss factors of 1/2 and 1/4 only, so that equal gains are common (then the lowest
    index wins in both); without one_per_site two candidates of a site may both be chosen."""
    ptr, index, log_d, w, site = tiny_bank(seed, levels=(0.5, 0.25) if ties else None)
    lazy = dg.lazy_greedy(k, ptr, index, log_d, w, site, 30, int(site.max()) + 1, one_per_site)
    assert list(lazy) == naive_greedy(k, ptr, index, log_d, site, 30, one_per_site)


@pytest.mark.parametrize("seed", range(6))
def test_greedy_and_swaps_against_brute_force(seed):
    """Swaps never lower the greedy's objective; greedy is within 1/2 of the optimum (partition matroid)."""
    ptr, index, log_d, w, site = tiny_bank(seed, n_cand=10)
    n_sites = int(site.max()) + 1
    greedy = dg.lazy_greedy(3, ptr, index, log_d, w, site, 30, n_sites, True)
    x = np.arange(10, dtype=float)
    swapped, _ = dg.swap_rounds(greedy.copy(), 3, ptr, index, log_d, w, site, 30, n_sites, True, x, 0 * x, np.inf)
    feasible = [s for s in itertools.combinations(range(10), 3) if len({site[c] for c in s}) == 3]
    best = max(objective(s, ptr, index, log_d, 30) for s in feasible)
    f_greedy = objective(greedy, ptr, index, log_d, 30)
    f_swap = objective(swapped, ptr, index, log_d, 30)
    assert f_swap >= f_greedy - 1e-12
    assert f_greedy >= 0.5 * best - 1e-12 and f_swap <= best + 1e-12
    assert len({site[c] for c in swapped}) == 3  # still one device per site


@pytest.mark.parametrize("seed", range(4))
def test_swaps_within_a_radius_end_at_a_local_optimum(seed):
    """With a finite swap radius (the default is 3 m), from a random selection: each round moves a
    device at most the radius and never lowers the objective; the rounds stop where no single move
    to a free candidate within the radius raises it (checked by brute force)."""
    ptr, index, log_d, w, site = tiny_bank(seed, n_cand=12, sites=np.arange(12, dtype=np.int64))
    x = np.arange(12, dtype=float)  # candidates on a line, 1 m apart: radius 2.5 reaches 2 on each side
    chosen = np.random.default_rng(seed).choice(12, size=4, replace=False).astype(np.int64)
    f_now, total = objective(chosen, ptr, index, log_d, 30), 0
    for _ in range(50):
        before = chosen.copy()
        chosen, moves = dg.swap_rounds(chosen, 1, ptr, index, log_d, w, site, 30, 12, True, x, 0 * x, 2.5)
        assert np.all(np.abs(x[chosen] - x[before]) <= 2.5)
        f_next = objective(chosen, ptr, index, log_d, 30)
        assert f_next >= f_now - 1e-12
        f_now, total = f_next, total + moves
        if moves == 0:
            break
    assert moves == 0 and total > 0  # these random starts are not local optima
    for j, old in enumerate(chosen):
        for c in range(12):
            if c in chosen or abs(x[c] - x[old]) > 2.5:
                continue
            trial = chosen.copy()
            trial[j] = c
            assert objective(trial, ptr, index, log_d, 30) <= f_now + 1e-12, (j, old, c)
    # radius 0: a device can only stay (no other candidate shares its position)
    start = np.random.default_rng(seed).choice(12, size=4, replace=False).astype(np.int64)
    stay, moves0 = dg.swap_rounds(start.copy(), 5, ptr, index, log_d, w, site, 30, 12, True, x, 0 * x, 0.0)
    assert moves0 == 0 and list(stay) == list(start)


@pytest.mark.parametrize("fov", [60.0, 360.0])
def test_layout_objective_is_the_expected_window_coverage(fov):
    """F(S) / P of a layout against the coverage kernel: at an integer m it is the effective coverage
    of m activations per window; at m = 2.25 it is the expectation over each device's count in {2, 3}
    (3 / 4 and 1 / 4, independent), enumerated as the 2^3 windows of one evaluate_counts call."""
    from aiotlib.model.coverage import Layout, evaluate_counts

    cfg = compose("optimize", ["method=decay_greedy", "scenario.n_devices=3", f"scenario.fov_deg={fov}",
                               "scenario.region_m=6"])
    scenario = scenario_from(cfg.scenario)
    grid = EvaluationGrid(6.0, 0.25)
    x, y, o = np.array([1.0, 2.7, 4.1]), np.array([1.3, 3.0, 2.2]), np.array([10.0, 200.0, 95.0])
    layout = Layout(x, y, o, scenario.sensor)
    for m in (1, 4):
        kernel = evaluate_counts(layout, np.full((3, 1), m), grid).mean_effective_coverage
        assert dg.layout_objective(x, y, o, scenario, grid, float(m)) == pytest.approx(kernel, rel=1e-12)
    combos = np.array(list(itertools.product((2, 3), repeat=3))).T  # (3 devices, 8 windows)
    weights = np.prod(np.where(combos == 2, 0.75, 0.25), axis=0)
    per_window = evaluate_counts(layout, combos, grid).window_effective_coverage
    assert dg.layout_objective(x, y, o, scenario, grid, 2.25) == pytest.approx(float(weights @ per_window), rel=1e-12)


def test_window_miss_log_is_the_two_point_expectation():
    lp = np.log(np.array([0.5, 0.9]))
    np.testing.assert_allclose(dg.window_miss_log(lp, 2.25), np.log(0.75 * np.exp(2 * lp) + 0.25 * np.exp(3 * lp)))
    np.testing.assert_allclose(dg.window_miss_log(lp, 0.0), 0.0, atol=1e-15)


def scenario_and_method(*extra):
    cfg = compose("optimize", ["method=decay_greedy", "scenario.n_devices=12", "scenario.fov_deg=90",
                               "scenario.region_m=8", "scenario.f_max=0.01", *extra])
    scenario = scenario_from(cfg.scenario)
    return scenario, method_from(cfg.method, scenario.region_m)


def test_method_is_deterministic_energy_neutral_and_not_below_its_greedy():
    scenario, method = scenario_and_method()
    a = dg.optimize_decay_greedy(scenario, method, np.random.default_rng(0))
    b = dg.optimize_decay_greedy(scenario, method, np.random.default_rng(99))
    for key in ("x_m", "y_m", "orientation_deg", "duty_cycle"):  # no randomness: any seed, the same deployment
        np.testing.assert_array_equal(getattr(a.deployment, key), getattr(b.deployment, key))
    assert a.deployment.schedule_policy == b.deployment.schedule_policy
    assert a.final_objective >= a.greedy_objective - 1e-12
    dep = a.deployment
    assert dep.n_devices == 12 and np.all(dep.duty_cycle <= scenario.f_max)
    assert dep.schedule_policy == "deferred"
    assert len({(x, y) for x, y in zip(dep.x_m, dep.y_m)}) == 12  # one device per site
    assert np.all((dep.x_m >= 0) & (dep.x_m <= 8) & (dep.y_m >= 0) & (dep.y_m <= 8))
    greedy_only = dg.optimize_decay_greedy(scenario, method_from({**vars(method), "local_search_rounds": 0}, 8.0), None)
    assert a.final_objective >= greedy_only.final_objective - 1e-12


def test_energy_greedy_schedule_senses_only_with_energy_and_at_most_f_max():
    """energy_greedy asks every TTI, so from an empty battery it spends each E_act as soon as it is
    harvested: sensed E_act + what is left = harvested energy, exactly (the battery, 10 E_act, never
    fills), whatever the draws. The harvests are replayed from the same generator state."""
    from aiotlib.model.energy import draw_harvests, periodic_requests
    from aiotlib.model.operation import draw_phases

    n_dev, n_tti = 200, 20_000
    e = EnergyModel(0.1, 0.01, 10)
    q_act, q_h = e.quanta
    for seed in (3, 7):  # 7: the realised harvest rate is above f_max
        trace = operate_static_schedule(np.full(n_dev, 0.01), e, n_tti, np.random.default_rng(seed), policy="energy_greedy")
        replay = np.random.default_rng(seed)
        phases = draw_phases(n_dev, "random", replay)  # every policy draws the phases first
        harvests = draw_harvests(e, n_tti, n_dev, replay)
        assert np.all(trace.min_battery_quanta >= 0)
        left_quanta = np.rint(trace.final_battery_e_act * q_act).astype(np.int64)
        np.testing.assert_array_equal(trace.sensed.sum(axis=0) * q_act + left_quanta, harvests.sum(axis=0) * q_h)
        assert np.all(left_quanta <= q_act)  # at most one activation left: the last TTI's harvest comes at its end
        # the realised rate is f_max up to the harvests' noise (s.e. 1.5e-5) and the leftover (<= 5e-5)
        se = np.sqrt(n_tti * n_dev * 0.1 * 0.9) * (q_h / q_act) / (n_tti * n_dev)
        assert abs(trace.sensed.mean() - 0.01) < 4 * se + 1.0 / n_tti
        # the static pattern loses the requests refused for lack of energy; deferred serves them later,
        # never more often than the pattern asks (each served request is one of the device's requests)
        static = operate_static_schedule(np.full(n_dev, 0.01), e, n_tti, np.random.default_rng(seed))
        deferred = operate_static_schedule(np.full(n_dev, 0.01), e, n_tti, np.random.default_rng(seed), policy="deferred")
        requests = periodic_requests(np.full(n_dev, 0.01), phases, n_tti)
        assert not np.any(static.sensed & ~requests)
        assert static.sensed.mean() < deferred.sensed.mean() < trace.sensed.mean()
        assert np.all(deferred.sensed.sum(axis=0) <= requests.sum(axis=0))
        assert np.all(deferred.sensed.sum(axis=0) * q_act <= harvests.sum(axis=0) * q_h)


def test_beats_the_grid_on_a_small_scenario():
    scenario, method = scenario_and_method()
    grid_cfg = compose("optimize", ["method=grid", "scenario.n_devices=12", "scenario.fov_deg=90",
                                    "scenario.region_m=8", "scenario.f_max=0.01"])
    grid = method_from(grid_cfg.method, 8.0)
    ours = np.mean([optimize_and_evaluate(scenario, method, 0.25, 0, "t", r).coverage.mean_effective_coverage
                    for r in range(3)])
    base = np.mean([optimize_and_evaluate(scenario, grid, 0.25, 0, "t", r).coverage.mean_effective_coverage
                    for r in range(3)])
    assert ours > base


def test_cli_writes_a_deferred_schedule_deployment(tmp_path, cli_in_process):
    """The written file is the optimised deployment, and ``evaluate`` on it gives the reported coverage."""
    out = tmp_path / "ours.json"
    outcome, _ = run_optimize(["method=decay_greedy", "scenario.n_devices=10", "scenario.region_m=8", f"output={out}",
                               "profile.resolution_m=0.5"])
    data = json.loads(out.read_text())
    assert data["schedule"]["policy"] == "deferred" and data["method"] == "decay_greedy"
    assert len(data["devices"]) == 10 and all(0 < d["duty_cycle"] <= 0.1 for d in data["devices"])
    rep = data["reported"]["mean_effective_coverage"]
    assert rep == outcome.coverage.mean_effective_coverage and 0 < rep < 1
    res = cli_in_process("evaluate", str(out))
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["mean_effective_coverage"] == rep


def test_bad_config_names_the_parameter():
    with pytest.raises(ConfigError, match="method.schedule"):
        scenario_and_method("method.schedule=always")
    with pytest.raises(ConfigError, match="method.one_per_site"):
        s, m = scenario_and_method("method.candidate_spacing_m=4", "scenario.n_devices=12")
        dg.optimize_decay_greedy(s, m, None)


@pytest.mark.parametrize("fov,n,f_max", [(60.0, 9, 0.01), (180.0, 6, 0.1), (360.0, 4, 0.1), (360.0, 7, 0.001)])
def test_grid_start_is_never_below_the_grid_layout(fov, n, f_max):
    """Ranked on the coarse grid, the result's objective is >= the grid layout's and the greedy's."""
    scenario, method = scenario_and_method(f"scenario.fov_deg={fov}", f"scenario.n_devices={n}",
                                           f"scenario.f_max={f_max}", "method.selection_resolution_m=null")
    result = dg.optimize_decay_greedy(scenario, method, None)
    gx, gy, go = dg.grid_start_candidates(scenario)
    grid = EvaluationGrid(scenario.region_m, method.optimisation_resolution_m)
    grid_obj = dg.layout_objective(gx, gy, go, scenario, grid, dg.expected_activations(scenario))
    if not np.isnan(result.grid_objective):
        np.testing.assert_allclose(result.grid_objective, grid_obj, rtol=0, atol=1e-12)
    assert result.final_objective >= grid_obj - 1e-12
    assert result.final_objective >= result.greedy_objective - 1e-12


def test_saturated_disks_tie_the_grid_on_the_fine_grid():
    """FoV 360, f_max 0.1, N = 4 on 20 x 20 m: four disjoint full disks; on the 0.25 m grid every such
    layout ties, and the fine ranking must not pick one that covers fewer 5 cm points than the grid."""
    cfg = compose("optimize", ["method=decay_greedy", "scenario.n_devices=4", "scenario.fov_deg=360",
                               "scenario.f_max=0.1"])
    scenario, method = scenario_from(cfg.scenario), method_from(cfg.method, 20.0)
    d = dg.optimize_decay_greedy(scenario, method, None).deployment
    fine = EvaluationGrid(scenario.region_m, method.selection_resolution_m)
    m = dg.expected_activations(scenario)
    ours = dg.layout_objective(d.x_m, d.y_m, d.orientation_deg, scenario, fine, m)
    assert ours >= dg.layout_objective(*dg.grid_start_candidates(scenario), scenario, fine, m) - 1e-12


def test_finalists_dedupe_apply_the_margin_and_stop_at_full_coverage():
    x, y, o = np.array([0.0, 1.0, 2.0, 3.0]), np.zeros(4), np.zeros(4)
    a, b, c = np.array([0, 1]), np.array([1, 0]), np.array([2, 3])  # a and b are the same layout
    opts = [("greedy", a, 0, 0.90), ("grid", b, 0, 0.90), ("grid_unchanged", c, 0, 0.897)]
    assert [n for n, *_ in dg._finalists(opts, x, y, o, 0.005)] == ["greedy", "grid_unchanged"]
    assert [n for n, *_ in dg._finalists(opts, x, y, o, 0.001)] == ["greedy"]
    full = [("greedy", a, 0, 1.0), ("grid_unchanged", c, 0, 1.0)]
    assert [n for n, *_ in dg._finalists(full, x, y, o, 0.005)] == ["greedy"]


# Properties a manual mutation audit (2026-12-24) found unasserted: each test below fails on a
# plausible bug (a changed comparison, constant or formula) that the rest of the suite let through.


def test_swaps_keep_a_device_whose_alternative_only_ties():
    """Two candidates with the same footprint at two sites: swapping is no improvement, so no move."""
    ptr = np.array([0, 2, 4], dtype=np.int64)
    index = np.array([0, 1, 0, 1], dtype=np.int64)
    log_d = np.full(4, math.log(0.5))
    gain_weight = -np.expm1(log_d)
    site = np.array([0, 1], dtype=np.int64)
    chosen, moves = dg.swap_rounds(np.array([0], dtype=np.int64), 3, ptr, index, log_d, gain_weight, site, 2, 2, True,
                                   np.zeros(2), np.zeros(2), math.inf)
    assert chosen.tolist() == [0] and moves == 0


def test_finalists_with_zero_margin_keep_the_best():
    x, y, o = np.array([0.0, 1.0, 2.0, 3.0]), np.zeros(4), np.zeros(4)
    opts = [("greedy", np.array([0, 1]), 0, 0.90), ("grid_unchanged", np.array([2, 3]), 0, 0.80)]
    assert [n for n, *_ in dg._finalists(opts, x, y, o, 0.0)] == ["greedy"]
    assert [n for n, *_ in dg._finalists(opts, x, y, o, 0.1)] == ["greedy", "grid_unchanged"]


def test_expected_activations_is_f_max_times_w():
    cfg = compose("optimize", ["method=decay_greedy", "scenario.f_max=0.1", "scenario.t_ev_s=0.1",
                               "scenario.tti_s=0.001"])
    scenario = scenario_from(cfg.scenario)
    assert scenario.window_tti == 100 and dg.expected_activations(scenario) == pytest.approx(10.0)


def test_fewer_candidate_configurations_than_devices_is_refused_naming_the_spacing():
    """Review finding: with ``one_per_site=false`` and 4 candidates for N = 5 the greedy returned 4
    picks and the Deployment refused a duty-cycle vector of 5, naming no setting."""
    cfg = compose("optimize", ["scenario.region_m=2", "scenario.n_devices=5", "scenario.fov_deg=360",
                               "method=decay_greedy", "method.candidate_spacing_m=1.0",
                               "method.optimisation_resolution_m=0.5", "method.grid_start=false",
                               "method.selection_resolution_m=null", "method.one_per_site=false"])
    scenario = scenario_from(cfg.scenario)
    with pytest.raises(ConfigError, match=r"method.candidate_spacing_m=1.0 gives 4 candidate configurations for N=5"):
        dg.optimize_decay_greedy(scenario, method_from(cfg.method, 2.0), None)
