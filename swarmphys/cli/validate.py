"""``swarmphys validate SCENARIO...``: check files without running them."""

from __future__ import annotations

import sys


def add_parser(sub) -> None:
    p = sub.add_parser("validate", help="check scenario files without running them",
                       description="Validate each scenario file (keys, types, ranges, and "
                                   "that the starting formation fits). Exit 2 if any is bad.")
    p.add_argument("scenarios", nargs="+", metavar="SCENARIO",
                   help="scenario YAML file, or a built-in name (swarmphys scenarios)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="K=V",
                   help="override a scenario key by dotted path in every file (repeatable)")
    p.set_defaults(func=run)


def check(path: str, overrides: list[str] = ()) -> None:
    """Load and build the world once (formations that do not fit are caught here)."""
    from ..core.physics.world import build_world
    from ..errors import naming_file
    from ..spec.loading import load_scenario, read_yaml_file
    from ..spec.seeding import generator

    sc = load_scenario(path, overrides)
    with naming_file(path, lambda: read_yaml_file(path)[2], overrides):
        build_world(sc, generator(sc.seed, "formation"))


def run(args) -> int:
    from ..errors import ScenarioError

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
