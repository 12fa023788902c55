"""What every figure experiment shares: config composition, the results store, the key check, saving.

A figure module (``coverage_vs_density``, ``min_density``, ...) defines

* ``FIGURE`` (its name, also the notebook's and the output files' stem),
* ``section(cfg) -> dict``: the part of the resolved config its numbers depend on (the store key),
* ``validate(cfg)``: fail early, naming the parameter,
* ``part_params(cfg) -> dict[part_id, tuple]`` and ``compute_part(cfg, *params) -> DataFrame``:
  the sweep, one independent, atomically written unit of work per part,
* ``plot(df, cfg)``: a matplotlib Figure,

and gets ``results_store``, ``load_or_compute`` and ``save`` from :func:`experiment_api`. The
sweep engine (:mod:`aiotlib.experiments.sweep`) computes any subset of the parts in other processes
(Hydra multirun with the basic, joblib or submitit launcher); ``load_or_compute`` then only
assembles them.
"""

from __future__ import annotations

from collections.abc import Sequence
from types import ModuleType
from typing import Any

import pandas as pd
from omegaconf import DictConfig

from aiotlib.config import compose, resolve_path
from aiotlib.errors import ConfigError
from aiotlib.experiments.store import ResultStore, compute_parts, store_for


def figure_config(profile: str = "quick", overrides: Sequence[str] | None = None) -> DictConfig:
    """Compose ``conf/figures.yaml`` exactly as the driver does (used by the notebooks)."""
    return compose("figures", [f"profile={profile}", *(overrides or [])])


def standard_section(cfg: DictConfig, figure: str, methods: Sequence[str] | None = None,
                     profile: Any = None, figure_node: Any = None) -> dict[str, Any]:
    """The config a figure's numbers depend on: scenario, profile, its own figure config, the
    methods it runs (``methods``, default: the figure's ``methods``) and the seed. ``profile``
    and ``figure_node`` replace the profile / figure nodes where a figure derives them."""
    from aiotlib.config import resolved_dict

    fig = cfg.figure_configs[figure]
    names = list(fig.methods if methods is None else methods)
    return {
        "scenario": resolved_dict(cfg.scenario),
        "profile": resolved_dict(cfg.profile if profile is None else profile),
        "figure": resolved_dict(fig) if figure_node is None else figure_node,
        "methods": {m: resolved_dict(cfg.methods[m]) for m in names},  # profile overrides are in "profile"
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
    """The figure's tidy table: read from ``data/`` when computed, else computed part by part.

    ``only`` restricts the work to some part ids (a shard of a multirun); with ``assemble=False``
    nothing is concatenated and None is returned.
    """
    module.validate(cfg)
    check_expected_key(module, cfg, expected_key)
    params = module.part_params(cfg)
    unknown = sorted(set(only or ()) - set(params))
    if unknown:
        raise ConfigError(f"parts {unknown} are not parts of {module.FIGURE}")
    return compute_parts(
        results_store(module, cfg), list(params), lambda pid: module.compute_part(cfg, *params[pid]),
        desc=f"{module.FIGURE} [{cfg.profile.name}]", progress=progress, only=only, assemble=assemble,
    )


def save(module: ModuleType, fig, cfg: DictConfig, extra: dict[str, Any] | None = None) -> list:
    """Write ``figures/<FIGURE>.{pdf,png,json}`` with provenance (commit, config hash, versions)."""
    from aiotlib.plotting import provenance, save_figure

    store = results_store(module, cfg)
    prov = provenance(store.key, str(cfg.profile.name),
                      {"figure": module.FIGURE, "results": str(store.results_path.name),
                       "results_key": store.folder.name, **(extra or {})})
    return save_figure(fig, resolve_path(cfg.paths.figures_dir) / module.FIGURE, prov)


def experiment_api(module_name: str) -> tuple:
    """``results_store``, ``load_or_compute`` and ``save`` bound to the module ``module_name``.

    Usage at the bottom of a figure module::

        results_store, load_or_compute, save = experiment_api(__name__)
    """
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

    bound_store.__doc__ = results_store.__doc__
    bound_load.__doc__ = load_or_compute.__doc__
    bound_save.__doc__ = save.__doc__
    return bound_store, bound_load, bound_save
