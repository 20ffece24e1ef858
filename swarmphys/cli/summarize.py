"""``swarmphys summarize results.csv``: a table per parameter combination."""

from __future__ import annotations

import sys


def add_parser(sub) -> None:
    p = sub.add_parser("summarize", help="print a table of a sweep's results",
                       description="Print, per parameter combination, the number of runs and "
                                   "the mean and standard deviation over seeds of the main "
                                   "metrics of a sweep results file.")
    p.add_argument("results", metavar="RESULTS.csv",
                   help="a sweep's results CSV (swarmphys sweep --out)")
    p.add_argument("--metrics", default=None, metavar="M1,M2,...",
                   help="metrics to summarize (default: arrived, last_arrival_step, "
                        "collision_events, collision_episodes, crashed, steps)")
    p.add_argument("--by", default=None, metavar="K1,K2,...",
                   help="group by these parameters only (default: all swept parameters)")
    p.add_argument("--csv", action="store_true", help="print CSV instead of a table")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..experiments.results import (
        SUMMARY_METRICS,
        failed_count,
        label,
        ok_rows,
        read_results,
        summary,
    )

    df = read_results(args.results)
    failed = failed_count(df)
    if failed:
        print(f"note: {failed} failed runs (status=error) in {args.results} are left out; "
              "`swarmphys sweep ... --resume` runs them again", file=sys.stderr)
    df = ok_rows(df)
    metrics = args.metrics.split(",") if args.metrics else list(SUMMARY_METRICS)
    by = args.by.split(",") if args.by else None
    table = summary(df, metrics, by)
    if args.csv:
        print(table.to_csv(index=False), end="")
        return 0
    table = table.rename(columns={c: label(c) if "." in c else c for c in table.columns})
    print(f"{args.results}: {len(df)} runs, {table.shape[0]} combinations")
    print(table.to_string(index=False, na_rep="-", float_format=lambda v: f"{v:.4g}"))
    return 0
