"""``swarmphys plot results.csv``: a metric against parameters, as lines or a heatmap."""

from __future__ import annotations

import os
import sys

from ..errors import UsageError
from ..output.files import check_distinct
from .common import add_output_option, check_output_path

FORMATS = (".png", ".svg", ".pdf")


def add_parser(sub) -> None:
    p = sub.add_parser(
        "plot", help="plot a sweep's results (lines or heatmap)",
        description="Lines: --y (a metric) against --x (a parameter), one line per --series "
                    "value, mean over seeds with a band for the spread. Heatmap "
                    "(--kind heatmap): --value (a metric) over --x and --y (two parameters). "
                    "Columns may be named by their dotted key, a unique suffix "
                    "(move_to_goal.weight) or the paper's w1/w2/w3.",
        epilog="Example: swarmphys plot results.csv --x behaviors.move_to_goal.weight --y "
               "arrived --series behaviors.avoid_collision.weight=4,6,8,10 -o fig.png")
    p.add_argument("results", metavar="RESULTS.csv",
                   help="a sweep's results CSV (swarmphys sweep --out)")
    p.add_argument("--kind", choices=("line", "heatmap"), default="line",
                   help="line (default): --y against --x, one line per --series value; "
                        "heatmap: --value over --x and --y, one cell per value pair")
    p.add_argument("--x", required=True, help="parameter on the x axis")
    p.add_argument("--y", required=True,
                   help="lines: the metric; heatmap: the parameter on the y axis")
    p.add_argument("--series", metavar="K[=v1,v2,...]", default=None,
                   help="lines: one line per value of this parameter (default: every value)")
    p.add_argument("--value", "--z", dest="value", metavar="METRIC", default=None,
                   help="heatmap: the metric shown in each cell")
    p.add_argument("--spread", choices=("std", "minmax", "none"), default="std",
                   help="lines: band over seeds (default std)")
    add_output_option(p, "output", required=True, metavar="FIG.png|FIG.svg|FIG.pdf",
                      help="the figure; its format follows the extension")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..experiments.plot import plot_heatmap, plot_lines, save
    from ..experiments.results import failed_count, read_results
    from .sweep import parse_param

    ext = os.path.splitext(args.output)[1].lower()
    if ext not in FORMATS:
        raise UsageError(f"-o {args.output}: expected a file ending in {', '.join(FORMATS)}")
    check_distinct({"-o": args.output}, {"RESULTS.csv": args.results})
    check_output_path(args.output, "-o")
    df = read_results(args.results)
    failed = failed_count(df)
    if failed:
        print(f"note: {failed} failed runs (status=error) in {args.results} are left out",
              file=sys.stderr)
    if args.kind == "heatmap":
        if args.value is None:
            raise UsageError("--kind heatmap needs --value METRIC (the cell colour)")
        if args.series is not None:
            raise UsageError("--series is for --kind line")
        fig = plot_heatmap(df, args.x, args.y, args.value)
    else:
        if args.value is not None:
            raise UsageError("--value is for --kind heatmap; lines take the metric as --y")
        series = None
        if args.series is not None:
            series = parse_param(args.series) if "=" in args.series else (args.series, [])
        fig = plot_lines(df, args.x, args.y, series, spread=args.spread)
    save(fig, args.output, f"-o {args.output}")
    print(f"wrote {args.output}")
    return 0
