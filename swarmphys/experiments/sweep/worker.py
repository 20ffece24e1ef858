"""What a worker runs: one sweep run (or a chunk of them) from plain data, ``--set``
texts and a seed, so that it gives the same numbers in this process, a worker process
or a Dask worker."""

from __future__ import annotations

import importlib
import os
import traceback

import pymunk

from ... import __version__
from ...errors import SwarmphysError
from ...spec.loading import scenario_from_data


def run_one(run_id: int, data: dict, overrides: tuple[str, ...], seed: int
            ) -> tuple[int, dict]:
    """Run one sweep point: ``swarmphys run`` with these ``--set`` texts and ``--seed``.

    Module level and free of state so that worker processes and Dask workers can
    call it. Returns ``(run_id, metrics)``, metrics as :func:`flat_metrics` gives.
    """
    from ...core.simulation import Simulation
    from ...output.report import build_report, flat_metrics

    sim = Simulation(scenario_from_data(data, overrides=list(overrides), seed=seed))
    sim.run()
    return run_id, flat_metrics(build_report(sim))


def attempt(run_id: int, data: dict, overrides: tuple[str, ...], seed: int,
            imports: tuple[str, ...] = ()) -> tuple[int, dict | None, str | None]:
    """:func:`run_one`, with a failure caught where it happens (in the worker):
    ``(run_id, metrics, None)``, or ``(run_id, None, message)`` if the run raised.

    Anything a worker pool or a cluster raises instead (a worker that died, a lost
    connection) is then not a failure of the run, and stops the sweep.
    imports: modules to import first, those that register the scenario's behaviors
        from Python (a ``spawn`` worker or a Dask worker starts without them).
    """
    try:
        for module in imports:
            importlib.import_module(module)
        return (*run_one(run_id, data, overrides, seed), None)
    except Exception as e:  # noqa: BLE001 - any failure of one run becomes its row
        return run_id, None, failure_message(e)


BATCH = 64
"""Runs prepared and run together in one compiled call."""


def attempt_chunk(runs: tuple[tuple[int, tuple[str, ...], int], ...], data: dict,
                  imports: tuple[str, ...] = ()) -> list[tuple[int, dict | None, str | None]]:
    """:func:`attempt` of each ``(run_id, overrides, seed)`` of ``runs``, in their order:
    the same rows, with the runs inside the compiled run's model run :data:`BATCH` at a
    time in one compiled call (:func:`swarmphys.core.paths.whole_run.reports_of`,
    ``numba.prange`` over this process's numba threads), the others one by one."""
    try:
        for module in imports:
            importlib.import_module(module)
    except Exception as e:  # noqa: BLE001 - every run of the chunk fails as attempt's would
        return [(run_id, None, failure_message(e)) for run_id, _, _ in runs]
    return [(run_id, None, failure_message(m)) if isinstance(m, Exception) else
            (run_id, m, None) for (run_id, _, _), m in zip(runs, _chunk_metrics(runs, data))]


def run_chunk(runs: tuple[tuple[int, tuple[str, ...], int], ...], data: dict,
              imports: tuple[str, ...] = ()) -> list[dict]:
    """:func:`run_one`'s metrics of each run of ``runs``, in order, run as
    :func:`attempt_chunk` runs them (``imports`` first: the modules that register the
    scenario's behaviors, for a ``spawn`` worker); the first failing run's exception is
    raised."""
    for module in imports:
        importlib.import_module(module)
    metrics = _chunk_metrics(runs, data)
    for m in metrics:
        if isinstance(m, Exception):
            raise m
    return metrics


def _chunk_metrics(runs, data: dict) -> list:
    """Each run's metrics (:func:`flat_metrics`), or the exception it raised."""
    from ...core.paths.whole_run import reports_of
    from ...output.report import flat_metrics

    out: list = []
    for start in range(0, len(runs), BATCH):
        part: list = []
        for _, overrides, seed in runs[start:start + BATCH]:
            try:
                part.append(scenario_from_data(data, overrides=list(overrides), seed=seed))
            except Exception as e:  # noqa: BLE001 - any failure of one run becomes its row
                part.append(e)
        scenarios = [s for s in part if not isinstance(s, Exception)]
        reports = iter(reports_of(scenarios, chunk=BATCH, catch=True))
        out.extend(s if isinstance(s, Exception) else _metrics(next(reports), flat_metrics)
                   for s in part)
    return out


def _metrics(report, flat_metrics):
    return report if isinstance(report, Exception) else flat_metrics(report)


def failure_message(e: BaseException) -> str:
    """One line: the exception's type and text, and for an exception swarmphys did
    not raise on purpose (a bug) the place it was raised."""
    text = " ".join(line.strip() for line in str(e).splitlines() if line.strip())
    message = f"{type(e).__name__}: {text}" if text else type(e).__name__
    if not isinstance(e, SwarmphysError) and e.__traceback__ is not None:
        frame = traceback.extract_tb(e.__traceback__)[-1]
        message += f" (at {os.path.basename(frame.filename)}:{frame.lineno} in {frame.name})"
    return message


def versions() -> tuple[str, str]:
    """(swarmphys, pymunk) versions of this process: a Dask worker's must match."""
    return __version__, pymunk.version
