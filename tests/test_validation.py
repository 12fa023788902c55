"""Bad input to the Python API and the command line: a clear, early ConfigError naming the parameter,
never a crash, a hang or a wrong number (the cases of the bad-input review)."""

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest

from aiotlib.errors import ConfigError
from aiotlib.methods.lp import make_candidates
from aiotlib.model.coverage import Footprint, Layout, evaluate_counts, footprints, pack_footprints
from aiotlib.model.deployment import deployment_from_dict, load_deployment, save_deployment
from aiotlib.model.energy import (EnergyModel, periodic_requests, simulate_energy, simulate_periodic_counts,
                                  static_window_counts, window_counts)
from aiotlib.model.geometry import EvaluationGrid, Sensor, orientation_set
from aiotlib.model.operation import operate_static_schedule
from aiotlib.rng import derive_rng

SENSOR = Sensor(60.0, 3.0, 1.0)
GRID = EvaluationGrid(20.0, 0.5)
ENERGY = EnergyModel(0.1, 0.1, 10.0)


def layout(x=(1.0, 5.0), y=(1.0, 5.0), o=(0.0, 90.0), sensor=SENSOR):
    return Layout(np.asarray(x), np.asarray(y), np.asarray(o), sensor)


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        ({"o": (0.0,)}, "layout.orientation_deg has 1 entries, expected 2"),  # was a segfault in the kernel
        ({"y": (1.0,)}, "layout.y_m has 1 entries"),  # was a silently wrong coverage
        ({"x": (1.0, 5.0, 7.0)}, "layout.y_m has 2 entries, expected 3"),
        ({"x": [[1.0, 5.0]]}, "layout.x_m must be a 1-D array"),
        ({"x": (np.nan, 5.0)}, "layout.x_m has non-finite"),
        ({"o": (0.0, np.inf)}, "layout.orientation_deg has non-finite"),
        ({"x": ("a", "b")}, "layout.x_m must be a 1-D array of numbers"),
        ({"sensor": None}, "layout.sensor must be a Sensor"),
    ],
)
def test_layout_is_checked_when_built(kwargs, needle):
    with pytest.raises(ConfigError, match=needle.replace("(", r"\(").replace(")", r"\)")):
        layout(**kwargs)


def test_a_valid_layout_keeps_its_arrays():
    x = np.array([1.0, 5.0], dtype=np.float32)
    lay = layout(x=x)
    assert lay.x_m is x  # neither copied nor converted (the kernels' numbers stay the same)


@pytest.mark.parametrize(
    "counts, needle",
    [
        (np.array([["a", "b"], ["c", "d"]]), "counts must be integers"),
        (np.array([[1.5, 2.0], [1.0, 1.0]]), "whole numbers"),
        (np.array([[np.nan, 2.0], [1.0, 1.0]]), "whole numbers"),
        (np.array([[True, False], [True, True]]), "counts must be integers"),
        (np.array([[2**62, 1], [1, 1]], dtype=np.int64), "at most"),
        (np.array([[2**64 - 1, 1], [1, 1]], dtype=np.uint64), "at most"),
        (np.zeros((2, 0), dtype=np.int64), "no window"),
        (np.array([[-1, 1], [1, 1]]), ">= 0"),
    ],
)
def test_counts_are_checked(counts, needle):
    with pytest.raises(ConfigError, match=needle):
        evaluate_counts(layout(), counts, GRID)


def test_float_counts_with_whole_values_give_the_integer_result():
    counts = np.array([[3, 0], [1, 2]])
    a = evaluate_counts(layout(), counts, GRID).window_effective_coverage
    b = evaluate_counts(layout(), counts.astype(np.float64), GRID).window_effective_coverage
    np.testing.assert_array_equal(a, b)


def test_evaluate_counts_checks_its_arguments():
    counts = np.ones((2, 3), dtype=np.int64)
    with pytest.raises(ConfigError, match="grid must be an EvaluationGrid"):
        evaluate_counts(layout(), counts, None)
    with pytest.raises(ConfigError, match="layout must be a Layout"):
        evaluate_counts(None, counts, GRID)
    with pytest.raises(ConfigError, match=r"device 1 at \(25, 5\) m lies outside the region"):
        evaluate_counts(layout(x=(1.0, 25.0)), counts, GRID)
    # on the boundary is inside
    evaluate_counts(layout(x=(0.0, 20.0), y=(20.0, 0.0)), counts, GRID)


def test_precomputed_footprints_must_belong_to_the_layout_and_grid():
    lay, counts = layout(), np.array([[3, 0, 1], [1, 2, 2]])
    want = evaluate_counts(lay, counts, GRID).window_effective_coverage
    fps = footprints(lay, GRID)
    np.testing.assert_array_equal(evaluate_counts(lay, counts, GRID, fps=fps).window_effective_coverage, want)
    np.testing.assert_array_equal(
        evaluate_counts(lay, counts, GRID, packed=pack_footprints(fps)).window_effective_coverage, want)
    other_grid = footprints(lay, EvaluationGrid(20.0, 0.25))  # was a silently wrong coverage
    other_layout = footprints(layout(x=(2.0, 5.0)), GRID)
    for bad in (other_grid, other_layout):
        with pytest.raises(ConfigError, match="fps does not belong to this layout on this grid"):
            evaluate_counts(lay, counts, GRID, fps=bad)
        with pytest.raises(ConfigError, match="packed does not belong to this layout on this grid"):
            evaluate_counts(lay, counts, GRID, packed=pack_footprints(bad))
    with pytest.raises(ConfigError, match="fps has 1 footprints for N=2"):
        evaluate_counts(lay, counts, GRID, fps=fps[:1])
    torn = [fps[0], Footprint(fps[1].iy0, fps[1].iy1, fps[1].ix0, fps[1].ix1, fps[1].log_miss[:-1])]
    with pytest.raises(ConfigError, match="does not have its box's shape"):
        evaluate_counts(lay, counts, GRID, fps=torn)
    good = pack_footprints(fps)
    with pytest.raises(ConfigError, match="PackedFootprints: its miss, inverse"):  # shorter than its factors
        dataclasses.replace(good, log_miss=good.log_miss[:-1])  # the last segment runs off the array
    short = dataclasses.replace(good, log_miss=good.log_miss[:-1], miss=good.miss[:-1], inverse=good.inverse[:-1])
    shifted = dataclasses.replace(good, offsets=good.offsets + 1)  # same areas, one point off
    for bad in (short, shifted):
        with pytest.raises(ConfigError, match="packed: a footprint's array does not have its box's shape"):
            evaluate_counts(lay, counts, GRID, packed=bad)


def test_precomputed_spans_must_fit_their_boxes():
    """The compiled kernels read each footprint row inside its span without bounds checks: a
    Footprint (or PackedFootprints) whose spans leave its box, or have the wrong shape or type, is
    refused where it is built, before any kernel can read it."""
    lay, counts = layout(), np.array([[3, 0, 1], [1, 2, 2]])
    fps = footprints(lay, GRID)
    want = evaluate_counts(lay, counts, GRID, fps=fps).window_effective_coverage
    rows, cols = fps[1].iy1 - fps[1].iy0, fps[1].ix1 - fps[1].ix0
    wide = fps[1].spans.copy()
    wide[0] = (0, cols + 5)  # runs past the box's last column
    backwards = fps[1].spans.copy()
    backwards[0] = (3, 1)
    negative = fps[1].spans.copy()
    negative[0, 0] = -1
    for spans in (wide, backwards, negative, fps[1].spans[:-1], fps[1].spans.astype(np.float64),
                  fps[1].spans.tolist()):
        with pytest.raises(ConfigError, match=rf"Footprint: its spans are not \({rows}, 2\) integer column ranges "
                                              rf"0 <= lo <= hi <= {cols}"):
            dataclasses.replace(fps[1], spans=spans)
    edge = fps[1].spans.copy()
    edge[0] = (0, cols)  # the whole row is a valid span
    dataclasses.replace(fps[1], spans=edge)
    # without spans (None) the kernel finds them itself; the same coverage either way
    bare = [dataclasses.replace(fp, spans=None) for fp in fps]
    np.testing.assert_array_equal(evaluate_counts(lay, counts, GRID, fps=bare).window_effective_coverage, want)
    good = pack_footprints(fps)
    n_rows = good.span_lo.size
    for change in ({"span_hi": good.span_hi + 10**6}, {"span_lo": good.span_lo[:-1]}, {"first": good.first + 1},
                   {"miss": good.miss[:-1]}, {"deepest": good.deepest[:1]},
                   {"span_lo": np.full(n_rows, -1, dtype=np.int64)}, {"span_hi": good.span_hi.astype(np.float64)}):
        with pytest.raises(ConfigError, match="PackedFootprints: its miss, inverse, deepest, first, span_lo or "
                                              "span_hi arrays do not fit its boxes"):
            dataclasses.replace(good, **change)
    np.testing.assert_array_equal(evaluate_counts(lay, counts, GRID, packed=good).window_effective_coverage, want)


def test_candidate_spacing_must_divide_the_region():
    with pytest.raises(ConfigError, match=r"spacing_m=0.3 does not divide the region \(20.0 m into 66.6667 cells\); "
                                          r"use 0.298507 \(67 cells\) or 0.30303 \(66 cells\)"):
        make_candidates(20.0, 0.3, 60.0, None)
    assert make_candidates(20.0, 0.4, 60.0, None).size == 50 * 50 * 12


@pytest.mark.parametrize(
    "build, needle",
    [
        (lambda: Sensor("60", 3.0, 1.0), "sensor.fov_deg='60' must be a real number"),
        (lambda: Sensor(True, 3.0, 1.0), "sensor.fov_deg=True must be a real number"),
        (lambda: Sensor(None, 3.0, 1.0), "sensor.fov_deg=None"),
        (lambda: Sensor(np.array([60.0]), 3.0, 1.0), "sensor.fov_deg=array"),
        (lambda: EvaluationGrid(20.0, "0.5"), "resolution_m='0.5' must be a real number"),
        (lambda: EnergyModel("0.1", 0.1), "harvest_probability='0.1' must be a real number"),
        (lambda: EnergyModel(0.1, 0.1, 1e300), r"battery_capacity_e_act=1e\+300 must be a finite number in \[1, 1e6\]"),
        (lambda: EnergyModel(0.1, 1e-9), "at least 1e-6"),
        (lambda: orientation_set(60.0, 1e-3), "orientation_step_deg=0.001"),
    ],
)
def test_model_building_blocks_name_bad_values(build, needle):
    with pytest.raises(ConfigError, match=needle):
        build()


def test_energy_functions_name_bad_values():
    rng = derive_rng(0, "validation")
    with pytest.raises(ConfigError, match="n_tti"):
        periodic_requests(np.full(3, 0.1), np.zeros(3), -1)
    with pytest.raises(ConfigError, match="n_tti"):
        operate_static_schedule(np.full(3, 0.1), ENERGY, -5, rng)
    with pytest.raises(ConfigError, match="t_on_tti=1.5 must be an integer"):
        periodic_requests(np.full(3, 0.1), np.zeros(3), 100, t_on_tti=1.5)
    with pytest.raises(ConfigError, match="sensed must have shape"):
        window_counts(np.ones(10, dtype=bool), 2)
    req = periodic_requests(np.full(3, 0.1), np.zeros(3), 100)
    with pytest.raises(ConfigError, match="energy must be an EnergyModel"):
        simulate_energy(req, None, rng)
    with pytest.raises(ConfigError, match="rng must be a numpy Generator"):
        simulate_energy(req, ENERGY, 0)
    with pytest.raises(ConfigError, match="horizon_tti: the simulation holds the request matrix of 1000 devices "
                       "over 1000000000 TTIs and needs"):  # 10^12 entries
        periodic_requests(np.full(1000, 0.1), np.zeros(1000), 10**9)
    with pytest.raises(ConfigError, match="holds the request matrix of 1 device over 1000000000000000 TTIs and needs"):
        periodic_requests(np.full(1, 0.1), np.zeros(1), 10**15)
    for simulate in (simulate_periodic_counts, static_window_counts):
        with pytest.raises(ConfigError, match="t_on_tti=1000000000000000 must be at most"):  # was a hang
            simulate(np.full(3, 0.5), np.zeros(3), 1000, 10, ENERGY, rng, t_on_tti=10**15)
    with pytest.raises(ConfigError, match="horizon_tti / t_on_tti"):  # 10^8 requests per device
        simulate_periodic_counts(np.full(100, 1.0), np.zeros(100), 10**9, 10, ENERGY, rng, t_on_tti=10**8)


def small_file(**extra):
    data = {"region_m": [4, 4], "sensor": {"fov_deg": 90, "r_max_m": 1.5, "eta_per_m": 1}, "window_tti": 10,
            "devices": [{"x_m": 1.0, "y_m": 1.0, "orientation_deg": 45, "duty_cycle": 0.1}],
            "energy": {"harvest_probability": 0.1, "f_max": 0.1}}
    data.update(extra)
    return data


@pytest.mark.parametrize(
    "text, needle",
    [
        (json.dumps(small_file()).replace('"x_m": 1.0', '"x_m": NaN'), r"devices\[0\].x_m must be finite"),
        (json.dumps(small_file()).replace('"orientation_deg": 45', '"orientation_deg": Infinity'),
         r"devices\[0\].orientation_deg must be finite"),
        (json.dumps(small_file()).replace('"x_m": 1.0', '"x_m": 1.0, "x_m": 2.0'), "'x_m' appears twice"),
        (json.dumps(small_file()).replace('"window_tti": 10', '"window_tti": ' + "9" * 400), "window_tti is too large"),
        (json.dumps(small_file()).replace('"r_max_m": 1.5', '"r_max_m": 1e300'),  # was an OverflowError
         r"sensor.r_max_m=1e\+300 must be at most 1e\+06 m"),
        ('{"region_m": ' + "[" * 100_000 + "]" * 100_000 + "}", "nested too deeply"),
        # Python's integer-literal limit, a plain ValueError inside json.loads
        (json.dumps(small_file()).replace('"x_m": 1.0', '"x_m": ' + "9" * 5000), "not a deployment file: .*4300 digits"),
    ],
)
def test_deployment_files_name_the_field(tmp_path, text, needle):
    p = tmp_path / "bad.json"
    p.write_text(text)
    with pytest.raises(ConfigError, match=needle):
        load_deployment(p)


def test_non_utf8_file_and_nan_save(tmp_path):
    p = tmp_path / "bin.json"
    p.write_bytes(b"\xff\xfe{}")
    with pytest.raises(ConfigError, match="not UTF-8"):
        load_deployment(p)
    dep = deployment_from_dict(small_file())
    object.__setattr__(dep, "reported", {"mean_effective_coverage": float("nan")})
    with pytest.raises(ConfigError, match="NaN or inf"):
        save_deployment(dep, tmp_path / "out.json")
    assert not (tmp_path / "out.json").exists()


def cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "aiotlib", *args], capture_output=True, text=True, cwd=cwd)


@pytest.mark.parametrize(
    "override, needle",
    [
        ("seed=-1", "seed=-1 must be >= 0"),
        ("seed=1.5", "seed=1.5 must be an integer, not float"),
        ("seed=abc", "seed='abc'"),
        ("output=null", "output=None must be a file name"),
        ("output=sub", "is a folder"),
        ("output=nowhere/dep.json", "does not exist"),
        ("output=/dev/null/dep.json", "/dev/null is not a folder"),
        ("output=/proc/dep.json", "cannot write in the folder /proc"),  # procfs takes no new files, even from root
        ("scenario.n_devices=100000000", "N=100,000,000 devices (n_devices 100000000) is more than the 100000"),
        ("scenario.density=1e300", "N=4e+302 devices (density 1e+300) is more than the 100000"),  # not 300 digits
        ("scenario.horizon_s=1e9", "at most 1000000000"),
        ("scenario.tti_s=1e-300", "tti_s=1e-300 must be >= 1e-9"),
        ("scenario.density=0.25 scenario.n_devices=-3", "scenario.n_devices=-3 must be >= 1"),  # density wins, still checked
        ("method=lp method.budget=0.5", "no device fits"),
        ("method=lp scenario.fov_deg=360 scenario.n_devices=200 method.candidate_spacing_m=2.0",
         "so it would place only 100"),
        ("method=lp_rl scenario.fov_deg=360 scenario.n_devices=200 method.init.candidate_spacing_m=2.0",
         "so it would place only 100"),
        ("method=lp scenario.fov_deg=0.001", "method.orientation_step_deg=0.001 (scenario.fov_deg=0.001) gives 360,000 "
                                              "orientations per position; at most 3,600"),
        ("method=lp method.candidate_spacing_m=0.001", "candidate positions"),
        ("method=lp method.candidate_spacing_m=0.3", "method.candidate_spacing_m=0.3 does not divide the region"),
        ("method=decay_greedy method.candidate_spacing_m=3", "method.candidate_spacing_m=3.0 does not divide"),
        ("method=decay_greedy method.optimisation_resolution_m=0.001", "coverage matrix"),
        ("method=rl method.training_horizon_s=0.5", "shorter than one event window"),
        ("method=rl method.training_horizon_s=1.0005", "not a whole number of TTIs"),
        ("method=rl method.training_resolution_m=0.0005", "method.training_resolution_m=0.0005 gives 1,600,000,000"),
        ("method=lp_rl method.training_resolution_m=0.0005", "method.training_resolution_m=0.0005 gives 1,600,000,000"),
        ("method=decay_greedy method.selection_resolution_m=0.0005",
         "method.selection_resolution_m=0.0005 gives 1,600,000,000"),  # was minutes of work, then out of memory
        ("method=lp_rl method.init.optimisation_resolution_m=0.005",
         "the coverage matrix of 600 candidates at method.init.optimisation_resolution_m=0.005"),
        ("method=rl method.max_offset_steps=100000", "max_offset_steps=100000 must be <= 50"),
        ("method=rl method.batch_episodes=64 method.episodes=4", "batch_episodes=64 exceeds"),
        ("method=rl method.orientation_step_deg=0", "method.orientation_step_deg=0.0 is outside the allowed range (0, 360]"),
        ("method=decay_greedy method.orientation_step_deg=400",
         "method.orientation_step_deg=400.0 is outside the allowed range (0, 360]"),
    ],
)
def test_optimize_rejects_bad_settings_before_work(tmp_path, override, needle, cli_in_process):
    (tmp_path / "sub").mkdir()
    res = cli_in_process("optimize", "profile=tiny", "scenario.n_devices=5", *override.split(), cwd=tmp_path)
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2, res.stderr[-2000:]
    assert len(lines) == 1 and lines[0].startswith("error:") and needle in lines[0], lines
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sub"]  # nothing written


@pytest.mark.parametrize("override", ["method=rl method.training_resolution_m=0.0005",
                                      "method=decay_greedy method.selection_resolution_m=0.0005",
                                      "method=lp_rl method.init.optimisation_resolution_m=0.005"])
def test_a_method_grid_that_cannot_fit_is_refused_before_the_warm_up(override, cli_in_process, monkeypatch, tmp_path):
    """The CLI's warm-up runs the method on a small region, where such a grid fits: it took 44 s to
    reach RL's own check (after its starting method), and decay_greedy's selection grid had none."""
    from aiotlib.experiments import runtime_comparison

    def no_work(*args, **kwargs):
        raise AssertionError("the warm-up ran")

    monkeypatch.setattr(runtime_comparison, "warm_up", no_work)
    res = cli_in_process("optimize", "profile=tiny", "scenario.n_devices=5", *override.split(), cwd=tmp_path)
    assert res.returncode == 2 and res.stderr.count("\n") == 1 and "needs" in res.stderr, res.stderr
    assert list(tmp_path.iterdir()) == []


def test_method_grids_count_the_devices_sparse_footprints(monkeypatch):
    """A grid whose points fit but whose N sparse footprints do not: 400 devices at FoV 360 on a 1 cm
    grid, about 282,743 points each, 16 bytes a point: 1.7 GiB, above a 1 GiB budget (2 GiB machine)."""
    from aiotlib import errors
    from aiotlib.__main__ import check_method_grids
    from aiotlib.config import compose, method_from, scenario_from

    monkeypatch.setattr(errors, "physical_memory_bytes", lambda: 2 * 2**30)
    cfg = compose("optimize", ["method=rl", "scenario.fov_deg=360", "scenario.n_devices=400", "method.training_resolution_m=0.01"])
    scenario = scenario_from(cfg.scenario)
    method = method_from(cfg.method, scenario.region_m)
    with pytest.raises(ConfigError, match=r"method.training_resolution_m=0.01 gives 4,000,000 points, about 282,743 in "
                                          r"each of the 400 devices' sparse footprints, and needs 1.7 GiB, more than the 1.0 GiB"):
        check_method_grids(scenario, method)
    check_method_grids(dataclasses.replace(scenario, n_devices=100), method)  # 0.4 GiB: fits
    with pytest.raises(ConfigError, match=r"methods.rl.training_resolution_m=0.01 gives"):  # the driver's spelling
        check_method_grids(scenario, method, prefix="methods.rl.")


def test_the_driver_refuses_a_method_grid_that_cannot_fit_before_any_part():
    from aiotlib.experiments.run_figures import checked_config

    with pytest.raises(ConfigError, match=r"methods.rl.training_resolution_m=0.0005 gives 1,600,000,000"):
        checked_config(["profile=quick", "figures=[mu_sensitivity]", "tables=[]", "methods.rl.training_resolution_m=0.0005"])
    with pytest.raises(ConfigError, match=r"methods.decay_greedy.selection_resolution_m=0.0005 gives"):
        checked_config(["profile=paper", "figures=[coverage_vs_density]", "tables=[]",
                        "methods.decay_greedy.selection_resolution_m=0.0005"])


@pytest.mark.parametrize("override", ["seed=-1", "output=nowhere/dep.json", "method=rl method.training_horizon_s=0.5",
                                      "scenario.fov_deg=400"])
def test_the_real_process_prints_what_the_in_process_run_prints(tmp_path, override, cli_in_process):
    """The bad-input cases run in-process (``cli_in_process``); the process itself says the same, and nothing more."""
    args = ("optimize", "profile=tiny", "scenario.n_devices=5", override)
    real = cli(*args, cwd=tmp_path)
    here = cli_in_process(*args, cwd=tmp_path)
    assert (real.returncode, real.stdout, real.stderr) == (here.returncode, here.stdout, here.stderr) and real.returncode == 2
    assert len(real.stderr.strip().splitlines()) == 1 and list(tmp_path.iterdir()) == []


def test_readme_limits_table_matches_the_code():
    """The README's "Limits" table quotes the constants the checks use."""
    from pathlib import Path

    from aiotlib import config
    from aiotlib.methods import lp
    from aiotlib.model import coverage, energy, geometry

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    table = readme.split("**Limits.**", 1)[1].split("\n\n", 2)[1]
    assert config.MAX_DEVICES == 100_000 and "| devices `N` | at most 100,000 (also each density" in table
    assert geometry.MAX_RANGE_M == 1e6 and "at most 10⁶ m (scenario and deployment files) | `geometry.MAX_RANGE_M`" in table
    assert config.MAX_WINDOW_TTI == 10**7 and "at most 10⁷ TTIs | `config.MAX_WINDOW_TTI`" in table
    assert (config.MAX_DUTY_LEVELS, config.MAX_OFFSET_STEPS) == (1000, 50)
    assert "at most 1,000 and 50 | `config.MAX_DUTY_LEVELS`, `config.MAX_OFFSET_STEPS`" in table
    assert config.MAX_HORIZON_TTI == 10**9 and "at most 10⁹ TTIs | `config.MAX_HORIZON_TTI`" in table
    assert energy.MAX_T_ON_TTI == 10**9 and "at most 10⁹ | `energy.MAX_T_ON_TTI`" in table
    assert geometry.MAX_ORIENTATIONS == 3600 and "at most 3,600 | `geometry.MAX_ORIENTATIONS`" in table
    assert lp.MAX_POSITIONS == 10**6 and "at most 10⁶, and the coverage matrix" in table
    from aiotlib.methods import decay_greedy

    assert (lp.LP_BYTES_PER_NONZERO, decay_greedy.DECAY_GREEDY_BYTES_PER_NONZERO) == (256, 80)
    assert "256 bytes per expected non-zero for the LP, 80 for ours" in table
    assert coverage.MAX_COUNT == 2**40 and "[0, 2⁴⁰] | `coverage.MAX_COUNT`" in table


@pytest.mark.parametrize("policy", ["static", "deferred", "energy_greedy"])
def test_deployment_file_round_trip_is_exact(tmp_path, policy):
    """save_deployment -> load_deployment gives back every field, floats to the bit (JSON writes
    the shortest repr that reads back as the same double), and the same simulated operation."""
    from aiotlib.model.deployment import Deployment
    from aiotlib.model.operation import simulate_counts

    g = np.random.default_rng(8)
    n = 7
    dep = Deployment(
        region_m=12.5, sensor=Sensor(73.3, 2.7, 0.9), window_tti=40,
        x_m=g.random(n) * 12.5, y_m=g.random(n) * 12.5, orientation_deg=g.random(n) * 360,
        duty_cycle=g.random(n) * 0.05, activity_counts=g.integers(0, 9, size=(n, 10)),
        energy=EnergyModel(0.2, 0.05, 4.0), horizon_tti=400, t_on_tti=2, schedule_policy=policy,
        method="grid", config={"a": [1, 2.5], "b": None}, reported={"mean_effective_coverage": 0.123456789012345})
    path = tmp_path / "dep.json"
    save_deployment(dep, path)
    back = load_deployment(path)
    for key in ("x_m", "y_m", "orientation_deg", "duty_cycle", "activity_counts"):
        np.testing.assert_array_equal(getattr(back, key), getattr(dep, key))
    for key in ("region_m", "sensor", "window_tti", "energy", "horizon_tti", "t_on_tti", "schedule_policy",
                "method", "config", "reported"):
        assert getattr(back, key) == getattr(dep, key), key
    a = simulate_counts(dep, np.random.default_rng(1))
    b = simulate_counts(back, np.random.default_rng(1))
    np.testing.assert_array_equal(a, b)
    save_deployment(back, tmp_path / "again.json")
    assert (tmp_path / "again.json").read_bytes() == path.read_bytes()


def test_deployment_objects_check_their_shapes():
    """A Deployment built in code (not from a file): per-device arrays of different lengths used to
    be truncated silently to the shortest by to_dict; now the constructor names the field."""
    from aiotlib.model.deployment import Deployment

    ok = dict(region_m=10.0, sensor=Sensor(90.0, 2.0, 1.0), window_tti=10, x_m=np.array([1.0, 2.0]),
              y_m=np.array([1.0, 2.0]), orientation_deg=np.array([0.0, 90.0]), duty_cycle=np.array([0.1, 0.1]))
    assert Deployment(**ok).n_devices == 2
    for change, needle in [
        (dict(y_m=np.array([1.0])), r"Deployment.y_m has shape \(1,\), but x_m has \(2,\)"),
        (dict(duty_cycle=np.array([[0.1, 0.1]])), r"Deployment.duty_cycle must be a non-empty 1-D array"),
        (dict(x_m=np.zeros(0), y_m=np.zeros(0), orientation_deg=np.zeros(0), duty_cycle=np.zeros(0)),
         "Deployment.x_m must be a non-empty 1-D array"),
        (dict(activity_counts=np.zeros((3, 4), dtype=int)), r"activity_counts must have shape \(N=2, K >= 1\)"),
        (dict(activity_counts=np.zeros(2, dtype=int)), r"activity_counts must have shape"),
    ]:
        with pytest.raises(ConfigError, match=needle):
            Deployment(**{**ok, **change})


@pytest.mark.parametrize("change, needle", [
    (dict(x_m=np.array([20.0])), r"devices\[0\] at \(20.0, 1.0\) is outside the region"),
    (dict(duty_cycle=np.array([0.5])), r"devices\[0\].duty_cycle=0.5 exceeds energy.f_max=0.1"),
    (dict(duty_cycle=np.array([-0.1])), r"devices\[0\].duty_cycle=-0.1 is outside \[0, 1\]"),
    (dict(activity_counts=np.array([[11]])), r"activity_counts\[0\]\[0\]=11 is outside \[0, 10\]"),
    (dict(activity_counts=np.array([[1, 2, 3]]), horizon_tti=50), "activity_counts has K=3 windows, but horizon_tti=50"),
    (dict(schedule_policy="always"), "schedule.policy='always' must be one of"),
    (dict(t_on_tti=0), "schedule.t_on_tti=0 must be >= 1"),
    (dict(t_on_tti=2**41), "schedule.t_on_tti=2199023255552 must be at most 1000000000"),
    (dict(window_tti=0), "window_tti=0 must be >= 1"),
])
def test_save_refuses_what_load_would_refuse(tmp_path, change, needle):
    """save_deployment checks a deployment as load_deployment will, so that no file is written that
    could not be read back; nothing is written on refusal."""
    from aiotlib.model.deployment import Deployment

    ok = dict(region_m=10.0, sensor=Sensor(90.0, 2.0, 1.0), window_tti=10, x_m=np.array([1.0]), y_m=np.array([1.0]),
              orientation_deg=np.array([0.0]), duty_cycle=np.array([0.1]), energy=EnergyModel(0.1, 0.1, 10))
    save_deployment(Deployment(**ok), tmp_path / "ok.json")
    assert load_deployment(tmp_path / "ok.json").n_devices == 1
    with pytest.raises(ConfigError, match="cannot save .*bad.json: " + needle):
        save_deployment(Deployment(**{**ok, **change}), tmp_path / "bad.json")
    assert not (tmp_path / "bad.json").exists()


def test_a_method_half_registered_names_what_is_missing(monkeypatch):
    """A method with a conf/method file and a schema but missing from METHODS / DETERMINISTIC used to
    end in a KeyError traceback; now a ConfigError names the registries and the file. The schema's
    and the figure defaults' messages name their files too."""
    from omegaconf import OmegaConf

    import aiotlib.config as config
    from aiotlib.config import compose, method_from, profile_method, scenario_from
    from aiotlib.experiments.optimize import optimize_and_evaluate
    from aiotlib.methods import method_function

    cfg = compose("optimize", ["method=grid", "scenario.n_devices=4", "scenario.region_m=4"])
    scenario = scenario_from(cfg.scenario)
    monkeypatch.setitem(config.METHOD_SCHEMAS, "random", config.METHOD_SCHEMAS["grid"])
    method = method_from({**OmegaConf.to_container(cfg.method), "name": "random"}, 4.0)
    with pytest.raises(ConfigError, match=r"method='random' has a config but is not in METHODS and DETERMINISTIC "
                                          r"of aiotlib/methods/__init__.py"):
        optimize_and_evaluate(scenario, method, 0.5, 0, "t")
    with pytest.raises(ConfigError, match="not in METHODS and DETERMINISTIC"):
        method_function("random")
    monkeypatch.delitem(config.METHOD_SCHEMAS, "random")
    with pytest.raises(ConfigError, match=r"not a known method; .* needs its schema in METHOD_SCHEMAS, aiotlib/config.py"):
        method_from({"name": "random"})
    with pytest.raises(ConfigError, match="to the defaults of conf/figures.yaml"):
        profile_method({}, {}, "random", 4.0)


# Properties a third manual mutation audit (2026-12-24) found unasserted: deployment files, seeds and
# streams, optimize and evaluate, config bounds, code_tokens, eq. (5) and the phase modes.


def two_device_file(**extra):
    """A small valid deployment file: L = 4 m, W = 10 TTIs, two devices at f = 0.1 = f_max."""
    data = {"region_m": [4, 4], "sensor": {"fov_deg": 90, "r_max_m": 1.5, "eta_per_m": 1}, "window_tti": 10,
            "devices": [{"x_m": 1.0, "y_m": 1.0, "orientation_deg": 45, "duty_cycle": 0.1},
                        {"x_m": 3.0, "y_m": 2.5, "orientation_deg": -135, "duty_cycle": 0.1}],
            "energy": {"harvest_probability": 0.1, "f_max": 0.1}}
    data.update(extra)
    return data


def test_devices_on_the_region_boundary_are_inside():
    """The region is the closed square [0, L]^2: a device on its edge or corner is accepted."""
    from aiotlib.errors import ConfigError
    from aiotlib.model.deployment import deployment_from_dict

    data = two_device_file()
    data["devices"][0].update(x_m=0.0, y_m=4.0)
    data["devices"][1].update(x_m=4.0, y_m=0.0)
    dep = deployment_from_dict(data)
    assert dep.x_m.tolist() == [0.0, 4.0] and dep.y_m.tolist() == [4.0, 0.0]
    data["devices"][1].update(x_m=4.000001)
    with pytest.raises(ConfigError, match=r"devices\[1\] at .* is outside the region"):
        deployment_from_dict(data)


def test_every_device_duty_cycle_is_checked_against_f_max():
    """The duty cycle above f_max is found whichever device holds it (not only the first or the lowest)."""
    from aiotlib.errors import ConfigError
    from aiotlib.model.deployment import deployment_from_dict

    data = two_device_file()
    data["devices"][0]["duty_cycle"] = 0.05
    data["devices"][1]["duty_cycle"] = 0.2
    with pytest.raises(ConfigError, match=r"devices\[1\].duty_cycle=0.2 exceeds energy.f_max=0.1"):
        deployment_from_dict(data)


def test_negative_activity_counts_are_refused_when_loading(tmp_path):
    import json

    from aiotlib.errors import ConfigError
    from aiotlib.model.deployment import load_deployment

    p = tmp_path / "neg.json"
    p.write_text(json.dumps(two_device_file(activity_counts=[[1, 2], [-1, 0]])))
    with pytest.raises(ConfigError, match=r"activity_counts\[1\]\[0\]=-1 is outside \[0, 10\]"):
        load_deployment(p)


def test_horizon_of_exactly_one_window_is_accepted_and_counts_must_fill_the_horizon():
    """horizon_tti = window_tti holds K = 1 window; K must equal floor(T / W) both ways (more
    windows than the horizon holds are refused, as are fewer)."""
    from aiotlib.errors import ConfigError
    from aiotlib.model.deployment import deployment_from_dict

    dep = deployment_from_dict(two_device_file(horizon_tti=10, activity_counts=[[1], [0]]))
    assert dep.horizon_tti == 10 and dep.activity_counts.shape == (2, 1)
    with pytest.raises(ConfigError, match="activity_counts has K=3 windows, but horizon_tti=20 holds 2 windows"):
        deployment_from_dict(two_device_file(horizon_tti=20, activity_counts=[[1, 1, 1], [0, 0, 0]]))
    with pytest.raises(ConfigError, match="activity_counts has K=1 windows, but horizon_tti=20 holds 2 windows"):
        deployment_from_dict(two_device_file(horizon_tti=20, activity_counts=[[1], [0]]))


def test_window_tti_must_be_a_whole_number():
    from aiotlib.errors import ConfigError
    from aiotlib.model.deployment import deployment_from_dict

    with pytest.raises(ConfigError, match="window_tti must be an integer, got 10.5"):
        deployment_from_dict(two_device_file(window_tti=10.5))
    assert deployment_from_dict(two_device_file(window_tti=10.0)).window_tti == 10  # 10.0 is a whole number


def test_a_schedule_without_policy_is_static():
    """The file format's default policy is ``static`` (module docstring, SCHEDULE_POLICIES)."""
    from aiotlib.model.deployment import deployment_from_dict

    dep = deployment_from_dict(two_device_file(schedule={"t_on_tti": 2}))
    assert (dep.t_on_tti, dep.schedule_policy) == (2, "static")
    assert deployment_from_dict(two_device_file()).schedule_policy == "static"


def test_a_scenario_without_decay_is_valid():
    """eta = 0 (p = 1 inside the sector) is in the allowed range eta >= 0."""
    from aiotlib.config import ScenarioConfig

    base = dict(region_m=20.0, fov_deg=60.0, r_max_m=3.0, eta_per_m=0.0, harvest_probability=0.1, f_max=0.1,
                battery_capacity_e_act=10.0, tti_s=0.001, t_ev_s=1.0, horizon_s=10.0, n_devices=10)
    assert ScenarioConfig(**base).sensor.eta_per_m == 0.0


def test_a_zero_sensing_radius_is_named_as_the_scenario_parameter():
    from aiotlib.config import ScenarioConfig
    from aiotlib.errors import ConfigError

    base = dict(region_m=20.0, fov_deg=60.0, r_max_m=0.0, eta_per_m=1.0, harvest_probability=0.1, f_max=0.1,
                battery_capacity_e_act=10.0, tti_s=0.001, t_ev_s=1.0, horizon_s=10.0, n_devices=10)
    with pytest.raises(ConfigError, match=r"scenario.r_max_m=0.0 must be > 0"):
        ScenarioConfig(**base)
