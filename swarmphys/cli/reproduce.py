"""``swarmphys reproduce``: the paper's experiment, tables, figures and claims."""

from __future__ import annotations

import os
import sys

from ..errors import UsageError
from ..output.files import check_distinct, check_folder, in_folder
from .common import add_max_steps, check_at_least, missing_extra, scenario_file


def add_parser(sub) -> None:
    p = sub.add_parser(
        "reproduce", help="reproduce the paper's experiment, tables, figures and claims",
        description="Run the paper's experiment over the weights (w1, w2) and write the "
                    "results CSV, Table 1/2 analogues beside the paper's numbers, Figures "
                    "6-9 analogues, heatmaps, a collision figure and the seven claims' "
                    "verdicts into --out. See docs/guide/reproduction.md.")
    p.add_argument("--quick", action="store_true",
                   help="coarse grid (9 × 8 weights, 3 seeds; minutes) instead of the "
                        "paper's full grid 0.1..10 step 0.1 (hours); without --scenario it "
                        "runs the calibrated scenario (as --calibrated)")
    p.add_argument("-o", "--out", "--output", dest="out", default="reproduction", metavar="DIR",
                   help="output folder (default: reproduction)")
    p.add_argument("--check", action="store_true",
                   help="only check the claims and the scoring rule on DIR/results.csv (no "
                        "runs) and print them; with --seeds, on those seeds only")
    p.add_argument("--sensitivity", action="store_true",
                   help="also run the sensitivity sweeps (lidar range, top speed, crash "
                        "policy, avoidance gain) into DIR/sensitivity/")
    p.add_argument("--model", choices=["kinematic", "rigid", "both"], default=None,
                   help="contact model (physics.contacts) of every run: kinematic (the "
                        "paper's own simulator's), rigid, or both: each into DIR/<model>/ "
                        "and the tables and claims side by side in DIR (default: the "
                        "scenario's own model; with --calibrated, both). An override this "
                        "adds is printed and written in run.json")
    p.add_argument("--scenario", default=None, metavar="SCENARIO",
                   help="scenario file or built-in name (default: paper/square9)")
    p.add_argument("--calibrated", action="store_true",
                   help="each contact model runs the scenario `swarmphys calibrate` fitted "
                        "for it (paper/calibrated_kinematic, paper/calibrated_rigid) "
                        "instead of --scenario")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="K=V",
                   help="override a scenario key for every run (repeatable)")
    add_max_steps(p)
    p.add_argument("--w1", type=_values, default=None, metavar="V,V,...",
                   help="w1 values instead of the grid's (e.g. for a small test)")
    p.add_argument("--w2", type=_values, default=None, metavar="V,V,...",
                   help="w2 values instead of the grid's")
    p.add_argument("--seeds", default=None, metavar="N|A-B",
                   help="seeds per grid point: a count N from the scenario's seed on "
                        "(default 3), or a range A-B (e.g. 4-8: fresh seeds)")
    p.add_argument("--jobs", type=int, default=None, metavar="N",
                   help="worker processes (default: all cores)")
    p.add_argument("--resume", action="store_true",
                   help="continue the results files already in DIR (an interrupted run)")
    p.set_defaults(func=run)


def _values(text: str) -> list[float]:
    import argparse

    try:
        vals = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected numbers separated by commas, got {text!r}") from None
    if not vals or any(v < 0 for v in vals):
        raise argparse.ArgumentTypeError(f"expected non-negative numbers, got {text!r}")
    return vals


def run(args) -> int:
    try:
        from ..experiments.reproduce import pipeline
        from ..experiments.reproduce.claims import check_claims, verdicts_text
    except ImportError as e:
        raise missing_extra("reproduce", "matplotlib", "reproduce", e) from None
    # --quick without a scenario runs the calibrated model, as --calibrated does
    calibrated = args.calibrated or (args.quick and args.scenario is None and not args.check)
    model = args.model or ("both" if calibrated else None)
    models = pipeline.MODELS if model == "both" else (None,)
    folders = [os.path.join(args.out, m) if m else args.out for m in models]
    if args.check:
        for model, folder in zip(models, folders):
            if model:
                print(f"contact model {model}:")
            _check(pipeline, folder, f"swarmphys reproduce --out {args.out}"
                                     + (" --model both" if model else ""), args.seeds)
        return 0
    first_seed, seeds = pipeline.parse_seeds(args.seeds)
    check_at_least(("--jobs", args.jobs, 1))
    check_folder(args.out, "--out")
    if args.calibrated and args.scenario:
        raise UsageError("--calibrated and --scenario: give one (--calibrated picks each "
                         "contact model's fitted scenario)")
    scenarios = dict(pipeline.CALIBRATED) if calibrated else None
    if scenarios and model != "both":
        scenario = scenarios[model]
    else:
        scenario = args.scenario or pipeline.PAPER_SCENARIO
    check_distinct(in_folder("--out", args.out,
                             pipeline.output_names(args.sensitivity, model)),
                   [("--scenario", scenario_file(s))
                    for s in (scenarios.values() if scenarios else [scenario])])
    from ..spec.loading import load_scenario

    for s in scenarios.values() if scenarios else [scenario]:
        load_scenario(s, args.overrides)  # bad scenario or --set: exit 2 before any run
    from ..experiments.sweep import SweepFailed

    for m in pipeline.MODELS if model == "both" else [model]:
        mine = scenarios[m] if scenarios and m else scenario
        added = pipeline.added_overrides(mine, args.overrides, m)
        if added:
            print(f"reproduce: --model {m} adds {' '.join(added)} to {mine} (its own model "
                  f"is another; written in run.json as added_overrides)")
    grid = dict(quick=args.quick, w1s=args.w1, w2s=args.w2, seeds=seeds,
                first_seed=first_seed, scenario=scenario, jobs=args.jobs,
                progress=not args.quiet, resume=args.resume)
    if calibrated and not args.calibrated and not args.quiet:
        used = sorted(scenarios.values()) if model == "both" else [scenario]
        print(f"--quick runs the calibrated model ({', '.join(used)}); "
              f"--scenario {pipeline.PAPER_SCENARIO} runs the uncalibrated one",
              file=sys.stderr)
    try:
        if model == "both":
            meta = pipeline.reproduce_models(args.out, overrides=args.overrides,
                                             scenarios=scenarios, **grid)
            runs = sum(m["runs"] for m in meta["per_model"].values())
        else:
            meta = pipeline.reproduce(
                args.out, overrides=pipeline.model_overrides(scenario, args.overrides, model),
                added=pipeline.added_overrides(scenario, args.overrides, model), **grid)
            runs = meta["runs"]
    except SweepFailed as e:
        print(f"reproduce: {e}; no tables or figures were written. Once the cause is fixed, "
              "run the failed ones again with the same command and --resume", file=sys.stderr)
        return 1
    print(f"{runs} runs in {meta['wall_time_s']:.0f} s; wrote {args.out}/README.md")
    for model, folder in zip(models, folders):
        if args.sensitivity:
            print(pipeline.sensitivity(
                folder, scenario=scenarios[model] if scenarios and model else scenario,
                overrides=pipeline.model_overrides(
                    scenarios[model] if scenarios and model else scenario, args.overrides,
                    model),
                jobs=args.jobs, progress=not args.quiet, resume=args.resume))
        if model:
            print(f"contact model {model}:")
        df = pipeline.read_reproduction(os.path.join(folder, "results.csv"))
        print(verdicts_text(check_claims(df)))
        print(pipeline.score_text(df))
    return 0


def _check(pipeline, folder: str, command: str, seeds: str | None = None) -> None:
    from ..experiments.reproduce.claims import check_claims, verdicts_text
    from ..experiments.results import failed_count, ok_rows, read_results

    csv_path = os.path.join(folder, "results.csv")
    what = _not_a_file(csv_path)
    if what:
        raise UsageError(f"--check: {csv_path} {what}; run `{command}` first")
    df = read_results(csv_path)
    if df.empty:
        raise UsageError(f"--check: {csv_path} has a header but no rows: no run of the "
                         f"experiment finished; run `{command}` (with --resume) first")
    pipeline.check_table(df, csv_path)
    if failed_count(df):
        print(f"note: {failed_count(df)} failed runs (status=error) in {csv_path} are "
              "left out; `swarmphys reproduce --resume` runs them again", file=sys.stderr)
    df = pipeline.select_seeds(ok_rows(df), seeds, csv_path)
    print(verdicts_text(check_claims(df)))
    print(pipeline.score_text(df))


def _not_a_file(path: str) -> str | None:
    """What ``path`` is when it is not a regular file to read (through links), in words."""
    import errno
    import stat

    try:
        st = os.stat(path)
    except OSError as e:
        if e.errno == errno.ELOOP:
            return "is a symbolic link loop, not a file"
        if os.path.islink(path):
            return f"is a symbolic link to {os.readlink(path)}, which does not exist"
        if e.errno == errno.ENOENT:
            return "does not exist"
        return f"cannot be read: {e.strerror}"
    for test, kind in ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
                       (stat.S_ISSOCK, "a socket"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device")):
        if test(st.st_mode):
            return f"is {kind}, expected the results CSV file"
    return None
