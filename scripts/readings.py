"""Issue 21's readings table (docs/guide/reproduction.md, "Readings tried"): each reading
of the paper, and the pairs of the best, in one contact model (``--model``: the kinematic
twin, on the compiled whole run, or the rigid twin, run by run), uncalibrated and after a
short calibration, on the band-aware grid of
:func:`swarmphys.experiments.reproduce.readings_table.grid` at fresh seeds 201–205,
through ``swarmphys.run_batch``.

    python scripts/readings.py run [NAME ...]     # uncalibrated: start.csv.gz
    python scripts/readings.py fit [NAME ...]     # short fit, then its best: fit.csv.gz
                                                  # (default: readings_table.FITTED)
    python scripts/readings.py --model rigid run  # the same on rigid bodies
    python scripts/readings.py --model rigid fit  # the rigid short fits
    python scripts/readings.py doc                # the guide's tables, both models

Assets: ``docs/assets/reproduction/readings/grid/<name>/`` (kinematic) and
``grid_rigid/<name>/`` (rigid): runs, ``trials.csv``, ``study.journal``, ``meta.json``
(values, seeds, CPU seconds).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import pandas as pd  # noqa: E402

from swarmphys.experiments.reproduce import calibrate as cal  # noqa: E402
from swarmphys.experiments.reproduce import fit  # noqa: E402
from swarmphys.experiments.reproduce import readings_table as rt  # noqa: E402
from swarmphys.experiments.reproduce.band_fits import PARAMS  # noqa: E402
from swarmphys.experiments.reproduce.paper import W1, W2  # noqa: E402

READINGS = ROOT / "docs" / "assets" / "reproduction" / "readings"
ASSETS = READINGS / rt.FOLDERS["kinematic"]
GUIDE = ROOT / "docs" / "guide" / "reproduction.md"


def runs(model: str, overrides, cells, seeds) -> tuple[pd.DataFrame, int]:
    return rt.run_grid(rt.SCENARIOS[model], overrides, cells, seeds)


def start_values(model: str) -> dict:
    from swarmphys.cli.common import scenario_file
    from swarmphys.spec.loading import read_yaml_file

    _, data, _ = read_yaml_file(scenario_file(rt.SCENARIOS[model]))
    return cal.start_values(data, PARAMS)[0]


def save(model: str, name: str, kind: str, df: pd.DataFrame, meta: dict) -> None:
    out = READINGS / rt.FOLDERS[model] / name
    out.mkdir(parents=True, exist_ok=True)
    df.sort_values([W1, W2, "seed"]).to_csv(out / f"{kind}.csv.gz", index=False,
                                            compression={"method": "gzip", "mtime": 0})
    (out / f"{kind}.json").write_text(json.dumps(meta, indent=1) + "\n", encoding="utf-8")


def do_run(model: str, name: str) -> None:
    overrides = list(rt.readings(model)[name])
    t0 = time.process_time()
    df, general = runs(model, overrides, rt.grid(), rt.EVAL_SEEDS)
    cpu = time.process_time() - t0
    meta = {"reading": name, "overrides": overrides, "values": None,
            "seeds": list(rt.EVAL_SEEDS), "cells": len(rt.grid()), "cpu_s": round(cpu, 1),
            "general_runs": general}
    save(model, name, "start", df, meta if model == "kinematic" else
         {"model": model, "scenario": rt.SCENARIOS[model], **meta})
    print(f"{model} {name} start: {len(df)} runs, {cpu:.0f} s CPU", flush=True)


def sampler_seed(name: str) -> int:
    """A row's TPE seed: its place among the kinematic rows, so a reading's rigid fit
    draws as its kinematic fit did (the rigid rows leave out ``detection_step``, which
    would shift every pair after it by one)."""
    return list(rt.readings("kinematic")).index(name)


def complete(study) -> int:
    return sum(t.state.name == "COMPLETE" for t in study.trials)


def open_study(journal: Path, name: str, start: dict):
    """A row's study in its journal, new or resumed after a kill.

    Resumed: the trial the killed process left RUNNING is marked FAIL (one process a
    row, so none is still alive) and not counted; the start values are enqueued only
    while no trial has completed and none waits, so they run once, first; the sampler's
    seed moves on by the trials already drawn, so the resumed random draws do not
    repeat the first session's (a new study keeps :func:`sampler_seed`)."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.ERROR)
    url = f"journal:{journal}"
    try:   # create_study(load_if_exists=True) appends a "create study" entry every call
        study = optuna.load_study(study_name=name, storage=cal.storage_of(url))
    except KeyError:
        study = optuna.create_study(study_name=name, storage=cal.storage_of(url),
                                    direction="minimize")
    cal.fail_running(url, name)
    drawn = len(study.trials)
    study = optuna.load_study(study_name=name, storage=cal.storage_of(url),
                              sampler=optuna.samplers.TPESampler(
                                  seed=sampler_seed(name) + 1000 * drawn,
                                  n_startup_trials=rt.STARTUP))
    if not complete(study) and not any(t.state.name == "WAITING" for t in study.trials):
        study.enqueue_trial(start)
    return study


def do_fit(model: str, name: str, trials: int) -> None:
    overrides = list(rt.readings(model)[name])
    out = READINGS / rt.FOLDERS[model] / name
    out.mkdir(parents=True, exist_ok=True)
    cells = rt.known_grid()
    where = [(c.w1, c.w2) for c in cells]
    study = open_study(out / "study.journal", name, start_values(model))
    t_all = time.process_time()

    def objective(trial) -> float:
        values = {n: trial.suggest_float(n, cal.PARAMS[n].low, cal.PARAMS[n].high,
                                         log=cal.PARAMS[n].log) for n in PARAMS}
        t0 = time.process_time()
        df, general = runs(model, [*overrides, *cal.overrides_for(values)], where,
                           rt.FIT_SEEDS)
        by = {k: g for k, g in df.groupby([W1, W2], sort=False)}
        per = [[{"arrived": int(r.arrived), "seed": int(r.seed),
                 "robot_robot_episodes": r.robot_robot_episodes,
                 "last_arrival_step": None if pd.isna(r.last_arrival_step)
                 else float(r.last_arrival_step)}
                for r in by[k].itertuples(index=False)] for k in where]
        m = fit.measures(cells, per)
        value = fit.loss(m, fit.SCORE_WEIGHTS)
        trial.set_user_attr("cpu_s", time.process_time() - t0)
        trial.set_user_attr("general_runs", general)
        for k in ("nll", "rho", "steps_err", "claims_missed_seeds", "mae"):
            v = m.get(k)
            trial.set_user_attr(k, None if v is None or v != v else float(v))
        return value

    left = trials - complete(study)
    if left > 0:
        study.optimize(objective, n_trials=left)
    rows = [{"number": t.number, "loss": t.value, **t.params, **t.user_attrs}
            for t in study.trials if t.state.name == "COMPLETE"]
    pd.DataFrame(rows).to_csv(out / "trials.csv", index=False)
    best = min(rows, key=lambda r: r["loss"])
    values = {n: float(best[n]) for n in PARAMS}
    fit_cpu = time.process_time() - t_all
    t0 = time.process_time()
    df, general = runs(model, [*overrides, *cal.overrides_for(values)], rt.grid(),
                       rt.EVAL_SEEDS)
    meta = {"reading": name, "overrides": overrides, "values": values,
            "best_trial": best["number"], "seeds": list(rt.EVAL_SEEDS),
            "fit_seeds": list(rt.FIT_SEEDS), "cells": len(rt.grid()),
            "fit_cells": len(cells), "fit_cpu_s": round(fit_cpu, 1),
            "cpu_s": round(time.process_time() - t0, 1), "general_runs": general}
    save(model, name, "fit", df, meta if model == "kinematic" else
         {"model": model, "scenario": rt.SCENARIOS[model], **meta, "trials": len(rows),
          "trials_cpu_s": round(sum(r["cpu_s"] for r in rows), 1),
          "sampler_seed": sampler_seed(name)})
    print(f"{model} {name} fit: {len(rows)} trials, best {best['loss']:.3f} (start "
          f"{rows[0]['loss']:.3f}), {fit_cpu:.0f} s CPU", flush=True)


def do_doc() -> None:
    from fresh_targets import replace_blocks

    text = replace_blocks(GUIDE.read_text(encoding="utf-8"), {
        "table": rt.table_markdown(ASSETS),
        "rigid_table": rt.table_markdown(READINGS / rt.FOLDERS["rigid"], "rigid"),
        "rigid_fits": rt.fits_markdown(READINGS / rt.FOLDERS["rigid"], "rigid",
                                       start_values("rigid"))},
        "readings")
    GUIDE.write_text(text, encoding="utf-8")


def main(argv=None) -> None:
    import numba

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cmd", choices=("run", "fit", "doc"))
    ap.add_argument("names", nargs="*", help="readings (default: all)")
    ap.add_argument("--trials", type=int, default=rt.TRIALS)
    ap.add_argument("--model", choices=tuple(rt.SCENARIOS), default="kinematic")
    args = ap.parse_args(argv)
    if args.cmd == "doc":
        return do_doc()
    known = rt.readings(args.model)
    unknown = [n for n in args.names if n not in known]
    if unknown:   # before any run, so a typo at the end does not cost the runs before it
        why = rt.NOT_RIGID.get(unknown[0]) if args.model == "rigid" else None
        ap.error(f"reading {unknown[0]!r} has no {args.model} row: {why}" if why else
                 f"unknown reading {unknown[0]!r}; known: {', '.join(known)}")
    numba.set_num_threads(1)
    for name in args.names or list(known if args.cmd == "run" else rt.FITTED):
        do_run(args.model, name) if args.cmd == "run" else do_fit(args.model, name,
                                                                   args.trials)


if __name__ == "__main__":
    main()
