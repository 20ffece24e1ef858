"""Where the runs run: in this process, in local worker processes (``spawn``), or on
a Dask cluster. Each gives ``(run, metrics, error)`` as runs finish; a run's own
failure is its ``error``, anything else stops the sweep."""

from __future__ import annotations

import os
import time

from ...errors import SimulationError, UsageError
from .plan import Plan, Run
from .worker import attempt, failure_message, versions


def results_of(todo: list[Run], plan: Plan, *, jobs: int, scheduler, work=attempt):
    """``(run, metrics, error)`` of each run of ``todo`` as it finishes: on the Dask
    cluster ``scheduler`` if given, else here for ``jobs`` 1 (or one run), else in
    ``jobs`` worker processes (at most one per run).

    work: ``work(run_id, data, overrides, seed, imports)`` does one run and returns
    ``(run_id, metrics, error)`` like :func:`~.worker.attempt` (module level, or a
    picklable object, for the workers); ``swarmphys.envs.evaluate`` gives one that
    runs a policy's episode."""
    if scheduler is not None:
        return _dask(todo, plan, scheduler, work)
    if jobs == 1 or len(todo) <= 1:
        return _serial(todo, plan, work)
    return _processes(todo, plan, min(jobs, len(todo)), work)


def _plugin_modules(plan: Plan) -> tuple[str, ...]:
    """Modules that registered the behaviors the sweep's scenarios use, but for swarmphys'
    own and a script's ``__main__`` (which a ``spawn`` worker runs again itself)."""
    from ...spec.behaviors import registered_behaviors

    registry = registered_behaviors()
    names = {name for sc in plan.scenarios for name in sc.behaviors}
    modules = {registry[n].fn.__module__ for n in names if n in registry}
    return tuple(sorted(m for m in modules if m != "__main__"
                        and m.split(".")[0] != "swarmphys"))


def _serial(todo: list[Run], plan: Plan, work=attempt):
    for run in todo:
        yield run, *work(run.run_id, plan.data, run.overrides, run.seed)[1:]


def _init_worker(parent: int) -> None:
    """Leave Ctrl-C to the parent, and exit when the parent is gone (``kill -9``), which
    the pool itself would not notice: idle workers would wait for work forever."""
    import signal
    import threading

    signal.signal(signal.SIGINT, signal.SIG_IGN)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, name="swarmphys-parent-watch", daemon=True).start()


def _processes(todo: list[Run], plan: Plan, jobs: int, work=attempt):
    """Worker processes started with ``spawn`` (no inherited threads or state, the same on
    every OS); see :func:`_init_worker`."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(jobs, mp_context=ctx, initializer=_init_worker,
                             initargs=(os.getpid(),)) as pool:
        imports = _plugin_modules(plan)
        futures = {pool.submit(work, r.run_id, plan.data, r.overrides, r.seed, imports): r
                   for r in todo}
        try:
            yield from _finished(futures, as_completed)
        finally:
            for future in futures:
                future.cancel()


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


def _dask(todo: list[Run], plan: Plan, scheduler, work=attempt):
    """Runs on a Dask distributed cluster (``scheduler``: an address or a ``Client``)."""
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise UsageError("--scheduler needs dask.distributed: "
                         "pip install 'swarmphys[cluster]'") from None
    own = not isinstance(scheduler, Client)
    if own:
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError, ValueError) as e:
            raise UsageError(f"--scheduler {scheduler}: cannot connect: {e}") from None
    else:
        client = scheduler
    futures = {}
    try:
        _check_worker_versions(client)
        data = client.scatter(plan.data, broadcast=True, hash=False)
        imports = _plugin_modules(plan)
        for r in todo:
            futures[client.submit(work, r.run_id, data, r.overrides, r.seed, imports,
                                  pure=False)] = r
        yield from _finished(futures, as_completed)
    finally:
        client.cancel(list(futures))
        if own:
            client.close()


def _check_worker_versions(client) -> None:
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
