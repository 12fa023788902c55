"""The LP method (Sec. IV-C): matrix, relaxation, MILP, Algorithm 1 and the knapsack, checked
against brute force, a plain transcription of Algorithm 1, and linprog."""

import itertools
import json

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given
from hypothesis import strategies as st
from scipy.optimize import linprog

from aiotlib.config import compose, method_from, scenario_from
from aiotlib.errors import ConfigError, SolverError
from aiotlib.experiments.optimize import run_optimize
from aiotlib.methods.lp import (
    MaxCoverageModel,
    _lp_matrices,
    _verify,
    build_model,
    coverage_matrix,
    greedy_select,
    knapsack_duty_cycles,
    make_candidates,
    optimize_lp,
    solve_milp,
    solve_relaxation,
    tie_keys,
)
from aiotlib.model.geometry import EvaluationGrid, Sensor, in_sector


def random_model(seed, p=14, m=9, budget=3.0, density=0.3, costs=False, groups=False):
    g = np.random.default_rng(seed)
    a = (g.random((p, m)) < density).astype(np.uint8)
    cost = g.integers(1, 3, m).astype(float) if costs else np.ones(m)
    grp = g.integers(0, max(1, m // 2), m) if groups else None
    return MaxCoverageModel(sp.csc_array(a), cost, budget, grp, name=f"random[{seed}]")


def brute_force_optimum(model):
    best = 0.0
    m = model.n_candidates
    for k in range(m + 1):
        for subset in itertools.combinations(range(m), k):
            s = np.array(subset, dtype=int)
            if model.cost[s].sum() > model.budget + 1e-12:
                continue
            if model.groups is not None and len(set(model.groups[s])) < len(s):
                continue
            best = max(best, model.coverage_of(s))
    return best


def reference_algorithm_1(a_dense, cost, budget, rank, groups=None):
    """Algorithm 1 as printed: every round, evaluate every unselected candidate that fits (and, with
    ``groups``, whose group, e.g. its position under ``one_per_position``, holds no selected one)."""
    p, m = a_dense.shape
    covered = np.zeros(p, dtype=bool)
    selected, used = [], 0.0
    while True:
        taken = set() if groups is None else {groups[j] for j in selected}
        fits = [j for j in range(m) if j not in selected and used + cost[j] <= budget + 1e-12
                and (groups is None or groups[j] not in taken)]
        if not fits:
            return selected
        gains = {j: np.sum(a_dense[:, j].astype(bool) & ~covered) / cost[j] for j in fits}
        best = max(gains.values())
        j = min((j for j in fits if gains[j] == best), key=lambda j: rank[j])
        selected.append(j)
        covered |= a_dense[:, j].astype(bool)
        used += cost[j]


@pytest.mark.parametrize("seed", range(8))
def test_milp_matches_brute_force_and_bounds_hold(seed):
    model = random_model(seed, groups=seed % 2 == 1)
    exact = brute_force_optimum(model)
    milp = solve_milp(model, time_limit_s=30)
    relax = solve_relaxation(model)
    rank = np.arange(model.n_candidates)
    greedy = model.coverage_of(greedy_select(model, rank))
    assert milp.optimal and milp.objective == pytest.approx(exact, abs=1e-12)
    assert relax.objective >= milp.objective - 1e-9  # relaxation bounds the integer optimum
    assert greedy <= milp.objective + 1e-12
    # the greedy's guarantee for a monotone submodular coverage: 1 - 1/e under a cardinality budget,
    # 1/2 where the groups add one-per-group (together with the budget, a laminar matroid)
    factor = 1 - 1 / np.e if model.groups is None else 0.5
    assert greedy >= factor * milp.objective - 1e-12


@given(st.integers(0, 10**6), st.booleans(), st.integers(1, 5), st.booleans())
def test_lazy_greedy_equals_algorithm_1(seed, costs, budget, groups):
    model = random_model(seed, p=20, m=10, budget=float(budget), costs=costs, groups=groups)
    rank = np.random.default_rng(seed).permutation(model.n_candidates)
    lazy = greedy_select(model, rank, lazy=True).tolist()
    plain = greedy_select(model, rank, lazy=False).tolist()
    ref = reference_algorithm_1(model.a.toarray(), model.cost, model.budget, rank, model.groups)
    assert lazy == plain == ref


def test_greedy_respects_groups_and_budget():
    model = random_model(3, p=30, m=12, budget=6.0, groups=True)
    sel = greedy_select(model, np.arange(12))
    assert len(set(model.groups[sel])) == len(sel) and model.cost[sel].sum() <= 6.0


@given(st.integers(0, 10**6))
def test_knapsack_matches_linprog(seed):
    g = np.random.default_rng(seed)
    n = int(g.integers(1, 12))
    alpha = g.integers(0, 50, n).astype(float)
    f_max = float(g.choice([0.001, 0.01, 0.1]))
    k_avg = float(g.random() * n * f_max * 1.2)
    f = knapsack_duty_cycles(alpha, f_max, k_avg)
    assert np.all(f >= 0) and np.all(f <= f_max + 1e-15) and f.sum() <= k_avg + 1e-12
    res = linprog(-alpha, A_ub=np.ones((1, n)), b_ub=[k_avg], bounds=(0, f_max), method="highs")
    assert alpha @ f == pytest.approx(-res.fun, rel=1e-9, abs=1e-12)


def test_coverage_matrix_matches_in_sector():
    sensor = Sensor(60.0, 1.5, 1.0)
    grid = EvaluationGrid(4.0, 0.25)
    cands = make_candidates(4.0, 2.0, 60.0, None)
    assert cands.size == 4 * 12
    a = coverage_matrix(cands, sensor, grid).toarray()
    axis = grid.axis_m()
    px, py = np.meshgrid(axis, axis)
    for m in range(cands.size):
        expect = in_sector(px - cands.x_m[m], py - cands.y_m[m], cands.orientation_deg[m], sensor).ravel()
        np.testing.assert_array_equal(a[:, m].astype(bool), expect)
    assert make_candidates(4.0, 1.0, 360.0, None).size == 16  # one orientation at 360 deg


@pytest.mark.parametrize("fov, spacing, h", [(60.0, 1.0, 0.25), (90.0, 0.8, 0.2), (180.0, 2.0, 0.4), (360.0, 1.0, 0.5)])
def test_batched_coverage_matrix_is_each_candidates_own_box(fov, spacing, h, monkeypatch):
    """The batched matrix (boxes padded to a batch's largest, several batches per orientation, the
    candidates in any order) equals a sector test of every point for every candidate, as canonical CSC."""
    import aiotlib.methods.lp as lp_module

    sensor = Sensor(fov, 1.5, 1.0)
    grid = EvaluationGrid(8.0, h)
    cands = make_candidates(8.0, spacing, fov, None)
    cands = cands.permuted(np.random.default_rng(0).permutation(cands.size))  # orientations interleaved
    monkeypatch.setattr(lp_module, "COVERAGE_BATCH_POINTS", 500)  # a few candidates per batch
    a = coverage_matrix(cands, sensor, grid)
    assert a.has_canonical_format and a.dtype == np.uint8 and a.shape == (grid.n_points, cands.size)
    px, py = np.meshgrid(grid.axis_m(), grid.axis_m())
    expect = np.stack([in_sector(px - cands.x_m[m], py - cands.y_m[m], cands.orientation_deg[m], sensor).ravel()
                       for m in range(cands.size)], axis=1)
    np.testing.assert_array_equal(a.toarray().astype(bool), expect)
    monkeypatch.setattr(lp_module, "COVERAGE_BATCH_POINTS", 2**20)  # one batch per orientation: the same arrays
    b = coverage_matrix(cands, sensor, grid)
    for key in ("indptr", "indices", "data"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key))


def test_selection_does_not_depend_on_candidate_order():
    sensor = Sensor(90.0, 1.5, 1.0)
    grid = EvaluationGrid(6.0, 0.5)
    cands = make_candidates(6.0, 1.0, 90.0, None)
    a = coverage_matrix(cands, sensor, grid)
    model = MaxCoverageModel(a, np.ones(cands.size), 7.0)
    relax = solve_relaxation(model)
    sel = greedy_select(model, tie_keys(cands, relax.x))
    chosen = {(cands.x_m[m], cands.y_m[m], cands.orientation_deg[m]) for m in sel}
    order = np.random.default_rng(1).permutation(cands.size)
    pc = cands.permuted(order)
    pmodel = MaxCoverageModel(a[:, order], np.ones(cands.size), 7.0)
    prelax = solve_relaxation(pmodel)
    assert prelax.objective == pytest.approx(relax.objective, abs=1e-7)
    psel = greedy_select(pmodel, tie_keys(pc, relax.x[order]))  # same scores, permuted
    assert {(pc.x_m[m], pc.y_m[m], pc.orientation_deg[m]) for m in psel} == chosen


def test_coordinate_tie_break_ranks_by_score_then_x_y_orientation():
    """Hand-made ties: the ranks are those of sorting by (-x*, x, y, orientation)."""
    cands = make_candidates(2.0, 1.0, 180.0, None)  # 4 sites x 4 orientations
    scores = np.zeros(cands.size)
    scores[[5, 9]] = 0.5  # two equal scores ahead of the zeros
    scores[3] = 0.5 + 4e-10  # solver noise below 1e-9: ties with 5 and 9
    rank = tie_keys(cands, scores)
    expect = sorted(range(cands.size), key=lambda m: (-round(scores[m], 9), cands.x_m[m], cands.y_m[m],
                                                      cands.orientation_deg[m]))
    assert [int(m) for m in np.argsort(rank)] == expect
    assert set(np.argsort(rank)[:3]) == {3, 5, 9}


def test_random_tie_break_is_seeded_only_breaks_ties_and_ignores_candidate_order():
    cands = make_candidates(4.0, 1.0, 90.0, None)
    scores = np.random.default_rng(0).choice([0.0, 0.25, 1.0], cands.size)
    rank = tie_keys(cands, scores, np.random.default_rng(7))
    assert sorted(rank) == list(range(cands.size))
    # x* still comes first: every higher score ranks before every lower one
    for hi, lo in ((1.0, 0.25), (0.25, 0.0)):
        assert rank[scores == hi].max() < rank[scores == lo].min()
    np.testing.assert_array_equal(tie_keys(cands, scores, np.random.default_rng(7)), rank)  # same seed
    assert not np.array_equal(tie_keys(cands, scores, np.random.default_rng(8)), rank)  # another seed
    coordinate = tie_keys(cands, scores)
    assert not np.array_equal(coordinate, rank)
    order = np.random.default_rng(1).permutation(cands.size)  # the same configurations in another order
    np.testing.assert_array_equal(tie_keys(cands.permuted(order), scores[order], np.random.default_rng(7)), rank[order])


def test_lp_tie_break_option_reaches_algorithm_1():
    """``method.tie_break=random`` draws from the method's generator; ``coordinates`` ignores it."""
    from aiotlib.methods import DETERMINISTIC

    base = ["scenario.region_m=6", "scenario.n_devices=12", "scenario.fov_deg=90"]
    layouts = {}
    for tie, seed in (("coordinates", 0), ("coordinates", 1), ("random", 0), ("random", 0), ("random", 1)):
        scenario, method = lp_configs(*base, f"method.tie_break={tie}")
        assert DETERMINISTIC["lp"](method) == (tie == "coordinates")
        dep = optimize_lp(scenario, method, np.random.default_rng(seed)).deployment
        layouts.setdefault(tie, []).append(np.stack([dep.x_m, dep.y_m, dep.orientation_deg]))
    coord, rand = layouts["coordinates"], layouts["random"]
    np.testing.assert_array_equal(coord[0], coord[1])
    np.testing.assert_array_equal(rand[0], rand[1])
    assert not np.array_equal(rand[0], rand[2]) and not np.array_equal(rand[0], coord[0])


def test_verification_catches_a_wrong_solution():
    model = random_model(0)
    obj, a_ub, b_ub = _lp_matrices(model)
    z = np.ones(model.n_candidates + model.n_points)  # every x = 1 breaks the budget
    with pytest.raises(SolverError, match="random\\[0\\]"):
        _verify(model, z, float(obj @ z), "test")
    relax = solve_relaxation(model)
    z = np.concatenate([relax.x, relax.u])
    with pytest.raises(SolverError, match="objective"):
        _verify(model, z, float(obj @ z) - 0.5, "test")


def test_every_solver_answer_is_checked_before_it_is_used(monkeypatch):
    """HiGHS's answers are never taken on trust: a relaxation that failed, or whose x is not finite,
    and a MILP with no solution, a fractional x, a coverage above its selection's, or a selection over
    the budget each raise SolverError naming the instance; a solution outside [0, 1] too."""
    from types import SimpleNamespace

    from aiotlib.methods import lp as lp_module

    model = random_model(0)
    m, p = model.n_candidates, model.n_points
    monkeypatch.setattr(lp_module, "linprog", lambda *a, **k: SimpleNamespace(status=2, message="infeasible"))
    with pytest.raises(SolverError, match=r"LP relaxation of random\[0\] failed: infeasible"):
        solve_relaxation(model)
    nan_x = np.full(m + p, np.nan)
    monkeypatch.setattr(lp_module, "linprog", lambda *a, **k: SimpleNamespace(status=0, x=nan_x, fun=0.0, message=""))
    with pytest.raises(SolverError, match=r"LP relaxation of random\[0\]: non-finite solution"):
        solve_relaxation(model)
    obj, _, _ = _lp_matrices(model)
    z = np.zeros(m + p)
    z[0] = -0.5
    with pytest.raises(SolverError, match=r"random\[0\]: solution outside \[0, 1\]"):
        _verify(model, z, float(obj @ z), "test")

    def fake_milp(x, fun=None):
        return lambda *a, **k: SimpleNamespace(x=x, fun=fun, message="no solution", status=0,
                                               mip_dual_bound=None, mip_gap=None)

    two = np.zeros(m + p)
    two[:2] = 1.0  # a feasible selection of 2 of the budget's 3 configurations
    covered = model.coverage_of(np.array([0, 1]))
    cases = [(fake_milp(None), "found no feasible solution: no solution"),
             (fake_milp(np.where(np.arange(m + p) == 0, 0.5, 0.0), 0.0), "x is not integral"),
             (fake_milp(two, -(covered + 0.1)), "reported coverage .* exceeds the selection's"),
             (fake_milp(np.concatenate([np.ones(m), np.zeros(p)]), -model.coverage_of(np.arange(m))),
              "selection exceeds the budget")]
    for fake, message in cases:
        monkeypatch.setattr(lp_module, "milp", fake)
        with pytest.raises(SolverError, match=rf"MILP of random\[0\]:? .*{message}"):
            solve_milp(model)
    monkeypatch.setattr(lp_module, "milp", fake_milp(two, -covered))
    assert solve_milp(model).selected.tolist() == [0, 1]  # the same checks pass a consistent answer


def lp_configs(*overrides):
    cfg = compose("optimize", ["method=lp", "scenario.n_devices=12", "scenario.fov_deg=60",
                               "method.candidate_spacing_m=2.0", "method.optimisation_resolution_m=0.5", *overrides])
    return scenario_from(cfg.scenario), method_from(cfg.method, 20.0)


def test_optimize_lp_seeded_and_energy_neutral():
    from aiotlib.errors import ConfigError

    scenario, method = lp_configs("method.k_avg_fraction=0.5")
    assert method.tie_break == "random"  # the default draws the second tie-break key
    a = optimize_lp(scenario, method, np.random.default_rng(3))
    b = optimize_lp(scenario, method, np.random.default_rng(3))
    with pytest.raises(ConfigError, match="method.tie_break=random"):
        optimize_lp(scenario, method, None)
    for key in ("x_m", "y_m", "orientation_deg", "duty_cycle"):
        np.testing.assert_array_equal(getattr(a.deployment, key), getattr(b.deployment, key))
    d = a.deployment
    assert d.n_devices == 12 and np.all(d.duty_cycle <= scenario.f_max)
    assert d.duty_cycle.sum() == pytest.approx(0.5 * 12 * scenario.f_max)  # K_avg binds at 0.5
    assert a.relaxation_objective >= a.greedy_objective
    assert set(a.runtime_breakdown_s) == {"matrix_s", "lp_s", "greedy_s", "duty_cycles_s"}


def test_exact_milp_option_reports_gap_and_is_not_worse_than_greedy():
    scenario, method = lp_configs("method.exact_milp=true", "method.milp_time_limit_s=20",
                                  "scenario.n_devices=4", "method.candidate_spacing_m=4.0")
    greedy = optimize_lp(*lp_configs("scenario.n_devices=4", "method.candidate_spacing_m=4.0"), np.random.default_rng(0))
    exact = optimize_lp(scenario, method, np.random.default_rng(0))
    assert exact.milp is not None and exact.milp.gap >= 0
    assert exact.greedy_objective >= greedy.greedy_objective - 1e-12
    assert exact.milp.dual_bound >= exact.milp.objective - 1e-9
    # the exact MILP breaks no ties: it needs no generator, and gives the same selection without one
    alone = optimize_lp(scenario, method, None)
    np.testing.assert_array_equal(alone.deployment.x_m, exact.deployment.x_m)


def test_cli_optimize_lp(tmp_path):
    out = tmp_path / "lp.json"
    run_optimize(["method=lp", "scenario.n_devices=20", "method.candidate_spacing_m=2.0",
                  "profile.resolution_m=0.25", f"output={out}"])
    data = json.loads(out.read_text())
    assert data["method"] == "lp" and len(data["devices"]) == 20
    assert set(data["reported"]["runtime_breakdown_s"]) >= {"matrix_s", "lp_s", "greedy_s", "duty_cycles_s"}
    assert all(d["duty_cycle"] <= 0.1 + 1e-15 for d in data["devices"])


def test_lp_config_errors():
    from aiotlib.errors import ConfigError

    with pytest.raises(ConfigError, match="method.optimisation_resolution_m"):
        lp_configs("method.optimisation_resolution_m=0.3")
    with pytest.raises(ConfigError, match="method.lp_solver"):
        lp_configs("method.lp_solver=cplex")
    with pytest.raises(ConfigError, match="method.orientation_step_deg"):
        lp_configs("method.orientation_step_deg=0")
    with pytest.raises(ConfigError, match="method.lp_crossover"):
        lp_configs("method.lp_solver=highs-ds", "method.lp_crossover=false")
    with pytest.raises(ConfigError, match=r"method.tie_break='first' must be one of \['coordinates', 'random'\]"):
        lp_configs("method.tie_break=first")


@pytest.mark.parametrize("seed", range(4))
def test_relaxation_without_crossover_has_the_same_optimum(seed):
    """The interior-point optimum (no crossover) is feasible and as good as the vertex, and bounds
    the exact MILP; it is also the same bit for bit on a second solve."""
    model = random_model(seed, p=30, m=10, budget=4.0, groups=True)
    vertex = solve_relaxation(model)
    interior = solve_relaxation(model, crossover=False)
    again = solve_relaxation(model, crossover=False)
    assert interior.objective == pytest.approx(vertex.objective, abs=1e-6)
    assert interior.objective >= brute_force_optimum(model) - 1e-6
    np.testing.assert_array_equal(interior.x, again.x)
    with pytest.raises(SolverError, match="crossover"):
        solve_relaxation(model, method="highs-ds", crossover=False)


def test_cost_per_device_scales_the_budget():
    from aiotlib.methods.lp import build_model

    scenario, method = lp_configs("method.cost_per_device=2.5")
    _, model = build_model(scenario, method)
    assert np.all(model.cost == 2.5) and model.budget == pytest.approx(2.5 * scenario.devices)
    res = optimize_lp(scenario, method, np.random.default_rng(0))
    assert res.deployment.n_devices == scenario.devices


def test_too_few_candidates_for_n_devices_is_refused_before_the_lp(tmp_path):
    """Each configuration is selected at most once: a lattice with fewer configurations than devices
    would place fewer than N devices, so the LP method (and LP+RL's start) refuses it, naming the setting."""
    from aiotlib.errors import ConfigError

    overrides = ["method=lp", "scenario.fov_deg=360", "scenario.n_devices=200", "method.candidate_spacing_m=2.0"]
    cfg = compose("optimize", overrides)
    scenario, method = scenario_from(cfg.scenario), method_from(cfg.method, 20.0)
    with pytest.raises(ConfigError, match=r"candidate_spacing_m=2.0 gives 100 positions x 1 orientations = 100 "
                                          r"candidate configurations for N=200 devices.*finer lattice$"):
        build_model(scenario, method)
    fov60 = compose("optimize", ["method=lp", "scenario.fov_deg=60", "scenario.n_devices=700",
                                 "method.candidate_spacing_m=2.0", "method.orientation_step_deg=60"])
    with pytest.raises(ConfigError, match=r"= 600 candidate.*or a smaller method.orientation_step_deg"):
        build_model(scenario_from(fov60.scenario), method_from(fov60.method, 20.0))
    grouped = compose("optimize", ["method=lp", "scenario.fov_deg=60", "scenario.n_devices=200",
                                   "method.candidate_spacing_m=2.0", "method.one_per_position=true"])
    with pytest.raises(ConfigError, match=r"one_per_position: .* gives 100 positions for N=200 devices"):
        build_model(scenario_from(grouped.scenario), method_from(grouped.method, 20.0))
    enough = compose("optimize", [*overrides[:2], "scenario.n_devices=100", overrides[3]])
    cands, model = build_model(scenario_from(enough.scenario), method_from(enough.method, 20.0))
    assert cands.size == 100 and model.budget == 100


def candidate_configs(*overrides):
    cfg = compose("optimize", ["method=lp", *overrides])
    scenario = scenario_from(cfg.scenario)
    return scenario, method_from(cfg.method, scenario.region_m)


@pytest.mark.parametrize("overrides, expected", [
    # the paper's 20 m region: the coarse set (10 x 10 sites x 6) where it has >= 1 configuration per m^2
    (["scenario.fov_deg=60"], (2.0, 60.0)),
    (["scenario.fov_deg=180"], (1.0, 90.0)),  # 100 x 2 = 200 < 400: the fine set, FoV / 2
    (["scenario.fov_deg=360"], (1.0, 360.0)),  # 100 x 1 < 400
    (["scenario.fov_deg=90"], (2.0, 90.0)),  # 100 x 4 = 400: exactly one per m^2
    (["scenario.fov_deg=60", "scenario.region_m=15", "scenario.n_devices=20"], (1.0, 30.0)),  # 2 m does not divide 15 m
    (["scenario.fov_deg=60", "scenario.region_m=50", "scenario.n_devices=20"], (2.0, 60.0)),  # 625 x 6 >= 2,500
    (["scenario.fov_deg=60", "method.min_candidates_per_m2=1.6"], (1.0, 30.0)),  # 600 < 640
    (["scenario.fov_deg=60", "method.orientation_step_deg=30"], (2.0, 30.0)),  # a given step is kept
    (["scenario.fov_deg=180", "method.orientation_step_deg=45"], (2.0, 45.0)),  # 100 x 8 >= 400
    (["scenario.fov_deg=60", "method.candidate_spacing_m=1.0"], (1.0, 30.0)),  # the defaults until 2026-12-24
    (["scenario.fov_deg=180", "method.candidate_spacing_m=2.0"], (2.0, 90.0)),  # a given lattice is used as given
])
def test_the_candidate_set_rule(overrides, expected):
    from aiotlib.methods.lp import candidate_set, make_candidates

    scenario, method = candidate_configs(*overrides)
    spacing, step = candidate_set(scenario, method)
    assert (spacing, step) == expected
    m = make_candidates(scenario.region_m, spacing, scenario.fov_deg, step).size
    if method.candidate_spacing_m is None:  # the rule's guarantee: M >= N at 1 device per m^2
        assert m >= method.min_candidates_per_m2 * scenario.region_m**2


def test_the_default_candidate_set_is_the_coarse_option_at_fov_60_and_the_fine_one_elsewhere():
    """The rule builds exactly the model of the explicit settings it stands for, so the LP method's
    results at the defaults are those of ``candidate_spacing_m=2 orientation_step_deg=60`` at FoV 60
    and those of the former defaults (1 m, FoV / 2) at FoV 180 and 360."""
    from aiotlib.methods.lp import build_model

    for fov, explicit in ((60, ["method.candidate_spacing_m=2.0", "method.orientation_step_deg=60"]),
                          (180, ["method.candidate_spacing_m=1.0"]), (360, ["method.candidate_spacing_m=1.0"])):
        (c1, m1), (c2, m2) = (build_model(*candidate_configs(f"scenario.fov_deg={fov}", *extra))
                              for extra in ([], explicit))
        for name in ("x_m", "y_m", "orientation_deg", "position_id"):
            np.testing.assert_array_equal(getattr(c1, name), getattr(c2, name))
        assert (m1.a != m2.a).nnz == 0 and m1.budget == m2.budget


@pytest.mark.parametrize("override, message", [
    ("method.coarse_spacing_m=0", r"method.coarse_spacing_m=0\.0 must be > 0"),
    ("method.min_candidates_per_m2=-1", r"method.min_candidates_per_m2=-1\.0 must be > 0"),
    ("method.fine_spacing_m=0.3", "method.fine_spacing_m=0.3 does not divide the region"),
    ("method.candidate_spacing_m=0", r"method.candidate_spacing_m=0\.0 must be > 0 \(or null: the candidate-set rule\)"),
])
def test_bad_candidate_set_settings_are_named(override, message):
    from aiotlib.errors import ConfigError

    with pytest.raises(ConfigError, match=message):
        candidate_configs(override)


def test_the_rules_fine_set_names_its_setting_when_it_has_too_few_candidates():
    from aiotlib.errors import ConfigError
    from aiotlib.methods.lp import build_model

    # FoV 360 at 1.25 devices per m^2: the fine set's 400 configurations for 500 devices
    scenario, method = candidate_configs("scenario.fov_deg=360", "scenario.n_devices=500")
    with pytest.raises(ConfigError, match=r"method.fine_spacing_m=1.0 gives 400 positions x 1 orientations = 400"):
        build_model(scenario, method)


# Properties a manual mutation audit (2026-12-24) found unasserted: each test below fails on a
# plausible bug (a changed comparison, constant or formula) that the rest of the suite let through.


def _lp_model(a, cost, budget):
    from aiotlib.methods.lp import MaxCoverageModel

    return MaxCoverageModel(sp.csc_array(np.asarray(a, dtype=np.uint8)), np.asarray(cost, dtype=float), budget,
                            None, name="hand")


@pytest.mark.parametrize("seed", range(40))
def test_lazy_greedy_equals_plain_greedy_with_fractional_costs(seed):
    """CELF's stale keys are gain / cost; with costs below 1 a stale raw gain is no upper bound."""
    from aiotlib.methods.lp import greedy_select

    g = np.random.default_rng(seed)
    a = (g.random((20, 10)) < 0.3).astype(np.uint8)
    model = _lp_model(a, g.uniform(0.1, 1.0, 10), 1.5)
    rank = g.permutation(10)
    assert greedy_select(model, rank, lazy=True).tolist() == greedy_select(model, rank, lazy=False).tolist()


def test_greedy_budget_fit_tolerates_float_rounding():
    """Three candidates of cost 0.1 fit a budget of 0.3 (0.3 - 0.1 - 0.1 = 0.09999999999999998)."""
    from aiotlib.methods.lp import greedy_select

    model = _lp_model(np.eye(3), [0.1, 0.1, 0.1], 0.3)
    assert sorted(greedy_select(model, np.arange(3)).tolist()) == [0, 1, 2]
    assert sorted(greedy_select(model, np.arange(3), lazy=False).tolist()) == [0, 1, 2]


def test_knapsack_gives_nothing_to_devices_that_cover_nothing():
    from aiotlib.methods.lp import knapsack_duty_cycles

    np.testing.assert_array_equal(knapsack_duty_cycles(np.array([3.0, 0.0]), 0.1, 0.2), [0.1, 0.0])
    np.testing.assert_array_equal(knapsack_duty_cycles(np.array([0.0, 0.0]), 0.1, 0.2), [0.0, 0.0])


def test_optimize_lp_refuses_a_relaxation_below_its_selection(monkeypatch):
    from aiotlib.methods import lp as lp_module

    cfg = compose("optimize", ["method=lp", "scenario.n_devices=12", "scenario.fov_deg=60",
                               "method.candidate_spacing_m=2.0", "method.optimisation_resolution_m=0.5",
                               "method.tie_break=coordinates"])
    scenario, method = scenario_from(cfg.scenario), method_from(cfg.method, 20.0)
    real = lp_module.solve_relaxation

    def too_low(model, **kwargs):
        r = real(model, **kwargs)
        return lp_module.RelaxationResult(r.x, r.u, 0.5 * r.objective, r.runtime_s)

    monkeypatch.setattr(lp_module, "solve_relaxation", too_low)
    with pytest.raises(SolverError, match="LP relaxation .* is below a feasible selection"):
        lp_module.optimize_lp(scenario, method, None)


@pytest.mark.parametrize("f_max", [0.1, 0.01, 0.001, 0.3])
def test_knapsack_gives_every_funded_device_exactly_f_max_and_no_rounding_crumbs(f_max):
    """Review finding: ``left -= f_max`` drifted, so at ``K_avg = N f_max`` the last device got a
    rounding error less than f_max (1,785 of N = 1..1000 x three f_max), and at ``K_avg = 3 f_max``
    with more devices a fourth got about 1e-17: "active", yet asking once in 1e16 TTIs."""
    for n in range(1, 400):
        assert np.all(knapsack_duty_cycles(np.ones(n), f_max, n * f_max) == f_max), n
        funded = knapsack_duty_cycles(np.ones(n + 3), f_max, n * f_max)  # three devices more than K_avg funds
        assert np.count_nonzero(funded) == n and np.all(funded[:n] == f_max), n
    f = knapsack_duty_cycles(np.ones(6), f_max, 0.5 * 6 * f_max)  # 3 devices' worth, 3 * f_max up to rounding
    assert np.count_nonzero(f) == 3 and np.all(f[:3] == f_max)
    f = knapsack_duty_cycles(np.ones(6), f_max, 2.5 * f_max)  # a real remainder is kept
    assert f.tolist()[:3] == [f_max, f_max, pytest.approx(0.5 * f_max)] and np.count_nonzero(f) == 3


def test_lp_refuses_a_budget_for_more_devices_than_the_scenario_has():
    """Review finding: ``method.budget`` above ``N cost_per_device`` made Algorithm 1 place more than
    N devices (N = 3, budget 6: six devices in the deployment file)."""
    cfg = compose("optimize", ["method=lp", "scenario.region_m=8", "scenario.n_devices=3", "method.budget=6",
                               "method.tie_break=coordinates"])
    scenario = scenario_from(cfg.scenario)
    with pytest.raises(ConfigError, match=r"method.budget=6.0 pays for 6 devices .* N=3"):
        optimize_lp(scenario, method_from(cfg.method, 8.0), None)
    ok = compose("optimize", ["method=lp", "scenario.region_m=8", "scenario.n_devices=3", "method.budget=3",
                              "method.tie_break=coordinates"])
    assert optimize_lp(scenario, method_from(ok.method, 8.0), None).deployment.n_devices == 3
