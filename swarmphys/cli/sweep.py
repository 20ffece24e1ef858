"""``swarmphys sweep SCENARIO --param K=VALUES ...``: every combination × every seed,
in parallel, appended run by run to a results CSV that ``--resume`` continues."""

from __future__ import annotations

import shlex
import sys

from ..errors import UsageError
from .common import add_max_steps, check_at_least


def add_parser(sub) -> None:
    p = sub.add_parser(
        "sweep", help="run a scenario over a grid of parameter values and seeds",
        description="Run SCENARIO for every combination of the --param values and every "
                    "seed, one results row per run. SCENARIO may also be a sweep file "
                    "(a YAML file with a 'sweep:' block; see docs/guide/sweep.md).",
        epilog="Example: swarmphys sweep scenarios/square9.yaml "
               "--param behaviors.avoid_collision.weight=0.1:10:0.1 "
               "--param behaviors.move_to_goal.weight=0.1,0.2,0.3 --seeds 3 --out results.csv")
    p.add_argument("scenario", metavar="SCENARIO",
                   help="scenario YAML file, a built-in name (swarmphys scenarios), or a sweep "
                        "file")
    p.add_argument("--param", dest="params", action="append", default=[],
                   metavar="K=START:STOP:STEP|v1,v2,...",
                   help="a dotted scenario key and its values: an inclusive range or a "
                        "comma-separated list (repeatable; the grid is every combination)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="K=V",
                   help="override a scenario key for every run (repeatable)")
    p.add_argument("--seed", type=int, default=None,
                   help="first seed (default: the scenario's); seed k is SEED + k")
    p.add_argument("--seeds", type=int, default=None, help="seeds per combination (default 1)")
    p.add_argument("--jobs", type=int, default=None,
                   help="worker processes (default: the cores); 1 runs in this process")
    p.add_argument("-o", "--out", "--output", dest="out", default="results.csv",
                   metavar="RESULTS.csv", help="results CSV (default results.csv)")
    add_max_steps(p)
    p.add_argument("--resume", action="store_true",
                   help="continue --out: run only the (parameters, seed) it lacks")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="send runs to a Dask distributed scheduler, e.g. tcp://host:8786 "
                        "(needs pip install 'swarmphys[cluster]')")
    p.add_argument("--no-progress", action="store_true", help="no progress bar or lines")
    p.set_defaults(func=run)


def parse_param(text: str) -> tuple[str, list]:
    """``"K=VALUES"`` → (key, values), VALUES as
    :func:`swarmphys.experiments.sweep.parse_values` reads."""
    from ..experiments.sweep import parse_values

    key, sep, spec = text.partition("=")
    key = key.strip()
    if not sep or not key or any(not part for part in key.split(".")):
        raise UsageError(f"--param {text}: expected KEY=START:STOP:STEP or KEY=v1,v2,...")
    try:
        return key, parse_values(spec)
    except UsageError as e:
        raise UsageError(f"--param {text}: {e}") from None


def resume_command(args) -> str:
    """The command that continues this sweep."""
    argv = ["swarmphys", "sweep", args.scenario]
    for text in args.params:
        argv += ["--param", text]
    for text in args.overrides:
        argv += ["--set", text]
    for option in ("seed", "seeds", "jobs", "scheduler"):
        value = getattr(args, option)
        if value is not None:
            argv += [f"--{option}", str(value)]
    argv += ["--out", args.out, "--resume"]
    return shlex.join(argv)


def run(args) -> int:
    from ..experiments.sweep import SweepFailed, SweepInterrupted, run_sweep

    check_at_least(("--seeds", args.seeds, 1), ("--jobs", args.jobs, 1))
    params: dict[str, list] = {}
    for text in args.params:
        key, values = parse_param(text)
        if key in params:
            raise UsageError(f"--param {key} is given twice")
        params[key] = values
    try:
        out = run_sweep(args.scenario, params, seeds=args.seeds, overrides=args.overrides,
                        jobs=args.jobs, out=args.out, resume=args.resume,
                        scheduler=args.scheduler, progress=not (args.no_progress or args.quiet),
                        seed=args.seed)
    except SweepInterrupted as e:
        print(f"\ninterrupted: {e.done} of {e.total} runs are in {e.out}; continue with\n"
              f"  {resume_command(args)}", file=sys.stderr)
        return 130
    except SweepFailed as e:
        print(f"sweep: {e}; every other run is in {e.out}. Once the cause is fixed, run the "
              f"failed ones again with\n  {resume_command(args)}", file=sys.stderr)
        return 1
    print(f"results: {out}")
    return 0
