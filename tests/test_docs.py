"""The project documents itself: what users read cites only the article and the repository's own files.

Checked over src/, docs/, examples/ and README.md:

- no citation of a file outside the repository (the maintainers' working notes, absolute paths of
  a developer's machine) and no talk of tracker issues, which a user cannot follow;
- every ``docs/<page>.md`` named exists, and every ``docs/<page>.md, 'Heading'`` reference names a
  heading of that page;
- every relative Markdown link of README.md and docs/*.md resolves to a file inside the repository
  (and its ``#anchor`` to a heading there), and every script the docs run exists;
- the first-principles estimate printed in docs/cs1.md is what docs/facts/cs1_first_principles.py
  computes.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: Text files a user reads (code, docstrings, CLI help, report text, docs, examples).
TEXT_SUFFIXES = {".py", ".md", ".toml", ".txt", ".html", ".json", ".yaml", ".yml", ".cfg", ".ini", ".csv"}

#: Citations that point outside the repository, or to issues. (regex, what it is)
FORBIDDEN = [
    (re.compile(r"DESIGN\.md|DESIGN\s*§|\bDESIGN\s+\d"), "the working notes DESIGN.md"),
    (re.compile(r"STYLE\.md"), "the working notes STYLE.md"),
    (re.compile(r"\.\./shared|/work/|_notes/"), "a path outside the repository"),
    (re.compile(r"\bthe\s+issue\b", re.IGNORECASE), "'the issue'"),
    (re.compile(r"\bissue(?:'s|’s)", re.IGNORECASE), "'issue's'"),
    (re.compile(r"\bissues?\s*#?\d+", re.IGNORECASE), "an issue number"),
]

#: ``docs/<page>.md`` (optionally ``, 'Heading'``, also across a line break or a ``#:`` comment continuation).
DOC_REFERENCE = re.compile(r"docs/([\w./-]+?\.md)(?:,?(?:\s|#:?)*'([^'\n]+)')?")

#: Markdown inline links ``[text](target)``.
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")


def _files(*tops: str) -> list[Path]:
    out: list[Path] = []
    for top in tops:
        path = ROOT / top
        if path.is_file():
            out.append(path)
        elif path.is_dir():
            out.extend(
                p
                for p in sorted(path.rglob("*"))
                if p.is_file() and p.suffix in TEXT_SUFFIXES and "__pycache__" not in p.parts
            )
    return out


def _read(path: Path) -> str:
    return path.read_text(encoding="utf-8")


def _rel(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


def _line(text: str, offset: int) -> int:
    return text.count("\n", 0, offset) + 1


def _slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"[`*_]", "", heading.strip().lower())
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def _headings(page: Path) -> list[str]:
    """The ATX headings of a Markdown page (outside fenced code blocks), without the leading #'s."""
    out, fenced = [], False
    for line in _read(page).splitlines():
        if line.lstrip().startswith("```"):
            fenced = not fenced
        elif not fenced and (m := re.match(r"#{1,6}\s+(.+?)\s*#*\s*$", line)):
            out.append(m.group(1))
    return out


def test_scanned_files_exist() -> None:
    """The scan below must see the package, the docs and the README (or it would pass vacuously)."""
    names = {_rel(p) for p in _files("src", "docs", "examples", "README.md")}
    for expected in ("README.md", "src/gpff/__init__.py", "docs/method.md", "docs/cs1.md", "docs/index.md"):
        assert expected in names


def test_no_citation_outside_the_repository() -> None:
    found = []
    for path in _files("src", "docs", "examples", "README.md", "benchmarks", "clients", "scripts", ".ci"):
        text = _read(path)
        for pattern, what in FORBIDDEN:
            for m in pattern.finditer(text):
                found.append(f"{_rel(path)}:{_line(text, m.start())}: {what}: {m.group(0)!r}")
    assert not found, "cite the article's sections/equations or the repository's docs/ pages instead of:\n" + "\n".join(
        found
    )


def test_forbidden_patterns_catch_what_they_should() -> None:
    """The patterns themselves: each bad phrase is caught, the harmless look-alikes are not."""
    bad = [
        "see DESIGN.md §4",
        "(DESIGN §1.5)",
        "../shared/notes",
        "as the issue asks",
        "The issue's estimate",
        "issue 3",
        "STYLE.md",
        "/work/main/x",
    ]
    good = ["the design of experiments", "warnings it issues become lines", "an issue-free run", "docs/method.md"]
    for text in bad:
        assert any(p.search(text) for p, _ in FORBIDDEN), text
    for text in good:
        assert not any(p.search(text) for p, _ in FORBIDDEN), text


def test_docs_pages_named_in_the_code_exist_with_their_headings() -> None:
    problems, seen = [], 0
    for path in _files("src", "docs", "examples", "README.md"):
        text = _read(path)
        for m in DOC_REFERENCE.finditer(text):
            seen += 1
            page, heading = ROOT / "docs" / m.group(1), m.group(2)
            where = f"{_rel(path)}:{_line(text, m.start())}"
            if not page.is_file():
                problems.append(f"{where}: docs/{m.group(1)} does not exist")
            elif heading is not None and heading not in _headings(page):
                problems.append(f"{where}: docs/{m.group(1)} has no heading {heading!r} (headings: {_headings(page)})")
    assert seen > 0, "no docs/ reference found at all: the pattern no longer matches the code"
    assert not problems, "\n".join(problems)


def test_method_page_has_the_sections_the_code_cites() -> None:
    """The docstrings point to these headings; they are the page's contract."""
    headings = _headings(ROOT / "docs" / "method.md")
    for name in (
        "Conventions",
        "Feedforward parameterisation",
        "ILCBF",
        "GP interpolation",
        "Kernels",
        "Experiment design",
        "Campaigns",
        "Numerical facts",
    ):
        assert name in headings, name


@pytest.mark.parametrize("page", ["README.md", *sorted(_rel(p) for p in (ROOT / "docs").glob("*.md"))])
def test_markdown_links_resolve_inside_the_repository(page: str) -> None:
    source = ROOT / page
    problems = []
    text = _read(source)
    for m in LINK.finditer(text):
        target = m.group(1)
        if re.match(r"[a-z][a-z0-9+.-]*:", target):  # https:, mailto: …: not a file of the repository
            continue
        file_part, _, anchor = target.partition("#")
        resolved = (source.parent / file_part).resolve() if file_part else source
        where = f"{page}:{_line(text, m.start())}: ({target})"
        if ROOT != resolved and ROOT not in resolved.parents:
            problems.append(f"{where} points outside the repository")
        elif not resolved.exists():
            problems.append(f"{where}: {_rel(resolved)} does not exist")
        elif anchor and resolved.suffix == ".md" and anchor not in {_slug(h) for h in _headings(resolved)}:
            problems.append(f"{where}: no heading with anchor #{anchor} in {_rel(resolved)}")
    assert not problems, "\n".join(problems)


def test_commands_named_in_the_docs_exist() -> None:
    """Every ``python <script>.py`` the docs quote a number from is a file of the repository."""
    named = []
    for page in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        text = _read(page)
        named += [(page, m.group(1)) for m in re.finditer(r"python\s+([\w./-]+\.py)", text)]
    assert named, "no script named in the docs"
    missing = [f"{_rel(page)}: {script}" for page, script in named if not (ROOT / script).is_file()]
    assert not missing, "\n".join(missing)


def test_readme_links_the_documentation() -> None:
    targets = {m.group(1).partition("#")[0] for m in LINK.finditer(_read(ROOT / "README.md"))}
    for page in ("docs/index.md", "docs/method.md", "docs/campaigns.md", "docs/cs1.md"):
        assert page in targets, page


def test_slug_matches_githubs_anchors() -> None:
    assert _slug("Feedforward parameterisation") == "feedforward-parameterisation"
    assert _slug("GP interpolation") == "gp-interpolation"
    assert _slug("An independent first-principles estimate") == "an-independent-first-principles-estimate"
    assert _slug("`metrics.json` keys") == "metricsjson-keys"


def test_first_principles_estimate_in_cs1_page_is_what_the_script_prints() -> None:
    """docs/cs1.md quotes the script's table; rerun it (an independent model, a few seconds)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src") + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run(
        [sys.executable, str(ROOT / "docs" / "facts" / "cs1_first_principles.py")],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    rows = [line for line in proc.stdout.splitlines() if re.match(r"\s*[-+]?\d+\s+\d", line)]
    assert len(rows) == 4, proc.stdout  # −250, −220, +250 mm and the quasi-static −250 mm
    page = _read(ROOT / "docs" / "cs1.md")
    for row in rows:
        assert row in page, f"docs/cs1.md does not show the script's row {row!r}"
    factors = [float(v) for v in rows[0].split()[2:5]]  # −250 mm: fixed point, 7 trials, optimum
    assert factors[0] < factors[1] < factors[2]  # the bias costs: fixed point < transient < optimum
