"""The README's "What a run prints" block, produced by the program itself.

Runs the block's command in a temporary folder and prints what it prints, in the
README's layout; ``--write`` puts it into README.md, ``--check`` exits 1 when the
README differs in anything but the speed line's numbers (tests/test_readme.py
checks the same).

    python scripts/readme_run.py --write
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import re
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
HEADING = "## What a run prints"
COMMAND = ["run", "square9", "--headless", "--report", "out.json"]
SPEED = re.compile(r"^( *speed\s+)[\d,]+ steps/s \([\d.]+ s wall\)$", re.M)


def run_output() -> str:
    """The block: the command line, then its standard output (a first run's one-line
    note that it compiles goes to stderr and is left out)."""
    sys.path.insert(0, str(ROOT))  # this checkout's swarmphys, whatever is installed
    from swarmphys.cli import main

    out = io.StringIO()
    with tempfile.TemporaryDirectory() as tmp, _chdir(tmp), contextlib.redirect_stdout(out):
        code = main(COMMAND)
    if code != 0:
        raise SystemExit(f"swarmphys {' '.join(COMMAND)} exited {code}")
    lines = [f"$ swarmphys {' '.join(COMMAND)}", *out.getvalue().rstrip("\n").splitlines()]
    return "".join(f"    {line}\n" for line in lines)


@contextlib.contextmanager
def _chdir(path: str):  # contextlib.chdir is Python ≥ 3.11
    before = os.getcwd()
    os.chdir(path)
    try:
        yield
    finally:
        os.chdir(before)


def readme_block(text: str) -> tuple[int, int]:
    """(start, end) offsets of the indented block under :data:`HEADING`."""
    head = text.index(HEADING)
    start = text.index("\n\n", head) + 2
    end = start
    while text.startswith("    ", end):
        end = text.index("\n", end) + 1
    return start, end


def without_timing(block: str) -> str:
    """The block with the speed line's numbers blanked (they differ run to run)."""
    return SPEED.sub(r"\1N steps/s (T s wall)", block)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--write", action="store_true", help="update README.md")
    p.add_argument("--check", action="store_true", help="exit 1 if README.md is stale")
    args = p.parse_args(argv)
    block = run_output()
    text = README.read_text(encoding="utf-8")
    start, end = readme_block(text)
    if args.write:
        README.write_text(text[:start] + block + text[end:], encoding="utf-8")
    elif args.check:
        if without_timing(text[start:end]) != without_timing(block):
            print(f"{README}: the block under {HEADING!r} is stale; run "
                  f"python scripts/readme_run.py --write", file=sys.stderr)
            return 1
    else:
        sys.stdout.write(block)
    return 0


if __name__ == "__main__":
    sys.exit(main())
