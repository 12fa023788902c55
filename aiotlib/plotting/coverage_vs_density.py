"""Fig. "results1": mean effective coverage vs device density, 3 x 3 panels (FoV x f_max). Draws the table of
:mod:`aiotlib.experiments.coverage_vs_density` (presentation code: see :mod:`aiotlib.plotting`).
"""

from __future__ import annotations

from omegaconf import DictConfig
import pandas as pd

from aiotlib.experiments.coverage_vs_density import FIGURE, summarise


def plot(df: pd.DataFrame, cfg: DictConfig):
    """The 3 x 3 figure (columns FoV, rows f_max) as a matplotlib Figure."""
    from aiotlib.plotting import plot_density_panels

    fig_cfg = cfg.figure_configs[FIGURE]
    return plot_density_panels(
        summarise(df),
        fovs=[float(v) for v in fig_cfg.fov_deg],
        f_maxs=[float(v) for v in fig_cfg.f_max],
        methods=list(fig_cfg.methods),
        ylabel="Mean effective coverage",
        caption_note=f"profile {cfg.profile.name}: {cfg.profile.mc_runs} runs, h = {cfg.profile.resolution_m} m",
    )
