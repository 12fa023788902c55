"""The claims check: every quantitative or ordinal claim of the paper against our measurements.

Written as ``figures/claims.md`` (and ``claims.csv``) by ``make figures``. Each row holds where the
claim is made, the paper's value, ours under the active profile, the rule that decides, and the
verdict: ``reproduced``, ``not reproduced``, or ``not comparable`` (what we measure cannot
test the claim, e.g. wall times on another machine and language). Every value is computed from
the figures' result tables (loaded from ``data/``, or computed when missing); nothing is typed in
except the paper's numbers, which are quoted with the claim. Tolerances: ``conf/table/claims.yaml``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any
from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd
from omegaconf import DictConfig

from aiotlib.config import resolve_path
from aiotlib.errors import ConfigError
from aiotlib.experiments.monte_carlo import BOUND_METHODS
from aiotlib.model.deployment import atomic_write_text

NAME = "claims"
LEARNED = ("rl", "lp_rl")
PAPER_METHODS = ("grid", "lp", "rl", "lp_rl")
STATIC = tuple(m for m in PAPER_METHODS if m not in LEARNED)  # grid and LP: no learning
OURS = "decay_greedy"


@dataclass(frozen=True)
class Claim:
    """One row of the claims table."""

    claim: str
    where: str
    paper: str
    ours: str
    rule: str
    verdict: str  # reproduced | not reproduced | not comparable


def verdict(ok: bool) -> str:
    return "reproduced" if ok else "not reproduced"


#: A slope or a difference of coverages (in [0, 1]) smaller than this is rounding, not a trend: where the
#: learned deployments do not move, RL's std over μ is 0 in every cell and its fitted slope about 1e-18.
NUMERICAL_ZERO = 1e-9


# ----------------------------------------------------------------------------------------------
# Helpers on the coverage-vs-density table
# ----------------------------------------------------------------------------------------------


def scenario_means(results: pd.DataFrame) -> pd.DataFrame:
    """Monte Carlo mean and standard error per scenario (columns) and method (rows of a pivot).

    Returns a frame indexed by the scenario keys that vary (of fov_deg, t_ev_s, f_max, density) with
    columns ``(stat, method)``.
    """
    sims = results[~results.method.isin(BOUND_METHODS)]
    keys = [k for k in ("fov_deg", "t_ev_s", "f_max", "density")
            if k in sims.columns and (sims[k].nunique() > 1 or k in ("f_max", "density"))]
    g = sims.groupby([*keys, "method"]).mean_effective_coverage
    stats = pd.DataFrame({"mean": g.mean(), "se": g.std(ddof=1).fillna(0.0) / np.sqrt(g.count())})
    return stats.unstack("method")


def fraction_where(means: pd.DataFrame, test: Callable[[pd.Series], bool]) -> tuple[float, int]:
    """Fraction of the scenarios (rows) where ``test(row)`` holds, and how many scenarios there are."""
    if means.empty:
        return float("nan"), 0
    ok = [bool(test(row)) for _, row in means.iterrows()]
    return float(np.mean(ok)), len(ok)


def best_within_error(row: pd.Series, method: str, others: list[str]) -> bool:
    """``method``'s mean is at least every other's, allowing two standard errors of the difference."""
    m, se = row[("mean", method)], row[("se", method)]
    return all(m >= row[("mean", o)] - 2.0 * np.hypot(se, row[("se", o)]) for o in others)


def above(row: pd.Series, a: str, b: str) -> bool:
    """``a``'s mean is strictly above ``b``'s by more than two standard errors of the difference."""
    return row[("mean", a)] - row[("mean", b)] > 2.0 * np.hypot(row[("se", a)], row[("se", b)])


def lowest(row: pd.Series, method: str, others: list[str]) -> bool:
    """``method``'s mean is below every other's (plain means)."""
    return all(row[("mean", method)] < row[("mean", o)] for o in others)


# ----------------------------------------------------------------------------------------------
# The claims
# ----------------------------------------------------------------------------------------------


def coverage_claims(results: pd.DataFrame, table: DictConfig) -> list[Claim]:
    """Claims of the abstract, Sec. V-A and the conclusion about Fig. "results1"."""
    means = scenario_means(results)
    methods = [m for m in PAPER_METHODS if ("mean", m) in means.columns]
    out: list[Claim] = []
    maj = float(table.majority)
    if {"lp_rl"} <= set(methods) and len(methods) > 1:
        others = [m for m in methods if m != "lp_rl"]
        frac, n = fraction_where(means, lambda r: best_within_error(r, "lp_rl", others))
        out.append(Claim(
            "LP+RL achieves the highest mean effective coverage in every regime (FoV x f_max x density)",
            "abstract; Sec. V-A; conclusion", "best everywhere",
            f"best (within 2 s.e.) in {frac:.0%} of {n} scenarios",
            f"best in >= {maj:.0%} of scenarios", verdict(frac >= maj)))
    if {"rl", "grid"} <= set(methods):
        frac, n = fraction_where(means, lambda r: above(r, "rl", "grid"))
        not_below, _ = fraction_where(means, lambda r: not above(r, "grid", "rl"))
        out.append(Claim(
            "RL outperforms the grid benchmark", "Sec. V-A; conclusion", "RL above grid",
            f"RL above grid by > 2 s.e. in {frac:.0%} of {n} scenarios; grid above RL in {1 - not_below:.0%}",
            f"RL above grid in >= {maj:.0%} of scenarios", verdict(frac >= maj)))
    if "lp" in methods and len(methods) > 1:
        others = [m for m in methods if m != "lp"]
        for label, f_values, where in (("f_max = 1e-3", [0.001], "Sec. V-A, first paragraph"),
                                       ("f_max = 1e-2 and 1e-1", [0.01, 0.1], "Sec. V-A, second paragraph")):
            sub = means[means.index.get_level_values("f_max").isin(f_values)]
            frac, n = fraction_where(sub, lambda r: lowest(r, "lp", others))
            if n == 0:
                continue
            out.append(Claim(
                f"LP yields the lowest effective coverage at {label}", where, "LP lowest",
                f"LP lowest in {frac:.0%} of {n} scenarios", f"LP lowest in >= {maj:.0%} of them",
                verdict(frac >= maj)))
    if "grid" in methods:
        low_medium = means[means.index.get_level_values("f_max").isin([0.001, 0.01])]
        target = 2.0 * (1.0 - float(table.ratio_tolerance))
        for m in [x for x in LEARNED if x in methods]:
            ratio = (low_medium[("mean", m)] / low_medium[("mean", "grid")]).replace([np.inf, -np.inf], np.nan)
            if ratio.dropna().empty:
                continue
            where_max = dict(zip(low_medium.index.names, ratio.idxmax()))
            out.append(Claim(
                f"{'LP+RL' if m == 'lp_rl' else 'RL'} reaches up to 2x the grid's mean effective coverage in the low "
                "and medium EH regimes (f_max = 1e-3, 1e-2)", "abstract", "up to 2x",
                f"up to {ratio.max():.2f}x (" + ", ".join(f"{k} {v:g}" for k, v in where_max.items()) + ")",
                f"largest ratio >= {target:.2f}", verdict(ratio.max() >= target)))
    return out


def runtime_claims(results: pd.DataFrame, table: DictConfig, paper_s: dict[str, float]) -> list[Claim]:
    """Claims of Sec. V-D, the abstract and the conclusion about runtime and convergence."""
    runs = results[results.kind == "runtime"]
    med = runs.groupby("method").runtime_s.median()
    out: list[Claim] = []
    if {"rl", "lp_rl"} <= set(med.index):
        saving = 1.0 - med["lp_rl"] / med["rl"]
        paper_saving = 1.0 - paper_s["lp_rl"] / paper_s["rl"]
        need = paper_saving - float(table.runtime_saving_tolerance)
        out.append(Claim(
            "LP+RL cuts the total offline optimisation time by about 89 % compared with RL (\"up to 10x\")",
            "abstract; Sec. V-D; conclusion", f"{paper_saving:.0%} less ({paper_s['rl']:.3f} s -> {paper_s['lp_rl']:.3f} s)",
            f"{abs(saving):.0%} {'less' if saving >= 0 else 'more'} ({med['rl']:.3f} s -> {med['lp_rl']:.3f} s)",
            f"saving >= {need:.0%}",
            verdict(saving >= need)))
        conv = runs.groupby("method").convergence_time_s.median()
        ep = runs[runs.convergence_episode >= 0].groupby("method").convergence_episode.median()
        if {"rl", "lp_rl"} <= set(ep.index):
            ratio = conv["rl"] / conv["lp_rl"]
            need_ratio = 10.0 * (1.0 - float(table.convergence_ratio_tolerance))
            out.append(Claim(
                "The LP initialisation makes the hybrid converge (eq. 16) about 10x faster than RL",
                "abstract; Sec. V-D", "about 10x",
                f"medians over repeats (episode and time each on its own): RL converges at episode {ep['rl']:.0f}, "
                f"after {conv['rl']:.2f} s, LP+RL at episode {ep['lp_rl']:.0f}, after {conv['lp_rl']:.2f} s: "
                f"{ratio:.2f}x", f"time ratio >= {need_ratio:.1f}", verdict(ratio >= need_ratio)))
    order_paper = sorted(paper_s, key=paper_s.get)
    if set(order_paper) <= set(med.index):
        order_ours = sorted(order_paper, key=lambda m: med[m])
        out.append(Claim(
            "Runtime order Grid < LP < LP+RL < RL", "Sec. V-D, Fig. complexity",
            " < ".join(order_paper), " < ".join(order_ours), "same order", verdict(order_ours == order_paper)))
        out.append(Claim(
            "Absolute runtimes Grid 0.091 s, LP 1.845 s, RL 21.508 s, LP+RL 2.373 s", "Sec. V-D",
            ", ".join(f"{m} {paper_s[m]:.3f} s" for m in order_paper),
            ", ".join(f"{m} {med[m]:.3g} s" for m in order_paper),  # 3 significant digits: the grid takes 5e-05 s
            "MATLAB on another laptop vs Python here: only the order of magnitude compares", "not comparable"))
    return out


def min_density_claims(results: pd.DataFrame, table: DictConfig, cfg: DictConfig) -> list[Claim]:
    """Claims of Sec. V-A about Fig. "min_density" (FoV 180 deg, rows t_ev, columns f_max)."""
    from aiotlib.experiments import min_density

    derived = min_density.derived(results, cfg)
    paper = derived[derived.method.isin(PAPER_METHODS)]
    out: list[Claim] = []
    unreached = paper[paper.f_max == 0.001].groupby("method").reached.apply(lambda r: int((~r).sum()))
    if "lp" in unreached.index:
        worst = unreached[unreached == unreached.max()].index.tolist()
        out.append(Claim(
            "At f_max = 1e-3, LP is the weakest method: it fails to reach several of the higher targets",
            "Sec. V-A (min density)", "LP reaches the fewest targets",
            "targets not reached (all t_ev rows): " + ", ".join(f"{m} {n}" for m, n in unreached.items()),
            "LP alone has the most unreached targets", verdict(worst == ["lp"] and unreached["lp"] > 0)))
    sims = results[results.method.isin(PAPER_METHODS)]
    cell = sims[(sims.f_max == 0.001) & np.isclose(sims.t_ev_s, 0.01)]
    bound = results[(results.method == "upper_bound") & (results.f_max == 0.001) & np.isclose(results.t_ev_s, 0.01)]
    ours_bound = results[(results.method == "decay_bound") & (results.f_max == 0.001)
                         & np.isclose(results.t_ev_s, 0.01)]
    if not cell.empty and not bound.empty:
        top = cell[cell.density == cell.density.max()].groupby("method").mean_effective_coverage.mean()
        ub = float(bound[bound.density == bound.density.max()].mean_effective_coverage.iloc[0])
        lo, hi = max(0.0, 0.01 - float(table.coverage_tolerance)), 0.05 + float(table.coverage_tolerance)
        top_ours = ours_bound[ours_bound.density == ours_bound.density.max()].mean_effective_coverage
        ours_ub = float(top_ours.iloc[0]) if len(top_ours) else float("nan")
        out.append(Claim(
            "At f_max = 1e-3 and t_ev = 10 ms the methods stay at roughly 1-5 % coverage",
            "Sec. V-A (min density)", "methods 1-5 %",
            f"methods {top.min():.1%}-{top.max():.1%} at the largest density (rho {cell.density.max():g})",
            f"every method within [{lo:.0%}, {hi:.0%}]",
            verdict(bool(((top >= lo) & (top <= hi)).all()))))
        tol = float(table.coverage_tolerance)
        out.append(Claim(
            "At f_max = 1e-3 and t_ev = 10 ms the upper bound can reach about 10 %",
            "Sec. V-A (min density)", "bound about 10 %",
            f"paper's bound (its formula) {ub:.1%} at the largest density (rho {bound.density.max():g})"
            + ("" if ours_bound.empty else f"; decay-aware bound {ours_ub:.1%}"),
            f"paper's bound within [{0.10 - tol:.0%}, {0.10 + tol:.0%}]", verdict(abs(ub - 0.10) <= tol + 1e-12)))
    out.extend(separation_claims(paper, table))
    out.extend(saturation_claims(paper, table))
    # "extending the event window substantially relaxes the coverage requirements"
    reached = paper[paper.reached]
    piv = reached.pivot_table(index=["f_max", "method", "target"], columns="t_ev_s", values="min_density")
    if {0.01, 1.0} <= set(np.round(piv.columns, 6)):
        both = piv.dropna(subset=[c for c in piv.columns if np.isclose(c, 1.0) or np.isclose(c, 0.01)])
        long_col = [c for c in piv.columns if np.isclose(c, 1.0)][0]
        short_col = [c for c in piv.columns if np.isclose(c, 0.01)][0]
        gap = float(table.noticeable_ratio)  # "substantially": at least this much less density
        frac = float((both[long_col] <= (1.0 - gap) * both[short_col]).mean()) if len(both) else float("nan")
        ratio = float((both[short_col] / both[long_col]).median()) if len(both) else float("nan")
        maj = float(table.majority)
        out.append(Claim(
            "A longer event window lowers the density needed for a coverage target", "Sec. V-A (min density)",
            "substantially lower at t_ev = 1 s than at 10 ms",
            f"t_ev = 1 s needs at least {gap:.0%} less density than 10 ms for {frac:.0%} of the {len(both)} "
            f"(f_max, method, target) reached at both (median ratio {ratio:.1f}x)", f">= {maj:.0%}",
            verdict(frac >= maj)))
    return out


def separation_claims(paper: pd.DataFrame, table: DictConfig) -> list[Claim]:
    """Sec. V-A: at f_max = 1e-3, LP+RL and RL need the lowest densities for moderate and high targets
    (``table.moderate_target`` and up), the grid noticeably more (``table.noticeable_ratio``).

    ``paper``: :func:`~aiotlib.experiments.min_density.derived` rows of the paper's four methods. A
    target a method does not reach counts as an infinite density; a cell (t_ev, target) that no
    method reaches is left out.
    """
    cells = paper[(paper.f_max == 0.001) & (paper.target >= float(table.moderate_target) - 1e-12)]
    dens = cells.assign(d=cells.min_density.where(cells.reached, np.inf)).pivot_table(
        index=["t_ev_s", "target"], columns="method", values="d", aggfunc="first")
    if not set(PAPER_METHODS) <= set(dens.columns):
        return []
    dens = dens[np.isfinite(dens[list(PAPER_METHODS)]).any(axis=1)]
    learned = dens[list(LEARNED)].min(axis=1)
    lowest = learned <= dens[list(STATIC)].min(axis=1)
    grid_more = dens["grid"] >= (1.0 + float(table.noticeable_ratio)) * learned
    ok = lowest & grid_more
    maj = float(table.majority)
    frac = float(ok.mean()) if len(dens) else float("nan")
    return [Claim(
        "At f_max = 1e-3, LP+RL and RL need the lowest densities for moderate and high targets, the grid "
        "noticeably larger ones", "Sec. V-A (min density)", "LP+RL, RL lowest; grid noticeably more",
        f"of {len(dens)} (t_ev, target >= {float(table.moderate_target):g}) cells: RL or LP+RL lowest in "
        f"{float(lowest.mean()):.0%}, the grid at least {float(table.noticeable_ratio):.0%} above them in "
        f"{float(grid_more.mean()):.0%}, both in {frac:.0%}",
        f"both in >= {maj:.0%} of the cells", verdict(len(dens) > 0 and frac >= maj))]


def saturation_claims(paper: pd.DataFrame, table: DictConfig) -> list[Claim]:
    """Sec. V-A: at t_ev = 1 s and f_max = 1e-2, 1e-1, most of the four methods already reach the
    targets up to 10 % at the smallest density of the sweep."""
    cells = paper[np.isclose(paper.t_ev_s, 1.0) & paper.f_max.isin([0.01, 0.1]) & (paper.target <= 0.1 + 1e-12)]
    if cells.empty:
        return []
    at_min = cells.groupby(["f_max", "target"]).apply(
        lambda g: int((g.reached & g.at_sweep_min).sum()), include_groups=False)
    n_methods = int(cells.method.nunique())
    ok = bool((at_min > n_methods / 2).all())
    return [Claim(
        "At t_ev = 1 s and f_max = 1e-2, 1e-1, most methods reach coverage targets up to 10 % at the smallest "
        "density", "Sec. V-A (min density)", "most methods at the smallest density",
        f"methods (of {n_methods}) reaching the target at the smallest density (rho "
        f"{float(cells.sweep_min.min()):g}): " + "; ".join(
            f"f_max {f:g}: " + ", ".join(f"{n} at {t:.0%}" for t, n in at_min.loc[f].items())
            for f in at_min.index.unique(level="f_max")),
        "more than half of the methods, for each f_max and target", verdict(ok))]


def mu_claims(results: pd.DataFrame, table: DictConfig) -> list[Claim]:
    """Claims of Sec. V-C about Fig. "sens_cov" (coverage vs the reward weight mu)."""
    from aiotlib.experiments import mu_sensitivity

    summary = mu_sensitivity.summarise(results)
    out: list[Claim] = []
    tol = float(table.coverage_tolerance)
    for m, (lo, hi), label in (("lp_rl", (0.69, 0.71), "LP+RL"), ("rl", (0.62, 0.64), "RL")):
        g = summary[summary.method == m]
        if g.empty:
            continue
        ok = bool(g["mean"].min() >= lo - tol and g["mean"].max() <= hi + tol)
        out.append(Claim(
            f"{label}'s coverage stays within {lo:.2f}-{hi:.2f} over the range of mu", "Sec. V-C",
            f"{lo:.2f}-{hi:.2f}", f"{g['mean'].min():.3f}-{g['mean'].max():.3f} over mu in "
            f"[{g.mu.min():g}, {g.mu.max():g}]", f"within +-{tol:g} of the paper's range", verdict(ok)))
    if {"rl", "lp_rl"} <= set(summary.method):
        w = summary.pivot_table(index="mu", columns="method", values="mean")
        above = float((w["lp_rl"] > w["rl"]).mean())
        out.append(Claim(
            "LP+RL attains higher coverage than RL for every mu", "Sec. V-C", "above at every mu",
            f"above at {above:.0%} of {len(w)} mu values", "above at every mu", verdict(above == 1.0)))
        spread = summary.groupby("method")["mean"].agg(lambda v: v.max() - v.min())
        out.append(Claim(
            "RL is more sensitive to mu than LP+RL", "Sec. V-C", "RL varies more",
            f"range over mu: RL {spread['rl']:.3f}, LP+RL {spread['lp_rl']:.3f}", "RL's range > LP+RL's",
            verdict(spread["rl"] > spread["lp_rl"] + NUMERICAL_ZERO)))
        rl = summary[summary.method == "rl"].sort_values("mu")
        slope = float(np.polyfit(np.log(rl.mu), rl["mean"], 1)[0]) if len(rl) > 1 else float("nan")
        out.append(Claim(
            "As mu increases, RL's coverage tends to decrease", "Sec. V-C", "decreasing in mu",
            f"slope of coverage vs log(mu): {slope:+.4f}", "slope < 0", verdict(slope < -NUMERICAL_ZERO)))
        spread_slope = float(np.polyfit(np.log(rl.mu), rl["std"], 1)[0]) if len(rl) > 1 else float("nan")
        out.append(Claim(
            "As mu increases, RL's error bars (standard deviation over runs) become larger", "Sec. V-C",
            "growing in mu", f"RL's std {rl['std'].iloc[0]:.4f} at mu {rl.mu.iloc[0]:g} to "
            f"{rl['std'].iloc[-1]:.4f} at mu {rl.mu.iloc[-1]:g} (largest {rl['std'].max():.4f}); slope of std "
            f"vs log(mu): {spread_slope:+.5f}", "slope > 0", verdict(spread_slope > NUMERICAL_ZERO)))
    return out


def trace_claims(results: pd.DataFrame, table: DictConfig) -> list[Claim]:
    """Claims of Sec. V-B about Fig. "temp2" (instantaneous coverage over 200 ms)."""
    from aiotlib.experiments import instantaneous_trace

    summary = instantaneous_trace.summarise(results).set_index("method")
    paper = [m for m in PAPER_METHODS if m in summary.index]
    out: list[Claim] = []
    if set(PAPER_METHODS) <= set(paper):
        order = summary.loc[paper].sort_values("mean_cov", ascending=False).index.tolist()
        ok = order[0] == "lp_rl" and order[1] == "rl"
        out.append(Claim(
            "LP+RL attains the highest instantaneous coverage, followed by RL; LP and grid much lower",
            "Sec. V-B (Fig. temp2)", "LP+RL > RL > {LP, grid}",
            "mean Cov(t): " + " > ".join(f"{m} {summary.loc[m, 'mean_cov']:.4f}" for m in order),
            "LP+RL first and RL second", verdict(ok)))
        learned, static = list(LEARNED), list(STATIC)
        sharp = instantaneous_trace.periodicity(results, 1).set_index("method").peak_to_mean  # per run, averaged
        out.append(Claim(
            "RL and LP+RL show peaks of coverage, grid and LP flatter trajectories",
            "Sec. V-B (Fig. temp2)", "peaks for RL, LP+RL; grid, LP flatter",
            "peak-to-mean ratio of Cov(t) (per run, averaged): " + ", ".join(f"{m} {sharp[m]:.2f}" for m in paper),
            "both of RL, LP+RL above both of grid, LP", verdict(bool(sharp[learned].min() > sharp[static].max()))))
        peak = summary.loc[paper, "mean_run_peak"]
        ratio = float(table.noticeable_ratio)
        out.append(Claim(
            "Grid and LP reach considerably smaller peaks of coverage than RL and LP+RL",
            "Sec. V-B (Fig. temp2)", "smaller peaks for grid, LP",
            "each run's peak Cov(t), averaged: " + ", ".join(f"{m} {peak[m]:.4f}" for m in paper),
            f"both of RL, LP+RL at least {ratio:.0%} above both of grid, LP",
            verdict(bool(peak[learned].min() >= (1.0 + ratio) * peak[static].max()))))
    return out


def layout_claims(results: pd.DataFrame, table: DictConfig) -> list[Claim]:
    """Sec. V-B about Fig. "temp1" (time-coverage maps): LP+RL has fewer persistent blind regions than
    the other methods, at each f_max of the figure. Blind: a map cell whose time coverage, averaged
    over the runs, is below 0.05 (``share_below_0.05`` of :func:`~aiotlib.experiments.layouts_time_maps.summarise`)."""
    from aiotlib.experiments import layouts_time_maps

    summary = layouts_time_maps.summarise(results)
    paper = summary[summary.method.isin(PAPER_METHODS)]
    blind = paper.pivot_table(index="f_max", columns="method", values="share_below_0.05")
    if not set(PAPER_METHODS) <= set(blind.columns):
        return []
    others = [m for m in PAPER_METHODS if m != "lp_rl"]
    ok = bool((blind["lp_rl"] < blind[others].min(axis=1)).all())
    return [Claim(
        "LP+RL leaves fewer persistent blind regions than the other methods", "Sec. V-B (Fig. temp1)",
        "fewest blind regions for LP+RL",
        "share of the map with time coverage < 0.05: " + "; ".join(
            f"f_max {f:g}: " + ", ".join(f"{m} {blind.loc[f, m]:.1%}" for m in PAPER_METHODS) for f in blind.index),
        "LP+RL's share below every other method's, at each f_max", verdict(ok))]


def bound_claims(coverage: pd.DataFrame) -> list[Claim]:
    """What the decay-aware bound adds: validity against every simulated mean, and how much tighter it is."""
    out: list[Claim] = []
    pivot = coverage.groupby(["fov_deg", "f_max", "density", "method"]).mean_effective_coverage.mean().unstack()
    if {"decay_bound", "upper_bound"} <= set(pivot.columns):
        sims = [m for m in pivot.columns if m not in BOUND_METHODS]
        worst = (pivot[sims].max(axis=1) - pivot["decay_bound"]).max()
        out.append(Claim(
            "Our decay-aware bound holds: no method's mean coverage exceeds it", "this artefact (issue #7)", "—",
            f"largest (best method - bound) over {len(pivot)} scenarios: {signed(worst, 4)}", "<= 0",
            verdict(worst <= 1e-12)))
        ratio = (pivot["decay_bound"] / pivot["upper_bound"]).replace([np.inf, -np.inf], np.nan)
        gap_paper = (pivot["upper_bound"] - pivot[sims].max(axis=1)).mean()
        gap_ours = (pivot["decay_bound"] - pivot[sims].max(axis=1)).mean()
        out.append(Claim(
            "Our bound is tighter than the paper's", "this artefact (issue #7)", "—",
            f"ours / paper's: {ratio.min():.2f}-{ratio.max():.2f}; mean gap to the best method: paper's "
            f"{gap_paper:.3f}, ours {gap_ours:.3f}", "mean gap smaller", verdict(gap_ours < gap_paper)))
    return out


def signed(x: float, decimals: int) -> str:
    """``x`` with its sign to ``decimals`` places, or to two significant digits where that would
    print a non-zero difference as ``+0.0000`` / ``-0.0000``."""
    if x != 0 and abs(x) < 0.5 * 10.0**-decimals:
        return f"{x:+.1e}"
    return f"{x:+.{decimals}f}"


def _scenario_label(names: Sequence[str], idx: Any) -> str:
    """``FoV 360°, f_max 0.1, ρ 0.05`` for an index tuple of :func:`scenario_means`."""
    values = dict(zip(names, idx if isinstance(idx, tuple) else (idx,)))
    fmt = {"fov_deg": lambda v: f"FoV {v:g}°", "t_ev_s": lambda v: f"t_ev {v:g} s",
           "f_max": lambda v: f"f_max {v:g}", "density": lambda v: f"ρ {v:g}"}
    return ", ".join(fmt[k](float(v)) for k, v in values.items() if k in fmt)


def ours_claims(coverage: pd.DataFrame, runtime: pd.DataFrame, table: DictConfig,
                min_density_results: pd.DataFrame | None = None) -> list[Claim]:
    """What this project adds (issue #7): our method against the best of the paper's four."""
    out: list[Claim] = []
    for label, results in (("coverage-vs-density", coverage), ("minimum-density", min_density_results)):
        if results is None:
            continue
        means = scenario_means(results)
        paper = [m for m in PAPER_METHODS if ("mean", m) in means.columns]
        if ("mean", OURS) not in means.columns or not paper:
            continue
        frac, n = fraction_where(means, lambda r: best_within_error(r, OURS, paper))
        gain = means[("mean", OURS)] - means[[("mean", m) for m in paper]].max(axis=1)
        misses = [f"{_scenario_label(means.index.names, idx)}: {signed(gain[idx], 3)}"  # as the smallest gain
                  for idx, row in means.iterrows() if not best_within_error(row, OURS, paper)]
        out.append(Claim(
            "Ours (decay-aware greedy with the deferred schedule) is at least the best of the paper's four methods "
            f"in every scenario of the {label} figure", "this artefact (issue #7)", "—",
            f"at least the best (within 2 s.e.) in {frac:.0%} of {n} scenarios; mean gain over the best "
            f"{signed(gain.mean(), 3)}, largest {signed(gain.max(), 3)}, smallest {signed(gain.min(), 3)}"
            + (f"; below it in {'; '.join(misses)}" if misses else ""),
            "at least the best in every scenario", verdict(frac >= 1.0)))
    med = runtime[runtime.kind == "runtime"].groupby("method").runtime_s.median()
    if {OURS, "lp_rl"} <= set(med.index):
        out.append(Claim(
            "Ours is faster than LP+RL on the representative scenario", "this artefact (issue #7)", "—",
            f"{med[OURS]:.3f} s vs {med['lp_rl']:.3f} s", "ours < LP+RL", verdict(med[OURS] < med["lp_rl"])))
    return out


def resolution_claims(study: pd.DataFrame, reference_m: float) -> list[Claim]:
    """Our method against the paper's deterministic methods on the resolution study's deployments,
    measured at the reference (the paper's 1 cm) grid: the check that does not depend on h."""
    ref = study[np.isclose(study.resolution_m, reference_m)]
    pivot = ref.pivot_table(index="scenario", columns="method", values="mean_effective_coverage", sort=False)
    paper = [m for m in PAPER_METHODS if m in pivot.columns]
    if OURS not in pivot.columns or not paper:
        return []
    margin = pivot[OURS] - pivot[paper].max(axis=1)
    return [Claim(
        f"Ours is at least the best of {', '.join(paper)} at the paper's {reference_m * 100:g} cm resolution",
        "this artefact (issue #7), resolution study", "—",
        f"{int((margin >= 0).sum())} of {len(margin)} scenarios; smallest margin {signed(margin.min(), 4)} "
        f"({margin.idxmin()}), mean {signed(margin.mean(), 4)} (one Monte Carlo run per deployment)",
        "ours >= best in every scenario", verdict(bool((margin >= 0).all())))]


# ----------------------------------------------------------------------------------------------
# The table
# ----------------------------------------------------------------------------------------------


#: source figure -> function(results, table config, cfg) -> claims; extended as figures are added.
def _sources() -> dict[str, Callable[[pd.DataFrame, DictConfig, DictConfig], list[Claim]]]:
    return {
        "coverage_vs_density": lambda df, t, cfg: coverage_claims(df, t),
        "min_density": lambda df, t, cfg: min_density_claims(df, t, cfg),
        "instantaneous_trace": lambda df, t, cfg: trace_claims(df, t),
        "layouts_time_maps": lambda df, t, cfg: layout_claims(df, t),
        "mu_sensitivity": lambda df, t, cfg: mu_claims(df, t),
        "runtime_comparison": lambda df, t, cfg: runtime_claims(
            df, t, {str(k): float(v) for k, v in cfg.figure_configs.runtime_comparison.paper_runtime_s.items()}),
    }


def validate(cfg: DictConfig) -> None:
    from aiotlib.experiments.run_figures import FIGURES

    table = cfg.table_configs[NAME]
    for key in ("majority", "ratio_tolerance", "coverage_tolerance", "runtime_saving_tolerance",
                "convergence_ratio_tolerance", "moderate_target", "noticeable_ratio"):
        if not 0.0 <= float(table[key]) <= 1.0:
            raise ConfigError(f"table_configs.{NAME}.{key}={table[key]!r} must be in [0, 1]")
    for name in _sources():
        FIGURES[name].validate(cfg)


def compute(cfg: DictConfig, progress: bool = True) -> list[Claim]:
    """Every claim, computed from the source figures' (cached) results."""
    from aiotlib.experiments.run_figures import FIGURES

    table = cfg.table_configs[NAME]
    data = {name: FIGURES[name].load_or_compute(cfg, progress=progress) for name in _sources()}
    claims: list[Claim] = []
    for name, check in _sources().items():
        claims.extend(check(data[name], table, cfg))
    claims.extend(ours_claims(data["coverage_vs_density"], data["runtime_comparison"], table, data["min_density"]))
    claims.extend(bound_claims(data["coverage_vs_density"]))
    from aiotlib.experiments import resolution_study

    claims.extend(resolution_claims(resolution_study.results(cfg, progress=progress),
                                    float(cfg.table_configs.resolution_study.reference_m)))
    return claims


def source_lines(cfg: DictConfig) -> list[str]:
    """One Markdown line per source figure: where its results came from and which code computed them.

    Sources are ``data/`` (computed in this checkout), the committed folder matching the current code
    and config, or, with ``stale_results=plot``, a committed folder made by other code or config
    (named with its code version and what differs), so that a page mixing code versions says so.
    """
    from aiotlib.config import code_version
    from aiotlib.experiments.common import _committed, results_source
    from aiotlib.experiments.run_figures import FIGURES

    lines = []
    for name in _sources():
        src = results_source(FIGURES[name], cfg)
        if src["results_source"] == "committed-stale":
            lines.append(f"- `{name}`: committed `{src['results_dir']}/{src['results_key']}`, computed by "
                         f"**other code or config** (code version `{src['code_version']}`; "
                         f"differs: {', '.join(src.get('stale', [])) or 'the key'})")
        else:
            exact, _ = _committed(FIGURES[name], cfg)  # an exact match has the same key as data/'s store
            where = "committed" if exact is not None else "computed in this checkout (not committed)"
            lines.append(f"- `{name}`: {where}, `{src['results_key']}` (code version `{code_version()}`, the code that wrote this page)")
    return lines


def load_or_compute(cfg: DictConfig, progress: bool = True) -> pd.DataFrame:
    """Write ``figures/claims.md`` (with the results' sources) and ``figures/claims.csv``; return the table."""
    validate(cfg)
    claims = compute(cfg, progress)
    frame = pd.DataFrame([asdict(c) for c in claims])
    counts = frame.verdict.value_counts()
    lines = [
        f"# Claims check (profile `{cfg.profile.name}`)",
        "",
        "Each quantitative or ordinal claim of the paper, the paper's value, ours, the rule that decides and the "
        "verdict, all computed from the result tables by `aiotlib.experiments.claims` (tolerances in "
        "`conf/table/claims.yaml`). A scenario is one (FoV, f_max, density) point of the coverage sweep; "
        "\"2 s.e.\" is two standard errors of the Monte Carlo difference. Generated by `make figures`; "
        f"profile `{cfg.profile.name}`: {cfg.profile.mc_runs} Monte Carlo runs at h = {cfg.profile.resolution_m} m.",
        "",
        "Summary: " + ", ".join(f"{counts.get(v, 0)} {v}" for v in ("reproduced", "not reproduced", "not comparable")),
        "",
        "| claim | where | paper | ours | rule | verdict |",
        "|---|---|---|---|---|---|",
    ]
    lines += [f"| {c.claim} | {c.where} | {c.paper} | {c.ours} | {c.rule} | **{c.verdict}** |" for c in claims]
    lines += ["", "Results used:", "", *source_lines(cfg)]
    out = resolve_path(cfg.paths.figures_dir)
    atomic_write_text(out / f"{NAME}.md", "\n".join(lines) + "\n")
    buf = frame.to_csv(index=False)
    atomic_write_text(out / f"{NAME}.csv", buf)
    return frame
