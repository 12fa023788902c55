"""The sweep engine: shards of a figure computed by Hydra multirun jobs, then assembled by the driver."""

import json
import os
import re
import shlex
import subprocess
import sys

import pandas as pd
import pytest
from omegaconf import OmegaConf

from aiotlib.config import REPO_DIR, code_version, compose
from aiotlib.errors import ConfigError
from aiotlib.experiments import coverage_vs_density as exp
from aiotlib.experiments.common import results_store
from aiotlib.experiments.run_figures import FIGURES, PARAMETER_KINDS, TABLES, checked_config, checked_figure_config, run
from aiotlib.experiments.sweep import check_sweep, shard_parts

# Two parts (the tiny profile's two densities) of the fastest method: a second per job.
SMALL = ["profile=tiny", "figure_configs.coverage_vs_density.fov_deg=[60]",
         "figure_configs.coverage_vs_density.f_max=[0.1]", "figure_configs.coverage_vs_density.methods=[grid]"]
LAUNCHERS = {
    "basic": [],
    "joblib": ["hydra/launcher=joblib", "hydra.launcher.n_jobs=2"],
    "submitit": ["hydra/launcher=submitit_local", "hydra.launcher.timeout_min=5"],
}


def paths(root):
    return [f"paths.data_dir={root / 'data'}", f"paths.figures_dir={root / 'figures'}"]


def sweep(*args, cwd=REPO_DIR):
    """``python -m aiotlib.experiments.sweep ARGS`` started (not awaited) in a subprocess."""
    return subprocess.Popen([sys.executable, "-m", "aiotlib.experiments.sweep", *args], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_sweep_config_resolves_the_drivers_key(tmp_path):
    overrides = [*SMALL, *paths(tmp_path), "seed=3", "scenario.r_max_m=2.5"]
    driver = results_store(exp, compose("figures", overrides)).key
    for shard in range(3):
        cfg = compose("sweep", ["figure=coverage_vs_density", f"shard={shard}", "n_shards=3", *overrides,
                                "hydra/launcher=joblib", "progress=false"])
        assert results_store(exp, cfg).key == driver


def test_parts_are_dealt_round_robin():
    cfg = compose("sweep", ["profile=tiny"])
    every = list(exp.part_params(cfg))
    shards = [shard_parts(compose("sweep", ["profile=tiny", f"shard={s}", "n_shards=4"]))[1] for s in range(4)]
    assert shards == [every[s::4] for s in range(4)]
    assert shard_parts(cfg)[1] == every  # one shard: everything


def test_three_launchers_compute_the_same_table(tmp_path, monkeypatch):
    roots = {name: tmp_path / name for name in LAUNCHERS}
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    procs = {}
    for name, launcher in LAUNCHERS.items():  # the three sweeps run at once
        args = ["-m", "figure=coverage_vs_density", "shard=0,1", "n_shards=2", *SMALL, *paths(roots[name]),
                "progress=false", *launcher]
        if name == "basic":  # started elsewhere, data_dir relative to the repository: paths ignore the cwd
            relative = os.path.relpath(roots[name] / "data", REPO_DIR)
            procs[name] = sweep(*args, f"paths.data_dir={relative}", cwd=elsewhere)
        else:
            procs[name] = sweep(*args)
    for name, proc in procs.items():
        _, err = proc.communicate(timeout=300)
        assert proc.returncode == 0, f"{name} sweep failed:\n{err}"
    assert not list(elsewhere.iterdir())
    assert all(list((root / "data" / "hydra").rglob("multirun.yaml")) for root in roots.values())

    def must_not_compute(*_):
        raise AssertionError("the driver recomputed a part the sweep wrote")

    monkeypatch.setattr(exp, "compute_part", must_not_compute)
    tables = {}
    for name, root in roots.items():
        store = results_store(exp, compose("figures", [*SMALL, *paths(root)]))
        written = sorted(p.relative_to(root) for p in root.glob("data/coverage_vs_density/*/parts/*.csv"))
        assert len(list(store.folder.glob("parts/*.csv"))) == 2, (
            f"{name}: the driver reads {store.folder.name}, the sweep wrote {written} (code edited meanwhile?)")
        assert run([*SMALL, *paths(root), "figures=[coverage_vs_density]", "tables=[]"], execute_notebooks=False)
        tables[name] = store.load().drop(columns="runtime_s")
    profile = compose("figures", SMALL).profile
    assert (tables["basic"].method == "grid").sum() == len(profile.densities) * profile.mc_runs
    pd.testing.assert_frame_equal(tables["basic"], tables["joblib"])
    pd.testing.assert_frame_equal(tables["basic"], tables["submitit"])


@pytest.mark.parametrize("args, names", [
    (["figure=no_such_figure"], "figure='no_such_figure' is not a known figure; allowed: ["),
    (["shard=0,2", "n_shards=2"], "shard=2"),
])
def test_bad_values_exit_2_before_any_job(tmp_path, args, names):
    proc = sweep("-m", *args, *paths(tmp_path))
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 2, err
    assert err.count("\n") == 1 and err.startswith("error: ") and names in err
    assert not (tmp_path / "data").exists()


@pytest.mark.parametrize("overrides, names", [
    (["n_shards=0"], "n_shards=0"),
    (["shard=x"], "shard='x'"),
    (["figure.fov_deg=[60]"], "figure.fov_deg"),
    (["figure_configs.coverage_vs_density.fov_deg=[60,400]"], "figure_configs.coverage_vs_density.fov_deg=400"),
    (["hydra.launcher.n_jobs=2"], "n_jobs"),
    (["profile=quick", "figure=mu_sensitivity", "methods.rl.training_resolution_m=0.0005"],  # before any job computes
     "methods.rl.training_resolution_m=0.0005 gives 1,600,000,000"),
])
def test_check_sweep_names_the_parameter(overrides, names):
    with pytest.raises(ConfigError, match=names.replace("[", r"\[")):
        check_sweep(["-m", "profile=tiny", *overrides])


def test_parameter_kinds_cover_every_figure_and_table_parameter():
    """``PARAMETER_KINDS`` lists exactly the keys of each conf/figure and conf/table file, and the
    shipped configs (every figure and table) pass the kind check and the modules' validation."""
    cfg, names, tables = checked_config(["profile=tiny", f"figures=[{','.join(FIGURES)}]", f"tables=[{','.join(TABLES)}]"])
    assert (names, tables) == (list(FIGURES), list(TABLES))
    for group, known in (("figure_configs", FIGURES), ("table_configs", TABLES)):
        for name in known:
            assert set(cfg[group][name]) == set(PARAMETER_KINDS[name]), f"{group}.{name}"


@pytest.mark.parametrize("override, names", [
    # a scalar or string where a list belongs, and a list where a number does (were TypeErrors)
    ("figure_configs.coverage_vs_density.fov_deg=60", "figure_configs.coverage_vs_density.fov_deg=60 must be a non-empty list"),
    ("figure_configs.min_density.t_ev_s=abc", "figure_configs.min_density.t_ev_s='abc'"),
    ("figure_configs.instantaneous_trace.n_devices=abc", "figure_configs.instantaneous_trace.n_devices='abc' must be an integer"),
    ("figure_configs.instantaneous_trace.n_devices=1.5", "n_devices=1.5 must be an integer"),
    ("figure_configs.instantaneous_trace.n_devices=true", "n_devices=True must be an integer"),
    ("figure_configs.layouts_time_maps.fov_deg=[1,2]", "figure_configs.layouts_time_maps.fov_deg=[1, 2] must be a finite number"),
    ("figure_configs.instantaneous_trace.start_s=nan", "start_s=nan must be a finite number"),
    ("figure_configs.coverage_vs_density.f_max=[0.1,0.1]", "f_max=[0.1, 0.1] repeats a value: must be a non-empty list of distinct"),
    ("figure_configs.coverage_vs_density.f_max=[]", "f_max=[] must be a non-empty list"),
    ("figure_configs.coverage_vs_density.fov_deg=[60,60.0]", "fov_deg=[60, 60.0] repeats a value"),  # one part id
    ("figure_configs.coverage_vs_density.methods=[[grid]]", "methods=[['grid']] must be a non-empty list of distinct"),
    # method lists: known (was a ConfigKeyError), distinct, not empty
    ("figure_configs.mu_sensitivity.references=[abc]", "references=['abc'] must be a list of distinct method names"),
    ("figure_configs.coverage_vs_density.methods=[grid,grid]", "methods=['grid', 'grid'] repeats a value: must be a non-empty list of distinct"),
    ("figure_configs.min_density.methods=[]", "methods=[] must be a non-empty list"),
    ("figure_configs.min_density.densities_for_profile=0", "densities_for_profile=0 must be a mapping"),
    ("figure_configs.mu_sensitivity.scenario=0", "figure_configs.mu_sensitivity.scenario=0 must be a mapping"),
    ("figure_configs.coverage_vs_density.name=x", "name='x' must be 'coverage_vs_density'"),
    ("seed=abc", "seed='abc' must be an integer"),
    ("seed=-1", "seed=-1 must be an integer in [0, 2^63)"),
])
def test_a_value_of_the_wrong_kind_is_one_line_naming_it(override, names):
    """Sweep, driver and notebooks check each figure parameter's kind before the figure module reads it."""
    figure = override.split(".")[1] if override.startswith("figure_configs.") else "coverage_vs_density"
    for check in (lambda: check_sweep(["-m", f"figure={figure}", "profile=tiny", override]),
                  lambda: checked_config(["profile=tiny", f"figures=[{figure}]", "tables=[]", override]),
                  lambda: checked_figure_config(figure, "tiny", [override])):  # the notebooks' config
        with pytest.raises(ConfigError) as info:
            check()
        assert names in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize("override, names", [
    ("table_configs.resolution_study.resolutions_m=0.1", "table_configs.resolution_study.resolutions_m=0.1 must be a non-empty list"),
    ("table_configs.grid_ablation.scenarios=[1]", "table_configs.grid_ablation.scenarios=[1] must be a non-empty list of mappings"),
    ("table_configs.claims.majority=abc", "table_configs.claims.majority='abc' must be a finite number"),
    ("table_configs.runtime.paper_runtime_s={grid: abc}", "paper_runtime_s={'grid': 'abc', 'lp': 1.845"),
])
def test_a_table_parameter_of_the_wrong_kind_is_one_line(override, names):
    with pytest.raises(ConfigError, match=re.escape(names)):
        checked_config(["profile=tiny", "figures=[]", f"tables=[{override.split('.')[1]}]", override])


def test_figures_a_table_reads_are_checked_too():
    """claims reads all six figures and runtime its source: their parameters' kinds are checked even
    where the driver builds only the table (the figures' validation had raised a TypeError)."""
    for table in ("claims", "runtime"):
        with pytest.raises(ConfigError, match=re.escape("figure_configs.coverage_vs_density.fov_deg=60 must be")):
            checked_config(["profile=tiny", "figures=[]", f"tables=[{table}]", "figure_configs.coverage_vs_density.fov_deg=60"])


def test_a_config_error_found_only_by_a_part_ends_the_sweep_in_one_line(monkeypatch, capsys):
    """A ConfigError raised while a job computes (``check_sweep`` found none before the launch) is the
    error line and status 2 (a SystemExit, which Hydra's launchers pass on), not Hydra's stack trace."""
    from aiotlib.experiments import sweep as sweep_module

    def failing_job(cfg):
        raise ConfigError("scenario: found by the part")

    monkeypatch.setattr(sweep_module, "run_job", failing_job)
    with pytest.raises(SystemExit) as info:
        sweep_module.reported_job(compose("sweep", SMALL))
    assert info.value.code == 2
    assert capsys.readouterr().err == "error: scenario: found by the part\n"


def test_hydra_files_follow_the_data_dir_not_the_cwd(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the resolver of conf/sweep.yaml, registered by importing the sweep module
    assert OmegaConf.create({"d": "${aiot.repo_path:data}"}).d == str(REPO_DIR / "data")
    assert OmegaConf.create({"d": f"${{aiot.repo_path:{tmp_path}}}"}).d == str(tmp_path)


def test_a_job_computes_nothing_when_committed_results_match(tmp_path, monkeypatch, capsys):
    """A sweep of a figure whose committed table matches the key leaves it to the driver."""
    from aiotlib.experiments.store import commit_results
    from aiotlib.experiments.sweep import run_job

    roots = [*paths(tmp_path), f"paths.committed_dir={tmp_path / 'committed'}"]
    cfg = compose("sweep", ["figure=coverage_vs_density", "shard=0", "n_shards=2", *SMALL, *roots, "progress=false"])
    assert run_job(cfg)  # nothing committed: the shard computes its parts
    store = results_store(exp, compose("figures", [*SMALL, *roots]))
    exp.load_or_compute(compose("figures", [*SMALL, *roots]), progress=False)
    commit_results(store, tmp_path / "committed")
    for p in (tmp_path / "data").rglob("*"):
        if p.is_file():
            p.unlink()

    def must_not_compute(*_):
        raise AssertionError("a committed figure was recomputed by a sweep job")

    monkeypatch.setattr(exp, "compute_part", must_not_compute)
    assert run_job(cfg) == []
    assert "nothing to compute" in capsys.readouterr().out
    # a different config (another key) is not covered by that table: the job computes
    other = compose("sweep", ["figure=coverage_vs_density", "shard=0", "n_shards=2", *SMALL, *roots,
                              "progress=false", "seed=5"])
    with pytest.raises(AssertionError, match="recomputed by a sweep job"):
        run_job(other)


def test_one_multirun_computes_several_figures_and_the_driver_only_assembles(tmp_path, monkeypatch):
    """``make paper``'s form: ``figure=a,b`` x shards in one multirun, shards queued last first."""
    from aiotlib.experiments import instantaneous_trace as trace

    figures = [*SMALL, "figure_configs.instantaneous_trace.methods=[grid]"]
    proc = sweep("-m", "figure=instantaneous_trace,coverage_vs_density", "shard=range(1,-1,-1)", "n_shards=2",
                 *figures, *paths(tmp_path), "progress=false")
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err

    def must_not_compute(*_):
        raise AssertionError("the driver recomputed a part the sweep wrote")

    for module in (exp, trace):
        store = results_store(module, compose("figures", [*figures, *paths(tmp_path)]))
        assert sorted(p.stem for p in store.folder.glob("parts/*.csv")) == sorted(
            module.part_params(compose("figures", figures))), module.FIGURE
        monkeypatch.setattr(module, "compute_part", must_not_compute)
    assert run([*figures, *paths(tmp_path), "figures=[coverage_vs_density,instantaneous_trace]", "tables=[]"],
               execute_notebooks=False)

    # every computed part's time was recorded by its job, and reads back as a summary
    from aiotlib.experiments.bench import main as bench_main
    from aiotlib.experiments.sweep import part_times, summarize_part_times

    (sweep_dir,) = {p.parent.parent for p in (tmp_path / "data" / "hydra").rglob("multirun.yaml")} or {None}
    records = part_times(sweep_dir)
    n_parts = sum(len(m.part_params(compose("figures", figures))) for m in (exp, trace))
    assert sorted((r["figure"], r["part"]) for r in records) == sorted(
        (m.FIGURE, p) for m in (exp, trace) for p in m.part_params(compose("figures", figures)))
    assert all(r["seconds"] > 0 and 0 <= r["shard"] < r["n_shards"] == 2 for r in records)
    summary = summarize_part_times(records)
    assert summary["parts"] == n_parts and summary["processes"] == 1  # the basic launcher: this one process
    assert summary["sum_s"] <= summary["wall_s"] + 1e-6  # one process: the parts ran one after another
    assert set(summary["sum_by_figure_s"]) == {"coverage_vs_density", "instantaneous_trace"}
    for figure, wall in summary["wall_by_figure_s"].items():  # one process: a figure's span holds its parts
        assert summary["sum_by_figure_s"][figure] - 1e-6 <= wall <= summary["wall_s"] + 1e-6
    assert bench_main(["sweep-times", str(sweep_dir)]) == 0
    assert bench_main(["sweep-times", str(tmp_path / "data" / "coverage_vs_density")]) == 2  # nothing recorded there

    # --record keeps the summary (the folder relative to the repository) for BENCHMARKS.md's section
    import aiotlib.experiments.bench as bench

    monkeypatch.setattr(bench, "REPO_DIR", tmp_path)
    assert bench_main(["sweep-times", str(sweep_dir), "--record", "--profile", "quick", "--total-wall-s", "90"]) == 0
    assert not (tmp_path / "BENCHMARKS.md").exists()  # no make bench yet: nothing to re-render
    record = json.loads((tmp_path / bench.SWEEP_RECORD).read_text())
    assert record["sweep_dir"] == sweep_dir.relative_to(tmp_path).as_posix() and record["parts"] == n_parts
    assert record["code_version"] == code_version() and record["total_wall_s"] == 90.0
    assert 0 < record["reference"]["min_s"] <= record["reference"]["median_s"]  # the machine reference, timed then
    text = "\n".join(bench.sweep_markdown(record))
    assert "`quick` profile: measured" in text and "1.5 min" in text and "with the current code" in text
    assert f"min {record['reference']['min_s'] * 1e3:.0f} ms" in text and "after the sweep" in text
    older = "\n".join(bench.sweep_markdown({**record, "reference": None}))
    assert "not recorded with this timing" in older and "after the sweep" not in older
    assert "coverage_vs_density" in text and "instantaneous_trace" in text
    assert "not the current" in "\n".join(bench.sweep_markdown({**record, "code_version": "0" * 16}))
    # after a make bench, a new record is re-rendered into BENCHMARKS.md at once, the rest kept
    (tmp_path / "BENCHMARKS.json").write_text((REPO_DIR / "BENCHMARKS.json").read_text())
    assert bench_main(["sweep-times", str(sweep_dir), "--record", "--profile", "quick", "--total-wall-s", "90"]) == 0
    rendered = (tmp_path / "BENCHMARKS.md").read_text()
    again = json.loads((tmp_path / bench.SWEEP_RECORD).read_text())  # its machine reference timed anew
    assert "\n".join(bench.sweep_markdown(again)) in rendered and "## Methods on the representative scenario" in rendered
    with pytest.raises(SystemExit):  # a wall time must be positive
        bench_main(["sweep-times", str(sweep_dir), "--record", "--total-wall-s", "-1"])


def test_make_paper_queues_the_heaviest_shards_first():
    """The Makefile's paper sweep: one pool, min_density first, each figure's shards from the last
    (the heaviest parts: part lists go by increasing density) to the first; runtime_comparison,
    which measures times, is left to the driver."""
    from aiotlib.experiments.sweep import job_overrides

    out = subprocess.run(["make", "-n", "paper", "JOBS=2", "STAMP="], cwd=REPO_DIR, capture_output=True,
                         text=True, check=True).stdout
    words = shlex.split(next(line for line in out.splitlines() if "aiotlib.experiments.sweep" in line))
    args = words[words.index("aiotlib.experiments.sweep") + 2:]  # after the module's own "-m"
    jobs = [dict(o.split("=", 1) for o in job) for job in job_overrides(args)]
    assert [j["figure"] for j in jobs[:8]] == ["min_density"] * 8
    assert [int(j["shard"]) for j in jobs[:8]] == list(range(7, -1, -1))
    assert "runtime_comparison" not in {j["figure"] for j in jobs}
    assert {j["figure"] for j in jobs} == {"min_density", "coverage_vs_density", "mu_sensitivity",
                                           "layouts_time_maps", "instantaneous_trace"}
    every = {int(j["shard"]) for j in jobs if j["figure"] == "coverage_vs_density"}
    assert every == set(range(8)) and all(j["n_shards"] == "8" for j in jobs)


def test_make_figure_table_and_sweep_need_a_name_and_take_several():
    """A bare ``make figure`` rebuilt coverage_vs_density (a default name) and rewrote its tracked
    files; now it, ``make table`` and ``make sweep`` refuse, listing the names. ``NAME="a b"`` and
    ``NAME=a,b`` are both the list [a,b] (a space was a Hydra parse error)."""
    from aiotlib.experiments.run_figures import FIGURES, TABLES

    for target, variable, names in (("figure", "NAME", FIGURES), ("table", "NAME", TABLES), ("sweep", "FIGURE", FIGURES)):
        res = subprocess.run(["make", "--no-print-directory", target, "STAMP="], cwd=REPO_DIR, capture_output=True,
                             text=True)  # (under make test, a nested make would say which directory it enters)
        assert res.returncode == 2 and res.stdout == "", (target, res.stdout)
        assert f"error: make {target} needs {variable}=<" in res.stderr and ", ".join(names) in res.stderr, res.stderr
    for name in ("instantaneous_trace coverage_vs_density", "instantaneous_trace,coverage_vs_density"):
        out = subprocess.run(["make", "-n", "figure", f"NAME={name}", "STAMP="], cwd=REPO_DIR, capture_output=True,
                             text=True, check=True).stdout
        assert "figures=[instantaneous_trace,coverage_vs_density] tables=[]" in out
    out = subprocess.run(["make", "-n", "table", "NAME=claims", "STAMP="], cwd=REPO_DIR, capture_output=True,
                         text=True, check=True).stdout
    assert "figures=[] tables=[claims]" in out


def test_a_killed_job_records_only_the_parts_it_saved(tmp_path, monkeypatch):
    """A part's time goes to PART_TIMES only once the store has written the part: a job stopped
    between computing a part and writing it (here: the second write fails) records the first part
    alone, and the part files are the first one alone; the rerun records the rest."""
    import aiotlib.experiments.store as store_module
    from aiotlib.experiments.sweep import PART_TIMES, run_job

    cfg = compose("sweep", ["figure=coverage_vs_density", "shard=0", "n_shards=1", *SMALL, *paths(tmp_path),
                            "progress=false"])
    real = store_module.atomic_write_text
    writes = []

    def fail_second_part(path, text):
        if "parts" in str(path):
            writes.append(path)
            if len(writes) == 2:
                raise KeyboardInterrupt("killed while writing the second part")
        return real(path, text)

    monkeypatch.setattr(store_module, "atomic_write_text", fail_second_part)
    job_dir = tmp_path / "job"
    job_dir.mkdir()
    with pytest.raises(KeyboardInterrupt):
        run_job(cfg, job_dir=job_dir)
    records = [json.loads(line) for line in (job_dir / PART_TIMES).read_text().splitlines()]
    saved = sorted(p.stem for p in (tmp_path / "data").rglob("parts/*.csv"))
    assert len(saved) == 1 and [r["part"] for r in records] == saved
    monkeypatch.setattr(store_module, "atomic_write_text", real)
    assert run_job(cfg, job_dir=job_dir)
    records = [json.loads(line) for line in (job_dir / PART_TIMES).read_text().splitlines()]
    assert sorted(r["part"] for r in records) == sorted(p.stem for p in (tmp_path / "data").rglob("parts/*.csv"))
    assert len(records) == 2  # the tiny profile's two densities, each recorded once


def test_ctrl_c_ends_a_basic_launcher_sweep_and_keeps_its_finished_parts(tmp_path):
    """Hydra's basic launcher runs the jobs one after the other in this process. A Ctrl-C inside
    compiled code reached Python as a SystemError, which Hydra took for one failed job before it went
    on to the next shard (hours on the paper profile). The watchdog ends the whole multirun within its
    grace period: status 130, the one line "interrupted", the first shard's parts kept, the last
    shard never started; the same command then resumes and computes only what is missing."""
    import signal
    import threading
    import time

    config = ["profile=tiny", "figure_configs.coverage_vs_density.fov_deg=[60,180]",
              "figure_configs.coverage_vs_density.f_max=[0.1]",
              "figure_configs.coverage_vs_density.methods=[grid,decay_greedy]", *paths(tmp_path)]
    args = ["-m", "figure=coverage_vs_density", "shard=0,1,2", "n_shards=3", *config, "progress=false"]
    proc = sweep(*args)
    guard = threading.Timer(240.0, proc.kill)  # readline has no timeout: never hang the suite
    guard.start()
    try:
        line = ""
        while "shard 0 of 3" not in line:  # the first job has written its parts
            line = proc.stdout.readline()
            assert line, proc.stderr.read()
        proc.send_signal(signal.SIGINT)  # during the second job
        t0 = time.perf_counter()
        _, stderr = proc.communicate(timeout=60)
        waited = time.perf_counter() - t0
    finally:
        guard.cancel()
        proc.kill()
    assert proc.returncode == 130 and stderr.strip().splitlines()[-1] == "interrupted", stderr
    assert waited < 30
    store = results_store(exp, compose("figures", config))
    done = {p.stem for p in store.folder.glob("parts/*.csv")}
    params = list(exp.part_params(compose("sweep", ["figure=coverage_vs_density", *config])))
    first, last = set(params[0::3]), set(params[2::3])
    assert first <= done and not last & done  # shard 0 kept, shard 2 never started
    resumed = sweep(*args)
    _, err = resumed.communicate(timeout=240)
    assert resumed.returncode == 0, err
    assert {p.stem for p in store.folder.glob("parts/*.csv")} == set(params)


# Properties a second manual mutation audit (2026-12-24) found unasserted: each test below fails on
# a plausible bug in the experiments, claims, store, sweep or kernel code that the rest of the suite let through.


def test_a_job_killed_while_computing_keeps_the_time_of_the_part_it_saved(tmp_path, monkeypatch):
    """The part saved before a job is stopped *during* the next part's computation is recorded (SW3:
    the previous part's time written only after the next part is computed)."""
    import json

    import pandas as pd

    from aiotlib.config import compose
    from aiotlib.experiments import coverage_vs_density as exp
    from aiotlib.experiments.sweep import PART_TIMES, run_job

    small = ["profile=tiny", "figure_configs.coverage_vs_density.fov_deg=[60]",
             "figure_configs.coverage_vs_density.f_max=[0.1]", "figure_configs.coverage_vs_density.methods=[grid]"]
    cfg = compose("sweep", ["figure=coverage_vs_density", "shard=0", "n_shards=1", *small,
                            f"paths.data_dir={tmp_path / 'data'}", f"paths.committed_dir={tmp_path / 'c'}",
                            "progress=false"])
    done = []

    def part(cfg, fov, f_max, density):
        if done:
            raise KeyboardInterrupt("killed while computing the second part")
        done.append(density)
        return pd.DataFrame({"density": [density]})
    monkeypatch.setattr(exp, "compute_part", part)
    job = tmp_path / "job"
    job.mkdir()
    with pytest.raises(KeyboardInterrupt):
        run_job(cfg, job_dir=job)
    saved = sorted(p.stem for p in (tmp_path / "data").rglob("parts/*.csv"))
    records = [json.loads(line) for line in (job / PART_TIMES).read_text().splitlines()] if (job / PART_TIMES).exists() else []
    assert len(saved) == 1 and [r["part"] for r in records] == saved


# Properties a third manual mutation audit (2026-12-24) found unasserted: deployment files, seeds and
# streams, optimize and evaluate, config bounds, code_tokens, eq. (5) and the phase modes.


def test_a_profile_needs_at_least_one_run_and_one_training():
    from aiotlib.config import ProfileConfig
    from aiotlib.errors import ConfigError

    ok = dict(name="mine", resolution_m=0.5, mc_runs=1, training_runs=1, densities=[0.1])
    ProfileConfig(**ok).validate(20.0)
    with pytest.raises(ConfigError, match="profile.mc_runs=0 must be >= 1"):
        ProfileConfig(**{**ok, "mc_runs": 0}).validate(20.0)
    with pytest.raises(ConfigError, match="profile.training_runs=0 must be >= 1"):
        ProfileConfig(**{**ok, "training_runs": 0}).validate(20.0)
