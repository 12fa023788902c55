"""Committed results: replotting without the sweep, and a plain message when they are stale."""

import json
from pathlib import Path

import pandas as pd
import pytest

from aiotlib.config import REPO_DIR, compose
from aiotlib.errors import ConfigError
from aiotlib.experiments import coverage_vs_density as exp
from aiotlib.experiments.common import results_source, results_store
from aiotlib.experiments.run_figures import run
from aiotlib.experiments.store import commit_results, find_committed, stale_reasons

SMALL = ["profile=tiny", "figure_configs.coverage_vs_density.fov_deg=[60]",
         "figure_configs.coverage_vs_density.f_max=[0.1]", "figure_configs.coverage_vs_density.methods=[grid]"]


def paths(root):
    return [f"paths.data_dir={root / 'data'}", f"paths.figures_dir={root / 'figures'}",
            f"paths.committed_dir={root / 'committed'}"]


def must_not_compute(*_):
    raise AssertionError("a committed table was recomputed")


def test_committed_results_replot_without_computing(tmp_path, monkeypatch):
    src = tmp_path / "src"
    assert run([*SMALL, *paths(src), "figures=[coverage_vs_density]", "tables=[]", "commit_results=true"],
               execute_notebooks=False)
    cfg = compose("figures", [*SMALL, *paths(src)])
    committed = src / "committed" / "coverage_vs_density" / results_store(exp, cfg).folder.name
    assert sorted(p.name for p in committed.iterdir()) == ["meta.json", "results.csv.gz"]
    original = results_store(exp, cfg).load()

    # A fresh clone: no data/, only the committed folder (same code, same config).
    clone = tmp_path / "clone"
    (clone / "committed").mkdir(parents=True)
    (committed.parent).rename(clone / "committed" / "coverage_vs_density")
    monkeypatch.setattr(exp, "compute_part", must_not_compute)
    table = exp.load_or_compute(compose("figures", [*SMALL, *paths(clone)]), progress=False)
    pd.testing.assert_frame_equal(table, original)
    assert not (clone / "data").exists()  # read in place, nothing recomputed or copied
    # the provenance names the committed table it plotted
    source = results_source(exp, compose("figures", [*SMALL, *paths(clone)]))
    assert source == {"results_source": "committed", "results_key": committed.name, "results": "results.csv.gz"}


def test_stale_committed_results_are_named_and_recomputed_or_plotted(tmp_path, monkeypatch, capsys):
    root = tmp_path
    cfg = compose("figures", [*SMALL, *paths(root)])
    store = results_store(exp, cfg)
    table = exp.load_or_compute(cfg, progress=False)
    folder = commit_results(store, root / "committed")
    # Pretend the committed table came from other code and another Monte Carlo count.
    meta = json.loads((folder / "meta.json").read_text())
    meta["code_version"], meta["profile"]["mc_runs"], meta["key"] = "0123456789abcdef", 99, "feedfacefeedface"
    stale_folder = folder.with_name("tiny-feedfacefeedface")
    folder.rename(stale_folder)
    (stale_folder / "meta.json").write_text(json.dumps(meta))
    for p in (root / "data").rglob("*"):
        if p.is_file():
            p.unlink()

    exact, stale = find_committed(root / "committed", store)
    assert exact is None and [s.folder for s in stale] == [stale_folder]
    assert stale_reasons(stale[0].meta, store.key_material) == ["code_version", "profile.mc_runs"]

    recomputed = exp.load_or_compute(cfg, progress=False)  # default: say so, then recompute
    err = capsys.readouterr().err
    assert "stale" in err and "code_version" in err and "profile.mc_runs" in err and "stale_results=plot" in err
    pd.testing.assert_frame_equal(recomputed.drop(columns="runtime_s"), table.drop(columns="runtime_s"))

    for p in (root / "data").rglob("*"):
        if p.is_file():
            p.unlink()
    monkeypatch.setattr(exp, "compute_part", must_not_compute)
    plotted = exp.load_or_compute(compose("figures", [*SMALL, *paths(root), "stale_results=plot"]), progress=False)
    assert "plotting them as they are" in capsys.readouterr().err
    pd.testing.assert_frame_equal(plotted, table)
    source = results_source(exp, compose("figures", [*SMALL, *paths(root), "stale_results=plot"]))
    assert source["results_source"] == "committed-stale" and source["results_key"] == stale_folder.name
    assert source["results"] == "results.csv.gz" and source["stale"] == ["code_version", "profile.mc_runs"]
    assert source["code_version"] == "0123456789abcdef" and source["results_dir"] == stale_folder.parent.name
    # the claims page names such a source, with the code version that computed it
    from aiotlib.experiments.claims import source_lines

    (line,) = [x for x in source_lines(compose("figures", [*SMALL, *paths(root), "stale_results=plot"]))
               if x.startswith("- `coverage_vs_density`")]
    assert "other code or config" in line and "0123456789abcdef" in line and stale_folder.name in line


def test_bad_stale_option_names_the_parameter(tmp_path):
    with pytest.raises(ConfigError, match="stale_results"):
        exp.load_or_compute(compose("figures", [*SMALL, *paths(tmp_path), "stale_results=maybe"]), progress=False)


@pytest.mark.parametrize("value, shown", [("no", "'no'"), ("off", "'off'"), ("maybe", "'maybe'"), ("1", "1")])
def test_commit_option_is_true_or_false(tmp_path, value, shown):
    from aiotlib.experiments.run_figures import run

    with pytest.raises(ConfigError, match=f"commit_results={shown} must be true or false"):
        run([*paths(tmp_path), "figures=[]", "tables=[]", f"commit_results={value}"], execute_notebooks=False)


def test_profile_estimate_scales_a_timed_fraction(tmp_path, monkeypatch):
    from aiotlib.experiments.bench import estimate_markdown, estimate_profile

    from aiotlib.experiments import bench

    references = []
    monkeypatch.setattr(bench, "machine_reference", lambda calls=15: references.append(calls) or
                        {"min_s": 0.05, "median_s": 0.055, "calls": calls, "points": 4_000_000, "processor": "P"})
    overrides = [*SMALL[1:], *paths(tmp_path)]
    est = estimate_profile("tiny", ["coverage_vs_density"], stride=2, progress=False, overrides=overrides)
    assert references == [15, 15] and est["reference"]["calls"] == 30  # before the timed part and after
    (row,) = est["figures"]
    assert row["parts"] == 2 and row["sampled"] == ["fov60_fmax0.1_rho0.02"]  # parts 0, 2, ...: the first
    assert row["estimate_s"] == pytest.approx(2 * row["sampled_s"][0]) and row["skipped"] == []
    assert "| coverage_vs_density | 2 | 1 |" in "\n".join(estimate_markdown(est))
    # the markdown says which code was timed, and when that is not the current code
    from aiotlib.config import code_version

    assert est["code_version"] == code_version()
    assert "Timed with the current code" in estimate_markdown(est)[-1]
    assert "**not the current**" in estimate_markdown({**est, "code_version": "0" * 16})[-1]
    assert "not recorded" in estimate_markdown({k: v for k, v in est.items() if k != "code_version"})[-1]
    # the sampled part went into the figure's store: the sweep skips it, a second estimate too
    cfg = compose("figures", ["profile=tiny", *overrides])
    store = results_store(exp, cfg)
    assert store.part_path("fov60_fmax0.1_rho0.02").exists()
    monkeypatch.setattr(exp, "compute_part", must_not_compute)
    again = estimate_profile("tiny", ["coverage_vs_density"], stride=2, progress=False, overrides=overrides)
    assert again["figures"][0]["skipped"] == ["fov60_fmax0.1_rho0.02"] and again["figures"][0]["sampled"] == []
    assert again["reference"] is None and references == [15, 15]  # nothing timed: no machine reference either
    original = pd.read_csv(store.part_path("fov60_fmax0.1_rho0.02"))
    monkeypatch.undo()
    full = exp.load_or_compute(cfg, progress=False)  # computes only the other part
    pd.testing.assert_frame_equal(full[full.density == 0.02].reset_index(drop=True), original)


def test_profile_estimate_that_timed_nothing_records_nothing(monkeypatch, capsys):
    """After a full sweep every sampled part is stored and skipped: ``bench estimate`` must not
    replace the record with an estimate of NaN, and ``--fresh`` times the parts in a temporary store."""
    from aiotlib.experiments import bench

    calls, kept = [], []

    def fake_estimate(profile, figures, stride, progress=True, overrides=None):
        calls.append(list(overrides or []))
        fresh = bool(overrides)
        rows = [{"figure": f, "parts": 4, "sampled": ["a"] if fresh else [], "sampled_s": [1.5] if fresh else [],
                 "skipped": [] if fresh else ["a"], "store": "data/x", "estimate_s": 6.0 if fresh else float("nan")}
                for f in figures]
        return {"profile": profile, "stride": stride, "figures": rows, "code_version": "c",
                "total_estimate_s": sum(r["estimate_s"] for r in rows),
                "reference": bench.merge_references(dict(reference), dict(reference)) if fresh else None}

    monkeypatch.setattr(bench, "estimate_profile", fake_estimate)
    monkeypatch.setattr(bench, "keep_record", lambda name, record: kept.append((name, record)) or "kept")
    reference = {"min_s": 0.05, "median_s": 0.055, "calls": 15, "points": 4_000_000, "processor": "P"}
    monkeypatch.setattr(bench, "machine_reference", must_not_compute)  # estimate_profile times it
    assert bench.estimate_main(["--profile", "paper", "--figures", "min_density"]) == 2
    err = capsys.readouterr().err
    assert "no part of min_density was timed" in err and "--fresh" in err and kept == []
    assert calls == [[]]  # the repository's store, no override
    assert bench.estimate_main(["--profile", "paper", "--figures", "min_density", "--fresh"]) == 0
    (override,) = calls[1]
    assert override.startswith("paths.data_dir=") and "aiot-estimate-" in override
    assert not Path(override.split("=", 1)[1]).parent.exists()  # the temporary store is gone
    ((name, record),) = kept
    assert name == bench.ESTIMATE_RECORD and record["fresh"] is True and record["total_estimate_s"] == 6.0
    assert record["reference"]["calls"] == 30  # estimate_profile's, taken before and after the timed parts
    assert "temporary results store" in "\n".join(bench.estimate_markdown(record))
    assert "median 55 ms over 30 calls" in "\n".join(bench.estimate_markdown(record))
    assert "kept in the figure's results store" in "\n".join(bench.estimate_markdown({**record, "fresh": False}))


@pytest.mark.xdist_group("notebooks")  # one worker runs the kernels, one at a time (conftest.py)
def test_figures_time_runs_the_driver_from_an_empty_results_folder(tmp_path):
    """``bench figures-time``: the driver in a fresh process, nothing cached, figures where asked;
    a failing run records nothing; the markdown says which code was timed."""
    from aiotlib.config import code_version
    from aiotlib.experiments.bench import figures_markdown, time_figures

    repo_store = REPO_DIR / "data" / "instantaneous_trace"
    before = sorted(repo_store.rglob("*")) if repo_store.exists() else []
    rec = time_figures("tiny", tmp_path / "figs", ("figures=[instantaneous_trace]", "tables=[]"))
    assert rec["wall_s"] > 0 and rec["code_version"] == code_version() and rec["profile"] == "tiny"
    assert (tmp_path / "figs" / "instantaneous_trace.png").exists()
    assert (sorted(repo_store.rglob("*")) if repo_store.exists() else []) == before  # computed elsewhere
    text = "\n".join(figures_markdown(rec))
    assert "PROFILE=tiny" in text and "with the current code" in text
    assert rec["reference"]["calls"] == 30 and f"median {rec['reference']['median_s'] * 1e3:.0f} ms" in text
    assert "before and after the run" in text
    assert "not the current" in "\n".join(figures_markdown({**rec, "code_version": "0" * 16}))
    with pytest.raises(RuntimeError, match="failed"):
        time_figures("tiny", tmp_path / "figs", ("figures=[no_such_figure]",))


def test_readme_committed_table_matches_the_committed_folders():
    """The README's "Committed now" table names every committed folder with the code version in its
    meta.json, and calls it current only where that is this checkout's code version."""
    import re

    from aiotlib.experiments.store import code_version

    readme = (REPO_DIR / "README.md").read_text(encoding="utf-8")
    rows = re.findall(r"^\| `(\w+)` \| `(paper-[0-9a-f]{16})` \| `([0-9a-f]{16})`( \(current\))? \|$", readme, re.M)
    committed = {p.parent.name: p.name for p in (REPO_DIR / "data" / "committed").glob("*/paper-*")}
    assert {fig: folder for fig, folder, _, _ in rows} == committed
    for fig, folder, version, current in rows:
        meta = json.loads((REPO_DIR / "data" / "committed" / fig / folder / "meta.json").read_text())
        assert meta["code_version"] == version, fig
        assert bool(current) == (version == code_version()), (fig, version, code_version())


def test_machine_reference_is_recorded_and_rendered():
    """The machine reference: timed (min <= median), merged as min of mins / larger median, shown in
    ``BENCHMARKS.md``'s methods section, and said to be missing for a run that did not record it."""
    from aiotlib.experiments.bench import machine_reference, merge_references, write_markdown

    a = machine_reference(calls=3)
    b = {"min_s": 1e-9, "median_s": 10.0, "calls": 2, "points": 5, "simulator_min_s": 1e-9, "simulator_median_s": 20.0}
    assert 0 < a["min_s"] <= a["median_s"] and a["calls"] == 3
    assert 0 < a["simulator_min_s"] <= a["simulator_median_s"]
    merged = merge_references(a, b)
    assert merged == {"min_s": 1e-9, "median_s": 10.0, "calls": 5, "points": a["points"],
                      "simulator_min_s": 1e-9, "simulator_median_s": 20.0, "processor": a["processor"]}
    assert a["processor"] and a["processor"] != "unknown CPU"  # this machine's, named
    older = {k: v for k, v in b.items() if not k.startswith("simulator")}  # a reference from before the simulator's
    assert "simulator_min_s" not in merge_references(a, older)
    with pytest.raises(ValueError, match="calls=0"):
        machine_reference(calls=0)
    data = json.loads((REPO_DIR / "BENCHMARKS.json").read_text())
    ref = {"min_s": 0.0412, "median_s": 0.0655, "calls": 30, "points": 4_000_000}
    with_ref = write_markdown({**data, "reference": ref})
    assert "min 41 ms, median 66 ms over 30 calls; the energy simulator: not timed" in with_ref
    assert "at the start and at the end" in with_ref
    with_sim = write_markdown({**data, "reference": {**ref, "simulator_min_s": 0.0491, "simulator_median_s": 0.0953}})
    assert "over 30 calls; the energy simulator (N = 400, 10,000 TTIs) min 49 ms, median 95 ms" in with_sim
    without = write_markdown({k: v for k, v in data.items() if k != "reference"})
    assert "not recorded with this timing" in without and "at the start and at the end" not in without
    # the methods section says which code it measured (a record from before the version was kept: not recorded)
    from aiotlib.config import code_version

    def methods_section(text: str) -> str:
        return text.split("## Effective-coverage kernel")[0]

    assert "Measured with the current code" in methods_section(write_markdown({**data, "code_version": code_version()}))
    assert "**not the current**" in methods_section(write_markdown({**data, "code_version": "0" * 16}))
    assert "version was not recorded" in methods_section(write_markdown({k: v for k, v in data.items()
                                                                         if k != "code_version"}))


def test_bench_reference_command_prints_one_json_line(capsys):
    from aiotlib.experiments.bench import main as bench_main

    assert bench_main(["reference", "--calls", "2"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["calls"] == 2 and 0 < out["min_s"] <= out["median_s"]
    assert 0 < out["simulator_min_s"] <= out["simulator_median_s"]
    with pytest.raises(SystemExit):
        bench_main(["reference", "--calls", "0"])


def test_nothing_is_committed_before_it_is_computed_and_unknown_parts_are_named(tmp_path):
    """``commit_results`` of a store whose table is not there yet, and a shard asking for parts the
    figure does not have, are refused before anything is written."""
    from aiotlib.experiments import common

    cfg = compose("figures", [*SMALL, *paths(tmp_path)])
    with pytest.raises(FileNotFoundError, match="does not exist: compute the figure first"):
        commit_results(results_store(exp, cfg), tmp_path / "committed")
    with pytest.raises(ConfigError, match=r"parts \['nope'\] are not parts of coverage_vs_density"):
        common.load_or_compute(exp, cfg, progress=False, only=["nope"])
    assert not (tmp_path / "committed").exists() and not (tmp_path / "data").exists()


# Properties a second manual mutation audit (2026-12-24) found unasserted: each test below fails on
# a plausible bug in the experiments, claims, store, sweep or kernel code that the rest of the suite let through.


def test_a_shard_never_assembles_a_partial_table(tmp_path):
    """``only`` with assembly: results.csv is written only with every part in it (S02: only the shard's
    parts assembled, a partial table then taken as complete); the finished part is not recomputed."""
    import pandas as pd

    from aiotlib.experiments.store import ResultStore, compute_parts

    store = ResultStore(tmp_path, "fig", {"profile": {"name": "t"}, "x": 1})
    computed = []

    def part(pid):
        computed.append(pid)
        return pd.DataFrame({"part": [pid], "value": [len(pid)]})
    assert compute_parts(store, ["a", "bb"], part, progress=False, only=["a"], assemble=False) is None
    try:
        compute_parts(store, ["a", "bb"], part, progress=False, only=["a"], assemble=True)
    except FileNotFoundError:
        pass
    assert not store.has_results() or sorted(store.load().part) == ["a", "bb"]
    table = compute_parts(store, ["a", "bb"], part, progress=False)
    assert table.part.tolist() == ["a", "bb"] and computed == ["a", "bb"]


def test_stale_reasons_by_hand():
    """A section only the committed meta has is a difference (S03); figure and key are not; nested
    sections are named one level down."""
    from aiotlib.experiments.store import stale_reasons

    meta = {"figure": "f", "key": "k", "seed": 0, "removed": 1, "profile": {"a": 1, "b": 2}}
    assert stale_reasons(meta, {"seed": 0, "profile": {"a": 1, "b": 3}}) == ["profile.b", "removed"]
    assert stale_reasons({"figure": "f", "key": "k", "seed": 0}, {"seed": 0}) == []


def test_committed_folders_of_another_profile_are_never_candidates(tmp_path):
    """find_committed lists only the store's profile (S04: the profile filter dropped)."""
    import gzip
    import json

    from aiotlib.experiments.store import ResultStore, find_committed

    store = ResultStore(tmp_path / "data", "fig", {"profile": {"name": "tiny"}, "x": 1})
    for name in ("tiny-aaaa", "quick-bbbb", store.folder.name):
        folder = tmp_path / "committed" / "fig" / name
        folder.mkdir(parents=True)
        (folder / "results.csv.gz").write_bytes(gzip.compress(b"a\n1\n"))
        (folder / "meta.json").write_text(json.dumps({"figure": "fig", "key": name.split("-")[1]}))
    exact, stale = find_committed(tmp_path / "committed", store)
    assert exact.folder.name == store.folder.name
    assert [s.folder.name for s in stale] == ["tiny-aaaa"]


def test_the_code_version_is_part_of_the_results_key(monkeypatch, tmp_path):
    """Other code, other key and folder; meta.json records the version (S05: not in the key)."""
    import json

    from aiotlib.experiments import store as store_module

    monkeypatch.setattr(store_module, "code_version", lambda: "v1")
    one = store_module.store_for(tmp_path, "fig", {"profile": {"name": "tiny"}, "seed": 0})
    monkeypatch.setattr(store_module, "code_version", lambda: "v2")
    two = store_module.store_for(tmp_path, "fig", {"profile": {"name": "tiny"}, "seed": 0})
    assert one.key != two.key and one.folder != two.folder
    assert json.loads(two.meta_text())["code_version"] == "v2"


def _fake_committed(root, store, name, meta, value):
    import gzip
    import json

    folder = root / store.figure / name
    folder.mkdir(parents=True)
    (folder / "results.csv.gz").write_bytes(gzip.compress(f"value\n{value}\n".encode()))
    (folder / "meta.json").write_text(json.dumps(meta, default=str))
    return folder


def test_the_closest_stale_folder_is_the_one_with_fewest_differences(tmp_path):
    """Of two stale committed folders, the one differing in one key is chosen (CO3: max)."""
    import copy

    from aiotlib.experiments import coverage_vs_density as exp
    from aiotlib.experiments.common import _committed, figure_config, results_store

    cfg = figure_config("tiny", [f"paths.data_dir={tmp_path / 'data'}", f"paths.committed_dir={tmp_path / 'c'}"])
    store = results_store(exp, cfg)
    near = copy.deepcopy(store.key_material)
    near["seed"] = 99
    far = copy.deepcopy(near)
    far["code_version"] = "other"
    _fake_committed(tmp_path / "c", store, "tiny-1111111111111111", far, 1)
    _fake_committed(tmp_path / "c", store, "tiny-2222222222222222", near, 2)
    exact, closest = _committed(exp, cfg)
    assert exact is None and closest.folder.name == "tiny-2222222222222222"


def test_results_computed_here_win_over_stale_committed_ones(tmp_path):
    """With data/ holding the figure's results, stale_results=plot does not replace them by a stale
    committed table (CO4: committed consulted first)."""
    import copy

    import pandas as pd

    from aiotlib.experiments import coverage_vs_density as exp
    from aiotlib.experiments.common import figure_config, results_store

    cfg = figure_config("tiny", [f"paths.data_dir={tmp_path / 'data'}", f"paths.committed_dir={tmp_path / 'c'}",
                                 "stale_results=plot"])
    store = results_store(exp, cfg)
    store.results_path.parent.mkdir(parents=True)
    pd.DataFrame({"value": [1]}).to_csv(store.results_path, index=False)
    meta = copy.deepcopy(store.key_material)
    meta["seed"] = 99
    _fake_committed(tmp_path / "c", store, "tiny-3333333333333333", meta, 2)
    assert exp.load_or_compute(cfg, progress=False).value.tolist() == [1]
