"""Paper Figs. "temp1" (layouts + time-coverage maps) and "temp2" (Cov(t) trace) under the tiny profile.

One driver run into a tmp folder (on a copy of the tiny results of conftest.py, so it runs both
notebooks through ``run_figures.execute_notebook``) serves every test of the module; the tables are
then read back from its cache.
"""

import json

import numpy as np
import pytest

from aiotlib.errors import ConfigError
from aiotlib.experiments import instantaneous_trace as trace_exp
from aiotlib.experiments import layouts_time_maps as maps_exp
from aiotlib.experiments.run_figures import run
from aiotlib.model.coverage import paper_upper_bound
from aiotlib.model.deployment import Deployment
from aiotlib.model.energy import EnergyModel
from aiotlib.model.geometry import Sensor
from aiotlib.model.operation import simulate_counts, simulate_trace

NAMES = [maps_exp.FIGURE, trace_exp.FIGURE]


pytestmark = pytest.mark.xdist_group("notebooks")  # one worker runs the kernels, one at a time (conftest.py)


@pytest.fixture(scope="module")
def built(tmp_path_factory, tiny_results):
    root = tmp_path_factory.mktemp("temporal")
    paths = tiny_results.copy_to(root)  # the driver finds the results and runs both notebooks
    done = run(["profile=tiny", *paths, f"figures=[{','.join(NAMES)}]", "tables=[]"])
    return root, paths, done


def test_driver_builds_both_figures_with_clean_notebooks(built):
    root, _, done = built
    assert done == NAMES
    fig_dir = root / "figures"
    for name in NAMES:
        assert (fig_dir / f"{name}.pdf").stat().st_size > 1000
        assert (fig_dir / f"{name}.png").stat().st_size > 1000
        prov = json.loads((fig_dir / f"{name}.json").read_text())
        assert prov["profile"] == "tiny" and prov["figure"] == name and prov["config_hash"]
        executed = json.loads((fig_dir / "executed" / f"{name}.ipynb").read_text())
        assert executed["metadata"]["kernelspec"]["name"] == "aiot-coverage"
        code = [c for c in executed["cells"] if c["cell_type"] == "code"]
        assert not [o for c in code for o in c.get("outputs", []) if o.get("output_type") == "error"]
        assert all(c.get("execution_count") for c in code)  # every cell ran


def test_layouts_and_maps_table(built):
    _, paths, _ = built
    cfg = maps_exp.figure_config("tiny", paths)
    df = maps_exp.load_or_compute(cfg, progress=False)  # the driver's cache
    fig = cfg.figure_configs[maps_exp.FIGURE]
    runs, n = int(cfg.profile.mc_runs), int(fig.n_devices)
    k, cell = maps_exp.map_block(cfg)
    side = round(float(cfg.scenario.region_m) / cell)
    sizes = df.groupby(["f_max", "method", "kind"]).size().unstack()
    assert len(sizes) == len(fig.f_max) * len(fig.methods)
    assert (sizes["run"] == runs).all() and (sizes["device"] == n).all() and (sizes["map"] == side * side).all()
    maps, devs, per_run = (df[df.kind == kind] for kind in ("map", "device", "run"))
    assert maps.coverage.between(0, 1).all() and per_run.mean_effective_coverage.between(0, 1).all()
    assert devs.x_m.between(0, 20).all() and devs.y_m.between(0, 20).all()
    assert ((devs.duty_cycle >= 0) & (devs.duty_cycle <= devs.f_max * (1 + 1e-12))).all()
    # a real property: the mean over points of the per-point window detection probability is the
    # mean effective coverage the project's evaluation reported (block means keep the mean)
    summary = maps_exp.summarise(df)
    np.testing.assert_allclose(summary.map_mean, summary.mean_effective_coverage, rtol=0, atol=1e-12)
    # the map cells tile the region
    assert np.allclose(np.sort(maps.x_m.unique()), (np.arange(side) + 0.5) * cell)


def test_trace_rows_cover_exactly_the_stretch(built):
    _, paths, _ = built
    cfg = trace_exp.figure_config("tiny", paths)
    df = trace_exp.load_or_compute(cfg, progress=False)
    fig = cfg.figure_configs[trace_exp.FIGURE]
    t0, t1 = trace_exp.stretch_tti(cfg)
    assert (t0, t1) == (round(float(fig.start_s) / 1e-3), round((float(fig.start_s) + float(fig.duration_s)) / 1e-3))
    assert t1 - t0 == 200
    assert set(df.method) == set(fig.methods)
    for (_, _), g in df.groupby(["method", "run"]):
        assert g.tti.tolist() == list(range(t0, t1))
        np.testing.assert_allclose(g.t_s, g.tti * 1e-3)
    assert len(df) == len(fig.methods) * int(cfg.profile.mc_runs) * (t1 - t0)
    assert df.coverage.between(0, 1).all() and df.active_devices.between(0, int(fig.n_devices)).all()
    # Cov(t) <= what the active devices' (grid-dilated) sectors could cover without overlap
    sensor = Sensor(float(fig.fov_deg), 3.0, 1.0)
    h = float(cfg.profile.resolution_m)
    for a, cov in zip(df.active_devices, df.coverage):
        assert cov <= paper_upper_bound([1.0] * int(a), 1, sensor, 20.0, resolution_m=h) + 1e-12
    table = trace_exp.summarise(df)
    assert (table.peak_cov >= table.mean_cov).all() and (table.mean_cov > 0).all()


@pytest.mark.parametrize("policy", ["static", "deferred", "energy_greedy"])
def test_simulate_trace_is_the_evaluated_operation(policy):
    rng = np.random.default_rng(7)
    n = 12
    dep = Deployment(
        region_m=20.0, sensor=Sensor(60.0, 3.0, 1.0), window_tti=50,
        x_m=rng.uniform(0, 20, n), y_m=rng.uniform(0, 20, n), orientation_deg=rng.uniform(0, 360, n),
        duty_cycle=rng.choice([0.0, 0.05, 0.1], n), energy=EnergyModel(0.1, 0.1, 10.0), horizon_tti=520,
        schedule_policy=policy,
    )
    trace = simulate_trace(dep, np.random.default_rng(3), "random")
    assert trace.sensed.shape == (520, n)
    counts = simulate_counts(dep, np.random.default_rng(3), "random")
    assert np.array_equal(trace.sensed[:500].reshape(10, 50, n).sum(axis=1).T, counts)
    again, requests = simulate_counts(dep, np.random.default_rng(3), "random", with_requests=True)
    assert np.array_equal(again, counts)
    assert (requests is None) == (policy == "energy_greedy")
    if policy == "static":
        assert np.all(counts <= requests)


@pytest.mark.parametrize("module, override, match", [
    (maps_exp, "figure_configs.layouts_time_maps.layout_f_max=0.001", "layout_f_max"),
    (maps_exp, "figure_configs.layouts_time_maps.map_resolution_m=0.7", "map_resolution_m"),
    (trace_exp, "figure_configs.instantaneous_trace.start_s=9.9", "horizon_s"),
    (trace_exp, "figure_configs.instantaneous_trace.duration_s=0.0005", "TTIs"),
    (trace_exp, "figure_configs.instantaneous_trace.plot_run=5", "plot_run"),
    (maps_exp, "figure_configs.layouts_time_maps.map_resolution_m=0", r"map_resolution_m=0\.0 must be > 0"),
    (trace_exp, "figure_configs.instantaneous_trace.start_s=-1", r"instantaneous_trace\.start_s=-1\.0 must be >= 0"),
    (trace_exp, "figure_configs.instantaneous_trace.duration_s=0", r"instantaneous_trace\.duration_s=0\.0 must be > 0"),
])
def test_bad_figure_configs_fail_early(module, override, match, tmp_path):
    cfg = module.figure_config("tiny", [f"paths.data_dir={tmp_path}", override])
    with pytest.raises(ConfigError, match=match):
        module.validate(cfg)


def test_the_notebooks_findings_of_both_figures(built):
    from aiotlib.plotting.instantaneous_trace import findings as trace_findings
    from aiotlib.plotting.instantaneous_trace import static_period_tti
    from aiotlib.plotting.layouts_time_maps import findings as map_findings

    _, paths, _ = built
    cfg = trace_exp.figure_config("tiny", paths)
    period = static_period_tti(cfg)
    assert period == round(1 / float(cfg.figure_configs[trace_exp.FIGURE].f_max))  # t_on = 1
    df = trace_exp.load_or_compute(cfg, progress=False)
    table = trace_exp.summarise(df).merge(trace_exp.periodicity(df, period), on="method")
    lines = trace_findings(table, period)
    top = table.sort_values("mean_cov", ascending=False).iloc[0]
    assert lines[0].startswith("mean Cov(t), highest first: ") and f"{top.mean_cov:.4f}" in lines[0].split(" > ")[0]
    assert lines[3].startswith(f"autocorrelation at {period} TTIs: ")
    with pytest.raises(ConfigError, match="different burst lengths"):
        static_period_tti(trace_exp.figure_config("tiny", [*paths, "methods.grid.t_on_tti=2"]))
    cfg = maps_exp.figure_config("tiny", paths)
    summary = maps_exp.summarise(maps_exp.load_or_compute(cfg, progress=False))
    lines = map_findings(summary)
    assert len(lines) == summary.f_max.nunique()
    s = summary[summary.f_max == summary.f_max.min()].set_index("method")
    gap = s.mean_effective_coverage["lp_rl"] - s.mean_effective_coverage["lp"]
    assert f"LP+RL - LP = {gap:+.3f}" in lines[0]
    assert "LP+RL - LP" not in map_findings(summary[summary.method != "lp_rl"])[0]


# Properties a second manual mutation audit (2026-12-24) found unasserted: each test below fails on
# a plausible bug in the experiments, claims, store, sweep or kernel code that the rest of the suite let through.


def test_map_summary_blind_and_half_shares_by_hand():
    """share_below_0.05 and share_below_0.5 from four map cells (L01: the blind threshold 0.5)."""
    import pandas as pd

    from aiotlib.experiments import layouts_time_maps as maps_exp

    rows = [{"kind": "run", "f_max": 0.1, "method": "grid", "run": r, "mean_effective_coverage": v}
            for r, v in enumerate([0.2, 0.4])]
    rows += [{"kind": "device", "f_max": 0.1, "method": "grid", "duty_cycle": d} for d in (0.1, 0.0)]
    rows += [{"kind": "map", "f_max": 0.1, "method": "grid", "coverage": c} for c in (0.0, 0.03, 0.2, 0.9)]
    (s,) = maps_exp.summarise(pd.DataFrame(rows)).to_dict("records")
    assert s["share_below_0.05"] == 0.5 and s["share_below_0.5"] == 0.75
    assert s["map_mean"] == pytest.approx(0.2825) and s["mean_effective_coverage"] == pytest.approx(0.3)
    assert s["mean_duty_over_f_max"] == pytest.approx(0.5) and s["idle_devices"] == 1


def test_trace_summary_and_periodicity_by_hand():
    """Mean of each run's peak (T01: the pooled peak), peak-to-mean averaged over runs (T02: max),
    autocorrelation normalised by the variance sum (T03): for 1, 0, 1, 0, 1, 0 at lag 2 it is 2/3,
    at lag 1 -5/6."""
    import pandas as pd

    from aiotlib.experiments import instantaneous_trace as trace_exp

    df = pd.DataFrame([{"method": "grid", "run": r, "tti": t, "coverage": v, "active_devices": 1,
                        "mean_effective_coverage": 0.5}
                       for r, vals in enumerate([[0.1, 0.3], [0.2, 0.2]]) for t, v in enumerate(vals)])
    (s,) = trace_exp.summarise(df).to_dict("records")
    assert s["mean_run_peak"] == pytest.approx(0.25) and s["peak_cov"] == pytest.approx(0.3)
    (p,) = trace_exp.periodicity(df, 1).to_dict("records")
    assert p["peak_to_mean"] == pytest.approx((1.5 + 1.0) / 2)
    square = pd.DataFrame({"method": "rl", "run": 0, "tti": range(6), "coverage": [1.0, 0, 1, 0, 1, 0]})
    assert trace_exp.periodicity(square, 2).autocorr_lag2.iloc[0] == pytest.approx(2 / 3)
    assert trace_exp.periodicity(square, 1).autocorr_lag1.iloc[0] == pytest.approx(-5 / 6)


def test_the_trace_operates_the_deployments_of_the_time_maps(monkeypatch):
    """Both figures train a method under the same keys at the trace's f_max, so Fig. temp2 shows the
    deployments of Fig. temp1 (T05: the trace's own figure name in its training keys)."""
    from aiotlib.experiments import instantaneous_trace as trace_exp
    from aiotlib.experiments import layouts_time_maps as maps_exp
    from aiotlib.experiments.common import figure_config

    class Stop(Exception):
        pass

    seen = {}

    def recorder(module):
        def fake(*args, method_keys=None, **kwargs):
            seen[module] = method_keys
            raise Stop
        return fake
    monkeypatch.setattr(maps_exp, "optimize_and_evaluate", recorder("maps"))
    monkeypatch.setattr(trace_exp, "optimize_and_evaluate", recorder("trace"))
    cfg = figure_config("tiny", ["paths.data_dir=/nonexistent"])
    f_max = float(cfg.figure_configs[trace_exp.FIGURE].f_max)
    assert f_max in [float(f) for f in cfg.figure_configs[maps_exp.FIGURE].f_max]
    with pytest.raises(Stop):
        maps_exp.compute_part(cfg, f_max, "rl")
    with pytest.raises(Stop):
        trace_exp.compute_part(cfg, "rl")
    assert seen["trace"] == seen["maps"] and seen["maps"] is not None
