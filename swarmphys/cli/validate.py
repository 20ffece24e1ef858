"""``swarmphys validate SCENARIO...``: check files without running them."""

from __future__ import annotations

import sys

from ..errors import ScenarioError
from ..loading import load_scenario
from ..seeding import generator
from ..world import build_world


def add_parser(sub) -> None:
    p = sub.add_parser("validate", help="check scenario files without running them",
                       description="Validate each scenario file (keys, types, ranges, and "
                                   "that the starting formation fits). Exit 2 if any is bad.")
    p.add_argument("scenarios", nargs="+", metavar="SCENARIO",
                   help="scenario YAML file, or a built-in name (swarmphys scenarios)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="K=V")
    p.set_defaults(func=run)


def check(path: str, overrides: list[str] = ()) -> None:
    """Load and build the world once (formations that do not fit are caught here)."""
    sc = load_scenario(path, overrides)
    formation_rng = generator(sc.seed, "formation")
    try:
        build_world(sc, formation_rng)
    except ScenarioError as e:
        if e.file is None:
            e = ScenarioError(e.message, file=path, key=e.key)
        raise e from None


def run(args) -> int:
    bad = 0
    for path in args.scenarios:
        try:
            check(path, args.overrides)
        except ScenarioError as e:
            bad += 1
            print(f"error: {e}", file=sys.stderr)
        else:
            print(f"{path}: ok")
    return 2 if bad else 0
