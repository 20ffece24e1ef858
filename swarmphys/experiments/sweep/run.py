"""Running a sweep: plan it, take the lock on the results file, run what the file
lacks and append each finished run at once, so that a stopped sweep resumes."""

from __future__ import annotations

import os
from contextlib import closing, contextmanager

from ...errors import SimulationError, UsageError
from ...interrupts import deferring
from ...output import files as output
from ...spec.catalog import resolve
from .. import results as _results
from .executors import default_jobs, results_of
from .plan import Plan, plan_sweep
from .progress import Progress

NOTED_FAILURES = 10
"""Failed runs a sweep prints as they happen; the rest are only in the results file."""


class SweepFailed(SimulationError):
    """Every run of a sweep ran, but some failed: their rows in ``out`` have
    ``status=error`` and the message; ``--resume`` runs them again."""

    def __init__(self, out: str, failed: int, total: int, first: str, *,
                 written: bool = True) -> None:
        where = (f"rows with status=error in {out}" if written else
                 f"not written: {out} predates the status column")
        super().__init__(f"{failed} of {total} runs failed ({where}; the first: {first})")
        self.out, self.failed, self.total, self.first = out, failed, total, first


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C stopped a sweep; the rows already finished are in ``out``."""

    def __init__(self, out: str, done: int, total: int) -> None:
        super().__init__(f"{done} of {total} runs in {out}")
        self.out, self.done, self.total = out, done, total


def run_sweep(scenario_path: str | os.PathLike, params: dict[str, list] | None = None, *,
              seeds: int | None = None, overrides: list[str] = (), jobs: int | None = None,
              out: str | os.PathLike = "results.csv", resume: bool = False, scheduler=None,
              progress: bool = True, seed: int | None = None, chunk: int | None = None
              ) -> str:
    """Run every (grid point, seed) and append each finished run to ``out``; return ``out``.

    scenario_path: a scenario file, or a sweep file (``sweep:`` block, see
        :class:`SweepSpec`) whose params, seeds and ``set`` the arguments extend.
    params: dotted key → values (see :func:`parse_values`).
    seeds: seeds per point (default 1, or the sweep file's); ``seed``: the first.
    jobs: worker processes (default: the cores); 1 runs in this process.
    resume: continue ``out``, running only what it lacks; a file from another
        scenario, grid or version is refused (:class:`UsageError`).
    scheduler: a Dask scheduler address (``tcp://host:8786``) or a
        ``distributed.Client``; overrides ``jobs``.
    chunk: runs per task (:func:`~.executors.results_of`); default: chunks of runs
        inside the compiled run's model, in compiled calls of many runs at once, and
        one run a task otherwise. The same rows, in the same order, either way.
    A run that raises is a row with ``status=error`` and the message, and the sweep
    goes on; after the last run, :class:`SweepFailed` (a :class:`SimulationError`)
    says how many failed. ``resume`` runs them again: the last row of a run wins.
    Raises :class:`SweepInterrupted` on Ctrl-C, after the finished rows are safe.
    """
    out = os.fspath(out)
    if out.endswith(".parquet"):
        raise UsageError(f"--out {out}: results are written as CSV, which can be appended to "
                         "safely row by row; convert a finished file with "
                         "swarmphys.experiments.sweep.read_results(path).to_parquet(...)")
    _check_out(out)
    plan = plan_sweep(scenario_path, params, seeds=seeds, overrides=overrides, seed=seed)
    output.check_distinct({"--out": out}, {"SCENARIO": resolve(scenario_path),
                                           "sweep.scenario": resolve(plan.scenario)})
    with output.locked(out, f"--out {out}"):
        return _run_plan(plan, out, resume=resume, jobs=jobs, scheduler=scheduler,
                         progress=progress, chunk=chunk)


def _run_plan(plan: Plan, out: str, *, resume: bool, jobs: int | None, scheduler,
              progress: bool, chunk: int | None = None) -> str:
    """The rest of :func:`run_sweep`, while it holds the lock on ``out``."""
    exists = os.path.exists(out) and os.path.getsize(out) > 0
    if exists and not resume and _results.header_only(out, plan.columns):
        exists = False  # a sweep that stopped before its first run: start it again
        os.truncate(out, 0)
    if exists and not resume:
        raise UsageError(f"--out {out}: the file exists; add --resume to continue it, or "
                         "choose another --out")
    retry: set[int] = set()
    if exists:
        writer, rows = _results.open_for_resume(out, plan.columns)
        try:
            done, retry = plan.finished(rows, out)
        except UsageError:
            writer.close()
            raise
    else:
        writer, done = _results.create(out, plan.columns), set()
    legacy = writer.columns != plan.columns  # a file from before the status column
    todo = [r for r in plan.runs if r.run_id not in done]
    jobs = default_jobs() if jobs is None else jobs
    if jobs < 1:
        raise UsageError(f"--jobs {jobs}: expected at least 1")
    source = results_of(todo, plan, jobs=jobs, scheduler=scheduler, chunk=chunk)
    bar = Progress(len(plan.runs), len(done), enabled=progress, retry=len(retry))
    count = len(done)
    failed, first = 0, ""
    try:
        with writer, closing(source), _ctrl_c_noted() as ctrl_c:
            for run, metrics, error in source:
                if error is None:
                    writer.append(plan.cells(run, metrics))
                else:
                    failed += 1
                    what = f"{plan.describe(run)}: {error}"
                    first = first or what
                    if failed <= NOTED_FAILURES:
                        more = (" (further failures are not printed)"
                                if failed == NOTED_FAILURES else "")
                        bar.note(f"sweep: run failed, {what}{more}")
                    if not legacy:
                        writer.append(plan.failed_cells(run, error))
                count += 1
                bar.update()
                if ctrl_c:
                    raise KeyboardInterrupt
    except KeyboardInterrupt:
        bar.close()
        raise SweepInterrupted(out, count, len(plan.runs)) from None
    bar.close()
    if failed:
        raise SweepFailed(out, failed, len(plan.runs), first, written=not legacy)
    return out


@contextmanager
def _ctrl_c_noted():
    """Note each Ctrl-C as well as raising it, so that the sweep stops after the
    current row even when the KeyboardInterrupt is swallowed: Python drops an
    exception raised inside a cffi finalizer, such as pymunk freeing a space (and prints
    it as "Exception ignored in ...", with a traceback, which the hook here keeps quiet:
    the interrupt is noted, and acted on)."""
    import signal
    import sys

    noted: list[int] = []

    def handler(signum, frame):
        noted.append(signum)
        raise KeyboardInterrupt

    def unraisable(info) -> None:
        if not isinstance(info.exc_value, KeyboardInterrupt):
            hook(info)

    try:
        previous = signal.signal(signal.SIGINT, deferring(handler))
    except ValueError:  # not the main thread: signals are not ours to handle
        yield noted
        return
    hook, sys.unraisablehook = sys.unraisablehook, unraisable
    try:
        yield noted
    finally:
        signal.signal(signal.SIGINT, previous)
        sys.unraisablehook = hook


def _check_out(out: str) -> None:
    output.check(out, "--out")
