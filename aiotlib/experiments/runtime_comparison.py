"""Paper Fig. "complexity" (Sec. V-D): runtime per scenario of each method, and RL convergence.

At the representative scenario (N = 100, FoV 60 deg, f_max = 0.1) every method is run
``repeats`` times (each repeat its own seed) and timed end to end, as the paper reports it: the
optimisation only, never the evaluation. For RL and LP+RL the per-episode returns, the eq. (16)
convergence episode and the wall time at which it is reached are kept too. One part per method;
rows of the tidy table::

    kind = "runtime":     method, repeat, runtime_s, <breakdown>_s ..., convergence_episode, convergence_time_s
    kind = "curve":       method, repeat (0 only), episode, episode_return, elapsed_s

Wall times are measurements, not functions of the config: recomputing gives other numbers (a
cached table gives the same figure). Before timing, every method is run once on a small scenario
so that the one-off costs of a process (torch start-up, compiled kernels) are not charged to it.
"""

from __future__ import annotations

import statistics
from typing import Any

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf

from aiotlib.config import method_from, profile_method, scenario_from
from aiotlib.errors import ConfigError
from aiotlib.experiments.common import experiment_api, figure_config, standard_section  # noqa: F401  (notebook API)
from aiotlib.rng import derive_rng

FIGURE = "runtime_comparison"
LEARNING = ("rl", "lp_rl")


def section(cfg: DictConfig) -> dict[str, Any]:
    """The part of the resolved config this figure's numbers depend on (the methods' settings as
    ``method_settings`` runs them)."""
    return standard_section(cfg, FIGURE, profile_methods=cfg.figure_configs[FIGURE].method_settings == "profile")


#: Footer wording of each ``method_settings`` value.
METHOD_SETTINGS_LABEL = {"defaults": "default settings (conf/method)", "profile": "the profile's settings"}


def _scenario(cfg: DictConfig):
    return scenario_from(OmegaConf.merge(cfg.scenario, cfg.figure_configs[FIGURE].scenario))


def _method(cfg: DictConfig, name: str, region_m: float):
    fig = cfg.figure_configs[FIGURE]
    if fig.method_settings == "profile":
        return profile_method(cfg.methods, cfg.profile, name, region_m)
    return method_from(cfg.methods[name], region_m)


def validate(cfg: DictConfig) -> None:
    fig = cfg.figure_configs[FIGURE]
    if fig.method_settings not in METHOD_SETTINGS_LABEL:
        raise ConfigError(f"figure_configs.{FIGURE}.method_settings={fig.method_settings!r}; allowed: defaults, profile")
    if int(fig.repeats) < 1:
        raise ConfigError(f"figure_configs.{FIGURE}.repeats={fig.repeats!r} must be >= 1")
    unknown = [m for m in fig.methods if m not in cfg.methods]
    if unknown:
        raise ConfigError(f"figure_configs.{FIGURE}.methods has unknown methods {unknown}; known: {sorted(cfg.methods)}")
    scenario = _scenario(cfg)
    for m in fig.methods:
        _method(cfg, m, scenario.region_m)


def part_params(cfg: DictConfig) -> dict[str, tuple[str]]:
    return {str(m): (str(m),) for m in cfg.figure_configs[FIGURE].methods}


def warm_up(name: str, method, scenario, full_size: bool = True) -> None:
    """Run a method once with 4 devices, then (``full_size``) once on the timed scenario, untimed:
    process start-up costs are not the method's, and neither is the first full-size run's growth of
    the heap. After the small run alone, glibc's allocator left every later run of our method
    about 1.4x slower than ``make bench``'s (README "Timings"); ``make bench`` also times after a
    full-size run."""
    import dataclasses

    from aiotlib.methods import method_function

    small = dataclasses.replace(scenario, n_devices=4, density=None)
    fields = {f.name for f in dataclasses.fields(method)}
    quick = dataclasses.replace(method, **{k: v for k, v in (("episodes", 4), ("batch_episodes", 2)) if k in fields})
    method_function(name)(small, quick, derive_rng(0, "warm-up", name))
    if full_size:
        method_function(name)(scenario, method, derive_rng(0, "warm-up", name, "full size"))


def compute_part(cfg: DictConfig, name: str) -> pd.DataFrame:
    from aiotlib.methods import method_function

    fig = cfg.figure_configs[FIGURE]
    scenario = _scenario(cfg)
    method = _method(cfg, name, scenario.region_m)
    warm_up(name, method, scenario)
    rows: list[dict[str, Any]] = []
    for repeat in range(int(fig.repeats)):
        result = method_function(name)(scenario, method, derive_rng(int(cfg.seed), FIGURE, name, repeat))
        row: dict[str, Any] = {"kind": "runtime", "method": name, "repeat": repeat, "runtime_s": result.runtime_s,
                               "n_devices": scenario.devices}
        row.update({k: float(v) for k, v in getattr(result, "runtime_breakdown_s", {}).items()})
        if name in LEARNING:
            row["convergence_episode"] = result.convergence_episode if result.convergence_episode is not None else -1
            row["convergence_time_s"] = result.convergence_time_s
            row["episodes"] = int(result.episode_returns.size)
        rows.append(row)
        if name in LEARNING and repeat == 0:
            rows.extend({"kind": "curve", "method": name, "repeat": 0, "episode": e,
                         "episode_return": float(result.episode_returns[e]),
                         "elapsed_s": float(result.episode_times_s[e])} for e in range(result.episode_returns.size))
    return pd.DataFrame(rows)


def summarise(df: pd.DataFrame, cfg: DictConfig) -> pd.DataFrame:
    """Per method: median and spread of the runtime, the paper's time, their ratio, convergence."""
    fig = cfg.figure_configs[FIGURE]
    paper = {str(k): float(v) for k, v in fig.paper_runtime_s.items()}
    runs = df[df.kind == "runtime"]
    rows = []
    for name in fig.methods:
        r = runs[runs.method == name]
        t = r.runtime_s.to_numpy(dtype=float)
        med = statistics.median(t)
        row = {"method": name, "median_s": med, "min_s": t.min(), "max_s": t.max(), "repeats": t.size,
               "paper_s": paper.get(name, float("nan"))}
        row["paper_over_ours"] = row["paper_s"] / med if med > 0 else float("nan")
        if name in LEARNING:
            ep = r.convergence_episode.to_numpy(dtype=float)
            row["convergence_episode"] = float(np.median(ep[ep >= 0])) if (ep >= 0).any() else float("nan")
            ct = r.convergence_time_s.to_numpy(dtype=float)  # NaN where a run did not converge
            row["convergence_time_s"] = float(np.median(ct[np.isfinite(ct)])) if np.isfinite(ct).any() else float("nan")
            row["episodes"] = int(r.episodes.iloc[0])
        rows.append(row)
    return pd.DataFrame(rows)


results_store, load_or_compute, save, plot = experiment_api(__name__)
