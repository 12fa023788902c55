"""Fig. "min_density": minimum device density per coverage target, 3 x 3 panels (t_ev x f_max). Draws the table of
:mod:`aiotlib.experiments.min_density` (presentation code: see :mod:`aiotlib.plotting`).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from omegaconf import DictConfig

from aiotlib.experiments.min_density import FIGURE, densities, derived
from aiotlib.experiments.monte_carlo import BOUND_METHODS


def _t_ev_label(t_ev: float) -> str:
    return rf"$t_{{ev}}$ = {t_ev:g} s" if t_ev >= 1 else rf"$t_{{ev}}$ = {t_ev * 1000:g} ms"


def plot(df: pd.DataFrame, cfg: DictConfig):
    """3 x 3 panels (rows t_ev, columns f_max): minimum density vs target, log y.

    Targets a curve never reaches within the sweep are drawn as open markers in a hatched band
    above the largest swept density ("not reached"), one row of the band per curve.
    """
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch
    from matplotlib.ticker import FixedLocator, NullLocator, StrMethodFormatter

    from aiotlib.plotting import RC, TEXT_WIDTH_IN, _fmax_label, journal_style, method_style

    fig_cfg = cfg.figure_configs[FIGURE]
    table = derived(df, cfg)
    t_evs = [float(v) for v in fig_cfg.t_ev_s]
    f_maxs = [float(v) for v in fig_cfg.f_max]
    present = set(table.method)
    curves = [*fig_cfg.methods, *(b for b in BOUND_METHODS if b in present)]
    lo, hi = float(table.sweep_min.min()), float(table.sweep_max.max())
    sweep = densities(cfg)
    # band of "not reached" markers above the sweep, one row per curve (log spacing)
    band_lo, step = hi * 1.5, 1.27
    band_rows = {m: band_lo * 1.2 * step**i for i, m in enumerate(curves)}
    band_hi = band_rows[curves[-1]] * 1.3
    with journal_style():
        fig, axes = plt.subplots(len(t_evs), len(f_maxs), figsize=(TEXT_WIDTH_IN, 0.78 * TEXT_WIDTH_IN),
                                 sharex=True, sharey=True, squeeze=False)
        for r, t_ev in enumerate(t_evs):
            for c, f in enumerate(f_maxs):
                ax = axes[r][c]
                panel = table[np.isclose(table.t_ev_s, t_ev) & np.isclose(table.f_max, f)]
                ax.axhspan(band_lo, band_hi, facecolor="0.93", edgecolor="0.7", hatch="////", linewidth=0,
                           zorder=0)
                ax.axhline(hi, color="0.55", linewidth=0.5, linestyle=":", zorder=1)
                ax.axhline(lo, color="0.55", linewidth=0.5, linestyle=":", zorder=1)
                for m in curves:
                    d = panel[panel.method == m].sort_values("target")
                    if d.empty:
                        continue
                    st = method_style(m)
                    marker = st["marker"] or "_"
                    ok = d[d.reached]
                    ax.plot(ok.target, ok.min_density, color=st["color"], marker=st["marker"],
                            linestyle=st.get("linestyle", "-"), fillstyle=st.get("fillstyle", "full"),
                            label=st["label"], zorder=3)
                    miss = d[~d.reached]
                    if not miss.empty:
                        ax.plot(miss.target, np.full(len(miss), band_rows[m]), linestyle="none", marker=marker,
                                color=st["color"], fillstyle="none", markersize=RC["lines.markersize"] + 0.6,
                                markeredgewidth=0.9 if m not in BOUND_METHODS else 1.4, zorder=3, clip_on=False)
                ax.set_yscale("log")
                ax.set_ylim(lo / 1.6, band_hi)
                ax.yaxis.set_major_locator(FixedLocator(sweep))  # ticks at the swept densities only
                ax.yaxis.set_major_formatter(StrMethodFormatter("{x:g}"))
                ax.yaxis.set_minor_locator(NullLocator())
                ax.set_xlim(0, 1)
                ax.set_xticks([0, 0.2, 0.4, 0.6, 0.8, 1.0])
                if r == 0:
                    ax.set_title(_fmax_label(f))
                if c == 0:
                    ax.set_ylabel(_t_ev_label(t_ev))
                if r == len(t_evs) - 1:
                    ax.set_xlabel("Coverage target")
        handles, labels = axes[0][0].get_legend_handles_labels()
        seen = dict(zip(labels, handles))
        for row in axes:
            for ax in row:
                for h, lab in zip(*ax.get_legend_handles_labels()):
                    seen.setdefault(lab, h)
        order = [method_style(m)["label"] for m in curves]
        handles = [seen[lab] for lab in order if lab in seen]
        labels = [lab for lab in order if lab in seen]
        handles.append(Patch(facecolor="0.93", edgecolor="0.7", hatch="////", linewidth=0))
        labels.append(rf"not reached for $\rho \leq {hi:g}$ m$^{{-2}}$")
        ncol = len(labels) if len(labels) <= 5 else math.ceil(len(labels) / 2)  # two rows when it would not fit
        fig.legend(handles, labels, loc="upper center", ncol=ncol, frameon=False, bbox_to_anchor=(0.5, 1.0),
                   handlelength=2.2, columnspacing=1.2)
        fig.supylabel(r"Minimum device density $\rho$ (m$^{-2}$)", fontsize=RC["axes.labelsize"])
        note = (f"FoV {float(fig_cfg.fov_deg):g}°; profile {cfg.profile.name}: {cfg.profile.mc_runs} runs, "
                f"h = {cfg.profile.resolution_m} m; y ticks: the swept densities (dotted: first and last), "
                f"{fig_cfg.interpolation} interpolation")
        fig.text(0.995, 0.002, note, ha="right", va="bottom", fontsize=5.5, color="0.4")
        fig.tight_layout(rect=(0, 0.012, 1, 0.95 if ncol == len(labels) else 0.925))
    return fig


# ----------------------------------------------------------------------------------------------
# The notebook's tables and the numbers behind its "Reading the figure" text
# ----------------------------------------------------------------------------------------------


def density_table(table: pd.DataFrame) -> pd.DataFrame:
    """The minimum density per (t_ev, f_max, target) and method, as text: ``n.r.`` where the target
    is not reached within the sweep, ``≤ρ`` where it is reached already at the smallest density.
    ``table`` is :func:`aiotlib.experiments.min_density.derived`'s."""
    shown = table.assign(value=np.where(~table.reached, "n.r.",
                                        np.where(table.at_sweep_min, "≤" + table.min_density.map("{:g}".format),
                                                 table.min_density.map("{:.3g}".format))))
    return (shown.pivot_table(index=["t_ev_s", "f_max", "target"], columns="method", values="value", aggfunc="first",
                              sort=True).sort_index(level=[0, 1, 2], ascending=[False, True, True]))


def per_panel(table: pd.DataFrame) -> pd.DataFrame:
    """Per panel (t_ev, f_max) and method: how many targets the curve reaches, and the highest one."""
    rows = [{"t_ev_s": t_ev, "f_max": f_max, "method": method, "reached": int(g.reached.sum()),
             "highest": g.target[g.reached].max() if g.reached.any() else np.nan}
            for (t_ev, f_max, method), g in table.groupby(["t_ev_s", "f_max", "method"])]
    return (pd.DataFrame(rows).pivot_table(index=["t_ev_s", "f_max"], columns="method", values=["reached", "highest"])
            .sort_index(ascending=[False, True]))


def findings(table: pd.DataFrame, means: pd.DataFrame, cfg: DictConfig) -> list[str]:
    """The numbered lines the notebook's text cites: targets reached per method (1), lowest densities
    (2), the learning methods' density ratios to their starts (3), targets reachable per event window
    (4), coverage at the hardest and at the smallest-density corners (5, 6). ``table`` is ``derived``'s,
    ``means`` :func:`aiotlib.experiments.min_density.summarise`'s."""
    fig_cfg = cfg.figure_configs[FIGURE]
    methods = list(fig_cfg.methods)
    sims = table[table.method.isin(methods)]
    reached = sims.groupby("method").reached.sum()
    lines = [f"1. targets reached (of {len(fig_cfg.targets) * len(fig_cfg.t_ev_s) * len(fig_cfg.f_max)} per method): "
             + ", ".join(f"{m} {int(reached[m])}" for m in methods)]
    # best or tied-best (within 2 %) where the density matters: some method reaches the target, not at the first density
    cases = sims[sims.reached & ~sims.at_sweep_min]
    lowest = cases.groupby(["t_ev_s", "f_max", "target"]).min_density.transform("min")
    best = cases[cases.min_density <= 1.02 * lowest].method.value_counts().reindex(methods, fill_value=0)
    n_cases = cases.groupby(["t_ev_s", "f_max", "target"]).ngroups
    lines.append(f"2. lowest density or within 2 % of it, over {n_cases} (panel, target) cases: "
                 + ", ".join(f"{m} {int(best[m])}" for m in methods))
    gap = cases.set_index(["t_ev_s", "f_max", "target", "method"]).min_density.unstack()
    if {"lp", "lp_rl", "grid", "rl"} <= set(gap.columns):
        both = gap[["lp", "lp_rl"]].dropna()
        lines.append(f"3. LP+RL / LP density ratio: median {(both.lp_rl / both.lp).median():.3f}; "
                     f"RL / grid: median {(gap.rl / gap.grid).dropna().median():.3f}")
    for t_ev in sorted(fig_cfg.t_ev_s, reverse=True):
        n = {f: int(sims[(sims.t_ev_s == t_ev) & (sims.f_max == f)].groupby("method").reached.sum().max())
             for f in sorted(fig_cfg.f_max)}
        lines.append(f"4. t_ev = {t_ev:g} s: most targets reached by a method, per f_max: {n}")
    t_min, f_min, rho_max, rho_min = min(fig_cfg.t_ev_s), min(fig_cfg.f_max), means.density.max(), means.density.min()
    worst = means[(means.t_ev_s == t_min) & (means.f_max == f_min) & (means.density == rho_max)].set_index("method")["mean"]
    lines.append(f"5. t_ev = {t_min:g} s, f_max = {f_min:g}, rho = {rho_max:g}: coverage "
                 + ", ".join(f"{m} {worst[m]:.3f}" for m in [*methods, *(b for b in BOUND_METHODS if b in worst.index)]))
    low = means[(means.t_ev_s == t_min) & (means.density == rho_min)]
    for f_max, g in low.groupby("f_max"):
        g = g.set_index("method")["mean"]
        lines.append(f"6. t_ev = {t_min:g} s, rho = {rho_min:g}, f_max = {f_max:g}: coverage "
                     + ", ".join(f"{m} {g[m]:.5f}" for m in methods if m in g.index))
    return lines
