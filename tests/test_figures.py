"""The figure pipeline end to end under the tiny profile: cache, resume, notebook, files."""

import ast
import json

import numpy as np
import pandas as pd
import pytest

from aiotlib.experiments import coverage_vs_density as exp
from aiotlib.experiments.run_figures import run


@pytest.fixture
def paths(tmp_path):
    return [f"paths.data_dir={tmp_path / 'data'}", f"paths.figures_dir={tmp_path / 'figures'}"]


def test_tiny_results_cache_and_resume(paths):
    cfg = exp.figure_config("tiny", paths)
    first = exp.load_or_compute(cfg, progress=False)
    n_parts = 3 * 3 * len(cfg.profile.densities)
    runs = cfg.profile.mc_runs
    methods = list(cfg.figure_configs.coverage_vs_density.methods)
    assert len(first) == n_parts * (runs * len(methods) + 2)
    assert set(first.method) == {*methods, "upper_bound", "decay_bound"} and {"grid", "lp"} <= set(methods)
    assert first.mean_effective_coverage.between(0, 1).all()
    # the bound (with its allowance for the coarse grid) is above every simulated mean
    from aiotlib.model.coverage import paper_upper_bound
    from aiotlib.model.geometry import Sensor

    keys = ["fov_deg", "f_max", "n_devices"]
    bound_rows = {name: first[first.method == name].set_index(keys).mean_effective_coverage
                  for name in ("upper_bound", "decay_bound")}
    sims = first[~first.method.isin(["upper_bound", "decay_bound"])]
    for (fov, f_max, n), group in sims.groupby(keys):
        ub = paper_upper_bound([f_max] * n, 1000, Sensor(fov, 3.0, 1.0), 20.0, resolution_m=cfg.profile.resolution_m)
        assert group.mean_effective_coverage.max() <= ub
        # the table's upper_bound row is the paper's continuous bound (no allowance for the grid)
        continuous = paper_upper_bound([f_max] * n, 1000, Sensor(fov, 3.0, 1.0), 20.0)
        assert bound_rows["upper_bound"][(fov, f_max, n)] == pytest.approx(continuous, rel=1e-12)
        # UB_decay (grid-aware, as plotted) bounds the expected coverage: each method's mean over its runs
        # stays below it (the tiny profile's largest is about 0.8 of it); it is never above the paper's
        # grid-aware bound
        decay = bound_rows["decay_bound"][(fov, f_max, n)]
        assert group.groupby("method").mean_effective_coverage.mean().max() <= decay <= ub * (1 + 1e-9)
    store = exp.results_store(cfg)
    # a killed sweep: the assembled table and one part are gone; only that part is recomputed
    store.results_path.unlink()
    victim = sorted((store.folder / "parts").glob("*.csv"))[3]
    victim.unlink()
    survivors = {p: p.stat().st_mtime_ns for p in (store.folder / "parts").glob("*.csv")}
    second = exp.load_or_compute(cfg, progress=False)
    pd.testing.assert_frame_equal(first.drop(columns="runtime_s"), second.drop(columns="runtime_s"))  # bit for bit
    assert victim.exists()
    assert all(p.stat().st_mtime_ns == t for p, t in survivors.items())
    # another config lands in another folder
    other = exp.figure_config("tiny", [*paths, "seed=1"])
    assert exp.results_store(other).folder != store.folder


@pytest.mark.xdist_group("notebooks")  # one worker runs the kernels, one at a time (conftest.py)
def test_driver_executes_notebook_and_writes_figures(tmp_path, tiny_results, capfd):
    paths = tiny_results.copy_to(tmp_path)  # cached results (computing them from empty: the test above)
    only = ["figures=[coverage_vs_density]", "tables=[grid_ablation,runtime,paper_tables]"]  # the others: own tests
    assert run(["profile=tiny", *paths, *only]) == ["coverage_vs_density", "grid_ablation", "runtime", "paper_tables"]
    assert "without encryption" not in capfd.readouterr().err  # the kernel's stderr reaches the terminal
    fig_dir = tmp_path / "figures"
    ablation = (fig_dir / "grid_ablation.md").read_text()
    assert "| default |" in ablation and "orientation=rotating" in ablation and "nan" not in ablation
    runtime = (fig_dir / "runtime.md").read_text()
    assert "| grid |" in runtime and "| lp |" in runtime and "1.845" in runtime
    table_iii = (fig_dir / "table_III.md").read_text()
    assert "0.5 m (profile tiny)" in table_iii and "| r_max | 3 m |" in table_iii  # from the resolved config
    assert "| t_ev | 1 s (min_density: 1 s, 100 ms, 10 ms) |" in table_iii  # the swept windows too
    for name in ("table_I", "table_II", "table_III"):
        tex = (fig_dir / f"{name}.tex").read_text()
        assert tex.count(r"\\") >= 3 and "°" not in tex and "µ" not in tex and "λ" not in tex
    for suffix in (".pdf", ".png", ".json"):
        assert (fig_dir / f"coverage_vs_density{suffix}").stat().st_size > 1000 or suffix == ".json"
    prov = json.loads((fig_dir / "coverage_vs_density.json").read_text())
    assert prov["profile"] == "tiny" and prov["config_hash"] and "numpy" in prov["packages"]
    executed = json.loads((fig_dir / "executed" / "coverage_vs_density.ipynb").read_text())
    assert executed["metadata"]["kernelspec"]["language"] == "python"
    errors = [o for c in executed["cells"] if c["cell_type"] == "code" for o in c.get("outputs", [])
              if o.get("output_type") == "error"]
    assert not errors
    warned = ["".join(o["text"]) for c in executed["cells"] if c["cell_type"] == "code" for o in c.get("outputs", [])
              if o.get("name") == "stderr" and "Warning" in "".join(o["text"])]
    assert not warned  # e.g. tqdm.auto's "IProgress not found" without ipywidgets
    png = (fig_dir / "coverage_vs_density.png").read_bytes()
    # same config, same pixels: a second run reproduces the PNG byte for byte
    run(["profile=tiny", *paths, *only])
    assert (fig_dir / "coverage_vs_density.png").read_bytes() == png


def test_driver_rejects_bad_config_before_work(paths, tmp_path):
    from aiotlib.errors import ConfigError

    with pytest.raises(ConfigError, match=r"^figure_configs\.coverage_vs_density\.fov_deg=400"):
        run(["profile=tiny", *paths, "figure_configs.coverage_vs_density.fov_deg=[60,400]"])
    with pytest.raises(ConfigError, match="profile.densities"):
        run(["profile=tiny", *paths, "profile.densities=[-1]"])
    with pytest.raises(ConfigError, match="profile.densities has 1e[+]300: 4e[+]302 devices on the 20 m region, more than"):
        run(["profile=tiny", *paths, "profile.densities=[1e300]"])  # was found only by the part, after the others
    assert not (tmp_path / "data").exists()


def test_the_driver_names_a_methods_override_that_the_profile_replaces(paths):
    from aiotlib.experiments import run_figures

    overrides = ["profile=tiny", *paths, "figures=[mu_sensitivity]", "tables=[]", "methods.rl.training_resolution_m=0.25",
                 "methods.lp_rl.init.optimisation_resolution_m=0.5", "methods.rl.mu=2"]
    cfg, _, _ = run_figures.checked_config(overrides)
    notes = run_figures.shadowed_method_notes(cfg, overrides)
    assert notes == [
        "note: methods.rl.training_resolution_m=0.25 is replaced by profile tiny's method_overrides.rl.training_resolution_m=1.0; "
        "to change it, override profile.method_overrides.rl.training_resolution_m=0.25",
        "note: methods.lp_rl.init.optimisation_resolution_m=0.5 is replaced by profile tiny's "
        "method_overrides.lp_rl.init.optimisation_resolution_m=1.0; to change it, override "
        "profile.method_overrides.lp_rl.init.optimisation_resolution_m=0.5",
    ]  # methods.rl.mu: no profile sets it, it takes effect
    fixed, _, _ = run_figures.checked_config(["profile=tiny", "profile.method_overrides.rl.training_resolution_m=0.25"])
    assert fixed.profile.method_overrides.rl.training_resolution_m == 0.25
    assert run_figures.shadowed_method_notes(cfg, ["methods.rl.training_resolution_m=0.25"]) != []
    quick, _, _ = run_figures.checked_config(["profile=quick", "methods.rl.training_resolution_m=0.25"])
    assert run_figures.shadowed_method_notes(quick, ["methods.rl.training_resolution_m=0.25"]) == []  # quick has none


def test_notebook_refuses_a_config_the_driver_did_not_compute(paths):
    from aiotlib.errors import ConfigError

    cfg = exp.figure_config("tiny", paths)
    with pytest.raises(ConfigError, match="parameters differ"):
        exp.load_or_compute(cfg, progress=False, expected_key="0123456789abcdef")


def test_code_version_ignores_presentation_modules(tmp_path):
    """Editing a plot or the claims table keeps cached results; editing the model invalidates them."""
    from aiotlib.config import code_version as cached

    code_version = cached.__wrapped__  # the uncached hash (the library computes it once per process)
    pkg = tmp_path / "pkg"
    for sub in ("model", "experiments", "plotting"):
        (pkg / sub).mkdir(parents=True)
    (pkg / "model" / "energy.py").write_text("x = 1\n")
    (pkg / "plotting" / "__init__.py").write_text("style = 1\n")
    (pkg / "plotting" / "coverage_vs_density.py").write_text("look = 1\n")
    (pkg / "experiments" / "claims.py").write_text("rule = 1\n")
    (pkg / "plotting_helpers.py").write_text("y = 1\n")  # not in the plotting/ package: computing code
    before = code_version(pkg)
    (pkg / "plotting" / "__init__.py").write_text("style = 2\n")
    (pkg / "plotting" / "coverage_vs_density.py").write_text("look = 2\n")
    (pkg / "experiments" / "claims.py").write_text("rule = 2\n")
    assert code_version(pkg) == before
    (pkg / "plotting_helpers.py").write_text("y = 2\n")
    after_helper = code_version(pkg)
    assert after_helper != before
    (pkg / "model" / "energy.py").write_text("x = 2\n")
    assert code_version(pkg) not in (before, after_helper)


CODE = '''"""Module docstring."""
import math


class Model:
    """Class docstring."""

    rate = 0.5  # a comment

    def step(self, x):
        """Eq. (4)."""
        return math.exp(-self.rate * x)  # another comment
'''


@pytest.mark.parametrize("edit", [
    lambda s: s.replace("Eq. (4).", "Eq. (4), in metres.\n\n        More text.\n        "),
    lambda s: s.replace("# a comment", "# a longer comment"),
    lambda s: s.replace('    """Class docstring."""\n', ""),  # a docstring removed
    lambda s: s.replace("return math.exp(-self.rate * x)", "return math.exp(\n            -self.rate * x\n        )"),
    lambda s: s.replace("\n\n\nclass", "\n\n\n\n# a new comment line\n\nclass"),
    lambda s: s.replace("\n", "\r\n"),
])
def test_code_tokens_ignore_comments_docstrings_and_layout(edit):
    from aiotlib.config import code_tokens

    assert code_tokens(edit(CODE)) == code_tokens(CODE)


@pytest.mark.parametrize("edit", [
    lambda s: s.replace("rate = 0.5", "rate = 0.25"),
    lambda s: s.replace("-self.rate * x", "-self.rate / x"),
    lambda s: s.replace("math.exp", "math.expm1"),
    lambda s: s.replace("        return", "        y = 1\n        return"),
    lambda s: s.replace("    rate = 0.5  # a comment\n", "    rate = 0.5  # a comment\n    'a string statement, not a docstring'\n"),
    lambda s: s.replace('"""Eq. (4)."""', 'x = 1; """not the first statement"""'),
])
def test_code_tokens_see_every_other_edit(edit):
    from aiotlib.config import code_tokens

    changed = edit(CODE)
    assert changed != CODE
    assert code_tokens(changed) != code_tokens(CODE)


def test_code_version_ignores_docstrings_not_code(tmp_path):
    """The committed tables stay current when a docstring of the model is corrected."""
    from aiotlib.config import code_version as cached

    code_version = cached.__wrapped__
    pkg = tmp_path / "pkg"
    (pkg / "model").mkdir(parents=True)
    (pkg / "model" / "energy.py").write_text(CODE)
    before = code_version(pkg)
    (pkg / "model" / "energy.py").write_text(CODE.replace("Eq. (4).", "Eq. (5)."))
    assert code_version(pkg) == before
    (pkg / "model" / "energy.py").write_text(CODE.replace("rate = 0.5", "rate = 0.6"))
    assert code_version(pkg) != before


def _presentation_imports(tree: ast.AST, is_presentation) -> list[tuple[int, str | None, str]]:
    """(line, enclosing function or None, module) of every import of a presentation module."""
    def target(name: str) -> bool:
        rel = name.removeprefix("aiotlib").lstrip(".").replace(".", "/")
        return name.startswith("aiotlib") and any(is_presentation(c) for c in (f"{rel}.py", f"{rel}/"))

    found = []

    def visit(node: ast.AST, func: str | None) -> None:
        for child in ast.iter_child_nodes(node):
            inner = child.name if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)) else func
            if isinstance(child, ast.ImportFrom) and child.module:
                names = [child.module, *(f"{child.module}.{a.name}" for a in child.names)]
            elif isinstance(child, ast.Import):
                names = [a.name for a in child.names]
            else:
                names = []
            found.extend([(child.lineno, func, n) for n in names if target(n)][:1])
            visit(child, inner)

    visit(tree, None)
    return found


def test_computing_modules_do_not_import_presentation_code():
    """The code version leaves ``PRESENTATION_MODULES`` out, so no module it hashes may compute with
    them: the only import of one from hashed code is the lazy one in ``save`` (writing a figure)."""
    from aiotlib.config import PACKAGE_DIR, is_presentation_module

    found = {}
    for path in sorted(PACKAGE_DIR.rglob("*.py")):
        rel = path.relative_to(PACKAGE_DIR).as_posix()
        if not is_presentation_module(rel):
            hits = _presentation_imports(ast.parse(path.read_text()), is_presentation_module)
            if hits:
                found[rel] = hits
    assert {rel: [(func, mod) for _, func, mod in hits] for rel, hits in found.items()} == {
        "experiments/common.py": [("save", "aiotlib.plotting")]}
    # the checker itself finds a module-level import and one inside a function
    probe = ast.parse("from aiotlib.plotting import RC\ndef f():\n    from aiotlib.experiments import claims\n")
    assert [(f, m) for _, f, m in _presentation_imports(probe, is_presentation_module)] == [
        (None, "aiotlib.plotting"), ("f", "aiotlib.experiments.claims")]


def test_every_figure_module_plots_from_the_plotting_package():
    """Each figure's ``plot`` is its ``aiotlib.plotting.<FIGURE>.plot`` (presentation code)."""
    import importlib

    from aiotlib.experiments.run_figures import FIGURES

    assert len(FIGURES) == 6
    for name, experiment in FIGURES.items():
        view = importlib.import_module(f"aiotlib.plotting.{name}")
        assert experiment.FIGURE == name and callable(view.plot)
        assert experiment.plot.__qualname__ == "experiment_api.<locals>.bound_plot"


def test_every_notebook_composes_its_config_checked_as_the_driver_does():
    """Each figure's notebook gets its config from ``checked_figure_config`` (parameter kinds and the
    figure's validation), not from an unchecked compose, and names its own experiment module."""
    import json

    from aiotlib.config import REPO_DIR
    from aiotlib.experiments.run_figures import FIGURES

    for name in FIGURES:
        notebook = json.loads((REPO_DIR / "notebooks" / f"{name}.ipynb").read_text(encoding="utf-8"))
        code = "\n".join("".join(c["source"]) for c in notebook["cells"] if c["cell_type"] == "code")
        assert f"from aiotlib.experiments import {name} as experiment" in code, name
        assert "cfg = checked_figure_config(experiment.FIGURE, profile, overrides)" in code, name
        assert "figure_config(profile" not in code.replace("checked_figure_config(", ""), name


def test_overlapping_tick_labels_are_thinned():
    """A log axis with ticks at 16 swept densities (the paper profile's): after thinning no two
    shown labels overlap, the first and last stay, the ticks stay; a second pass changes nothing,
    and a figure without overlaps is left alone."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FixedLocator, NullLocator, StrMethodFormatter

    from aiotlib.plotting import declutter_tick_labels

    sweep = [0.01, 0.025, 0.05, 0.075, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
    fig, axes = plt.subplots(2, 2, sharey=True, figsize=(6, 4))
    for ax in axes.flat:
        ax.plot([0, 1], [0.01, 1])
        ax.set_yscale("log")
        ax.yaxis.set_major_locator(FixedLocator(sweep))
        ax.yaxis.set_major_formatter(StrMethodFormatter("{x:g}"))
        ax.yaxis.set_minor_locator(NullLocator())
    assert declutter_tick_labels(fig) > 0
    fig.canvas.draw()
    labels = [t for t in axes[0][0].get_yticklabels() if t.get_text()]
    texts = [t.get_text() for t in labels]
    assert texts[0] == "0.01" and texts[-1] == "1" and len(axes[0][0].get_yticks()) == len(sweep)
    spans = sorted((t.get_window_extent().y0, t.get_window_extent().y1) for t in labels)
    assert all(b[0] >= a[1] for a, b in zip(spans, spans[1:]))
    assert declutter_tick_labels(fig) == 0
    plt.close(fig)
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    assert declutter_tick_labels(fig) == 0
    plt.close(fig)


def test_each_profile_writes_its_figures_to_its_own_folder():
    """A notebook run alone on another profile must not replace the committed quick figures."""
    from aiotlib.config import compose

    dirs = {p: compose("figures", [f"profile={p}"]).paths.figures_dir for p in ("quick", "paper", "tiny")}
    assert dirs == {"quick": "figures", "paper": "figures/paper", "tiny": "figures/tiny"}
    assert compose("figures", ["profile=tiny", "paths.figures_dir=/elsewhere"]).paths.figures_dir == "/elsewhere"
    # an override of the profile's name (a profile of one's own) gets a folder of its own too
    assert compose("figures", ["profile=tiny", "profile.name=mine"]).paths.figures_dir == "figures/mine"


def test_the_driver_has_a_help_and_asks_for_encrypted_kernels(capsys):
    """``run_figures --help`` lists the figures and tables instead of a Hydra parse error; notebooks
    run on a kernel manager that provisions CurveZMQ keys where the kernelspec supports them (no
    "running over TCP without encryption" warning from ipykernel at each start)."""
    from aiotlib.experiments import run_figures

    assert run_figures.main(["--help"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: python -m aiotlib.experiments.run_figures")
    assert all(name in out for name in [*run_figures.FIGURES, *run_figures.TABLES])
    manager = run_figures.curve_kernel_manager_class()(kernel_name="aiot-coverage")
    assert manager.transport_encryption == "auto"


def test_a_method_without_a_style_gets_its_own_colour():
    """A method a user adds without a METHOD_STYLE entry: labelled with its name, dashed, in a colour
    no listed method uses (matplotlib's first colour is close to the grid's blue), the same one in
    every call; the listed methods keep theirs."""
    import matplotlib

    from aiotlib.plotting import EXTRA_COLOURS, METHOD_STYLE, method_style

    listed = {st["color"] for st in METHOD_STYLE.values()}
    assert not listed & set(EXTRA_COLOURS)
    for name in ("random", "my_method", "x"):
        st = method_style(name)
        assert st["label"] == name and st["linestyle"] == "--" and st["color"] in EXTRA_COLOURS
        assert method_style(name) == st
    assert len({method_style(n)["color"] for n in ("random", "my_method", "x", "annealing", "greedy2")}) > 1
    assert method_style("grid") is METHOD_STYLE["grid"]
    grid_rgb = matplotlib.colors.to_rgb(METHOD_STYLE["grid"]["color"])
    assert all(max(abs(a - b) for a, b in zip(matplotlib.colors.to_rgb(c), grid_rgb)) > 0.15 for c in EXTRA_COLOURS)


def test_figures_are_saved_atomically(tmp_path, monkeypatch):
    """save_figure writes each PDF/PNG through a temporary file: a save that fails part-way leaves
    the previous figure intact and no temporary file; the bytes are those of a direct savefig."""
    import matplotlib.pyplot as plt
    from matplotlib.figure import Figure

    from aiotlib.plotting import atomic_savefig, save_figure

    fig, ax = plt.subplots()
    ax.plot([0, 1], [1, 0])
    direct = tmp_path / "direct.png"
    fig.savefig(direct, metadata={"Software": "x"})
    atomic_savefig(fig, tmp_path / "atomic.png", metadata={"Software": "x"})
    assert (tmp_path / "atomic.png").read_bytes() == direct.read_bytes()
    saved = save_figure(fig, tmp_path / "fig", {"config_hash": "abc"})
    before = {p: p.read_bytes() for p in saved}
    real = Figure.savefig

    def truncated(self, fname, **kwargs):  # writes half a file (or buffer), then the process "dies"
        real(self, fname, **kwargs)
        if hasattr(fname, "truncate"):
            fname.truncate(fname.tell() // 2)
        else:
            data = open(fname, "rb").read()
            open(fname, "wb").write(data[: len(data) // 2])
        raise KeyboardInterrupt("killed while saving")

    monkeypatch.setattr(Figure, "savefig", truncated)
    with pytest.raises(KeyboardInterrupt):
        save_figure(fig, tmp_path / "fig", {"config_hash": "def"})
    assert {p: p.read_bytes() for p in saved} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["atomic.png", "direct.png", "fig.json", "fig.pdf", "fig.png"]
    plt.close(fig)


def test_the_driver_notes_large_lp_relaxations_before_it_computes(monkeypatch, capsys):
    from aiotlib.config import compose
    from aiotlib.experiments import runtime_comparison
    from aiotlib.experiments.run_figures import FIGURES, slow_lp_note

    for profile in ("tiny", "quick", "paper"):  # the paper's 20 m region: about 91,000 non-zeros at most (FoV 180)
        assert slow_lp_note(compose("figures", [f"profile={profile}"]), list(FIGURES)) is None
    note = slow_lp_note(compose("figures", ["scenario.region_m=40"]), ["coverage_vs_density", "runtime_comparison"])
    # FoV 180 deg: 40 x 40 positions x 4 orientations, 56.5 optimisation points per sector: 362,000; the FoV 60 deg
    # runtime figure has the coarse candidate set there (20 x 20 x 6 positions, 18.8 points: 45,000)
    assert "about 362,000 non-zeros in coverage_vs_density:" in note
    assert slow_lp_note(compose("figures", ["profile=tiny", "scenario.region_m=40"]), list(FIGURES)) is None  # 1 m LP grid
    # only figures with an LP: mu_sensitivity draws LP as a reference line (the 1 m lattice at FoV 60 deg: 362,000 too)
    fine = ["scenario.region_m=40", "methods.lp.candidate_spacing_m=1", "methods.lp_rl.init.candidate_spacing_m=1"]
    assert "mu_sensitivity" in slow_lp_note(compose("figures", fine), ["mu_sensitivity"])
    assert slow_lp_note(compose("figures", ["scenario.region_m=40"]), ["mu_sensitivity"]) is None

    class Stop(Exception):
        pass

    def stop(cfg):
        raise Stop

    monkeypatch.setattr(runtime_comparison, "load_or_compute", stop)
    with pytest.raises(Stop):
        run(["figures=[runtime_comparison]", "tables=[]", *fine], execute_notebooks=False)
    assert capsys.readouterr().err.startswith("note: LP relaxations of up to about 362,000 non-zeros in runtime_comparison")


def test_bare_figure_and_table_names_are_lists_and_ctrl_c_is_one_line(monkeypatch, capsys, compiled_code_interrupted):
    """``figures=min_density`` named the letters m, i, n, ... as figures; Ctrl-C printed a traceback."""
    from aiotlib.experiments import run_figures

    assert run_figures.bracket_lists(["figures=min_density", "tables=claims", "figures=[a]", "+tables=a,b", "x=y"]) == [
        "figures=[min_density]", "tables=[claims]", "figures=[a]", "+tables=[a,b]", "x=y"]
    assert run_figures.main(["profile=tiny", "figures=no_such", "tables=[]"]) == 2
    assert "figures=['no_such'] not known" in capsys.readouterr().err
    assert run_figures.main(["profile=tiny", "figures=[claims]", "tables=[]"]) == 2  # a table given as a figure
    assert "(claims: a table, built by make table NAME=claims or tables=[claims])" in capsys.readouterr().err
    assert run_figures.main(["profile=tiny", "figures=[]", "tables=[min_density]"]) == 2
    assert "(min_density: a figure, built by make figure NAME=min_density" in capsys.readouterr().err

    def interrupted(argv, execute_notebooks=True):
        raise KeyboardInterrupt

    monkeypatch.setattr(run_figures, "run", interrupted)
    assert run_figures.main(["profile=tiny"]) == 130
    assert capsys.readouterr().err == "interrupted\n"

    def interrupted_in_compiled_code(argv, execute_notebooks=True):  # numba: a SystemError caused by it
        raise compiled_code_interrupted()

    monkeypatch.setattr(run_figures, "run", interrupted_in_compiled_code)
    assert run_figures.main(["profile=tiny"]) == 130
    assert capsys.readouterr().err == "interrupted\n"


def test_coverage_summary_is_the_monte_carlo_mean_std_and_count_per_scenario_and_method():
    """``coverage_vs_density.summarise``, which the notebook plots, against hand-computed numbers: the
    sample standard deviation over runs, 0 (not NaN) for a single run."""
    df = pd.DataFrame({"fov_deg": [60.0] * 4, "f_max": [0.1] * 4, "density": [0.05] * 4, "n_devices": [20] * 4,
                       "method": ["grid", "grid", "grid", "lp"], "mean_effective_coverage": [0.5, 0.6, 0.7, 0.9]})
    s = exp.summarise(df).set_index("method")
    assert s.loc["grid", "mean"] == pytest.approx(0.6) and s.loc["grid", "std"] == pytest.approx(0.1)
    assert s.loc["grid", "count"] == 3
    assert s.loc["lp", "mean"] == pytest.approx(0.9) and s.loc["lp", "std"] == 0.0 and s.loc["lp", "count"] == 1


def test_a_time_coverage_map_is_read_back_as_rows_y_columns_x():
    from aiotlib.experiments.layouts_time_maps import map_array

    rows = pd.DataFrame({"x_m": [0.5, 1.5, 0.5, 1.5], "y_m": [1.5, 1.5, 0.5, 0.5], "coverage": [3.0, 4.0, 1.0, 2.0]})
    assert map_array(rows.sample(frac=1.0, random_state=0)).tolist() == [[1.0, 2.0], [3.0, 4.0]]
    with pytest.raises(ValueError, match="3 map rows are not a square grid"):
        map_array(rows.iloc[:3])


@pytest.mark.parametrize("override, message", [
    ("tables=[nope]", "tables=['nope'] not known; allowed: ['claims', 'grid_ablation', 'paper_tables', "
                      "'resolution_study', 'runtime']"),
    ("tables=3", "and tables=3 must be lists of names, e.g. figures=[min_density] tables=[]"),
])
def test_the_driver_names_an_unknown_table_or_a_list_that_is_not_one(override, message):
    from aiotlib.errors import ConfigError
    from aiotlib.experiments.run_figures import checked_config

    with pytest.raises(ConfigError) as info:
        checked_config(["profile=tiny", override])
    assert message in str(info.value)


@pytest.mark.xdist_group("notebooks")  # reads the tiny results, computed once on that worker (conftest.py)
@pytest.mark.parametrize("figure", ["coverage_vs_density", "min_density", "layouts_time_maps",
                                    "instantaneous_trace", "mu_sensitivity", "runtime_comparison"])
def test_every_figure_names_every_method_of_its_results(figure, tmp_path, tiny_results):
    """Each figure, plotted in this process from the tiny results, names every method its table holds
    (the paper's four and ours where the figure has them, by the label or short name of
    ``method_style``), in a legend, a panel title or a tick label; so no curve or bar is drawn unnamed."""
    import matplotlib.pyplot as plt
    from matplotlib.text import Text

    from aiotlib.experiments.common import figure_config
    from aiotlib.experiments.run_figures import FIGURES
    from aiotlib.plotting import method_style

    module = FIGURES[figure]
    cfg = figure_config("tiny", [*tiny_results.copy_to(tmp_path), f"figures=[{figure}]"])
    df = module.load_or_compute(cfg, progress=False)
    fig = module.plot(df, cfg)
    try:
        texts = " ".join(" ".join(t.get_text() for t in fig.findobj(Text)).split())  # a title may wrap a label
    finally:
        plt.close(fig)
    methods = set(df.method.unique()) if "method" in df.columns else set()
    assert {"grid", "lp", "rl", "lp_rl"} & methods, sorted(methods)
    unnamed = [m for m in methods
               if method_style(m)["label"] not in texts and method_style(m).get("short", "\0") not in texts]
    assert not unnamed, (figure, unnamed)


# Properties a second manual mutation audit (2026-12-24) found unasserted: each test below fails on
# a plausible bug in the experiments, claims, store, sweep or kernel code that the rest of the suite let through.


def test_coverage_summary_keeps_each_fov_apart():
    """Two FoVs at the same (f_max, density, N, method) are two scenarios (V01: FoV not grouped)."""
    import pandas as pd

    from aiotlib.experiments import coverage_vs_density as exp

    df = pd.DataFrame({"fov_deg": [60.0, 60.0, 360.0, 360.0], "f_max": 0.1, "density": 0.05, "n_devices": 20,
                       "method": "grid", "mean_effective_coverage": [0.2, 0.4, 0.8, 1.0]})
    s = exp.summarise(df).set_index("fov_deg")
    assert len(s) == 2 and s.loc[60.0, "mean"] == pytest.approx(0.3) and s.loc[360.0, "mean"] == pytest.approx(0.9)
    assert (s["count"] == 2).all()


def test_monte_carlo_runs_have_their_own_operation_and_share_training_by_run_mod_training_runs(monkeypatch):
    """The random streams of the module docstring: run r's operation keys are its own (MC02: run %
    training_runs), runs r and r' share a training iff r = r' mod training_runs (MC01: one training per
    run), and the rows come out by run (MC04)."""
    from types import SimpleNamespace

    from omegaconf import OmegaConf

    from aiotlib.experiments import monte_carlo

    calls = []

    def fake(scenario, method, resolution_m, seed, *keys, footprint_cache=None, result_cache=None, method_keys=None):
        calls.append((keys, method_keys))
        return SimpleNamespace(coverage=SimpleNamespace(mean_effective_coverage=0.5), runtime_s=0.0)
    monkeypatch.setattr(monte_carlo, "optimize_and_evaluate", fake)
    profile = SimpleNamespace(mc_runs=5, training_runs=2, resolution_m=0.5)
    rows = monte_carlo.method_rows(OmegaConf.create({"seed": 7}), None, profile, "rl", SimpleNamespace(),
                                   ("fig", 60.0), {"figure": "fig"})
    assert [r["run"] for r in rows] == [0, 1, 2, 3, 4]
    assert len({keys for keys, _ in calls}) == 5  # every run its own phases and harvests
    by_run = {keys[-1]: mkeys for keys, mkeys in calls}
    assert sorted(by_run) == [0, 1, 2, 3, 4]
    for r in range(5):
        for q in range(5):
            assert (by_run[r] == by_run[q]) == (r % 2 == q % 2)


def test_results_key_follows_the_scenario_and_every_method_a_figure_runs():
    """Every figure's key changes with the scenario (CO1: scenario left out of the section), and the
    mu figure's with a reference method's settings (CO2: only the figure's ``methods`` hashed)."""
    from aiotlib.experiments.common import figure_config
    from aiotlib.experiments.run_figures import FIGURES

    base = figure_config("tiny", ["paths.data_dir=/nonexistent"])
    eta = figure_config("tiny", ["paths.data_dir=/nonexistent", "scenario.eta_per_m=0.9"])
    lp = figure_config("tiny", ["paths.data_dir=/nonexistent", "methods.lp.k_avg_fraction=0.9"])
    for name, module in FIGURES.items():
        assert module.results_store(eta).key != module.results_store(base).key, name
    mu = FIGURES["mu_sensitivity"]
    assert "lp" in mu._fig(base).references
    assert mu.results_store(lp).key != mu.results_store(base).key


def test_table_iii_shows_the_figures_fovs_and_the_monte_carlo_runs():
    """Table III lists the FoVs the coverage figure sweeps (P02: the scenario's one FoV) and
    profile.mc_runs (P03: training_runs)."""
    from aiotlib.experiments.common import figure_config
    from aiotlib.experiments.paper_tables import table_iii_rows

    cfg = figure_config("tiny", ["figure_configs.coverage_vs_density.fov_deg=[60,180,360]"])
    assert (int(cfg.profile.mc_runs), int(cfg.profile.training_runs)) == (2, 1)
    rows = dict(table_iii_rows(cfg))
    assert rows["FoV"] == "60\u00b0, 180\u00b0, 360\u00b0"
    assert rows["Monte Carlo runs"] == "2"


# Properties a third manual mutation audit (2026-12-24) found unasserted: deployment files, seeds and
# streams, optimize and evaluate, config bounds, code_tokens, eq. (5) and the phase modes.


def small_grid_problem(*extra):
    """The grid method on a 4 m region with 4 devices, one window of 100 TTIs per 0.1 s, 1 s horizon."""
    from aiotlib.config import compose, method_from, scenario_from

    cfg = compose("optimize", ["method=grid", "scenario.region_m=4", "scenario.n_devices=4", "scenario.fov_deg=90",
                               "scenario.r_max_m=1.5", "scenario.harvest_probability=0.5", "scenario.f_max=0.5",
                               "scenario.t_ev_s=0.1", "scenario.horizon_s=1", *extra])
    scenario = scenario_from(cfg.scenario)
    return scenario, method_from(cfg.method, scenario.region_m)


def test_operation_randomness_follows_keys_not_method_keys():
    """optimize_and_evaluate: the operation (phases, harvests) draws from derive_rng(seed, *keys,
    "operation"); runs sharing a training (method_keys) still get their own operation, and the
    method's phase mode is the one operated."""
    import copy

    from aiotlib.experiments.optimize import optimize_and_evaluate
    from aiotlib.model.operation import simulate_counts
    from aiotlib.rng import derive_rng

    for phase in ("random", "aligned"):
        scenario, method = small_grid_problem(f"method.phase={phase}")
        a = optimize_and_evaluate(scenario, method, 0.5, 0, "run", 0, method_keys=("training", 0))
        b = optimize_and_evaluate(scenario, method, 0.5, 0, "run", 1, method_keys=("training", 0))
        np.testing.assert_array_equal(a.deployment.x_m, b.deployment.x_m)  # one training, shared
        assert not np.array_equal(a.deployment.activity_counts, b.deployment.activity_counts)
        dep = copy.copy(a.deployment)
        dep.activity_counts = None
        expected = simulate_counts(dep, derive_rng(0, "run", 0, "operation"), phase_mode=phase)
        np.testing.assert_array_equal(a.deployment.activity_counts, expected)


def test_a_footprint_cache_shared_across_resolutions_changes_no_number():
    from aiotlib.experiments.optimize import optimize_and_evaluate

    scenario, method = small_grid_problem()
    cache = {}
    coarse = optimize_and_evaluate(scenario, method, 0.5, 0, "run", 0, footprint_cache=cache)
    fine = optimize_and_evaluate(scenario, method, 0.25, 0, "run", 0, footprint_cache=cache)
    for h, got in ((0.5, coarse), (0.25, fine)):
        alone = optimize_and_evaluate(scenario, method, h, 0, "run", 0)
        np.testing.assert_array_equal(got.coverage.window_effective_coverage, alone.coverage.window_effective_coverage)
    assert coarse.coverage.mean_effective_coverage != fine.coverage.mean_effective_coverage  # two grids really used


def test_code_tokens_see_a_change_of_indentation():
    """Moving a statement out of its block changes what the code computes, and the tokens."""
    from aiotlib.config import code_tokens

    inside = "def f(x):\n    if x:\n        y = 1\n        return y\n    return 0\n"
    outside = "def f(x):\n    if x:\n        y = 1\n    return y\n    return 0\n"
    assert code_tokens(outside) != code_tokens(inside)


def test_code_tokens_ignore_the_docstring_of_an_async_function():
    from aiotlib.config import code_tokens

    code = 'async def f(x):\n    """Docstring."""\n    return x\n'
    assert code_tokens(code.replace("Docstring.", "Another docstring.")) == code_tokens(code)
    assert code_tokens(code.replace("return x", "return -x")) != code_tokens(code)
