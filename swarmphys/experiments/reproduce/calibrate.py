"""``swarmphys calibrate``: fit the scenario values the paper leaves open to its
data with Optuna, minimising :func:`.fit.loss` on the known cells.

Each trial draws the chosen :data:`PARAMS` (Optuna's TPE sampler, seeded), runs
every fit cell at each fit seed, and reports the loss on the seeds so far after
each seed, so that the median pruner stops a trial that is already worse than
the median of earlier trials at that seed. The study lives in an Optuna storage
(sqlite by default, ``DIR/study.db``): the same command continues it after an
interruption, up to ``trials`` finished trials in all. The best trial per
contact model is then run again on fresh seeds the fit never saw, and written
as a commented scenario YAML beside a fit report and its trial history plot.

Output folder::

    study.db                  the Optuna study (unless --storage names another)
    trials.csv                one row per trial: number, state, loss, params, seconds
    history.png               loss per trial and best so far, per contact model
    best_<model>.yaml         the best scenario of each contact model, commented
    fit_report.md             settings, loss, best values, fit and fresh-seed measures
"""

from __future__ import annotations

import functools
import json
import math
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ...core.records.events import CATEGORIES
from ...errors import ScenarioError, UsageError
from ...output.report import atomic_write
from .fit import WEIGHTS, evaluate, loss
from .storage import check_storage, label, storage_file, storage_url

OUTPUTS = ["trials.csv", "history.png", "fit_report.md"]
"""Files of the output folder besides ``best_<model>.yaml`` and the study."""
MEASURES = ("mae", "zero_mean", "recall", "precision", "steps_err", "claims_holding",
            "claims_decided", "nll", "rho", "claims_missed_seeds")


@dataclass(frozen=True)
class Param:
    """One scenario value to fit: a dotted ``key`` (integer parts index lists) and
    a float range (``log``: sampled on a log scale) or ``choices``."""

    key: str
    low: float = 0.0
    high: float = 0.0
    log: bool = False
    choices: tuple[str, ...] = ()
    note: str = ""


PARAMS: dict[str, Param] = {
    "gain": Param("behaviors.avoid_collision.gain", 0.0003, 0.005, log=True,
                  note="avoidance gain, m²/s: V_avoid = gain / d"),
    "goal_speed": Param("behaviors.move_to_goal.speed", 0.05, 0.2, note="goal speed, m/s"),
    "dt": Param("dt", 0.05, 0.2, note="step, s"),
    "lidar_range": Param("robots.lidar.range", 0.25, 1.0, note="lidar range, m"),
    "obstacle_radius": Param("obstacles.0.radius", 0.3, 0.9, note="obstacle radius, m"),
    "obstacle_x": Param("obstacles.0.center.0", 3.0, 5.0, note="obstacle centre x, m"),
    "obstacle_y": Param("obstacles.0.center.1", 2.6, 3.4, note="obstacle centre y, m"),
    "target_radius": Param("target.radius", 0.6, 1.5, note="target radius, m"),
    "target_x": Param("target.center.0", 5.5, 7.5, note="target centre x, m"),
    "spacing": Param("robots.formation.spacing", 0.3, 0.6, note="start spacing, m"),
    "max_speed": Param("robots.max_speed", 0.15, 0.6, note="top speed, m/s"),
    "max_force": Param("robots.max_force", 2.0, 20.0, log=True, note="top force, N (rigid)"),
    "crash_robot_robot": Param("collisions.crash_speed.robot_robot", 0.001, 1.0, log=True,
                               note="crash speed robot–robot, m/s; 1 ≈ never at top speed "
                                    "0.3"),
    "crash_robot_obstacle": Param("collisions.crash_speed.robot_obstacle", 0.001, 1.0,
                                  log=True, note="crash speed robot–obstacle, m/s"),
    "crash_robot_wall": Param("collisions.crash_speed.robot_wall", 0.001, 1.0, log=True,
                              note="crash speed robot–wall, m/s"),
    "contacts": Param("physics.contacts", choices=("kinematic", "rigid"),
                      note="contact model"),
}
"""Fittable values (``--param NAME``) and their search ranges."""
DEFAULT_PARAMS = ("gain", "lidar_range", "obstacle_radius", "target_radius", "spacing",
                  "crash_robot_robot", "crash_robot_obstacle", "contacts")
"""What ``calibrate`` fits without ``--param``: the values that moved the study's
measures most (docs/guide/reproduction.md), and the contact model."""
SEED_RANGE = (0, 2**32 - 1)
"""The seeds TPE's sampler takes (numpy's RandomState)."""


def output_paths(out: str | os.PathLike, storage: str | None = None
                 ) -> list[tuple[str, str]]:
    """Every file :func:`calibrate` may write, as (option, path) pairs for
    :func:`swarmphys.output.files.check_distinct`: the study's file too, which it
    updates in place."""
    from ...output.files import in_folder

    names = [*OUTPUTS, *(f"best_{m}.yaml" for m in PARAMS["contacts"].choices)]
    study = storage_file(storage, out)
    return [*in_folder("--out", out, names), *([(label(storage), study)] if study else [])]


def missing_param(data: dict, params: Sequence[str], overrides: Sequence[str] = ()
                  ) -> str | None:
    """Why a fitted value has no place in the scenario (a list index past the end, a
    part under a plain value), or None: a missing mapping key is fine (the override
    adds it)."""
    from ...spec.loading import apply_override, parse_override

    full = data
    for text in overrides:
        full = apply_override(full, *parse_override(text))
    for name in params:
        node: Any = full
        parts = PARAMS[name].key.split(".")
        for i, part in enumerate(parts):
            where = ".".join(parts[:i]) or "the scenario"
            if isinstance(node, list):
                if not part.isdigit() or int(part) >= len(node):
                    return (f"--param {name}: sets {PARAMS[name].key}, but {where} has "
                            f"{len(node)} entr{'y' if len(node) == 1 else 'ies'}")
                node = node[int(part)]
            elif isinstance(node, dict):
                if part not in node:
                    break
                node = node[part]
            else:
                return (f"--param {name}: sets {PARAMS[name].key}, but {where} is "
                        f"{node!r}, not a mapping or list")
    return None


def base_data(data: dict, params: Sequence[str]) -> dict:
    """``data`` ready for the params' overrides: a one-number crash policy is spelled
    out per category when a per-category crash speed is fitted."""
    from ...spec.loading import apply_override, scenario_from_data

    if not any(PARAMS[p].key.startswith("collisions.crash_speed.") for p in params):
        return data
    col = scenario_from_data(data).collisions
    return apply_override(data, "collisions.crash_speed",
                          {c: col.crash_threshold(c) for c in CATEGORIES})


def overrides_for(values: dict[str, Any]) -> list[str]:
    """``--set`` texts for fitted values (param name → value)."""
    return [f"{PARAMS[n].key}={v!r}" if not isinstance(v, str) else f"{PARAMS[n].key}={v}"
            for n, v in values.items()]


def start_values(data: dict, params: Sequence[str], overrides: Sequence[str] = ()
                 ) -> list[dict[str, Any]]:
    """The start scenario's own values of ``params`` (clipped into their ranges), once
    per contact model when ``contacts`` is fitted: a new study's first trials, so that
    the best trial is never worse than where the fit started."""
    from ...spec.loading import apply_override, parse_override

    full = data
    for text in overrides:
        full = apply_override(full, *parse_override(text))
    values: dict[str, Any] = {}
    for name in params:
        p = PARAMS[name]
        if p.choices:
            continue
        node: Any = full
        for part in p.key.split("."):
            node = node[int(part)] if isinstance(node, list) else node.get(part)
            if node is None:
                break
        if isinstance(node, (int, float)) and not isinstance(node, bool):
            values[name] = min(max(float(node), p.low), p.high)
    if "contacts" in params:
        return [{**values, "contacts": c} for c in PARAMS["contacts"].choices]
    return [values]


def model_of(data: dict, values: dict[str, Any], overrides: Sequence[str] = ()) -> str:
    """The contact model of a trial: its ``contacts`` value, else the scenario's."""
    from ...spec.loading import scenario_from_data

    return values.get("contacts") or scenario_from_data(
        data, overrides=list(overrides)).physics.contacts


def _storage_url(storage: str | None, out: Path) -> str:
    if storage is not None and storage.startswith("journal:"):
        return f"journal:{Path(storage[len('journal:'):]).resolve()}"
    return storage_url(storage, out)


def calibrate(out: str | os.PathLike, data: dict, cells, *, scenario: str,
              params: Sequence[str] = DEFAULT_PARAMS, overrides: Sequence[str] = (),
              seeds: Sequence[int] = (1, 2), report_seeds: Sequence[int] = (3, 4, 5),
              trials: int = 20, timeout: float | None = None, storage: str | None = None,
              study_name: str = "calibrate", sampler_seed: int = 0, jobs: int = 1,
              progress: bool = True, weights: dict[str, float] = WEIGHTS,
              command: str = "", held_out: Sequence = (), scheduler=None,
              blocks: Sequence[tuple[float, float, float, float]] = ()) -> dict[str, Any]:
    """Run (or continue) the study until ``trials`` trials finished (complete or
    pruned) or ``timeout`` s passed, then write the outputs (module docstring);
    returns the fit report's data. Ctrl-C stops it after recording the trials so far
    (KeyboardInterrupt is raised again once trials.csv and history.png are written).
    ``jobs`` > 1: that many processes run trials at once on the one storage
    (:func:`optimize_parallel`), each running its cells in one process.
    ``scheduler``: a Dask scheduler address (or ``Client``): the ``jobs`` trial loops
    run as tasks on its workers (:func:`optimize_dask`), on a storage they all reach.
    ``held_out``: cells kept out of the fit, reported on the report seeds beside it;
    ``blocks``: the ``--hold-out`` blocks they came from, taken off the region whose
    strata weigh ``nll_sum`` (:func:`.fit.loss_cell_weights`, as the band fits do)."""
    import optuna

    unknown = [p for p in params if p not in PARAMS]
    if unknown:
        raise UsageError(f"--param {unknown[0]}: not a fittable value; expected one of "
                         f"{', '.join(PARAMS)}")
    if not SEED_RANGE[0] <= sampler_seed <= SEED_RANGE[1]:
        raise UsageError(f"--sampler-seed {sampler_seed}: expected an integer from "
                         f"{SEED_RANGE[0]} to {SEED_RANGE[1]}")
    if set(seeds) & set(report_seeds):
        raise UsageError(f"report seeds {sorted(set(seeds) & set(report_seeds))} are also "
                         "fit seeds: the report must be on seeds the fit never saw")
    data = base_data(data, params)   # before the check: a one-number crash speed is spelled out
    missing = missing_param(data, params, overrides)
    if missing:
        raise UsageError(missing)
    check_storage(storage, out)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    settings = {"scenario": scenario, "params": list(params), "overrides": list(overrides),
                "seeds": list(seeds), "cells": [[c.w1, c.w2, c.arrived, c.steps]
                                                for c in cells],
                "weights": weights}
    if held_out:
        settings["held_out"] = [[c.w1, c.w2, c.arrived, c.steps] for c in held_out]
    if blocks:
        settings["hold_out_blocks"] = [list(b) for b in blocks]
    # ERROR: Optuna logs a failed or interrupted trial with its traceback at WARNING;
    # show() below says what became of every trial in one line.
    optuna.logging.set_verbosity(optuna.logging.ERROR)
    url = _storage_url(storage, out)
    study = _open_study(optuna, study_name, url, sampler_seed)
    known = study.user_attrs.get("settings")
    if known is None:
        study.set_user_attr("settings", settings)
        for values in start_values(data, params, overrides):
            study.enqueue_trial(values)
    elif json.loads(json.dumps(known)) != json.loads(json.dumps(settings)):
        differ = [k for k in settings if known.get(k) != json.loads(json.dumps(settings[k]))]
        why = (" (it was made before --hold-out took the held-out blocks off the region "
               "weights, so its loss is another)" if "hold_out_blocks" in settings
               and "hold_out_blocks" not in known else "")
        raise UsageError(f"study {study_name!r} in {_storage_url(storage, out)} was made with "
                         f"other {', '.join(differ)}{why}; use another --study-name or --out")

    from ..sweep.run import _ctrl_c_noted

    t0 = time.perf_counter()
    interrupted = False
    remaining = trials - _finished(study)
    if remaining > 0:
        if progress:
            print(f"calibrate: {remaining} trial(s) to run ({_finished(study)} in the study), "
                  f"{len(cells)} cells × {len(seeds)} seeds each", flush=True)
        with _ctrl_c_noted() as ctrl_c:
            objective = Objective(data, tuple(params), tuple(overrides), tuple(cells),
                                  tuple(seeds), dict(weights), ctrl_c,
                                  tuple(tuple(b) for b in blocks))
            show = Show(trials, progress, ctrl_c)
            try:
                if scheduler is not None:
                    optimize_dask(scheduler, url, study_name, objective, trials, jobs=jobs,
                                  sampler_seed=sampler_seed, timeout=timeout, show=show)
                elif jobs > 1:
                    optimize_parallel(url, study_name, objective, trials, jobs=jobs,
                                      sampler_seed=sampler_seed, timeout=timeout, show=show)
                else:
                    study.optimize(objective, n_trials=remaining, timeout=timeout,
                                   callbacks=[show], catch=(ScenarioError,))
            except KeyboardInterrupt:
                interrupted = True
            interrupted = interrupted or bool(ctrl_c)
    wall = time.perf_counter() - t0
    rows = trial_rows(study)
    _write(out / "trials.csv", _csv(rows))
    from .figures import save

    save(history_figure(rows), out / "history.png")
    if interrupted:
        raise KeyboardInterrupt
    best = best_per_model(study, data, overrides)
    if not best:
        raise UsageError(f"study {study_name!r} has no finished trial to report")
    results = {}
    t1 = time.perf_counter()
    if scheduler is not None:   # the report runs here: no more processes than cores
        from ..sweep.executors import default_jobs

        jobs = min(jobs, default_jobs())
    for model, trial in best.items():
        values = dict(trial.params)
        if progress:
            print(f"calibrate: best {model} trial {trial.number} on the report seeds "
                  f"{list(report_seeds)}", flush=True)
        fresh = evaluate(data, [*overrides, *overrides_for(values)], cells, report_seeds,
                         jobs=jobs, weights=_cell_weights(tuple(cells), tuple(weights.items()),
                                                          tuple(tuple(b) for b in blocks)))
        results[model] = {"trial": trial.number, "values": values, "fit_loss": trial.value,
                          "fit": {k: trial.user_attrs.get(k) for k in MEASURES},
                          "report_loss": loss(fresh, weights),
                          "report": {k: fresh[k] for k in MEASURES},
                          "file": f"best_{model}.yaml"}
        if held_out:
            held = evaluate(data, [*overrides, *overrides_for(values)], held_out,
                            report_seeds, jobs=jobs)
            results[model]["held_out"] = {k: held[k] for k in MEASURES}
            results[model]["held_out_loss"] = loss(held, weights)
        _write(out / f"best_{model}.yaml",
               best_yaml(data, [*overrides, *overrides_for(values)], model, results[model],
                         scenario, seeds, report_seeds, command))
    report = {"settings": settings, "report_seeds": list(report_seeds), "trials": rows,
              "uncertainty": best_ranges(rows, params, delta_for(len(cells))),
              "wall_time_s": round(wall, 1), "report_time_s": round(time.perf_counter() - t1, 1),
              "best": results, "command": command,
              "storage": _storage_url(storage, out), "study_name": study_name}
    _write(out / "fit_report.md", report_markdown(report))
    return report


def pruner():
    """The median pruner every process of a study uses: a trial worse than the median
    of earlier trials after a seed stops there (from the 5th trial on)."""
    import optuna

    return optuna.pruners.MedianPruner(n_startup_trials=4, n_warmup_steps=0)


def storage_of(url: str):
    """An Optuna storage for ``url``: a database URL as it is, or ``journal:PATH``, a
    :class:`optuna.storages.JournalStorage` on a file (many processes, no database)."""
    if url.startswith("journal:"):
        import optuna
        from optuna.storages.journal import JournalFileBackend

        return optuna.storages.JournalStorage(JournalFileBackend(url[len("journal:"):]))
    return url


@dataclass(frozen=True)
class Objective:
    """One trial: draw the params, run every cell at each seed, report the loss after
    each seed (so the pruner can stop it), keep the measures. A picklable object, so
    that worker processes of :func:`optimize_parallel` run the same trial."""

    data: dict
    params: tuple[str, ...]
    overrides: tuple[str, ...]
    cells: tuple
    seeds: tuple[int, ...]
    weights: dict
    ctrl_c: list = field(default_factory=list)
    """Ctrl-C noted (a finalizer may swallow its KeyboardInterrupt): stop at the next seed."""
    blocks: tuple = ()
    """The ``--hold-out`` blocks, off the region that weighs ``nll_sum``."""

    def __call__(self, trial) -> float:
        import optuna

        values = {}
        for name in self.params:
            p = PARAMS[name]
            values[name] = (trial.suggest_categorical(name, list(p.choices)) if p.choices
                            else trial.suggest_float(name, p.low, p.high, log=p.log))
        t0 = time.perf_counter()
        seeds = self.seeds

        def after_seed(i: int, m: dict) -> None:
            if self.ctrl_c:
                raise KeyboardInterrupt
            trial.report(loss(m, self.weights), i)
            if i + 1 < len(seeds) and trial.should_prune():
                raise optuna.TrialPruned(f"pruned after seed {seeds[i]}")

        try:
            m = evaluate(self.data, [*self.overrides, *overrides_for(values)], self.cells,
                         seeds, after_seed=after_seed,
                         weights=_cell_weights(self.cells, tuple(self.weights.items()),
                                               self.blocks))
        except ScenarioError as e:  # these values make no valid scenario: a failed trial
            trial.set_user_attr("error", str(e))
            raise
        for k in MEASURES:
            trial.set_user_attr(k, m[k])
        trial.set_user_attr("seconds", round(time.perf_counter() - t0, 2))
        trial.set_user_attr("pid", os.getpid())
        return loss(m, self.weights)


@functools.lru_cache(maxsize=4)
def _cell_weights(cells: tuple, weights: tuple, blocks: tuple = ()) -> list[float] | None:
    """:func:`.fit.loss_cell_weights`, once per study's cells."""
    from .fit import loss_cell_weights

    return loss_cell_weights(cells, dict(weights), blocks)


@dataclass(frozen=True)
class Show:
    """The progress line after each trial (a picklable callback)."""

    trials: int
    progress: bool = True
    ctrl_c: list = field(default_factory=list)

    def __call__(self, study, trial) -> None:
        if self.ctrl_c:  # a Ctrl-C that a finalizer swallowed still stops the study
            raise KeyboardInterrupt
        if not self.progress:
            return
        best = _best(study)
        value = "–" if trial.value is None else f"{trial.value:.3f}"
        last = trial.intermediate_values
        if trial.state.name == "PRUNED" and last:
            value = f"{last[max(last)]:.3f} after {max(last) + 1} seed(s)"
        if "error" in trial.user_attrs:
            value = f"– ({trial.user_attrs['error']})"
        print(f"trial {trial.number} ({_finished(study)}/{self.trials}): "
              f"{trial.state.name.lower()}, loss {value}; best "
              f"{'–' if best is None else f'{best.value:.3f}'}; "
              + ", ".join(f"{k}={_fmt(v)}" for k, v in trial.params.items()), flush=True)


def optimize_parallel(url: str, study_name: str, objective: Objective, trials: int, *,
                      jobs: int, sampler_seed: int = 0, timeout: float | None = None,
                      show: Show | None = None) -> None:
    """``jobs`` processes, each loading the study from the one storage ``url`` and
    running trials until the study has ``trials`` finished ones (complete or pruned;
    trials already running then finish, so up to ``jobs − 1`` more may end up in it).
    Process k samples with TPE seeded ``sampler_seed + k``: parallel trials are not
    reproducible in order, only each trial's own runs are."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    # Ctrl-C is the parent's (no worker tracebacks); the cores left are numba's threads
    from ..sweep.executors import _init_worker, threads_for

    pool = ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("spawn"),
                               initializer=_init_worker,
                               initargs=(os.getpid(), threads_for(jobs)))
    try:
        futures = [pool.submit(_optimize_worker, url, study_name, objective, trials,
                               sampler_seed + k, timeout, show) for k in range(jobs)]
        for f in futures:
            f.result()
    except BaseException:  # Ctrl-C (or a worker's error): stop every worker now
        for proc in list((pool._processes or {}).values()):
            proc.terminate()
        pool.shutdown(wait=True, cancel_futures=True)
        fail_running(url, study_name)
        raise
    pool.shutdown()


def optimize_dask(scheduler, url: str, study_name: str, objective: Objective, trials: int,
                  *, jobs: int, sampler_seed: int = 0, timeout: float | None = None,
                  show: Show | None = None) -> None:
    """:func:`optimize_parallel` on a Dask cluster: ``jobs`` tasks, each one trial loop
    (:func:`_dask_worker`, TPE seeded ``sampler_seed + k``) on the one storage ``url``,
    which every worker must reach (a database server, or a journal or SQLite file on a
    file system they share). A task uses its share of its machine's cores as numba
    threads (:func:`_dask_worker`). Ctrl-C sets a cluster-wide event: each loop stops
    after the trial it is running, and that trial is kept."""
    from ..sweep.executors import check_worker_versions, dask_client

    with dask_client(scheduler) as client:
        from distributed import Event

        check_worker_versions(client)
        slots: dict[str, int] = {}   # task slots of all the workers on each machine
        for w in client.scheduler_info()["workers"].values():
            slots[w["host"]] = slots.get(w["host"], 0) + int(w["nthreads"])
        stop = f"swarmphys-calibrate-{os.getpid()}-{time.time_ns()}"
        futures = [client.submit(_dask_worker, url, study_name, objective, trials,
                                 sampler_seed + k, timeout, show, stop, slots, pure=False)
                   for k in range(jobs)]
        try:
            client.gather(futures)
        except BaseException:
            Event(stop, client=client).set()
            client.cancel(futures)
            raise


@dataclass(frozen=True)
class _StopOnEvent:
    """Stops a study once the Dask event ``name`` is set (the parent's Ctrl-C)."""

    name: str

    def __call__(self, study, trial) -> None:
        from distributed import Event

        if Event(self.name).is_set():
            study.stop()


def _dask_worker(url: str, study_name: str, objective: Objective, trials: int,
                 sampler_seed: int, timeout: float | None, show: Show | None,
                 stop: str, slots: dict[str, int]) -> None:
    """One trial loop on a Dask worker, with numba threads = its machine's cores over
    the task slots of every worker on that machine (``slots``: host → slots), so that
    tasks × threads stay within each machine."""
    import numba
    from distributed import get_worker
    from distributed.comm import get_address_host

    from ..sweep.executors import default_jobs

    worker = get_worker()
    slots = max(1, slots.get(get_address_host(worker.address), worker.state.nthreads))
    numba.set_num_threads(max(1, min(numba.config.NUMBA_NUM_THREADS,
                                     default_jobs() // slots)))
    _optimize_worker(url, study_name, objective, trials, sampler_seed, timeout, show,
                     extra=(_StopOnEvent(stop),))


def fail_running(url: str, study_name: str) -> None:
    """Mark the trials a stopped worker left running as failed (not counted), as a
    Ctrl-C does to the trial of a single process."""
    import optuna
    from optuna.trial import TrialState

    study = optuna.load_study(study_name=study_name, storage=storage_of(url))
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        study._storage.set_trial_state_values(t._trial_id, TrialState.FAIL)


def _optimize_worker(url: str, study_name: str, objective: Objective, trials: int,
                     sampler_seed: int, timeout: float | None, show: Show | None,
                     extra: tuple = ()) -> None:
    import optuna
    from optuna.study import MaxTrialsCallback
    from optuna.trial import TrialState

    optuna.logging.set_verbosity(optuna.logging.ERROR)
    study = optuna.load_study(study_name=study_name, storage=storage_of(url),
                              sampler=optuna.samplers.TPESampler(seed=sampler_seed),
                              pruner=pruner())
    if _finished(study) >= trials:
        return
    stop = MaxTrialsCallback(trials, states=(TrialState.COMPLETE, TrialState.PRUNED))
    study.optimize(objective, timeout=timeout, catch=(ScenarioError,),
                   callbacks=[stop, *extra] + ([show] if show else []))


def delta_for(cells: int) -> float:
    """The loss slack of :func:`best_ranges`: 1.92 / cells, the 95 % likelihood-ratio
    threshold (χ²₁ / 2) on the summed log-likelihood, as a change of the per-cell nll."""
    return 1.92 / max(cells, 1)


def best_ranges(rows: list[dict], params: Sequence[str], delta: float) -> dict[str, Any]:
    """Parameter uncertainty from the study's trials: for each fitted value, the range
    it spans over the complete trials whose loss is within ``delta`` of the best (the
    trials' profile of the loss, cut at ``delta``), and how many trials that is. With
    few trials the range is a lower bound on the uncertainty: values nobody tried are
    not in it."""
    done = [r for r in rows if r["state"] == "complete" and math.isfinite(r["loss"])]
    if not done:
        return {"delta": delta, "trials": 0, "ranges": {}}
    best = min(r["loss"] for r in done)
    near = [r for r in done if r["loss"] <= best + delta]
    ranges = {}
    for name in params:
        vals = [r[name] for r in near if name in r and not isinstance(r[name], str)]
        if vals:
            ranges[name] = (float(min(vals)), float(max(vals)))
    return {"delta": delta, "best": best, "trials": len(near), "ranges": ranges}


def loss_profile(rows: list[dict], param: str, bins: int = 8) -> list[dict[str, float]]:
    """The profile of the loss in one fitted value: its range cut into ``bins`` equal
    bins, and in each the lowest loss of the complete trials there (NaN: no trial)."""
    done = [r for r in rows if r["state"] == "complete" and param in r
            and math.isfinite(r["loss"])]
    if not done:
        return []
    vals = [float(r[param]) for r in done]
    lo, hi = min(vals), max(vals)
    width = (hi - lo) / bins or 1.0
    out = []
    for k in range(bins):
        a, b = lo + k * width, lo + (k + 1) * width
        inside = [r["loss"] for r, v in zip(done, vals)
                  if a <= v < b or (k == bins - 1 and v == b)]
        out.append({"low": a, "high": b, "trials": len(inside),
                    "loss": min(inside) if inside else math.nan})
    return out
def _open_study(optuna, study_name: str, url: str, sampler_seed: int):
    """The study (created when new); a storage Optuna cannot use is one UsageError line."""
    import sqlalchemy.exc

    try:
        return optuna.create_study(
            study_name=study_name, storage=storage_of(url), load_if_exists=True,
            direction="minimize", sampler=optuna.samplers.TPESampler(seed=sampler_seed),
            pruner=pruner())
    except (sqlalchemy.exc.SQLAlchemyError, RuntimeError, ValueError, OSError) as e:
        why = " ".join(str(e).split("\n", 1)[0].split())
        raise UsageError(f"--storage {url}: Optuna cannot open the study: {why}") from None


def _finished(study) -> int:
    return sum(t.state.name in ("COMPLETE", "PRUNED") for t in study.trials)


def _best(study):
    done = [t for t in study.trials if t.state.name == "COMPLETE"]
    return min(done, key=lambda t: t.value) if done else None


def best_per_model(study, data: dict, overrides: Sequence[str] = ()) -> dict[str, Any]:
    """Contact model → its lowest-loss complete trial (models in :data:`PARAMS` order)."""
    best: dict[str, Any] = {}
    for t in study.trials:
        if t.state.name != "COMPLETE":
            continue
        model = model_of(data, t.params, overrides)
        if model not in best or t.value < best[model].value:
            best[model] = t
    order = PARAMS["contacts"].choices
    return {m: best[m] for m in sorted(best, key=order.index)}


def trial_rows(study) -> list[dict[str, Any]]:
    rows = []
    for t in study.trials:
        last = t.intermediate_values
        rows.append({"number": t.number, "state": t.state.name.lower(),
                     "loss": t.value if t.value is not None else
                     (last[max(last)] if last else math.nan),
                     "seeds_run": (max(last) + 1) if last else 0,
                     "seconds": t.user_attrs.get("seconds", math.nan), **t.params,
                     **({"error": t.user_attrs["error"]} if "error" in t.user_attrs else {})})
    return rows


def _csv(rows: list[dict]) -> str:
    import pandas as pd

    return pd.DataFrame(rows).to_csv(index=False)


def history_figure(rows: list[dict]):
    """Loss of every finished trial (pruned ones hollow, at their last reported loss)
    and the best so far, one colour per contact model."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.0), layout="constrained")
    ax = fig.add_subplot()
    models = sorted({r.get("contacts", "") for r in rows})
    for model in models:
        mine = [r for r in rows if r.get("contacts", "") == model
                and r["state"] in ("complete", "pruned")]
        done = [r for r in mine if r["state"] == "complete"]
        label = model or "trials"
        (pts,) = ax.plot([r["number"] for r in done], [r["loss"] for r in done], "o", ms=4,
                         label=f"{label}: complete")
        pruned = [r for r in mine if r["state"] == "pruned"]
        ax.plot([r["number"] for r in pruned], [r["loss"] for r in pruned], "o", ms=4,
                mfc="none", color=pts.get_color(), label=f"{label}: pruned")
        best, xs, ys = math.inf, [], []
        for r in done:
            best = min(best, r["loss"])
            xs.append(r["number"])
            ys.append(best)
        ax.step(xs, ys, where="post", color=pts.get_color(), label=f"{label}: best so far")
    ax.set_xlabel("trial")
    ax.set_ylabel("loss (mae + zeros + steps error + claims missed)")
    ax.set_title("Calibration: trial history", fontsize=10)
    ax.grid(alpha=0.3)
    if rows:
        ax.legend(fontsize=7)
    return fig


def best_yaml(data: dict, overrides: Sequence[str], model: str, result: dict, scenario: str,
              seeds: Sequence[int], report_seeds: Sequence[int], command: str) -> str:
    """The scenario with the fitted values applied, as YAML under a comment header
    (what was fitted, the loss and measures on fit and fresh seeds, the command)."""
    from ...spec.loading import apply_override, parse_override, scenario_from_data

    fitted = data
    for text in overrides:
        fitted = apply_override(fitted, *parse_override(text))
    fitted = {**fitted, "name": f"{fitted.get('name', 'scenario')}-calibrated-{model}"}
    scenario_from_data(fitted)  # a best scenario that does not load is a bug here
    fit, rep = result["fit"], result["report"]
    lines = ["# yaml-language-server: $schema=../../docs/scenario.schema.json",
             f"# Calibrated by `swarmphys calibrate` from {scenario}: the best {model} trial "
             f"(number {result['trial']}).",
             f"# Fitted on seeds {list(seeds)}: loss {result['fit_loss']:.3f} "
             f"({_measures_text(fit)}).",
             f"# On fresh seeds {list(report_seeds)}: loss {result['report_loss']:.3f} "
             f"({_measures_text(rep)}).",
             "# Fitted values (the rest is the source scenario's):"]
    lines += [f"#   {PARAMS[n].key} = {_fmt(v)}   # {PARAMS[n].note}"
              for n, v in result["values"].items()]
    if command:
        lines.append(f"# Command: {command}")
    body = yaml.safe_dump(fitted, sort_keys=False, allow_unicode=True, width=100)
    return "\n".join(lines) + "\n" + body


def _measures_text(m: dict) -> str:
    return (f"mae {_fmt(m['mae'])}, zeros {_fmt(m['zero_mean'])}, recall "
            f"{_fmt(m['recall'])}, precision {_fmt(m['precision'])}, steps error "
            f"{_fmt(m['steps_err'])}, claims {m['claims_holding']}/{m['claims_decided']}")


def report_markdown(r: dict) -> str:
    s = r["settings"]
    states: dict[str, int] = {}
    for t in r["trials"]:
        states[t["state"]] = states.get(t["state"], 0) + 1
    lines = ["# Calibration report", "",
             f"Scenario `{s['scenario']}`"
             + (f" with `{' '.join(s['overrides'])}`" if s["overrides"] else "")
             + f"; {len(s['cells'])} cells; fit seeds {s['seeds']}, report seeds "
               f"{r['report_seeds']} (never seen by the fit); study `{r['study_name']}` in "
               f"`{r['storage']}`; this call: trials {r['wall_time_s']:.0f} s, best "
               f"scenarios on the report seeds {r['report_time_s']:.0f} s; trials: "
             + ", ".join(f"{n} {k}" for k, n in sorted(states.items())) + ".", "",
             "Loss = " + " + ".join(f"{w:g} × {k}" for k, w in s["weights"].items())
             + " (docs/guide/reproduction.md, `swarmphys.experiments.reproduce.fit`).", ""]
    if r["command"]:
        lines += [f"    {r['command']}", ""]
    lines += ["| value | range | " + " | ".join(f"best {m}" for m in r["best"]) + " |",
              "|---|---|" + "---|" * len(r["best"])]
    for name in s["params"]:
        p = PARAMS[name]
        rng = ", ".join(p.choices) if p.choices else f"{p.low:g} … {p.high:g}" + (
            " (log)" if p.log else "")
        lines.append(f"| `{p.key}` ({p.note}) | {rng} | " + " | ".join(
            _fmt(b["values"].get(name)) for b in r["best"].values()) + " |")
    lines += ["", "| model | trial | seeds | loss | nll a cell | mae | zeros | recall | "
              "precision | steps error | claims holding |",
              "|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for model, b in r["best"].items():
        rows = [("fit", b["fit"], b["fit_loss"]), ("fresh", b["report"], b["report_loss"])]
        if "held_out" in b:
            rows.append(("held-out cells, fresh seeds", b["held_out"], b["held_out_loss"]))
        for which, m, value in rows:
            lines.append(f"| {model} ({b['file']}) | {b['trial']} | {which} | {value:.3f} | "
                         f"{_fmt(m.get('nll'))} | {_fmt(m['mae'])} | {_fmt(m['zero_mean'])} | "
                         f"{_fmt(m['recall'])} | "
                         f"{_fmt(m['precision'])} | {_fmt(m['steps_err'])} | "
                         f"{m['claims_holding']}/{m['claims_decided']} |")
    u = r.get("uncertainty") or {}
    if u.get("ranges"):
        lines += ["", f"Uncertainty: each value's range over the {u['trials']} complete "
                      f"trial(s) within {u['delta']:.4g} of the best loss {u['best']:.4g} "
                      "(`calibrate.best_ranges`; a lower bound with few trials):", "",
                  "| value | range |", "|---|---|"]
        lines += [f"| `{PARAMS[n].key}` | {_fmt(a)} … {_fmt(b)} |"
                  for n, (a, b) in u["ranges"].items()]
    lines += ["", "![trial history](history.png)", "",
              "Every trial, with its loss and values: `trials.csv`."]
    return "\n".join(lines) + "\n"


def _fmt(v) -> str:
    if v is None:
        return "–"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.4g}"
    return str(v)


def _write(path: Path, text_or_none: str) -> None:
    atomic_write(path, lambda tmp: Path(tmp).write_text(text_or_none, encoding="utf-8"))
