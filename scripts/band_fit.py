"""Issue 21's band-aware fits of the kinematic twin, one study per reading of the paper,
on the compiled whole run (``swarmphys.run_batch``: 4.0–4.3 ms of CPU a run, against
5.1–5.3 ms run by run as ``calibrate``'s workers do, kernels loaded), and their headline
on fresh seeds over the whole known region (docs/guide/reproduction.md, "Band-aware
fits").

    python scripts/band_fit.py fit clip_avoid_collision --trials 200   # one study, one core
    python scripts/band_fit.py evaluate clip_avoid_collision           # best trial, fresh seeds
    python scripts/band_fit.py doc                                     # the guide's tables

The study is ``calibrate``'s: the score loss (:data:`.fit.SCORE_WEIGHTS`: nll per cell
+ steps error + ρ term + per-seed claims missed) on the stratified band sample
(:func:`.fit.band_sample`: 1 000 known cells, 300 of them band zeros) less the held-out
blocks :data:`HOLD_OUT`, at the fit seeds :data:`FIT_SEEDS`; the ranges of
:data:`.calibrate.PARAMS`; TPE seeded by the reading's index, its first trial the start
scenario's own values, then :data:`STARTUP` random draws (the several starts), pruned after
the first seed unless in the best :data:`KEEP_BEST` %. The study is an Optuna journal
``docs/assets/reproduction/band_fit/<reading>/study.journal``; ``trials.csv`` beside it.

``evaluate`` runs the best complete trial on every one of the paper's 8 290 known cells
at :data:`EVAL_SEEDS`, seeds no fit saw, and keeps the runs (``runs.csv.gz``).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import pandas as pd  # noqa: E402

from swarmphys.experiments.reproduce import band_fits as bf  # noqa: E402
from swarmphys.experiments.reproduce import calibrate as cal  # noqa: E402
from swarmphys.experiments.reproduce import fit  # noqa: E402
from swarmphys.experiments.reproduce.band_fits import (  # noqa: E402
    EVAL_SEEDS,
    FIT_SEEDS,
    PARAMS,
    READINGS,
    SCENARIO,
    STARTUP,
    fit_cells,
)
from swarmphys.experiments.reproduce.paper import W1, W2, known_cells  # noqa: E402

ASSETS = ROOT / "docs" / "assets" / "reproduction" / "band_fit"
KEEP_BEST = 30.0
"""A trial goes past its first seed only when its loss there is in the best 30 % of the
earlier trials' (Optuna's percentile pruner; the median's 50 % cost a third more)."""
PART = 1000
"""Runs built at once by one ``run_batch`` call (≈ 0.6 MB each before it runs)."""
KEEP = ("arrived", "last_arrival_step", "robot_robot_episodes")


def run_cells(values: dict, reading: str, cells, seeds) -> tuple[list[list[dict]], int]:
    """Every cell at every seed through ``run_batch``: per cell its runs' metrics, and
    how many runs left the compiled path (0 expected)."""
    import swarmphys
    from swarmphys.output.report import flat_metrics

    ov = [*READINGS[reading], *cal.overrides_for(values)]
    runs: list[list[dict]] = [[] for _ in cells]
    general = 0
    for seed in seeds:
        reps = []
        for a in range(0, len(cells), PART):   # a Simulation a run is built first: bound them
            reps += swarmphys.run_batch(SCENARIO, seeds=[seed], overrides=[
                [*ov, f"{W1}={c.w1}", f"{W2}={c.w2}"] for c in cells[a:a + PART]])
        for cell_runs, r in zip(runs, reps):
            general += r.get("step_path") != "compiled"
            m = flat_metrics(r)
            cell_runs.append({**{k: m.get(k) for k in KEEP}, "status": "ok", "seed": seed})
    return runs, general


def start_values() -> dict:
    from swarmphys.cli.common import scenario_file
    from swarmphys.spec.loading import read_yaml_file

    _, data, _ = read_yaml_file(scenario_file(SCENARIO))
    return cal.start_values(data, PARAMS)[0]


def summary(m: dict) -> dict:
    return {k: m.get(k) for k in ("mae", "zero_mean", "nll", "rho", "rho_term", "steps_err",
                                  "claims_missed_seeds", "recall", "precision", "nll_sum",
                                  "steps_nll", "rho_nll", "claims_nll", "rho_cells")}


def study_dir(reading: str, loss: str) -> Path:
    """A study's asset folder: ``<reading>/`` for the per-cell score loss of the first
    band fits, ``summed/<reading>/`` for :data:`.fit.SUMMED_WEIGHTS`."""
    return ASSETS / reading if loss == "score" else ASSETS / loss / reading


def open_study(reading: str, loss: str, worker: int = 0):
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    out = study_dir(reading, loss)
    out.mkdir(parents=True, exist_ok=True)
    storage = JournalStorage(JournalFileBackend(str(out / "study.journal")))
    # each worker its own sampler seed: the same seed would draw the same random starts
    seed = list(READINGS).index(reading) + 100 * worker
    return optuna.create_study(
        study_name=reading, storage=storage, load_if_exists=True, direction="minimize",
        sampler=optuna.samplers.TPESampler(seed=seed, n_startup_trials=STARTUP),
        pruner=optuna.pruners.PercentilePruner(KEEP_BEST, n_startup_trials=8))


def do_fit(reading: str, trials: int, loss: str = "summed", jobs: int = 1) -> None:
    """``jobs`` worker processes on the study's one journal until ``trials`` trials have
    finished in all; then the trial table and ``fit.json`` (wall time, the workers' CPU
    time from the kernel's child accounting, trials)."""
    import resource
    import subprocess

    import optuna

    optuna.logging.set_verbosity(optuna.logging.ERROR)
    study = open_study(reading, loss)
    if not study.trials:
        study.enqueue_trial(start_values())
    out = study_dir(reading, loss)
    wall0 = time.time()
    procs = [subprocess.Popen([sys.executable, __file__, "worker", reading, "--loss", loss,
                               "--trials", str(trials), "--worker", str(k)])
             for k in range(jobs)]
    codes = [p.wait() for p in procs]
    wall = time.time() - wall0
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    write_trials(study, out)
    log = out / "fit.json"
    runs = json.loads(log.read_text(encoding="utf-8"))["sessions"] if log.is_file() else []
    runs.append({"jobs": jobs, "trials_after": sum(t.state.is_finished() for t in study.trials),
                 "wall_s": round(wall, 1), "cpu_s": round(ru.ru_utime + ru.ru_stime, 1),
                 "exit_codes": codes, "started_utc": time.strftime(
                     "%Y-%m-%d %H:%M:%S", time.gmtime(wall0))})
    log.write_text(json.dumps({"reading": reading, "loss": loss, "sessions": runs}, indent=1)
                   + "\n", encoding="utf-8")
    if any(codes):
        raise SystemExit(f"a worker failed: exit codes {codes}")


def do_worker(reading: str, trials: int, loss: str, worker: int) -> None:
    """One trial process: trials of the study until ``trials`` have finished in all (the
    other workers' included)."""
    import numba
    import optuna
    from optuna.study import MaxTrialsCallback
    from optuna.trial import TrialState

    numba.set_num_threads(1)
    optuna.logging.set_verbosity(optuna.logging.ERROR)
    study = open_study(reading, loss, worker)
    out = study_dir(reading, loss)
    cells, _ = fit_cells()
    weights = fit.LOSSES[loss]
    cell_weights = fit.region_weights(cells, [fit.parse_block(b) for b in bf.HOLD_OUT])

    def objective(trial) -> float:
        values = {n: trial.suggest_float(n, cal.PARAMS[n].low, cal.PARAMS[n].high,
                                         log=cal.PARAMS[n].log) for n in PARAMS}
        t0 = time.process_time()
        runs: list[list[dict]] = [[] for _ in cells]
        general = 0
        for i, seed in enumerate(FIT_SEEDS):
            more, g = run_cells(values, reading, cells, [seed])
            general += g
            for r, x in zip(runs, more):
                r.extend(x)
            if 0 < i < len(FIT_SEEDS) - 1:   # pruned after the first seed only
                continue
            m = fit.measures(cells, runs, cell_weights)
            value = fit.loss(m, weights)
            trial.set_user_attr("cpu_s", time.process_time() - t0)
            trial.set_user_attr("general_runs", general)
            trial.set_user_attr("worker", worker)
            for k, v in summary(m).items():
                trial.set_user_attr(k, None if v is None or not math.isfinite(v) else v)
            trial.report(value, i)
            if i == 0 and trial.should_prune():
                raise optuna.TrialPruned()
        return value

    t0 = time.process_time()

    def progress(study, t) -> None:
        print(f"{reading} w{worker} trial {t.number} {t.state.name} loss "
              f"{t.value if t.value is not None else t.user_attrs.get('nll_sum')} "
              f"cpu {t.user_attrs.get('cpu_s', 0):.1f} s rho {t.user_attrs.get('rho')} "
              f"total {time.process_time() - t0:.0f} s", flush=True)
        if worker == 0 and t.number % 10 == 0:
            write_trials(study, out)

    done = sum(t.state.is_finished() for t in study.trials)
    if done < trials:
        study.optimize(objective, callbacks=[progress, MaxTrialsCallback(
            trials, states=(TrialState.COMPLETE, TrialState.PRUNED, TrialState.FAIL))])


def trial_rows(study) -> list[dict]:
    rows = []
    for t in study.trials:
        if not t.state.is_finished():
            continue
        last = max(t.intermediate_values.items(), default=(None, None))
        rows.append({"number": t.number, "state": t.state.name,
                     "loss": t.value if t.value is not None else last[1],
                     "seeds_run": last[0] + 1 if last[0] is not None else 0,
                     **t.params, **t.user_attrs})
    return rows


def write_trials(study, out: Path) -> None:
    rows = trial_rows(study)
    if not rows:
        return
    keys = list(dict.fromkeys(k for r in rows for k in r))
    with open(out / "trials.csv", "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, keys)
        w.writeheader()
        w.writerows(rows)


def best_trial(reading: str) -> dict:
    rows = pd.read_csv(ASSETS / reading / "trials.csv")
    done = rows[rows["state"] == "COMPLETE"]
    return done.loc[done["loss"].idxmin()].to_dict()


def do_evaluate(reading: str, start: bool = False) -> None:
    """The best complete trial (or, with ``start``, the start scenario itself) on all
    known cells at the fresh seeds; ``runs.csv.gz`` in the asset folder."""
    import numba

    numba.set_num_threads(1)
    values = start_values() if start else {n: float(best_trial(reading)[n]) for n in PARAMS}
    cells = list(known_cells().values())
    t0 = time.process_time()
    runs, general = run_cells(values, reading, cells, EVAL_SEEDS)
    cpu = time.process_time() - t0
    rows = [{W1: c.w1, W2: c.w2, **r} for c, rs in zip(cells, runs) for r in rs]
    df = pd.DataFrame(rows)[[W1, W2, "seed", *KEEP, "status"]].sort_values([W1, W2, "seed"])
    name = "start" if start else "best"
    out = ASSETS / reading
    out.mkdir(parents=True, exist_ok=True)
    df.to_csv(out / f"fresh_{name}.csv.gz", index=False,
              compression={"method": "gzip", "mtime": 0})
    (out / f"fresh_{name}.json").write_text(json.dumps(
        {"reading": reading, "overrides": READINGS[reading], "values": values,
         "seeds": list(EVAL_SEEDS), "cells": len(cells), "cpu_s": round(cpu, 1),
         "general_runs": general}, indent=1) + "\n", encoding="utf-8")
    print(f"{reading} {name}: {len(df)} runs, {cpu:.0f} s CPU, {general} off the compiled "
          "path")


def do_lines(reading: str, start: bool = False) -> None:
    """Claim 7's runs: the cells of :data:`.band_fits.LINES` (lines of constant w1/w2)
    at the fresh seeds, each run's robot–robot episodes split into those between two
    moving robots and those with a wreck (:func:`.claims.moving_episodes` on its
    events); ``lines_<best|start>.csv`` in the asset folder."""
    from dataclasses import asdict

    from swarmphys.core.simulation import Simulation
    from swarmphys.experiments.reproduce.claims import MOVING, moving_episodes
    from swarmphys.spec.loading import load_scenario

    values = start_values() if start else {n: float(best_trial(reading)[n]) for n in PARAMS}
    ov = [*READINGS[reading], *cal.overrides_for(values)]
    rows = []
    t0 = time.process_time()
    for w1, w2 in bf.line_cells():
        for seed in EVAL_SEEDS:
            sim = Simulation(load_scenario(SCENARIO, [*ov, f"{W1}={w1}", f"{W2}={w2}"],
                                           seed=seed))
            sim.run()
            ev = pd.DataFrame([asdict(e) for e in sim.collisions.events],
                              columns=["step", "category", "robot", "other", "episode",
                                       "crash"])
            split = moving_episodes(ev)
            rep = sim.report()
            rows.append({W1: w1, W2: w2, "seed": seed, "arrived": rep["robots"]["arrived"],
                         "last_arrival_step": rep["last_arrival_step"],
                         "robot_robot_episodes": rep["collisions"]["robot_robot"]["episodes"],
                         MOVING: split["moving"], "with_wreck": split["with_wreck"],
                         "status": "ok"})
    name = "start" if start else "best"
    pd.DataFrame(rows).to_csv(ASSETS / reading / f"lines_{name}.csv", index=False)
    print(f"{reading} {name}: {len(rows)} runs on lines, "
          f"{time.process_time() - t0:.0f} s CPU")


def doc_blocks() -> dict[str, str]:
    """The guide's generated blocks from the assets (``<!-- band:NAME -->``)."""
    readings = [r for r in READINGS if bf.load(ASSETS, r) is not None]
    runs = {"start": pd.read_csv(ASSETS / "default" / "fresh_start.csv.gz"),
            **{r: bf.load(ASSETS, r)["fresh"] for r in readings}}
    lines = {bf.LABELS[k]: pd.read_csv(f) for k, f in
             [("start", ASSETS / "default" / "lines_start.csv"),
              *((r, ASSETS / r / "lines_best.csv") for r in readings)] if f.is_file()}
    return {"fits": bf.fits_markdown(ASSETS, readings),
            "claim7": bf.claim_7_markdown(lines),
            "headline": bf.headline_markdown({bf.LABELS[k]: v for k, v in runs.items()}),
            "held": bf.held_out_markdown(runs)}


def do_doc() -> None:
    from fresh_targets import GUIDE, replace_blocks

    text = replace_blocks(GUIDE.read_text(encoding="utf-8"), doc_blocks(), "band")
    GUIDE.write_text(text, encoding="utf-8")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    f = sub.add_parser("fit")
    f.add_argument("reading", choices=list(READINGS))
    f.add_argument("--trials", type=int, default=200)
    f.add_argument("--loss", choices=list(fit.LOSSES), default="summed")
    f.add_argument("--jobs", type=int, default=1, help="trial processes on the one journal")
    w = sub.add_parser("worker")
    w.add_argument("reading", choices=list(READINGS))
    w.add_argument("--trials", type=int, default=200)
    w.add_argument("--loss", choices=list(fit.LOSSES), default="summed")
    w.add_argument("--worker", type=int, default=0)
    e = sub.add_parser("evaluate")
    e.add_argument("reading", choices=list(READINGS))
    e.add_argument("--start", action="store_true",
                   help="the start scenario's values instead of the best trial's")
    li = sub.add_parser("lines")
    li.add_argument("reading", choices=list(READINGS))
    li.add_argument("--start", action="store_true")
    sub.add_parser("doc")
    args = ap.parse_args(argv)
    if args.cmd == "doc":
        do_doc()
    elif args.cmd == "lines":
        do_lines(args.reading, args.start)
    elif args.cmd == "fit":
        do_fit(args.reading, args.trials, args.loss, args.jobs)
    elif args.cmd == "worker":
        do_worker(args.reading, args.trials, args.loss, args.worker)
    else:
        do_evaluate(args.reading, args.start)


if __name__ == "__main__":
    main()
