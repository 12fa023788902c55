"""Journal-style figures (IEEE two-column sizes) with provenance in the files and a sidecar.

``save_figure`` writes ``<stem>.pdf``, ``<stem>.png`` and ``<stem>.json``; the PDF and PNG carry
no creation date, so the same data give byte-identical files, and their metadata hold the git
commit, config hash, profile and package versions.

``aiotlib/plotting/<figure>.py`` holds each figure's ``plot(df, cfg)`` (reached as
``aiotlib.experiments.<figure>.plot``) and the lines and tables its notebook prints beside it
(``findings``, and for min_density ``density_table`` and ``per_panel``), so that the notebooks stay
a parameters cell, a load-or-compute call, a plot and text. The whole package is presentation
code: it only draws and words tables that the experiments computed, and :func:`aiotlib.config.code_version` leaves it out, so
restyling a figure never makes a committed result stale.
"""

from __future__ import annotations

import io
import json
import platform
import subprocess
import zlib
from contextlib import contextmanager
from importlib import metadata
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from aiotlib.model.deployment import atomic_write_bytes, atomic_write_text  # noqa: E402

#: IEEE column and text widths, inches.
COLUMN_WIDTH_IN = 3.5
TEXT_WIDTH_IN = 7.16

#: One colour, marker and label per method, stable across figures (colour-blind safe palette).
METHOD_STYLE: dict[str, dict[str, Any]] = {
    "grid": {"label": "Grid + static DC", "short": "Grid", "color": "#0072B2", "marker": "o"},
    "lp": {"label": "LP", "short": "LP", "color": "#E69F00", "marker": "s"},
    "rl": {"label": "RL", "short": "RL", "color": "#009E73", "marker": "^", "linestyle": "-.", "fillstyle": "none"},
    "lp_rl": {"label": "LP+RL", "short": "LP+RL", "color": "#D55E00", "marker": "D", "linestyle": ":",
              "fillstyle": "none"},
    "decay_greedy": {"label": "Decay-aware greedy (ours)", "short": "Ours", "color": "#CC79A7", "marker": "*"},
    "upper_bound": {"label": "Upper bound (paper)", "color": "black", "marker": None, "linestyle": "--"},
    "decay_bound": {"label": "Upper bound (decay-aware, ours)", "color": "0.5", "marker": None, "linestyle": "-."},
}

#: Colours for methods that ``METHOD_STYLE`` does not name (a method a user added): the rest of the
#: Okabe-Ito palette and two greys, none of them a listed method's, so an unstyled curve never looks
#: like the grid's; dashed, with a cross.
EXTRA_COLOURS = ("#56B4E9", "#F0E442", "#882255", "#44AA99", "0.35", "0.65")


def method_style(name: str) -> dict[str, Any]:
    """The plotting style of method ``name``: its ``METHOD_STYLE`` entry, or for a method without
    one a colour of ``EXTRA_COLOURS`` chosen from the name (the same in every figure and run), a
    dashed line, a cross marker and the name as label."""
    if name in METHOD_STYLE:
        return METHOD_STYLE[name]
    colour = EXTRA_COLOURS[zlib.crc32(name.encode()) % len(EXTRA_COLOURS)]
    return {"label": name, "short": name, "color": colour, "marker": "x", "linestyle": "--"}


RC = {
    "font.family": "serif",
    "font.serif": ["DejaVu Serif"],
    "mathtext.fontset": "dejavuserif",
    "font.size": 8,
    "axes.labelsize": 8,
    "axes.titlesize": 8,
    "legend.fontsize": 7,
    "xtick.labelsize": 7,
    "ytick.labelsize": 7,
    "axes.linewidth": 0.6,
    "lines.linewidth": 1.1,
    "lines.markersize": 3.2,
    "grid.linewidth": 0.4,
    "grid.alpha": 0.5,
    "axes.grid": True,
    "savefig.dpi": 300,
    "pdf.fonttype": 42,
    "svg.hashsalt": "aiot-coverage",
}


@contextmanager
def journal_style():
    """Matplotlib rc settings of the project's figures."""
    with plt.rc_context(RC):
        yield


def _fmax_label(f: float) -> str:
    exp = f"{f:.0e}".split("e")
    return rf"$f_{{\max}}=10^{{{int(exp[1])}}}$" if exp[0] == "1" else rf"$f_{{\max}}={f:g}$"


def plot_density_panels(
    summary: pd.DataFrame,
    fovs: list[float],
    f_maxs: list[float],
    methods: list[str],
    ylabel: str,
    caption_note: str = "",
):
    """Rows f_max, columns FoV; one line per method with a +-1 std band, and the bounds dashed."""
    from aiotlib.experiments.monte_carlo import BOUND_METHODS

    with journal_style():
        fig, axes = plt.subplots(
            len(f_maxs), len(fovs), figsize=(TEXT_WIDTH_IN, 0.72 * TEXT_WIDTH_IN), sharex=True, squeeze=False
        )
        for r, f in enumerate(f_maxs):
            for c, fov in enumerate(fovs):
                ax = axes[r][c]
                panel = summary[(summary.fov_deg == fov) & (summary.f_max == f)]
                for m in [*methods, *BOUND_METHODS]:
                    d = panel[panel.method == m].sort_values("density")
                    if d.empty:
                        continue
                    st = method_style(m)
                    # learning methods: open markers and their own dashes, so a curve on top of its
                    # starting method (grid or LP) stays visible
                    ax.plot(d.density, d["mean"], label=st["label"], color=st["color"], marker=st["marker"],
                            linestyle=st.get("linestyle", "-"), fillstyle=st.get("fillstyle", "full"))
                    if m not in BOUND_METHODS:
                        ax.fill_between(d.density, d["mean"] - d["std"], d["mean"] + d["std"], color=st["color"],
                                        alpha=0.2, linewidth=0)
                ax.set_ylim(-0.02, 1.02)
                ax.set_xlim(0, max(1e-9, float(summary.density.max())) * 1.02)
                if r == 0:
                    ax.set_title(f"FoV = {fov:g}°")
                if c == 0:
                    ax.set_ylabel(_fmax_label(f))
                if r == len(f_maxs) - 1:
                    ax.set_xlabel(r"Device density $\rho$ (m$^{-2}$)")
        handles, labels = axes[0][0].get_legend_handles_labels()
        n_cols = len(labels) if len(labels) <= 5 else (len(labels) + 1) // 2
        fig.legend(handles, labels, loc="upper center", ncol=n_cols, frameon=False, bbox_to_anchor=(0.5, 1.0))
        fig.supylabel(ylabel, fontsize=RC["axes.labelsize"])
        if caption_note:
            fig.text(0.995, 0.002, caption_note, ha="right", va="bottom", fontsize=5.5, color="0.4")
        fig.tight_layout(rect=(0, 0.01, 1, 0.95 if n_cols == len(labels) else 0.92))
    return fig


def return_symbol(reward_step: str = "window") -> str:
    """The episode return of an RL method's ``reward_step`` (eq. 11): a sum over event windows w or TTIs t."""
    step = {"window": "w", "tti": "t"}[str(reward_step)]
    return rf"$\sum_{step} \gamma^{step} r_{step}$"


def plot_reward_curve(episode_returns, smoothing_window: int = 16, convergence_episode: int | None = None,
                      label: str = "", ax=None, reward_step: str = "window"):
    """Episode returns (light), their moving average (eq. 16's smoothed reward) and the convergence episode.

    ``reward_step`` is the method's (``window``: the return sums over event windows w, ``tti``: over
    TTIs t, eq. 11 as the paper writes it); it names the sum on the y axis."""
    import numpy as np

    from aiotlib.methods.rl import smooth

    with journal_style():
        if ax is None:
            _, ax = plt.subplots(figsize=(COLUMN_WIDTH_IN, 0.62 * COLUMN_WIDTH_IN))
        r = np.asarray(episode_returns, dtype=float)
        line = ax.plot(np.arange(r.size), r, alpha=0.25, linewidth=0.6)[0]
        ax.plot(np.arange(r.size), smooth(r, smoothing_window), color=line.get_color(), label=label or None)
        if convergence_episode is not None:
            ax.axvline(convergence_episode, color=line.get_color(), linestyle=":", linewidth=0.8)
        ax.set_xlabel("Episode")
        ax.set_ylabel(f"Return {return_symbol(reward_step)}")
        if label:
            ax.legend(frameon=False)
    return ax.figure


def git_commit() -> str:
    """The repository's HEAD commit (with ``-dirty`` when the tree has changes), or ``unknown``."""
    try:
        root = Path(__file__).resolve().parents[1]
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "aiotlib", "conf", "notebooks"], cwd=root,
                               capture_output=True, text=True, check=True).stdout.strip()
        return sha + ("-dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def provenance(config_hash: str, profile: str, extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """What produced a figure: commit, config hash, profile, code version, package versions."""
    from aiotlib.config import code_version

    pkgs = {}
    for name in ("aiotlib", "numpy", "scipy", "pandas", "matplotlib", "torch", "hydra-core", "papermill"):
        try:
            pkgs[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pkgs[name] = "absent"
    return {
        "git_commit": git_commit(),
        "config_hash": config_hash,
        "code_version": code_version(),
        "profile": profile,
        "python": platform.python_version(),
        "packages": pkgs,
        **(extra or {}),
    }


def declutter_tick_labels(fig, pad_px: float = 1.0) -> int:
    """Blank the major tick labels that would overlap a neighbour (e.g. a log axis with ticks at
    many swept densities), keeping the first and the last; the ticks themselves stay. Axes that
    share a ticker are decided once. Returns the number of labels blanked (0: figure unchanged)."""
    from matplotlib.ticker import FuncFormatter

    fig.canvas.draw()
    blanked, seen = 0, set()
    for ax in fig.axes:
        for axis, along in ((ax.xaxis, 0), (ax.yaxis, 1)):
            if id(axis.major) in seen:
                continue
            shown = {loc: t for loc, t in zip(axis.get_majorticklocs(), axis.get_ticklabels())
                     if t.get_visible() and t.get_text()}
            if len(shown) < 3:  # e.g. a shared axis whose labels another axes draws: decide there
                continue
            seen.add(id(axis.major))
            boxes = {loc: t.get_window_extent() for loc, t in shown.items()}
            spans = {loc: (b.y0, b.y1) if along else (b.x0, b.x1) for loc, b in boxes.items()}
            order = sorted(spans, key=lambda loc: spans[loc][0])
            keep = [order[0]]
            for loc in order[1:]:
                if spans[loc][0] >= spans[keep[-1]][1] + pad_px:
                    keep.append(loc)
            if order[-1] not in keep:  # the last one is shown; drop kept ones it would overlap
                while len(keep) > 1 and spans[order[-1]][0] < spans[keep[-1]][1] + pad_px:
                    keep.pop()
                keep.append(order[-1])
            if len(keep) == len(order):
                continue
            blanked += len(order) - len(keep)
            text = {loc: shown[loc].get_text() for loc in keep}
            axis.set_major_formatter(FuncFormatter(lambda x, pos, text=text: text.get(x, "")))
    return blanked


def save_figure(fig, stem: str | Path, prov: dict[str, Any]) -> list[Path]:
    """Write ``stem``.pdf/.png (deterministic, provenance in metadata) and ``stem``.json; overlapping
    tick labels are thinned first (:func:`declutter_tick_labels`)."""
    declutter_tick_labels(fig)
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    summary = json.dumps(prov, sort_keys=True)
    pdf, png, side = stem.with_suffix(".pdf"), stem.with_suffix(".png"), stem.with_suffix(".json")
    atomic_savefig(fig, pdf, metadata={"Creator": "aiot-coverage", "Producer": None, "CreationDate": None,
                                       "Subject": summary, "Keywords": f"config_hash={prov.get('config_hash')}"})
    atomic_savefig(fig, png, dpi=RC["savefig.dpi"], metadata={"Software": "aiot-coverage", "Description": summary})
    atomic_write_text(side, json.dumps(prov, indent=1, sort_keys=True) + "\n")
    return [pdf, png, side]


def atomic_savefig(fig, path: Path, **kwargs: Any) -> None:
    """``fig.savefig(path)`` rendered in memory, then written by ``atomic_write_bytes`` (a temporary
    file in the same folder, renamed over ``path``): an interrupted save leaves the previous figure
    (or none), never a truncated one."""
    path = Path(path)
    buffer = io.BytesIO()
    fig.savefig(buffer, format=path.suffix.lstrip("."), **kwargs)
    atomic_write_bytes(path, buffer.getvalue())
