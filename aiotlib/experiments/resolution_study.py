"""How the evaluation grid spacing h changes the measured coverage, against the paper's 1 cm.

For each scenario and method of ``conf/table/resolution_study.yaml`` one deployment is optimised
and operated once (one draw of phases and harvests); the *same* activity counts are then evaluated
at every h of ``resolutions_m``, so the differences are due to the grid alone. Written as
``figures/resolution_study.md`` (and ``.csv``); the README uses it to justify each profile's h.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf

from aiotlib.config import evaluation_grid, method_from, resolve_path, resolved_dict, scenario_from
from aiotlib.errors import ConfigError
from aiotlib.experiments.store import compute_parts, store_for
from aiotlib.methods import method_function
from aiotlib.model.coverage import evaluate_counts
from aiotlib.model.deployment import atomic_write_text
from aiotlib.model.operation import simulate_counts
from aiotlib.rng import derive_rng

NAME = "resolution_study"


def _table(cfg: DictConfig) -> DictConfig:
    return cfg.table_configs[NAME]


def _scenarios(cfg: DictConfig) -> list[dict[str, Any]]:
    return [dict(s) for s in OmegaConf.to_container(_table(cfg).scenarios)]


def _label(s: dict[str, Any]) -> str:
    return f"FoV {s['fov_deg']:g}°, f_max {s['f_max']:g}, ρ {s['density']:g}"


def validate(cfg: DictConfig) -> None:
    table = _table(cfg)
    region = float(cfg.scenario.region_m)
    for h in table.resolutions_m:
        evaluation_grid(region, float(h), f"table_configs.{NAME}.resolutions_m")
    if float(table.reference_m) not in [float(h) for h in table.resolutions_m]:
        raise ConfigError(f"table_configs.{NAME}.reference_m={table.reference_m} must be one of resolutions_m")
    for m in table.methods:
        if m not in cfg.methods:
            raise ConfigError(f"table_configs.{NAME}.methods: unknown method {m!r}; known: {sorted(cfg.methods)}")
        method_from(cfg.methods[m], region)
    for s in _scenarios(cfg):
        scenario_from(OmegaConf.merge(cfg.scenario, s))


def compute_part(cfg: DictConfig, index: int) -> pd.DataFrame:
    """One scenario: every method's deployment, one operation, evaluated at every h."""
    table = _table(cfg)
    s = _scenarios(cfg)[index]
    scenario = scenario_from(OmegaConf.merge(cfg.scenario, s))
    rows = []
    for name in table.methods:
        method = method_from(cfg.methods[name], scenario.region_m)
        result = method_function(name)(scenario, method, derive_rng(int(cfg.seed), NAME, index, name, "method"))
        dep = result.deployment
        counts = simulate_counts(dep, derive_rng(int(cfg.seed), NAME, index, name, "operation"),
                                 phase_mode=getattr(method, "phase", "random"))
        for h in table.resolutions_m:
            grid = evaluation_grid(scenario.region_m, float(h), f"table_configs.{NAME}.resolutions_m")
            cov = evaluate_counts(dep.layout, counts, grid).mean_effective_coverage
            rows.append({"scenario": _label(s), "n_devices": scenario.devices, "method": name,
                         "resolution_m": float(h), "mean_effective_coverage": cov})
    return pd.DataFrame(rows)


def summarise(df: pd.DataFrame, reference_m: float) -> pd.DataFrame:
    """Per h: largest and mean absolute difference from the reference h over all deployments."""
    ref = df[df.resolution_m == reference_m].set_index(["scenario", "method"]).mean_effective_coverage
    d = df.join(ref.rename("reference"), on=["scenario", "method"])
    d["abs_diff"] = (d.mean_effective_coverage - d.reference).abs()
    out = d.groupby("resolution_m").abs_diff.agg(["max", "mean"]).reset_index()
    return out.sort_values("resolution_m", ascending=False)


def load_or_compute(cfg: DictConfig, progress: bool = True) -> pd.DataFrame:
    """The study's table (computed once, then read from ``data/``); writes ``figures/resolution_study.*``."""
    df = results(cfg, progress)
    write(cfg, df)
    return df


def results(cfg: DictConfig, progress: bool = True) -> pd.DataFrame:
    """The study's tidy table: one row per (scenario, method, resolution)."""
    validate(cfg)
    section = {"scenario": resolved_dict(cfg.scenario), "table": resolved_dict(_table(cfg)),
               "methods": {m: resolved_dict(cfg.methods[m]) for m in _table(cfg).methods}, "seed": int(cfg.seed)}
    store = store_for(resolve_path(cfg.paths.data_dir), NAME, section)
    ids = {f"s{i}": i for i in range(len(_scenarios(cfg)))}
    return compute_parts(store, list(ids), lambda pid: compute_part(cfg, ids[pid]), desc=NAME, progress=progress)


def write(cfg: DictConfig, df: pd.DataFrame) -> None:
    ref = float(_table(cfg).reference_m)
    summary = summarise(df, ref)
    profiles = {"tiny": 0.5, "quick": 0.1, "paper": 0.05}
    lines = [
        "# Evaluation resolution vs the paper's 1 cm",
        "",
        f"{len(df[['scenario', 'method']].drop_duplicates())} deployments ({', '.join(_table(cfg).methods)} at the "
        f"scenarios below), each operated once; the same activity counts evaluated at every grid spacing h. "
        f"Differences are in mean effective coverage (absolute), against h = {ref:g} m. Generated by `make figures` "
        "(`aiotlib.experiments.resolution_study`).",
        "",
        "| h (m) | largest difference | mean difference | used by |",
        "|---|---|---|---|",
    ]
    for r in summary.itertuples():
        used = ", ".join(f"`{p}`" for p, h in profiles.items() if np.isclose(h, r.resolution_m)) or "—"
        lines.append(f"| {r.resolution_m:g} | {r.max:.4f} | {r.mean:.4f} | {used} |")
    lines += ["", "Per deployment:", "", "| scenario | method | " + " | ".join(
        f"h = {h:g}" for h in sorted(df.resolution_m.unique(), reverse=True)) + " |",
        "|---|---|" + "---|" * df.resolution_m.nunique()]
    wide = df.pivot_table(index=["scenario", "method"], columns="resolution_m", values="mean_effective_coverage",
                          sort=False)
    for (scen, method), row in wide.iterrows():
        lines.append(f"| {scen} | {method} | " + " | ".join(f"{row[h]:.4f}" for h in sorted(wide.columns, reverse=True))
                     + " |")
    out = resolve_path(cfg.paths.figures_dir)
    atomic_write_text(out / f"{NAME}.md", "\n".join(lines) + "\n")
    atomic_write_text(out / f"{NAME}.csv", df.to_csv(index=False, float_format="%.10g"))
