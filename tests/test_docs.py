"""The docs stay true to the repository: every relative link leads to a file, and the
reference pages name every command option, report field, event column and trajectory
array the code has. (``mkdocs build --strict`` in .ci/run checks links between pages,
their anchors and the API reference; these checks also cover README.md and need no
mkdocs.)"""

from __future__ import annotations

import csv
import importlib.util
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from swarmphys.cli import build_parser, main

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
PAGES = sorted(DOCS.rglob("*.md"))

_FENCE = re.compile(r"^(```|~~~).*?^\1[^\n]*$", re.M | re.S)
_INDENTED = re.compile(r"(?:^|\n\n)((?:(?: {4}|\t)[^\n]*(?:\n|$)|[ \t]*\n)+)")
_CODE_SPAN = re.compile(r"(`+)(?:(?!\1).)+?\1", re.S)
_INLINE = re.compile(r"!?\[(?:[^\[\]]|\[[^\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
_DEFINITION = re.compile(r"^ {0,3}\[[^\]]+\]:\s*<?(\S+?)>?(?:\s|$)", re.M)


def relative_links(text: str) -> list[str]:
    """The relative link and image targets of a Markdown text, anchors cut off, outside
    code blocks and code spans (URLs, mail addresses and same-page anchors left out)."""
    text = _FENCE.sub("", text)
    text = _INDENTED.sub("\n\n", text)
    text = _CODE_SPAN.sub("", text)
    out = []
    for target in _INLINE.findall(text) + _DEFINITION.findall(text):
        if re.match(r"[a-z][a-z0-9+.-]*:", target, re.I) or target.startswith("#"):
            continue
        out.append(target.split("#", 1)[0])
    return out


def test_link_finder_reads_markdown_as_markdown():
    text = (
        "See [the guide](guide/a.md#top) and ![a plot](../assets/p.png \"title\").\n"
        "[web](https://example.org) [mail](mailto:a@b.c) [here](#section) "
        "[api][swarmphys.Simulation] `[not](code.md)`\n\n"
        "```\n[fenced](fenced.md)\n```\n\n"
        "    [indented](indented.md)\n\n"
        "[ref]: notes/b.md\n"
    )
    assert relative_links(text) == ["guide/a.md", "../assets/p.png", "notes/b.md"]


@pytest.mark.parametrize("page", [ROOT / "README.md", *PAGES],
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_leads_to_a_file(page):
    broken = [t for t in relative_links(page.read_text(encoding="utf-8"))
              if not (page.parent / t).exists()]
    assert not broken, f"{page.relative_to(ROOT)}: links to missing files: {broken}"


def test_links_are_found_at_all():
    # a finder that found nothing would pass every page above
    assert len(relative_links((ROOT / "README.md").read_text(encoding="utf-8"))) >= 20
    assert len(relative_links((DOCS / "index.md").read_text(encoding="utf-8"))) >= 12


def _nav_pages(node):
    if isinstance(node, str):
        yield node
    elif isinstance(node, list):
        for item in node:
            yield from _nav_pages(item)
    elif isinstance(node, dict):
        for item in node.values():
            yield from _nav_pages(item)


def test_every_page_is_in_the_nav():
    # the strict build refuses a page left out of the nav; this says so without mkdocs
    nav = set(_nav_pages(yaml.safe_load((ROOT / "mkdocs.yml").read_text())["nav"]))
    pages = {p.relative_to(DOCS).as_posix() for p in PAGES}
    assert not pages - nav, f"pages missing from the nav of mkdocs.yml: {sorted(pages - nav)}"
    assert not nav - pages, f"nav entries without a page: {sorted(nav - pages)}"


@pytest.mark.slow
@pytest.mark.skipif(importlib.util.find_spec("mkdocs") is None
                    or importlib.util.find_spec("mkdocstrings_handlers") is None,
                    reason="mkdocs and mkdocstrings not installed (pip install -e '.[docs]')")
def test_docs_build_strictly(tmp_path):
    # the same build as .ci/run, so that a change elsewhere that breaks it shows here too
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir",
                           str(tmp_path / "site")], cwd=ROOT, capture_output=True, text=True)
    warnings = [line for line in done.stderr.splitlines() if "WARNING" in line]
    assert done.returncode == 0, "mkdocs build --strict failed:\n" + "\n".join(
        warnings or done.stderr.splitlines()[-20:])
    assert (tmp_path / "site" / "reference" / "api" / "index.html").is_file()


def test_every_scenario_points_its_editor_at_the_schema():
    files = sorted((ROOT / "scenarios").rglob("*.yaml"))
    assert files
    for f in files:
        first = f.read_text(encoding="utf-8").splitlines()[0]
        m = re.fullmatch(r"# yaml-language-server: \$schema=(\S+)", first)
        assert m, f"{f}: first line should point at the schema, found {first!r}"
        # resolved as an editor does, from the folder the file was opened in
        assert os.path.exists(os.path.normpath(f.parent / m.group(1))), f"{f}: {m.group(1)}"


def _subcommands():
    parser = build_parser()
    sub = next(a for a in parser._actions if a.choices and a.dest == "command")
    return sub.choices.items()


def test_command_line_reference_names_every_command_and_option():
    page = (DOCS / "reference" / "command-line.md").read_text(encoding="utf-8")
    missing = []
    for name, parser in _subcommands():
        if f"## `swarmphys {name}`" not in page:
            missing.append(f"a section '## `swarmphys {name}`'")
        for action in parser._actions:
            for option in action.option_strings:
                if option.startswith("--") and option != "--help" and \
                        not re.search(rf"`{re.escape(option)}(?![\w-])", page):
                    missing.append(f"{name} {option}")
    assert not missing, f"docs/reference/command-line.md lacks: {', '.join(missing)}"


def _fields(value):
    """Every key of a report, nested mappings and list items included (not the behavior
    names under ``weights``, which are the scenario's, not the report's)."""
    if isinstance(value, dict):
        for k, v in value.items():
            yield k
            if k != "weights":
                yield from _fields(v)
    elif isinstance(value, list):
        for item in value:
            yield from _fields(item)


TINY = """\
name: tiny
max_steps: 30
arena: {size: [4.0, 2.0], walls: false}
robots:
  count: 3
  formation: {type: explicit, positions: [[1.0, 1.0], [1.0, 1.5], [1.5, 0.6]]}
target: {center: [3.5, 1.0], radius: 0.2}
communication: {range: 0.6}
faults:
  - {kind: lidar_degrade, robot: 1, step: 3, noise: 0.01}
  - {kind: fail, robot: 2, step: 5}
"""


def test_report_reference_names_every_field_column_and_array(tmp_path):
    scenario = tmp_path / "tiny.yaml"
    scenario.write_text(TINY)
    out = {k: tmp_path / f"out.{k}" for k in ("json", "csv", "npz")}
    assert main(["run", str(scenario), "--headless", "--quiet", "--report", str(out["json"]),
                 "--events", str(out["csv"]), "--trajectory", str(out["npz"])]) == 0
    report = json.loads(out["json"].read_text())
    assert report["faults"], "the run should record its faults, to check their fields"
    with open(out["csv"], newline="") as fh:
        columns = next(csv.reader(fh))
    with np.load(out["npz"]) as z:
        arrays = list(z.keys())

    page = (DOCS / "reference" / "report.md").read_text(encoding="utf-8")
    names = set(re.findall(r"`([^`]+)`", page))
    missing = sorted((set(_fields(report)) | set(columns) | set(arrays)) - names)
    assert not missing, f"docs/reference/report.md does not name: {missing}"
