# aiot-coverage: every target that runs Python creates/refreshes the virtual environment from environment.lock first.
SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c
.DEFAULT_GOAL := help

PYTHON_BOOT ?= python3.11
VENV        := .venv
PY          := $(VENV)/bin/python
STAMP       := $(VENV)/.installed-from-lock
KERNEL      := aiot-coverage
PROFILE     ?= quick
NAME        ?=
FIGURE      ?= $(NAME)
JOBS        ?= 2
SHARDS      ?= $(shell expr 4 \* $(JOBS))
LAUNCHER    ?= joblib
OVERRIDES   ?=
SWEEP_ARGS  ?=
STALE       ?= compute
STRIDE      ?= 9
PROFILE_ESTIMATE ?= paper
ESTIMATE_FLAGS ?=
COMMIT      ?= false

comma := ,
empty :=
space := $(empty) $(empty)
# $(call names,NAME): the names of NAME as a Hydra list's items ("a b" and "a,b" both give a,b).
names = $(subst $(space),$(comma),$(strip $(subst $(comma),$(space),$(1))))
# $(call need,VALUE,TARGET,VARIABLE,KIND): refuse to run TARGET without VARIABLE (no default: a bare
# `make figure` rebuilt coverage_vs_density and rewrote its tracked files), naming what it takes.
need = @if [ -z "$(strip $(1))" ]; then echo "error: make $(2) needs $(3)=<$(4)>; the $(4)s: $$($(PY) -c \
  'from aiotlib.experiments.run_figures import FIGURES, TABLES; print(", ".join({"figure": FIGURES, "table": TABLES}["$(4)"]))')" >&2; exit 2; fi

.PHONY: help env test figures figure sweep paper table lab bench bench-figures bench-scaling bench-render bench-candidates bench-budget bench-paper lock clean-figures

help: ## list the targets
	@grep -E '^[a-zA-Z_-]+:.*## ' $(MAKEFILE_LIST) | awk 'BEGIN{FS=":.*## "}{printf "  make %-17s %s\n", $$1, $$2}'
	@echo "  variables: PROFILE=$(PROFILE) (quick|paper|tiny: conf/profile/)  NAME=<figure or table> for 'make figure' / 'make table'"
	@echo "             STALE=$(STALE) (compute|plot: committed results of other code/config)  COMMIT=$(COMMIT) (true: copy results to data/committed)"
	@echo "  make sweep: FIGURE=$(or $(FIGURE),<figure>) JOBS=$(JOBS) (jobs at once) SHARDS=$(SHARDS) (default 4 x JOBS) LAUNCHER=$(LAUNCHER) (basic|joblib|submitit_local|submitit_slurm)"
	@echo "             OVERRIDES='k=v ...' (config overrides: sweep and driver; also for figure, figures, table)  SWEEP_ARGS='hydra.launcher.partition=cpu ...' (sweep only);"
	@echo "             'make figures' (same PROFILE, no OVERRIDES) then reuses the swept results"

$(STAMP): environment.lock pyproject.toml
	@echo ">> creating $(VENV) from environment.lock (pip, quietly: about 1-3 minutes the first time)"
	@test -x $(PY) || $(PYTHON_BOOT) -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' 2>/dev/null \
	  || { echo "error: PYTHON_BOOT=$(PYTHON_BOOT) is not a Python 3.11 on PATH, and environment.lock is for 3.11:" >&2; \
	       echo "  install Python 3.11, or name it: make env PYTHON_BOOT=/path/to/python3.11" >&2; exit 1; }
	@test -x $(PY) || $(PYTHON_BOOT) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check --require-hashes --no-deps -r environment.lock 2>&1 | { grep -v "is ignored: it is neither a file nor a directory" || true; } \
	  || { echo "error: pip could not install environment.lock. If it found no torch==2.13.0+cpu (not on PyPI):" >&2; \
	       echo "  export PIP_EXTRA_INDEX_URL=https://download.pytorch.org/whl/cpu, then make again (README 'CPU-only PyTorch')" >&2; exit 1; }
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e . 2>&1 | { grep -v "is ignored: it is neither a file nor a directory" || true; }
	$(PY) -m ipykernel install --sys-prefix --name $(KERNEL) --display-name "Python (aiot-coverage)" >/dev/null
	@if $(PY) -m pip list 2>/dev/null | grep -qi '^nvidia-'; then echo "error: CUDA (nvidia-*) wheels were installed; see README 'CPU-only PyTorch'" >&2; exit 1; fi
	@touch $(STAMP)

env: $(STAMP) ## create or refresh the virtual environment only

# TEST_JOBS pytest-xdist workers. The tests that run notebooks share one worker (their xdist_group),
# so kernels start one at a time; that worker's share (about 4 minutes) bounds the suite, so more
# than 2 workers gain little (and 'auto' counts the host's CPUs, not a container's quota).
# TEST_JOBS=auto: one per CPU; TEST_JOBS=0: one process, no workers.
TEST_JOBS ?= 2
test: $(STAMP) ## run the test suite on pytest-xdist workers (about 5 minutes on 2 cores)
	$(PY) -m pytest -q -n $(TEST_JOBS) --dist loadgroup

figures: $(STAMP) ## regenerate every figure and table under figures/ (PROFILE=quick|paper|tiny)
	$(PY) -m aiotlib.experiments.run_figures profile=$(PROFILE) stale_results=$(STALE) commit_results=$(COMMIT) $(OVERRIDES)

figure: $(STAMP) ## rebuild one figure (or several: NAME="a b"): make figure NAME=coverage_vs_density
	$(call need,$(NAME),figure,NAME,figure)
	$(PY) -m aiotlib.experiments.run_figures profile=$(PROFILE) figures=[$(call names,$(NAME))] tables=[] stale_results=$(STALE) commit_results=$(COMMIT) $(OVERRIDES)

# $(call sweep_jobs,FIGURES,SHARDS,PROFILE): one multirun over the parts of FIGURES (comma-separated),
# each figure's parts dealt into SHARDS shards, JOBS jobs at once under joblib (the same command for
# `make sweep` and `make paper`). Jobs are queued figure by figure as listed and, within a figure,
# from the last shard to the first: the figures list their parts by increasing density, so the last
# shards hold the heaviest parts, and a pool that starts them first ends on light ones (longest
# first: on the paper's coverage sweep, 2 jobs, 43 min instead of the 45 measured in shard order,
# replayed from the measured part times).
sweep_jobs = $(PY) -m aiotlib.experiments.sweep -m figure=$(1) 'shard=range($(shell expr $(2) - 1),-1,-1)' \
  n_shards=$(2) profile=$(3) hydra/launcher=$(LAUNCHER) $(if $(filter joblib,$(LAUNCHER)),hydra.launcher.n_jobs=$(JOBS))

# The figures `make paper` computes in its pool: the heaviest first; runtime_comparison is left to the
# driver, which runs it alone on the machine, because it measures the methods' times.
PAPER_SWEPT := min_density,coverage_vs_density,mu_sensitivity,layouts_time_maps,instantaneous_trace

# The jobs compute the parts (resumable: rerun after a kill); the driver then only assembles them.
# SHARDS defaults to 4 x JOBS: with one shard per job the last shard (the heaviest parts) ends last
# alone; with four per job, queued heaviest first, the pool ends on light ones.
sweep: $(STAMP) ## one figure in SHARDS shards, JOBS at once, then its notebook: make sweep FIGURE=min_density JOBS=4
	$(call need,$(FIGURE),sweep,FIGURE,figure)
	$(call sweep_jobs,$(FIGURE),$(SHARDS),$(PROFILE)) $(OVERRIDES) $(SWEEP_ARGS)
	$(PY) -m aiotlib.experiments.run_figures profile=$(PROFILE) figures=[$(FIGURE)] tables=[] $(OVERRIDES)

# The whole paper profile, resumable: rerun after an interruption and only the missing parts are computed.
paper: $(STAMP) ## the paper profile (hours): its figures' parts in one pool (SHARDS shards each, JOBS at once), then all figures and tables -> figures/paper (COMMIT=true: to data/committed)
	$(call sweep_jobs,$(PAPER_SWEPT),$(SHARDS),paper) $(SWEEP_ARGS)
	$(PY) -m aiotlib.experiments.run_figures profile=paper 'tables=[runtime,paper_tables,claims]' \
	  commit_results=$(COMMIT)

table: $(STAMP) ## rebuild one table: make table NAME=grid_ablation|runtime|paper_tables|resolution_study|claims
	$(call need,$(NAME),table,NAME,table)
	$(PY) -m aiotlib.experiments.run_figures profile=$(PROFILE) figures=[] tables=[$(call names,$(NAME))] $(OVERRIDES)

bench: $(STAMP) ## benchmarks -> BENCHMARKS.md, BENCHMARKS.json, figures/scaling.png (never asserted)
	OPENBLAS_NUM_THREADS=1 $(PY) -m aiotlib.experiments.bench

bench-figures: $(STAMP) ## time the quick profile's make figures from an empty results folder -> BENCHMARKS.figures.json and BENCHMARKS.md
	$(PY) -m aiotlib.experiments.bench figures-time --profile $(PROFILE)

bench-scaling: $(STAMP) ## the kernel's and the methods' scaling in N and P beside Sec. IV-E (a few minutes; also in make bench) -> BENCHMARKS.scaling.json, figures/scaling.png
	OPENBLAS_NUM_THREADS=1 $(PY) -m aiotlib.experiments.bench scaling

bench-candidates: $(STAMP) ## the LP's and LP+RL's coarse candidate set against the fine one over the quick coverage grid (about 6 minutes, resumable) -> BENCHMARKS.candidates.json and BENCHMARKS.md
	OPENBLAS_NUM_THREADS=1 $(PY) -m aiotlib.experiments.bench candidates

bench-budget: $(STAMP) ## RL's and LP+RL's coverage, training objective and time against their episode budget, N = 100 (about 6 minutes, resumable) -> BENCHMARKS.budget.json and BENCHMARKS.md
	OPENBLAS_NUM_THREADS=1 $(PY) -m aiotlib.experiments.bench budget

bench-render: $(STAMP) ## re-render BENCHMARKS.md from the kept records, timing nothing (after a change of the library)
	$(PY) -m aiotlib.experiments.bench render

bench-paper: $(STAMP) ## estimate the paper profile's sweeps from a timed fraction of their parts -> BENCHMARKS.md (STRIDE=9; ESTIMATE_FLAGS=--fresh times parts already stored too)
	$(PY) -m aiotlib.experiments.bench estimate --profile $(PROFILE_ESTIMATE) --stride $(STRIDE) $(ESTIMATE_FLAGS)

lab: $(STAMP) ## open JupyterLab on notebooks/ (extra flags: LAB_ARGS=--no-browser)
	$(VENV)/bin/jupyter lab --notebook-dir=notebooks $(if $(filter 0,$(shell id -u)),--allow-root) $(LAB_ARGS)

# Refresh the lock from pyproject.toml (needs `pip install uv`). The CPU torch wheel is found where
# pip finds it on this machine (pip's find-links), or on PyTorch's CPU index elsewhere.
TORCH_SOURCE = $(if $(shell pip config get global.find-links 2>/dev/null),--find-links $(shell pip config get global.find-links 2>/dev/null),--extra-index-url https://download.pytorch.org/whl/cpu --index-strategy unsafe-best-match)
lock: ## re-resolve environment.lock from pyproject.toml (uv pip compile)
	uv pip compile pyproject.toml --extra dev --generate-hashes --python-version 3.11.7 --no-header $(TORCH_SOURCE) -o environment.lock
	@! grep -q 'file:' environment.lock || { echo "error: a local path leaked into environment.lock" >&2; exit 1; }

clean-figures: ## remove the generated outputs git ignores: executed notebooks, figures/<profile>/ but the paper's (committed figures stay)
	rm -rf figures/executed figures/*/executed
	find figures -mindepth 1 -maxdepth 1 -type d ! -name paper -exec rm -rf {} +
	@echo "kept the committed figures (figures/*.pdf|png|json, figures/paper/); git checkout -- figures restores any you regenerated"
