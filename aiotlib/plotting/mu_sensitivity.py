"""Sensitivity of RL and LP+RL to the reward weight mu (eq. 11), with the starting methods. Draws the table of
:mod:`aiotlib.experiments.mu_sensitivity` (presentation code: see :mod:`aiotlib.plotting`).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from omegaconf import DictConfig

from aiotlib.experiments.mu_sensitivity import STARTS, _fig, profile, references, scenario, summarise


def plot(df: pd.DataFrame, cfg: DictConfig):
    """Error bars (mean +- 1 std across runs) per learning method vs mu, log x; references dotted."""
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FixedLocator, NullLocator, StrMethodFormatter

    from aiotlib.plotting import COLUMN_WIDTH_IN, RC, journal_style, method_style

    fig_cfg = _fig(cfg)
    summary = summarise(df)
    mus = sorted(float(m) for m in fig_cfg.mu)
    names = list(fig_cfg.methods)
    sc = scenario(cfg)
    prof = profile(cfg, sc.region_m)
    with journal_style():
        fig, ax = plt.subplots(figsize=(COLUMN_WIDTH_IN, 0.84 * COLUMN_WIDTH_IN))
        # dodge the two methods a little in log x so their error bars do not overlap
        dodge = {n: 1.0 + 0.035 * (i - (len(names) - 1) / 2) for i, n in enumerate(names)}
        curves, refs = {}, {}
        for name in names:
            d = summary[summary.method == name].sort_values("mu")
            st = method_style(name)
            curves[name] = ax.errorbar(d.mu * dodge[name], d["mean"], yerr=d["std"], color=st["color"], marker=st["marker"],
                        linestyle=st.get("linestyle", "-"), fillstyle=st.get("fillstyle", "full"),
                        capsize=2.0, elinewidth=0.7, capthick=0.7, label=st["label"], zorder=3)
        learner_of = {STARTS[n]: n for n in names if n in STARTS}
        for _, ref in references(df).iterrows():
            st = method_style(ref.method)
            of = learner_of.get(ref.method)
            short = st["label"].split(" + ")[0]  # "Grid + static DC" -> "Grid": the legend fits the column
            label = short + (f" (start of {method_style(of)['label']})" if of else "")
            refs[ref.method] = ax.axhline(ref["mean"], color=st["color"], linestyle=(0, (1, 1.5)), linewidth=0.8,
                                          zorder=2, label=label)
        ax.set_xscale("log")
        ax.xaxis.set_major_locator(FixedLocator(mus))
        ax.xaxis.set_major_formatter(StrMethodFormatter("{x:g}"))
        ax.xaxis.set_minor_locator(NullLocator())
        ax.set_xlim(mus[0] / 1.4, mus[-1] * 1.4)
        ax.set_xlabel(r"Reward weight $\mu$ (eq. 11)")
        ax.set_ylabel("Mean effective coverage")
        lo = float(np.nanmin([*(summary["mean"] - summary["std"]), *references(df)["mean"]]))
        hi = float(np.nanmax([*(summary["mean"] + summary["std"]), *references(df)["mean"]]))
        pad = max(0.02, 0.15 * (hi - lo))
        ax.set_ylim(max(0.0, lo - pad), min(1.0 + 0.25 * pad, hi + pad))  # a line at 0.999 stays inside the frame
        # one legend column per learning method, its starting method below it, the other references
        # at the bottom of the first columns: matplotlib fills columns in order, the first ones longest
        columns = [[h for h in (curves[n], refs.get(STARTS.get(n))) if h is not None] for n in names]
        listed = [h for col in columns for h in col]
        for i, h in enumerate(h for h in refs.values() if h not in listed):
            columns[i % len(columns)].append(h)
        handles = [h for col in columns for h in col]
        footer = 0.035  # figure fraction of the provenance line
        legend = fig.legend(handles, [h.get_label() for h in handles], loc="lower center",
                            ncol=max(1, len(names)), frameon=False, fontsize=RC["legend.fontsize"] - 0.5,
                            bbox_to_anchor=(0.5, footer), handlelength=2.4, columnspacing=1.0)
        runs = f"{prof.mc_runs} runs ({prof.training_runs} trained polic{'y' if prof.training_runs == 1 else 'ies'})"
        ax.set_title(rf"$N={sc.devices}$, FoV = {sc.fov_deg:g}°, $f_{{\max}}={sc.f_max:g}$", pad=3)
        fig.text(0.99, 0.005, f"profile {cfg.profile.name}: {runs}, h = {prof.resolution_m} m; bars: ±1 std",
                 ha="right", va="bottom", fontsize=5, color="0.4")
        fig.canvas.draw()  # the legend's height, to lay the axes out just above it
        legend_h = legend.get_window_extent().height / fig.bbox.height
        fig.tight_layout(rect=(0, footer + legend_h, 1, 1))
    return fig


def findings(results: pd.DataFrame, summary: pd.DataFrame) -> list[str]:
    """The numbers the notebook's text cites: per learning method its coverage range over mu, the
    trend per doubling of mu (least squares on log2 mu), its spread across trained policies and its
    training coverage; LP+RL minus RL per mu; each method against the method it starts from.
    ``summary`` is :func:`aiotlib.experiments.mu_sensitivity.summarise` of ``results``."""
    refs = references(results).set_index("method")["mean"]
    lines = []
    for m, g in summary.groupby("method"):
        g = g.sort_values("mu")
        slope = np.polyfit(np.log2(g.mu), g["mean"], 1)[0] if len(g) > 1 else float("nan")
        lines.append(f"{m}: mean coverage {g['mean'].min():.3f}-{g['mean'].max():.3f} over mu (trend {slope:+.4f} per "
                     f"doubling), std {g['std'].min():.4f}-{g['std'].max():.4f} (largest at mu = {g.mu[g['std'].idxmax()]:g}); "
                     f"training coverage {g.training_mean.min():.3f}-{g.training_mean.max():.3f}")
    by_mu = summary.pivot_table(index="mu", columns="method", values="mean")
    if {"rl", "lp_rl"} <= set(by_mu.columns):
        gap = by_mu["lp_rl"] - by_mu["rl"]
        lines.append(f"LP+RL - RL: {gap.min():+.3f} to {gap.max():+.3f}; LP+RL above RL at {int((gap > 0).sum())}/{len(gap)} "
                     f"mu values")
    for m, start in STARTS.items():
        if m in by_mu.columns and start in refs.index:
            d = by_mu[m] - refs[start]
            lines.append(f"{m} vs its start {start} ({refs[start]:.3f}): {d.min():+.3f} to {d.max():+.3f}")
    return lines
