"""RL and LP+RL (Secs. IV-B, IV-D): convergence detector, learning, seeding, energy, f_max."""

import json

import numpy as np
import pytest

from aiotlib.config import compose, method_from, scenario_from
from aiotlib.experiments.optimize import run_optimize
from aiotlib.methods.rl import action_space, convergence_episode, discounted_return, optimize_rl, smooth
from aiotlib.model.energy import periodic_requests, simulate_energy
from aiotlib.model.geometry import EvaluationGrid
from aiotlib.model.operation import evaluate_deployment
from aiotlib.rng import derive_rng


def test_smooth_is_a_trailing_mean():
    np.testing.assert_allclose(smooth([1, 2, 3, 4], 2), [1, 1.5, 2.5, 3.5])


def test_discounted_return_by_hand():
    """Eqs. (11)-(12): (1 + 2 * 0.5) + 0.5 (1 + 0) + 0.25 (0.5 + 2 * 1) = 2 + 0.5 + 0.625, per row."""
    energy = np.array([[1.0, 1.0, 0.5], [0.0, 0.0, 0.0]])
    coverage = np.array([[0.5, 0.0, 1.0], [0.0, 0.0, 0.0]])
    np.testing.assert_allclose(discounted_return(energy, coverage, mu=2.0, gamma=0.5), [3.125, 0.0])
    assert discounted_return(energy[0], coverage[0], mu=2.0, gamma=0.5) == pytest.approx(3.125)


def test_convergence_detector_on_hand_made_curves():
    assert convergence_episode(np.ones(50), smoothing_window=1, final_window=5) == 0
    step = np.r_[np.zeros(30), np.ones(40)]
    assert convergence_episode(step, smoothing_window=1, final_window=10) == 30
    # smoothing delays it: the 5-episode mean reaches 0.99 only when all 5 are ones
    assert convergence_episode(step, smoothing_window=5, final_window=10) == 34
    # a ramp converges where it comes within 1 % of its final level
    ramp = np.r_[np.linspace(0, 1, 101), np.ones(30)]
    assert convergence_episode(ramp, smoothing_window=1, final_window=10) == 99
    # oscillating by +-50 % never settles; too short a curve has no verdict
    assert convergence_episode(np.tile([0.5, 1.5], 40), smoothing_window=1, final_window=10) is None
    assert convergence_episode(np.ones(5), patience=10) is None
    # a flat curve shorter than final_window + patience (20 + 10) has no verdict either: its
    # reference would be the curve itself (a 32-episode tiny run used to "converge at episode 0")
    assert convergence_episode(np.ones(29)) is None and convergence_episode(np.ones(30)) == 0
    # returns around zero use eps in the denominator
    assert convergence_episode(np.zeros(20), smoothing_window=1, final_window=5) == 0


def tiny(name="rl", *extra):
    cfg = compose("optimize", [
        f"method={name}", "scenario.region_m=6", "scenario.n_devices=4", "scenario.fov_deg=60",
        "scenario.f_max=0.1", "scenario.t_ev_s=0.1", "scenario.horizon_s=1", "method.training_horizon_s=0.5",
        "method.episodes=384", "method.batch_episodes=16", "method.mu=5", "method.training_resolution_m=0.5",
        "method.init.candidate_spacing_m=1.5" if name == "lp_rl" else "method.init.lattice=square",
        *extra,
    ])
    return scenario_from(cfg.scenario), method_from(cfg.method, 6.0)


def coverage(dep, seed=3):
    return evaluate_deployment(dep, EvaluationGrid(6.0, 0.1), derive_rng(seed, "eval")).mean_effective_coverage


def random_episodes(scenario, method, b, seed, lowest_level):
    """The grid start, its action space, the training grid, its footprint bank, and b episodes of
    random actions (duty levels from ``lowest_level``; episode 0 has every device off)."""
    from aiotlib.methods.rl import FootprintBank, starting_deployment

    start, _ = starting_deployment(scenario, method, derive_rng(0, "bank"))
    space = action_space(scenario, method)
    grid = EvaluationGrid(scenario.region_m, method.training_resolution_m)
    g, n = np.random.default_rng(seed), start.n_devices
    moves = g.integers(0, len(space.offsets_m), size=(b, n))
    orients = g.integers(0, len(space.orientations_deg), size=(b, n))
    levels = g.integers(lowest_level, len(space.duty_levels), size=(b, n))
    levels[0] = 0  # all devices off in episode 0: no activity, no coverage
    return start, space, grid, FootprintBank(start, space, scenario, grid), moves, orients, levels


def moved_layout(start, space, scenario, moves, orients):
    """One episode's devices placed by hand: start + offset, clipped to the region."""
    from aiotlib.model.coverage import Layout

    x = np.minimum(np.maximum(start.x_m + space.offsets_m[moves, 0], 0.0), scenario.region_m)
    y = np.minimum(np.maximum(start.y_m + space.offsets_m[moves, 1], 0.0), scenario.region_m)
    return Layout(x, y, space.orientations_deg[orients], scenario.sensor)


def test_rl_improves_on_its_grid_start_and_is_seeded():
    scenario, method = tiny()
    a = optimize_rl(scenario, method, derive_rng(0, "rl"))
    assert coverage(a.deployment) > coverage(a.start) + 0.01
    b = optimize_rl(scenario, method, derive_rng(0, "rl"))
    np.testing.assert_array_equal(a.episode_returns, b.episode_returns)
    for key in ("x_m", "y_m", "orientation_deg", "duty_cycle"):
        np.testing.assert_array_equal(getattr(a.deployment, key), getattr(b.deployment, key))
    c = optimize_rl(scenario, method, derive_rng(1, "rl"))
    assert not np.array_equal(a.episode_returns, c.episode_returns)


def test_hybrid_starts_from_lp_and_respects_f_max_and_energy():
    scenario, method = tiny("lp_rl")
    res = optimize_rl(scenario, method, derive_rng(0, "lp_rl"))
    assert res.start.method == "lp" and res.deployment.method == "lp_rl"
    space = action_space(scenario, method)
    assert space.duty_levels.max() == pytest.approx(scenario.f_max) and space.duty_levels.min() == 0.0
    dep = res.deployment
    assert np.all(dep.duty_cycle <= scenario.f_max) and np.all(dep.duty_cycle >= 0)
    assert np.all((dep.x_m >= 0) & (dep.x_m <= 6) & (dep.y_m >= 0) & (dep.y_m <= 6))
    assert res.runtime_breakdown_s["init_s"] > 0
    # the start is the LP method's deployment from the same generator state, duty cycles included
    from aiotlib.methods import optimize_lp

    lp = optimize_lp(scenario, method_from(method.init, 6.0), derive_rng(0, "lp_rl")).deployment
    for key in ("x_m", "y_m", "orientation_deg", "duty_cycle"):
        np.testing.assert_array_equal(getattr(res.start, key), getattr(lp, key))
    # the final deployment is one action of the policy per device: the start moved by one offset of
    # the action space (clipped to the region), an orientation of the set, a duty level
    for j in range(dep.n_devices):
        moved = np.clip(res.start.x_m[j] + space.offsets_m[:, 0], 0, 6), np.clip(res.start.y_m[j] + space.offsets_m[:, 1], 0, 6)
        assert np.any((moved[0] == dep.x_m[j]) & (moved[1] == dep.y_m[j])), j
    assert set(dep.orientation_deg.tolist()) <= set(space.orientations_deg.tolist())
    assert set(dep.duty_cycle.tolist()) <= set(space.duty_levels.tolist())


@pytest.mark.parametrize("name", ["rl", "lp_rl"])
def test_learned_deployment_operates_only_with_requests_and_energy(name):
    """The learned deployment as the figures operate it (:func:`simulate_trace`, the deployment's own
    energy block, horizon and duty cycles): the phases and harvests are replayed from the same
    generator state, and every sensed TTI is one the static pattern asked for, paid from harvested
    energy (sensed E_act + what is left <= harvested: equal unless the battery was full at a harvest)."""
    from aiotlib.model.energy import draw_harvests
    from aiotlib.model.operation import draw_phases, simulate_trace

    scenario, method = tiny(name)
    dep = optimize_rl(scenario, method, derive_rng(0, name)).deployment
    assert np.all(dep.duty_cycle <= scenario.f_max) and dep.duty_cycle.max() > 0
    q_act, q_h = dep.energy.quanta
    for seed in (0, 1):
        trace = simulate_trace(dep, np.random.default_rng(seed))
        replay = np.random.default_rng(seed)
        phases = draw_phases(dep.n_devices, "random", replay)
        harvests = draw_harvests(dep.energy, dep.horizon_tti, dep.n_devices, replay)
        requests = periodic_requests(dep.duty_cycle, phases, dep.horizon_tti, dep.t_on_tti)
        assert trace.sensed.any() and not np.any(trace.sensed & ~requests)
        assert np.all(trace.min_battery_quanta >= 0)
        left = np.rint(trace.final_battery_e_act * q_act).astype(np.int64)
        assert np.all(trace.sensed.sum(axis=0) * q_act + left <= harvests.sum(axis=0) * q_h)


def test_cli_optimize_rl_reports_convergence(tmp_path, cli_in_process):
    out = tmp_path / "rl.json"
    outcome, _ = run_optimize(["method=rl", "scenario.n_devices=9", "method.episodes=64", "profile.resolution_m=0.5",
                               "method.training_horizon_s=1", f"output={out}"])
    data = json.loads(out.read_text())
    rep = data["reported"]
    assert rep["method"]["episodes"] == 64
    conv = rep["method"]["convergence_episode"]
    assert conv is None or (isinstance(conv, int) and 0 <= conv < 64)
    assert (rep["method"]["convergence_time_s"] is None) == (conv is None)
    assert set(rep["runtime_breakdown_s"]) == {"init_s", "environment_s", "learning_s"}
    assert sum(rep["runtime_breakdown_s"].values()) == pytest.approx(rep["runtime_s"], rel=1e-9)
    assert len(data["devices"]) == 9 and all(0 <= d["duty_cycle"] <= 0.1 for d in data["devices"])
    # the file is the trained deployment: evaluate gives the coverage the run reported
    assert rep["mean_effective_coverage"] == outcome.coverage.mean_effective_coverage
    res = cli_in_process("evaluate", str(out))
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["mean_effective_coverage"] == rep["mean_effective_coverage"]


def test_rl_config_errors():
    from aiotlib.errors import ConfigError

    with pytest.raises(ConfigError, match="method.gamma"):
        tiny("rl", "method.gamma=1.5")
    with pytest.raises(ConfigError, match="method.duty_levels"):
        tiny("rl", "method.duty_levels=1")
    with pytest.raises(ConfigError, match="method.training_resolution_m"):
        tiny("rl", "method.training_resolution_m=0.7")
    with pytest.raises(ConfigError, match="method.init.lattice"):
        tiny("rl", "method.init.lattice=hex")


def test_reward_curve_can_be_plotted(tmp_path):
    from aiotlib.plotting import plot_reward_curve

    # a noisy ramp to a plateau, as a training run's returns look (the plot needs no training)
    returns = np.r_[np.linspace(1.0, 2.0, 200), np.full(184, 2.0)] + np.random.default_rng(0).normal(0, 0.02, 384)
    conv = convergence_episode(returns, 16, 32)
    assert conv is not None and 150 < conv < 220
    fig = plot_reward_curve(returns, 16, conv, label="RL")
    fig.savefig(tmp_path / "curve.png")
    assert (tmp_path / "curve.png").stat().st_size > 1000
    ax = fig.axes[0]
    assert len(ax.lines) >= 2 and len(ax.lines[0].get_xdata()) == returns.size
    assert ax.get_ylabel() == r"Return $\sum_w \gamma^w r_w$"
    tti = plot_reward_curve(returns, 16, reward_step="tti")
    assert tti.axes[0].get_ylabel() == r"Return $\sum_t \gamma^t r_t$"  # eq. (11) as written: over TTIs


def test_footprint_bank_grows_with_its_product_factors():
    """Slots added over two batches: the bank's factors equal those of the whole bank at once."""
    from aiotlib.methods.rl import FootprintBank, starting_deployment
    from aiotlib.model.coverage import product_factors

    scenario, method = tiny()
    start, _ = starting_deployment(scenario, method, derive_rng(0, "bank"))
    space = action_space(scenario, method)
    bank = FootprintBank(start, space, scenario, EvaluationGrid(scenario.region_m, method.training_resolution_m))
    g = np.random.default_rng(2)
    n = start.n_devices
    for _ in range(2):
        moves = g.integers(0, len(space.offsets_m), size=(3, n))
        orients = g.integers(0, len(space.orientations_deg), size=(3, n))
        slots = bank.slots(moves, orients)
        assert slots.min() >= 0 and slots.max() < bank.ptr.size - 1
    miss, inverse, deepest = product_factors(bank.log_miss, bank.ptr)
    np.testing.assert_array_equal(bank.miss, miss)
    np.testing.assert_array_equal(bank.inverse, inverse)
    np.testing.assert_array_equal(bank.deepest, deepest)
    assert bank.miss.shape == bank.log_miss.shape == bank.index.shape and bank.deepest.shape == (bank.ptr.size - 1,)


def test_torch_threads_apply_during_training_only(monkeypatch):
    import torch

    from aiotlib.errors import ConfigError
    from aiotlib.methods import rl

    seen = []
    real = rl.run_episodes
    monkeypatch.setattr(rl, "run_episodes", lambda *a, **k: (seen.append(torch.get_num_threads()), real(*a, **k))[1])
    before = torch.get_num_threads()
    scenario, method = tiny("rl", "method.episodes=32", "method.torch_threads=1", "method.learner=torch")
    optimize_rl(scenario, method, derive_rng(0, "threads"))
    assert seen and set(seen) == {1} and torch.get_num_threads() == before
    with pytest.raises(ConfigError, match="torch_threads"):
        tiny("rl", "method.torch_threads=-1")


def test_run_episodes_scores_eq_10_on_the_moved_devices():
    """The environment, written out: the counts replayed from the same generator state, each
    episode's devices placed by hand (start + offset, clipped to the region), their coverage from
    the tiled kernel (not the batched sparse one the environment uses), and the discounted return
    sum_w gamma^w [(1 - mean_j n_j(w) / W) + mu EffCov(w)] (eqs. 10-11)."""
    from aiotlib.methods.rl import run_episodes
    from aiotlib.model.coverage import evaluate_counts
    from aiotlib.model.energy import chain_devices, simulate_periodic_counts
    from aiotlib.model.operation import draw_phases

    # moves of 2 m reach the edge; window_chain for the devices of 10 or more requests a window (P = 10, 20 of the
    # 100-TTI windows: levels 2 and 4 of 0.1)
    scenario, method = tiny("rl", "method.gamma=0.9", "method.max_offset_steps=4", "method.chain_min_requests=5")
    assert method.energy_sampler == "window_chain"
    b = 6
    start, space, grid, bank, moves, orients, levels = random_episodes(scenario, method, b, seed=5, lowest_level=0)
    n = start.n_devices
    returns, mean_cov = run_episodes(bank, moves, orients, levels, scenario, method, np.random.default_rng(9))

    replay = np.random.default_rng(9)
    phases = draw_phases(b * n, method.phase, replay)
    horizon, w = int(round(method.training_horizon_s / scenario.tti_s)), scenario.window_tti
    duty = space.duty_levels[levels].ravel()
    assert 5 <= chain_devices(duty, horizon, w, 1, 5, scenario.energy).sum() < duty.size - 5  # both samplers
    counts = simulate_periodic_counts(duty, phases, horizon, w, scenario.energy, replay, method.t_on_tti,
                                      chain_laws={}, chain_min_requests=5).reshape(b, n, -1)
    k = counts.shape[2]
    assert k == 5  # 0.5 s of 100 ms windows
    clipped = 0
    for e in range(b):
        layout = moved_layout(start, space, scenario, moves[e], orients[e])
        x, y = layout.x_m, layout.y_m
        clipped += int(np.sum((x == 0) | (x == scenario.region_m) | (y == 0) | (y == scenario.region_m)))
        eff = evaluate_counts(layout, counts[e], grid).window_effective_coverage
        expected = sum(method.gamma ** t * ((1.0 - counts[e, :, t].sum() / (n * w)) + method.mu * eff[t]) for t in range(k))
        assert returns[e] == pytest.approx(expected, rel=1e-12, abs=1e-12)
        assert mean_cov[e] == pytest.approx(eff.mean(), rel=1e-12, abs=1e-15)
    assert clipped > 0  # some devices were moved onto the region's edge
    # episode 0, every device off: the return is the energy term alone, sum_w gamma^w = (1 - gamma^K) / (1 - gamma)
    assert counts[0].sum() == 0 and mean_cov[0] == 0.0
    assert returns[0] == pytest.approx((1 - 0.9 ** k) / (1 - 0.9), rel=1e-14)
    assert mean_cov[1:].min() > 0


def test_run_episodes_tti_reward_is_eq_11_as_written():
    """``reward_step: tti``, written out: delta_j(t) replayed from the same generator state (whose
    window sums are the window reading's counts, draw for draw), Cov(t) of eq. (9) from the tiled
    kernel on one-TTI windows, and sum_t gamma^t [(1 - mean_j delta_j(t)) + mu Cov(t)]; the
    reported coverage is still the episode's mean EffCov over its aligned windows."""
    from aiotlib.methods.rl import run_episodes
    from aiotlib.model.coverage import evaluate_counts, instantaneous_coverage
    from aiotlib.model.energy import simulate_periodic_counts
    from aiotlib.model.operation import draw_phases

    scenario, method = tiny("rl", "method.gamma=0.999", "method.reward_step=tti", "scenario.f_max=0.2")
    b = 5
    start, space, grid, bank, moves, orients, levels = random_episodes(scenario, method, b, seed=6, lowest_level=1)
    n = start.n_devices
    returns, mean_cov = run_episodes(bank, moves, orients, levels, scenario, method, np.random.default_rng(9))

    horizon, w = int(round(method.training_horizon_s / scenario.tti_s)), scenario.window_tti
    replay = np.random.default_rng(9)
    phases = draw_phases(b * n, method.phase, replay)
    duty = space.duty_levels[levels].ravel()
    sensed = simulate_periodic_counts(duty, phases, horizon, 1, scenario.energy, replay, method.t_on_tti).reshape(b, n, -1)
    assert sensed.shape[2] == horizon == 500 and set(np.unique(sensed)) <= {0, 1}
    again = np.random.default_rng(9)
    windows = simulate_periodic_counts(duty, draw_phases(b * n, method.phase, again), horizon, w, scenario.energy, again,
                                       method.t_on_tti).reshape(b, n, -1)
    np.testing.assert_array_equal(sensed.reshape(b, n, -1, w).sum(axis=3), windows)  # the same draws, per TTI
    for e in range(1, b):
        layout = moved_layout(start, space, scenario, moves[e], orients[e])
        cov_t = instantaneous_coverage(layout, sensed[e].T, grid)
        assert cov_t.max() > 0 and cov_t.mean() < evaluate_counts(layout, windows[e], grid).mean_effective_coverage
        expected = np.sum(method.gamma ** np.arange(horizon) * ((1.0 - sensed[e].mean(axis=0)) + method.mu * cov_t))
        assert returns[e] == pytest.approx(expected, rel=1e-12)
        assert mean_cov[e] == pytest.approx(evaluate_counts(layout, windows[e], grid).mean_effective_coverage, rel=1e-12)
    assert mean_cov[0] == 0.0 and returns[0] == pytest.approx((1 - 0.999 ** horizon) / (1 - 0.999), rel=1e-13)


def test_reward_step_is_checked():
    from aiotlib.errors import ConfigError
    from aiotlib.methods.rl import check_training_horizon

    with pytest.raises(ConfigError, match="method.reward_step='ttis' must be one of"):
        tiny("rl", "method.reward_step=ttis")
    scenario, method = tiny("rl", "method.reward_step=tti", "method.training_horizon_s=100000")
    with pytest.raises(ConfigError, match="method.reward_step='tti' keeps delta_j.t. of 16 episodes x 4 devices"):
        check_training_horizon(scenario, method)
    check_training_horizon(*tiny("rl", "method.training_horizon_s=100000"))  # the window reading keeps no such array


def test_energy_sampler_keys_are_checked():
    from aiotlib.errors import ConfigError

    with pytest.raises(ConfigError, match="method.energy_sampler='chain' must be one of"):
        tiny("rl", "method.energy_sampler=chain")
    with pytest.raises(ConfigError, match="method.chain_min_requests=1 must be >= 2"):
        tiny("lp_rl", "method.chain_min_requests=1")


def test_both_energy_samplers_train_to_the_same_returns_in_law():
    """The environment's returns of one fixed batch of configurations under either sampler: the
    same mean and spread over repeated draws (window_chain changes the draws, not the model)."""
    from aiotlib.methods.rl import run_episodes

    out = {}
    for sampler in ("requests", "window_chain"):
        scenario, method = tiny("rl", f"method.energy_sampler={sampler}", "method.chain_min_requests=5")
        start, space, grid, bank, moves, orients, levels = random_episodes(scenario, method, 8, seed=5, lowest_level=0)
        rng = np.random.default_rng(17 if sampler == "requests" else 18)
        out[sampler] = np.array([run_episodes(bank, moves, orients, levels, scenario, method, rng, {})[0]
                                 for _ in range(150)])  # (repeats, episodes)
    a, b = out["requests"], out["window_chain"]
    se = np.sqrt((a.var(axis=0) + b.var(axis=0)) / a.shape[0]) + 1e-12
    assert np.all(np.abs(a.mean(axis=0) - b.mean(axis=0)) < 4.5 * se), (a.mean(axis=0), b.mean(axis=0), se)
    assert not np.array_equal(a, b)


def test_plateaued_is_eq_16_on_the_latest_window():
    """The online form of eq. (16) (``early_stop``): no verdict before final_window + patience
    episodes; then the last ``patience`` smoothed returns must lie within ``tolerance`` of the mean
    smoothed return over the last ``final_window``."""
    from aiotlib.methods.rl import plateaued

    _, method = tiny("rl", "method.smoothing_window=1", "method.final_window=10", "method.patience=5",
                     "method.tolerance=0.01")
    assert not plateaued(np.ones(14), method) and plateaued(np.ones(15), method)
    ramp = np.linspace(1.0, 2.0, 40)  # last 10 mean 1.885; the last 5 are 1.897-2.0: up to 6 % away
    assert not plateaued(ramp, method)
    flat_end = np.r_[ramp, np.full(10, 2.0)]  # the last 10 are 2.0: every one of the last 5 equals r_ref
    assert plateaued(flat_end, method)
    # within 1 %: a last-10 mean of 1.0 and the last 5 at 1.009 and 0.991 (alternating 10 values)
    near = np.r_[np.zeros(20), np.tile([1.009, 0.991], 5)]
    assert plateaued(near, method)
    assert not plateaued(np.r_[np.zeros(20), np.tile([1.02, 0.98], 5)], method)


def test_nearest_index_wraps_angles():
    from aiotlib.methods.rl import nearest_index

    orients = np.array([0.0, 30.0, 60.0, 90.0, 120.0, 150.0, 180.0, 210.0, 240.0, 270.0, 300.0, 330.0])
    got = nearest_index(orients, np.array([350.0, 359.0, -10.0, 14.0, 16.0, 725.0]), period=360.0)
    np.testing.assert_array_equal(got, [0, 0, 0, 0, 1, 0])  # 350 -> 0 (10 deg away), not 330 (20 deg)
    assert nearest_index(orients, np.array([350.0])).tolist() == [11]  # without a period: plain distance


def test_torch_lazy_import_happens_before_the_timer():
    """The first optimiser of a process imports torch._dynamo (over a second); runtime_s must not
    hold it, so optimize_rl imports it before _train starts its clock (checked in a fresh process,
    where nothing has imported it yet)."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "import tests.test_rl as t\n"
        "from aiotlib.methods import rl\n"
        "from aiotlib.rng import derive_rng\n"
        "seen = []\n"
        "real = rl._train\n"
        "rl._train = lambda *a: (seen.append('torch._dynamo' in sys.modules), real(*a))[1]\n"
        "assert 'torch._dynamo' not in sys.modules\n"
        "scenario, method = t.tiny('rl', 'method.episodes=16', 'method.learner=torch')\n"
        "rl.optimize_rl(scenario, method, derive_rng(0, 'lazy'))\n"
        "scenario, method = t.tiny('rl', 'method.episodes=16')\n"
        "rl.optimize_rl(scenario, method, derive_rng(0, 'lazy'))\n"
        "print(seen, 'torch' in sys.modules)\n"
    )
    from pathlib import Path

    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=Path(__file__).resolve().parents[1])  # where `tests.test_rl` imports from
    assert out.stdout.strip() == "[True, True] True"


def test_the_numpy_learner_trains_without_importing_torch():
    """learner: numpy (the default) needs no torch: an RL run in a fresh process leaves it unimported."""
    import subprocess
    import sys
    from pathlib import Path

    code = ("import sys\nimport tests.test_rl as t\nfrom aiotlib.methods import rl\nfrom aiotlib.rng import derive_rng\n"
            "scenario, method = t.tiny('lp_rl', 'method.episodes=16')\n"
            "rl.optimize_rl(scenario, method, derive_rng(0, 'np'))\nprint('torch' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=Path(__file__).resolve().parents[1])
    assert out.stdout.strip() == "False"


def policy_case(seed=0, n=7, sizes=(25, 6, 5), b=16):
    rng = np.random.default_rng(seed)
    logits = [rng.normal(scale=2.0, size=(n, k)) for k in sizes]
    steps = [([rng.integers(0, k, size=(b, n)) for k in sizes], rng.normal(size=b)) for _ in range(6)]
    return logits, [(a, g - g.mean()) for a, g in steps]


def test_numpy_policy_gradient_is_the_losss_by_finite_differences():
    """d/dz of -(1/B) sum_b A_b sum_j log softmax(z_j)[a_bj], central differences, every logit of a small case."""
    from aiotlib.methods.rl import NumpyPolicy

    logits, steps = policy_case(n=3, sizes=(4, 3))
    actions, adv = steps[0]
    policy = NumpyPolicy(logits, 0.1, 0)

    def loss(zs):
        logp = sum((z - np.log(np.exp(z).sum(axis=1, keepdims=True)))[np.arange(z.shape[0]), a]
                   for z, a in zip(zs, actions))  # (B, N)
        return -(adv * logp.sum(axis=1)).mean()

    for h, grad in enumerate(policy.gradients(actions, adv)):
        for idx in np.ndindex(*grad.shape):
            up, down = [z.copy() for z in logits], [z.copy() for z in logits]
            up[h][idx] += 1e-6
            down[h][idx] -= 1e-6
            assert grad[idx] == pytest.approx((loss(up) - loss(down)) / 2e-6, abs=1e-8)


def test_numpy_and_torch_policies_take_the_same_adam_steps():
    """Six REINFORCE steps on the same actions and advantages: the written-out gradient and Adam
    (NumpyPolicy) against autograd and torch.optim.Adam (TorchPolicy), to rounding; the modes agree."""
    from aiotlib.methods.rl import NumpyPolicy, TorchPolicy

    logits, steps = policy_case()
    mine, theirs = NumpyPolicy(logits, 0.3, 0), TorchPolicy(logits, 0.3, 0)
    for actions, adv in steps:  # update() needs no sample() before it (both build pi of the current logits)
        mine.update(actions, adv)
        theirs.update(actions, adv)
    for z, h in zip(mine.logits, theirs.heads):
        np.testing.assert_allclose(z, h.detach().numpy(), rtol=0, atol=1e-9)
        assert np.abs(z - logits[0].mean()).max() > 0.5  # it moved (not vacuous)
    for a, b in zip(mine.mode(), theirs.mode()):
        np.testing.assert_array_equal(a, b)


def test_numpy_policy_update_after_sample_reuses_pi_bit_for_bit():
    """update() takes the pi sample() drew from (kept, not recomputed) and gives the very logits an
    update without a sample before it gives; a second update() recomputes pi of the moved logits."""
    from aiotlib.methods.rl import NumpyPolicy

    logits, steps = policy_case()
    sampled, plain, twice = NumpyPolicy(logits, 0.3, 0), NumpyPolicy(logits, 0.3, 0), NumpyPolicy(logits, 0.3, 0)
    for actions, adv in steps:
        sampled.sample(3)
        sampled.update(actions, adv)
        plain.update(actions, adv)
    for z, y in zip(sampled.logits, plain.logits):
        np.testing.assert_array_equal(z, y)
    (a0, g0), (a1, g1) = steps[0], steps[1]
    twice.sample(2)
    twice.update(a0, g0)
    twice.update(a1, g1)  # pi of the logits after the first step, not the stale sampled one
    ref = NumpyPolicy(logits, 0.3, 0)
    ref.update(a0, g0)
    ref.update(a1, g1)
    for z, y in zip(twice.logits, ref.logits):
        np.testing.assert_array_equal(z, y)


def test_numpy_policy_samples_its_probabilities_and_is_seeded():
    from aiotlib.methods.rl import NumpyPolicy

    logits, _ = policy_case(n=2, sizes=(5,))
    logits[0][0] = [0.0, 0.0, 5.0, -30.0, 0.0]  # one category nearly impossible
    policy = NumpyPolicy(logits, 0.3, 4)
    draws = policy.sample(200_000)[0]  # (B, N)
    assert draws.shape == (200_000, 2) and draws.dtype == np.int64 and draws.min() >= 0 and draws.max() <= 4
    p = policy.probabilities()[0]
    for j in range(2):
        freq = np.bincount(draws[:, j], minlength=5) / draws.shape[0]
        assert np.all(np.abs(freq - p[j]) <= 5 * np.sqrt(p[j] * (1 - p[j]) / draws.shape[0]) + 1e-12), (freq, p[j])
    assert (draws[:, 0] == 3).sum() == 0
    np.testing.assert_array_equal(NumpyPolicy(logits, 0.3, 4).sample(50)[0], NumpyPolicy(logits, 0.3, 4).sample(50)[0])


def test_learner_and_device_are_checked():
    from aiotlib.errors import ConfigError

    with pytest.raises(ConfigError, match="method.learner='jax' must be one of"):
        tiny("rl", "method.learner=jax")
    with pytest.raises(ConfigError, match="method.device='auto' needs method.learner='torch'"):
        tiny("rl", "method.device=auto")
    tiny("rl", "method.device=auto", "method.learner=torch")


@pytest.mark.parametrize("name", ["rl", "lp_rl"])
def test_a_training_grid_that_cannot_fit_fails_before_the_starting_method(name, monkeypatch):
    """The library itself (not only the CLI) refuses the training grid before it runs the grid or LP start."""
    from aiotlib.errors import ConfigError
    from aiotlib.methods import rl

    def no_start(*args, **kwargs):
        raise AssertionError("the starting method ran")

    monkeypatch.setattr(rl, "starting_deployment", no_start)
    cfg = compose("optimize", [f"method={name}", "method.training_resolution_m=0.0005"])
    scenario = scenario_from(cfg.scenario)
    with pytest.raises(ConfigError, match=r"method.training_resolution_m=0.0005 gives 1,600,000,000"):
        optimize_rl(scenario, method_from(cfg.method, scenario.region_m), np.random.default_rng(0))


# Properties a manual mutation audit (2026-12-24) found unasserted: each test below fails on a
# plausible bug (a changed comparison, constant or formula) that the rest of the suite let through.


def test_convergence_tolerance_is_inclusive():
    """|1.5 - 1| / 1 = 0.5 is within tol = 0.5 (eq. 16 uses <=): converged from episode 0."""
    from aiotlib.methods.rl import convergence_episode

    curve = np.r_[np.full(5, 1.5), np.ones(30)]
    assert convergence_episode(curve, smoothing_window=1, final_window=10, tol=0.5) == 0
    assert convergence_episode(curve, smoothing_window=1, final_window=10, tol=0.49) == 5


def _rl_method(*extra):
    cfg = compose("optimize", ["method=rl", "scenario.region_m=6", "scenario.n_devices=4",
                               "method.episodes=384", "method.batch_episodes=16", *extra])
    return method_from(cfg.method, 6.0)


def test_plateaued_includes_the_latest_episode():
    """Nine ones and a last 1.2: r_ref = 1.02; the ones are within 5 % of it, the last is 18 % away."""
    from aiotlib.methods.rl import plateaued

    method = _rl_method("method.smoothing_window=1", "method.final_window=10", "method.patience=5",
                        "method.tolerance=0.05")
    assert plateaued(np.ones(20), method)
    assert not plateaued(np.r_[np.ones(19), 1.2], method)


def test_batch_of_one_episode_is_refused():
    """The batch-mean baseline of a single episode is its own return: zero advantage, no learning."""
    from aiotlib.errors import ConfigError

    with pytest.raises(ConfigError, match="method.batch_episodes=1 must be >= 2"):
        _rl_method("method.batch_episodes=1")


# Properties a third manual mutation audit (2026-12-24) found unasserted: deployment files, seeds and
# streams, optimize and evaluate, config bounds, code_tokens, eq. (5) and the phase modes.


@pytest.mark.parametrize("override, needle", [
    ("method.learning_rate=0", "method.learning_rate=0.0 must be > 0"),
    ("method.gamma=0", r"method.gamma=0.0 is outside the allowed range \(0, 1\]"),
])
def test_rl_refuses_a_zero_learning_rate_or_discount(override, needle):
    from aiotlib.config import compose, method_from
    from aiotlib.errors import ConfigError

    with pytest.raises(ConfigError, match=needle):
        method_from(compose("optimize", ["method=rl", override]).method)
    assert method_from(compose("optimize", ["method=rl", "method.gamma=1"]).method).gamma == 1.0  # gamma = 1 allowed


@pytest.mark.parametrize("mode", ["staggered", "aligned"])
def test_each_training_episode_gets_the_phases_its_deployment_is_evaluated_with(monkeypatch, mode):
    """Review finding: with ``phase=staggered`` the batch's B N devices were staggered as one fleet
    ((e N + j) / (B N)), so a policy trained on bunched schedules was evaluated on ``j / N``."""
    from aiotlib.methods import rl
    from aiotlib.model.operation import draw_phases

    scenario, method = tiny("rl", f"method.phase={mode}")
    b = 4
    start, space, grid, bank, moves, orients, levels = random_episodes(scenario, method, b, seed=5, lowest_level=1)
    seen = []
    real = rl.simulate_periodic_counts
    monkeypatch.setattr(rl, "simulate_periodic_counts",
                        lambda f, ph, *a, **kw: (seen.append(ph.copy()), real(f, ph, *a, **kw))[1])
    rl.run_episodes(bank, moves, orients, levels, scenario, method, np.random.default_rng(0))
    n = start.n_devices
    evaluated = draw_phases(n, mode, np.random.default_rng(0))
    assert n > 1 and len(seen) == 1
    np.testing.assert_array_equal(seen[0].reshape(b, n), np.tile(evaluated, (b, 1)))


def test_the_environments_coverage_of_a_window_without_sensing_is_zero_not_below():
    """The batched kernel's modal base plus a change (review finding, as in the window kernel): a
    window in which no device senses, between windows in which all sense once, is EffCov 0."""
    from aiotlib.model.jit import batched_sparse_coverage

    scenario, method = tiny("rl")
    start, space, grid, bank, moves, orients, levels = random_episodes(scenario, method, 8, seed=5, lowest_level=1)
    slots = bank.slots(moves, orients)
    n = start.n_devices
    counts = np.ones((8, n, 5), dtype=np.int64)
    counts[:, :, 2] = 0
    cov = batched_sparse_coverage(slots, bank.ptr, bank.index, bank.log_miss, bank.miss, bank.inverse,
                                  bank.deepest, counts, grid.n_points)
    assert np.all(cov[:, 2] == 0.0) and np.all((cov >= 0) & (cov <= 1)) and np.all(cov[:, [0, 1, 3, 4]] > 0)


@pytest.mark.parametrize("devices", [1, 4])
def test_the_environment_calls_its_kernel_with_one_array_layout_whatever_n(monkeypatch, devices):
    """New-user finding: at N = 1 the sampled slots were C-ordered, at N > 1 F-ordered (transposed
    samples), so a 4-device warm-up compiled one signature and the first N = 1 run compiled another
    inside its timed region (runtime_s 2.3 s, then 0.13 s)."""
    from aiotlib.methods import rl

    layouts = []
    real = rl.batched_sparse_coverage
    monkeypatch.setattr(rl, "batched_sparse_coverage",
                        lambda slots, *a: (layouts.append(slots.flags.c_contiguous), real(slots, *a))[1])
    scenario, method = tiny("rl", f"scenario.n_devices={devices}", "method.episodes=32")
    optimize_rl(scenario, method, derive_rng(0, "layout"))
    assert layouts and all(layouts)
