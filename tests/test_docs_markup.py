"""What the docs build does not catch: a Markdown table without its header row renders
as raw ``|`` text (``mkdocs --strict`` says nothing), and a docstring's Sphinx role
(``:mod:`…```) reaches the API pages and the JSON Schema's tooltips as raw text."""

from __future__ import annotations

import importlib.util
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from swarmphys.spec.schema import plain_markdown, scenario_json_schema

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
ROLE = re.compile(r":(?:mod|data|func|class|meth|attr|exc|obj):`")
_FENCE = re.compile(r"^(```|~~~).*?^\1[^\n]*$", re.M | re.S)
_DELIMITER = re.compile(r"^\|?\s*:?-+:?\s*(\|\s*:?-+:?\s*)*\|?\s*$")


def tables(text: str) -> list[tuple[int, list[str]]]:
    """(first line number, lines) of each block of table lines (starting with ``|``,
    after a blank line: a ``|`` inside a paragraph is text), outside fenced code."""
    text = _FENCE.sub(lambda m: "\n" * m.group(0).count("\n"), text)
    out, run, start, previous = [], [], 0, ""
    for n, line in enumerate(text.splitlines() + [""], 1):
        if line.startswith("|") and (run or not previous.strip()):
            if not run:
                start = n
            run.append(line)
        elif run:
            out.append((start, run))
            run = []
        previous = line
    return out


def headless(text: str) -> list[int]:
    """Lines where a table starts without a header row (a row, then a delimiter row)."""
    return [start for start, rows in tables(text)
            if len(rows) < 2 or not _DELIMITER.match(rows[1]) or _DELIMITER.match(rows[0])]


def test_the_table_checker_sees_a_table_without_its_header():
    good = "text\n\n| key | meaning |\n|---|---|\n| `a` | b |\n"
    lost = "text\n\n| `name` | `group<k>` | the group's name |\n| `target` | t | u |\n"
    fenced = "```\n| not | a table |\n```\n"
    assert headless(good) == [] and headless(fenced) == []
    assert headless(lost) == [3]
    assert headless("|---|---|\n| a | b |\n") == [1]
    assert headless("a paragraph whose line\n|breaks| at a bar\n") == []


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_table_has_a_header_row(page):
    text = page.read_text(encoding="utf-8")
    assert not headless(text), f"{page.relative_to(ROOT)}: tables without a header row " \
                               f"at lines {headless(text)}"


def test_tables_are_found_at_all():
    text = (ROOT / "docs/reference/scenario-format.md").read_text(encoding="utf-8")
    assert len(tables(text)) >= 15


def test_roles_become_code_spans():
    assert plain_markdown("see :mod:`swarmphys.core.physics.contacts`; :class:`~swarmphys.envs.A`, "
                          ":meth:`step`, :func:`the fit <a.fit>`") == \
        "see `swarmphys.core.physics.contacts`; `A`, `step`, `the fit`"


def test_no_raw_role_in_the_json_schema():
    text = json.dumps(scenario_json_schema())
    assert ":mod:" not in text and not ROLE.search(text)
    shipped = json.loads((ROOT / "docs/scenario.schema.json").read_text(encoding="utf-8"))
    assert not ROLE.search(json.dumps(shipped))
    # the descriptions are there, only their markup changed
    assert "swarmphys.core.physics.contacts" in text


@pytest.mark.slow  # the mkdocs build, as the tier's rule says (12 s at load 7)
@pytest.mark.skipif(importlib.util.find_spec("mkdocs") is None
                    or importlib.util.find_spec("mkdocstrings_handlers") is None,
                    reason="mkdocs and mkdocstrings not installed (pip install -e '.[docs]')")
def test_no_raw_role_or_private_parameter_in_the_built_pages(tmp_path):
    site = tmp_path / "site"
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--site-dir", str(site)],
                          cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
    pages = sorted(site.rglob("*.html"))
    assert len(pages) >= 15
    raw = [f"{p.relative_to(site)}: {m.group(0)}" for p in pages
           for m in ROLE.finditer(p.read_text(encoding="utf-8"))]
    assert not raw, raw
    api = (site / "reference" / "api" / "index.html").read_text(encoding="utf-8")
    assert "register_behavior" in api and "_trusted" not in api
    assert "swarmphys.core.physics.contacts" in api  # the role's text is kept
