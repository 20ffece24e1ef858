"""What a worker runs: one sweep run from plain data, ``--set`` texts and a seed, so
that it gives the same numbers in this process, a worker process or a Dask worker."""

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
