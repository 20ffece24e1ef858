"""atheris (libFuzzer) harness for the scenario loader and the ``--set`` parser.

Not part of the test run. ``pip install atheris``, then::

    python fuzz/fuzz_loading.py -runs=200000 -timeout=10

(any libFuzzer flag works: ``-max_total_time=600``, ``-jobs=2``). The first
input byte picks the target: even = the bytes are a scenario file; odd =
they are ``--set`` overrides (one per line) applied to square9. The shipped
scenarios seed a temporary corpus. The only acceptable outcomes are a valid
Scenario or a ScenarioError naming its source; anything else is a crash.
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
from pathlib import Path

import atheris

with atheris.instrument_imports():
    import yaml  # noqa: F401 - instrument PyYAML's Python parts too

    from swarmphys.errors import ScenarioError
    from swarmphys.spec.loading import load_scenario
    from swarmphys.spec.scenario import Scenario

ROOT = Path(__file__).resolve().parent.parent
SQUARE9 = ROOT / "scenarios" / "square9.yaml"
WORK = Path(tempfile.mkdtemp(prefix="swarmphys-fuzz-"))
FILE = WORK / "input.yaml"


def check(path, overrides=()):
    try:
        sc = load_scenario(path, list(overrides))
    except ScenarioError as e:
        if e.file is None or not e.message:
            raise AssertionError(f"error without a source: {e!r}") from None
        return
    if not isinstance(sc, Scenario):
        raise AssertionError(f"loader returned {type(sc).__name__}")


def one_input(data: bytes) -> None:
    if not data:
        return
    mode, body = data[0], data[1:]
    if mode % 2 == 0:
        FILE.write_bytes(body)
        check(FILE)
    else:
        text = body.decode("utf-8", "replace")
        check(SQUARE9, [line for line in text.split("\n") if line][:4])


def main() -> None:
    corpus = WORK / "corpus"
    corpus.mkdir()
    for i, p in enumerate(sorted((ROOT / "scenarios").rglob("*.yaml"))):
        (corpus / f"file{i}").write_bytes(b"\x00" + p.read_bytes())
    (corpus / "set0").write_bytes(b"\x01behaviors.move_to_goal.weight=0.5\nrobots.count=3")
    args = [a for a in sys.argv if not a.startswith("-")] == [sys.argv[0]]
    argv = sys.argv + ([str(corpus)] if args else [])
    try:
        atheris.Setup(argv, one_input)
        atheris.Fuzz()
    finally:
        shutil.rmtree(WORK, ignore_errors=True)


if __name__ == "__main__":
    os.environ.setdefault("PYTHONHASHSEED", "0")
    main()
