"""Paper Tables I-III as Markdown and LaTeX under ``figures/``.

Tables I and II are the paper's text, kept as data in ``conf/table/paper_tables.yaml``; Table III
(simulation parameters) is written from the *resolved* scenario and figure configs, so it always
shows what the runs used.
"""

from __future__ import annotations

from omegaconf import DictConfig

from aiotlib.config import resolve_path, scenario_from
from aiotlib.model.deployment import atomic_write_text

NAME = "paper_tables"


def validate(cfg: DictConfig) -> None:
    scenario_from(cfg.scenario)


def _latex_escape(text: str) -> str:
    for a, b in (("\\", r"\textbackslash{}"), ("&", r"\&"), ("%", r"\%"), ("_", r"\_"), ("#", r"\#"),
                 ("λ^H", r"$\lambda^H$"), ("°", r"$^\circ$"), ("µ", r"$\mu$"), ("<", r"$<$"),
                 ("η", r"$\eta$"), ("ξ", r"$\xi$"), ("²", r"$^2$"), ("×", r"$\times$")):
        text = text.replace(a, b)
    return text


def _write(stem, title: str, header: list[str], rows: list[list[str]]) -> None:
    md = [f"# {title}", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    md += ["| " + " | ".join(r) + " |" for r in rows]
    tex = [r"\begin{table}[t]", rf"\caption{{{_latex_escape(title)}}}", r"\centering",
           r"\begin{tabular}{" + "l" * len(header) + "}", r"\hline",
           " & ".join(rf"\textbf{{{_latex_escape(h)}}}" for h in header) + r" \\", r"\hline"]
    tex += [" & ".join(_latex_escape(c) for c in r) + r" \\" for r in rows]
    tex += [r"\hline", r"\end{tabular}", r"\end{table}"]
    atomic_write_text(stem.with_suffix(".md"), "\n".join(md) + "\n")
    atomic_write_text(stem.with_suffix(".tex"), "\n".join(tex) + "\n")


def table_iii_rows(cfg: DictConfig) -> list[list[str]]:
    """Table III from the resolved config: the values the runs used."""
    s = scenario_from(cfg.scenario)
    fig = cfg.figure_configs.coverage_vs_density
    dens = [float(d) for d in cfg.profile.densities]
    return [
        ["η (decay)", f"{s.eta_per_m:g} 1/m"],
        ["λ^H (harvest probability)", f"{s.harvest_probability:g}"],
        ["ξ (region)", f"{s.region_m:g} × {s.region_m:g} m"],
        ["f_max", ", ".join(f"{float(f):g}" for f in fig.f_max)],
        ["FoV", ", ".join(f"{float(f):g}°" for f in fig.fov_deg)],
        ["N (density)", f"[{min(dens):g}, {max(dens):g}] per m² ({len(dens)} values)"],
        ["p(d)", "exp(-η d)"],
        ["r_max", f"{s.r_max_m:g} m"],
        ["t_ev", t_ev_text(s.t_ev_s, [float(t) for t in cfg.figure_configs.min_density.t_ev_s])],
        ["TTI", f"{s.tti_s * 1e3:g} ms"],
        ["E_max (MODEL.md)", f"{s.battery_capacity_e_act:g} E_act"],
        ["horizon T (MODEL.md)", f"{s.horizon_s:g} s"],
        ["evaluation resolution h", f"{float(cfg.profile.resolution_m):g} m (profile {cfg.profile.name})"],
        ["Monte Carlo runs", f"{int(cfg.profile.mc_runs)}"],
    ]


def t_ev_text(default_s: float, swept_s: list[float]) -> str:
    """``1 s (min_density: 1 s, 100 ms, 10 ms)``: the scenario's window, as in the paper's Table III,
    and the windows the minimum-density figure sweeps, where they differ from it."""
    def fmt(t: float) -> str:
        return f"{t:g} s" if t >= 1 else f"{t * 1e3:g} ms"

    if set(swept_s) <= {default_s}:
        return fmt(default_s)
    return f"{fmt(default_s)} (min_density: {', '.join(fmt(t) for t in swept_s)})"


def load_or_compute(cfg: DictConfig, progress: bool = True) -> None:
    validate(cfg)
    out = resolve_path(cfg.paths.figures_dir)
    t = cfg.table_configs[NAME]
    _write(out / "table_I", "Table I: Representative FoV classes, sensing modalities, and applications",
           ["Sensor type", "FoV", "Representative use cases"],
           [[r.sensor, f"{r.fov_deg}°", r.use_cases] for r in t.table_I])
    _write(out / "table_II", "Table II: Representative A-IoT use cases and f_max mapping",
           ["f_max", "Use case", "Average energy", "Peak energy"],
           [[f"{float(r.f_max):g}", r.use_case, r.average_energy, r.peak_energy] for r in t.table_II])
    _write(out / "table_III", f"Table III: Simulation parameters (resolved config, profile {cfg.profile.name})",
           ["Parameter", "Value"], table_iii_rows(cfg))
