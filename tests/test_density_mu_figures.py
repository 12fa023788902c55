"""Figures "min_density" and "mu_sensitivity": the min-density rule, both modules under the tiny
profile (reduced sweeps), the bound's property, bad configs, and both notebooks end to end."""

import json
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from aiotlib.errors import ConfigError
from aiotlib.experiments import min_density as md
from aiotlib.experiments import mu_sensitivity as mu
from aiotlib.experiments.min_density import min_density
from aiotlib.experiments.run_figures import FIGURES, execute_notebook, run

pytestmark = pytest.mark.xdist_group("notebooks")  # one worker runs the kernels, one at a time (conftest.py)

# ----------------------------------------------------------------------------------------------
# The rule, on hand-made curves
# ----------------------------------------------------------------------------------------------

RHO = [0.1, 0.2, 0.4]
COV = [0.1, 0.3, 0.6]


@pytest.mark.parametrize("interp", ["linear", "none"])
def test_reached_exactly_at_a_sweep_point(interp):
    assert min_density(RHO, COV, 0.3, interp) == pytest.approx(0.2)
    assert min_density(RHO, COV, 0.6, interp) == pytest.approx(0.4)


def test_between_sweep_points_linear_or_staircase():
    assert min_density(RHO, COV, 0.2, "linear") == pytest.approx(0.15)
    assert min_density(RHO, COV, 0.45, "linear") == pytest.approx(0.3)
    assert min_density(RHO, COV, 0.2, "none") == 0.2
    assert min_density(RHO, COV, 0.45, "none") == 0.4


@pytest.mark.parametrize("interp", ["linear", "none"])
def test_never_reached_and_reached_at_the_smallest_density(interp):
    assert math.isnan(min_density(RHO, COV, 0.61, interp))
    assert math.isnan(min_density(RHO, [0.0, 0.0, 0.0], 0.05, interp))
    assert min_density(RHO, COV, 0.05, interp) == 0.1  # no extrapolation below the sweep
    assert min_density([0.5], [1.0], 1.0, interp) == 0.5


def test_non_monotone_curve_uses_the_first_crossing():
    rho, cov = [0.1, 0.2, 0.3, 0.4], [0.1, 0.5, 0.3, 0.6]
    assert min_density(rho, cov, 0.4) == pytest.approx(0.175)  # first crossing, not the later one at 0.3-0.4
    assert min_density(rho, cov, 0.55) == pytest.approx(0.3 + 0.25 / 0.3 * 0.1)  # after the dip
    assert min_density(rho, cov, 0.4, "none") == 0.2
    # order of the input does not matter
    assert min_density(rho[::-1], cov[::-1], 0.4) == pytest.approx(0.175)


def test_bad_inputs():
    with pytest.raises(ValueError, match="repeat"):
        min_density([0.1, 0.1], [0.1, 0.2], 0.1)
    with pytest.raises(ValueError, match="same length"):
        min_density([0.1, 0.2], [0.1], 0.1)
    with pytest.raises(ConfigError, match="interpolation"):
        min_density(RHO, COV, 0.2, "cubic")


curves = st.lists(st.tuples(st.floats(0, 1), st.floats(0, 0.5)), min_size=1, max_size=8)


@given(curves, st.floats(0.01, 1.0), st.sampled_from(["linear", "none"]))
def test_a_higher_curve_never_needs_more_density(points, target, interp):
    """The property the bound relies on: c_hi >= c_lo pointwise => rho*(c_hi) <= rho*(c_lo)."""
    rho = np.cumsum(np.full(len(points), 0.1))
    lo = np.array([p[0] for p in points])
    hi = np.minimum(1.0, lo + np.array([p[1] for p in points]))
    r_lo, r_hi = min_density(rho, lo, target, interp), min_density(rho, hi, target, interp)
    if not math.isnan(r_lo):
        assert not math.isnan(r_hi) and r_hi <= r_lo + 1e-12
    if not math.isnan(r_hi):
        assert rho[0] <= r_hi <= rho[-1]
    # a larger target never needs less density
    r_more = min_density(rho, lo, min(1.0, target + 0.05), interp)
    if not math.isnan(r_more):
        assert not math.isnan(r_lo) and r_lo <= r_more + 1e-12


# ----------------------------------------------------------------------------------------------
# The modules under the tiny profile (reduced sweeps: seconds on a loaded machine)
# ----------------------------------------------------------------------------------------------

MD_SMALL = ["figure_configs.min_density.t_ev_s=[1.0,0.01]", "figure_configs.min_density.f_max=[0.001,0.1]"]
MU_SMALL = ["figure_configs.mu_sensitivity.mu=[0.5,4.0]"]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    root = tmp_path_factory.mktemp("density_mu")
    paths = [f"paths.data_dir={root / 'data'}", f"paths.figures_dir={root / 'figures'}"]
    md_cfg = md.figure_config("tiny", [*paths, *MD_SMALL])
    mu_cfg = mu.figure_config("tiny", [*paths, *MU_SMALL])
    return {"root": root, "paths": paths, "md_cfg": md_cfg, "md": md.load_or_compute(md_cfg, progress=False),
            "mu_cfg": mu_cfg, "mu": mu.load_or_compute(mu_cfg, progress=False)}


def test_registered_with_the_driver():
    assert FIGURES["min_density"] is md and FIGURES["mu_sensitivity"] is mu


def test_min_density_tables(tiny):
    cfg, df = tiny["md_cfg"], tiny["md"]
    fig = cfg.figure_configs.min_density
    methods = list(fig.methods)
    assert methods[:4] == ["grid", "lp", "rl", "lp_rl"] and float(fig.fov_deg) == 180.0
    n_parts = 2 * 2 * len(cfg.profile.densities)
    assert len(df) == n_parts * (cfg.profile.mc_runs * len(methods) + 2)
    assert set(df.method) == {*methods, "upper_bound", "decay_bound"} and set(df.fov_deg) == {180.0}
    assert set(df.t_ev_s) == {1.0, 0.01} and df.mean_effective_coverage.between(0, 1).all()
    table = md.derived(df, cfg)
    assert len(table) == 2 * 2 * (len(methods) + 2) * len(fig.targets)
    assert (table.reached == table.min_density.notna()).all()
    ok = table[table.reached]
    assert ok.min_density.between(ok.sweep_min, ok.sweep_max).all()
    assert (ok.at_sweep_min == (ok.min_density == ok.sweep_min)).all()
    assert not table.reached.all()  # tiny: the high targets are out of reach; they must be in the table
    # a shorter event window never helps: at f_max = 1e-3 and 10 ms everything is far below 0.5
    assert not table[(table.t_ev_s == 0.01) & (table.f_max == 0.001) & (table.target >= 0.5)].reached.any()


def test_bound_needs_no_more_density_than_any_method(tiny):
    """Checked with the grid-aware bounds (coverage is measured on the profile's grid)."""
    from aiotlib.model.coverage import paper_upper_bound
    from aiotlib.model.geometry import Sensor

    cfg, df = tiny["md_cfg"], tiny["md"]
    h = cfg.profile.resolution_m
    targets = list(cfg.figure_configs.min_density.targets)
    sims = df[~df.method.isin(["upper_bound", "decay_bound"])]
    for (t_ev, f_max), panel in sims.groupby(["t_ev_s", "f_max"]):
        w = int(round(t_ev / 0.001))
        dens = sorted(panel.density.unique())
        ns = [int(panel[panel.density == d].n_devices.iloc[0]) for d in dens]
        paper = [paper_upper_bound([f_max] * n, w, Sensor(180.0, 3.0, 1.0), 20.0, resolution_m=h) for n in ns]
        # the table's decay-aware bound rows are grid-aware already
        decay = df[(df.method == "decay_bound") & (df.t_ev_s == t_ev) & (df.f_max == f_max)]
        decay = decay.set_index("density").mean_effective_coverage.reindex(dens).to_list()
        for bound in (paper, decay):
            for name, g in panel.groupby("method"):
                mean = g.groupby("density").mean_effective_coverage.mean().reindex(dens).to_numpy()
                assert np.all(g.groupby("density").mean_effective_coverage.max().reindex(dens).to_numpy() <= bound)
                for t in targets:
                    for interp in ("linear", "none"):
                        r_m, r_b = min_density(dens, mean, t, interp), min_density(dens, bound, t, interp)
                        if not math.isnan(r_m):
                            assert r_b <= r_m, (t_ev, f_max, name, t, interp)


def test_mu_sensitivity_tables_and_mu_reaches_the_method(tiny):
    cfg, df = tiny["mu_cfg"], tiny["mu"]
    fig = cfg.figure_configs.mu_sensitivity
    runs = cfg.profile.mc_runs
    assert len(df) == (len(fig.methods) * 2 + len(fig.references)) * runs
    learning, refs = df[df.role == "learning"], df[df.role == "reference"]
    assert set(learning.mu) == {0.5, 4.0} and refs.mu.isna().all() and set(refs.method) == set(fig.references)
    assert (df.n_devices == 100).all() and (df.fov_deg == 60).all() and (df.f_max == 0.1).all()
    assert df.mean_effective_coverage.between(0, 1).all()
    assert learning.training_coverage.between(0, 1).all() and refs.training_coverage.isna().all()
    summary = mu.summarise(df)
    assert len(summary) == len(fig.methods) * 2 and (summary["std"] >= 0).all() and (summary["count"] == runs).all()
    # each run its own policy (tiny: 2 runs, min_training_runs 3): training seeds reach the error bars
    assert mu.training_runs(cfg) == min(cfg.profile.mc_runs, 3) == 2
    assert learning.groupby(["method", "mu"]).training_coverage.nunique().eq(2).all()
    m = mu.method(cfg, "rl", 4.0, 20.0)
    assert m.mu == 4.0 and m.episodes == cfg.profile.method_overrides.rl.episodes
    # deterministic: one part recomputed alone gives the same numbers
    again = mu.compute_part(cfg, "lp_rl", 4.0)
    stored = learning[(learning.method == "lp_rl") & (learning.mu == 4.0)]
    np.testing.assert_array_equal(again.mean_effective_coverage.to_numpy(), stored.mean_effective_coverage.to_numpy())


# ----------------------------------------------------------------------------------------------
# Bad configs: refused before any work, naming the parameter
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("figure", "override", "match"), [
    ("min_density", "figure_configs.min_density.targets=[0.5,1.5]", r"figure_configs.min_density.targets.*\(0, 1\]"),
    ("min_density", "figure_configs.min_density.targets=[0.0]", "figure_configs.min_density.targets"),
    ("min_density", "figure_configs.min_density.targets=[0.2,0.2]", "repeats"),
    ("min_density", "figure_configs.min_density.interpolation=cubic", "figure_configs.min_density.interpolation"),
    ("min_density", "+figure_configs.min_density.densities_for_profile.tiny=[-1]",
     "figure_configs.min_density.densities_for_profile.tiny"),
    # the figure's own scenario values are named where they are set, not as scenario.<key>
    ("min_density", "figure_configs.min_density.t_ev_s=[0.0005]", r"^figure_configs\.min_density\.t_ev_s=0\.0005"),
    ("min_density", "figure_configs.min_density.t_ev_s=[0]", r"^figure_configs\.min_density\.t_ev_s=0\.0 must be > 0"),
    ("coverage_vs_density", "figure_configs.coverage_vs_density.fov_deg=[400]",
     r"^figure_configs\.coverage_vs_density\.fov_deg=400\.0 is outside the allowed range \(0, 360\]"),
    ("instantaneous_trace", "figure_configs.instantaneous_trace.n_devices=-3",
     r"^figure_configs\.instantaneous_trace\.n_devices=-3 must be >= 1"),
    ("layouts_time_maps", "figure_configs.layouts_time_maps.f_max=[2]",
     r"^figure_configs\.layouts_time_maps\.f_max=2\.0 is outside the allowed range \(0, 1\]"),
    # a method's setting is named under methods.<m>, or under the profile's method_overrides that set it
    ("coverage_vs_density", "methods.lp.lp_solver=foo", r"^methods\.lp\.lp_solver='foo' must be one of"),
    ("coverage_vs_density", "methods.lp.candidate_spacing_m=0.3", r"^methods\.lp\.candidate_spacing_m=0\.3 does not divide"),
    ("coverage_vs_density", "profile.method_overrides.rl.episodes=3",
     r"^methods\.rl\.batch_episodes=16 exceeds profile\.method_overrides\.rl\.episodes=3"),
    # a key added with + that the figure does not have: a typo, which would only start a recompute
    ("min_density", "+figure_configs.min_density.targetz=[0.5]",
     "figure_configs.min_density.targetz is not a key of figure_configs.min_density; its keys: densities_for_profile"),
    ("min_density", "++profile.mc_runz=2", "profile.mc_runz is not a key of profile"),
    ("mu_sensitivity", "figure_configs.mu_sensitivity.mu=[1.0,-2.0]", r"figure_configs.mu_sensitivity.mu.*> 0"),
    ("mu_sensitivity", "figure_configs.mu_sensitivity.mu=[0.0]", "figure_configs.mu_sensitivity.mu"),
    ("mu_sensitivity", "figure_configs.mu_sensitivity.methods=[grid]", "figure_configs.mu_sensitivity.methods"),
    ("mu_sensitivity", "figure_configs.mu_sensitivity.min_training_runs=0",
     "figure_configs.mu_sensitivity.min_training_runs"),
    ("mu_sensitivity", "figure_configs.mu_sensitivity.scenario.fov_deg=400", "figure_configs.mu_sensitivity.scenario.fov_deg"),
    # a profile's own mu for a learning method would silently replace the figure's axis
    ("mu_sensitivity", "+profile.method_overrides.rl.mu=2",
     "profile.method_overrides.rl.mu would override figure_configs.mu_sensitivity.mu"),
    ("mu_sensitivity", "figure_configs.mu_sensitivity.references=[rl]",
     "figure_configs.mu_sensitivity.references has 'rl'; references are the mu-free starting methods"),
    ("runtime_comparison", "figure_configs.runtime_comparison.method_settings=foo",
     "figure_configs.runtime_comparison.method_settings='foo'; allowed: defaults, profile"),
    ("runtime_comparison", "figure_configs.runtime_comparison.repeats=0",
     "figure_configs.runtime_comparison.repeats=0 must be >= 1"),
])
def test_bad_config_is_refused_before_work(tmp_path, figure, override, match):
    paths = [f"paths.data_dir={tmp_path / 'data'}", f"paths.figures_dir={tmp_path / 'figures'}"]
    with pytest.raises(ConfigError, match=match):
        run(["profile=tiny", *paths, f"figures=[{figure}]", "tables=[]", override])
    assert not (tmp_path / "data").exists()


def test_a_method_override_the_profile_replaces_keeps_the_results_key():
    """Under tiny, whose method_overrides set RL's training resolution, methods.rl.training_resolution_m
    changes nothing the figure runs, so it keys the same results (it started a full recompute); a
    setting the profile leaves alone keys new ones. runtime_comparison with method_settings=defaults
    runs methods.<m> as it is, so there the same override keys new results."""
    from aiotlib.config import compose
    from aiotlib.experiments import coverage_vs_density, runtime_comparison

    base = compose("figures", ["profile=tiny"])
    masked = compose("figures", ["profile=tiny", "methods.rl.training_resolution_m=0.25"])
    effective = compose("figures", ["profile=tiny", "methods.rl.learning_rate=0.1"])
    key = coverage_vs_density.results_store(base).key
    assert coverage_vs_density.results_store(masked).key == key
    assert coverage_vs_density.results_store(effective).key != key
    assert base.figure_configs.runtime_comparison.method_settings == "defaults"
    assert runtime_comparison.results_store(masked).key != runtime_comparison.results_store(base).key
    by_profile = ["profile=tiny", "figure_configs.runtime_comparison.method_settings=profile"]
    assert (runtime_comparison.results_store(compose("figures", [*by_profile, "methods.rl.training_resolution_m=0.25"])).key
            == runtime_comparison.results_store(compose("figures", by_profile)).key)


def test_targets_do_not_change_the_results_key(tiny):
    other = md.figure_config("tiny", [*tiny["paths"], *MD_SMALL, "figure_configs.min_density.targets=[0.5]",
                                      "figure_configs.min_density.interpolation=none"])
    assert md.results_store(other).key == md.results_store(tiny["md_cfg"]).key
    seeded = md.figure_config("tiny", [*tiny["paths"], *MD_SMALL, "seed=1"])
    assert md.results_store(seeded).key != md.results_store(tiny["md_cfg"]).key


# ----------------------------------------------------------------------------------------------
# The notebooks, end to end (papermill; they load what the fixture computed)
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("module", "small"), [(md, MD_SMALL), (mu, MU_SMALL)])
def test_notebook_writes_the_figure(tiny, module, small):
    cfg = tiny[{"min_density": "md_cfg", "mu_sensitivity": "mu_cfg"}[module.FIGURE]]
    overrides = [*tiny["paths"], *small]
    execute_notebook(cfg, module.FIGURE, "tiny", overrides, module.results_store(cfg).key)
    fig_dir = tiny["root"] / "figures"
    for suffix in (".pdf", ".png"):
        assert (fig_dir / f"{module.FIGURE}{suffix}").stat().st_size > 1000
    prov = json.loads((fig_dir / f"{module.FIGURE}.json").read_text())
    assert prov["profile"] == "tiny" and prov["figure"] == module.FIGURE
    assert prov["results_key"].endswith(module.results_store(cfg).key)
    executed = json.loads((fig_dir / "executed" / f"{module.FIGURE}.ipynb").read_text())
    errors = [o for c in executed["cells"] if c["cell_type"] == "code" for o in c.get("outputs", [])
              if o.get("output_type") == "error"]
    assert not errors
    assert executed["metadata"]["kernelspec"]["name"] == "aiot-coverage"
    text = "".join("".join(c["source"]) for c in executed["cells"] if c["cell_type"] == "markdown")
    assert "Reading the figure" in text


def test_the_notebooks_tables_and_findings_of_min_density(tiny):
    """The library functions behind the notebook's tables and numbered lines, checked against the table."""
    from aiotlib.plotting.min_density import density_table, findings, per_panel

    cfg, df = tiny["md_cfg"], tiny["md"]
    table = md.derived(df, cfg)
    shown = density_table(table)
    row = table[table.reached & ~table.at_sweep_min].iloc[0]
    assert shown.loc[(row.t_ev_s, row.f_max, row.target), row.method] == f"{row.min_density:.3g}"
    missed = table[~table.reached].iloc[0]
    assert shown.loc[(missed.t_ev_s, missed.f_max, missed.target), missed.method] == "n.r."
    panels = per_panel(table)
    for (t_ev, f_max, method), g in table.groupby(["t_ev_s", "f_max", "method"]):
        assert panels.loc[(t_ev, f_max), ("reached", method)] == g.reached.sum()
    lines = findings(table, md.summarise(df), cfg)
    methods = list(cfg.figure_configs.min_density.methods)
    reached = table[table.method.isin(methods)].groupby("method").reached.sum()
    assert lines[0] == (f"1. targets reached (of {2 * 2 * len(cfg.figure_configs.min_density.targets)} per method): "
                        + ", ".join(f"{m} {reached[m]}" for m in methods))
    assert [line[:2] for line in lines] == ["1.", "2.", "3.", "4.", "4.", "5.", "6.", "6."]  # 2 t_ev, 2 f_max


def test_the_notebooks_findings_of_mu_sensitivity(tiny):
    from aiotlib.plotting.mu_sensitivity import findings

    df = tiny["mu"]
    summary = mu.summarise(df)
    lines = findings(df, summary)
    for method in ("rl", "lp_rl"):
        g = summary[summary.method == method]
        assert any(line.startswith(f"{method}: mean coverage {g['mean'].min():.3f}-{g['mean'].max():.3f} over mu")
                   for line in lines)
    gap = summary.pivot_table(index="mu", columns="method", values="mean").eval("lp_rl - rl")
    assert f"LP+RL above RL at {int((gap > 0).sum())}/2 mu values" in "\n".join(lines)
    starts = mu.references(df).set_index("method")["mean"]
    assert lines[-1].startswith(f"lp_rl vs its start lp ({starts['lp']:.3f}): ")


# Properties a second manual mutation audit (2026-12-24) found unasserted: each test below fails on
# a plausible bug in the experiments, claims, store, sweep or kernel code that the rest of the suite let through.


def test_a_target_met_exactly_at_a_sweep_point_gives_that_density_exactly():
    """c(1.0) = 0.2 = target: the linear rule gives 1.0, not 1.0000000000000002 (D05: no min(r1, ...));
    never above the first sweep density that reaches the target."""
    from aiotlib.experiments.min_density import min_density

    assert min_density([0.2, 1.0], [0.1, 0.2], 0.2, "linear") == 1.0
    rho, cov = [0.01, 0.02, 0.03, 0.1, 0.2, 0.25, 0.3, 0.4, 0.5, 0.7, 1.0], np.linspace(0.1, 0.7, 11)
    for k in range(1, len(rho)):
        assert min_density(rho, cov, cov[k], "linear") <= rho[k]


def test_derived_follows_the_configured_interpolation():
    """``derived`` reads the figure config's interpolation (D08: always linear)."""
    import pandas as pd
    from omegaconf import OmegaConf

    from aiotlib.experiments import min_density as md

    df = pd.DataFrame({"t_ev_s": 1.0, "f_max": 0.1, "density": [0.1, 0.2, 0.4], "n_devices": [40, 80, 160],
                       "method": "grid", "mean_effective_coverage": [0.1, 0.3, 0.6]})
    for interp, want in (("none", 0.2), ("linear", 0.15)):
        cfg = OmegaConf.create({"figure_configs": {"min_density": {"targets": [0.2], "interpolation": interp}}})
        (row,) = md.derived(df, cfg).itertuples()
        assert row.min_density == pytest.approx(want)


def test_mu_summary_and_references_by_hand():
    """Per (method, mu): mean, sample std (ddof 1: U02), count, and the *training* coverage's mean and
    std (U01: evaluation coverage); the references hold only the reference rows (U03)."""
    import pandas as pd

    from aiotlib.experiments import mu_sensitivity as mu

    df = pd.DataFrame([
        *({"role": "learning", "method": "rl", "mu": 0.5, "run": r, "mean_effective_coverage": v,
           "training_coverage": t} for r, (v, t) in enumerate([(0.6, 0.5), (0.7, 0.55), (0.8, 0.6)])),
        *({"role": "reference", "method": "grid", "mu": np.nan, "run": r, "mean_effective_coverage": v,
           "training_coverage": np.nan} for r, v in enumerate([0.3, 0.4])),
    ])
    (row,) = mu.summarise(df).itertuples()
    assert (row.method, row.mu, row.count) == ("rl", 0.5, 3)
    assert row.mean == pytest.approx(0.7) and row.std == pytest.approx(0.1)
    assert row.training_mean == pytest.approx(0.55) and row.training_std == pytest.approx(0.05)
    refs = mu.references(df)
    assert refs.method.tolist() == ["grid"]
    assert refs["mean"].iloc[0] == pytest.approx(0.35) and refs["std"].iloc[0] == pytest.approx(math.sqrt(0.005))
