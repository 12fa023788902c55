"""Figure driver behind ``make figures``: compute in this process, then execute each notebook.

    python -m aiotlib.experiments.run_figures [profile=quick|paper] [figures=[coverage_vs_density]] [k=v ...]

For each figure: compose the config, validate it, compute (or load) the tidy results under
``data/`` in this plain Python process, then run ``notebooks/<figure>.ipynb`` with papermill,
passing the same profile and overrides, so the notebook's own load-or-compute call finds the cache.
The executed notebook is kept under ``figures/executed/`` for reviewers. Notebooks run one at a time.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Mapping, Sequence

from aiotlib.config import compose, is_finite_number, resolve_path
from aiotlib.errors import ConfigError
from aiotlib.__main__ import exit_ignoring_late_interrupts, exit_promptly_on_interrupt, interrupted
from aiotlib.experiments import coverage_vs_density, grid_ablation, paper_tables, runtime_table
from aiotlib.experiments import instantaneous_trace, layouts_time_maps, min_density, mu_sensitivity
from aiotlib.experiments import claims, resolution_study, runtime_comparison
from aiotlib.experiments.common import check_stale_option
from aiotlib.experiments.store import commit_results

#: figure name -> experiment module (the protocol of :mod:`aiotlib.experiments.common`), in paper order.
FIGURES = {
    coverage_vs_density.FIGURE: coverage_vs_density,
    min_density.FIGURE: min_density,
    layouts_time_maps.FIGURE: layouts_time_maps,
    instantaneous_trace.FIGURE: instantaneous_trace,
    mu_sensitivity.FIGURE: mu_sensitivity,
    runtime_comparison.FIGURE: runtime_comparison,
}
#: table name -> module (``load_or_compute(cfg)`` also writes ``figures/<name>.md``).
TABLES = {
    grid_ablation.NAME: grid_ablation,
    runtime_table.NAME: runtime_table,
    paper_tables.NAME: paper_tables,
    resolution_study.NAME: resolution_study,
    claims.NAME: claims,
}


# ----------------------------------------------------------------------------------------------
# The kinds of value each figure's and table's parameters take. Checked before the modules' own
# validation (which checks ranges and reads these values as numbers or lists), so that
# ``figure_configs.instantaneous_trace.n_devices=abc`` or ``figure_configs.coverage_vs_density.fov_deg=60``
# is one line naming the parameter, not a TypeError from inside a module.
# ----------------------------------------------------------------------------------------------

#: A kind: (description for the error, test of a plain value given the composed config).
Kind = tuple[str, Callable[[object, object], bool]]


def _is_list(v: object) -> bool:
    return isinstance(v, Sequence) and not isinstance(v, str)


def _unique(v: Sequence) -> bool:
    """No value twice (60 and 60.0 are the same FoV); unhashable entries compared as written."""
    try:
        return len(set(v)) == len(v)
    except TypeError:
        return len(set(map(repr, v))) == len(v)


NUMBER: Kind = ("a finite number", lambda v, cfg: is_finite_number(v))
INTEGER: Kind = ("an integer", lambda v, cfg: isinstance(v, int) and not isinstance(v, bool))
TEXT: Kind = ("a string", lambda v, cfg: isinstance(v, str))
MAPPING: Kind = ("a mapping {key: value, ...}", lambda v, cfg: isinstance(v, Mapping))
AXIS: Kind = ("a non-empty list of distinct finite numbers, e.g. [0.01, 0.1]",
              lambda v, cfg: _is_list(v) and len(v) > 0 and all(map(is_finite_number, v)) and _unique(v))
METHODS: Kind = ("a non-empty list of distinct method names, each one of conf/method (methods.*)",
                 lambda v, cfg: _is_list(v) and len(v) > 0 and _unique(v)
                 and all(isinstance(m, str) and m in cfg.methods for m in v))
METHOD_LIST: Kind = ("a list of distinct method names, each one of conf/method (methods.*), or []",
                     lambda v, cfg: _is_list(v) and _unique(v) and all(isinstance(m, str) and m in cfg.methods for m in v))
MAPPINGS: Kind = ("a non-empty list of mappings, e.g. [{fov_deg: 60.0, f_max: 0.1, density: 0.2}]",
                  lambda v, cfg: _is_list(v) and len(v) > 0 and all(isinstance(x, Mapping) for x in v))


def optional(kind: Kind) -> Kind:
    return (f"{kind[0]}, or null", lambda v, cfg: v is None or kind[1](v, cfg))


def mapping_of(kind: Kind) -> Kind:
    return (f"a mapping whose every value is {kind[0]}",
            lambda v, cfg: isinstance(v, Mapping) and all(kind[1](x, cfg) for x in v.values()))


#: name -> {parameter: kind}: every parameter of conf/figure/<name>.yaml and conf/table/<name>.yaml
#: (``name`` and ``notebook`` as well); a test checks the two stay in step.
PARAMETER_KINDS: dict[str, dict[str, Kind]] = {
    "coverage_vs_density": {"name": TEXT, "notebook": TEXT, "fov_deg": AXIS, "f_max": AXIS, "methods": METHODS},
    "min_density": {"name": TEXT, "notebook": TEXT, "fov_deg": NUMBER, "t_ev_s": AXIS, "f_max": AXIS,
                    "methods": METHODS, "targets": AXIS, "interpolation": TEXT,
                    "densities_for_profile": optional(mapping_of(AXIS))},
    "layouts_time_maps": {"name": TEXT, "notebook": TEXT, "methods": METHODS, "n_devices": INTEGER,
                          "fov_deg": NUMBER, "f_max": AXIS, "layout_f_max": NUMBER, "map_resolution_m": NUMBER},
    "instantaneous_trace": {"name": TEXT, "notebook": TEXT, "methods": METHODS, "n_devices": INTEGER,
                            "fov_deg": NUMBER, "f_max": NUMBER, "start_s": NUMBER, "duration_s": NUMBER,
                            "plot_run": INTEGER},
    "mu_sensitivity": {"name": TEXT, "notebook": TEXT, "mu": AXIS, "methods": METHODS, "scenario": MAPPING,
                       "references": METHOD_LIST, "min_training_runs": optional(INTEGER)},
    "runtime_comparison": {"name": TEXT, "notebook": TEXT, "scenario": MAPPING, "methods": METHODS,
                           "repeats": INTEGER, "method_settings": TEXT, "paper_runtime_s": mapping_of(NUMBER)},
    "grid_ablation": {"name": TEXT, "scenarios": MAPPINGS, "variants": mapping_of(MAPPING)},
    "runtime": {"name": TEXT, "source": TEXT, "representative": MAPPING, "paper_runtime_s": mapping_of(NUMBER)},
    "paper_tables": {"name": TEXT, "table_I": MAPPINGS, "table_II": MAPPINGS},
    "resolution_study": {"name": TEXT, "methods": METHODS, "resolutions_m": AXIS, "reference_m": NUMBER,
                         "scenarios": MAPPINGS},
    "claims": {"name": TEXT, **{k: NUMBER for k in (
        "majority", "ratio_tolerance", "coverage_tolerance", "runtime_saving_tolerance",
        "convergence_ratio_tolerance", "moderate_target", "noticeable_ratio")}},
}


def check_parameter_kinds(cfg, figures: Sequence[str], tables: Sequence[str]) -> None:
    """ConfigError naming the first parameter of ``figures`` / ``tables`` (and ``seed``) whose value is
    not of its kind (:data:`PARAMETER_KINDS`): a list where a number belongs, a number where a list
    does, a repeated or unknown method, a name other than the figure's own."""
    from omegaconf import OmegaConf

    seed = cfg.get("seed")
    if not (isinstance(seed, int) and not isinstance(seed, bool) and 0 <= seed < 2**63):
        raise ConfigError(f"seed={seed!r} must be an integer in [0, 2^63)")
    for group, names in (("figure_configs", figures), ("table_configs", tables)):
        for name in names:
            node = OmegaConf.to_container(cfg[group][name], resolve=True)
            for key, (what, ok) in PARAMETER_KINDS[name].items():
                value = node.get(key)
                if not ok(value, cfg):
                    repeats = " repeats a value:" if _is_list(value) and not _unique(value) else ""
                    raise ConfigError(f"{group}.{name}.{key}={value!r}{repeats} must be {what}")
            if node.get("name") != name:
                raise ConfigError(f"{group}.{name}.name={node.get('name')!r} must be {name!r} (the figure or table it configures)")


def checked_figure_config(name: str, profile: str = "quick", overrides: Sequence[str] | None = None):
    """``conf/figures.yaml`` composed as the driver composes it (the profile, then ``overrides``), with
    figure ``name``'s parameters checked as the driver checks them (their kinds, then the figure's own
    validation): the notebooks' config, so that a bad override in JupyterLab is one named error."""
    cfg = compose("figures", [f"profile={profile}", *(overrides or [])])
    check_parameter_kinds(cfg, [name], [])
    FIGURES[name].validate(cfg)
    return cfg


def bracket_lists(overrides: list[str]) -> list[str]:
    """``figures=min_density`` as ``figures=[min_density]`` (and ``tables=``, ``figures=a,b``): a bare
    name would be a string, whose letters would be taken for names."""
    out = []
    for override in overrides:
        key, eq, value = override.partition("=")
        if eq and key.lstrip("+") in ("figures", "tables") and value.strip() and not value.strip().startswith("["):
            override = f"{key}=[{value.strip()}]"
        out.append(override)
    return out


def checked_config(overrides: list[str]):
    """The driver's config composed from ``overrides`` (as :func:`bracket_lists` reads them), with every
    selected figure and table validated; ``(cfg, figure names, table names)``. Nothing is computed."""
    cfg = compose("figures", overrides)
    if not _is_list(cfg.figures) or not _is_list(cfg.tables):
        raise ConfigError(f"figures={cfg.figures!r} and tables={cfg.tables!r} must be lists of names, "
                          f"e.g. figures=[min_density] tables=[]")
    names = list(cfg.figures)
    tables = list(cfg.tables)
    unknown = [n for n in names if n not in FIGURES]
    if unknown:
        raise ConfigError(f"figures={unknown} not known; allowed: {sorted(FIGURES)}{other_kind(unknown, TABLES, 'table')}")
    unknown = [n for n in tables if n not in TABLES]
    if unknown:
        raise ConfigError(f"tables={unknown} not known; allowed: {sorted(TABLES)}{other_kind(unknown, FIGURES, 'figure')}")
    check_stale_option(cfg)
    if not isinstance(cfg.commit_results, bool):  # "no" or "off" would otherwise count as true
        raise ConfigError(f"commit_results={cfg.commit_results!r} must be true or false")
    # every figure's and table's: a table reads figures it was not given with (claims all six, runtime
    # its source), and those figures' own validation reads their parameters as numbers and lists
    check_parameter_kinds(cfg, list(FIGURES), list(TABLES))
    for name in names:
        FIGURES[name].validate(cfg)
    for name in tables:
        TABLES[name].validate(cfg)
    check_figure_method_grids(cfg, names)
    return cfg, names, tables


def figure_fovs(fig, scenario) -> list[float]:
    """The FoVs (degrees) of figure config ``fig``: its ``fov_deg`` axis or value, else its own
    ``scenario.fov_deg``, else the base ``scenario``'s."""
    fovs = fig.get("fov_deg", (fig.get("scenario") or {}).get("fov_deg", scenario.fov_deg))
    return [float(f) for f in (fovs if isinstance(fovs, Sequence) else [fovs])]


def figure_methods(fig) -> list[str]:
    """The methods of figure config ``fig``: its ``methods`` then its ``references``, each once."""
    return list(dict.fromkeys((*fig.get("methods", ()), *fig.get("references", ()))))


def check_figure_method_grids(cfg, names: list[str]) -> None:
    """:func:`aiotlib.__main__.check_method_grids` for every method (and reference) of the figures
    ``names``, with the profile's overrides, at each figure's largest N (its densities, or the
    scenario's N) and at each of its FoVs: a training or selection grid that cannot fit, or an LP
    relaxation ``check_model_size`` refuses, is named before the first part is computed."""
    import dataclasses

    from aiotlib.__main__ import check_method_grids
    from aiotlib.config import profile_method, scenario_from

    scenario = scenario_from(cfg.scenario)
    densities = [float(d) for d in cfg.profile.densities]
    largest_n = max([scenario.devices, *(round(d * scenario.region_m**2) for d in densities)])
    for name in names:
        fig = cfg.figure_configs[name]
        for method_name in figure_methods(fig):
            method = profile_method(cfg.methods, cfg.profile, method_name, scenario.region_m)
            for fov in figure_fovs(fig, scenario):
                worst = dataclasses.replace(scenario, fov_deg=fov, n_devices=largest_n, density=None)
                check_method_grids(worst, method, prefix=f"methods.{method_name}.")


def shadowed_method_notes(cfg, overrides: list[str]) -> list[str]:
    """One line per ``methods.<name>.<key>=...`` override that the profile's ``method_overrides``
    replace (the profile is applied on top of ``methods``: tiny sets RL's episodes and grids), with
    the override that does take effect."""
    shadowed = cfg.profile.get("method_overrides") or {}
    notes = []
    for override in overrides:
        key, eq, value = override.partition("=")
        parts = key.lstrip("+~").split(".")
        if not eq or len(parts) < 3 or parts[0] != "methods":
            continue
        node = shadowed.get(parts[1])
        for part in parts[2:]:
            node = node.get(part) if hasattr(node, "get") else None
        if node is not None:
            path = ".".join(parts[1:])
            notes.append(f"note: {key}={value} is replaced by profile {cfg.profile.name}'s method_overrides.{path}={node}; "
                         f"to change it, override profile.method_overrides.{path}={value}")
    return notes


def run(overrides: list[str], execute_notebooks: bool = True) -> list[str]:
    overrides = bracket_lists(overrides)
    cfg, names, tables = checked_config(overrides)
    for note in (slow_lp_note(cfg, names), *shadowed_method_notes(cfg, overrides)):
        if note:
            print(note, file=sys.stderr, flush=True)
    profile = str(cfg.profile.name)
    passed = [o for o in overrides if not o.startswith(("profile=", "figures="))]
    done = []
    for name in names:
        t0 = time.perf_counter()
        FIGURES[name].load_or_compute(cfg)
        if cfg.commit_results:
            store = FIGURES[name].results_store(cfg)
            if store.has_results():  # not when the table came from committed results already
                print(f"[{name}] committed -> {commit_results(store, resolve_path(cfg.paths.committed_dir))}", flush=True)
        t1 = time.perf_counter()
        if execute_notebooks:
            execute_notebook(cfg, name, profile, passed, FIGURES[name].results_store(cfg).key)
        print(f"[{name}] results {t1 - t0:.1f} s, notebook {time.perf_counter() - t1:.1f} s "
              f"-> {resolve_path(cfg.paths.figures_dir) / name}.pdf", flush=True)
        done.append(name)
    for name in tables:
        t0 = time.perf_counter()
        TABLES[name].load_or_compute(cfg)
        print(f"[{name}] {time.perf_counter() - t0:.1f} s -> {resolve_path(cfg.paths.figures_dir)}", flush=True)
        done.append(name)
    return done


def slow_lp_note(cfg, names: list[str]) -> str | None:
    """One line where a figure of ``names`` has an LP method, or LP+RL's LP start, that builds a
    relaxation of at least ``aiotlib.__main__.LP_NOTICE_NONZEROS`` expected non-zeros (with the
    profile's method overrides, at any of the figure's FoVs): its parts near one cover may take
    minutes each, as ``optimize`` says for one scenario (README "Larger regions"). None on the paper's
    20 m region with the shipped profiles."""
    import dataclasses

    from aiotlib.__main__ import LP_NOTICE_NONZEROS, lp_relaxation_size
    from aiotlib.config import method_from, profile_method, scenario_from

    scenario = scenario_from(cfg.scenario)
    largest: dict[str, float] = {}
    for name in names:
        fig = cfg.figure_configs[name]
        fovs = figure_fovs(fig, scenario)
        for method in (m for m in figure_methods(fig) if m in ("lp", "lp_rl")):
            lp = profile_method(cfg.methods, cfg.profile, method, scenario.region_m)
            if method == "lp_rl":
                lp = method_from(lp.init, scenario.region_m)
            for fov in fovs:
                _, _, nonzeros = lp_relaxation_size(dataclasses.replace(scenario, fov_deg=fov), lp)
                if nonzeros >= LP_NOTICE_NONZEROS:
                    largest[name] = max(largest.get(name, 0.0), nonzeros)
    if not largest:
        return None
    return (f"note: LP relaxations of up to about {round(max(largest.values()), -3):,.0f} non-zeros in "
            f"{', '.join(largest)}: their LP and LP+RL parts where the N sectors about cover the region once may "
            f"take minutes each (README \"Larger regions\")")


def execute_notebook(cfg, name: str, profile: str, overrides: list[str], expected_key: str) -> None:
    """Run one figure's notebook; it recomposes the config and checks it resolves to ``expected_key``."""
    import papermill as pm

    nb_dir = resolve_path(cfg.paths.notebooks_dir)
    out_dir = resolve_path(cfg.paths.figures_dir) / "executed"
    out_dir.mkdir(parents=True, exist_ok=True)
    notebook = cfg.figure_configs[name].notebook
    pm.execute_notebook(
        str(nb_dir / notebook),
        str(out_dir / notebook),
        parameters={"profile": profile, "overrides": overrides, "expected_key": expected_key},
        kernel_name=str(cfg.kernel_name),
        language="python",
        cwd=str(nb_dir),
        progress_bar=False,
        kernel_manager_class=curve_kernel_manager_class(),
    )


def curve_kernel_manager_class() -> type:
    """jupyter_client's kernel manager with ``transport_encryption="auto"``: CurveZMQ keys for a kernel
    whose kernelspec supports them (this project's ipykernel does), plain TCP for one that does not.
    Without keys, ipykernel >= 7.3 logs "Kernel is running over TCP without encryption" at every start."""
    from jupyter_client.manager import KernelManager

    class CurveKernelManager(KernelManager):
        def __init__(self, **kwargs):
            kwargs.setdefault("transport_encryption", "auto")
            super().__init__(**kwargs)

    return CurveKernelManager


def other_kind(unknown: list[str], known: Mapping, kind: str) -> str:
    """The end of an unknown-name error where the names are of the other kind: ``claims`` given as a
    figure is a table (``make table NAME=claims``), ``min_density`` given as a table a figure."""
    named = [n for n in unknown if n in known]
    if not named:
        return ""
    return f" ({', '.join(named)}: a {kind}, built by make {kind} NAME={named[0]} or {kind}s=[{','.join(named)}])"


def usage() -> str:
    """``--help``: the command line, the figures and tables it knows, and the Makefile's wrappers."""
    return "\n".join([
        "usage: python -m aiotlib.experiments.run_figures [profile=quick|paper|tiny] [figures=[NAME,...]] "
        "[tables=[NAME,...]] [stale_results=compute|plot] [commit_results=true|false] [key=value ...]",
        "",
        "Compute (or load) each figure's results, execute its notebook, then write the tables. The other "
        "key=value overrides go to conf/figures.yaml (e.g. figure_configs.coverage_vs_density.methods=[grid,lp]).",
        f"figures: {', '.join(FIGURES)}",
        f"tables: {', '.join(TABLES)}",
        "make figures / make figure NAME=... / make table NAME=... run it (OVERRIDES='k=v ...' adds overrides).",
    ])


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if any(arg in ("-h", "--help") for arg in argv):
        print(usage())
        return 0
    try:
        run(argv)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, SystemError) as exc:  # Ctrl-C: one line; every result and figure is written atomically
        return interrupted(exc)
    return 0


if __name__ == "__main__":
    exit_promptly_on_interrupt()  # also inside compiled code, which turns KeyboardInterrupt into SystemError
    exit_ignoring_late_interrupts(main())
