"""Layouts (top row) and maps of the per-point monitoring probability per f_max. Draws the table of
:mod:`aiotlib.experiments.layouts_time_maps` (presentation code: see :mod:`aiotlib.plotting`).
"""

from __future__ import annotations

import pandas as pd
from omegaconf import DictConfig

from aiotlib.experiments.layouts_time_maps import FIGURE, map_array, map_block, summarise


def plot(df: pd.DataFrame, cfg: DictConfig):
    """Top row: the layouts optimised for ``layout_f_max``; then one row of maps per f_max."""
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle, Wedge

    from aiotlib.plotting import RC, TEXT_WIDTH_IN, _fmax_label, journal_style, method_style

    fig_cfg = cfg.figure_configs[FIGURE]
    methods = list(fig_cfg.methods)
    f_maxs = [float(v) for v in fig_cfg.f_max]
    layout_f = float(fig_cfg.layout_f_max)
    region = float(cfg.scenario.region_m)
    r_max = float(cfg.scenario.r_max_m)
    fov = float(fig_cfg.fov_deg)
    _, cell = map_block(cfg)
    summary = summarise(df).set_index(["f_max", "method"])
    n_rows, n_cols = 1 + len(f_maxs), len(methods)
    with journal_style(), plt.rc_context({"axes.grid": False}):
        panel_in = (TEXT_WIDTH_IN * 0.80) / n_cols  # square panels across 80 % of the width
        fig = plt.figure(figsize=(TEXT_WIDTH_IN, 0.75 + 1.22 * panel_in * n_rows))
        gs = fig.add_gridspec(n_rows, n_cols + 1, width_ratios=[1] * n_cols + [0.06],
                              left=0.085, right=0.905, top=0.93, bottom=0.09, wspace=0.12, hspace=0.28)
        image = None
        for c, name in enumerate(methods):
            style = method_style(name)
            for r in range(n_rows):
                ax = fig.add_subplot(gs[r, c])
                ax.set_xlim(0, region)
                ax.set_ylim(0, region)
                ax.set_aspect("equal")
                ax.set_xticks([0, region / 2, region])
                ax.set_yticks([0, region / 2, region])
                ax.tick_params(length=2, pad=1.5)
                if c:
                    ax.set_yticklabels([])
                if r < n_rows - 1:
                    ax.set_xticklabels([])
                else:
                    ax.set_xlabel("x (m)", labelpad=1)
                    ticks = ax.get_xticklabels()  # "20" and the next panel's "0" must not touch
                    ticks[0].set_horizontalalignment("left")
                    ticks[-1].set_horizontalalignment("right")
                if r == 0:
                    dev = df[(df.kind == "device") & (df.f_max == layout_f) & (df.method == name)]
                    for d in dev.itertuples():
                        share = float(d.duty_cycle) / layout_f
                        lo, hi = d.orientation_deg - fov / 2, d.orientation_deg + fov / 2
                        if share > 0:
                            ax.add_patch(Wedge((d.x_m, d.y_m), r_max, lo, hi, facecolor=style["color"],
                                               alpha=0.1 + 0.35 * share, edgecolor="none"))
                            ax.add_patch(Wedge((d.x_m, d.y_m), r_max, lo, hi, facecolor="none",
                                               edgecolor=style["color"], linewidth=0.3, alpha=0.8))
                        else:
                            ax.add_patch(Wedge((d.x_m, d.y_m), r_max, lo, hi, facecolor="none", edgecolor="0.45",
                                               linewidth=0.3, linestyle=(0, (2, 1.5))))
                    ax.plot(dev.x_m, dev.y_m, ".", color="black", markersize=1.6, markeredgewidth=0)
                    ax.add_patch(Rectangle((0, 0), region, region, fill=False, linewidth=0.6, edgecolor="black"))
                    ax.set_title(style["label"].replace(" (ours)", "\n(ours)").replace(" + static DC", ""),
                                 fontsize=RC["axes.titlesize"], pad=3)
                    if c == 0:
                        ax.set_ylabel(f"Layout, {_fmax_label(layout_f)}\ny (m)", labelpad=1)
                else:
                    f = f_maxs[r - 1]
                    grid_map = map_array(df[(df.kind == "map") & (df.f_max == f) & (df.method == name)])
                    image = ax.imshow(grid_map, origin="lower", extent=(0, region, 0, region), vmin=0.0, vmax=1.0,
                                      cmap="viridis", interpolation="nearest")
                    mean = float(summary.loc[(f, name), "mean_effective_coverage"])
                    ax.set_title(f"{mean:.3f}", fontsize=RC["axes.titlesize"], pad=2)
                    if c == 0:
                        ax.set_ylabel(f"{_fmax_label(f)}\ny (m)", labelpad=1)
        if image is not None:
            cax = fig.add_subplot(gs[1:, n_cols])
            bar = fig.colorbar(image, cax=cax)
            bar.set_label(r"P(point monitored in a window $t_{ev}$)")
            bar.ax.tick_params(length=2)
        fig.text(0.005, 0.004,
                 f"Top: fill opacity grows with $f_j / f_{{\\max}}$; dashed: $f_j = 0$. Map titles: mean effective coverage.\n"
                 f"Profile {cfg.profile.name}: "
                 f"{cfg.profile.mc_runs} runs, h = {cfg.profile.resolution_m} m (maps in {cell:g} m cells); "
                 f"N = {int(fig_cfg.n_devices)}, FoV = {fov:g}°.",
                 ha="left", va="bottom", fontsize=5.5, color="0.35")
    return fig


def findings(summary: pd.DataFrame) -> list[str]:
    """Per f_max, from :func:`aiotlib.experiments.layouts_time_maps.summarise`: the method with the
    highest mean effective coverage, the one with the fewest persistent blind points (monitored with
    probability below 0.05), LP+RL against LP and RL against the grid."""
    from aiotlib.plotting import method_style

    def label(m: str) -> str:
        return method_style(m)["label"]

    lines = []
    for f_max, s in summary.groupby("f_max"):
        s = s.set_index("method")
        cov = s.mean_effective_coverage
        best, fewest = cov.idxmax(), s["share_below_0.05"].idxmin()
        line = (f"f_max = {f_max:g}: highest mean coverage {label(best)} ({cov[best]:.3f}); "
                f"fewest blind points (< 0.05) {label(fewest)} ({s['share_below_0.05'][fewest]:.1%} of the area)")
        gaps = [f"{name} = {cov[method] - cov[start]:+.3f}"
                for method, start, name in (("lp_rl", "lp", "LP+RL - LP"), ("rl", "grid", "RL - grid"))
                if method in cov.index and start in cov.index]
        lines.append(f"{line}; {', '.join(gaps)}" if gaps else line)
    return lines
