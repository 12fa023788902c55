"""RL and LP+RL (Secs. IV-B, IV-D): convergence detector, learning, seeding, energy, f_max."""

import json

import numpy as np
import pytest

from aiotlib.config import compose, method_from, scenario_from
from aiotlib.experiments.optimize import run_optimize
from aiotlib.methods.rl import action_space, convergence_episode, optimize_rl, smooth
from aiotlib.model.energy import periodic_requests, simulate_energy
from aiotlib.model.geometry import EvaluationGrid
from aiotlib.model.operation import evaluate_deployment
from aiotlib.rng import derive_rng


def test_smooth_is_a_trailing_mean():
    np.testing.assert_allclose(smooth([1, 2, 3, 4], 2), [1, 1.5, 2.5, 3.5])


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
        "method.episodes=192", "method.batch_episodes=16", "method.mu=5", "method.training_resolution_m=0.5",
        "method.init.candidate_spacing_m=1.5" if name == "lp_rl" else "method.init.lattice=square",
        *extra,
    ])
    return scenario_from(cfg.scenario), method_from(cfg.method, 6.0)


def coverage(dep, seed=3):
    return evaluate_deployment(dep, EvaluationGrid(6.0, 0.1), derive_rng(seed, "eval")).mean_effective_coverage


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
    # the learned schedule, operated: no sensing without a request or without energy
    g = np.random.default_rng(0)
    req = periodic_requests(dep.duty_cycle, g.random(dep.n_devices), 5000)
    harv = g.random(req.shape) < scenario.harvest_probability
    tr = simulate_energy(req, scenario.energy, harvests=harv)
    q_act, q_h = scenario.energy.quanta
    assert not np.any(tr.sensed & ~req)
    assert np.all(tr.sensed.sum(axis=0) * q_act <= harv.sum(axis=0) * q_h)
    assert res.runtime_breakdown_s["init_s"] > 0


def test_cli_optimize_rl_reports_convergence(tmp_path):
    out = tmp_path / "rl.json"
    run_optimize(["method=rl", "scenario.n_devices=9", "method.episodes=64", "profile.resolution_m=0.5",
                  "method.training_horizon_s=1", f"output={out}"])
    rep = json.loads(out.read_text())["reported"]
    assert rep["method"]["episodes"] == 64 and "convergence_episode" in rep["method"]
    assert set(rep["runtime_breakdown_s"]) == {"init_s", "environment_s", "learning_s"}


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

    scenario, method = tiny()
    res = optimize_rl(scenario, method, derive_rng(0, "rl"))
    fig = plot_reward_curve(res.episode_returns, method.smoothing_window, res.convergence_episode, label="RL")
    fig.savefig(tmp_path / "curve.png")
    assert (tmp_path / "curve.png").stat().st_size > 1000
    ax = fig.axes[0]
    assert len(ax.lines) >= 2 and len(ax.lines[0].get_xdata()) == res.episode_returns.size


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
    scenario, method = tiny("rl", "method.episodes=32", "method.torch_threads=1")
    optimize_rl(scenario, method, derive_rng(0, "threads"))
    assert seen and set(seen) == {1} and torch.get_num_threads() == before
    with pytest.raises(ConfigError, match="torch_threads"):
        tiny("rl", "method.torch_threads=-1")
