"""``swarmphys bench``: how long a step takes, and where the time goes."""

from __future__ import annotations

import json


def add_parser(sub) -> None:
    p = sub.add_parser("bench", help="benchmark steps per second and the step's breakdown",
                       description="Time swarmphys steps on the shipped scenarios and split "
                                   "one step into lidar, controller, physics and bookkeeping.")
    p.add_argument("--quick", action="store_true", help="a short run (under a minute)")
    p.add_argument("--json", action="store_true", help="print machine-readable JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..bench import format_table, run_benchmarks

    results = run_benchmarks(quick=args.quick)
    print(json.dumps(results, indent=2) if args.json else format_table(results))
    return 0
