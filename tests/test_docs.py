"""The documentation's links and section references resolve on a fresh clone.

A link to a missing file or heading, or a docstring that sends the reader to a README section that
was renamed, is what a new user meets first; these tests read the committed Markdown, notebooks,
configs and sources and check each such pointer. The README's summary numbers (the claim counts and
the speed table of "At a glance") are checked against the committed pages and records they quote.
"""

import json
import re
from pathlib import Path

import pytest

from aiotlib.config import REPO_DIR


def github_slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading: lower case, punctuation dropped, spaces to hyphens."""
    text = heading.strip().lower().replace("`", "")
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def markdown_parts(path: Path) -> tuple[list[str], set[str], list[str]]:
    """Headings, their anchors (repeats numbered as GitHub does) and link targets, outside code blocks."""
    headings, links, in_code = [], [], False
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.lstrip().startswith("```"):
            in_code = not in_code
            continue
        if in_code:
            continue
        heading = re.match(r"^#{1,6} (.+)$", line)
        if heading:
            headings.append(heading.group(1))
        links += re.findall(r"\]\(([^)\s]+)\)", line)
    seen: dict[str, int] = {}
    anchors = set()
    for h in headings:
        slug = github_slug(h)
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        anchors.add(slug if n == 0 else f"{slug}-{n}")
    return headings, anchors, links


def test_github_slug_of_this_readmes_kinds_of_heading():
    assert github_slug("RL and LP+RL") == "rl-and-lprl"
    assert github_slug("Committed results (the paper profile)") == "committed-results-the-paper-profile"
    assert github_slug("Layout: model → methods → experiments → notebooks") == "layout-model--methods--experiments--notebooks"
    assert github_slug("A decay-aware upper bound (`decay_bound` in the figures)") == \
        "a-decay-aware-upper-bound-decay_bound-in-the-figures"


MARKDOWN = [REPO_DIR / "README.md", REPO_DIR / "BENCHMARKS.md", *sorted((REPO_DIR / "figures").rglob("*.md"))]


@pytest.mark.parametrize("path", MARKDOWN, ids=lambda p: str(p.relative_to(REPO_DIR)))
def test_relative_links_reach_a_file_and_heading(path):
    _, anchors, links = markdown_parts(path)
    broken = []
    for link in links:
        if re.match(r"^[a-z][a-z0-9+.-]*:", link):  # https:, mailto:: not checked offline
            continue
        target, _, anchor = link.partition("#")
        file = path.parent / target if target else path
        if not file.exists():
            broken.append(f"{link}: no file {file.relative_to(REPO_DIR)}")
        elif anchor and file.suffix == ".md" and anchor not in (anchors if file == path else markdown_parts(file)[1]):
            broken.append(f"{link}: no heading with anchor #{anchor}")
    assert not broken, broken


def test_the_check_finds_a_broken_link(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("# Title\n\n## Two words\n\n[ok](#two-words) [gone](#three) [file](missing.md)\n"
                    "```\n[in code](#not-checked)\n```\n", encoding="utf-8")
    headings, anchors, links = markdown_parts(page)
    assert headings == ["Title", "Two words"] and anchors == {"title", "two-words"}
    assert links == ["#two-words", "#three", "missing.md"]


def notebook_text(path: Path, cell_types: tuple[str, ...] = ("markdown", "code")) -> str:
    """The sources of a notebook's cells of the given types, one after the other."""
    cells = json.loads(path.read_text(encoding="utf-8"))["cells"]
    return "\n".join("".join(c["source"]) for c in cells if c["cell_type"] in cell_types)


def referring_texts() -> dict[str, str]:
    """Sources, configs, notebooks (their cells) and the Makefile: the places that cite README sections."""
    texts = {}
    for pattern in ("aiotlib/**/*.py", "conf/**/*.yaml", "tests/*.py", "Makefile", "*.md"):
        for p in REPO_DIR.glob(pattern):
            texts[str(p.relative_to(REPO_DIR))] = p.read_text(encoding="utf-8")
    for p in (REPO_DIR / "notebooks").glob("*.ipynb"):
        texts[str(p.relative_to(REPO_DIR))] = notebook_text(p)
    return texts


def test_readme_sections_named_elsewhere_exist():
    """``README "Name"`` in a docstring, comment, config or notebook names a README heading (or the
    start of one) or a bold paragraph title of the README."""
    readme = (REPO_DIR / "README.md").read_text(encoding="utf-8")
    headings = markdown_parts(REPO_DIR / "README.md")[0]
    bold = re.findall(r"\*\*([^*]+)\*\*", readme)
    missing = []
    cited = 0
    for name, text in referring_texts().items():
        if name == "tests/test_docs.py":
            continue
        for section in re.findall(r'README[,:]? "([^"]+)"', text):
            cited += 1
            if not any(h.startswith(section) for h in headings) and not any(b.startswith(section) for b in bold):
                missing.append(f"{name}: README \"{section}\"")
    assert cited >= 10  # the project cites its README this way; a pattern that matched nothing would pass vacuously
    assert not missing, missing


_ABSENT = object()


def has_key(cfg, dotted: str) -> bool:
    """Whether ``a.b.c`` is a key of a composed config (its value may be null)."""
    from omegaconf import OmegaConf

    return OmegaConf.select(cfg, dotted, default=_ABSENT) is not _ABSENT


CONFIG_GROUPS = r"(?:method|scenario|profile|methods|figure_configs|table_configs|paths)"


def unknown_config_keys(keys: set[str]) -> list[str]:
    """The keys of ``keys`` (dotted, from the top of a composed config) that no config has."""
    from aiotlib.config import compose

    figures = compose("figures", [])
    optimize = {m: compose("optimize", [f"method={m}"]) for m in figures.methods}
    unknown = []
    for key in sorted(keys):
        if key.startswith(("methods.", "figure_configs.", "table_configs.", "paths.")):
            known = has_key(figures, key)
        elif key.startswith("method."):  # the key of one method at least
            known = any(has_key(cfg, key) for cfg in optimize.values())
        else:
            known = has_key(figures, key) or has_key(optimize["grid"], key)
        if not known:
            unknown.append(key)
    return unknown


def test_config_keys_in_the_readme_exist():
    """Every ``method.*``, ``scenario.*``, ``profile.*``, ``methods.<m>.*``, ``figure_configs.<f>.*``,
    ``table_configs.<t>.*`` and ``paths.*`` key the README shows, in an override or in the text, is a
    key of the config it belongs to (so a reader's copy of it composes rather than failing on a
    renamed key)."""
    readme = (REPO_DIR / "README.md").read_text(encoding="utf-8")
    keys = set(re.findall(rf"(?<![\w.+])({CONFIG_GROUPS}\.[a-z_][\w.]*)=", readme))  # overrides in commands
    keys |= set(re.findall(rf"`({CONFIG_GROUPS}\.[a-z_][\w.]*[a-z0-9_])", readme))  # keys named in the text
    assert len(keys) >= 25  # the README shows many; a pattern that matched none would pass vacuously
    unknown = unknown_config_keys(keys)
    assert not unknown, unknown


def test_config_keys_named_by_the_library_exist():
    """The keys that the library's messages, docstrings and comments name (an error says
    ``method.training_resolution_m=...``), those of the configs' comments and those of the notebooks'
    text are keys of the configs: an error never sends the user to a setting that does not exist.
    Code (``scenario.sensor``, ``f"{method.name}"``) is not text and is left out."""
    import io
    import tokenize

    pattern = rf"(?<![\w.+{{])({CONFIG_GROUPS}\.[a-z_][\w.]*[a-z0-9_])"
    keys: set[str] = set()
    for p in (REPO_DIR / "aiotlib").rglob("*.py"):
        for tok in tokenize.generate_tokens(io.StringIO(p.read_text(encoding="utf-8")).readline):
            if tok.type in (tokenize.STRING, tokenize.COMMENT):
                keys |= set(re.findall(pattern, tok.string))
    assert len(keys) >= 40
    for p in (REPO_DIR / "conf").rglob("*.yaml"):
        for line in p.read_text(encoding="utf-8").splitlines():
            if "#" in line:
                keys |= set(re.findall(pattern, line[line.index("#"):]))
    for p in (REPO_DIR / "notebooks").glob("*.ipynb"):
        keys |= set(re.findall(pattern, notebook_text(p, ("markdown",))))
    unknown = unknown_config_keys(keys)
    assert not unknown, unknown


def test_make_targets_in_the_readme_exist():
    makefile = (REPO_DIR / "Makefile").read_text(encoding="utf-8")
    targets = set(re.findall(r"^([a-z][\w-]*):", makefile, re.M))
    readme = (REPO_DIR / "README.md").read_text(encoding="utf-8")
    named = set(re.findall(r"`make ([a-z][\w-]*)", readme)) | set(re.findall(r"^\s*make ([a-z][\w-]*)", readme, re.M))
    assert {"figures", "test", "bench"} <= named
    assert not named - targets, sorted(named - targets)


def test_paths_in_the_readme_exist_or_are_generated():
    """A repository path the README names in code (`conf/method/lp.yaml`, `tests/conftest.py`) is in
    the checkout, or is one of the outputs that git ignores (`figures/tiny/`, `data/hydra/`)."""
    import shutil
    import subprocess

    readme = (REPO_DIR / "README.md").read_text(encoding="utf-8")
    named = set(re.findall(r"`((?:aiotlib|conf|notebooks|tests|data|figures|\.ci)/[\w./-]*)`", readme))
    assert len(named) >= 30
    absent = sorted(p for p in named if not (REPO_DIR / p).exists())
    if absent and (shutil.which("git") is None or not (REPO_DIR / ".git").exists()):
        pytest.skip("not a git checkout: cannot tell generated outputs from missing files")
    missing = [p for p in absent
               if subprocess.run(["git", "check-ignore", "-q", p], cwd=REPO_DIR).returncode != 0]
    assert not missing, missing


def readme_section(title: str) -> str:
    """The README's text from the heading ``## title`` to the next heading of that level."""
    readme = (REPO_DIR / "README.md").read_text(encoding="utf-8")
    match = re.search(rf"^## {re.escape(title)}\n(.*?)(?=^## )", readme, re.M | re.S)
    assert match, f"README has no section {title!r}"
    return match.group(1)


def claims_summary(path: Path) -> tuple[int, int, int]:
    """``(reproduced, not reproduced, not comparable)`` from a claims page's "Summary:" line."""
    line = re.search(r"^Summary: (\d+) reproduced, (\d+) not reproduced, (\d+) not comparable$",
                     path.read_text(encoding="utf-8"), re.M)
    assert line, path
    return tuple(int(g) for g in line.groups())


@pytest.mark.parametrize("lead, page", [("**Headline results**", "figures/claims.md"),
                                        ("**Paper profile**", "figures/paper/claims.md")])
def test_readme_claim_counts_are_the_committed_claims_pages(lead, page):
    """The verdict counts the README's "At a glance" quotes for each profile are those of the
    committed claims page, so a regenerated page cannot leave the README's summary behind."""
    text = readme_section("At a glance")
    assert lead in text, lead
    paragraph = text.split(lead, 1)[1].split("\n\n", 1)[0]
    counts = re.search(r"(\d+)\s+(?:claims\s+)?reproduced,\s+(\d+)\s+not\s+reproduced,\s+(\d+)\s+not\s+comparable",
                       paragraph)
    assert counts, paragraph
    assert tuple(int(g) for g in counts.groups()) == claims_summary(REPO_DIR / page)


#: The rows of the README's speed table ("At a glance") and the methods rows of ``BENCHMARKS.json`` they quote.
SPEED_ROWS = {
    "grid": "grid",
    "LP": "lp",
    "LP, the former candidate set": "lp, 1 m lattice, 30° step (the former defaults)",
    "RL": "rl",
    "LP+RL": "lp_rl",
    "LP+RL from the former LP": "lp_rl, its LP on the 1 m lattice, 30° step (the former defaults)",
    "decay-aware greedy (ours)": "decay_greedy",
}


def shown_as(value: float, text: str) -> bool:
    """Whether ``text`` (a number as the README prints it, e.g. ``1.01`` or ``431``) is ``value``
    rounded to the digits ``text`` shows."""
    decimals = len(text.split(".")[1]) if "." in text else 0
    return f"{value:.{decimals}f}" == text


def test_readme_speed_table_is_the_committed_benchmarks():
    """Each row of the README's speed table ("At a glance") gives the committed ``BENCHMARKS.json``'s
    median time, ratio to the paper and mean coverage, to the digits it shows; a new ``make bench``
    then fails this test until the README quotes it."""
    records = {row["method"]: row for row in json.loads((REPO_DIR / "BENCHMARKS.json").read_text())["methods"]}
    text = readme_section("At a glance").split("**Speed**", 1)[1]
    rows = re.findall(r"^\| ([^|]+?) \| ([^|]+) \| ([^|]+) \| ([^|]+) \| ([^|]+) \|$", text, re.M)
    table = {re.sub(r" \((an option|the defaults until).*\)$", "", label): cells for label, *cells in rows
             if label not in ("method", "---")}
    assert set(table) == set(SPEED_ROWS), sorted(table)
    for label, (ours, paper, ratio, coverage) in table.items():
        record = records[SPEED_ROWS[label]]
        stale = f"README's speed table, row {label!r}: update it from BENCHMARKS.json's {SPEED_ROWS[label]!r}"
        assert shown_as(record["median_s"], re.match(r"([\d.]+) s", ours).group(1)), (stale, ours, record["median_s"])
        assert shown_as(record["coverage_mean"], coverage.strip()), (stale, coverage, record["coverage_mean"])
        if record.get("paper_s") is None:
            assert paper == ratio == "—", stale
            continue
        assert shown_as(record["paper_s"], re.match(r"([\d.]+) s", paper).group(1)), (stale, paper, record["paper_s"])
        assert shown_as(record["speedup_vs_paper"], ratio.strip("*").rstrip("×")), (stale, ratio,
                                                                                     record["speedup_vs_paper"])
