"""Issue 21's band-aware fits of the kinematic twin, one study per reading of the paper,
on the compiled whole run (``swarmphys.run_batch``: 4.0–4.3 ms of CPU a run, against
5.1–5.3 ms run by run as ``calibrate``'s workers do, kernels loaded), and their headline
on fresh seeds over the whole known region (docs/guide/reproduction.md, "Band-aware
fits").

    python scripts/band_fit.py fit default --jobs 2 --trials 200   # 2 processes, one journal
    python scripts/band_fit.py curve                               # convergence.csv / .png
    python scripts/band_fit.py evaluate default --loss summed      # best trial, fresh seeds
    python scripts/band_fit.py profile default                     # the loss along each value
    python scripts/band_fit.py bootstrap                           # the best values, bootstrapped
    python scripts/band_fit.py bootstrap rigid --jobs 2            # a rigid study's, 2 processes
    python scripts/band_fit.py rigid-cost                          # what a rigid trial costs
    python scripts/band_fit.py doc                                 # the guide's tables

A study minimises ``fit.loss`` with :data:`.fit.LOSSES` ``[--loss]`` (``summed``, the
default: the scoring rule's nll summed over the cells, each weighted by its stratum's
share of the known region, + the steps, ρ and claims in nats; ``score``: the first band
fits' per-cell loss) on the stratified band sample (:func:`.fit.band_sample`: 1 000
known cells, 300 of them band zeros) less the held-out blocks :data:`HOLD_OUT`, at the
fit seeds :data:`FIT_SEEDS`; the ranges of :data:`.calibrate.PARAMS`; TPE, its first
trial the start scenario's own values, then :data:`STARTUP` random draws per worker
process (the several starts; each worker its own sampler seed), pruned after the first
seed unless in the best :data:`KEEP_BEST` %. The study is an Optuna journal
``docs/assets/reproduction/band_fit/[summed/]<reading>/study.journal`` shared by the
``--jobs`` worker processes; ``trials.csv`` and ``fit.json`` (wall and CPU time) beside it.

``evaluate`` runs the best complete trial on every one of the paper's 8 290 known cells
at :data:`EVAL_SEEDS`, seeds no fit saw, and keeps the runs (``fresh_best.csv.gz``).
"""

from __future__ import annotations

import argparse
import csv
import functools
import json
import math
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from swarmphys.experiments.reproduce import band_fits as bf  # noqa: E402
from swarmphys.experiments.reproduce import calibrate as cal  # noqa: E402
from swarmphys.experiments.reproduce import fit  # noqa: E402
from swarmphys.experiments.reproduce.band_fits import (  # noqa: E402
    EVAL_SEEDS,
    FIT_SEEDS,
    PARAMS,
    READINGS,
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


def run_cells(values: dict, reading: str, cells, seeds, scenario: str | None = None
              ) -> tuple[list[list[dict]], int]:
    """Every cell at every seed through ``run_batch``: per cell its runs' metrics, and
    how many runs left the compiled path (0 expected on the kinematic twin). The
    scenario is the reading's own (:func:`.band_fits.scenario_of`) unless given."""
    import swarmphys
    from swarmphys.output.report import flat_metrics

    scenario = scenario or bf.scenario_of(reading)
    ov = [*bf.overrides_of(reading), *cal.overrides_for(values)]
    runs: list[list[dict]] = [[] for _ in cells]
    general = 0
    for seed in seeds:
        reps = []
        for a in range(0, len(cells), PART):   # a Simulation a run is built first: bound them
            reps += swarmphys.run_batch(scenario, seeds=[seed], overrides=[
                [*ov, f"{W1}={c.w1}", f"{W2}={c.w2}"] for c in cells[a:a + PART]])
        for cell_runs, r in zip(runs, reps):
            general += r.get("step_path") != "compiled"
            m = flat_metrics(r)
            cell_runs.append({**{k: m.get(k) for k in KEEP}, "status": "ok", "seed": seed})
    return runs, general


def start_values(reading: str = "default") -> dict:
    from swarmphys.cli.common import scenario_file
    from swarmphys.spec.loading import read_yaml_file

    _, data, _ = read_yaml_file(scenario_file(bf.scenario_of(reading)))
    return cal.start_values(data, PARAMS)[0]


def summary(m: dict) -> dict:
    return {k: m.get(k) for k in ("mae", "zero_mean", "nll", "rho", "rho_term", "steps_err",
                                  "claims_missed_seeds", "recall", "precision", "nll_sum",
                                  "steps_nll", "rho_nll", "claims_nll", "rho_cells")}


def study_dir(reading: str, loss: str) -> Path:
    """A study's asset folder: ``<reading>/`` for the per-cell score loss of the first
    band fits, ``summed/<reading>/`` for :data:`.fit.SUMMED_WEIGHTS`."""
    return ASSETS / reading if loss == "score" else ASSETS / loss / reading


def journal(reading: str, loss: str):
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    out = study_dir(reading, loss)
    out.mkdir(parents=True, exist_ok=True)
    return JournalStorage(JournalFileBackend(str(out / "study.journal")))


def read_study(reading: str, loss: str):
    """The study, only read: ``create_study(load_if_exists=True)`` appends a "create
    study" entry to the journal at each call before it finds the study there."""
    import optuna

    return optuna.load_study(study_name=reading, storage=journal(reading, loss))


def open_study(reading: str, loss: str, worker: int = 0):
    import optuna

    storage = journal(reading, loss)
    # each worker its own sampler seed: the same seed would draw the same random starts
    seed = [*READINGS, *bf.RIGID_FITS].index(reading) + 100 * worker
    return optuna.create_study(
        study_name=reading, storage=storage, load_if_exists=True, direction="minimize",
        sampler=optuna.samplers.TPESampler(seed=seed, n_startup_trials=STARTUP),
        pruner=optuna.pruners.PercentilePruner(KEEP_BEST, n_startup_trials=8))


STOP = "STOP"
"""A file of this name in the study's folder stops its workers, each after its current
trial (the trial finishes and is written whole; a killed worker would leave its trial
RUNNING in the journal for ever, its CPU spent for nothing)."""


def do_fit(reading: str, trials: int, loss: str = "summed", jobs: int = 1,
           first_worker: int = 0) -> None:
    """``jobs`` worker processes on the study's one journal until ``trials`` trials have
    finished in all, or until :data:`STOP` appears; then the trial table and ``fit.json``
    (wall time, the workers' CPU time from the kernel's child accounting, trials).
    Workers are numbered from ``first_worker``: a resumed study's new workers take new
    numbers, so their sampler seeds differ from the earlier sessions'."""
    import resource
    import subprocess

    import optuna

    out = study_dir(reading, loss)
    optuna.logging.set_verbosity(optuna.logging.ERROR)
    study = open_study(reading, loss)
    if not study.trials:
        for values in first_trials(reading, loss):
            study.enqueue_trial(values)
    (out / STOP).unlink(missing_ok=True)
    wall0 = time.time()
    procs = [subprocess.Popen([sys.executable, __file__, "worker", reading, "--loss", loss,
                               "--trials", str(trials), "--worker", str(k),
                               "--writer", str(first_worker)])
             for k in range(first_worker, first_worker + jobs)]
    codes = [p.wait() for p in procs]
    wall = time.time() - wall0
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    write_trials(study, out)
    log = out / "fit.json"
    runs = json.loads(log.read_text(encoding="utf-8"))["sessions"] if log.is_file() else []
    (out / STOP).unlink(missing_ok=True)
    runs.append({"jobs": jobs, "first_worker": first_worker,
                 "trials_after": sum(t.state.is_finished() for t in study.trials),
                 "trials_total": len(study.trials),
                 "wall_s": round(wall, 1), "cpu_s": round(ru.ru_utime + ru.ru_stime, 1),
                 "exit_codes": codes, "started_utc": time.strftime(
                     "%Y-%m-%d %H:%M:%S", time.gmtime(wall0))})
    log.write_text(json.dumps({"reading": reading, "loss": loss, "sessions": runs}, indent=1)
                   + "\n", encoding="utf-8")
    if any(codes):
        raise SystemExit(f"a worker failed: exit codes {codes}")


def first_trials(reading: str, loss: str) -> list[dict]:
    """A new study's enqueued trials: the start scenario's values, then the best complete
    trial of each study of :data:`.band_fits.MORE_STARTS` (it must have a trial table)."""
    return [start_values(reading), *({n: float(best_trial(r, loss)[n]) for n in PARAMS}
                                     for r in bf.MORE_STARTS.get(reading, ()))]


def more_starts(reading: str, trials: pd.DataFrame, loss: str = "summed"
                ) -> list[tuple[str, int]]:
    """Which trial of which study each enqueued start after trial 0 was (trial k of
    ``trials`` for the k-th study of :data:`.band_fits.MORE_STARTS`): the study's trial
    with the same eight values, found in its trial table (a resumed study's best may have
    moved since)."""
    out = []
    for k, other in enumerate(bf.MORE_STARTS.get(reading, ()), 1):
        mine = trials[trials["number"] == k]
        theirs = pd.read_csv(study_dir(other, loss) / "trials.csv")
        same = np.isclose(theirs[list(PARAMS)].to_numpy(), mine[list(PARAMS)].to_numpy(),
                          rtol=1e-12, atol=0).all(axis=1)   # csv text, parsed twice
        if mine.empty or not same.any():
            raise ValueError(f"{reading}: trial {k} is no trial of the {other} study")
        out.append((other, int(theirs.loc[same, "number"].iloc[0])))
    return out


def stop_on_file(out: Path):
    """An Optuna callback: after each trial, stop the worker's loop when :data:`STOP` is
    in ``out`` (``study.stop``: the trial just finished is written whole first)."""
    def callback(study, trial) -> None:
        if (out / STOP).is_file():
            study.stop()
    return callback


def do_worker(reading: str, trials: int, loss: str, worker: int, writer: int = 0) -> None:
    """One trial process: trials of the study until ``trials`` have finished in all (the
    other workers' included) or :data:`STOP` appears; worker ``writer`` rewrites the trial
    table every 10 trials."""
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
    cell_weights = bf.cell_weights(cells)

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
        if worker == writer and t.number % 10 == 0:
            write_trials(study, out)

    done = sum(t.state.is_finished() for t in study.trials)
    if done < trials:
        study.optimize(objective, callbacks=[progress, stop_on_file(out), MaxTrialsCallback(
            trials, states=(TrialState.COMPLETE, TrialState.PRUNED, TrialState.FAIL))])


PROFILE_STEPS = (-0.15, -0.05, 0.05, 0.15)
"""The profile's offsets from the best value, as a share of the value's range (of its
logarithm for a log-scaled value)."""


def fit_loss(values: dict, reading: str, loss: str) -> dict:
    """The fit's loss and its terms for ``values``: every fit cell at every fit seed."""
    cells, _ = fit_cells()
    runs, general = run_cells(values, reading, cells, FIT_SEEDS)
    m = fit.measures(cells, runs, bf.cell_weights(cells))
    return {"loss": fit.loss(m, fit.LOSSES[loss]), "general_runs": general, **summary(m)}


def fit_refusal(reading: str, loss: str, jobs: int, first_worker: int) -> str | None:
    """Why ``fit`` must not start these workers (for ``ap.error``: exit 2 before anything
    runs), or None."""
    if first_worker < 0 or jobs < 1:
        return (f"--first-worker {first_worker}, --jobs {jobs}: expected a worker number "
                "≥ 0 and at least one job")
    out = study_dir(reading, loss)
    used = used_workers(out)
    again = sorted(used & set(range(first_worker, first_worker + jobs)))
    if again:
        return (f"{out / 'fit.json'}: worker(s) {again} already ran on this study (their "
                f"sampler seeds would repeat); expected --first-worker {max(used) + 1} "
                "or higher")
    return None


def bootstrap_refusal(readings: list[str], loss: str = "summed") -> str | None:
    """The first study without a trial table to bootstrap, as ``ap.error``'s message."""
    for r in readings:
        table = study_dir(r, loss) / "trials.csv"
        if not table.is_file():
            return f"{table}: no trial table; run 'band_fit.py fit {r}' first"
    return None


def used_workers(out: Path) -> set[int]:
    """The worker numbers the study's earlier sessions ran (``fit.json``): a new session
    that reused one would draw that worker's random starts again."""
    log = out / "fit.json"
    if not log.is_file():
        return set()
    return {k for run in json.loads(log.read_text(encoding="utf-8"))["sessions"]
            for k in range(run.get("first_worker", 0),
                           run.get("first_worker", 0) + run.get("jobs", 1))}


def write_table(rows: list[dict], path: Path) -> None:
    """A resumable table written whole or not at all (a temporary file, then
    ``os.replace``): a run killed mid-write leaves the last complete table, never a
    truncated line that would read back as a finished row."""
    tmp = path.with_name(path.name + ".tmp")
    pd.DataFrame(rows).to_csv(tmp, index=False)
    os.replace(tmp, path)


def finished_rows(path: Path) -> list[dict]:
    """The rows of a resumable table, without any whose loss did not survive (NaN)."""
    if not path.is_file():
        return []
    return [r for r in pd.read_csv(path).to_dict("records") if r.get("loss") == r.get("loss")]


def do_profile(reading: str, loss: str, params: list[str],
               offsets: tuple[float, ...] = PROFILE_STEPS) -> None:
    """The loss along each fitted value around the best trial, the others held at their
    best (a slice through the optimum, not a re-optimised profile): ``profile.csv``."""
    import numba

    numba.set_num_threads(1)
    out = study_dir(reading, loss)
    best = best_trial(reading, loss)
    values = {n: float(best[n]) for n in PARAMS}
    path = out / "profile.csv"
    rows = finished_rows(path)
    for p in params:
        spec = cal.PARAMS[p]
        f, g = (math.log, math.exp) if spec.log else (float, float)
        for u in offsets:
            if rows and any(r["param"] == p and r["offset"] == u for r in rows):
                continue
            x = g(f(values[p]) + u * (f(spec.high) - f(spec.low)))
            if not spec.low <= x <= spec.high:
                continue
            t0 = time.process_time()
            r = fit_loss({**values, p: x}, reading, loss)
            rows.append({"param": p, "offset": u, "value": x, "best_value": values[p],
                         "best_loss": float(best["loss"]), **r,
                         "cpu_s": round(time.process_time() - t0, 1)})
            print(f"{reading} profile {p} {u:+.2f} {x:.4g}: loss {r['loss']:.1f} "
                  f"(best {best['loss']:.1f})", flush=True)
            write_table(rows, path)


@functools.cache
def _fit_cells_and_weights() -> tuple[list, list[float]]:
    """The fit cells and their weights, built once a process (the bootstrap's tasks)."""
    cells, _ = fit_cells()
    return cells, bf.cell_weights(cells)


def _bootstrap_row(job: tuple) -> dict:
    """One (study, trial, seed) of :func:`do_bootstrap`: the trial's loss on that seed's
    runs of the fit cells (a pool worker's task; module level so it pickles)."""
    import numba

    numba.set_num_threads(1)
    reading, loss, rank, trial, seed = job
    cells, weights = _fit_cells_and_weights()
    t0 = time.process_time()
    runs, general = run_cells({n: float(trial[n]) for n in PARAMS}, reading, cells, [seed])
    m = fit.measures(cells, runs, weights)
    return {"rank": rank, "number": int(trial["number"]), "seed": seed,
            "loss": fit.loss(m, fit.LOSSES[loss]), "fit_loss": float(trial["loss"]),
            **{k: m[k] for k in ("nll_sum", "steps_nll", "rho_nll", "claims_nll", "mae",
                                 "rho")},
            "general_runs": general, "cpu_s": round(time.process_time() - t0, 2)}


def do_bootstrap(readings: list[str], loss: str = "summed", jobs: int = 1) -> None:
    """The loss table of :mod:`.best_bootstrap`: each study's :data:`~.best_bootstrap.TOP`
    best complete trials on the fit cells at each of its :data:`~.best_bootstrap.SEEDS`,
    one seed's runs at a time, seed by seed across the studies (so a stopped run still
    leaves every study the same complete seeds); ``bootstrap.csv`` in each study's
    folder, kept after every (trial, seed) and resumed from it. ``jobs`` processes run
    the (trial, seed) tasks in that order, and this one writes every row: a rigid
    study's trial-seed took 14–24 s of CPU on the general step, a kinematic one 3–6 s."""
    from concurrent.futures import ProcessPoolExecutor

    from swarmphys.experiments.reproduce import best_bootstrap as bb

    plan, jobs_of = {}, []
    for r in readings:
        t = pd.read_csv(study_dir(r, loss) / "trials.csv")
        top = t[t["state"] == "COMPLETE"].sort_values("loss").head(bb.TOP)
        path = study_dir(r, loss) / bb.FILE
        plan[r] = (path, finished_rows(path))
        jobs_of += [(r, loss, rank, trial, seed) for seed in bb.SEEDS
                    for rank, trial in enumerate(top.to_dict("records"), 1)
                    if not any(d["number"] == trial["number"] and d["seed"] == seed
                               for d in plan[r][1])]
    jobs_of.sort(key=lambda job: job[4])   # stable: seed by seed, studies and ranks in order

    def keep(job, row) -> None:
        path, done = plan[job[0]]
        done.append(row)
        write_table(done, path)
        print(f"{job[0]} trial {row['number']} (rank {row['rank']}) seed {row['seed']}: "
              f"loss {row['loss']:.1f} ({row['cpu_s']:.1f} s CPU)", flush=True)

    if jobs <= 1:
        for job in jobs_of:
            keep(job, _bootstrap_row(job))
        return
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        for job, row in zip(jobs_of, pool.map(_bootstrap_row, jobs_of)):
            keep(job, row)


def convergence(trials: pd.DataFrame) -> pd.DataFrame:
    """Per finished trial, in trial-number order: its loss (a pruned trial's after its
    first seed) and the best complete loss so far."""
    t = trials.sort_values("number")[["number", "state", "loss", "cpu_s"]].copy()
    t["best_so_far"] = t["loss"].where(t["state"] == "COMPLETE").cummin().ffill()
    t["cpu_s_so_far"] = t["cpu_s"].cumsum()
    return t


def do_curve(loss: str, readings: list[str]) -> None:
    """``convergence.csv`` per study and ``<loss>/convergence.png``: best loss against
    trials (left) and against the trials' CPU time (right: what a CPU budget such as
    the rigid study's 8 CPU-hours buys), a line per reading."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10.0, 4.0), layout="constrained")
    ax, cpu = fig.subplots(1, 2, sharey=True)
    for r in readings:
        if not (study_dir(r, loss) / "study.journal").is_file():
            continue
        write_trials(read_study(r, loss), study_dir(r, loss))
        c = convergence(pd.read_csv(study_dir(r, loss) / "trials.csv"))
        c.to_csv(study_dir(r, loss) / "convergence.csv", index=False)
        ax.step(c["number"], c["best_so_far"], where="post",
                label=bf.label(r, loss).replace("`", ""))
        colour = ax.lines[-1].get_color()
        done = c[c["state"] == "COMPLETE"]
        ax.plot(done["number"], done["loss"], ".", ms=3, alpha=0.4, color=colour)
        k = c.dropna(subset=["cpu_s_so_far"])   # a lost trial has no CPU time of its own
        cpu.step(k["cpu_s_so_far"] / 3600, k["best_so_far"], where="post", color=colour)
    # the start trial's loss and below: the random starts far above it are off the plot
    lo = min(line.get_ydata().min() for line in ax.lines[::2])
    hi = max(line.get_ydata()[0] for line in ax.lines[::2])
    ax.set_ylim(lo - 0.15 * (hi - lo), hi + 0.6 * (hi - lo))
    ax.set_xlabel("trial")
    ax.set_ylabel(f"loss ({loss}; nats)" if loss == "summed" else f"loss ({loss})")
    ax.set_title("best complete loss so far (line) and each complete trial (dots)",
                 fontsize=10)
    ax.legend()
    cpu.set_xlabel("CPU-hours of the trials so far (each trial's own CPU time)")
    cpu.set_title("best complete loss so far against CPU", fontsize=10)
    fig.savefig(ASSETS / loss / "convergence.png", dpi=110, metadata={"Software": None})


RIGID = "paper/calibrated_rigid"
RIGID_SAMPLE = 60


def do_rigid_cost() -> None:
    """What a rigid trial costs: :data:`RIGID_SAMPLE` fit cells (a fixed draw) of
    ``paper/calibrated_rigid`` at the first fit seed through ``run_batch`` (rigid runs
    take the general step), CPU time per run after 3 runs that load the kernels;
    ``rigid_cost.json``."""
    import numba

    import swarmphys

    numba.set_num_threads(1)   # as the fits' workers: spinning threads inflate CPU time
    cells, _ = fit_cells()
    pick = sorted(np.random.default_rng(0).choice(len(cells), RIGID_SAMPLE, replace=False))
    sub = [cells[i] for i in pick]
    swarmphys.run_batch(RIGID, seeds=[FIT_SEEDS[1]],   # kernels loaded (or compiled) first
                        overrides=[[f"{W1}={c.w1}", f"{W2}={c.w2}"] for c in sub[:3]])
    t0, w0 = time.process_time(), time.time()
    reps = swarmphys.run_batch(RIGID, seeds=[FIT_SEEDS[0]],
                               overrides=[[f"{W1}={c.w1}", f"{W2}={c.w2}"] for c in sub])
    cpu, wall = time.process_time() - t0, time.time() - w0
    paths = [r.get("step_path") for r in reps]
    per = cpu / len(reps)
    out = {"scenario": RIGID, "runs": len(reps), "seed": FIT_SEEDS[0], "cpu_s": round(cpu, 2),
           "wall_s": round(wall, 2), "cpu_per_run_s": round(per, 4),
           "paths": {p: paths.count(p) for p in sorted(set(map(str, paths)))},
           "fit_cells": len(cells), "fit_seeds": len(FIT_SEEDS),
           "complete_trial_cpu_s": round(per * len(cells) * len(FIT_SEEDS)),
           "pruned_trial_cpu_s": round(per * len(cells))}
    (ASSETS / "rigid_cost.json").write_text(json.dumps(out, indent=1) + "\n", encoding="utf-8")
    print(json.dumps(out))


def do_rigid_trial() -> None:
    """One complete trial of ``paper/calibrated_rigid`` as it is (its own values, no
    override) on the summed loss: every fit cell at every fit seed, its CPU time and
    loss terms; ``rigid_trial.json``."""
    import numba

    numba.set_num_threads(1)
    cells, _ = fit_cells()
    t0, w0 = time.process_time(), time.time()
    runs, general = run_cells({}, "default", cells, FIT_SEEDS, scenario=RIGID)
    cpu, wall = time.process_time() - t0, time.time() - w0
    m = fit.measures(cells, runs, bf.cell_weights(cells))
    out = {"scenario": RIGID, "runs": len(cells) * len(FIT_SEEDS), "cpu_s": round(cpu, 1),
           "wall_s": round(wall, 1), "loss": fit.loss(m, fit.SUMMED_WEIGHTS),
           "general_runs": general, **summary(m)}
    (ASSETS / "rigid_trial.json").write_text(json.dumps(out, indent=1) + "\n",
                                            encoding="utf-8")
    print(json.dumps(out))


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


def best_trial(reading: str, loss: str = "score") -> dict:
    rows = pd.read_csv(study_dir(reading, loss) / "trials.csv")
    done = rows[rows["state"] == "COMPLETE"]
    return done.loc[done["loss"].idxmin()].to_dict()


def do_evaluate(reading: str, start: bool = False, loss: str = "score") -> None:
    """The best complete trial (or, with ``start``, the start scenario itself: trial 0's
    values) on all known cells at the fresh seeds; ``fresh_<best|start>.csv.gz`` and
    ``.json`` in the study's folder."""
    import numba

    numba.set_num_threads(1)
    values = (start_values(reading) if start else
              {n: float(best_trial(reading, loss)[n]) for n in PARAMS})
    cells = list(known_cells().values())
    t0, w0 = time.process_time(), time.time()
    runs, general = run_cells(values, reading, cells, EVAL_SEEDS)
    cpu, wall = time.process_time() - t0, time.time() - w0
    rows = [{W1: c.w1, W2: c.w2, **r} for c, rs in zip(cells, runs) for r in rs]
    df = pd.DataFrame(rows)[[W1, W2, "seed", *KEEP, "status"]].sort_values([W1, W2, "seed"])
    name = "start" if start else "best"
    out = study_dir(reading, loss)
    out.mkdir(parents=True, exist_ok=True)
    df.to_csv(out / f"fresh_{name}.csv.gz", index=False,
              compression={"method": "gzip", "mtime": 0})
    (out / f"fresh_{name}.json").write_text(json.dumps(
        {"reading": reading, "overrides": list(bf.overrides_of(reading)), "values": values,
         "seeds": list(EVAL_SEEDS), "cells": len(cells), "cpu_s": round(cpu, 1),
         "general_runs": general, "scenario": bf.scenario_of(reading),
         "wall_s": round(wall, 1)}, indent=1) + "\n", encoding="utf-8")
    print(f"{reading} {name}: {len(df)} runs, {cpu:.0f} s CPU, {general} off the compiled "
          "path")


def do_lines(reading: str, start: bool = False, loss: str = "score") -> None:
    """Claim 7's runs: the cells of :data:`.band_fits.LINES` (lines of constant w1/w2)
    at the fresh seeds, each run's robot–robot episodes split into those between two
    moving robots and those with a wreck (:func:`.claims.moving_episodes` on its
    events); ``lines_<best|start>.csv`` in the asset folder."""
    from dataclasses import asdict

    from swarmphys.core.simulation import Simulation
    from swarmphys.experiments.reproduce.claims import MOVING, moving_episodes
    from swarmphys.spec.loading import load_scenario

    values = (start_values(reading) if start else
              {n: float(best_trial(reading, loss)[n]) for n in PARAMS})
    ov = [*bf.overrides_of(reading), *cal.overrides_for(values)]
    rows = []
    t0 = time.process_time()
    for w1, w2 in bf.line_cells():
        for seed in EVAL_SEEDS:
            sim = Simulation(load_scenario(bf.scenario_of(reading),
                                           [*ov, f"{W1}={w1}", f"{W2}={w2}"],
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
    pd.DataFrame(rows).to_csv(study_dir(reading, loss) / f"lines_{name}.csv", index=False)
    print(f"{reading} {name}: {len(rows)} runs on lines, "
          f"{time.process_time() - t0:.0f} s CPU")


def doc_blocks() -> dict[str, str]:
    """The guide's generated blocks from the assets (``<!-- band:NAME -->``)."""
    from swarmphys.experiments.reproduce.targets import fresh_measures

    readings = [r for r in READINGS if bf.load(ASSETS, r) is not None]
    runs = {"start": pd.read_csv(ASSETS / "default" / "fresh_start.csv.gz"),
            **{r: bf.load(ASSETS, r)["fresh"] for r in readings}}
    lines = {bf.LABELS[k]: pd.read_csv(f) for k, f in
             [("start", ASSETS / "default" / "lines_start.csv"),
              *((r, ASSETS / r / "lines_best.csv") for r in readings)] if f.is_file()}
    lines.update({bf.label(r, "summed"): pd.read_csv(f) for r in READINGS
                  if (f := ASSETS / "summed" / r / "lines_best.csv").is_file()})
    for r in bf.RIGID_FITS:
        for name, lab in (("start", bf.LABELS[f"{r}_start"]), ("best", bf.label(r, "summed"))):
            if (f := ASSETS / "summed" / r / f"lines_{name}.csv").is_file():
                lines[lab] = pd.read_csv(f)
    out = {"fits": bf.fits_markdown(ASSETS, readings),
           "claim7": bf.claim_7_markdown(lines),
           "headline": bf.headline_markdown({bf.LABELS[k]: v for k, v in runs.items()}),
           "held": bf.held_out_markdown({bf.LABELS[k]: v for k, v in runs.items()})}
    summed = {r: a for r in READINGS if (a := bf.load(ASSETS, r, "summed")) is not None}
    rigid = {r: a for r in bf.RIGID_FITS if (a := bf.load(ASSETS, r, "summed")) is not None
             and "start" in a}
    if summed:
        out["sfits"] = bf.fits_markdown(ASSETS, [*summed, *rigid], "summed")
        out["sessions"] = sessions_markdown({**summed, **rigid})
        if "default" in summed:
            starts = [("`paper/calibrated_kinematic` (trial 0 of the default study)",
                       summed["default"]["trials"], runs["start"])]
            starts += [(f"`{bf.scenario_of(r)}` (trial 0 of the {r} study)", a["trials"],
                        a["start"]) for r, a in rigid.items()]
            out["start"] = ("| the start (summed loss) | loss on fit seeds 101–103 | the "
                            "same cells, fresh seeds 201–203 |\n|---|---:|---:|\n" + "".join(
                                f"| {name} | {float(t.loc[t['number'] == 0, 'loss'].iloc[0]):.1f}"
                                f" | {bf.fresh_fit_loss(df, loss='summed')['loss']:.1f} |\n"
                                for name, t, df in starts))
        fresh = {bf.LABELS["start"]: runs["start"],
                 **{bf.label(r, "summed"): a["fresh"] for r, a in summed.items()}}
        f = {k: fresh_measures(df) for k, df in fresh.items()}
        out["targets"] = bf.targets_markdown(fresh, f)
        out["verdict"] = bf.verdict_markdown(f)
        answer = [dict(fresh), dict(f), dict.fromkeys(fresh, "kinematic")]
        trial = ASSETS / "rigid_trial.json"
        studies = {r: {"trials": (t := pd.read_csv(d / "trials.csv")), "sessions": json.loads(
            (d / "fit.json").read_text(encoding="utf-8"))["sessions"],
            "more_starts": more_starts(r, t)} for r in bf.RIGID_FITS
            if ((d := bf.folder(ASSETS, r, "summed")) / "fit.json").is_file()}
        out["rigid"] = rigid_markdown(json.loads((ASSETS / "rigid_cost.json").read_text()),
                                      summed, json.loads(trial.read_text())
                                      if trial.is_file() else None, studies)
        for r, a in rigid.items():
            fresh = {bf.LABELS[f"{r}_start"]: a["start"], bf.label(r, "summed"): a["fresh"]}
            f = {k: fresh_measures(df) for k, df in fresh.items()}
            out[f"{r}_targets"] = bf.targets_markdown(fresh, f, bf.model_of(r))
            out[f"{r}_verdict"] = bf.verdict_markdown(f, bf.model_of(r))
            out[f"{r}_change"] = rigid_change_markdown(r, a, f)
            # a reading's start is a readings-table row, not a candidate: its refit only
            cols = {k: fresh[k] for k in fresh
                    if not bf.overrides_of(r) or k == bf.label(r, "summed")}
            if set(cols) & set(answer[0]):
                raise ValueError(f"the answer's columns {sorted(set(cols) & set(answer[0]))} "
                                 "are named twice")
            for whole, part in zip(answer, (cols, {k: f[k] for k in cols},
                                            dict.fromkeys(cols, bf.model_of(r)))):
                whole.update(part)
        out["answer"] = bf.targets_markdown(*answer, held=False)    # the guide's answer
        profiles = {bf.label(r, "summed"): a["profile"] for r, a in summed.items()
                    if "profile" in a}
        if profiles:
            out["profile"] = bf.profile_markdown(profiles)
        from swarmphys.experiments.reproduce.best_bootstrap import assets_markdown

        boot = assets_markdown(ASSETS)
        if boot:
            out["bootstrap"] = boot
    return out


def rigid_markdown(cost: dict, studies: dict[str, dict], trial: dict | None = None,
                   rigid: dict[str, dict] | None = None) -> str:
    """What a rigid fit costs: the one complete rigid trial run (``rigid_trial.json``)
    when there is one, else the sample of ``rigid_cost.json``; then each rigid study, its
    sessions summed (``rigid``: name → its trials, sessions and :func:`more_starts`) and
    its best trial's fresh runs when they exist, against the kinematic studies' CPU a
    trial and the issue's 8 CPU-hours; with more than one, their CPU together."""
    t = pd.concat([a["trials"] for a in studies.values()])
    pruned = float((t["state"] == "PRUNED").mean())
    kin = float(t["cpu_s"].mean())
    complete = trial["cpu_s"] if trial else cost["complete_trial_cpu_s"]
    mean = (1 - pruned) * complete + pruned * complete / cost["fit_seeds"]
    lines = [f"- a sample: {cost['runs']} fit cells of `{cost['scenario']}` at seed "
             f"{cost['seed']}, one numba thread, kernels loaded first: "
             f"{cost['cpu_s']:.2f} s of CPU, {cost['cpu_per_run_s'] * 1000:.0f} ms a run "
             "(step path " + ", ".join(f"`{k}` × {v}" for k, v in cost["paths"].items())
             + "; a run's length goes from ≈ 170 steps to thousands with the cell, so a "
             "sample of 60 is a rough guide only);"]
    if trial:
        lines.append(
            f"- one complete trial, measured: `{trial['scenario']}` as it is on the fit "
            f"cells and seeds ({trial['runs']} runs, none on the compiled path) took "
            f"**{trial['cpu_s']:.0f} s of CPU** ({trial['wall_s']:.0f} s wall), "
            f"{trial['cpu_s'] / trial['runs'] * 1000:.0f} ms a run; its summed loss is "
            f"{trial['loss']:.1f} (mae {trial['mae']:.2f}, ρ {_rho_text(trial)}), against "
            f"{_start_loss(studies):.1f} for the kinematic start, trial 0 of the default "
            "study;")
    total = 0.0
    for r, a in (rigid or {}).items():
        tr, sessions = a["trials"], a["sessions"]
        done = tr[tr["state"] == "COMPLETE"]
        finished = int(tr["state"].isin(["COMPLETE", "PRUNED"]).sum())
        total_trials = max([len(tr), *(x.get("trials_total", 0) for x in sessions)])
        lost = int((tr["state"] == "FAIL").sum()) + total_trials - len(tr)
        cpu = sum(s["cpu_s"] for s in sessions)
        wall = sum(s["wall_s"] for s in sessions)
        best = done.loc[done["loss"].idxmin()]
        start = float(tr.loc[tr["number"] == 0, "loss"].iloc[0])
        meta = bf.folder(ASSETS, r, "summed") / "fresh_best.json"
        fresh = json.loads(meta.read_text()) if meta.is_file() else None
        total += cpu
        reading = "".join(f", `--set {o}`" for o in bf.overrides_of(r))
        starts = "".join(f"; trial {k} the best complete trial of the `{o}` study (trial "
                         f"{n})" for k, (o, n) in enumerate(a.get("more_starts", ()), 1))
        lines.append(
            f"- the rigid study `{r}` (`band_fit.py fit {r} --jobs 2`{reading}, the same "
            f"eight values from `{bf.scenario_of(r)}`'s, the top force held; trial 0 its "
            f"own values{starts}): **{total_trials} trials** "
            f"({len(done)} complete, {(tr['state'] == 'PRUNED').sum()} pruned, "
            f"{lost} lost to a killed worker) in {len(sessions)} "
            f"session{'s' if len(sessions) > 1 else ''} of 2 processes, **{wall / 60:.1f} "
            f"min of wall and {cpu / 3600:.2f} "
            f"CPU-hours** (the sessions table); best loss {best['loss']:.1f} (trial "
            f"{int(best['number'])}), the start {start:.1f}"
            "; on the convergence figure. " + (
                f"Its best trial on every known cell at fresh seeds {fresh['seeds'][0]}–"
                f"{fresh['seeds'][-1]}: {fresh['cells'] * len(fresh['seeds'])} runs, "
                f"{fresh['cpu_s'] / 60:.1f} CPU-min ({fresh['general_runs']} on the general "
                "step: rigid contacts have no compiled path);" if fresh else
                "Its best trial was not run on fresh seeds;"))
        per = cpu / max(finished, 1)
        lines.append(
            f"- a finished trial cost {per:.0f} s of CPU on average (the sessions' CPU over "
            "their complete and pruned trials, the lost trials' CPU counted): against "
            f"{kin:.1f} s for the kinematic twin ({per / kin:.1f} ×). The issue's 8 CPU-hours "
            f"buy ≈ {8 * 3600 / per:.0f} trials; this study has had {cpu / 3600:.2f} of "
            f"them ({cpu / (8 * 3600):.0%}).")
    if len(rigid or {}) > 1:
        lines.append(
            f"- the {len(rigid)} rigid studies together: **{total / 3600:.2f} CPU-hours** of "
            f"the issue's 8 ({total / (8 * 3600):.0%}), "
            f"{8 - total / 3600:.2f} short of it.")
    if not rigid:
        lines.append(
            f"- at the kinematic studies' share of pruned trials ({pruned:.0%}), a rigid "
            f"trial is ≈ {mean:.0f} s of CPU on average, against {kin:.1f} s for the "
            f"kinematic twin ({mean / kin:.1f} ×): 200 rigid trials are ≈ "
            f"{200 * mean / 3600:.1f} CPU-hours, and the issue's 8 CPU-hours buy ≈ "
            f"{8 * 3600 / mean:.0f} trials.")
    return "\n".join(lines) + "\n"


def rigid_change_markdown(reading: str, assets: dict, f: dict[str, dict]) -> str:
    """What the rigid refit changes: each fitted value at the start (trial 0, the
    scenario's own) and at the best trial, and the issue's targets each meets on fresh
    seeds (``f``: label → :func:`.targets.fresh_measures`, the start first)."""
    t = assets["trials"]
    start = t[t["number"] == 0].iloc[0]
    done = t[t["state"] == "COMPLETE"]
    best = done.loc[done["loss"].idxmin()]
    lines = [f"| value | range | start: `{bf.scenario_of(reading)}` (trial 0) | best of "
             f"{len(done)} complete trials (trial {int(best['number'])}) | change, share of "
             "the range |",
             "|---|---|---:|---:|---:|"]
    for p in PARAMS:
        spec = cal.PARAMS[p]
        g = math.log if spec.log else float
        share = (g(best[p]) - g(start[p])) / (g(spec.high) - g(spec.low))
        lines.append(f"| `{p}` ({spec.key}) | {spec.low:.3g} … {spec.high:.3g} | "
                     f"{start[p]:.3g} | {best[p]:.3g} | {share:+.0%}"
                     + (" (of its log)" if spec.log else "") + " |")
    met = {k: [name for name, ok, _ in bf.target_checks(m, bf.model_of(reading)) if ok]
           for k, m in f.items()}
    lines += ["", "Targets met on fresh seeds 201–205, all known cells (of 6 measures and "
              "the claims a seed decides): " + "; ".join(
                  f"{k} **{len(v)}** ({', '.join(v) or 'none'})" for k, v in met.items())
              + "."]
    return "\n".join(lines) + "\n"


def _rho_text(t: dict) -> str:
    rho = t.get("rho")
    return (f"n/a, {t['rho_cells']} of Table 2's fit cells arrive" if rho is None
            or not math.isfinite(rho) else f"{rho:.2f}")


def _start_loss(studies: dict[str, dict]) -> float:
    t = studies["default"]["trials"]
    return float(t.loc[t["number"] == 0, "loss"].iloc[0])


def sessions_markdown(studies: dict[str, dict]) -> str:
    """Each fit's sessions (``fit.json``): processes, the trials it ran (numbers up to
    its ``trials_total``, else ``trials_after``: a trial its killed worker left RUNNING,
    later marked FAIL, is lost, its CPU counted), wall and CPU time; with more than one
    session, their sum."""
    rows = ["| fit | processes on one journal | trials (complete / pruned) | wall | CPU "
            "(workers, kernel's count) | CPU a finished trial | started (UTC) |",
            "|---|---:|---|---:|---:|---:|---|"]

    def row(name, jobs, t, lo, hi, wall, cpu, started):
        mine = t[(t["number"] >= lo) & (t["number"] < hi)]
        done = mine["state"].isin(["COMPLETE", "PRUNED"]).sum()
        # FAIL rows, and trials a killed worker left RUNNING (not in the trial table)
        lost = (mine["state"] == "FAIL").sum() + (hi - lo) - len(mine)
        rows.append(f"| {name} | {jobs} | {lo}–{hi - 1} ({(mine['state'] == 'COMPLETE').sum()}"
                    f" / {(mine['state'] == 'PRUNED').sum()}" + (f", {lost} lost" if lost
                                                                 else "")
                    + f") | {wall / 60:.1f} min | {cpu / 60:.1f} min | "
                    f"{cpu / max(done, 1):.1f} s | {started} |")

    for r, a in studies.items():
        t, sessions = a["trials"], a.get("sessions", [])
        before = 0
        for s in sessions:
            end = s.get("trials_total", s["trials_after"])
            row(bf.label(r, "summed"), s["jobs"], t, before, end, s["wall_s"], s["cpu_s"],
                s["started_utc"])
            before = end
        if len(sessions) > 1:
            row(f"{bf.label(r, 'summed')}, all {len(sessions)} sessions",
                "/".join(str(s["jobs"]) for s in sessions), t, 0, before,
                sum(s["wall_s"] for s in sessions), sum(s["cpu_s"] for s in sessions), "–")
    return "\n".join(rows) + "\n"


def do_doc() -> None:
    from fresh_targets import GUIDE, replace_blocks

    text = replace_blocks(GUIDE.read_text(encoding="utf-8"), doc_blocks(), "band")
    GUIDE.write_text(text, encoding="utf-8")


def _reading(text: str) -> str:
    """A study's reading (``choices`` would refuse ``nargs="*"``'s empty list)."""
    if text not in (names := [*READINGS, *bf.RIGID_FITS]):
        raise argparse.ArgumentTypeError(f"{text!r}: expected one of {', '.join(names)}")
    return text


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    f = sub.add_parser("fit")
    f.add_argument("reading", choices=[*READINGS, *bf.RIGID_FITS])
    f.add_argument("--trials", type=int, default=200)
    f.add_argument("--loss", choices=list(fit.LOSSES), default="summed")
    f.add_argument("--jobs", type=int, default=1, help="trial processes on the one journal")
    f.add_argument("--first-worker", type=int, default=0,
                   help="the first worker's number (its sampler seed's offset, 100 a worker)")
    w = sub.add_parser("worker")
    w.add_argument("reading", choices=[*READINGS, *bf.RIGID_FITS])
    w.add_argument("--trials", type=int, default=200)
    w.add_argument("--loss", choices=list(fit.LOSSES), default="summed")
    w.add_argument("--worker", type=int, default=0)
    w.add_argument("--writer", type=int, default=0, help="the worker that writes trials.csv")
    e = sub.add_parser("evaluate")
    e.add_argument("reading", choices=[*READINGS, *bf.RIGID_FITS])
    e.add_argument("--loss", choices=list(fit.LOSSES), default="score",
                   help="the study's loss (its asset folder)")
    e.add_argument("--start", action="store_true",
                   help="the start scenario's values instead of the best trial's")
    li = sub.add_parser("lines")
    li.add_argument("reading", choices=[*READINGS, *bf.RIGID_FITS])
    li.add_argument("--start", action="store_true")
    li.add_argument("--loss", choices=list(fit.LOSSES), default="score")
    pr = sub.add_parser("profile")
    pr.add_argument("reading", choices=list(READINGS))
    pr.add_argument("--loss", choices=list(fit.LOSSES), default="summed")
    pr.add_argument("--param", action="append", choices=list(PARAMS))
    pr.add_argument("--offsets", type=lambda t: tuple(float(x) for x in t.split(",")),
                    default=PROFILE_STEPS, help="shares of each value's range, e.g. -0.05,0.05")
    bo = sub.add_parser("bootstrap")
    bo.add_argument("readings", nargs="*", type=_reading,
                    help="studies (default: the two summed-loss kinematic fits)")
    bo.add_argument("--jobs", type=int, default=1,
                    help="processes running the (trial, seed) tasks")
    sub.add_parser("rigid-cost")
    sub.add_parser("rigid-trial")
    cu = sub.add_parser("curve")
    cu.add_argument("--loss", choices=list(fit.LOSSES), default="summed")
    sub.add_parser("doc")
    args = ap.parse_args(argv)
    if args.cmd == "doc":
        do_doc()
    elif args.cmd == "rigid-cost":
        do_rigid_cost()
    elif args.cmd == "rigid-trial":
        do_rigid_trial()
    elif args.cmd == "curve":
        do_curve(args.loss, [*READINGS, *bf.RIGID_FITS])
    elif args.cmd == "lines":
        do_lines(args.reading, args.start, args.loss)
    elif args.cmd == "bootstrap":
        readings = args.readings or ["default", "clip_avoid_collision"]
        if why := bootstrap_refusal(readings):
            ap.error(why)
        do_bootstrap(readings, jobs=args.jobs)
    elif args.cmd == "profile":
        do_profile(args.reading, args.loss, args.param or list(PARAMS), args.offsets)
    elif args.cmd == "fit":
        if why := fit_refusal(args.reading, args.loss, args.jobs, args.first_worker):
            ap.error(why)
        do_fit(args.reading, args.trials, args.loss, args.jobs, args.first_worker)
    elif args.cmd == "worker":
        do_worker(args.reading, args.trials, args.loss, args.worker, args.writer)
    else:
        do_evaluate(args.reading, args.start, args.loss)


if __name__ == "__main__":
    main()
