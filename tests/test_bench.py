"""``make bench``'s scaling study (paper Sec. IV-E): the cases it times, the fits, the figure and its text.

Timings are never asserted; these tests check what is timed and how it is fitted and reported.
"""

import json
import math

import numpy as np
import pytest

from aiotlib.config import REPO_DIR
from aiotlib.experiments import bench


def test_fitted_exponent_recovers_a_power_law():
    x = np.array([25.0, 100.0, 400.0])
    assert bench.fitted_exponent(x, 3.0 * x**0.7) == pytest.approx(0.7, abs=1e-12)
    assert bench.fitted_exponent(x, np.full(3, 2.0)) == pytest.approx(0.0, abs=1e-12)
    assert math.isnan(bench.fitted_exponent([5.0, 5.0], [1.0, 2.0]))  # one distinct x: no slope


def test_method_scaling_cases_vary_n_and_the_optimisation_grid():
    """Grid is timed vs N only; the LP vs N at its default grid (0.5 m: 1,600 points on 20 x 20 m)
    and vs P through ``method.optimisation_resolution_m`` at N = 100."""
    rows = bench.method_scaling_cases(2, methods=("grid", "lp"), devices=(4, 8), resolutions_m=(2.0, 1.0))
    got = [(r["method"], r["axis"], r["n_devices"], r["points"]) for r in rows]
    assert got == [("grid", "N", 4, None), ("grid", "N", 8, None),
                   ("lp", "N", 4, 1600), ("lp", "N", 8, 1600), ("lp", "P", 100, 100), ("lp", "P", 100, 400)]
    assert all(r["median_s"] > 0 for r in rows)
    assert all(r["repeats"] == (2 if r["median_s"] <= bench.SCALING_SLOW_S else 1) for r in rows)
    assert set(bench.RESOLUTION_KEYS) <= set(bench.PAPER_EXPONENTS) and "grid" not in bench.RESOLUTION_KEYS


def test_a_slow_scaling_point_is_timed_once():
    calls = []
    assert len(bench.timed_unless_slow(lambda: calls.append(1), 3)) == 3 and len(calls) == 3
    assert len(bench.timed_unless_slow(lambda: calls.append(1), 3, slow_s=-1.0)) == 1 and len(calls) == 4


def test_kernel_scaling_cases_are_the_rows_the_plot_reads():
    rows = bench.kernel_scaling_cases(1, devices=(4, 8), resolutions_m=(0.5, 0.25))
    assert [(r["n_devices"], r["resolution_m"], r["points"]) for r in rows] == [
        (4, 0.05, 160_000), (8, 0.05, 160_000), (100, 0.5, 1_600), (100, 0.25, 6_400)]
    series = bench.scaling_series(rows, [])
    assert [n for n, _ in series["N"]["kernel"]] == [4, 8] and [p for p, _ in series["P"]["kernel"]] == [1_600, 6_400]


def synthetic_rows():
    """Method rows with known exponents: LP N^0.1 P^0.6, RL N^0.8 P^0.9, grid N^1."""
    rows = []
    for name, base, e_n, e_p in (("grid", 1e-4, 1.0, None), ("lp", 1.0, 0.1, 0.6), ("rl", 0.9, 0.8, 0.9)):
        rows += [{"method": name, "axis": "N", "n_devices": n, "resolution_m": None if e_p is None else 0.5,
                  "points": None if e_p is None else 1600, "median_s": base * (n / 100) ** e_n, "repeats": 1}
                 for n in (25, 100, 400)]
        if e_p is not None:
            rows += [{"method": name, "axis": "P", "n_devices": 100, "resolution_m": 20 / math.sqrt(p),
                      "points": p, "median_s": base * (p / 1600) ** e_p, "repeats": 1} for p in (400, 1600, 6400)]
    return rows


def test_scaling_plot_fits_each_series_and_the_markdown_reports_them(tmp_path):
    kernel = json.loads((REPO_DIR / "BENCHMARKS.json").read_text())["kernel"]
    fits = bench.scaling_plot(kernel, tmp_path / "scaling", synthetic_rows())
    assert (tmp_path / "scaling.png").stat().st_size > 0 and (tmp_path / "scaling.pdf").stat().st_size > 0
    assert fits["methods"]["lp"] == pytest.approx({"N": 0.1, "P": 0.6})
    assert fits["methods"]["rl"] == pytest.approx({"N": 0.8, "P": 0.9})
    assert fits["methods"]["grid"] == pytest.approx({"N": 1.0})
    kernel_n = sorted((r["n_devices"], r["median_s"]) for r in kernel if r["fov_deg"] == 360 and r["resolution_m"] == 0.05)
    assert fits["exponent_N"] == pytest.approx(bench.fitted_exponent(*np.array(kernel_n).T))

    record = {"kernel": kernel, "methods": synthetic_rows(), "fits": fits, "repeat": 3,
              "reference": {"min_s": 0.0412, "median_s": 0.0655, "calls": 30, "points": 4_000_000},
              "code_version": "0" * 16}
    text = "\n".join(bench.scaling_markdown(record))
    lines = {line.split(" | ")[0]: line for line in text.splitlines() if line.startswith("| ")}
    assert lines["| lp"] == ("| lp | 25: 0.871, 100: 1, 400: 1.15 | 0.10 | 1 | 400: 0.435, 1,600: 1, 6,400: 2.3 | "
                             "0.60 | 1 |")
    assert "| 0.90 | not stated |" in lines["| rl"]  # Sec. IV-E gives RL's cost in N_ep and N only
    assert lines["| grid"].endswith("| 1.00 | 1 | — | — | — (no grid) |")
    assert "min 41 ms, median 66 ms" in text and "not the current" in text  # its own machine reference and code
    older = "\n".join(bench.scaling_markdown(None, {"exponent_N": 0.89, "exponent_P": 0.85}))  # before the study
    assert "N^0.89" in older and "Methods: not measured yet" in older and "| lp |" not in older
    assert "Not measured yet" in "\n".join(bench.scaling_markdown(None))


def test_the_scaling_record_is_kept_and_rendered_into_benchmarks_md(tmp_path, monkeypatch):
    """``bench scaling`` keeps its record and re-renders ``BENCHMARKS.md`` from the last ``make bench``."""
    monkeypatch.setattr(bench, "REPO_DIR", tmp_path)
    (tmp_path / "BENCHMARKS.json").write_text((REPO_DIR / "BENCHMARKS.json").read_text())
    kernel = json.loads((REPO_DIR / "BENCHMARKS.json").read_text())["kernel"]
    fits = bench.scaling_plot(kernel, tmp_path / "scaling", synthetic_rows())
    record = {"kernel": kernel, "methods": synthetic_rows(), "fits": fits, "repeat": 1, "reference": None,
              "code_version": None}
    bench.keep_record(bench.SCALING_RECORD, record)
    rendered = (tmp_path / "BENCHMARKS.md").read_text()
    assert "## Scaling" in rendered and "| lp | 25: 0.871" in rendered and "## Methods on the representative" in rendered


@pytest.mark.parametrize("argv", [["--repeat", "0"], ["--scaling-repeat", "0"], ["scaling", "--repeat", "0"]])
def test_bench_refuses_fewer_than_one_timed_call(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        bench.main(argv)
    assert exc.value.code == 2 and f"{argv[-2]}=0 must be >= 1" in capsys.readouterr().err


CPUINFO = """processor\t: 0
vendor_id\t: GenuineIntel
cpu family\t: 6
model\t\t: 85
model name\t: Intel(R) Xeon(R) Processor @ 2.00GHz
stepping\t: 4

processor\t: 1
model name\t: another CPU
"""


def test_cpu_model_names_the_family_model_and_stepping_of_the_first_processor():
    assert bench.cpu_model(CPUINFO) == "Intel(R) Xeon(R) Processor @ 2.00GHz (family 6, model 85, stepping 4)"
    assert bench.cpu_model("model name\t: Some CPU\n") == "Some CPU"  # no numbers given
    assert bench.cpu_model("") != ""  # no /proc/cpuinfo: platform's answer, or "unknown CPU"


def test_the_machine_reference_names_its_processor_and_a_change_of_host():
    ref = {"min_s": 0.04, "median_s": 0.06, "calls": 15, "points": 4_000_000,
           "simulator_min_s": 0.09, "simulator_median_s": 0.1, "processor": "CPU A"}
    same = bench.merge_references(ref, dict(ref, min_s=0.03, median_s=0.07))
    assert same == dict(ref, min_s=0.03, median_s=0.07, calls=30)
    moved = bench.merge_references(ref, dict(ref, processor="CPU B"))
    assert moved["processor"] == "CPU A, then CPU B"
    assert "processor" not in bench.merge_references(*[{k: v for k, v in ref.items() if k != "processor"}] * 2)
    line = bench.reference_line(same, "Then.")
    assert line.startswith("Machine reference, timed with this record on CPU A: ") and "min 30 ms, median 70 ms" in line
    assert "record on" not in bench.reference_line({k: v for k, v in ref.items() if k != "processor"}, "")


def test_method_rows_carry_the_coverage_of_their_settings_and_the_markdown_shows_it():
    """The methods table: each row timed with its overrides, the paper's time of its method beside it,
    and the coverage its settings reach over one optimisation and run per seed; a record from before
    the coverage was measured renders a dash."""
    coarse = next(r for r in bench.METHOD_ROWS if r[2])  # the former defaults' LP (1 m lattice, FoV / 2)
    assert coarse[1] == "lp" and "method.candidate_spacing_m=1.0" in coarse[2]
    rows, paper = bench.method_cases(1, rows=(("grid", "grid", ()), coarse), coverage_seeds=(0, 1))
    assert [r["method"] for r in rows] == ["grid", coarse[0]]
    assert rows[1]["paper_s"] == paper["lp"] and rows[1]["overrides"] == list(coarse[2])
    for r in rows:
        assert 0.0 <= r["coverage_min"] <= r["coverage_mean"] <= r["coverage_max"] <= 1.0
        assert r["coverage_runs"] == 2 and r["coverage_resolution_m"] == bench.COVERAGE_RESOLUTION_M
    assert rows[1]["coverage_min"] > rows[0]["coverage_max"] * 0.5  # that LP covers (N = 100 at FoV 60)
    data = json.loads((REPO_DIR / "BENCHMARKS.json").read_text())
    text = bench.write_markdown({**data, "methods": rows + [{k: v for k, v in rows[0].items()
                                                             if not k.startswith("coverage")}]})
    methods_section = text.split("## Effective-coverage kernel")[0].splitlines()
    table = [line for line in methods_section if line.startswith(("| grid |", f"| {coarse[0]} |"))]
    assert len(table) == 3
    assert f"{rows[1]['coverage_mean']:.4f} ({rows[1]['coverage_min']:.4f}-" in table[1] and "2 runs, h = 10 cm" in table[1]
    assert table[2].split(" | ")[4] == "—"


def test_kernel_cases_agree_with_the_dense_reference_and_float32_at_a_coarse_grid():
    """``make bench``'s kernel rows at h = 10 cm (all six N x FoV cases, one call each): the kernel
    agrees with the dense P x N reference to 1e-12 and with its float32 arithmetic to 1e-6, the cached
    footprints gave the same bits (checked inside), and the throughput is the boxes' points over the time."""
    rows = bench.kernel_cases(1, [0.1])
    assert [(r["n_devices"], r["fov_deg"]) for r in rows] == [(n, f) for n in (25, 100, 400) for f in (60.0, 360.0)]
    for r in rows:
        assert r["points"] == 40_000 and r["repeats"] == 1
        assert r["dense_max_abs_diff"] < 1e-12 and r["float32_max_abs_diff"] < 1e-6
        assert "cached_median_s" in r and r["point_updates_per_s"] > 0


def _targets(kernel_times, method_rows, sweep):
    """The targets table of :func:`bench.targets_markdown` as {target's first words: (measured, status)}."""
    n, fov, h = bench.TARGET_KERNEL_CASE
    kernel = [] if kernel_times is None else [{"n_devices": n, "fov_deg": fov, "resolution_m": h, **kernel_times},
                                              {"n_devices": 25, "fov_deg": fov, "resolution_m": h, "median_s": 0.01}]
    lines = bench.targets_markdown({"kernel": kernel, "methods": method_rows}, sweep)
    cells = [line.split(" | ") for line in lines if line.startswith("| ") and not line.startswith(("| target", "|---"))]
    return {c[0][2:]: (c[1], c[2][:-2]) for c in cells}


def _row(method, seconds, paper_s=None, coverage=None):
    row = {"method": method, "median_s": seconds, "paper_s": paper_s,
           "speedup_vs_paper": None if paper_s is None else paper_s / seconds}
    return row if coverage is None else {**row, "coverage_mean": coverage}


def test_targets_table_says_met_or_not_from_the_records():
    """Each target of the benchmark issue against hand-made records: the kernel case under 1 s (and
    which of its variants), each paper method 10x faster than the paper, an option (overrides) only at
    its defaults' coverage or better, the paper profile's sweep and driver within 2 h; other kernel
    cases and our own method (no paper time) are not targets."""
    rows = [_row("grid", 0.001, 0.091), _row("lp", 1.0, 1.845, 0.92), _row("lp, coarse", 0.1, 1.845, 0.93),
            _row("lp_rl", 0.2, 2.373, 0.90), _row("lp_rl, coarse LP", 0.2, 2.373, 0.89),
            _row("decay_greedy", 0.5, None, 0.97)]
    sweep = {"profile": "paper", "total_wall_s": 6220.0, "processes": 2}
    t = _targets({"median_s": 2.9, "cached_median_s": 0.95, "float32_median_s": 1.2}, rows, sweep)
    kernel = next(v for k, v in t.items() if k.startswith("coverage kernel, N = 400, FoV 360°, h = 1 cm"))
    assert kernel == ("footprints computed in the call: 2.90 s; cached footprints: 0.95 s; float32, opt-in: 1.20 s",
                      "met with cached footprints only")
    assert t["grid: at least 10× faster than the paper"][1] == "met"
    assert t["lp: at least 10× faster than the paper"] == ("1 s against 1.845 s: 1.8×", "**not met**")
    assert t["lp, coarse (an option): at least 10×, at the defaults' coverage or better"] == (
        "0.1 s against 1.845 s: 18.4×; mean coverage 0.9300 against the defaults' 0.9200", "met")
    assert t["lp_rl: at least 10× faster than the paper"][1] == "met"  # 11.9x
    assert t["lp_rl, coarse LP (an option): at least 10×, at the defaults' coverage or better"][1] == "**not met**"
    assert not any(k.startswith("decay_greedy") for k in t)
    paper = "the paper profile's `make figures` within 2 h on 2 cores"
    assert t[paper] == ("1 h 44 min, sweep and driver, 2 processes (the measured sweep below)", "met")
    assert _targets({"median_s": 0.9}, rows, {**sweep, "total_wall_s": 7300.0})[paper][1] == "**not met**"
    slow = _targets({"median_s": 1.5, "cached_median_s": 1.01}, rows, {**sweep, "profile": "quick"})
    assert next(v for k, v in slow.items() if k.startswith("coverage kernel"))[1] == "**not met**"
    assert slow[paper] == ("no measured paper-profile sweep with its driver recorded", "not measured")
    assert next(v for k, v in _targets(None, rows, None).items() if k.startswith("coverage kernel")) == (
        "not in this record", "not measured")
    both = _targets({"median_s": 0.5, "cached_median_s": 0.4}, rows, None)
    assert next(v for k, v in both.items() if k.startswith("coverage kernel"))[1] == "met"
    # a slower row with overrides (the former defaults) is the reference of its method's row, not a target
    fine = _row("lp, 1 m lattice (the former defaults)", 1.0, 1.845, 0.92)
    target = "lp: at least 10× faster than the paper, at the coverage of our slower settings or better"
    t = _targets(None, [_row("lp", 0.15, 1.845, 0.93), fine], None)
    assert t[target] == ("0.15 s against 1.845 s: 12.3×; mean coverage 0.9300 against 0.9200 "
                         "(1 m lattice (the former defaults), 1 s)", "met")
    assert not any(k.startswith("lp, 1 m") for k in t)
    assert _targets(None, [_row("lp", 0.15, 1.845, 0.91), fine], None)[target][1] == "**not met**"  # lower coverage
    assert _targets(None, [_row("lp", 0.5, 1.845, 0.93), fine], None)[target][1] == "**not met**"  # 3.7x
    assert _targets(None, [_row("lp", 0.15, 1.845), fine], None)[target][1] == "not measured"


def test_committed_benchmarks_md_is_rendered_for_the_current_code():
    """The committed ``BENCHMARKS.md`` is what its records render today: each code line says whether
    its timing is the current code's (after a change of the library: ``make bench-render``)."""
    assert (REPO_DIR / "BENCHMARKS.md").read_text() == bench.render_benchmarks(), \
        "BENCHMARKS.md is stale: run make bench-render"


def test_bench_render_rewrites_the_code_lines_and_needs_a_record(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(bench, "REPO_DIR", tmp_path)
    assert bench.main(["render"]) == 2 and "run make bench first" in capsys.readouterr().err
    data = json.loads((REPO_DIR / "BENCHMARKS.json").read_text())
    (tmp_path / "BENCHMARKS.json").write_text(json.dumps({**data, "code_version": "0123456789abcdef"}))
    assert bench.main(["render"]) == 0
    text = (tmp_path / "BENCHMARKS.md").read_text()
    assert "Measured with code version `0123456789abcdef`, **not the current**" in text
    (tmp_path / "BENCHMARKS.json").write_text(json.dumps({**data, "code_version": bench.code_version()}))
    assert bench.main(["render"]) == 0
    assert f"Measured with the current code (version `{bench.code_version()}`)." in (tmp_path / "BENCHMARKS.md").read_text()


def _cell(setting, fov, f_max, rho, seed, coverage=None, runtime_s=None, method="lp"):
    c = {"method": method, "setting": setting, "fov_deg": fov, "f_max": f_max, "density": rho, "seed": seed,
         "n_devices": round(rho * 400), "candidates": 600, "refused": coverage is None}
    return c if coverage is None else {**c, "coverage": coverage, "runtime_s": runtime_s}


def test_candidate_summary_pairs_the_settings_per_scenario_against_hand_computed_numbers():
    cells = [
        _cell("fine", 60.0, 0.1, 0.25, 0, 0.80, 1.0), _cell("fine", 60.0, 0.1, 0.25, 1, 0.90, 1.0),
        _cell("coarse", 60.0, 0.1, 0.25, 0, 0.86, 0.2), _cell("coarse", 60.0, 0.1, 0.25, 1, 0.88, 0.2),  # +0.02
        _cell("fine", 180.0, 0.01, 0.1, 0, 0.50, 1.0), _cell("coarse", 180.0, 0.01, 0.1, 0, 0.49, 0.5),  # -0.01
        _cell("fine", 60.0, 0.001, 0.05, 0, 0.30, 2.0), _cell("coarse", 60.0, 0.001, 0.05, 0, 0.301, 2.0),
        _cell("fine", 360.0, 0.1, 1.0, 0, 0.99, 1.0), _cell("coarse", 360.0, 0.1, 1.0, 0),  # refused
        _cell("fine", 60.0, 0.1, 0.25, 0, 0.5, 1.0, method="lp_rl"), _cell("coarse", 60.0, 0.1, 0.25, 0, method="lp_rl"),
    ]
    s = bench.candidate_summary(cells)
    lp = s["lp"]
    assert (lp["compared"], lp["refused"], lp["lower"], lp["higher"]) == (3, 1, 1, 1)
    assert lp["mean_change"] == pytest.approx((0.02 - 0.01 + 0.001) / 3)
    assert lp["min_change"] == pytest.approx(-0.01) and lp["max_change"] == pytest.approx(0.02)
    assert lp["median_time_ratio"] == pytest.approx(0.5)
    rep = lp["representative"]
    assert rep["runs"] == 2 and rep["coverage"]["fine"] == pytest.approx(0.85)
    assert rep["coverage"]["coarse"] == pytest.approx(0.87) and rep["runtime_s"]["coarse"] == pytest.approx(0.2)
    assert s["lp_rl"]["compared"] == 0 and s["lp_rl"]["representative"] is None and s["lp_rl"]["mean_change"] is None
    text = "\n".join(bench.candidates_markdown({"summary": s, "seeds": [0, 1], "scenarios": 4, "profile": "quick",
                                                "resolution_m": 0.1, "code_version": "0" * 16}))
    assert "| lp | 3 | 1 | +0.0037 (-0.0100 … +0.0200) | 1 / 1 (margin 0.005) | 0.50 |" in text
    assert "| lp_rl | 0 | 1 | — |" in text and "**not the current**" in text


def test_candidate_study_refuses_too_few_candidates_and_resumes_from_its_partial_file(tmp_path, monkeypatch):
    """A coarse set with M < N is not run; the cells are written as they finish, and a rerun with the
    file computes only what is missing (a torn last line included), with the same numbers."""
    scenarios = [(60.0, 0.1, 0.05), (360.0, 0.1, 1.0)]  # N = 20; N = 400 > the coarse set's 100 disks
    partial = tmp_path / "cells.jsonl"
    first = bench.candidate_study(("lp",), (0,), 0.5, scenarios=scenarios, partial=partial, progress=False)
    assert [(c["setting"], c["refused"]) for c in first["cells"]] == [
        ("fine", False), ("coarse", False), ("fine", False), ("coarse", True)]
    assert first["cells"][3]["candidates"] == 100 and first["cells"][3]["n_devices"] == 400
    assert all(0.0 < c["coverage"] <= 1.0 and c["runtime_s"] > 0 for c in first["cells"] if not c["refused"])
    assert first["summary"]["lp"]["compared"] == 1 and first["summary"]["lp"]["refused"] == 1
    lines = partial.read_text().splitlines()
    assert len(lines) == 4
    partial.write_text("\n".join(lines[:2]) + "\n" + lines[2][:20])  # stopped while writing the third cell
    calls = []
    real = bench.candidate_cell

    def counted(*args, **kwargs):
        calls.append(args[1:5])
        return real(*args, **kwargs)

    monkeypatch.setattr(bench, "candidate_cell", counted)
    again = bench.candidate_study(("lp",), (0,), 0.5, scenarios=scenarios, partial=partial, progress=False)
    assert calls == [("fine", 360.0, 0.1, 1.0), ("coarse", 360.0, 0.1, 1.0)]

    def untimed(cells):
        return [{k: v for k, v in c.items() if k != "runtime_s"} for c in cells]

    assert untimed(again["cells"]) == untimed(first["cells"])


@pytest.mark.parametrize("argv, needle", [
    (["candidates", "--resolution-m", "0.3"], "--resolution-m=0.3 does not divide the region"),
    (["candidates", "--resolution-m", "0"], "--resolution-m=0.0 must be in (0, region_m=20.0]"),
    (["candidates", "--seeds", "0", "-1"], "--seeds: -1 is negative"),
    (["candidates", "--profile", "nope"], "Could not find 'profile/nope'; available: paper, quick, tiny"),
    (["candidates", "--methods", "grid"], "argument --methods: invalid choice: 'grid'"),
    (["budget", "--seeds", "0", "-1"], "--seeds: -1 is negative"),
    (["budget", "--episodes", "-16"], "--episodes: -16 is negative"),
    (["budget", "--objective-runs", "0"], "--objective-runs=0 must be >= 1"),
    (["budget", "--episodes", "16", "20"], "--episodes: 20 is not a multiple of method.batch_episodes=16"),
    (["budget", "--methods", "lp"], "argument --methods: invalid choice: 'lp'"),
])
def test_the_studies_refuse_bad_arguments_before_any_work(argv, needle, tmp_path, monkeypatch, capsys):
    """``bench candidates`` and ``bench budget``: a clear usage error, nothing written."""
    monkeypatch.setattr(bench, "REPO_DIR", tmp_path)
    with pytest.raises(SystemExit) as exc:
        bench.main(argv)
    assert exc.value.code == 2 and needle in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


def _rl_scenario(*overrides):
    from aiotlib.config import compose, method_from, scenario_from

    cfg = compose("optimize", ["method=rl", *overrides])
    scenario = scenario_from(cfg.scenario)
    return scenario, method_from(cfg.method, scenario.region_m)


def test_training_objective_of_switched_off_devices_is_the_discounted_energy_term():
    """Duty cycle 0: no sensing, EffCov = 0 and the energy term is 1 in each of the 3 windows of the
    3 s training horizon, so J = 1 + 0.99 + 0.99^2 by hand."""
    import dataclasses

    from aiotlib.methods import rl

    scenario, method = _rl_scenario("scenario.n_devices=9")
    dep = rl.starting_deployment(scenario, method, np.random.default_rng(0))[0]  # the grid
    off = dataclasses.replace(dep, duty_cycle=np.zeros(dep.n_devices))
    got = bench.training_objective(off, method, scenario, seed=0, runs=2)
    assert got == {"objective": pytest.approx(1 + 0.99 + 0.99**2, abs=1e-12), "objective_coverage": 0.0,
                   "objective_energy": 1.0}


def test_training_objective_equals_the_rl_environments_return_at_the_start_configuration():
    """With certain harvests every request is served and f = 0.1 makes 100 requests per 1 s window
    for any phase, so the episode is deterministic: the objective of a deployment must be the return
    that the RL environment (``run_episodes``) gives the actions that keep every device where it is."""
    from aiotlib.config import evaluation_grid
    from aiotlib.methods import rl

    scenario, method = _rl_scenario("scenario.n_devices=16", "scenario.harvest_probability=1.0",
                                    "scenario.fov_deg=60", "scenario.f_max=0.1")
    start = rl.starting_deployment(scenario, method, np.random.default_rng(0))[0]
    space = rl.action_space(scenario, method)
    grid = evaluation_grid(scenario.region_m, method.training_resolution_m, "r")
    bank = rl.FootprintBank(start, space, scenario, grid)
    n, b = start.n_devices, 3
    stay = int(np.flatnonzero(np.all(space.offsets_m == 0.0, axis=1))[0])
    moves = np.full((b, n), stay)
    orients = np.tile(rl.nearest_index(space.orientations_deg, start.orientation_deg, period=360.0), (b, 1))
    levels = np.tile(rl.nearest_index(space.duty_levels, start.duty_cycle), (b, 1))
    returns, coverage = rl.run_episodes(bank, moves, orients, levels, scenario, method, np.random.default_rng(1))
    got = bench.training_objective(start, method, scenario, seed=0, runs=2)
    assert np.ptp(returns) == 0.0 and 0.0 < coverage[0] < 1.0
    assert got["objective"] == pytest.approx(returns[0], rel=1e-12)
    assert got["objective_coverage"] == pytest.approx(coverage[0], rel=1e-12)


def _budget_cell(method, seed, episodes, coverage, start_key="s", **extra):
    cell = {"method": method, "fov_deg": 60.0, "f_max": 0.1, "seed": seed, "episodes": episodes, "coverage": coverage,
            "objective": 5.0 + coverage, "runtime_s": 1.0 + episodes / 1000, "start_key": start_key}
    if episodes:
        cell.update({"convergence_episode": extra.get("conv"), "first_batch_return": 5.0, "last_batch_return": 5.1,
                     "moved": extra.get("moved", 0), "turned": 0, "lower_duty": 1})
    return cell


def test_budget_summary_pairs_each_budget_with_its_seeds_start_against_hand_computed_numbers():
    cells = [_budget_cell("lp_rl", 0, 0, 0.90), _budget_cell("lp_rl", 1, 0, 0.80),
             _budget_cell("lp_rl", 0, 16, 0.90, conv=None), _budget_cell("lp_rl", 1, 16, 0.84, conv=3, moved=2)]
    rows = bench.budget_summary(cells)["lp_rl"]
    assert [r["episodes"] for r in rows] == [0, 16]
    assert rows[0]["coverage_change"] == 0.0 and rows[0]["coverage"] == pytest.approx(0.85)
    assert rows[1]["coverage_change"] == pytest.approx(0.02) and rows[1]["coverage"] == pytest.approx(0.87)
    assert (rows[1]["min_coverage"], rows[1]["max_coverage"]) == (0.84, 0.90)
    assert rows[1]["convergence_episode"] == 3 and rows[1]["moved"] == 1.0 and rows[1]["objective"] == pytest.approx(5.87)
    text = "\n".join(bench.budget_markdown({"summary": {"lp_rl": rows}, "seeds": [0, 1], "episodes": [0, 16],
                                            "density": 0.25, "resolution_m": 0.1, "objective_runs": 20,
                                            "code_version": "0" * 16}))
    assert "| 60° | 0.1 | 0.8500 | +0.0200 | 5.8500 → 5.8700 |" in text
    assert "| 16 | 0.8700 (0.8400 … 0.9000) | 5.8700 | 5.1000 | 1.016 | 3 | 1.0 / 0.0 / 1.0 |" in text
    with pytest.raises(ValueError, match="did not start from its starting method's deployment"):
        bench.budget_summary([*cells[:2], _budget_cell("lp_rl", 0, 16, 0.9, start_key="other")])
    with pytest.raises(ValueError, match="no start"):
        bench.budget_summary(cells[2:])


def test_budget_study_reads_one_training_at_checkpoints_on_shared_operation_draws():
    """Budget 0 is the grid itself; one gradient step (16 episodes) cannot move the mode past the start's
    logit bonus, so its coverage is the start's on the same draws; every cell started from the grid."""
    record = bench.budget_study(("rl",), (0,), (16, 64), scenarios=((360.0, 0.01),), objective_runs=1, progress=False)
    cells = record["cells"]
    assert [c["episodes"] for c in cells] == [0, 16, 64] and record["episodes"] == [0, 16, 64]
    assert len({c["start_key"] for c in cells}) == 1 and cells[0]["n_devices"] == 100
    assert cells[1]["coverage"] == cells[0]["coverage"] and cells[1]["moved"] == 0
    assert all(0.0 < c["coverage"] <= 1.0 for c in cells)


def test_keep_resumable_study_keeps_the_record_with_a_merged_reference_and_drops_its_cells(tmp_path, monkeypatch):
    """``bench candidates`` and ``bench budget`` both end here: the study gets its cells' file under
    data/bench/ (named by the settings and the code), the record gets the references from before and
    after, and the cells' file goes once the record is kept."""
    monkeypatch.setattr(bench, "REPO_DIR", tmp_path)
    monkeypatch.setattr(bench, "machine_reference",
                        lambda calls=15: {"min_s": 0.05, "median_s": 0.06, "calls": 15, "points": 10})
    seen = []

    def study(partial):
        seen.append(partial)
        partial.parent.mkdir(parents=True, exist_ok=True)
        partial.write_text("{}\n")
        return {"cells": [1]}

    assert bench.keep_resumable_study("x", {"a": 1}, "BENCHMARKS.x.json", study) == 0
    (partial,) = seen
    assert partial.parent == tmp_path / "data" / "bench" and partial.name.startswith("x-") and not partial.exists()
    record = json.loads((tmp_path / "BENCHMARKS.x.json").read_text())
    assert record["cells"] == [1] and record["reference"]["calls"] == 30
    bench.keep_resumable_study("x", {"a": 2}, "BENCHMARKS.x.json", study)
    assert seen[1] != partial  # other settings: another cells' file
