"""Runtime per method beside the paper's, and the learning curves of RL and LP+RL. Draws the table of
:mod:`aiotlib.experiments.runtime_comparison` (presentation code: see :mod:`aiotlib.plotting`).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from omegaconf import DictConfig

from aiotlib.experiments.runtime_comparison import FIGURE, LEARNING, METHOD_SETTINGS_LABEL, _method, _scenario, summarise


def plot(df: pd.DataFrame, cfg: DictConfig):
    """(a) runtime per method, ours and the paper's (log scale); (b) RL and LP+RL learning curves."""
    import matplotlib.pyplot as plt

    from aiotlib.methods.rl import smooth
    from aiotlib.plotting import COLUMN_WIDTH_IN, RC, journal_style, method_style, return_symbol

    summary = summarise(df, cfg)
    # RL's settings as the figure computed them (method_settings: defaults or the profile's)
    rl = _method(cfg, "rl", _scenario(cfg).region_m) if "rl" in cfg.methods else None
    smoothing = rl.smoothing_window if rl is not None else 16
    with journal_style():
        fig, (ax, bx) = plt.subplots(1, 2, figsize=(2 * COLUMN_WIDTH_IN, 0.62 * COLUMN_WIDTH_IN),
                                     gridspec_kw={"width_ratios": [1.0, 1.25]})
        x = np.arange(len(summary))
        ours = summary.median_s.to_numpy()
        err = np.vstack([ours - summary.min_s.to_numpy(), summary.max_s.to_numpy() - ours])
        colours = [method_style(m).get("color", "0.5") for m in summary.method]
        ax.bar(x - 0.2, ours, 0.38, yerr=err, color=colours, edgecolor="black", linewidth=0.4, capsize=1.5,
               error_kw={"linewidth": 0.6}, label="ours (this machine)")
        ax.bar(x + 0.2, summary.paper_s, 0.38, color="white", edgecolor=colours, hatch="////", linewidth=0.8,
               label="paper (MATLAB, laptop)")
        for xi, (o, p) in enumerate(zip(ours, summary.paper_s)):
            if np.isfinite(p) and o > 0:
                ax.text(xi, max(o, p) * 1.6, f"{p / o:.0f}×" if p / o >= 10 else f"{p / o:.1f}×",
                        ha="center", va="bottom", fontsize=RC["legend.fontsize"] - 1)
        ax.set_yscale("log")
        ax.set_xticks(x, [method_style(m).get("short", m) for m in summary.method])
        ax.set_ylabel("Runtime per scenario (s)")
        lo = np.nanmin(np.concatenate([ours[ours > 0], summary.paper_s.to_numpy()]))
        hi = np.nanmax(np.concatenate([ours, summary.paper_s.to_numpy()]))
        ax.set_ylim(lo / 3, hi * 3000)  # room above the bars for the ratios and the legend
        ax.legend(frameon=False, loc="upper left", ncol=2, fontsize=RC["legend.fontsize"] - 1)
        ax.set_title("(a) runtime (ratio: paper / ours)")
        curves = df[df.kind == "curve"]
        for name in [m for m in LEARNING if m in set(curves.method)]:
            c = curves[curves.method == name].sort_values("episode")
            st = method_style(name)
            r = c.episode_return.to_numpy(dtype=float)
            bx.plot(c.elapsed_s, r, color=st["color"], alpha=0.2, linewidth=0.5)
            conv = df[(df.kind == "runtime") & (df.method == name) & (df.repeat == 0)].iloc[0]
            label = st["label"]
            if conv.convergence_episode >= 0:  # the episode in the legend, where it hides no curve
                # from above the legend's band (below), so that no line runs through its text
                bx.axvline(conv.convergence_time_s, ymin=0.3, color=st["color"], linestyle=":", linewidth=0.8)
                label += f" (dotted: eq. (16), ep. {int(conv.convergence_episode)})"
            bx.plot(c.elapsed_s, smooth(r, smoothing), color=st["color"], label=label)
        bx.set_xlabel("Wall time since start (s), including the starting method")
        bx.set_ylabel(f"Episode return {return_symbol(rl.reward_step if rl is not None else 'window')}")
        y0, y1 = bx.get_ylim()
        bx.set_ylim(y0 - 0.45 * (y1 - y0), y1)  # an empty band at the bottom for the legend: it hides no curve
        bx.legend(frameon=False, loc="lower right")
        bx.set_title("(b) learning curves, repeat 0")
        fig.text(0.995, 0.002, f"N = {int(df.n_devices.dropna().iloc[0])}, profile {cfg.profile.name}, "
                 f"methods: {METHOD_SETTINGS_LABEL[cfg.figure_configs[FIGURE].method_settings]}",
                 ha="right", va="bottom", fontsize=5.5, color="0.4")
        fig.tight_layout(rect=(0, 0.03, 1, 1))
    return fig


def saving_text(saving: float) -> str:
    """A relative time saving as the paper words it: ``0.89`` -> "89 % less", ``-1.06`` -> "106 % more"."""
    return f"{100 * abs(saving):.0f} % {'less' if saving >= 0 else 'more'}"


def findings(summary: pd.DataFrame) -> list[str]:
    """The paper's two runtime claims, measured (from ``summarise``): LP+RL's total time against RL's,
    ours and the paper's, and the eq. (16) convergence episodes; empty without both learning methods."""
    by = summary.set_index("method")
    if not {"rl", "lp_rl"} <= set(by.index):
        return []
    ours = 1 - by.loc["lp_rl", "median_s"] / by.loc["rl", "median_s"]
    paper = 1 - by.loc["lp_rl", "paper_s"] / by.loc["rl", "paper_s"]
    return [f"LP+RL total time vs RL: {saving_text(ours)} here (paper: {saving_text(paper)})",
            f"eq. (16) convergence episode: RL {by.loc['rl', 'convergence_episode']:.0f}, "
            f"LP+RL {by.loc['lp_rl', 'convergence_episode']:.0f} of {by.loc['rl', 'episodes']:.0f} episodes"]
