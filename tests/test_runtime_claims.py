"""The runtime figure (paper Fig. "complexity") and the claims check: rules on made-up tables, and end to end."""

import json
import math

import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf

from aiotlib.experiments import claims, runtime_comparison
from aiotlib.experiments.common import figure_config
from aiotlib.experiments.run_figures import execute_notebook

pytestmark = pytest.mark.xdist_group("notebooks")  # one worker runs the kernels, one at a time (conftest.py)

TABLE = OmegaConf.create({"majority": 0.9, "ratio_tolerance": 0.1, "coverage_tolerance": 0.02,
                          "runtime_saving_tolerance": 0.1, "convergence_ratio_tolerance": 0.5,
                          "moderate_target": 0.3, "noticeable_ratio": 0.1})


def coverage_table(means: dict[str, list[float]], runs: int = 4, noise: float = 0.0) -> pd.DataFrame:
    """Scenarios f_max x density, every method's runs at the given means (+- noise)."""
    rows = []
    scen = [(60.0, f, d) for f in (0.001, 0.01) for d in (0.1, 0.5)]
    for s, (fov, f, d) in enumerate(scen):
        for m, values in means.items():
            for r in range(runs):
                rows.append({"fov_deg": fov, "f_max": f, "density": d, "method": m, "run": r,
                             "mean_effective_coverage": values[s] + noise * (-1) ** r})
    return pd.DataFrame(rows)


def by_claim(rows):
    return {c.claim.split(" ")[0] + ("2x" if "2x" in c.claim else "") + c.claim[-12:]: c for c in rows}


def test_coverage_rules_follow_the_numbers():
    good = coverage_table({"grid": [0.2, 0.3, 0.4, 0.5], "lp": [0.1, 0.2, 0.3, 0.4],
                           "rl": [0.4, 0.45, 0.5, 0.6], "lp_rl": [0.45, 0.6, 0.7, 0.8]})
    verdicts = {c.claim: c.verdict for c in claims.coverage_claims(good, TABLE)}
    assert all(v == "reproduced" for v in verdicts.values()), verdicts
    # swap LP+RL below RL everywhere: the "best" claim must fail, the others still hold
    bad = good.copy()
    bad.loc[bad.method == "lp_rl", "mean_effective_coverage"] -= 0.25
    verdicts = {c.claim: c.verdict for c in claims.coverage_claims(bad, TABLE)}
    best = [k for k in verdicts if k.startswith("LP+RL achieves the highest")][0]
    assert verdicts[best] == "not reproduced"
    two_x = [k for k in verdicts if k.startswith("LP+RL reaches up to 2x")][0]
    assert verdicts[two_x] == "not reproduced"  # 0.55 / 0.5 is far from 2x


def test_best_within_error_allows_monte_carlo_noise_only():
    close = coverage_table({"grid": [0.50] * 4, "lp": [0.1] * 4, "rl": [0.3] * 4, "lp_rl": [0.495] * 4}, noise=0.02)
    best = claims.coverage_claims(close, TABLE)[0]
    assert best.verdict == "reproduced"  # 0.005 below with s.e. 0.01: within noise
    far = coverage_table({"grid": [0.50] * 4, "lp": [0.1] * 4, "rl": [0.3] * 4, "lp_rl": [0.40] * 4}, noise=0.02)
    assert claims.coverage_claims(far, TABLE)[0].verdict == "not reproduced"


def test_runtime_rules():
    rows = [{"kind": "runtime", "method": m, "repeat": 0, "runtime_s": t, "convergence_episode": e,
             "convergence_time_s": c} for m, t, e, c in
            (("grid", 0.001, -1, np.nan), ("lp", 0.5, -1, np.nan), ("rl", 10.0, 500, 8.0), ("lp_rl", 1.0, 50, 0.8))]
    paper = {"grid": 0.091, "lp": 1.845, "rl": 21.508, "lp_rl": 2.373}
    out = {c.claim[:20]: c.verdict for c in claims.runtime_claims(pd.DataFrame(rows), TABLE, paper)}
    assert list(out.values()) == ["reproduced", "reproduced", "reproduced", "not comparable"]
    rows[3]["runtime_s"] = 12.0  # the hybrid slower than RL
    out = [c.verdict for c in claims.runtime_claims(pd.DataFrame(rows), TABLE, paper)]
    assert out[0] == "not reproduced" and out[2] == "not reproduced"


@pytest.fixture(scope="module")
def tiny(tmp_path_factory, tiny_results):
    d = tmp_path_factory.mktemp("rt")
    overrides = tiny_results.copy_to(d)
    return figure_config("tiny", overrides), overrides, d


def test_runtime_figure_end_to_end(tiny):
    cfg, overrides, d = tiny
    df = runtime_comparison.load_or_compute(cfg, progress=False)
    summary = runtime_comparison.summarise(df, cfg)
    assert list(summary.method) == list(cfg.figure_configs.runtime_comparison.methods)
    assert (summary.median_s > 0).all() and (summary.repeats == 2).all()
    assert np.isclose(summary.set_index("method").paper_s["lp"], 1.845)
    curves = df[df.kind == "curve"]
    assert set(curves.method) == {"rl", "lp_rl"}
    assert (np.diff(curves[curves.method == "rl"].elapsed_s.to_numpy()) >= 0).all()  # wall time grows
    from aiotlib.plotting.runtime_comparison import plot

    assert plot(df, cfg).axes[1].get_ylabel() == r"Episode return $\sum_w \gamma^w r_w$"
    tti = figure_config("tiny", [*overrides, "methods.rl.reward_step=tti"])  # the label follows the RL config
    assert plot(df, tti).axes[1].get_ylabel() == r"Episode return $\sum_t \gamma^t r_t$"
    key = runtime_comparison.results_store(cfg).key
    execute_notebook(cfg, "runtime_comparison", "tiny", overrides, key)
    assert (d / "figures" / "runtime_comparison.png").stat().st_size > 1000
    executed = json.loads((d / "figures" / "executed" / "runtime_comparison.ipynb").read_text())
    assert not [o for c in executed["cells"] if c["cell_type"] == "code" for o in c.get("outputs", [])
                if o.get("output_type") == "error"]


def test_claims_table_end_to_end(tiny):
    cfg, _, d = tiny
    frame = claims.load_or_compute(cfg, progress=False)
    assert set(frame.verdict) <= {"reproduced", "not reproduced", "not comparable"}
    md = (d / "figures" / "claims.md").read_text()
    assert "| claim | where | paper | ours | rule | verdict |" in md and "89%" in md
    assert len(frame) >= 10 and pd.read_csv(d / "figures" / "claims.csv").shape == frame.shape
    # every source figure's results are named, here all computed by the current code
    sources = md.split("Results used:")[1]
    for name in ("coverage_vs_density", "min_density", "instantaneous_trace", "layouts_time_maps", "mu_sensitivity",
                 "runtime_comparison"):
        assert f"- `{name}`: computed in this checkout" in sources
    assert "other code" not in sources
    from aiotlib.config import code_version  # named by version, so that the page stays true after a change
    assert sources.count(f"(code version `{code_version()}`, the code that wrote this page)") == 6


def test_resolution_claim_flips_with_the_data():
    rows = [{"scenario": s, "method": m, "resolution_m": h, "mean_effective_coverage": v}
            for s, vals in {"A": {"grid": 0.50, "lp": 0.60, "decay_greedy": 0.61},
                            "B": {"grid": 0.9913, "lp": 0.95, "decay_greedy": 0.9915}}.items()
            for m, v in vals.items() for h in (0.1, 0.01)]
    good = pd.DataFrame(rows)
    (claim,) = claims.resolution_claims(good, 0.01)
    assert claim.verdict == "reproduced" and "2 of 2" in claim.ours
    bad = good.copy()
    bad.loc[(bad.scenario == "B") & (bad.method == "decay_greedy") & (bad.resolution_m == 0.01),
            "mean_effective_coverage"] = 0.9912
    (claim,) = claims.resolution_claims(bad, 0.01)
    assert claim.verdict == "not reproduced" and "(B)" in claim.ours and "-0.0001" in claim.ours
    # only the reference resolution counts
    coarse = good.copy()
    coarse.loc[(coarse.method == "decay_greedy") & (coarse.resolution_m == 0.1), "mean_effective_coverage"] = 0.0
    assert claims.resolution_claims(coarse, 0.01)[0].verdict == "reproduced"


def test_claims_config_errors(tiny):
    from aiotlib.errors import ConfigError

    cfg, overrides, _ = tiny
    bad = figure_config("tiny", [*overrides, "table_configs.claims.majority=1.5"])
    with pytest.raises(ConfigError, match="table_configs.claims.majority"):
        claims.validate(bad)


def test_signed_differences_never_print_as_a_signed_zero():
    assert claims.signed(0.0123, 3) == "+0.012"
    assert claims.signed(-0.0001, 4) == "-0.0001"
    assert claims.signed(-3.2e-5, 4) == "-3.2e-05"  # not "-0.0000"
    assert claims.signed(4e-4, 3) == "+4.0e-04"
    assert claims.signed(0.0, 4) == "+0.0000"
    # a miss of our method too small for four decimals still shows its size on the claims page
    rows = [{"scenario": "A", "method": m, "resolution_m": 0.01, "mean_effective_coverage": v}
            for m, v in {"grid": 0.99990, "lp": 0.99995, "decay_greedy": 0.99992}.items()]
    (claim,) = claims.resolution_claims(pd.DataFrame(rows), 0.01)
    assert claim.verdict == "not reproduced" and "smallest margin -3.0e-05" in claim.ours


def derived_min_density(density: dict[str, list[float]], t_ev_s: float = 1.0, f_max: float = 0.001,
                        targets=(0.1, 0.3, 0.5), sweep_min: float = 0.01) -> pd.DataFrame:
    """Rows of ``min_density.derived`` for one (t_ev, f_max): per method, its density per target (nan: not reached)."""
    return pd.DataFrame([{"t_ev_s": t_ev_s, "f_max": f_max, "method": m, "target": t, "min_density": d,
                          "reached": not np.isnan(d), "at_sweep_min": bool(np.isclose(d, sweep_min)),
                          "sweep_min": sweep_min, "sweep_max": 1.0}
                         for m, ds in density.items() for t, d in zip(targets, ds)])


def test_separation_rule_needs_the_learned_methods_lowest_and_the_grid_noticeably_above():
    good = derived_min_density({"grid": [0.1, 0.3, 0.6], "lp": [0.1, 0.4, np.nan], "rl": [0.1, 0.25, 0.5],
                                "lp_rl": [0.1, 0.2, 0.45]})
    (claim,) = claims.separation_claims(good, TABLE)
    assert claim.verdict == "reproduced" and "of 2 (t_ev, target >= 0.3) cells" in claim.ours  # 0.1 is not moderate
    close = good.copy()  # the grid only 5 % above LP+RL at 0.5: not "noticeably"
    close.loc[(close.method == "grid") & (close.target == 0.5), "min_density"] = 0.47
    (claim,) = claims.separation_claims(close, TABLE)
    assert claim.verdict == "not reproduced" and "above them in 50%" in claim.ours
    unreached = good.copy()  # LP+RL and RL never reach 0.5: the grid is lowest there
    unreached.loc[unreached.method.isin(["rl", "lp_rl"]) & (unreached.target == 0.5), ["min_density", "reached"]] = (
        np.nan, False)
    assert claims.separation_claims(unreached, TABLE)[0].verdict == "not reproduced"


def test_saturation_rule_counts_methods_at_the_smallest_density():
    frames = [derived_min_density({"grid": [0.01, 0.2], "lp": [0.05, 0.3], "rl": [0.01, 0.2], "lp_rl": [0.01, 0.1]},
                                  f_max=f, targets=(0.1, 0.3)) for f in (0.01, 0.1)]
    (claim,) = claims.saturation_claims(pd.concat(frames), TABLE)
    assert claim.verdict == "reproduced" and "f_max 0.01: 3 at 10%" in claim.ours  # 0.3 is above 10 %
    frames[1].loc[frames[1].method == "rl", "min_density"] = 0.02
    frames[1]["at_sweep_min"] = np.isclose(frames[1].min_density, 0.01)
    assert claims.saturation_claims(pd.concat(frames), TABLE)[0].verdict == "not reproduced"  # 2 of 4 is no majority


def test_bound_near_ten_percent_is_its_own_claim(monkeypatch):
    rows = [{"method": m, "f_max": 0.001, "t_ev_s": 0.01, "density": d, "fov_deg": 180.0, "run": 0,
             "mean_effective_coverage": v}
            for d in (0.5, 1.0) for m, v in (("grid", 0.02), ("lp", 0.02), ("rl", 0.03), ("lp_rl", 0.03),
                                              ("upper_bound", 0.11 * d))]
    cfg = OmegaConf.create({})
    from aiotlib.experiments import min_density

    # no target reached anywhere: only the two coverage-level claims of the t_ev = 10 ms cell are made
    monkeypatch.setattr(min_density, "derived",
                        lambda results, cfg: derived_min_density({m: [np.nan] * 3 for m in claims.PAPER_METHODS}))

    def verdicts(df):
        return {c.claim: c.verdict for c in claims.min_density_claims(df, TABLE, cfg)}
    out = verdicts(pd.DataFrame(rows))
    methods = [k for k in out if "1-5 %" in k][0]
    bound = [k for k in out if "upper bound can reach about 10 %" in k][0]
    assert out[methods] == "reproduced" and out[bound] == "reproduced"  # 11 % is within 10 % +- 2 points
    high = pd.DataFrame(rows).replace({"mean_effective_coverage": {0.11: 0.141}})
    out = verdicts(high)
    assert out[methods] == "reproduced" and out[bound] == "not reproduced"


def test_mu_error_bar_rule_follows_the_slope_of_the_standard_deviation():
    def table(stds):
        return pd.DataFrame([{"role": "learning", "method": m, "mu": mu, "run": r, "training_coverage": 0.5,
                              "mean_effective_coverage": base + s * (-1) ** r}
                             for m, base in (("rl", 0.63), ("lp_rl", 0.70)) for mu, s in zip((0.5, 1.0, 2.0), stds)
                             for r in range(4)])
    grow = {c.claim[:40]: c.verdict for c in claims.mu_claims(table([0.01, 0.02, 0.03]), TABLE)}
    shrink = {c.claim[:40]: c.verdict for c in claims.mu_claims(table([0.03, 0.02, 0.01]), TABLE)}
    key = [k for k in grow if "error bars" in k][0]
    assert grow[key] == "reproduced" and shrink[key] == "not reproduced"
    # deployments that do not move: the same coverage in every run and at every mu; rounding is no trend
    flat = table([0.0, 0.0, 0.0])
    flat.loc[flat.method == "rl", "mean_effective_coverage"] += np.array([0, 2e-16, 4e-16, 0] * 3)
    still = {c.claim[:40]: c.verdict for c in claims.mu_claims(flat, TABLE)}
    assert still[key] == "not reproduced"
    assert all(v == "not reproduced" for k, v in still.items() if "sensitive" in k or "tends to decrease" in k)


def test_trace_peak_rules():
    def trace(shapes):
        return pd.DataFrame([{"method": m, "run": r, "tti": t, "coverage": v, "active_devices": 1,
                              "mean_effective_coverage": 0.5}
                             for m, values in shapes.items() for r in range(2) for t, v in enumerate(values)])
    flat, peaky = [0.02, 0.02, 0.02, 0.02], [0.01, 0.01, 0.01, 0.05]
    out = {c.claim: c for c in claims.trace_claims(trace({"grid": flat, "lp": flat, "rl": peaky, "lp_rl": peaky}), TABLE)}
    flatter = [c for k, c in out.items() if "flatter" in k][0]
    smaller = [c for k, c in out.items() if "considerably smaller" in k][0]
    assert flatter.verdict == "reproduced" and "rl 2.50" in flatter.ours and "grid 1.00" in flatter.ours
    assert smaller.verdict == "reproduced"  # peaks 0.05 against 0.02
    low_peaks = [0.001, 0.001, 0.001, 0.021]  # still peaked, but its peak only 5 % above the flat 0.02
    out = {c.claim: c.verdict for c in claims.trace_claims(trace({"grid": flat, "lp": flat, "rl": low_peaks,
                                                                   "lp_rl": low_peaks}), TABLE)}
    assert [v for k, v in out.items() if "flatter" in k] == ["reproduced"]
    assert [v for k, v in out.items() if "considerably smaller" in k] == ["not reproduced"]


def test_blind_region_rule_needs_lp_rl_lowest_at_every_f_max():
    def maps(blind_share):
        rows = []
        for f, shares in blind_share.items():
            for m, share in shares.items():
                rows.append({"kind": "run", "f_max": f, "method": m, "run": 0, "mean_effective_coverage": 0.5})
                rows.append({"kind": "device", "f_max": f, "method": m, "duty_cycle": f})
                n_blind = int(round(share * 10))
                rows += [{"kind": "map", "f_max": f, "method": m, "coverage": 0.0 if i < n_blind else 0.9}
                         for i in range(10)]
        return pd.DataFrame(rows)
    good = {0.01: {"grid": 0.3, "lp": 0.2, "rl": 0.3, "lp_rl": 0.1}, 0.1: {"grid": 0.3, "lp": 0.2, "rl": 0.2, "lp_rl": 0.0}}
    (claim,) = claims.layout_claims(maps(good), TABLE)
    assert claim.verdict == "reproduced" and "lp_rl 10.0%" in claim.ours
    good[0.1]["lp"] = 0.0  # a tie is not fewer
    assert claims.layout_claims(maps(good), TABLE)[0].verdict == "not reproduced"


def test_longer_window_rule_asks_for_substantially_less_density(monkeypatch):
    from aiotlib.experiments import min_density

    def verdict_for(long_density):
        rows = pd.concat([derived_min_density({m: [0.5, 0.8, np.nan] for m in claims.PAPER_METHODS}, t_ev_s=0.01),
                          derived_min_density({m: [long_density, 0.4, np.nan] for m in claims.PAPER_METHODS})])
        monkeypatch.setattr(min_density, "derived", lambda results, cfg: rows)
        empty = pd.DataFrame(columns=["method", "f_max", "t_ev_s", "density", "mean_effective_coverage"])
        (claim,) = [c for c in claims.min_density_claims(empty, TABLE, OmegaConf.create({}))
                    if c.claim.startswith("A longer event window")]
        return claim
    assert verdict_for(0.1).verdict == "reproduced"
    same = verdict_for(0.48)  # 4 % less for one target of two: not "substantially"
    assert same.verdict == "not reproduced" and "for 50% of the 8" in same.ours


def test_our_method_claim_names_each_scenario_it_loses():
    """The rows this project adds: ours at least the best of the paper's four in every scenario
    (within 2 s.e.), with the scenarios where it is not named and their gap, and ours faster than LP+RL."""
    best = [0.50, 0.60, 0.70, 0.80]
    table = coverage_table({"grid": [0.40] * 4, "lp": best, "rl": [0.45] * 4, "lp_rl": [0.55] * 4,
                            "decay_greedy": [0.55, 0.70, 0.75, 0.90]}, noise=0.001)
    runtime = pd.DataFrame({"kind": ["runtime"] * 4, "method": ["decay_greedy", "decay_greedy", "lp_rl", "lp_rl"],
                            "runtime_s": [0.5, 0.7, 2.0, 1.8]})
    first, faster = claims.ours_claims(table, runtime, TABLE)
    assert first.verdict == "reproduced" and "in 100% of 4 scenarios" in first.ours and "below it" not in first.ours
    assert faster.verdict == "reproduced" and faster.ours == "0.600 s vs 1.900 s"
    worse = coverage_table({"grid": [0.40] * 4, "lp": best, "rl": [0.45] * 4, "lp_rl": [0.55] * 4,
                            "decay_greedy": [0.55, 0.50, 0.75, 0.90]}, noise=0.001)
    first, _ = claims.ours_claims(worse, runtime, TABLE)
    assert first.verdict == "not reproduced" and "in 75% of 4 scenarios" in first.ours
    assert first.ours.endswith("; below it in f_max 0.001, ρ 0.5: -0.100")  # FoV is one value: not named
    assert "smallest -0.100" in first.ours
    slow = runtime.assign(runtime_s=[3.0, 3.0, 2.0, 1.8])
    assert claims.ours_claims(table, slow, TABLE)[1].verdict == "not reproduced"


def test_the_runtime_notebooks_findings_word_the_saving_as_the_paper_does():
    import pandas as pd

    from aiotlib.plotting.runtime_comparison import findings, saving_text

    assert saving_text(0.89) == "89 % less" and saving_text(-1.06) == "106 % more" and saving_text(0.0) == "0 % less"
    summary = pd.DataFrame({"method": ["grid", "rl", "lp_rl"], "median_s": [1e-4, 1.0, 2.5], "paper_s": [0.091, 21.508, 2.373],
                            "convergence_episode": [float("nan"), 600.0, 400.0], "episodes": [float("nan"), 960.0, 960.0]})
    assert findings(summary) == ["LP+RL total time vs RL: 150 % more here (paper: 89 % less)",
                                 "eq. (16) convergence episode: RL 600, LP+RL 400 of 960 episodes"]
    assert findings(summary[summary.method != "lp_rl"]) == []


# Properties a second manual mutation audit (2026-12-24) found unasserted: each test below fails on
# a plausible bug in the experiments, claims, store, sweep or kernel code that the rest of the suite let through.


def test_scenario_means_standard_error_is_std_over_root_n_and_two_se_decide():
    """se = sample std / sqrt(runs), by hand; "best within 2 s.e." accepts a gap of 1.5 s.e. and
    refuses one of 3 s.e. Kills: se without / sqrt(n) (C02); one s.e. instead of two (C01)."""
    import pandas as pd
    from omegaconf import OmegaConf

    from aiotlib.experiments import claims

    def table(lp_rl_mean):
        rows = []
        for m, mean in (("grid", 0.5), ("lp", 0.1), ("rl", 0.3), ("lp_rl", lp_rl_mean)):
            for r in range(4):
                rows.append({"fov_deg": 60.0, "f_max": 0.1, "density": 0.5, "method": m, "run": r,
                             "mean_effective_coverage": mean + 0.02 * (-1) ** r})
        return pd.DataFrame(rows)

    means = claims.scenario_means(table(0.5))
    se = 0.02 * math.sqrt(4 / 3) / 2  # std (ddof 1) of +-0.02 over 4 runs, over sqrt(4)
    assert means[("se", "grid")].iloc[0] == pytest.approx(se, rel=1e-9)
    assert means[("mean", "lp_rl")].iloc[0] == pytest.approx(0.5)
    diff_se = math.hypot(se, se)
    t = OmegaConf.create(TABLE)
    within = claims.coverage_claims(table(0.5 - 1.5 * diff_se), t)[0]
    outside = claims.coverage_claims(table(0.5 - 3.0 * diff_se), t)[0]
    assert within.claim.startswith("LP+RL achieves the highest") and within.verdict == "reproduced"
    assert outside.verdict == "not reproduced"


def test_rl_above_grid_needs_a_margin_and_lp_lowest_needs_strictly_lower():
    """RL tied with the grid is not "RL outperforms the grid" (C03: the fraction taken from "grid not
    above RL"); LP tied with the grid is not "LP lowest" (C04: <= instead of <)."""
    import pandas as pd
    from omegaconf import OmegaConf

    from aiotlib.experiments import claims

    rows = []
    for f in (0.001, 0.01):
        for d in (0.1, 0.5):
            for m, v in (("grid", 0.3), ("lp", 0.3), ("rl", 0.3), ("lp_rl", 0.6)):
                for r in range(2):
                    rows.append({"fov_deg": 60.0, "f_max": f, "density": d, "method": m, "run": r,
                                 "mean_effective_coverage": v})
    out = {c.claim: c.verdict for c in claims.coverage_claims(pd.DataFrame(rows), OmegaConf.create(TABLE))}
    assert out["RL outperforms the grid benchmark"] == "not reproduced"
    assert out["LP yields the lowest effective coverage at f_max = 1e-3"] == "not reproduced"


def test_runtime_claims_use_medians_and_the_convergence_time_ratio():
    """Three repeats with one outlier each: the medians decide, not the means (C07 runtime, C09
    convergence time), and the 10x is the ratio of convergence *times*, which here is 10 while the
    episodes differ by 1.25x (C10)."""
    import pandas as pd
    from omegaconf import OmegaConf

    from aiotlib.experiments import claims

    spec = {"grid": ([0.001] * 3, [-1] * 3, [np.nan] * 3), "lp": ([0.5] * 3, [-1] * 3, [np.nan] * 3),
            "rl": ([10.0] * 3, [500] * 3, [8.0] * 3), "lp_rl": ([1.0, 1.0, 30.0], [400] * 3, [0.8, 0.8, 20.0])}
    rows = [{"kind": "runtime", "method": m, "repeat": r, "runtime_s": t[r], "convergence_episode": e[r],
             "convergence_time_s": c[r]} for m, (t, e, c) in spec.items() for r in range(3)]
    paper = {"grid": 0.091, "lp": 1.845, "rl": 21.508, "lp_rl": 2.373}
    out = claims.runtime_claims(pd.DataFrame(rows), OmegaConf.create(TABLE), paper)
    saving, converge, order = out[0], out[1], out[2]
    assert saving.verdict == "reproduced"  # medians 1 s vs 10 s: 90 % less
    assert converge.verdict == "reproduced" and "10.00x" in converge.ours  # 8 s / 0.8 s
    assert order.verdict == "reproduced"


def min_density_rows(density: dict[str, list[float]]) -> pd.DataFrame:
    """``min_density.derived``'s table at t_ev = 1 s, f_max = 1e-3, targets 0.1, 0.3, 0.5: each method's
    minimum density per target (NaN: not reached)."""
    return pd.DataFrame([{"t_ev_s": 1.0, "f_max": 0.001, "method": m, "target": t, "min_density": d,
                          "reached": not np.isnan(d), "at_sweep_min": False, "sweep_min": 0.01, "sweep_max": 1.0}
                         for m, ds in density.items() for t, d in zip((0.1, 0.3, 0.5), ds)])


def test_lp_weakest_claim_needs_lp_alone_with_the_most_unreached_targets(monkeypatch):
    """LP tied with the grid on unreached targets is not "LP is the weakest" (C11: "lp in worst")."""
    import pandas as pd
    from omegaconf import OmegaConf

    from aiotlib.experiments import claims, min_density

    empty = pd.DataFrame(columns=["method", "f_max", "t_ev_s", "density", "mean_effective_coverage"])

    def verdict(density):
        monkeypatch.setattr(min_density, "derived", lambda results, cfg: min_density_rows(density))
        (c,) = [c for c in claims.min_density_claims(empty, OmegaConf.create(TABLE), OmegaConf.create({}))
                if c.claim.startswith("At f_max = 1e-3, LP is the weakest")]
        return c.verdict
    learned = [0.1, 0.2, 0.3]
    assert verdict({"grid": [0.1, 0.3, np.nan], "lp": [0.1, np.nan, np.nan], "rl": learned, "lp_rl": learned}) == \
        "reproduced"
    assert verdict({"grid": [0.1, np.nan, np.nan], "lp": [0.1, np.nan, np.nan], "rl": learned, "lp_rl": learned}) == \
        "not reproduced"


def test_one_to_five_percent_claim_reads_the_largest_density(monkeypatch):
    """The methods at 2 % at the smallest density but 10 % at the largest: not "1-5 %" (C12: the
    smallest density read)."""
    import pandas as pd
    from omegaconf import OmegaConf

    from aiotlib.experiments import claims, min_density

    rows = [{"method": m, "f_max": 0.001, "t_ev_s": 0.01, "density": d, "fov_deg": 180.0, "run": 0,
             "mean_effective_coverage": v}
            for d, level in ((0.5, 0.02), (1.0, 0.10))
            for m, v in (("grid", level), ("lp", level), ("rl", level), ("lp_rl", level), ("upper_bound", 0.1))]
    monkeypatch.setattr(min_density, "derived", lambda results, cfg: pd.DataFrame(
        [{"t_ev_s": 1.0, "f_max": 0.001, "method": m, "target": 0.5, "min_density": np.nan, "reached": False,
          "at_sweep_min": False, "sweep_min": 0.5, "sweep_max": 1.0} for m in claims.PAPER_METHODS]))
    out = {c.claim: c.verdict for c in claims.min_density_claims(pd.DataFrame(rows), OmegaConf.create(TABLE),
                                                                   OmegaConf.create({}))}
    (key,) = [k for k in out if "1-5 %" in k]
    assert out[key] == "not reproduced"


def test_separation_rule_counts_a_tie_as_lowest_and_compares_the_grid_itself():
    """LP+RL tied with LP is still "lowest" (C14: strict <); the grid noticeably above while LP is
    close to LP+RL still holds, the rule names the grid (C15: min of grid and LP compared)."""
    import pandas as pd
    from omegaconf import OmegaConf

    from aiotlib.experiments import claims

    t = OmegaConf.create(TABLE)
    tie = min_density_rows({"grid": [0.1, 0.3, 0.6], "lp": [0.1, 0.2, np.nan], "rl": [0.1, 0.25, 0.5],
                   "lp_rl": [0.1, 0.2, 0.45]})
    assert claims.separation_claims(tie, t)[0].verdict == "reproduced"
    lp_close = min_density_rows({"grid": [0.1, 0.3, 0.6], "lp": [0.1, 0.4, 0.46], "rl": [0.1, 0.25, 0.5],
                        "lp_rl": [0.1, 0.2, 0.45]})
    assert claims.separation_claims(lp_close, t)[0].verdict == "reproduced"


def test_mu_range_and_every_mu_rules():
    """LP+RL's range 0.66-0.74 is outside 0.69-0.71 +- 0.02 although its mean over mu is 0.70 (C20:
    mean instead of min and max); LP+RL below RL at 1 of 10 mu values is not "above at every mu"
    (C21: the majority rule instead)."""
    import pandas as pd
    from omegaconf import OmegaConf

    from aiotlib.experiments import claims

    mus = [0.25 * 2**i for i in range(10)]
    lp_rl = [0.66, 0.74] + [0.70] * 8
    rl = [0.63] * 9 + [0.75]  # above LP+RL at the last mu only
    rows = [{"role": "learning", "method": m, "mu": mu, "run": r, "training_coverage": 0.5,
             "mean_effective_coverage": v} for m, vals in (("lp_rl", lp_rl), ("rl", rl))
            for mu, v in zip(mus, vals) for r in range(2)]
    out = {c.claim: c.verdict for c in claims.mu_claims(pd.DataFrame(rows), OmegaConf.create(TABLE))}
    assert out["LP+RL's coverage stays within 0.69-0.71 over the range of mu"] == "not reproduced"
    assert out["LP+RL attains higher coverage than RL for every mu"] == "not reproduced"


def test_trace_rules_need_rl_second_and_compare_extremes():
    """LP+RL first but the grid second: not "LP+RL > RL > {LP, grid}" (C23: only the first checked).
    Peak-to-mean ratios rl 3.0, lp_rl 1.2 against grid 1.0, lp 1.5: the learned pair is not above
    *both* static ones although its mean is (C24: means compared). Peaks 0.05 for RL and LP+RL against
    grid 0.02 and LP 0.05: not 10 % above both (C25: the static minimum compared)."""
    import pandas as pd
    from omegaconf import OmegaConf

    from aiotlib.experiments import claims

    def trace(shapes):
        return pd.DataFrame([{"method": m, "run": r, "tti": t, "coverage": v, "active_devices": 1,
                              "mean_effective_coverage": 0.5}
                             for m, values in shapes.items() for r in range(2) for t, v in enumerate(values)])

    def peaked(ratio, a=0.01):  # three TTIs at a, one at b: peak / mean = ratio
        return [a, a, a, 3 * a * ratio / (4 - ratio)]
    t = OmegaConf.create(TABLE)
    out = {c.claim: c.verdict for c in claims.trace_claims(
        trace({"grid": [0.4] * 4, "lp": [0.2] * 4, "rl": [0.3] * 4, "lp_rl": [0.5] * 4}), t)}
    assert out["LP+RL attains the highest instantaneous coverage, followed by RL; LP and grid much lower"] == \
        "not reproduced"
    out = {c.claim: c.verdict for c in claims.trace_claims(
        trace({"grid": peaked(1.0), "lp": peaked(1.5), "rl": peaked(3.0), "lp_rl": peaked(1.2)}), t)}
    assert out["RL and LP+RL show peaks of coverage, grid and LP flatter trajectories"] == "not reproduced"
    peaks = {"grid": [0.02] * 4, "lp": [0.01, 0.01, 0.01, 0.05], "rl": [0.01, 0.01, 0.01, 0.05],
             "lp_rl": [0.01, 0.01, 0.01, 0.05]}
    out = {c.claim: c.verdict for c in claims.trace_claims(trace(peaks), t)}
    assert out["Grid and LP reach considerably smaller peaks of coverage than RL and LP+RL"] == "not reproduced"


def test_bound_claims_by_hand():
    """A method above the decay-aware bound in one scenario fails "our bound holds" even though the
    methods' mean is below it (C27: mean instead of max); equal bounds are not "tighter" (C31: <=)."""
    import pandas as pd

    from aiotlib.experiments import claims

    def table(decay, upper, sims):
        rows = [{"fov_deg": 60.0, "f_max": 0.1, "density": 0.5, "method": m, "run": 0, "mean_effective_coverage": v}
                for m, v in (("decay_bound", decay), ("upper_bound", upper), *sims.items())]
        return pd.DataFrame(rows)
    holds, tighter = claims.bound_claims(table(0.5, 0.6, {"grid": 0.55, "lp": 0.3}))
    assert holds.verdict == "not reproduced" and tighter.verdict == "reproduced"
    holds, tighter = claims.bound_claims(table(0.6, 0.6, {"grid": 0.55, "lp": 0.3}))
    assert holds.verdict == "reproduced" and tighter.verdict == "not reproduced"


def test_our_method_claims_every_scenario_and_median_runtime():
    """Ours below the best in 1 of 10 scenarios: not "in every scenario" (C28: the 90 % majority);
    ours 0.5, 0.5, 10 s against LP+RL's 2 s: faster by the median (C29: mean)."""
    import pandas as pd
    from omegaconf import OmegaConf

    from aiotlib.experiments import claims

    rows = []
    for s in range(10):
        for m, v in (("grid", 0.4), ("lp", 0.5), ("rl", 0.45), ("lp_rl", 0.55), ("decay_greedy", 0.3 if s == 0 else 0.7)):
            for r in range(2):
                rows.append({"fov_deg": 60.0, "f_max": 0.1, "density": 0.1 * (s + 1), "method": m, "run": r,
                             "mean_effective_coverage": v})
    runtime = pd.DataFrame({"kind": ["runtime"] * 6, "method": ["decay_greedy"] * 3 + ["lp_rl"] * 3,
                            "runtime_s": [0.5, 0.5, 10.0, 2.0, 2.0, 2.0]})
    every, faster = claims.ours_claims(pd.DataFrame(rows), runtime, OmegaConf.create(TABLE))
    assert every.verdict == "not reproduced" and "in 90% of 10 scenarios" in every.ours
    assert faster.verdict == "reproduced" and faster.ours == "0.500 s vs 2.000 s"


def test_resolution_claim_counts_a_tie_as_at_least_the_best():
    """Ours equal to the best at the reference resolution is "at least the best" (C30: > 0)."""
    import pandas as pd

    from aiotlib.experiments import claims

    rows = [{"scenario": "A", "method": m, "resolution_m": 0.01, "mean_effective_coverage": v}
            for m, v in {"grid": 0.5, "lp": 0.6, "decay_greedy": 0.6}.items()]
    (claim,) = claims.resolution_claims(pd.DataFrame(rows), 0.01)
    assert claim.verdict == "reproduced" and "1 of 1" in claim.ours


def test_runtime_summary_medians_ratio_and_converged_repeats_by_hand():
    """Median (not mean: R01), the paper's time over ours (R02), and the convergence episode's median
    over the repeats that converged only (R03: -1 counted)."""
    import pandas as pd
    from omegaconf import OmegaConf

    from aiotlib.experiments import runtime_comparison

    cfg = OmegaConf.create({"figure_configs": {"runtime_comparison": {
        "methods": ["grid", "rl"], "paper_runtime_s": {"grid": 0.091, "rl": 21.508}}}})
    rows = [{"kind": "runtime", "method": "grid", "repeat": r, "runtime_s": t} for r, t in enumerate([1.0, 2.0, 30.0])]
    rows += [{"kind": "runtime", "method": "rl", "repeat": r, "runtime_s": t, "convergence_episode": e,
              "convergence_time_s": c, "episodes": 960}
             for r, (t, e, c) in enumerate([(10.0, 100, 1.0), (20.0, -1, np.nan), (30.0, 300, 3.0)])]
    rows += [{"kind": "curve", "method": "rl", "repeat": 0, "episode": 0, "episode_return": 1.0, "elapsed_s": 99.0}]
    s = runtime_comparison.summarise(pd.DataFrame(rows), cfg).set_index("method")
    assert s.loc["grid", "median_s"] == 2.0 and s.loc["grid", "repeats"] == 3
    assert s.loc["grid", "paper_over_ours"] == pytest.approx(0.091 / 2.0)
    assert s.loc["rl", "median_s"] == 20.0 and s.loc["rl", "paper_over_ours"] == pytest.approx(21.508 / 20.0)
    assert s.loc["rl", "convergence_episode"] == 200.0 and s.loc["rl", "convergence_time_s"] == 2.0
