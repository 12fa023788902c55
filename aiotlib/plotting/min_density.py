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
