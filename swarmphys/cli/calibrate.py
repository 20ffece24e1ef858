"""``swarmphys calibrate``: fit the values the paper leaves open to its data (Optuna)."""

from __future__ import annotations

import shlex
import sys

from ..errors import UsageError
from ..output.files import check_distinct, check_folder
from .common import add_max_steps, check_at_least, missing_extra, scenario_file


def add_parser(sub) -> None:
    p = sub.add_parser(
        "calibrate", help="fit the scenario values the paper leaves open to its tables (Optuna)",
        description="Fit scenario values to the paper's known cells (Tables 1-2 and the "
                    "zeros they imply) with Optuna, on the loss --loss names (default: the "
                    "scoring rule's nll per cell + steps error + ρ above the paper's + "
                    "per-seed claims missed). Resumable (the "
                    "study is stored), several seeds per trial with pruning, fresh seeds "
                    "for the report. Writes best_<model>.yaml, fit_report.md, trials.csv "
                    "and history.png into --out. See docs/guide/reproduction.md.")
    p.add_argument("-o", "--out", "--output", dest="out", default="calibration", metavar="DIR",
                   help="output folder (default: calibration)")
    p.add_argument("--scenario", default=None, metavar="SCENARIO",
                   help="scenario file or built-in name to start from (default: paper/square9)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="K=V",
                   help="override a scenario key for every run (repeatable)")
    add_max_steps(p)
    p.add_argument("--param", dest="params", action="append", default=None, metavar="NAME",
                   help="a value to fit, e.g. gain, lidar_range, obstacle_radius, contacts "
                        "(repeatable; default: the values that mattered most and the contact "
                        "model; docs/guide/reproduction.md lists them all)")
    p.add_argument("--data", default=None, metavar="CSV",
                   help="fit these known cells (columns w1,w2,arrived,steps) instead of the "
                        "paper's")
    p.add_argument("--loss", choices=["score", "counts", "summed"], default="score",
                   help="score (default): the scoring rule's nll per cell + steps error + "
                        "ρ(w2, steps) above the paper's + per-seed claims missed; counts: "
                        "the first fits' mae + zeros + steps error + claims missed; summed: "
                        "the nll summed over the cells, each its stratum's share of the "
                        "known region, + steps, ρ and claims in nats")
    p.add_argument("--weights", type=_weights, default=None, metavar="K=W,...",
                   help="weights of the loss's terms (nll, steps_err, rho_term, "
                        "claims_missed_seeds for --loss score; mae, zero_mean, steps_err, "
                        "claims_missed for counts; nll_sum, steps_nll, rho_nll, claims_nll for "
                        "summed; default all 1; 0 drops a term)")
    p.add_argument("--cells", choices=["sample", "known", "zeros"], default="sample",
                   help="the paper's cells to fit: sample (default) a stratified "
                        "--sample-size cells with --band-cells in the band w1 >= 6, "
                        "w2 = 2-3.5; known: all 8 290; zeros: the 39 listed and --zeros")
    p.add_argument("--sample-size", type=int, default=1000, metavar="N",
                   help="cells of --cells sample (default 1000)")
    p.add_argument("--band-cells", type=int, default=300, metavar="N",
                   help="band zeros of --cells sample (default 300)")
    p.add_argument("--hold-out", dest="hold_out", action="append", default=[],
                   metavar="W1LO:W1HI,W2LO:W2HI",
                   help="a block of cells kept out of the fit and reported on the report "
                        "seeds beside it (repeatable), e.g. 9:10,2:2.6")
    p.add_argument("--zeros", type=int, default=40, metavar="N",
                   help="known-zero cells of the paper sampled beside its 39 listed ones "
                        "with --cells zeros (default 40)")
    p.add_argument("--seeds", type=int, default=2, metavar="N",
                   help="fit seeds per trial (default 2), --first-seed onwards")
    p.add_argument("--first-seed", type=int, default=1, metavar="S",
                   help="the first fit seed (default 1)")
    p.add_argument("--report-seeds", type=int, default=3, metavar="N",
                   help="fresh seeds, after the fit seeds, that the best scenarios are "
                        "reported on (default 3)")
    p.add_argument("--trials", type=int, default=20, metavar="N",
                   help="finished trials (complete or pruned) the study should have in all "
                        "(default 20); a resumed study runs only the rest")
    p.add_argument("--timeout", type=float, default=None, metavar="S",
                   help="stop starting trials after S seconds")
    p.add_argument("--storage", default=None, metavar="URL|FILE",
                   help="Optuna storage: a database URL or an sqlite file "
                        "(default DIR/study.db)")
    p.add_argument("--study-name", default="calibrate", metavar="NAME",
                   help="the study in the storage (default: calibrate)")
    p.add_argument("--sampler-seed", type=int, default=0, metavar="S",
                   help="seed of Optuna's TPE sampler (default 0)")
    p.add_argument("--jobs", type=int, default=1, metavar="N",
                   help="processes running trials at once on the one storage (default 1; "
                        "each runs its cells in one process); with 1, the report phase's "
                        "cells also run in one process); with --scheduler, trial loops "
                        "run as tasks on the cluster")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="run the --jobs trial loops on a Dask distributed scheduler, e.g. "
                        "tcp://host:8786, as sweeps do; --storage must be one every worker "
                        "reaches (a database URL, or a journal: or sqlite file on a shared "
                        "file system). Needs pip install 'swarmphys[cluster]'")
    p.set_defaults(func=run)


def _weights(text: str) -> dict[str, float]:
    import argparse

    from ..experiments.reproduce.fit import TERMS

    out = {}
    for part in filter(None, (p.strip() for p in text.split(","))):
        key, _, value = part.partition("=")
        try:
            w = float(value)
        except ValueError:
            w = -1.0
        if key not in TERMS or not w >= 0:
            raise argparse.ArgumentTypeError(
                f"expected TERM=WEIGHT with TERM one of {', '.join(TERMS)} and a weight "
                f"≥ 0, got {part!r}")
        out[key] = w
    return out


def run(args) -> int:
    try:
        from ..experiments.reproduce import calibrate, fit
        from ..experiments.reproduce.pipeline import PAPER_SCENARIO
    except ImportError as e:
        raise missing_extra("calibrate", "optuna and matplotlib", "calibrate", e) from None
    try:
        import optuna  # noqa: F401
    except ImportError as e:
        raise missing_extra("calibrate", "optuna", "calibrate", e) from None
    check_at_least(("--seeds", args.seeds, 1), ("--report-seeds", args.report_seeds, 1),
                   ("--trials", args.trials, 1), ("--zeros", args.zeros, 0),
                   ("--sample-size", args.sample_size, 1), ("--band-cells", args.band_cells, 0),
                   ("--jobs", args.jobs, 1))
    if args.timeout is not None and not args.timeout > 0:
        raise UsageError(f"--timeout {args.timeout:g}: expected a positive number of seconds")
    low, high = calibrate.SEED_RANGE
    if not low <= args.sampler_seed <= high:
        raise UsageError(f"--sampler-seed {args.sampler_seed}: expected an integer from "
                         f"{low} to {high}")
    check_folder(args.out, "--out")
    from ..spec.loading import folder_of, load_scenario, portable, read_yaml_file

    scenario = args.scenario or PAPER_SCENARIO
    check_distinct(calibrate.output_paths(args.out, args.storage),
                   [("--scenario", scenario_file(scenario)), ("--data", args.data)])
    load_scenario(scenario, args.overrides)  # bad scenario or --set: exit 2 before any run
    _, data, _ = read_yaml_file(scenario)
    data, overrides = portable(data, args.overrides, folder_of(scenario))
    if args.data:
        cells = fit.read_cells(args.data)
    elif args.cells == "sample":
        cells = fit.band_sample(args.sample_size, args.band_cells)
    elif args.cells == "known":
        from ..experiments.reproduce.paper import known_cells

        cells = list(known_cells().values())
    else:
        cells = fit.paper_fit_cells(args.zeros)
    blocks = [fit.parse_block(b) for b in args.hold_out]
    cells, held_out = fit.hold_out(cells, blocks)
    if not cells:
        raise UsageError("--hold-out: every cell is held out; nothing is left to fit")
    weights = {**fit.LOSSES[args.loss], **(args.weights or {})}
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    report_seeds = list(range(seeds[-1] + 1, seeds[-1] + 1 + args.report_seeds))
    command = "swarmphys " + shlex.join(sys.argv[1:]) if sys.argv[1:2] == ["calibrate"] else ""
    try:
        report = calibrate.calibrate(
            args.out, data, cells, scenario=scenario,
            params=args.params or calibrate.DEFAULT_PARAMS, overrides=overrides,
            seeds=seeds, report_seeds=report_seeds, trials=args.trials,
            timeout=args.timeout, storage=args.storage, study_name=args.study_name,
            sampler_seed=args.sampler_seed, jobs=args.jobs, progress=not args.quiet,
            command=command, weights=weights, held_out=held_out,
            scheduler=args.scheduler, blocks=blocks)
    except KeyboardInterrupt:
        print(f"interrupted: the finished trials are kept in the study; the same command "
              f"continues it (trials so far in {args.out}/trials.csv)", file=sys.stderr)
        return 130
    for model, b in report["best"].items():
        print(f"best {model}: trial {b['trial']}, loss {b['fit_loss']:.3f} on the fit seeds, "
              f"{b['report_loss']:.3f} on fresh seeds {report['report_seeds']}"
              + (f", {b['held_out_loss']:.3f} on the held-out cells" if "held_out" in b
                 else "") + f"; {args.out}/{b['file']}")
    print(f"wrote {args.out}/fit_report.md")
    return 0
