"""Shared fixtures. ``make test`` runs the suite on pytest-xdist workers (``--dist loadgroup``); the
tests that execute notebooks or read the shared tiny results carry ``xdist_group("notebooks")``, so
one worker runs them in turn: Jupyter kernels then start one at a time (two at once can race for
ZMQ ports) and ``tiny_results`` is computed once."""

import io
import os
import shutil
import warnings
from contextlib import redirect_stderr, redirect_stdout
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

settings.register_profile("ci", max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("ci")


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


#: The tiny profile's settings shared by the tests that read every figure's results (the runtime
#: figure with two repeats at the profile's method settings, a two-resolution study).
TINY_OVERRIDES = ["figure_configs.runtime_comparison.repeats=2", "figure_configs.runtime_comparison.method_settings=profile",
                  "table_configs.resolution_study.resolutions_m=[0.5,0.25]",
                  "table_configs.resolution_study.reference_m=0.25"]


def result_paths(root: Path) -> list[str]:
    """Overrides that put a config's results under ``root / 'data'`` and its figures under ``root / 'figures'``."""
    return [f"paths.data_dir={root / 'data'}", f"paths.figures_dir={root / 'figures'}"]


@dataclass(frozen=True)
class TinyResults:
    """A results folder holding every figure of the tiny profile (and the resolution study)."""

    data_dir: Path
    overrides: list[str]

    def copy_to(self, root: Path) -> list[str]:
        """Copy the results into ``root / 'data'``; return the overrides of a config that reads them
        there and writes its figures to ``root / 'figures'``."""
        shutil.copytree(self.data_dir, root / "data")
        return [*result_paths(root), *self.overrides]


@pytest.fixture(scope="session")
def tiny_results(tmp_path_factory) -> TinyResults:
    """Every figure of the tiny profile computed once per test process, for the tests that only read
    results (claims, notebooks, tables); each copies them into its own folder (`TinyResults.copy_to`).
    Computing, caching and resuming from an empty folder are tested on their own (test_figures.py,
    test_committed.py, test_sweep.py). Under pytest-xdist the tests that use this fixture share one
    worker (their `xdist_group`), so it is computed once."""
    from aiotlib.experiments import claims
    from aiotlib.experiments.common import figure_config

    worker = os.environ.get("PYTEST_XDIST_WORKER")
    if worker is not None:  # the workers' temp folders share a parent: a second computation finds the flag
        flag = tmp_path_factory.getbasetemp().parent / "tiny_results.computed"
        try:
            os.close(os.open(flag, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
        except FileExistsError:
            raise RuntimeError(f"the tiny results are computed on a second worker ({worker}): the notebook tests' "
                               "xdist_group was not honoured (run pytest with --dist loadgroup, pytest-xdist >= 3.9)") from None
    root = tmp_path_factory.mktemp("tiny_results")
    claims.compute(figure_config("tiny", [*result_paths(root), *TINY_OVERRIDES]), progress=False)  # all six figures + resolution study
    return TinyResults(root / "data", list(TINY_OVERRIDES))


@dataclass(frozen=True)
class CliResult:
    """What a command line run gave: exit status, stdout, stderr (the fields of ``subprocess.run``'s)."""

    returncode: int
    stdout: str
    stderr: str


@pytest.fixture
def cli_in_process(monkeypatch):
    """``python -m aiotlib ARGS`` as ``aiotlib.__main__.main(ARGS)`` in this process (from ``cwd``):
    its exit status and what it printed, a warning counting as a line on stderr (as the process
    would show it). Saves a process start (about 2 s) per call for the many bad-input cases;
    test_validation.py checks that the real process prints the same."""

    def run(*args: str, cwd: Path | None = None) -> CliResult:
        from aiotlib.__main__ import main

        if cwd is not None:
            monkeypatch.chdir(cwd)
        out, err = io.StringIO(), io.StringIO()
        with warnings.catch_warnings(record=True) as caught, redirect_stdout(out), redirect_stderr(err):
            warnings.simplefilter("always")
            code = main(list(args))
        shown = "".join(f"{w.category.__name__}: {w.message}\n" for w in caught)
        return CliResult(code, out.getvalue(), err.getvalue() + shown)

    return run


@pytest.fixture
def compiled_code_interrupted():
    """A function returning what a numba-compiled function returns to Python when Ctrl-C lands in it
    (seen from our method's ``swap_rounds`` and the kernel's ``sparse_log_miss``): a SystemError
    caused by the KeyboardInterrupt."""

    def make() -> SystemError:
        try:
            try:
                raise KeyboardInterrupt
            except KeyboardInterrupt as cause:
                raise SystemError("CPUDispatcher(<function swap_rounds>) returned a result with an exception set") from cause
        except SystemError as exc:
            return exc

    return make
