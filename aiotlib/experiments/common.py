"""What every figure experiment shares: config composition, the results store, the key check, saving.

A figure module (``coverage_vs_density``, ``min_density``, ...) defines

* ``FIGURE`` (its name, also the notebook's and the output files' stem),
* ``section(cfg) -> dict``: the part of the resolved config its numbers depend on (the store key),
* ``validate(cfg)``: fail early, naming the parameter,
* ``part_params(cfg) -> dict[part_id, tuple]`` and ``compute_part(cfg, *params) -> DataFrame``:
  the sweep, one independent, atomically written unit of work per part,

and gets ``results_store``, ``load_or_compute``, ``save`` and ``plot`` from :func:`experiment_api`.
``plot(df, cfg)`` (a matplotlib Figure) is defined in ``aiotlib/plotting/<FIGURE>.py``: presentation
code, outside the code version, so a figure's look can change without a recompute. The sweep
engine (:mod:`aiotlib.experiments.sweep`) computes any subset of the parts in other processes
(Hydra multirun with the basic, joblib or submitit launcher); ``load_or_compute`` then only
assembles them.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from types import ModuleType
from typing import Any

import pandas as pd
from omegaconf import DictConfig, OmegaConf

from aiotlib.config import compose, resolve_path
from aiotlib.errors import ConfigError
from aiotlib.experiments.store import COMMITTED_TABLE, STALE_OPTIONS, ResultStore, compute_parts, find_committed, stale_reasons, store_for


def figure_config(profile: str = "quick", overrides: Sequence[str] | None = None) -> DictConfig:
    """Compose ``conf/figures.yaml`` exactly as the driver does (used by the notebooks)."""
    return compose("figures", [f"profile={profile}", *(overrides or [])])


def standard_section(cfg: DictConfig, figure: str, methods: Sequence[str] | None = None,
                     profile: Any = None, figure_node: Any = None, profile_methods: bool = True) -> dict[str, Any]:
    """The config a figure's numbers depend on: scenario, profile, its own figure config, the
    methods it runs (``methods``, default: the figure's ``methods``) and the seed. ``profile``
    and ``figure_node`` replace the profile / figure nodes where a figure derives them.

    Each method's settings are those it runs with: with ``profile_methods`` (a figure that runs
    :func:`~aiotlib.config.profile_method`), ``methods.<m>`` with the profile's ``method_overrides``
    merged in, so that a ``methods.<m>`` override the profile replaces keys no new results; without
    it (a figure that runs ``methods.<m>`` as it is), ``methods.<m>`` alone."""
    from aiotlib.config import resolved_dict

    fig = cfg.figure_configs[figure]
    names = list(fig.methods if methods is None else methods)
    node = cfg.profile if profile is None else profile
    overrides = (node.get("method_overrides") or {}) if profile_methods else {}
    return {
        "scenario": resolved_dict(cfg.scenario),
        "profile": resolved_dict(node),
        "figure": resolved_dict(fig) if figure_node is None else figure_node,
        "methods": {m: resolved_dict(OmegaConf.merge(cfg.methods[m], overrides.get(m) or {})) for m in names},
        "seed": int(cfg.seed),
    }


def results_store(module: ModuleType, cfg: DictConfig) -> ResultStore:
    return store_for(resolve_path(cfg.paths.data_dir), module.FIGURE, module.section(cfg))


def check_expected_key(module: ModuleType, cfg: DictConfig, expected_key: str | None) -> None:
    """A notebook must resolve exactly the config the driver computed; a mismatch is an error."""
    key = results_store(module, cfg).key
    if expected_key and key != expected_key:
        raise ConfigError(
            f"the notebook's config resolves to results key {key}, but the driver computed "
            f"{expected_key}: parameters differ"
        )


def load_or_compute(
    module: ModuleType, cfg: DictConfig, progress: bool = True, expected_key: str | None = None,
    only: Sequence[str] | None = None, assemble: bool = True,
) -> pd.DataFrame | None:
    """The figure's tidy table: read from ``data/`` when computed, else from the committed results
    (``paths.committed_dir``) when they match the key, else computed part by part.

    Committed results of the same figure and profile that do *not* match (other code or config)
    are stale: a message says what differs, then ``stale_results=compute`` (default) recomputes
    and ``stale_results=plot`` returns them as they are. ``only`` restricts the work to some part
    ids (a shard of a multirun; committed results are not consulted); with ``assemble=False``
    nothing is concatenated and None is returned.
    """
    module.validate(cfg)
    check_expected_key(module, cfg, expected_key)
    params = module.part_params(cfg)
    unknown = sorted(set(only or ()) - set(params))
    if unknown:
        raise ConfigError(f"parts {unknown} are not parts of {module.FIGURE}")
    store = results_store(module, cfg)
    if only is None and assemble and not store.has_results():
        found = committed_table(module, cfg, announce=True)
        if found is not None:
            return found
    return compute_parts(
        store, list(params), lambda pid: module.compute_part(cfg, *params[pid]),
        desc=f"{module.FIGURE} [{cfg.profile.name}]", progress=progress, only=only, assemble=assemble,
    )


def committed_table(module: ModuleType, cfg: DictConfig, announce: bool = False) -> pd.DataFrame | None:
    """The committed table to use for this figure and config, or None (compute instead).

    The exact match is used silently; stale ones (see :func:`load_or_compute`) are announced on
    stderr with what differs when ``announce``, and returned only with ``stale_results=plot``.
    """
    exact, closest = _committed(module, cfg)
    if exact is not None:
        return exact.load()
    if closest is None:
        return None
    if announce:
        reasons = stale_reasons(closest.meta, results_store(module, cfg).key_material)
        what = "plotting them as they are" if cfg.stale_results == "plot" else (
            "recomputing (make sweep runs the parts in parallel; stale_results=plot, or make figures STALE=plot, "
            "plots the committed ones instead)")
        print(f"[{module.FIGURE}] the committed {cfg.profile.name} results {closest.folder} are stale for the current "
              f"code or config (differs: {', '.join(reasons) or 'the key'}); {what}", file=sys.stderr, flush=True)
    return closest.load() if cfg.stale_results == "plot" else None


def check_stale_option(cfg: DictConfig) -> None:
    if cfg.stale_results not in STALE_OPTIONS:
        raise ConfigError(f"stale_results={cfg.stale_results!r} must be one of {list(STALE_OPTIONS)}")


def _committed(module: ModuleType, cfg: DictConfig):
    """The exact committed folder (or None) and, of the stale ones, the one closest to the current
    key material (fewest differences; or None)."""
    check_stale_option(cfg)
    store = results_store(module, cfg)
    exact, stale = find_committed(resolve_path(cfg.paths.committed_dir), store)
    closest = min(stale, key=lambda c: len(stale_reasons(c.meta, store.key_material)), default=None)
    return exact, closest


def results_source(module: ModuleType, cfg: DictConfig) -> dict[str, Any]:
    """Where the figure's table comes from, for the provenance: ``data`` (computed here, ``results.csv``),
    ``committed`` (the matching committed folder's ``results.csv.gz``) or ``committed-stale`` (with
    that folder's key, its ``results_dir`` and ``code_version``, and what differs)."""
    store = results_store(module, cfg)
    computed = {"results_source": "data", "results_key": store.folder.name, "results": store.results_path.name}
    if store.has_results():
        return computed
    exact, closest = _committed(module, cfg)
    if exact is not None:
        return {"results_source": "committed", "results_key": exact.folder.name, "results": COMMITTED_TABLE}
    if closest is not None and cfg.stale_results == "plot":
        return {"results_source": "committed-stale", "results_key": closest.folder.name, "results": COMMITTED_TABLE,
                "results_dir": closest.folder.parent.name, "code_version": closest.meta.get("code_version", "?"),
                "stale": stale_reasons(closest.meta, store.key_material)}
    return computed


def save(module: ModuleType, fig, cfg: DictConfig, extra: dict[str, Any] | None = None) -> list:
    """Write ``figures/<FIGURE>.{pdf,png,json}`` with provenance (commit, config hash, versions)."""
    from aiotlib.plotting import provenance, save_figure

    store = results_store(module, cfg)
    prov = provenance(store.key, str(cfg.profile.name),
                      {"figure": module.FIGURE, **results_source(module, cfg), **(extra or {})})
    return save_figure(fig, resolve_path(cfg.paths.figures_dir) / module.FIGURE, prov)


def experiment_api(module_name: str) -> tuple:
    """``results_store``, ``load_or_compute``, ``save`` and ``plot`` bound to the module ``module_name``.

    ``plot(df, cfg)`` is the figure's ``aiotlib.plotting.<FIGURE>.plot``: the look of a figure is
    presentation code, left out of :func:`~aiotlib.config.code_version`, so restyling a figure never
    makes its results stale. Usage at the bottom of a figure module::

        results_store, load_or_compute, save, plot = experiment_api(__name__)
    """
    import importlib
    import sys

    def _module() -> ModuleType:
        return sys.modules[module_name]

    def bound_store(cfg: DictConfig) -> ResultStore:
        return results_store(_module(), cfg)

    def bound_load(cfg: DictConfig, progress: bool = True, expected_key: str | None = None,
                   only: Sequence[str] | None = None, assemble: bool = True):
        return load_or_compute(_module(), cfg, progress, expected_key, only, assemble)

    def bound_save(fig, cfg: DictConfig, extra: dict[str, Any] | None = None) -> list:
        return save(_module(), fig, cfg, extra)

    def bound_plot(df: pd.DataFrame, cfg: DictConfig):
        return importlib.import_module(f"aiotlib.plotting.{_module().FIGURE}").plot(df, cfg)

    bound_store.__doc__ = results_store.__doc__
    bound_load.__doc__ = load_or_compute.__doc__
    bound_save.__doc__ = save.__doc__
    bound_plot.__doc__ = f"The figure as a matplotlib Figure: ``aiotlib.plotting.<FIGURE>.plot`` (here {module_name}'s)."
    return bound_store, bound_load, bound_save, bound_plot
