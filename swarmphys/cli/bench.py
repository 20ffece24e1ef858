"""``swarmphys bench``: the speed targets of docs/notes/performance.md, measured."""

from __future__ import annotations

import json


def add_parser(sub) -> None:
    p = sub.add_parser("bench", help="measure the speed targets (overhead, lidar, scale, sweep)",
                       description="Time swarmphys against the bare pymunk engine doing the same "
                                   "work, the fast lidar, 1,000 and 10,000 robots, the paper's "
                                   "sweep and step time against robot count.")
    p.add_argument("--quick", action="store_true", help="a short run (under a minute)")
    p.add_argument("--json", action="store_true", help="print machine-readable JSON")
    p.add_argument("--sweep-runs", type=int, metavar="N",
                   help="grid points of the sweep to run (default 4 quick, 100 full; "
                        "10000 = the whole grid, no extrapolation)")
    p.add_argument("--plot", metavar="FILE.png|FILE.svg|FILE.pdf",
                   help="also write the log–log plot of step time against robot count")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..errors import UsageError
    from ..tools.bench import format_table, json_ready, plot_scaling, run_benchmarks

    if args.sweep_runs is not None and not 1 <= args.sweep_runs <= 10000:
        raise UsageError(f"--sweep-runs must be between 1 and 10000, found {args.sweep_runs}")
    if args.plot:
        check_plot(args.plot)
    results = run_benchmarks(quick=args.quick, sweep_runs=args.sweep_runs)
    if args.plot:
        plot_scaling(results["scaling"], args.plot, f"--plot {args.plot}")
    print(json.dumps(json_ready(results), indent=2) if args.json else format_table(results))
    return 0


def check_plot(path: str) -> None:
    """Refuse a --plot that could not be written before the minutes of benchmarks."""
    import os

    from ..errors import MissingDependencyError, UsageError
    from ..output.files import check
    from .plot import FORMATS

    ext = os.path.splitext(path)[1].lower()
    if ext not in FORMATS:
        raise UsageError(f"--plot {path}: expected a file ending in {', '.join(FORMATS)}")
    check(path, "--plot")
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise MissingDependencyError(f"--plot {path} needs matplotlib: "
                                     "pip install 'swarmphys[plot]'") from None
