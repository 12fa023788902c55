"""Deployment files and the command line: good files, bad files, the optimize contract."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from aiotlib.config import evaluation_grid
from aiotlib.errors import ConfigError
from aiotlib.experiments.optimize import run_optimize
from aiotlib.model.coverage import evaluate_counts
from aiotlib.model.deployment import deployment_from_dict, load_deployment
from aiotlib.model.energy import EnergyModel, simulate_energy


def cli(*args, cwd=None, env=None):
    return subprocess.run([sys.executable, "-m", "aiotlib", *args], capture_output=True, text=True, cwd=cwd, env=env)


def small_file(**extra):
    data = {
        "region_m": [4, 4],
        "sensor": {"fov_deg": 90, "r_max_m": 1.5, "eta_per_m": 1},
        "window_tti": 10,
        "devices": [
            {"x_m": 1.0, "y_m": 1.0, "orientation_deg": 45, "duty_cycle": 0.1},
            {"x_m": 3.0, "y_m": 2.5, "orientation_deg": -135, "duty_cycle": 0.1},
        ],
    }
    data.update(extra)
    return data


@pytest.fixture
def optimized(tmp_path):
    out = tmp_path / "dep.json"
    args = ["method=grid", "scenario.fov_deg=60", "scenario.f_max=0.1", "scenario.n_devices=30", "seed=0",
            f"output={out}", "profile.resolution_m=0.25"]
    outcome, _ = run_optimize(args)
    return out, outcome, args


def test_optimize_writes_the_contract(optimized):
    path, outcome, _ = optimized
    data = json.loads(path.read_text())
    for key in ("region_m", "sensor", "window_tti", "devices", "activity_counts", "reported"):
        assert key in data
    assert len(data["devices"]) == 30 and np.array(data["activity_counts"]).shape == (30, 10)
    rep = data["reported"]
    assert rep["resolution_m"] == 0.25 and rep["runtime_s"] >= 0
    assert rep["mean_effective_coverage"] == pytest.approx(outcome.coverage.mean_effective_coverage)
    assert all(d["duty_cycle"] <= 0.1 for d in data["devices"])


def test_evaluate_reproduces_reported_coverage(optimized):
    path, outcome, _ = optimized
    res = cli("evaluate", str(path))
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["mean_effective_coverage"] == outcome.coverage.mean_effective_coverage
    assert len(out["window_effective_coverage"]) == 10 and not out["simulated"]
    finer = json.loads(cli("evaluate", str(path), "--resolution-m", "0.1").stdout)
    assert finer["resolution_m"] == 0.1
    assert abs(finer["mean_effective_coverage"] - out["mean_effective_coverage"]) < 0.05
    # the finer grid is really used: the kernel on the file's counts at h = 0.1 m gives its numbers
    from aiotlib.model.coverage import Layout, evaluate_counts
    from aiotlib.model.geometry import EvaluationGrid

    dep = load_deployment(path)
    layout = Layout(dep.x_m, dep.y_m, dep.orientation_deg, dep.sensor)
    kernel = evaluate_counts(layout, dep.activity_counts, EvaluationGrid(dep.region_m, 0.1)).window_effective_coverage
    assert finer["window_effective_coverage"] == kernel.tolist()
    assert finer["mean_effective_coverage"] != out["mean_effective_coverage"]


def test_optimize_is_deterministic(optimized, tmp_path):
    path, _, args = optimized
    again = tmp_path / "again.json"
    run_optimize([a if not a.startswith("output=") else f"output={again}" for a in args])
    a, b = json.loads(path.read_text()), json.loads(again.read_text())
    for d in (a, b):
        d["reported"].pop("runtime_s")
        d["config"].pop("output")
    assert a == b
    other = tmp_path / "other.json"
    run_optimize([*[x for x in args if not x.startswith(("output=", "seed="))], "seed=1", f"output={other}"])
    assert json.loads(other.read_text())["activity_counts"] != a["activity_counts"]


def test_activity_counts_up_to_the_energy_bound_are_accepted():
    energy = {"harvest_probability": 0.5, "f_max": 0.1, "battery_capacity_e_act": 1}
    dep = deployment_from_dict(small_file(activity_counts=[[3, 0], [1, 3]], energy=energy, horizon_tti=20))
    assert dep.activity_counts.max() == 3
    # the bound is a hard one: a greedy device (asks in every TTI) never senses more, from a full battery
    # or from empty (harvests drawn TTI by TTI)
    model = EnergyModel(**energy)
    trace = simulate_energy(np.ones((10_000, 50), dtype=bool), model, np.random.default_rng(0))
    per_window = trace.sensed.reshape(1000, 10, 50).sum(axis=1)
    assert 0 < per_window.max() <= 3


def test_evaluate_counts_exactly_and_simulates_without(tmp_path):
    data = small_file(activity_counts=[[1, 0, 2], [0, 3, 1]])
    p = tmp_path / "c.json"
    p.write_text(json.dumps(data))
    out = json.loads(cli("evaluate", str(p), "--resolution-m", "0.5").stdout)
    dep = deployment_from_dict(data)
    exact = evaluate_counts(dep.layout, dep.activity_counts, evaluation_grid(4.0, 0.5, "h"))
    assert out["window_effective_coverage"] == list(exact.window_effective_coverage)
    assert out["precision"] == "float64"
    fast = json.loads(cli("evaluate", str(p), "--resolution-m", "0.5", "--precision", "float32").stdout)
    assert fast["precision"] == "float32"
    np.testing.assert_allclose(fast["window_effective_coverage"], exact.window_effective_coverage, rtol=0, atol=1e-6)
    bad = cli("evaluate", str(p), "--precision", "float16")
    assert bad.returncode != 0 and "--precision" in bad.stderr and "float16" in bad.stderr
    sim = small_file(energy={"harvest_probability": 0.1, "f_max": 0.1}, horizon_tti=100)
    p2 = tmp_path / "s.json"
    p2.write_text(json.dumps(sim))
    r1 = json.loads(cli("evaluate", str(p2), "--resolution-m", "0.5", "--seed", "3").stdout)
    r2 = json.loads(cli("evaluate", str(p2), "--resolution-m", "0.5", "--seed", "3").stdout)
    assert r1 == r2 and r1["simulated"] and len(r1["window_effective_coverage"]) == 10


@pytest.mark.parametrize(
    "mutate,field",
    [
        (lambda d: d.update(colour="red"), "colour"),
        (lambda d: d.pop("window_tti"), "window_tti"),
        (lambda d: d["sensor"].update(fov_deg=400), "fov_deg"),
        (lambda d: d["sensor"].update(fov_deg=0), "fov_deg"),
        (lambda d: d["sensor"].pop("eta_per_m"), "eta_per_m"),
        (lambda d: d["devices"][1].update(x_m=7.5), "devices[1]"),
        (lambda d: d["devices"][0].update(y_m=-0.1), "devices[0]"),
        (lambda d: d["devices"][0].update(duty_cycle="high"), "devices[0].duty_cycle"),
        (lambda d: d["devices"][0].pop("orientation_deg"), "devices[0]"),
        (lambda d: d.update(activity_counts=[[1, 2]]), "activity_counts"),
        (lambda d: d.update(activity_counts=[[1, 2], [3]]), "activity_counts[1]"),
        (lambda d: d.update(activity_counts=[[1, 2], [3, 11]]), "activity_counts[1][1]"),
        (lambda d: d.update(activity_counts=[[1, 2.5], [3, 1]]), "activity_counts[0][1]"),
        (lambda d: d.update(activity_counts=[[1], [3, 1]]), "activity_counts[1] has 2 windows, but activity_counts[0] has 1"),
        (lambda d: d.update(activity_counts=[[1, 2], [3, 1]], horizon_tti=30), "horizon_tti=30 holds 3 windows"),
        # lambda = 0.5, f_max = 0.1: E_H = 0.2 E_act; a full battery of 1 E_act plus 10 harvests pays for 3 TTIs
        (lambda d: d.update(activity_counts=[[1, 2], [4, 1]], energy={"harvest_probability": 0.5, "f_max": 0.1,
                                                                     "battery_capacity_e_act": 1}),
         "activity_counts[1][0]=4 is outside [0, 3] (a full battery"),
        (lambda d: d.update(region_m=[4, 5]), "region_m"),
        (lambda d: d.update(energy={"harvest_probability": 0.1, "f_max": 0.05}), "duty_cycle"),
        (lambda d: d.update(energy={"harvest_probability": 0.1, "f_max": 1.5}), "f_max"),
        (lambda d: d.update(devices=[]), "devices"),
    ],
)
def test_bad_files_name_the_field(tmp_path, mutate, field, cli_in_process):
    data = small_file()
    mutate(data)
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(data))
    with pytest.raises(ConfigError, match=__import__("re").escape(field)):
        load_deployment(p)
    res = cli_in_process("evaluate", str(p))  # the real process prints the same: the test below
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and field in lines[0]
    assert "Traceback" not in res.stderr


def test_the_real_evaluate_process_prints_what_the_in_process_run_prints(tmp_path, cli_in_process):
    data = small_file()
    data["devices"][0]["duty_cycle"] = "high"
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(data))
    real, here = cli("evaluate", str(p)), cli_in_process("evaluate", str(p))
    assert (real.returncode, real.stdout, real.stderr) == (here.returncode, here.stdout, here.stderr) and real.returncode == 2


def test_nan_and_broken_json(tmp_path):
    p = tmp_path / "nan.json"
    p.write_text(json.dumps(small_file()).replace('"x_m": 1.0', '"x_m": NaN'))
    res = cli("evaluate", str(p))
    assert res.returncode == 2 and "x_m" in res.stderr and "finite" in res.stderr  # the field is named
    p.write_text("{not json")
    res = cli("evaluate", str(p))
    assert res.returncode == 2 and "not valid JSON" in res.stderr and "(line 1, column 2)" in res.stderr
    res = cli("evaluate", str(tmp_path / "missing.json"))
    assert res.returncode == 2 and "cannot read" in res.stderr
    data = small_file()
    p.write_text(json.dumps(data))
    res = cli("evaluate", str(p))  # no counts and no energy block: cannot simulate
    assert res.returncode == 2 and "energy" in res.stderr
    res = cli("evaluate", str(p), "--resolution-m", "0.3")
    assert res.returncode == 2 and "--resolution-m" in res.stderr


@pytest.mark.parametrize(
    "override,needle",
    [
        ("scenario.fov_deg=400", "scenario.fov_deg"),
        ("scenario.fov_deg=0", "(0, 360]"),
        ("scenario.f_max=0", "scenario.f_max"),
        ("scenario.f_max=1.5", "(0, 1]"),
        ("scenario.density=-0.5", "scenario.density"),
        ("scenario.n_devices=0", "scenario.n_devices"),
        ("scenario.t_ev_s=0.0005", "scenario.t_ev_s"),
        ("profile.resolution_m=0.3", "profile.resolution_m"),
        ("profile.resolution_m=0.0001", "GiB"),
        ("method.lattice=hexagonal", "method.lattice"),
        ("method.duty_cycle_fraction=2", "method.duty_cycle_fraction"),
        ("method=nonexistent", "Could not find 'method/nonexistent'; available: "  # every conf/method/*.yaml
         + ", ".join(sorted(p.stem for p in (Path(__file__).parents[1] / "conf" / "method").glob("*.yaml")))),
        ("scenario.fov=60", "scenario.fov is not a key of scenario; its keys: battery_capacity_e_act, density,"),
        ("sed=0", "sed is not a key of the optimize config; its keys: method, output, profile, scenario, seed"),
        # a method setting of another method: the error names the method that is selected (grid by default)
        ("method.episodes=200", "method.episodes is not a key of method (method=grid); its keys: duty_cycle_fraction,"),
        ("method=rl method.epsodes=200", "method.epsodes is not a key of method (method=rl); its keys: batch_episodes,"),
        # the profile's open map is empty in quick: an entry is added with +
        ("profile.method_overrides.rl.episodes=3", "profile.method_overrides.rl is not a key of profile.method_overrides "
                                                   "(its keys: none); add an entry with a leading +: "
                                                   "+profile.method_overrides.rl.episodes=3"),
        ("scenario.fov_deg", "Error parsing override 'scenario.fov_deg': missing EQUAL"),
        ("scenario.fov_deg=wide", "scenario.fov_deg"),
        # top-level edits with + and ~, and what Hydra refuses with a ValueError or at resolution
        ("+seedd=3", "seedd is not a key of the optimize config; its keys: method, output, profile, scenario, seed"),
        ("++outptu=y.json", "outptu is not a key of the optimize config"),
        ("~seed", "~seed removes seed, which the optimize config needs"),
        ("~scenario", "~scenario removes scenario, which the optimize config needs"),
        ("method=5", "Config group override must be a string or a list. Got int (a config group such as method="),
        ("profile=[1,2]", "profile=[1,2] is a list: optimize takes one profile (paper | quick | tiny)"),  # was a TypeError from Hydra
        ("method=null", "Got NoneType"),
        ("seed=${oc.env:AIOT_SURELY_UNSET}", "seed: KeyError raised while resolving interpolation"),
        # absurdly fine grids: a named error with a readable size, never an OverflowError or ZeroDivisionError
        ("profile.resolution_m=1e-300", "profile.resolution_m=1e-300 gives more than 1e300 evaluation points and "
                                        "needs more than 1e300 GiB"),
        ("method=lp scenario.region_m=1000 method.candidate_spacing_m=1 method.optimisation_resolution_m=0.05",
         "the coverage matrix of 12,000,000 candidates at method.optimisation_resolution_m=0.05 has about 2.26e+10 "
         "non-zeros and needs 5392.9 GiB"),  # and the settings that shrink it, named
        ("method=lp scenario.region_m=1000 method.candidate_spacing_m=1 method.optimisation_resolution_m=0.05",
         "use a coarser method.optimisation_resolution_m or fewer candidates (a coarser method.candidate_spacing_m"),
        ("method=lp method.optimisation_resolution_m=1e-200", "the coverage matrix of 600 candidates at "
                                                             "method.optimisation_resolution_m=1e-200"),
        ("method=rl method.training_resolution_m=1e-300", "method.training_resolution_m=1e-300 gives more than 1e300"),
        # numbers that are no numbers, limits, and fields the energy model names without their section
        ("scenario.region_m=inf", "scenario.region_m=inf must be a finite number"),
        ("scenario.fov_deg=nan", "scenario.fov_deg=nan must be a finite number"),
        ("method=rl method.mu=-inf", "method.mu=-inf must be a finite number"),
        ("method=lp_rl method.init.budget=inf", "method.init.budget=inf must be a finite number"),
        ("method=rl method.episodes=2199023255552", "method.episodes=2199023255552 must be <= 10,000,000"),
        ("scenario.r_max_m=1e300", "scenario.r_max_m=1e+300 must be at most 1e+06 m"),  # was an OverflowError
        ("method=lp method.cost_per_device=1e300", "method.cost_per_device=1e+300 must be at most 1e+09"),  # HiGHS failed
        ("method=lp method.budget=1e300", "method.budget=1e+300 must be at most 1e+09"),
        ("method.t_on_tti=2199023255552", "method.t_on_tti=2199023255552 must be at most 1000000000"),
        ("scenario.battery_capacity_e_act=2.5 scenario.f_max=0.2 scenario.harvest_probability=0.1",
         "scenario.battery_capacity_e_act=2.5 is not a whole number of energy quanta"),
        # a method's name set on another method's settings: the config group was not switched
        ("method.name=lp", "method.name='lp' is set on the settings of method grid (method.lattice is not a setting of "
                           "lp): choose the method with method=lp"),
        ("method=rl method.name=lp_rl", "method.init.name='grid': rl starts from grid, lp_rl from lp (choose the "
                                        "method with method=lp_rl"),
    ],
)
def test_optimize_rejects_bad_config(tmp_path, override, needle, cli_in_process):
    res = cli_in_process("optimize", *override.split(" "), f"output={tmp_path / 'x.json'}")
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], res.stderr
    assert not (tmp_path / "x.json").exists()


def test_output_may_be_a_number_hydra_reads_as_an_int(tmp_path, cli_in_process, monkeypatch):
    """``output=123`` is a file named 123 (Hydra reads an int); a float or a boolean would not be the
    name as typed (``1e3`` reads as 1000.0), so it is refused with the quoting that keeps it."""
    monkeypatch.chdir(tmp_path)
    res = cli_in_process("optimize", "scenario.n_devices=4", "output=123")
    assert res.returncode == 0 and json.loads(res.stdout)["output"] == "123" and (tmp_path / "123").is_file()
    for value, kind in (("1.5", "a number"), ("true", "a boolean")):
        res = cli_in_process("optimize", "scenario.n_devices=4", f"output={value}")
        assert res.returncode == 2 and f"is read as {kind}, not a file name: quote it" in res.stderr


def test_a_solver_failure_is_one_line_and_writes_nothing(tmp_path, cli_in_process, monkeypatch):
    """A SolverError (HiGHS failed, or its solution failed our check) ends the command with status 1
    and one line, as a bad config ends it with 2, and writes no file."""
    import aiotlib.experiments.optimize as optimize
    from aiotlib.errors import SolverError

    def fail(*args, **kwargs):
        raise SolverError("LP relaxation of eq.13[FoV=60, N=4] failed: (HiGHS Status 2: Model error)")

    monkeypatch.setattr(optimize, "optimize_and_evaluate", fail)
    res = cli_in_process("optimize", "method=lp", "scenario.n_devices=4", f"output={tmp_path / 'x.json'}")
    assert res.returncode == 1 and res.stderr == "error: LP relaxation of eq.13[FoV=60, N=4] failed: (HiGHS Status 2: " \
                                                 "Model error)\n"
    assert not (tmp_path / "x.json").exists()


def test_output_never_replaces_a_device_or_fifo_and_writes_through_a_link(tmp_path, cli_in_process):
    """A rename over the target would turn /dev/null (for every user, as root) or a FIFO into a plain
    file: both are refused before any work; a symbolic link stays a link and its target is written."""
    from aiotlib.model.deployment import atomic_write_bytes

    fifo = tmp_path / "fifo.json"
    os.mkfifo(fifo)
    for target in (os.devnull, str(fifo)):
        res = cli_in_process("optimize", "scenario.n_devices=4", f"output={target}")
        assert res.returncode == 2 and res.stderr.strip().splitlines() == [
            f"error: output={target!r} exists and is not a regular file (a device, a FIFO or a socket); writing it "
            f"atomically would replace it, so give a file name"], res.stderr
        with pytest.raises(ConfigError, match="not a regular file"):
            atomic_write_bytes(target, b"{}")
    assert Path(os.devnull).is_char_device() and fifo.is_fifo()
    real = tmp_path / "sub" / "real.json"
    real.parent.mkdir()
    link = tmp_path / "link.json"
    link.symlink_to(real)  # dangling until written
    res = cli_in_process("optimize", "scenario.n_devices=4", f"output={link}", "profile.resolution_m=0.5")
    assert res.returncode == 0, res.stderr
    assert link.is_symlink() and load_deployment(real).n_devices == 4
    assert not list(tmp_path.glob(".*.tmp")) and not list(real.parent.glob(".*.tmp"))


def test_deployment_files_refuse_what_they_cannot_mean(tmp_path):
    from aiotlib.config import MAX_HORIZON_TTI, MAX_WINDOW_TTI

    for extra, needle in [
        ({"window_tti": MAX_WINDOW_TTI + 1}, "window_tti=1e+07 is more than the 1e+07 TTIs"),
        ({"horizon_tti": MAX_HORIZON_TTI * 10}, "horizon_tti=1e+10 is more than the 1e+09 TTIs"),
    ]:
        with pytest.raises(ConfigError, match=needle.replace("+", "\\+")):
            deployment_from_dict(small_file(**extra))
    data = small_file()
    data["devices"][0]["orientation_deg"] = 1e300  # 1e300 mod 360 is rounding noise
    with pytest.raises(ConfigError, match=r"devices\[0\].orientation_deg=1e\+300 is outside \[-360, 360\]"):
        deployment_from_dict(data)
    data["devices"][0]["orientation_deg"] = -360.0
    assert deployment_from_dict(data).orientation_deg[0] == -360.0
    with pytest.raises(ConfigError, match="/dev/zero is not a regular file"):
        load_deployment("/dev/zero")  # read to its end, it would never end
    with pytest.raises(ConfigError, match=f"deployment file {tmp_path} is not a regular file"):
        load_deployment(tmp_path)


def test_messages_give_readable_sizes():
    from aiotlib.errors import count_text, gib_text

    assert gib_text(3 * 2**30) == "3.0 GiB" and gib_text(4e18 * 2**30) == "4e+18 GiB"
    assert gib_text(10**400) == "more than 1e300 GiB" and gib_text(float("inf")) == "more than 1e300 GiB"
    assert count_text(1600) == "1,600" and count_text(4 * 10**20) == "4e+20" and count_text(10**400) == "more than 1e300"


def test_density_sets_device_count(tmp_path):
    out = tmp_path / "d.json"
    run_optimize(["scenario.density=0.05", f"output={out}", "profile.resolution_m=0.5"])
    assert len(json.loads(out.read_text())["devices"]) == 20


@pytest.mark.parametrize("args, needle", [
    (["--resolution-m", "abc"], "argument --resolution-m: invalid float value: 'abc'"),
    (["--seed", "1.5"], "argument --seed: invalid int value: '1.5'"),
    (["--bogus"], "unrecognized arguments: --bogus"),
])
def test_evaluate_argument_errors_are_one_line(tmp_path, args, needle):
    p = tmp_path / "c.json"
    p.write_text(json.dumps(small_file(activity_counts=[[1, 0], [0, 3]])))
    res = cli("evaluate", str(p), *args)
    assert res.returncode == 2 and res.stderr.strip().splitlines() == [
        f"error: {needle} (see python -m aiotlib evaluate --help)"], res.stderr


@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
def test_evaluate_a_resolution_that_is_not_finite_says_so(tmp_path, value, cli_in_process):
    p = tmp_path / "c.json"
    p.write_text(json.dumps(small_file(activity_counts=[[1, 0], [0, 3]])))
    res = cli_in_process("evaluate", str(p), f"--resolution-m={value}")  # (-inf alone would read as an option)
    assert res.returncode == 2 and res.stderr == f"error: --resolution-m={float(value)!r} must be a finite number\n"


def test_a_bad_resolution_from_the_file_names_the_file(tmp_path):
    p = tmp_path / "fine.json"
    p.write_text(json.dumps(small_file(activity_counts=[[1, 0], [0, 3]], reported={"resolution_m": 1e-5})))
    res = cli("evaluate", str(p))
    (line,) = res.stderr.strip().splitlines()
    assert res.returncode == 2 and line.startswith(f"error: {p}: reported.resolution_m=1e-05 gives")
    assert line.endswith("use a coarser reported.resolution_m (or pass --resolution-m)")


def test_optimize_checks_only_the_profile_resolution(tmp_path):
    # a 5 m region gives quick's smallest density (0.01 /m^2) no device, and mc_runs is a sweep's
    # setting: neither is optimize's business (the profile gives it only the evaluation resolution)
    out = tmp_path / "small.json"
    run_optimize(["scenario.region_m=5", "scenario.n_devices=4", "profile.mc_runs=0", "profile.resolution_m=0.5",
                  f"output={out}"])
    assert len(json.loads(out.read_text())["devices"]) == 4
    with pytest.raises(ConfigError, match="profile.resolution_m=0.3 does not divide the region"):
        run_optimize(["scenario.region_m=5", "profile.resolution_m=0.3", f"output={out}"])


def test_optimize_help_and_file_named_in_simulation_errors(tmp_path):
    res = cli("optimize", "--help")
    assert res.returncode == 0 and "method=NAME" in res.stdout and "method_overrides" in res.stdout
    from aiotlib.methods import METHODS

    listed = next(line for line in res.stdout.splitlines() if "method=NAME" in line)
    assert set(listed.split()[1:-1]) - {"|"} == set(METHODS)  # every registered method, from conf/method/
    assert "  profile=NAME          paper | quick | tiny (default quick)" in res.stdout
    p = tmp_path / "no_energy.json"
    p.write_text(json.dumps(small_file()))  # no activity_counts and no energy: nothing to simulate with
    res = cli("evaluate", str(p))
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1 and lines[0].startswith(f"error: {p}:") and "energy" in lines[0]


@pytest.mark.parametrize(
    "content, needle",
    [
        (b"\xff\xfe{}", "not UTF-8"),
        (b'{"region_m": ' + b"[" * 100_000 + b"]" * 100_000 + b"}", "nested too deeply"),
        (json.dumps(small_file()).replace('"x_m": 1.0', '"x_m": ' + "9" * 400).encode(), "too large"),
        (json.dumps(small_file()).replace('"x_m": 1.0', '"x_m": ' + "9" * 5000).encode(), "4300 digits"),
        (json.dumps(small_file(reported={"resolution_m": "abc"})).encode(), "reported.resolution_m"),
        (json.dumps(small_file(reported={"resolution_m": True})).encode(), "reported.resolution_m"),
        (json.dumps(small_file(energy={"harvest_probability": 0.5, "f_max": 2})).encode(),
         "energy.f_max=2.0 is outside the allowed range (0, 1]"),
        (json.dumps(small_file(energy={"harvest_probability": 0, "f_max": 0.1})).encode(),
         "energy.harvest_probability=0.0 is outside the allowed range (0, 1]"),
        (json.dumps(small_file(energy={"harvest_probability": 0.5, "f_max": 0.1, "battery_capacity_e_act": 0.5})).encode(),
         "energy.battery_capacity_e_act=0.5 must be"),
    ],
)
def test_unreadable_files_give_one_line(tmp_path, content, needle):
    p = tmp_path / "odd.json"
    p.write_bytes(content)
    res = cli("evaluate", str(p))
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1 and lines[0].startswith(f"error: {p}") and needle in lines[0]


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_written_files_follow_the_umask(tmp_path, umask, mode):
    """Atomic writes go through a private temporary file; the result has the mode ``open`` would give."""
    from aiotlib.model.deployment import atomic_write_text

    old = os.umask(umask)
    try:
        atomic_write_text(tmp_path / "sub" / "out.json", "{}\n")
    finally:
        os.umask(old)
    assert (tmp_path / "sub" / "out.json").stat().st_mode & 0o777 == mode
    assert (tmp_path / "sub" / "out.json").read_text() == "{}\n"


def test_evaluate_says_when_a_seed_is_unused_and_the_bare_command_prints_usage_as_an_error(tmp_path):
    """A file with activity_counts is evaluated as recorded: a --seed passed with it is named unused
    on stderr (the output is that of no seed); ``python -m aiotlib`` alone prints its usage on stderr."""
    p = tmp_path / "c.json"
    p.write_text(json.dumps(small_file(activity_counts=[[1, 0, 2], [0, 3, 1]])))
    plain = cli("evaluate", str(p), "--resolution-m", "0.5")
    seeded = cli("evaluate", str(p), "--resolution-m", "0.5", "--seed", "3")
    assert plain.returncode == seeded.returncode == 0 and plain.stderr == ""
    assert seeded.stdout == plain.stdout
    assert seeded.stderr.startswith("warning: --seed=3 is unused") and "activity_counts" in seeded.stderr
    sim = tmp_path / "s.json"
    sim.write_text(json.dumps(small_file(energy={"harvest_probability": 0.1, "f_max": 0.1}, horizon_tti=100)))
    simulated = cli("evaluate", str(sim), "--resolution-m", "0.5", "--seed", "3")
    assert simulated.returncode == 0 and simulated.stderr == ""
    bare = cli()
    assert bare.returncode == 2 and bare.stdout == "" and "usage: python -m aiotlib" in bare.stderr
    helped = cli("--help")
    assert helped.returncode == 0 and "usage: python -m aiotlib" in helped.stdout and helped.stderr == ""


def test_optimize_warms_up_before_the_run_it_reports(tmp_path):
    """In a fresh process the RL environment's compiled kernels load from numba's cache on first
    call (about 0.3 s); the CLI's warm-up run loads them before the reported run's clock starts, so
    the second ``_train`` of the process (the reported one) finds them loaded, the first (the
    warm-up) does not."""
    out = tmp_path / "w.json"
    code = (
        "import aiotlib.__main__ as cli\n"
        "from aiotlib.methods import rl\n"
        "from aiotlib.model import jit\n"
        "seen = []\n"
        "real = rl._train\n"
        "rl._train = lambda *a: (seen.append(bool(jit.periodic_window_counts.signatures)), real(*a))[1]\n"
        f"assert cli.main(['optimize', 'method=rl', 'scenario.n_devices=4', 'method.episodes=8', "
        f"'method.batch_episodes=4', 'profile=tiny', 'output={out}']) == 0\n"
        "print(seen)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=Path(__file__).resolve().parents[1])
    assert res.stdout.strip().splitlines()[-1] == "[False, True]", res.stdout


def test_warm_up_leaves_the_reported_run_unchanged(tmp_path):
    from aiotlib.__main__ import main

    args = ["method=lp_rl", "scenario.n_devices=6", "method.episodes=8", "method.batch_episodes=4", "profile=tiny",
            "seed=3"]
    run_optimize([*args, f"output={tmp_path / 'cold.json'}"])
    assert main(["optimize", *args, f"output={tmp_path / 'warm.json'}"]) == 0
    cold, warm = (json.loads((tmp_path / f"{name}.json").read_text()) for name in ("cold", "warm"))
    for data in (cold, warm):
        data["reported"].pop("runtime_s"), data["reported"].pop("runtime_breakdown_s")
        data["reported"]["method"].pop("convergence_time_s")
        data["config"].pop("output")
    assert cold["devices"] == warm["devices"] and cold["activity_counts"] == warm["activity_counts"]
    assert cold == warm


def test_warm_up_runs_only_where_a_first_run_loads_kernels(monkeypatch):
    import aiotlib.__main__ as cli
    import aiotlib.methods as methods
    from aiotlib.config import compose

    def warm_up(overrides):
        return cli.warm_up(compose("optimize", overrides))

    calls = []
    monkeypatch.setattr(methods, "method_function", lambda name: lambda scenario, method, rng: calls.append(
        (name, scenario.region_m, scenario.devices, getattr(method, "episodes", None))))
    assert not warm_up(["method=grid"]) and not warm_up(["method=lp"])
    assert not warm_up(["method=rl", "scenario.fov_deg=0"]) and not warm_up(["method=rl", "seed=x"])
    assert calls == []
    assert warm_up(["method=rl", "method.episodes=500"])
    assert calls.pop() == ("rl", cli.WARM_UP_REGION_M, 4, 4)  # small: 4 devices, 4 episodes, an 8 m region
    assert warm_up(["method=decay_greedy", "scenario.region_m=6"])
    assert calls.pop() == ("decay_greedy", 6.0, 4, None)  # a region smaller than 8 m is kept
    # a 5 m lattice does not divide 8 m: the warm-up falls back to the scenario's own region
    assert warm_up(["method=decay_greedy", "method.candidate_spacing_m=5"])
    assert calls.pop() == ("decay_greedy", 20.0, 4, None)


def test_a_slow_lp_is_announced_with_the_settings_that_shrink_it():
    from aiotlib.__main__ import LP_NOTICE_ANY_COVER_NONZEROS, LP_NOTICE_COVER, LP_NOTICE_NONZEROS
    from aiotlib.__main__ import lp_notice as notice_of
    from aiotlib.config import compose

    def lp_notice(overrides):
        return notice_of(compose("optimize", overrides))


    assert lp_notice(["method=lp"]) is None  # the paper's 20 m region: about 11,000 non-zeros (the coarse set)
    assert lp_notice(["method=grid", "scenario.region_m=30", "scenario.n_devices=180"]) is None
    assert lp_notice(["method=lp", "scenario.region_m=30", "scenario.n_devices=180", "scenario.fov_deg=0"]) is None
    note = lp_notice(["method=lp", "scenario.region_m=30", "scenario.n_devices=180", "method.candidate_spacing_m=1"])
    # 30 x 30 positions x 12 orientations; 60 x 60 points; a 60 deg sector of 3 m: 4.71 m^2, 18.8 points;
    # 180 sectors of 4.71 m^2 on 900 m^2
    assert "M = 10,800 candidates, P = 3,600 points, about 204,000 non-zeros" in note and "L^2 = 0.94;" in note
    assert "method.candidate_spacing_m=2 method.orientation_step_deg=60" in note and "method=decay_greedy" in note
    note = lp_notice(["method=lp_rl", "scenario.region_m=50", "scenario.n_devices=166", "scenario.fov_deg=180"])
    assert "M = 10,000 candidates" in note and "method.init.orientation_step_deg=180" in note
    # large, but far from one cover (150 sectors on 2,500 m^2: 0.28; FoV 360 deg, 625 devices: 7.1)
    assert lp_notice(["method=lp", "scenario.region_m=50", "scenario.n_devices=150"]) is None
    assert lp_notice(["method=lp", "scenario.region_m=50", "scenario.n_devices=625", "scenario.fov_deg=360"]) is None
    # one cover, but the coarse candidate set: 625 x 6 x 18.8 = 71,000 non-zeros
    assert lp_notice(["method=lp", "scenario.region_m=50", "scenario.n_devices=500", "method.candidate_spacing_m=2",
                      "method.orientation_step_deg=60"]) is None
    assert 91_000 < LP_NOTICE_NONZEROS < 204_000 and LP_NOTICE_COVER[0] < 0.94 < LP_NOTICE_COVER[1]
    # where the rule already took the coarse set (80 m, FoV 60 deg: 1,600 x 6 x 18.8 = 181,000), it is not offered
    note = lp_notice(["method=lp", "scenario.region_m=80", "scenario.n_devices=1300"])
    assert "M = 9,600 candidates" in note and "candidate_spacing_m" not in note
    assert "Smaller: a coarser method.optimisation_resolution_m, or method=decay_greedy" in note
    # far from one cover, but very large: 1,000 m with 100 devices (cover 0.0013), 500 x 500 x 6 x 18.8 = 2.8e7
    note = lp_notice(["method=lp", "scenario.region_m=1000"])
    assert "M = 1,500,000 candidates, P = 4,000,000 points, about 28,274,000 non-zeros); HiGHS takes about 4-6 us" in note
    assert "cover the region once" not in note and "method=decay_greedy" in note
    assert lp_notice(["method=lp", "scenario.region_m=300"]) is None  # 2.5e6 non-zeros: 10.6 s
    assert 2.6e6 < LP_NOTICE_ANY_COVER_NONZEROS < 2.8e7


def test_optimize_prints_the_large_lp_note_on_stderr(tmp_path, cli_in_process, monkeypatch):
    import aiotlib.__main__ as cli

    monkeypatch.setattr(cli, "LP_NOTICE_NONZEROS", 1)  # any LP near one cover: the notice path without a slow LP
    monkeypatch.setattr(cli, "LP_NOTICE_COVER", (0.0, 10.0))
    res = cli_in_process("optimize", "method=lp", "scenario.n_devices=10", "profile=tiny", f"output={tmp_path / 'l.json'}")
    assert res.returncode == 0, res.stderr
    assert res.stderr.startswith("note: the LP relaxation may take minutes") and len(res.stderr.strip().splitlines()) == 1
    assert json.loads(res.stdout)["output"].endswith("l.json")  # stdout keeps its one JSON line


def test_the_coarse_spacing_hint_divides_the_region():
    from aiotlib.__main__ import coarse_spacing_m
    from aiotlib.model.geometry import whole_cells

    for region_m, spacing_m in ((20, 2.0), (25, 2.5), (30, 2.0), (44, 2.0), (45, 2.5), (7, 7 / 3)):
        assert coarse_spacing_m(region_m) == pytest.approx(spacing_m)
        whole_cells(region_m, coarse_spacing_m(region_m), "spacing")  # raises where it does not divide


def test_ctrl_c_ends_optimize_inside_the_lp_solver(tmp_path):
    """HiGHS runs a large LP relaxation for minutes without returning to Python, where KeyboardInterrupt
    would wait for it (the LP below takes about 4 min on the project's VM); ``python -m aiotlib``
    ends within its grace period after SIGINT, with status 130, one line and no file."""
    import signal

    out = tmp_path / "never.json"
    proc = subprocess.Popen([sys.executable, "-m", "aiotlib", "optimize", "method=lp", "scenario.region_m=40",
                             "scenario.n_devices=320", "method.candidate_spacing_m=1", f"output={out}"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    import threading

    guard = threading.Timer(120.0, proc.kill)  # readline has no timeout: never hang the suite
    guard.start()
    try:
        note = proc.stderr.readline()  # printed just before the method starts
        assert note.startswith("note: the LP relaxation may take minutes"), note
        import time

        time.sleep(1.0)  # into the relaxation (the matrix takes 0.06 s)
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        guard.cancel()
        proc.kill()
    assert proc.returncode == 130 and stdout == ""
    assert stderr.strip() == "interrupted", stderr
    assert not out.exists() and not list(tmp_path.iterdir())


def test_a_ctrl_c_after_the_result_changes_nothing(tmp_path):
    """A Ctrl-C sent as soon as the result line is read lands, nearly always, in the interpreter's
    teardown, where it printed a KeyboardInterrupt traceback from the atexit handlers: now the run
    ends as it would have (status 0, nothing on stderr). Where it lands before ``main`` has returned
    (a loaded machine), it is an interrupt like any other: one line and status 130. Never a traceback;
    the file is written either way."""
    import signal

    out = tmp_path / "g.json"
    proc = subprocess.Popen([sys.executable, "-m", "aiotlib", "optimize", "method=grid", f"output={out}"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert json.loads(line)["output"] == str(out) and out.exists()
    assert (proc.returncode, stderr) in ((0, ""), (130, "interrupted\n")), (proc.returncode, stderr)


def test_ctrl_c_in_python_code_is_one_line_too(cli_in_process, monkeypatch):
    import aiotlib.experiments.optimize as optimize

    def interrupted(argv):
        raise KeyboardInterrupt

    monkeypatch.setattr(optimize, "run_optimize", interrupted)
    res = cli_in_process("optimize", "method=grid")
    assert res.returncode == 130 and res.stderr == "interrupted\n" and res.stdout == ""


def test_profile_settings_optimize_does_not_use_get_a_note(cli_in_process, tmp_path):
    """optimize takes only profile.resolution_m from the profile; profile.mc_runs=100 changed nothing
    without a word."""
    res = cli_in_process("optimize", "profile=tiny", "profile.mc_runs=100", "profile.method_overrides.rl.episodes=3",
                         "profile.mc_runs=5", "profile.resolution_m=1.0", f"output={tmp_path / 'g.json'}")
    assert res.returncode == 0, res.stderr
    notes = [line for line in res.stderr.splitlines() if "is not used by optimize" in line]
    assert [n.split()[1] for n in notes] == ["profile.mc_runs", "profile.method_overrides.rl.episodes"]
    assert json.loads((tmp_path / "g.json").read_text())["reported"]["resolution_m"] == 1.0
    res = cli_in_process("optimize", "profile=tiny", "profile.resolution_m=1.0", f"output={tmp_path / 'h.json'}")
    assert res.returncode == 0 and "not used" not in res.stderr


def test_ctrl_c_inside_compiled_code_is_one_line_and_status_130(cli_in_process, compiled_code_interrupted,
                                                                  monkeypatch):
    import aiotlib.experiments.optimize as optimize
    from aiotlib.__main__ import caused_by_interrupt

    def interrupted(argv):
        raise compiled_code_interrupted()

    monkeypatch.setattr(optimize, "run_optimize", interrupted)
    res = cli_in_process("optimize", "method=grid")
    assert res.returncode == 130 and res.stderr == "interrupted\n" and res.stdout == ""
    assert caused_by_interrupt(compiled_code_interrupted())
    assert not caused_by_interrupt(SystemError("a bug of its own"))
    try:  # a KeyboardInterrupt in the context (raised while handling it) counts too
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt:
            raise SystemError("during the interrupt")
    except SystemError as exc:
        assert caused_by_interrupt(exc)


def test_a_system_error_of_its_own_is_not_called_an_interrupt(monkeypatch):
    import aiotlib.__main__ as cli
    import aiotlib.experiments.optimize as optimize

    def broken(argv):
        raise SystemError("a bug of its own")

    monkeypatch.setattr(optimize, "run_optimize", broken)
    with pytest.raises(SystemError, match="a bug of its own"):
        cli.main(["optimize", "method=grid"])


def test_interrupted_is_one_line_for_a_ctrl_c_and_raises_any_other_system_error(capsys, compiled_code_interrupted,
                                                                               monkeypatch):
    """``interrupted``, which optimize/evaluate, the figure driver and the sweep return from their
    ``except (KeyboardInterrupt, SystemError)``: one line and 130 for a KeyboardInterrupt or a
    compiled function's SystemError; any other SystemError raised, in the driver too."""
    from aiotlib.__main__ import INTERRUPTED, interrupted
    from aiotlib.experiments import run_figures

    assert interrupted(KeyboardInterrupt()) == interrupted(compiled_code_interrupted()) == INTERRUPTED == 130
    assert capsys.readouterr().err == "interrupted\n" * 2
    with pytest.raises(SystemError, match="of its own"):
        interrupted(SystemError("a bug of its own"))

    def broken(argv, execute_notebooks=True):
        raise SystemError("a bug of its own")

    monkeypatch.setattr(run_figures, "run", broken)
    with pytest.raises(SystemError, match="of its own"):
        run_figures.main(["profile=tiny"])
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize("override, needle", [
    ("method=[grid,lp]", "method=[grid,lp] is a list: optimize takes one method (decay_greedy | grid | lp | lp_rl | rl)"),
    ("profile=[tiny,quick]", "optimize takes one profile (paper | quick | tiny)"),
    ("scenario.region_m=[20,20]", "scenario.region_m=[20,20] is a list: it is the side L (m) of the square region"),
])
def test_a_list_where_optimize_takes_one_value_is_one_line(override, needle, cli_in_process, tmp_path):
    res = cli_in_process("optimize", override, cwd=tmp_path)
    assert res.returncode == 2 and res.stderr.startswith("error: ") and needle in res.stderr, res.stderr
    assert res.stderr.count("\n") == 1 and list(tmp_path.iterdir()) == []
    assert cli_in_process("optimize", "scenario.region_m=8", "scenario.n_devices=4", "profile=tiny",
                          f"output={tmp_path / 'ok.json'}").returncode == 0  # one number is fine


def test_optimize_notes_a_training_far_above_the_defaults_work():
    from aiotlib.__main__ import rl_notice
    from aiotlib.config import compose

    def note(*overrides):
        return rl_notice(compose("optimize", list(overrides)))

    assert note("method=rl") is None and note("method=lp_rl") is None and note("method=lp") is None
    assert note("method=rl", "scenario.fov_deg=400") is None  # bad input: the run names it
    fine = note("method=rl", "scenario.n_devices=5", "method.training_resolution_m=0.01")  # 26.6-33.5 s here
    # 960 episodes x 2000^2 grid points; 960 x 5 devices x (pi 3^2 / 6) / 0.01^2 sector points x 3 windows
    assert fine.startswith("note: the training may take up to a minute or more: 960 episodes of 5 devices on a training "
                           "grid of 4,000,000 points (method.training_resolution_m=0.01), about 3.8e+09 grid-point "
                           "visits, up to 6.8e+08 point-window updates and 1.4e+06 energy requests")
    long = note("method=lp_rl", "method.training_horizon_s=300")  # 960 x 100 x 300,000 TTIs x 0.1
    assert "and 2.9e+09 energy requests (method.training_horizon_s=300)" in long
    # an upper bound: 4.6 s here (few devices leave their count of one request a window), and f_max = 0.5 at 20 ms 17.4 s
    many = note("method=rl", "scenario.n_devices=400", "scenario.fov_deg=360", "scenario.t_ev_s=0.01")
    assert "up to 1.3e+10 point-window updates" in many and many.endswith("(the updates are an upper bound: README \"Larger regions\")")
    # 3.3e8 window updates, few devices leave their modal count of one request a window: 0.22 s here
    assert note("method=rl", "scenario.t_ev_s=0.01", "scenario.density=0.05", "scenario.fov_deg=180") is None
    # the terms add up: 6.5e9 window updates (0.65 of theirs) with 1.2e8 requests (0.12) is below, with 5.8e8 (0.58) above
    base = ("method=rl", "scenario.n_devices=400", "scenario.fov_deg=360", "scenario.t_ev_s=0.02")
    assert note(*base) is None
    assert "up to 6.5e+09 point-window updates and 5.8e+08 energy requests" in note(*base, "scenario.f_max=0.5")


def test_a_repeated_override_is_named_and_the_last_one_used(cli_in_process, tmp_path):
    out = tmp_path / "d.json"
    res = cli_in_process("optimize", "profile=tiny", "scenario.n_devices=4", "scenario.fov_deg=60", "scenario.fov_deg=90",
                         f"output={out}")
    assert res.returncode == 0, res.stderr
    assert res.stderr.splitlines() == ["note: scenario.fov_deg is given 2 times (60, 90): the last, 90, is used"]
    assert json.loads(out.read_text())["sensor"]["fov_deg"] == 90


def test_compose_itself_names_a_list_given_to_a_config_group():
    """The figure driver and the sweeps compose without the CLI's own check: Hydra's TypeError is named too."""
    from aiotlib.config import compose

    with pytest.raises(ConfigError, match=r"profile=\[1,2\]: a config group names one of its files"):
        compose("optimize", ["profile=[1,2]"])


def test_the_exact_milp_says_its_time_limit_and_when_it_stopped_there(cli_in_process, tmp_path):
    out = tmp_path / "milp.json"
    res = cli_in_process("optimize", "method=lp", "method.exact_milp=true", "method.milp_time_limit_s=1", "profile=tiny",
                         "scenario.region_m=12", "scenario.n_devices=12", f"output={out}")
    lines = res.stderr.splitlines()
    assert lines[0] == "note: method.exact_milp=true solves eq. (13) by branch and bound, for up to method.milp_time_limit_s=1 s"
    if res.returncode == 1:  # a much slower machine: no incumbent within 1 s (here one comes in 0.2 s, optimality in 2.4 s)
        assert len(lines) == 2 and "Time limit reached" in lines[1] and not out.exists()
        return
    assert res.returncode == 0, res.stderr
    reported = json.loads(out.read_text())["reported"]["method"]
    if reported["milp_optimal"]:  # a much faster machine proved it within 1 s: then no second note
        assert len(lines) == 1
        return
    assert reported["milp_gap"] > 0  # here: 1 s does not prove this instance
    assert len(lines) == 2 and lines[1].startswith(f"note: the exact MILP stopped at its time limit with a relative gap of "
                                                   f"{reported['milp_gap']:.3g} ")


def test_an_unknown_command_or_a_bare_word_after_optimize_is_one_line(cli_in_process):
    res = cli_in_process("frobnicate")
    assert res.returncode == 2 and res.stderr == "error: unknown command 'frobnicate'; use evaluate or optimize\n"
    res = cli_in_process("optimize", "--method=lp")
    assert res.returncode == 2 and res.stderr == "error: optimize takes Hydra overrides key=value, not '--method=lp'\n"
    res = cli_in_process("optimize", "lp")  # Hydra's own parser names the word
    assert res.returncode == 2 and res.stderr.startswith("error: Error parsing override 'lp'")
    assert res.stderr.count("\n") == 1 and res.stdout == ""


@pytest.mark.parametrize("method, extra", [("grid", ["method.orientation=random", "method.lattice=triangular"]),
                                           ("lp", []), ("rl", ["method.episodes=32"]),
                                           ("lp_rl", ["method.episodes=32"]), ("decay_greedy", [])])
def test_two_processes_give_the_same_deployment_bit_for_bit(method, extra, tmp_path):
    """The same config and seed in two fresh processes, with different string-hash seeds (so no set or
    dict order can leak into a result), write the same deployment file, to the last bit of every
    number; only the wall times and the output name differ (grid: its random orientations and the
    random phases of the evaluation come from the seed too)."""
    args = ["optimize", f"method={method}", "profile=tiny", "scenario.n_devices=6", "scenario.fov_deg=90",
            "seed=3", *extra]
    files = []
    for hash_seed in ("0", "1"):
        out = tmp_path / f"{method}-{hash_seed}.json"
        res = cli(*args, f"output={out}", env={**os.environ, "PYTHONHASHSEED": hash_seed})
        assert res.returncode == 0, res.stderr[-2000:]
        data = json.loads(out.read_text())
        for timing in ("runtime_s", "runtime_breakdown_s"):  # wall times: the only fields allowed to differ
            data["reported"].pop(timing)
        data["reported"].get("method", {}).pop("convergence_time_s", None)
        data["config"].pop("output")
        files.append(json.dumps(data, sort_keys=True))
    assert files[0] == files[1]


# Properties a third manual mutation audit (2026-12-24) found unasserted: deployment files, seeds and
# streams, optimize and evaluate, config bounds, code_tokens, eq. (5) and the phase modes.


def test_a_failed_atomic_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path, monkeypatch):
    import os

    from aiotlib.model import deployment

    target = tmp_path / "out.json"
    target.write_text("old\n")

    def broken_replace(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", broken_replace)
    with pytest.raises(OSError):
        deployment.atomic_write_text(target, "new\n")
    assert target.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]  # no .out.json.*.tmp left behind


def test_optimize_reports_its_seed(tmp_path):
    import json

    from aiotlib.experiments.optimize import run_optimize

    out = tmp_path / "d.json"
    run_optimize(["method=grid", "scenario.region_m=4", "scenario.n_devices=4", "seed=7", f"output={out}",
                  "profile.resolution_m=0.5"])
    rep = json.loads(out.read_text())["reported"]
    assert rep["seed"] == 7 and isinstance(rep["config_hash"], str)


def test_evaluate_defaults_to_the_reported_resolution_else_5_cm_and_prints_it(tmp_path, cli_in_process):
    import json

    from aiotlib.model.coverage import evaluate_counts
    from aiotlib.model.deployment import deployment_from_dict
    from aiotlib.model.geometry import EvaluationGrid

    counts = [[1, 0, 2], [0, 3, 1]]
    for reported, h in (({}, 0.05), ({"resolution_m": 0.5}, 0.5)):
        data = small_file(activity_counts=counts, reported=reported)
        p = tmp_path / "c.json"
        p.write_text(json.dumps(data))
        res = cli_in_process("evaluate", str(p))
        assert res.returncode == 0, res.stderr
        out = json.loads(res.stdout)
        assert out["resolution_m"] == h
        dep = deployment_from_dict(data)
        exact = evaluate_counts(dep.layout, dep.activity_counts, EvaluationGrid(4.0, h)).window_effective_coverage
        assert out["window_effective_coverage"] == exact.tolist()


def test_evaluate_simulates_with_the_seed_it_is_given(tmp_path, cli_in_process):
    """A file without activity_counts is operated with --seed (default 0): the same seed gives the
    same numbers, another seed another operation."""
    import json

    data = small_file(energy={"harvest_probability": 0.5, "f_max": 0.5}, horizon_tti=1000, window_tti=100)
    for dev in data["devices"]:
        dev["duty_cycle"] = 0.5
    p = tmp_path / "s.json"
    p.write_text(json.dumps(data))

    def run(*seed):
        res = cli_in_process("evaluate", str(p), "--resolution-m", "0.5", *seed)
        assert res.returncode == 0, res.stderr
        out = json.loads(res.stdout)
        assert out["simulated"]
        return out["window_effective_coverage"]

    assert run("--seed", "3") == run("--seed", "3")
    assert run("--seed", "3") != run("--seed", "4")
    assert run() == run("--seed", "0")


def test_optimize_says_so_when_every_device_ends_switched_off(cli_in_process, tmp_path):
    """New-user finding: ``optimize method=rl scenario.n_devices=1`` returned coverage 0, every duty
    cycle 0, status 0 and not a word; now one note names the reason. A grid run has no such note."""
    res = cli_in_process("optimize", "method=rl", "scenario.n_devices=1", "profile=tiny", f"output={tmp_path / 'r.json'}")
    assert res.returncode == 0, res.stderr
    saved = json.loads((tmp_path / "r.json").read_text())
    off = all(d["duty_cycle"] == 0 for d in saved["devices"])
    notes = [line for line in res.stderr.splitlines() if "duty cycle 0" in line]
    assert notes == (["note: every one of the 1 devices has duty cycle 0, so nothing is sensed: "
                                          "eq. (11)'s energy term pays for sleep, and where a few devices cover little "
                                          "the training can switch them all off (README 'At a glance', 'RL and LP+RL')"]
                                         if off else [])
    assert off  # the case the note is for (one device of 3 m range on 20 x 20 m: the energy term wins)
    res = cli_in_process("optimize", "method=grid", "scenario.n_devices=1", "profile=tiny", f"output={tmp_path / 'g.json'}")
    assert res.returncode == 0 and "duty cycle 0" not in res.stderr
