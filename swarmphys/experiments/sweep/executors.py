"""Where the runs run: in this process, in local worker processes (``spawn``), or on
a Dask cluster. Each gives ``(run, metrics, error)`` as runs finish; a run's own
failure is its ``error``, anything else stops the sweep.

Runs inside the compiled run's model (:mod:`swarmphys.core.paths.whole_run`) go in chunks:
one task is a chunk of runs, which the worker runs in compiled calls of many runs at
once (:func:`~.worker.attempt_chunk`), and the rows come back in the order of the runs,
whatever the chunking, the processes or the threads. ``jobs`` counts processes; the
numba threads of each share the cores left, ``max(1, cores // jobs)`` of them
(:func:`threads_for`), so processes × threads stay within the machine
(docs/notes/performance.md, "Processes and threads")."""

from __future__ import annotations

import os
import time
from contextlib import contextmanager

from ...errors import SimulationError, UsageError
from .plan import Plan, Run
from .worker import attempt, attempt_chunk, failure_message, versions

CHUNK = 64
"""Runs per chunk at most: enough to keep numba's threads busy, few enough that rows
reach the results file (and a Ctrl-C stops the sweep) within a second or so."""


def results_of(todo: list[Run], plan: Plan, *, jobs: int, scheduler, work=attempt,
               chunk: int | None = None):
    """``(run, metrics, error)`` of each run of ``todo`` as it finishes: on the Dask
    cluster ``scheduler`` if given, else here for ``jobs`` 1 (or one run), else in
    ``jobs`` worker processes (at most one per run).

    work: ``work(run_id, data, overrides, seed, imports)`` does one run and returns
    ``(run_id, metrics, error)`` like :func:`~.worker.attempt` (module level, or a
    picklable object, for the workers); ``swarmphys.envs.evaluate`` gives one that
    runs a policy's episode.
    chunk: runs per task; default (None) :func:`chunk_size`, which is 1 (one run a
        task, in the order they finish) unless ``work`` is :func:`~.worker.attempt` and
        the sweep's first run is inside the compiled run's model. Chunks give their
        rows in the order of ``todo``; neither the chunk nor the threads change a number.
    """
    workers = jobs if scheduler is None else 1
    if chunk is None:
        chunk = chunk_size(todo, plan, workers) if work is attempt else 1
    if chunk > 1 and work is not attempt:
        raise ValueError("results_of: chunks are runs of the sweep's own worker (attempt)")
    if chunk > 1:
        chunks = [todo[k:k + chunk] for k in range(0, len(todo), chunk)]
        if scheduler is not None:
            return _dask(todo, plan, scheduler, chunks=chunks)
        if jobs == 1 or len(chunks) == 1:
            return _serial_chunks(chunks, plan)
        return _processes(todo, plan, min(jobs, len(chunks)), chunks=chunks)
    if scheduler is not None:
        return _dask(todo, plan, scheduler, work)
    if jobs == 1 or len(todo) <= 1:
        return _serial(todo, plan, work)
    return _processes(todo, plan, min(jobs, len(todo)), work)


def chunk_size(todo: list[Run], plan: Plan, jobs: int) -> int:
    """Runs per task: 1 when the sweep's first grid point is outside the compiled run's
    model (each run a task, as a rigid sweep always ran), else up to :data:`CHUNK`, and
    small enough that every process gets about four chunks."""
    if len(todo) <= 1 or not _compiled(plan):
        return 1
    return max(1, min(CHUNK, -(-len(todo) // (4 * max(1, jobs)))))


def _compiled(plan: Plan) -> bool:
    """The first grid point's run is inside the compiled run's model. A run of a chunk
    that is not (a parameter changed its model) still runs, one by one, in its chunk."""
    from ...core.paths.whole_run import UP_TO
    from ...core.simulation import Simulation

    sc = plan.scenarios[0]
    if sc.physics.contacts != "kinematic" or sc.grouped or sc.robots.count > UP_TO:
        return False   # known without building the world (a crowd's takes seconds)
    try:
        return Simulation(sc)._whole_refusal is None
    except Exception:  # noqa: BLE001 - that run fails in its worker, with its own row
        return False


def threads_for(jobs: int) -> int:
    """numba threads for each of ``jobs`` processes: the cores left to each, at least 1
    and at most ``NUMBA_NUM_THREADS``."""
    import numba

    return max(1, min(numba.config.NUMBA_NUM_THREADS, default_jobs() // max(1, jobs)))


def _plugin_modules(plan: Plan) -> tuple[str, ...]:
    """Modules that registered the behaviors the sweep's scenarios use (see
    :func:`plugin_modules`)."""
    return plugin_modules({name for sc in plan.scenarios for name in sc.behaviors})


def plugin_modules(names) -> tuple[str, ...]:
    """Modules that registered the behaviors ``names``, but for swarmphys' own and a
    script's ``__main__`` (which a ``spawn`` worker runs again itself): what a worker
    imports before it builds a run."""
    from ...spec.behaviors import registered_behaviors

    registry = registered_behaviors()
    modules = {registry[n].fn.__module__ for n in names if n in registry}
    return tuple(sorted(m for m in modules if m != "__main__"
                        and m.split(".")[0] != "swarmphys"))


def _serial(todo: list[Run], plan: Plan, work=attempt):
    for run in todo:
        yield run, *work(run.run_id, plan.data, run.overrides, run.seed)[1:]


def _serial_chunks(chunks: list[list[Run]], plan: Plan):
    for part in chunks:
        yield from _rows(part, attempt_chunk(_plain(part), plan.data))


def _plain(part: list[Run]) -> tuple[tuple[int, tuple[str, ...], int], ...]:
    return tuple((r.run_id, r.overrides, r.seed) for r in part)


def _rows(part: list[Run], results: list[tuple]):
    """(run, metrics, error) of each run of a chunk, from its worker's results."""
    return ((run, *result[1:]) for run, result in zip(part, results))


def _init_worker(parent: int, threads: int | None = None) -> None:
    """Leave Ctrl-C to the parent, and exit when the parent is gone (``kill -9``), which
    the pool itself would not notice: idle workers would wait for work forever.
    threads: this process's numba threads (:func:`threads_for`)."""
    import signal
    import threading

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if threads is not None:
        import numba

        numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, name="swarmphys-parent-watch", daemon=True).start()


def worker_pool(jobs: int):
    """``jobs`` worker processes started with ``spawn`` (no inherited threads or state,
    the same on every OS), each with :func:`threads_for` numba threads; see
    :func:`_init_worker`."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    return ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("spawn"),
                               initializer=_init_worker,
                               initargs=(os.getpid(), threads_for(jobs)))


def _processes(todo: list[Run], plan: Plan, jobs: int, work=attempt, chunks=None):
    """:func:`_tasks` in :func:`worker_pool`."""
    from concurrent.futures import as_completed

    with worker_pool(jobs) as pool:
        futures, rows = _tasks(pool.submit, todo, chunks, plan.data, _plugin_modules(plan),
                               work, as_completed)
        try:
            yield from rows
        finally:
            for future in futures:
                future.cancel()


def _tasks(submit, todo: list[Run], chunks: list[list[Run]] | None, data, imports, work,
           as_completed):
    """Submit one run a task (rows as the runs finish), or with ``chunks`` one chunk a
    task (:func:`~.worker.attempt_chunk`; the rows in the order of the chunks: a chunk
    that finished early waits for those before it): (futures, the rows)."""
    if chunks is None:
        futures = {submit(work, r.run_id, data, r.overrides, r.seed, imports): r for r in todo}
        return futures, _finished(futures, as_completed)
    futures = {submit(attempt_chunk, _plain(part), data, imports): part for part in chunks}
    return futures, _chunks_in_order(futures)


def _chunks_in_order(futures: dict):
    """(run, metrics, error) of each run of each chunk, chunk after chunk (futures of
    ``concurrent.futures`` or Dask); an exception is the pool's or the cluster's, and
    stops the sweep, as in :func:`_finished`."""
    for future, part in futures.items():
        try:
            results = future.result()
        except Exception as e:  # noqa: BLE001 - reported with the chunk it happened in
            run = part[0]
            sets = " ".join(f"--set {t}" for t in run.overrides)
            raise SimulationError(f"the sweep stopped: running {sets} --seed {run.seed} "
                                  f"(and {len(part) - 1} more runs with it): "
                                  f"{failure_message(e)}") from None
        yield from _rows(part, results)


def _finished(futures: dict, as_completed):
    """(run, metrics, error) of each future as it completes (``concurrent.futures`` or
    Dask). The run's own failures come back as ``error``; an exception here is the
    pool's or the cluster's, and stops the sweep."""
    for future in as_completed(futures):
        run = futures[future]
        try:
            yield run, *future.result()[1:]
        except Exception as e:  # noqa: BLE001 - reported with the run it happened in
            sets = " ".join(f"--set {t}" for t in run.overrides)
            raise SimulationError(f"the sweep stopped: running {sets} --seed {run.seed}: "
                                  f"{failure_message(e)}") from None


def _dask(todo: list[Run], plan: Plan, scheduler, work=attempt, chunks=None):
    """:func:`_tasks` on a Dask distributed cluster (``scheduler``: an address or a
    ``Client``); a chunk's numba threads are its worker's own."""
    with dask_client(scheduler) as client:
        from distributed import as_completed

        futures: dict = {}
        try:
            check_worker_versions(client)
            data = client.scatter(plan.data, broadcast=True, hash=False)
            futures, rows = _tasks(lambda fn, *a: client.submit(fn, *a, pure=False), todo,
                                   chunks, data, _plugin_modules(plan), work, as_completed)
            yield from rows
        finally:
            client.cancel(list(futures))


@contextmanager
def dask_client(scheduler):
    """The ``distributed.Client`` of ``scheduler`` (an address: connected here and
    closed after; a ``Client``: used as it is)."""
    try:
        from distributed import Client
    except ImportError:
        raise UsageError("--scheduler needs dask.distributed: "
                         "pip install 'swarmphys[cluster]'") from None
    if isinstance(scheduler, Client):
        yield scheduler
        return
    try:
        client = Client(scheduler, timeout="20s")
    except (OSError, TimeoutError, ValueError) as e:
        raise UsageError(f"--scheduler {scheduler}: cannot connect: {e}") from None
    try:
        yield client
    finally:
        client.close()


def check_worker_versions(client) -> None:
    """A usage error when a worker runs other versions of the packages than here."""
    here = versions()
    for worker, theirs in client.run(versions).items():
        if tuple(theirs) != here:
            raise UsageError(f"Dask worker {worker} has swarmphys {theirs[0]} with pymunk "
                             f"{theirs[1]}, this is swarmphys {here[0]} with pymunk {here[1]}: "
                             "install the same versions on every worker")


def default_jobs() -> int:
    """The cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1
