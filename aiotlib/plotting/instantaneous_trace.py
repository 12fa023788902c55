"""The instantaneous-coverage trace Cov(t) of one run, one panel per method. Draws the table of
:mod:`aiotlib.experiments.instantaneous_trace` (presentation code: see :mod:`aiotlib.plotting`).
"""

from __future__ import annotations

import pandas as pd
from omegaconf import DictConfig

from aiotlib.experiments.instantaneous_trace import FIGURE


def plot(df: pd.DataFrame, cfg: DictConfig):
    """``Cov(t)`` of run ``plot_run``: one panel per method (shared axes), its mean over the stretch dashed."""
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    from aiotlib.plotting import COLUMN_WIDTH_IN, RC, journal_style, method_style

    fig_cfg = cfg.figure_configs[FIGURE]
    run = int(fig_cfg.plot_run)
    start = float(fig_cfg.start_s)
    methods = [m for m in fig_cfg.methods if not df[(df.method == m) & (df.run == run)].empty]
    shown = df[(df.run == run) & df.method.isin(methods)]
    top = float(shown.coverage.max()) if len(shown) else 0.0
    top = top if top > 0 else 1.0  # nothing sensed (or no trace): a unit axis rather than a singular one
    with journal_style():
        fig, axes = plt.subplots(len(methods), 1, sharex=True, sharey=True, squeeze=False,
                                 figsize=(COLUMN_WIDTH_IN, 0.5 + 0.78 * len(methods)))
        for ax, name in zip(axes[:, 0], methods):
            d = shown[shown.method == name].sort_values("tti")
            st = method_style(name)
            ax.plot((d.t_s - start) * 1e3, d.coverage, color=st["color"], linewidth=0.7, drawstyle="steps-post")
            mean = float(d.coverage.mean())
            ax.axhline(mean, color="black", linestyle="--", linewidth=0.6)
            ax.text(0.01, 0.95, st["label"], transform=ax.transAxes, ha="left", va="top", fontsize=RC["legend.fontsize"],
                    bbox={"facecolor": "white", "edgecolor": "none", "pad": 0.8, "alpha": 0.85})
            ax.text(0.99, 0.95, f"mean {mean:.4f}, peak {float(d.coverage.max()):.4f}", transform=ax.transAxes,
                    ha="right", va="top", fontsize=RC["legend.fontsize"] - 0.5,
                    bbox={"facecolor": "white", "edgecolor": "none", "pad": 0.8, "alpha": 0.85})
            # y ticks within the traces' range only: the band above them holds the labels, and a grid
            # line there would run between the label boxes
            ticks = MaxNLocator(nbins=4, steps=[1, 2, 2.5, 5]).tick_values(0.0, top)
            ax.set_yticks([t for t in ticks if 0.0 <= t <= top * 1.1])
            ax.set_ylim(0, top * 1.45)
            ax.tick_params(length=2)
        axes[-1, 0].set_xlim(0, float(fig_cfg.duration_s) * 1e3)
        axes[-1, 0].set_xlabel(f"Time since t = {start:g} s (ms); TTI = 1 ms")
        fig.supylabel(r"Instantaneous coverage Cov($t$)", fontsize=RC["axes.labelsize"], x=0.01)
        fig.text(0.995, 0.003, f"{cfg.profile.name} profile, run {run} of {cfg.profile.mc_runs}, h = "
                 f"{cfg.profile.resolution_m} m; N = {int(fig_cfg.n_devices)}, FoV {float(fig_cfg.fov_deg):g}°, "
                 f"$f_{{\\max}}$ = {float(fig_cfg.f_max):g}; dashed: mean",
                 ha="right", va="bottom", fontsize=5.5, color="0.35")
        fig.tight_layout(pad=0.3, rect=(0.02, 0.025, 1, 1), h_pad=0.3)
    return fig


def static_period_tti(cfg: DictConfig) -> int:
    """The static pattern's period ``t_on / f_max`` in TTIs, shared by the figure's methods (their
    ``t_on_tti`` must agree), at which the notebook reads each trace's autocorrelation."""
    from aiotlib.errors import ConfigError

    fig_cfg = cfg.figure_configs[FIGURE]
    t_on = {int(cfg.methods[m].t_on_tti) for m in fig_cfg.methods}
    if len(t_on) != 1:
        raise ConfigError(f"the methods of {FIGURE} use different burst lengths t_on_tti {sorted(t_on)}: no common period")
    return round(t_on.pop() / float(fig_cfg.f_max))


def findings(table: pd.DataFrame, period: int) -> list[str]:
    """The numbers the notebook's text cites, from the per-method table (``summarise`` merged with
    ``periodicity`` at ``period`` TTIs): the methods by mean and by peak Cov(t), the spread of the
    means, the autocorrelation at the static period and the peak-to-mean ratios."""
    from aiotlib.plotting import method_style

    t = table.set_index("method")

    def label(m: str) -> str:
        return method_style(m)["label"]

    ac = f"autocorr_lag{period}"
    return [
        "mean Cov(t), highest first: " + " > ".join(f"{label(m)} {t.mean_cov[m]:.4f}"
                                                    for m in t.mean_cov.sort_values(ascending=False).index),
        "peak Cov(t), highest first: " + " > ".join(f"{label(m)} {t.peak_cov[m]:.4f}"
                                                    for m in t.peak_cov.sort_values(ascending=False).index),
        f"spread of the means across methods: {t.mean_cov.max() / t.mean_cov.min() - 1:.1%} of the lowest",
        f"autocorrelation at {period} TTIs: " + ", ".join(f"{label(m)} {t[ac][m]:.2f}" for m in t.index),
        "peak-to-mean: " + ", ".join(f"{label(m)} {t.peak_to_mean[m]:.2f}" for m in t.index),
    ]
