"""Command line: ``python -m aiotlib evaluate FILE.json`` and ``python -m aiotlib optimize k=v ...``.

``evaluate`` prints one JSON object with ``mean_effective_coverage`` and
``window_effective_coverage``. ``optimize`` takes Hydra overrides of ``conf/optimize.yaml`` and
writes a deployment file. Bad input exits with status 2 and a one-line message.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from aiotlib.errors import ConfigError, SolverError

USAGE = """usage: python -m aiotlib {evaluate,optimize} ...

  evaluate FILE.json [--resolution-m H] [--seed S] [--precision float64|float32]
      Mean and per-window effective coverage of a deployment file (exact on its
      activity_counts; otherwise its duty cycles are simulated through the energy model).
  optimize [hydra overrides ...]
      e.g. method=grid scenario.fov_deg=60 scenario.f_max=0.1 scenario.n_devices=100 seed=0 output=dep.json
      (python -m aiotlib optimize --help lists the choices)
"""

OPTIMIZE_HELP = """usage: python -m aiotlib optimize [key=value ...]

Optimise one deployment, evaluate it from empty batteries and write it as a deployment file.
Takes Hydra overrides of conf/optimize.yaml:

  method=NAME           {methods} (conf/method/NAME.yaml)
  method.KEY=VALUE      a setting of that method, e.g. method.episodes=200
  scenario.KEY=VALUE    conf/scenario/paper.yaml: fov_deg, f_max, n_devices, density, r_max_m, t_ev_s, ...
  profile=NAME          {profiles} (default quick): gives the evaluation resolution only
                        (a profile's method_overrides apply to the figure sweeps, not here)
  profile.resolution_m=H  evaluation grid spacing in metres
  seed=S                seed of the method and of the evaluation's operation (default 0)
  output=FILE.json      where to write the deployment (default deployment.json)

Prints one JSON line: output, mean_effective_coverage, runtime_s. runtime_s is the method's own
time; RL, LP+RL and decay_greedy first run once on 4 devices in a small region, untimed, so that it
holds no one-off start-up (compiled kernels loading from numba's cache), as in the runtime figure
and make bench. Where the LP method's relaxation (or LP+RL's) may take minutes, a note on stderr
says so first, with smaller settings (README "Larger regions"), as it does where RL's training
is far above the defaults' work; Ctrl-C ends the command within
about 2 s (status 130), even inside the LP solver. Bad input exits with status 2, a solver that
fails (HiGHS, or a solution that fails its check) with status 1; either writes no file.
"""

#: Methods whose first run in a process loads compiled kernels (numba's cache, torch's first calls):
#: the CLI runs them once, small and untimed, before the run it reports (:func:`warm_up`).
WARM_UP_METHODS = frozenset({"rl", "lp_rl", "decay_greedy"})
#: Side (m) of the warm-up's region, or the scenario's own where that is smaller or does not divide
#: the method's grids; the warm-up's cost then does not grow with the user's region.
WARM_UP_REGION_M = 8.0


def optimize_help() -> str:
    """``OPTIMIZE_HELP`` with the methods and profiles that have a config, ``conf/<group>/NAME.yaml``
    (cheap: nothing is imported)."""
    from aiotlib.config import conf_dir

    def names(group: str) -> str:
        return " | ".join(sorted(p.stem for p in (conf_dir() / group).glob("*.yaml")))

    return OPTIMIZE_HELP.format(methods=names("method"), profiles=names("profile"))


class _Parser(argparse.ArgumentParser):
    """argparse with its errors as a ConfigError: one line on stderr, like every other bad input."""

    def error(self, message: str):  # type: ignore[override]
        raise ConfigError(f"{message} (see {self.prog} --help)")


def _evaluate(argv: list[str]) -> int:
    from aiotlib.config import evaluation_grid
    from aiotlib.model.coverage import PRECISIONS
    from aiotlib.model.deployment import load_deployment
    from aiotlib.model.operation import evaluate_deployment
    from aiotlib.rng import derive_rng

    parser = _Parser(prog="python -m aiotlib evaluate")
    parser.add_argument("file", help="deployment JSON file")
    parser.add_argument("--resolution-m", type=float, default=None,
                        help="evaluation grid spacing h in metres (default: the file's reported resolution, else 0.05)")
    parser.add_argument("--seed", type=int, default=None,
                        help="seed of the simulated operation of a file without activity_counts (default 0); a "
                             "file with them is evaluated as recorded, and the seed is unused")
    parser.add_argument("--precision", choices=PRECISIONS, default="float64",
                        help="arithmetic of the coverage kernel: float64 (default) or float32, within about 1e-6; "
                             "float32 is no faster than float64 on this project's VM (README, Benchmarks)")
    args = parser.parse_args(argv)
    seed = 0 if args.seed is None else args.seed
    if seed < 0:
        raise ConfigError(f"--seed={seed} must be >= 0")
    try:
        dep = load_deployment(args.file)
    except ConfigError:
        raise
    except (ValueError, RecursionError, OverflowError) as exc:  # a safety net: the loader itself turns
        # malformed files (bad JSON, deep nesting, 4,300-digit integers, non-UTF-8) into ConfigErrors
        raise ConfigError(f"{args.file}: not a readable deployment file ({type(exc).__name__}: {exc})"[:300]) from exc
    h, from_file = args.resolution_m, args.resolution_m is None
    if from_file:  # the resolution the file reports it was evaluated at
        h = dep.reported.get("resolution_m", 0.05)
        if isinstance(h, bool) or not isinstance(h, (int, float)):
            raise ConfigError(f"{args.file}: reported.resolution_m={h!r} must be a number (or pass --resolution-m)")
        h = float(h)
    h_name = "reported.resolution_m" if from_file else "--resolution-m"
    if not math.isfinite(h):  # as every other number: inf or nan is not "outside (0, L]"
        raise ConfigError(f"{h_name}={h!r} must be a finite number" + (f" ({args.file}; or pass --resolution-m)"
                                                                         if from_file else ""))
    try:
        grid = evaluation_grid(dep.region_m, h, h_name, check_memory=True)
    except ConfigError as exc:
        if from_file:
            raise ConfigError(f"{args.file}: {exc} (or pass --resolution-m)") from None
        raise
    if args.seed is not None and dep.activity_counts is not None:
        print(f"warning: --seed={seed} is unused: {args.file} has activity_counts, which are evaluated as recorded",
              file=sys.stderr)
    try:
        result = evaluate_deployment(dep, grid, derive_rng(seed, "evaluate"), precision=args.precision)
    except ConfigError as exc:  # about the file's content (e.g. no energy block to simulate): say which file
        raise ConfigError(f"{args.file}: {exc}") from exc
    out = {
        "mean_effective_coverage": result.mean_effective_coverage,
        "window_effective_coverage": [float(v) for v in result.window_effective_coverage],
        "resolution_m": h,
        "precision": args.precision,
        "n_devices": dep.n_devices,
        "simulated": dep.activity_counts is None,
    }
    print(json.dumps(out))
    return 0


def warm_up(cfg) -> bool:
    """Run the method of the composed ``optimize`` config ``cfg`` once, untimed, on 4 devices in a small region
    (``WARM_UP_REGION_M``; RL and LP+RL for 4 episodes), so that the reported ``runtime_s`` holds no
    first-use cost of the process: numba loading the compiled kernels from its cache (about 0.3 s for
    the RL environment, more for decay_greedy). It is the runtime figure's ``runtime_comparison.warm_up``
    (4 devices, 4 episodes), first in a small region and then, where that copy is refused, in the
    scenario's. Only ``WARM_UP_METHODS``
    have such costs. It draws from its own generator, so the reported run is the same to the bit.

    Best effort: where the config is bad, or the small copy is refused, it does nothing and the
    run itself names the problem. Returns whether it ran.
    """
    import dataclasses

    from aiotlib.config import method_from, profile_from, scenario_from
    from aiotlib.errors import require_int
    from aiotlib.experiments import runtime_comparison

    try:
        scenario = scenario_from(cfg.scenario)
        profile_from(cfg.profile, scenario.region_m, sweep=False)  # what the run checks before its method
        require_int(cfg.seed, "seed", 0)
        name = str(cfg.method.name)
    except ConfigError:
        return False
    if name not in WARM_UP_METHODS:
        return False
    for region_m in dict.fromkeys((min(WARM_UP_REGION_M, scenario.region_m), scenario.region_m)):
        try:
            small = dataclasses.replace(scenario, region_m=region_m, n_devices=4, density=None)
            runtime_comparison.warm_up(name, method_from(cfg.method, region_m), small, full_size=False)
        except ConfigError:  # the small copy is refused (e.g. a spacing that does not divide it)
            continue
        return True
    return False


#: Bytes per point of a sparse footprint (an int64 point index and a float64 ``log(1 - p)``).
SPARSE_FOOTPRINT_BYTES_PER_POINT = 16


def check_method_grids(scenario, method, prefix: str = "method.") -> None:
    """Refuse, before any work, a grid of ``method`` that cannot fit in memory on ``scenario``'s region.

    The run itself checks RL's and LP+RL's training grid only once its starting method has run (and
    the CLI's warm-up ran the method on a small region before that), and decay_greedy's selection
    grid not at all; a fine spacing of either then computed for minutes before it failed. Checked
    here: each such grid's two float64 arrays of P points (as :func:`~aiotlib.config.evaluation_grid`
    checks the evaluation grid) plus the sparse footprints of the N devices on it (N sector areas
    over ``h^2`` points, ``SPARSE_FOOTPRINT_BYTES_PER_POINT`` each: a lower bound, as RL's bank holds
    a footprint per move and orientation tried), and the LP method's relaxation (of LP+RL's start too)
    with ``check_model_size``. ``prefix`` names the settings as the caller's config spells them."""
    from aiotlib.config import evaluation_grid, method_from
    from aiotlib.errors import check_memory, count_text

    grids = {"rl": ("training_resolution_m",), "lp_rl": ("training_resolution_m",),
             "decay_greedy": ("selection_resolution_m",)}.get(method.name, ())
    for key in grids:
        h = getattr(method, key)
        if h is None:
            continue
        grid = evaluation_grid(scenario.region_m, h, f"{prefix}{key}", check_memory=True)
        per_device = scenario.sensor.sector_area_m2 / h**2
        check_memory(2 * 8 * grid.n_points + SPARSE_FOOTPRINT_BYTES_PER_POINT * per_device * scenario.devices,
                     f"{prefix}{key}={h!r} gives {count_text(grid.n_points)} points, about "
                     f"{count_text(round(per_device))} in each of the {scenario.devices} devices' sparse footprints,",
                     f"use a coarser {prefix}{key}")
    if method.name in ("lp", "lp_rl"):
        lp = method if method.name == "lp" else method_from(method.init, scenario.region_m)
        try:
            lp_relaxation_size(scenario, lp, checked=True)
        except ConfigError as exc:
            inner = prefix if method.name == "lp" else f"{prefix}init."
            raise ConfigError(str(exc).replace("method.", inner)) from None


#: ``optimize`` says, before solving, that the LP method may be slow where its relaxation (eq. 13)
#: is large, at least this many expected non-zeros in the coverage matrix (candidates M times the
#: optimisation points in a sector; about 91,000 on the paper's 20 m region with FoV 60 deg) ...
LP_NOTICE_NONZEROS = 150_000
#: ... and its N sectors about cover the region once, ``N * sector area / L^2`` in this range: there
#: HiGHS is slowest (README "Larger regions": at 50 m with FoV 60 deg, 1.2 s at 0.28, 13 s at 0.85,
#: 12 min at 0.94, 11 min at 1.05, 38 s at 1.18; FoV 360 deg, 7.1: 0.9 s).
LP_NOTICE_COVER = (0.5, 1.5)
#: ... or, at any cover, this many: HiGHS's interior point then takes about 4-6 us per non-zero on
#: this project's VM far from one cover too (FoV 60 deg, N = 100: 1.1e6 non-zeros at 200 m, 4.3 s;
#: 2.5e6 at 300 m, 10.6 s; 2.8e7 at 1,000 m, 157 s and 9.7 GiB).
LP_NOTICE_ANY_COVER_NONZEROS = 10_000_000


def coarse_spacing_m(region_m: float) -> float:
    """The coarse candidate lattice's spacing for a region: 2 m (README "Cheaper candidate sets"),
    else the nearest larger one that divides the region."""
    from aiotlib.model.geometry import whole_cells

    for spacing in (2.0, 2.5, 4.0, 5.0):
        try:
            whole_cells(region_m, spacing, "spacing")
            return spacing
        except ConfigError:
            continue
    return region_m / max(1, math.floor(region_m / 2.0))


def lp_relaxation_size(scenario, lp, checked: bool = False) -> tuple[int, int, float]:
    """``(M, P, expected non-zeros)`` of the LP relaxation (eq. 13) that LP method config ``lp`` builds
    for ``scenario`` (a :class:`~aiotlib.config.ScenarioConfig`): ``aiotlib.methods.lp.relaxation_size``,
    the count ``check_model_size`` refuses by, at the config's orientation step. Raises ConfigError
    where the lattice or the grid does not divide the region, and with ``checked`` where
    ``check_model_size`` would refuse the model."""
    from aiotlib.methods.lp import candidate_set, check_model_size, relaxation_size

    spacing, step = candidate_set(scenario, lp)
    if checked:
        check_model_size(scenario, spacing, step, lp.optimisation_resolution_m)
    _, m, p, nonzeros = relaxation_size(scenario, spacing, step, lp.optimisation_resolution_m)
    return m, p, nonzeros


def lp_notice(cfg) -> str | None:
    """One line for stderr where the LP method (or the LP start of LP+RL) of the composed ``optimize``
    config ``cfg`` solves a relaxation that may take minutes (``LP_NOTICE_NONZEROS``, ``LP_NOTICE_COVER``,
    ``LP_NOTICE_ANY_COVER_NONZEROS``),
    with the settings that make it smaller; None otherwise, or where the input is bad (the run
    itself names the problem)."""
    from aiotlib.config import method_from, scenario_from

    try:
        scenario = scenario_from(cfg.scenario)
        name = str(cfg.method.name)
        if name not in ("lp", "lp_rl"):
            return None
        prefix = "method." if name == "lp" else "method.init."
        method = method_from(cfg.method, scenario.region_m)  # a mismatched init is refused here
        lp = method if name == "lp" else method_from(method.init, scenario.region_m)
        m, p, nonzeros = lp_relaxation_size(scenario, lp, checked=True)  # a refused model: the run says why
    except ConfigError:
        return None
    area = scenario.sensor.sector_area_m2
    cover = scenario.devices * area / scenario.region_m**2
    near_one_cover = LP_NOTICE_COVER[0] <= cover <= LP_NOTICE_COVER[1]
    if nonzeros < LP_NOTICE_NONZEROS or (not near_one_cover and nonzeros < LP_NOTICE_ANY_COVER_NONZEROS):
        return None
    from aiotlib.methods.lp import candidate_set, coarse_orientation_step_deg

    spacing, step = coarse_spacing_m(scenario.region_m), coarse_orientation_step_deg(scenario.fov_deg)
    coarse = "" if candidate_set(scenario, lp) == (spacing, step) else (  # not where the rule already took it
        f"{prefix}candidate_spacing_m={spacing:g} {prefix}orientation_step_deg={step:g} (a coarser candidate set), ")
    why = (f" and its {scenario.devices} sectors about cover the region once (N x sector area / L^2 = {cover:.2f}; "
           f"HiGHS is slowest near 1: on this project's 2-core VM, at 50 m with FoV 60 deg, 13 s at 0.85, 12 min at "
           f"0.94, 11 min at 1.05, 38 s at 1.18)" if near_one_cover else
           f"; HiGHS takes about 4-6 us per non-zero far from one cover too (on this project's 2-core VM, 157 s "
           f"at 2.8e7)")
    return (f"note: the LP relaxation may take minutes: it is large (M = {m:,} candidates, P = {p:,} points, about "
            f"{round(nonzeros, -3):,.0f} non-zeros){why}. Smaller: {coarse}a coarser "
            f"{prefix}optimisation_resolution_m, or method=decay_greedy (README \"Larger regions\")")


#: ``optimize`` says that RL's (or LP+RL's) training may take a while where its work, in these units,
#: sums to 1 or more (each unit is up to about half a minute on this project's VM). The environment's
#: compiled kernel (``aiotlib.model.jit.batched_sparse_coverage``) visits the whole training grid once
#: per episode (one ``exp`` per point, about 7-9 ns: at 0.01 m with N = 5, 3.8e9 point visits took
#: 26.6-33.5 s) ...
RL_NOTICE_GRID_VISITS = 3e9
#: ... and at most every sector point of every device in every window (episodes x N x sector points x
#: windows, an upper bound: only the devices whose count leaves its modal one are visited). Per unit of
#: the bound, 2.7-3.2 ns where most devices leave it (N = 400, FoV 360: t_ev = 20 ms, f_max = 0.5,
#: 6.5e9, 17.4 s; t_ev = 0.1 s, f_max = 0.5, 1.3e9, 4.2 s), far less where few do (t_ev = 10 ms,
#: f_max = 0.1, one request a window: 1.3e10 took 4.6 s; N = 20, FoV 180, 3.3e8, 0.22 s) ...
RL_NOTICE_UPDATES = 1e10
#: ... and the energy simulation's requests (episodes x N x requests per episode; the defaults: 2.9e7).
RL_NOTICE_REQUESTS = 1e9


def rl_notice(cfg) -> str | None:
    """One line for stderr where the RL method's (or LP+RL's) training is far above the defaults'
    work: ``grid visits / RL_NOTICE_GRID_VISITS + window updates / RL_NOTICE_UPDATES + requests /
    RL_NOTICE_REQUESTS >= 1``, each term at most about half a minute on this project's VM (the window
    updates an upper bound); None otherwise, or where the input is bad (the run names it)."""
    from aiotlib.config import evaluation_grid, method_from, scenario_from

    try:
        scenario = scenario_from(cfg.scenario)
        if str(cfg.method.name) not in ("rl", "lp_rl"):
            return None
        method = method_from(cfg.method, scenario.region_m)
        grid_points = evaluation_grid(scenario.region_m, method.training_resolution_m,
                                      "method.training_resolution_m").n_points
    except ConfigError:
        return None
    windows = max(1, round(method.training_horizon_s / scenario.t_ev_s))
    points = scenario.sensor.sector_area_m2 / method.training_resolution_m**2
    visits = method.episodes * grid_points
    updates = method.episodes * scenario.devices * points * windows
    requests = method.episodes * scenario.devices * (method.training_horizon_s / scenario.tti_s) * scenario.f_max
    if visits / RL_NOTICE_GRID_VISITS + updates / RL_NOTICE_UPDATES + requests / RL_NOTICE_REQUESTS < 1:
        return None
    return (f"note: the training may take up to a minute or more: {method.episodes} episodes of {scenario.devices} "
            f"devices on a training grid of {grid_points:,} points (method.training_resolution_m="
            f"{method.training_resolution_m:g}), about {visits:.2g} grid-point visits, up to {updates:.2g} "
            f"point-window updates and {requests:.2g} energy requests (method.training_horizon_s="
            f"{method.training_horizon_s:g}); the representative scenario at the defaults does about 1.5e+06, "
            f"5.4e+06 and 2.9e+07, in under a second (the updates are an upper bound: README \"Larger regions\")")


def milp_notice(cfg) -> str | None:
    """One line for stderr where the LP method solves eq. (13) exactly (``method.exact_milp=true``):
    branch and bound runs up to its time limit, silently otherwise."""
    method = cfg.method
    if str(method.get("name")) == "lp" and method.get("exact_milp") is True:
        return (f"note: method.exact_milp=true solves eq. (13) by branch and bound, for up to "
                f"method.milp_time_limit_s={method.get('milp_time_limit_s')} s")
    return None


#: Config groups of ``conf/optimize.yaml``: ``optimize`` takes one name of each (Hydra would merge a list).
CONFIG_GROUPS = ("method", "scenario", "profile")


def key_value_overrides(argv: list[str]) -> list[tuple[str, str]]:
    """``(key, value)`` of each ``key=value`` override, in order, the key without its ``+``/``++``/``~``."""
    return [(key.lstrip("+~"), value) for key, sep, value in (arg.partition("=") for arg in argv) if sep]


def check_list_overrides(argv: list[str]) -> None:
    """Refuse, naming the key, the two list values a user may plausibly try: a list of config names
    (``method=[grid,lp]``, which Hydra would merge into one config, then report a clash of settings)
    and ``scenario.region_m=[20,20]`` (the deployment file's spelling of the side)."""
    from aiotlib.config import conf_dir

    for key, value in key_value_overrides(argv):
        value = value.strip()
        if not value.startswith("["):
            continue
        if key in CONFIG_GROUPS:
            names = " | ".join(sorted(p.stem for p in (conf_dir() / key).glob("*.yaml")))
            raise ConfigError(f"{key}={value} is a list: optimize takes one {key} ({names}); run it once per {key}")
        if key == "scenario.region_m":
            raise ConfigError(f"scenario.region_m={value} is a list: it is the side L (m) of the square region, "
                              f"one number (a deployment file writes it as [L, L])")


def repeated_override_notices(argv: list[str]) -> list[str]:
    """One stderr line per key given more than once (Hydra takes the last without a word), printed
    once the run has succeeded."""
    values: dict[str, list[str]] = {}
    for key, value in key_value_overrides(argv):
        values.setdefault(key, []).append(value)
    return [f"note: {key} is given {len(v)} times ({', '.join(v)}): the last, {v[-1]}, is used"
            for key, v in values.items() if len(v) > 1]


def unused_profile_notices(argv: list[str]) -> list[str]:
    """One stderr line per ``profile.<key>`` override other than ``profile.resolution_m``: ``optimize``
    takes only the evaluation resolution from the profile (``mc_runs``, ``densities``,
    ``method_overrides`` ... are the figure sweeps'), so such an override changes nothing."""
    keys = dict.fromkeys(key for key, _ in key_value_overrides(argv)
                         if key.startswith("profile.") and key != "profile.resolution_m")
    return [f"note: {key} is not used by optimize, which takes only profile.resolution_m from the profile "
            f"(the rest is the figure sweeps'; a method setting goes as method.<key>=...)" for key in keys]


def all_off_notice(deployment) -> str | None:
    """One stderr line where every device of the optimised deployment has duty cycle 0 (so the
    coverage is 0 and the run still succeeded), with the reason for the learning methods."""
    if (deployment.duty_cycle > 0).any():
        return None
    why = (": eq. (11)'s energy term pays for sleep, and where a few devices cover little the training can switch "
           "them all off (README 'At a glance', 'RL and LP+RL')" if deployment.method in ("rl", "lp_rl") else "")
    return f"note: every one of the {deployment.n_devices} devices has duty cycle 0, so nothing is sensed{why}"


def _optimize(argv: list[str]) -> int:
    from aiotlib.config import compose, method_from, scenario_from
    from aiotlib.experiments.optimize import run_optimize

    if any(arg in ("-h", "--help") for arg in argv):
        print(optimize_help())
        return 0
    for arg in argv:
        if arg.startswith("-"):
            raise ConfigError(f"optimize takes Hydra overrides key=value, not {arg!r}")
    check_list_overrides(argv)
    try:  # composed once for the note and the warm-up; run_optimize composes its own and names any error
        cfg = compose("optimize", argv)
    except ConfigError:
        cfg = None
    if cfg is not None:
        try:
            scenario = scenario_from(cfg.scenario)
            method = method_from(cfg.method, scenario.region_m)
        except ConfigError:  # the run names it, in its own order
            pass
        else:
            check_method_grids(scenario, method)
        for notice in (lp_notice(cfg), milp_notice(cfg), rl_notice(cfg)):
            if notice:
                print(notice, file=sys.stderr)
        warm_up(cfg)
    outcome, path = run_optimize(argv)
    for notice in repeated_override_notices(argv) + unused_profile_notices(argv):  # after the run: bad input
        print(notice, file=sys.stderr)  # stays one line, the error
    if outcome.method_report.get("milp_optimal") is False:
        print(f"note: the exact MILP stopped at its time limit with a relative gap of {outcome.method_report['milp_gap']:.3g} "
              f"to its dual bound (reported.method.milp_gap); a larger method.milp_time_limit_s may close it", file=sys.stderr)
    note = all_off_notice(outcome.deployment)
    if note:
        print(note, file=sys.stderr)
    print(json.dumps({
        "output": path,
        "mean_effective_coverage": outcome.coverage.mean_effective_coverage,
        "runtime_s": outcome.runtime_s,
    }))
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(USAGE, file=sys.stdout if argv else sys.stderr)  # asked for: stdout; a missing command: an error
        return 0 if argv else 2
    command, rest = argv[0], argv[1:]
    commands = {"evaluate": _evaluate, "optimize": _optimize}
    if command not in commands:
        print(f"error: unknown command {command!r}; use evaluate or optimize", file=sys.stderr)
        return 2
    try:
        return commands[command](rest)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except SolverError as exc:  # HiGHS failed or returned a solution that failed its check: no file is written
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except (KeyboardInterrupt, SystemError) as exc:
        return interrupted(exc)


#: Exit status after Ctrl-C (128 + SIGINT, as a shell reports a process ended by it).
INTERRUPTED = 130


def caused_by_interrupt(exc: BaseException) -> bool:
    """Whether ``exc`` comes of a Ctrl-C: a numba-compiled function (the coverage kernels, our
    method's swap rounds) in which the KeyboardInterrupt is raised returns to Python as
    ``SystemError("CPUDispatcher(...) returned a result with an exception set")`` whose cause is
    the KeyboardInterrupt. Follows ``__cause__`` and ``__context__``."""
    seen: set[int] = set()
    current: BaseException | None = exc
    while current is not None and id(current) not in seen:
        if isinstance(current, KeyboardInterrupt):
            return True
        seen.add(id(current))
        current = current.__cause__ or current.__context__
    return False


def interrupted(exc: KeyboardInterrupt | SystemError) -> int:
    """What an entry point's ``except (KeyboardInterrupt, SystemError)`` returns: after a Ctrl-C
    (:func:`caused_by_interrupt`), the one line ``interrupted`` on stderr and :data:`INTERRUPTED`;
    any other SystemError is raised again."""
    if not caused_by_interrupt(exc):  # a SystemError of its own
        raise exc
    print("interrupted", file=sys.stderr)
    return INTERRUPTED


def exit_promptly_on_interrupt(grace_s: float = 2.0) -> None:
    """Let Ctrl-C end the command even inside a solver's compiled code: HiGHS runs an LP relaxation
    for minutes without returning to Python (README "Larger regions"), and Python raises
    KeyboardInterrupt only when it does. A watchdog thread, woken by the signal through
    ``signal.set_wakeup_fd``, gives the main thread ``grace_s`` seconds to stop by itself (it does
    wherever it runs Python code), then ends the process with status ``INTERRUPTED``. HiGHS releases
    the GIL, so the thread runs; files are written atomically, so no half-written file stays.
    Installed by ``python -m aiotlib`` only, not by :func:`main` (tests call it in their process)."""
    import os
    import signal
    import socket
    import threading
    import time

    reader, writer = socket.socketpair()
    writer.setblocking(False)
    signal.set_wakeup_fd(writer.fileno(), warn_on_full_buffer=False)

    def watch() -> None:
        _ = writer  # the wakeup fd's socket lives as long as the thread (closed when collected)
        while True:
            if signal.SIGINT in reader.recv(64):
                time.sleep(grace_s)
                print("interrupted", file=sys.stderr, flush=True)
                os._exit(INTERRUPTED)

    threading.Thread(target=watch, name="interrupt-watchdog", daemon=True).start()


def exit_ignoring_late_interrupts(code: int) -> None:
    """``sys.exit(code)`` once the command is done, with Ctrl-C ignored from here on: the result is
    written (atomically), and a Ctrl-C that landed in the interpreter's teardown (its ``atexit``
    handlers, about a second after numba and torch) printed a KeyboardInterrupt traceback after it.
    (One that lands before ``main`` returns is an interrupt as any other: one line, status 130.)"""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    sys.exit(code)


if __name__ == "__main__":
    exit_promptly_on_interrupt()
    exit_ignoring_late_interrupts(main())
