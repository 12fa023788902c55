"""Sweep engine: compute one figure's parts in parallel jobs (a Hydra multirun); the driver assembles.

    python -m aiotlib.experiments.sweep -m figure=coverage_vs_density shard=0,1,2,3 n_shards=4 \\
        [profile=quick] [k=v ...] [hydra/launcher=joblib|submitit_local|submitit_slurm]
    python -m aiotlib.experiments.run_figures profile=quick figures=[coverage_vs_density] [k=v ...]

``make sweep FIGURE=... PROFILE=... JOBS=... LAUNCHER=...`` runs both (``conf/sweep.yaml`` documents
the launchers and their fields). ``make paper`` computes the parts of five paper figures in one
multirun (``figure=a,b,... shard=range(7,-1,-1)``: one pool, each figure's shards queued from the
last, which holds its heaviest parts, to the first) and then builds every figure. A job whose figure
has committed results matching its key computes nothing.

Sharding: the parts of a figure (``part_params(cfg)``, in its order) are dealt round robin, so job
``shard`` of ``n_shards`` computes the parts whose index % n_shards == shard, in a plain Python
process, and assembles nothing. Each part is written atomically to
``<data_dir>/<figure>/<profile>-<key>/parts/<id>.csv``; the driver, given the same profile and
overrides, resolves the same results key, finds every part and only concatenates them. A killed
job loses at most the part it was computing: rerunning the same command skips the finished parts
(whatever the number of shards), so a sweep resumes where it stopped. Each job appends one line per
part it computed (figure, part, start, seconds, process) to ``part_times.jsonl`` in its Hydra output
folder; :func:`part_times` / ``python -m aiotlib.experiments.bench sweep-times <sweep dir>`` read them.

Before anything is launched, every job's config is composed and validated here, in this process:
a bad value (an unknown ``figure``, a ``shard`` outside ``[0, n_shards)``, any parameter the
figure checks) exits with status 2 and one line naming the parameter, and no job is queued.
Hydra's own files (config, logs, the submitit folder) go under ``<data_dir>/hydra/``.
"""

from __future__ import annotations

import json
import os
import socket
import sys
import time
from pathlib import Path
from types import ModuleType

import hydra
from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra._internal.utils import get_args_parser
from hydra.core.hydra_config import HydraConfig
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import HydraException
from omegaconf import DictConfig, OmegaConf

from aiotlib.__main__ import exit_ignoring_late_interrupts, exit_promptly_on_interrupt, interrupted
from aiotlib.config import compose, conf_dir, hydra_error_message, resolve_path
from aiotlib.errors import ConfigError
from aiotlib.experiments.common import _committed, results_store
from aiotlib.experiments.run_figures import FIGURES, check_figure_method_grids, check_parameter_kinds
from aiotlib.experiments.store import compute_parts

CONFIG_NAME = "sweep"

#: One JSON line per part a job computed (figure, part, shard, start time, seconds, process, host), in
#: the job's Hydra output folder: what :func:`part_times` and ``bench sweep-times`` read back.
PART_TIMES = "part_times.jsonl"

# conf/sweep.yaml puts Hydra's files under the data folder, resolved as every config path is (Hydra
# hands this process's resolvers to the joblib and submitit jobs with the rest of its state).
OmegaConf.register_new_resolver("aiot.repo_path", lambda path: str(resolve_path(path)), replace=True)


def figure_module(name: str) -> ModuleType:
    """The experiment module of figure ``name``, from the figure driver's registry."""
    if name not in FIGURES:
        raise ConfigError(f"figure={name!r} is not a known figure; allowed: {sorted(FIGURES)}")
    return FIGURES[name]


def shard_parts(cfg: DictConfig) -> tuple[ModuleType, list[str]]:
    """The figure module and the part ids of job ``cfg.shard`` of ``cfg.n_shards``, all validated."""
    n_shards, shard = cfg.n_shards, cfg.shard
    if not isinstance(n_shards, int) or isinstance(n_shards, bool) or n_shards < 1:
        raise ConfigError(f"n_shards={n_shards!r} must be an integer >= 1")
    if not isinstance(shard, int) or isinstance(shard, bool) or not 0 <= shard < n_shards:
        raise ConfigError(f"shard={shard!r} is outside the allowed range [0, n_shards={n_shards})")
    module = figure_module(str(cfg.figure.name))
    check_parameter_kinds(cfg, [module.FIGURE], [])
    module.validate(cfg)
    check_figure_method_grids(cfg, [module.FIGURE])
    return module, [pid for i, pid in enumerate(module.part_params(cfg)) if i % n_shards == shard]


def job_overrides(overrides: list[str]) -> list[list[str]]:
    """The overrides of every job of a multirun, expanded as Hydra's basic sweeper expands them."""
    try:
        parsed = OverridesParser.create().parse_overrides(overrides)
    except HydraException as exc:
        raise ConfigError(hydra_error_message(exc)) from None
    return [job for batch in BasicSweeper.split_arguments(parsed, max_batch_size=None) for job in batch]


def check_sweep(argv: list[str]) -> None:
    """Compose and validate every job of the command line ``argv`` (Hydra's flags and overrides)."""
    for overrides in job_overrides(get_args_parser().parse_args(argv).overrides):
        for override in overrides:
            key, _, value = override.lstrip("+~").partition("=")
            if key == "figure":  # before composing: Hydra's own message would not list the figures
                figure_module(value)
            elif key.startswith("figure."):
                raise ConfigError(f"{key}: figure=<name> only selects the figure; "
                                  f"override figure_configs.<name>.* as for the driver")
        shard_parts(compose(CONFIG_NAME, overrides))


def run_job(cfg: DictConfig, job_dir: Path | None = None) -> list[str]:
    """One job of the sweep: compute this shard's missing parts (no assembly); their ids.

    ``job_dir``: where ``PART_TIMES`` goes (default: the job's Hydra output folder; none outside Hydra).

    Nothing is computed (and ``[]`` returned) when nothing was computed here yet and committed
    results match the figure's key exactly: the driver then uses those (``make paper`` on a fresh
    clone recomputes only the figures whose committed tables are stale or missing).
    """
    module, parts = shard_parts(cfg)
    store = results_store(module, cfg)
    exact = None if store.has_results() else _committed(module, cfg)[0]
    if exact is not None:
        print(f"[{module.FIGURE}] shard {cfg.shard} of {cfg.n_shards}: the committed results {exact.folder} match "
              f"the current code and config; nothing to compute", flush=True)
        return []
    if job_dir is None and HydraConfig.initialized():
        job_dir = Path(HydraConfig.get().runtime.output_dir)
    params = module.part_params(cfg)

    pending: list[dict] = []  # the time of the part just computed, recorded once the store has written it

    def record_pending() -> None:
        if job_dir is not None and pending:
            with open(job_dir / PART_TIMES, "a", encoding="utf-8") as f:
                f.write(json.dumps(pending.pop()) + "\n")
        pending.clear()

    def timed_part(pid: str):
        """The figure's own ``compute_part``, timed. ``compute_parts`` writes each part before it asks
        for the next, so the previous part's time is appended to the job's ``PART_TIMES`` here: a job
        killed mid-part never records a part that was not saved."""
        record_pending()
        start, t0 = time.time(), time.perf_counter()
        frame = module.compute_part(cfg, *params[pid])
        pending.append({"figure": module.FIGURE, "part": pid, "shard": cfg.shard, "n_shards": cfg.n_shards,
                        "start_unix_s": start, "seconds": time.perf_counter() - t0, "pid": os.getpid(),
                        "host": socket.gethostname()})
        return frame

    # the store skips the parts already written, so only the parts computed here are timed
    compute_parts(store, list(params), timed_part, desc=f"{module.FIGURE} [{cfg.profile.name}]",
                  progress=bool(cfg.progress), only=parts, assemble=False)
    record_pending()  # the last part, written by now
    print(f"[{module.FIGURE}] shard {cfg.shard} of {cfg.n_shards}: {len(parts)} parts in {store.folder}", flush=True)
    return parts


def part_times(sweep_dir: Path) -> list[dict]:
    """Every part time recorded under a multirun's folder (``data/hydra/<date>/<time>``), by start time."""
    records = []
    for path in sorted(Path(sweep_dir).rglob(PART_TIMES)):
        records += [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines() if line.strip()]
    return sorted(records, key=lambda r: r["start_unix_s"])


def summarize_part_times(records: list[dict]) -> dict:
    """Wall time (first start to last end), the sum of the part times per figure, the processes and
    the longest part of a multirun's records (:func:`part_times`)."""
    if not records:
        raise ConfigError("no part times recorded there (a sweep records them from this version on)")
    ends = [r["start_unix_s"] + r["seconds"] for r in records]
    by_figure: dict[str, float] = {}
    spans: dict[str, tuple[float, float]] = {}  # first start, last end of each figure's parts
    for r, end in zip(records, ends):
        by_figure[r["figure"]] = by_figure.get(r["figure"], 0.0) + r["seconds"]
        lo, hi = spans.get(r["figure"], (r["start_unix_s"], end))
        spans[r["figure"]] = (min(lo, r["start_unix_s"]), max(hi, end))
    longest = max(records, key=lambda r: r["seconds"])
    return {"wall_s": max(ends) - min(r["start_unix_s"] for r in records), "parts": len(records),
            "sum_s": sum(by_figure.values()), "sum_by_figure_s": by_figure,
            "wall_by_figure_s": {f: hi - lo for f, (lo, hi) in spans.items()},
            "processes": len({(r["host"], r["pid"]) for r in records}),
            "longest_part": {"figure": longest["figure"], "part": longest["part"], "seconds": longest["seconds"]}}


def reported_job(cfg: DictConfig) -> list[str]:
    """:func:`run_job` as Hydra's task: a ConfigError that only a part finds (``check_sweep`` found none)
    ends the sweep with its one line and status 2, as one found before the launch does, not with
    Hydra's stack trace; the parts finished before it are kept."""
    try:
        return run_job(cfg)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr, flush=True)
        raise SystemExit(2) from None


#: The command line application (it reads ``sys.argv``), with ``reported_job`` (``run_job``) as each job's task.
hydra_app = hydra.main(version_base="1.3", config_path=str(conf_dir()), config_name=CONFIG_NAME)(reported_job)


def main() -> int:
    """``python -m aiotlib.experiments.sweep [-m] k=v ...``: check every job, then run Hydra."""
    try:
        check_sweep(sys.argv[1:])
        hydra_app()
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, SystemError) as exc:  # Ctrl-C: one line; the finished parts are on disk, a rerun resumes
        return interrupted(exc)
    return 0


if __name__ == "__main__":
    # Ctrl-C ends the whole multirun within about 2 s, even inside compiled code (numba turns the
    # KeyboardInterrupt into a SystemError, which Hydra's basic launcher took for one failed job and
    # went on to the next shard); the part being computed is lost, every finished one is kept.
    exit_promptly_on_interrupt()
    exit_ignoring_late_interrupts(main())
