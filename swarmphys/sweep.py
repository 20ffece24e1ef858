"""Sweeps: every combination of parameter values × every seed, run serially, in
worker processes or on a Dask cluster, each finished run appended at once to a
results file (:mod:`swarmphys.results`) so that a stopped sweep resumes.

A run is exactly ``swarmphys run SCENARIO --set ... --set KEY=VALUE ... --seed
SEED``: the worker :func:`run_one` gets the scenario's plain data, the
``--set`` texts and the seed, so it gives the same numbers in any process, on
any machine with the same swarmphys and pymunk. The k-th of ``--seeds N``
(k = 0 … N-1) is ``seed + k``, ``seed`` being the scenario's (or ``--seed``):
the same seeds for every parameter combination (common random numbers), the
first one the scenario's own. The simulation expands each seed through
``numpy.random.SeedSequence``, which hashes it, so neighbouring integers give
independent streams.
"""

from __future__ import annotations

import importlib
import itertools
import os
import re
import sys
import time
import traceback
from contextlib import closing, contextmanager
from dataclasses import dataclass, field
from decimal import Decimal
from pathlib import Path
from typing import Any

import numpy as np
import pymunk
import yaml

from . import __version__, output
from . import results as _results
from .catalog import builtin_path, resolve
from .errors import ScenarioError, SimulationError, SwarmphysError, UsageError
from .loading import parse_override, read_yaml_file, scenario_from_data
from .report import METRIC_COLUMNS
from .results import read_results  # noqa: F401 - part of this module's API
from .scenario import Scenario
from .seeding import generator

_NUMBER = re.compile(r"[-+]?(\d+(\.\d*)?|\.\d+)([eE][-+]?\d+)?")
_INTEGER = re.compile(r"[-+]?\d+")
MAX_VALUES = 1_000_000
NOTED_FAILURES = 10
"""Failed runs a sweep prints as they happen; the rest are only in the results file."""
WORLD_SECTIONS = ("robots", "arena", "obstacles", "target")
"""Parameters under these keys change the starting world: the start of each distinct
world is checked with every seed up front (a formation that does not fit fails before
the sweep starts); otherwise only the base scenario's, with every seed."""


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


# --- values and grids -------------------------------------------------------------------

def parse_values(text: str) -> list:
    """``"START:STOP:STEP"`` (inclusive) or ``"v1,v2,..."`` (YAML scalars) → values.

    Ranges are counted in decimal, without floating-point drift: ``0.1:10:0.1``
    is exactly 100 values and the third is the float ``0.3``. A range of
    integers (``1:9:2``) gives ints.
    """
    text = str(text).strip()
    parts = [p.strip() for p in text.split(":")]
    if len(parts) > 1 and "," not in text:
        if len(parts) != 3 or not all(_NUMBER.fullmatch(p) for p in parts):
            raise UsageError(f"range {text!r}: expected START:STOP:STEP with numbers, "
                             "e.g. 0.1:10:0.1")
        return _range(*parts)
    values = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            raise UsageError(f"values {text!r}: expected v1,v2,... with no empty item")
        try:
            values.append(yaml.safe_load(part))
        except yaml.YAMLError:
            raise UsageError(f"value {part!r} in {text!r} is not a YAML scalar") from None
    return values


def _range(start: str, stop: str, step: str) -> list:
    a, b, s = Decimal(start), Decimal(stop), Decimal(step)
    where = f"range {start}:{stop}:{step}"
    if s <= 0:
        raise UsageError(f"{where}: STEP must be positive")
    if b < a:
        raise UsageError(f"{where}: STOP is below START")
    n = int((b - a) // s) + 1
    if n > MAX_VALUES:
        raise UsageError(f"{where}: {n} values, more than {MAX_VALUES}")
    kind = int if all(_INTEGER.fullmatch(p) for p in (start, stop, step)) else float
    return [kind(a + i * s) for i in range(n)]


def expand_grid(params: dict[str, list]) -> list[dict]:
    """Every combination of the values, as ``{key: value}``; the first key varies slowest."""
    keys = list(params)
    return [dict(zip(keys, combo)) for combo in itertools.product(*(params[k] for k in keys))]


def value_text(value: Any) -> str:
    """The YAML text of a value, as ``--set KEY=TEXT`` reads it back exactly."""
    if isinstance(value, np.generic):
        value = value.item()
    text = yaml.safe_dump(value, default_flow_style=True, width=float("inf"))
    return text.removesuffix("\n").removesuffix("\n...")


def seed_list(base: int, n: int) -> list[int]:
    """The seeds of a sweep with ``--seeds n`` from the scenario's seed ``base``."""
    return [base + k for k in range(n)]


# --- sweep files ------------------------------------------------------------------------

@dataclass
class SweepSpec:
    """What a sweep file asks for. Format (YAML)::

        sweep:
          scenario: square9.yaml            # relative to this file
          params:                           # a range text, a list, or one value
            behaviors.avoid_collision.weight: 0.1:10:0.1
            behaviors.move_to_goal.weight: [0.1, 0.2, 0.3]
          seeds: 3                          # optional, default 1
          seed: 1                           # optional, overrides the scenario's seed
          set: {robots.count: 16}           # optional, like --set (or a list of "K=V")
    """

    scenario: str
    params: dict[str, list]
    seeds: int | None = None
    seed: int | None = None
    overrides: list[str] = field(default_factory=list)


_SPEC_KEYS = ("scenario", "params", "seeds", "seed", "set")


def read_sweep_file(path: str, data: Any, text: str) -> SweepSpec | None:
    """The :class:`SweepSpec` of a parsed YAML file, or None if it has no ``sweep:`` block."""
    if not (isinstance(data, dict) and "sweep" in data):
        return None

    def bad(message: str, key: str = "sweep") -> ScenarioError:
        return ScenarioError(message, file=path, line=lines.get(tuple(key.split("."))), key=key)

    lines: dict = {("sweep",): 1}
    node = yaml.compose(text, Loader=yaml.SafeLoader)
    raw: dict[str, str] = {}  # params given as plain text, read before YAML's base-60 ints
    for k, v in node.value:
        lines[(k.value,)] = k.start_mark.line + 1
        if k.value == "sweep" and isinstance(v, yaml.MappingNode):
            for k2, v2 in v.value:
                lines[("sweep", k2.value)] = k2.start_mark.line + 1
                if k2.value == "params" and isinstance(v2, yaml.MappingNode):
                    for k3, v3 in v2.value:
                        lines[("sweep", "params", k3.value)] = k3.start_mark.line + 1
                        if isinstance(v3, yaml.ScalarNode):
                            raw[k3.value] = v3.value
    if set(data) != {"sweep"}:
        extra = sorted(set(data) - {"sweep"})
        raise bad(f"a sweep file holds only 'sweep:'; found also {', '.join(extra)} "
                  "(put the scenario in its own file and name it in sweep.scenario)")
    block = data["sweep"]
    if not isinstance(block, dict):
        raise bad("expected a mapping with scenario, params, seeds, seed, set")
    for key in block:
        if key not in _SPEC_KEYS:
            raise bad(f"unknown key; expected one of: {', '.join(_SPEC_KEYS)}", f"sweep.{key}")
    scenario = block.get("scenario")
    if not isinstance(scenario, str):
        raise bad("expected the path of the scenario file", "sweep.scenario")
    params = block.get("params")
    if not isinstance(params, dict) or not params:
        raise bad("expected a mapping of dotted keys to values", "sweep.params")
    out: dict[str, list] = {}
    for key, value in params.items():
        try:
            if isinstance(value, list):
                out[str(key)] = value
            else:
                out[str(key)] = parse_values(raw.get(key, value_text(value)))
        except UsageError as e:
            raise bad(str(e), f"sweep.params.{key}") from None
    for key in ("seeds", "seed"):
        v = block.get(key)
        if v is not None and (not isinstance(v, int) or isinstance(v, bool) or v < 0
                              or (key == "seeds" and v < 1)):
            raise bad("expected a positive integer" if key == "seeds"
                      else "expected a non-negative integer", f"sweep.{key}")
    sets = block.get("set") or []
    if isinstance(sets, dict):
        sets = [f"{k}={value_text(v)}" for k, v in sets.items()]
    elif not (isinstance(sets, list) and all(isinstance(s, str) for s in sets)):
        raise bad("expected a mapping of dotted keys to values, or a list of 'K=V'",
                  "sweep.set")
    beside = Path(path).parent / scenario  # a built-in name when no such file is there
    if os.path.lexists(beside) or builtin_path(scenario) is None:
        scenario = str(beside)
    return SweepSpec(scenario=scenario, params=out, seeds=block.get("seeds"),
                     seed=block.get("seed"), overrides=list(sets))


# --- planning: everything checked before the first run ----------------------------------

@dataclass(frozen=True)
class Run:
    """One run of a sweep: a grid point and a seed."""

    run_id: int
    point: int
    """Index of the grid point in :attr:`Plan.points`."""
    seed: int
    overrides: tuple[str, ...]
    """Every ``--set`` text of the run: the sweep's, then one per parameter."""


@dataclass
class Plan:
    """A validated sweep: scenario data, grid, seeds, the runs and the results' columns."""

    scenario: str
    data: dict
    params: dict[str, list]
    seeds: list[int]
    points: list[dict]
    scenarios: list[Scenario]
    """The validated scenario of each grid point (with the first seed)."""
    runs: list[Run]
    columns: list[str]
    point_texts: list[dict[str, str]] = field(default_factory=list)
    """Each grid point's values as ``--set`` texts, made once per point rather than once
    per row (docs/notes/performance.md)."""

    def cells(self, run: Run, metrics: dict) -> dict[str, str]:
        """A results row as text: parameters as ``--set`` values, then seed and metrics."""
        if self.point_texts:
            row = dict(self.point_texts[run.point])
        else:
            row = {k: value_text(v) for k, v in self.points[run.point].items()}
        row["seed"] = str(run.seed)
        row.update({k: _results.cell(v) for k, v in metrics.items() if k != "seed"})
        row["status"] = _results.OK
        return row

    def failed_cells(self, run: Run, message: str) -> dict[str, str]:
        """The row of a run that raised: no metrics, but the hash and versions that
        ``--resume`` checks, ``status=error`` and the message."""
        row = self.cells(run, {})
        row["scenario_hash"] = self.digest(run)
        row["swarmphys_version"], row["pymunk_version"] = versions()
        row["status"], row["error"] = _results.ERROR, message
        return row

    def digest(self, run: Run) -> str:
        return self.scenarios[run.point].model_copy(update={"seed": run.seed}).digest()

    def key(self, cells: dict[str, str]) -> tuple[str, ...]:
        return tuple(cells[k] for k in self.params) + (cells["seed"],)

    def finished(self, rows: list[dict[str, str]], path: str) -> tuple[set[int], set[int]]:
        """Run ids of ``rows`` (a results file being resumed) that finished, and those
        whose last row is an error (to run again); refuses a file from another scenario,
        grid or swarmphys with :class:`UsageError`. A run may have several rows only
        while it failed: error rows, then at most one ``ok`` row, the last."""
        by_key = {self.key(self.cells(r, {})): r for r in self.runs}
        done: set[int] = set()
        failed: set[int] = set()
        for lineno, row in enumerate(rows, start=2):
            run = by_key.get(self.key(row))
            where = f"--resume {path}: line {lineno} ({self._describe(row)})"
            if run is None:
                raise UsageError(f"{where} is not a run of this sweep: the file comes from a "
                                 "different grid or seeds. Use another --out, or rerun the "
                                 "original command with --resume.")
            if run.run_id in done:
                raise UsageError(f"{where} appears twice in the file")
            expected = self.digest(run)
            if row["scenario_hash"] != expected:
                raise UsageError(f"{where} has scenario hash {row['scenario_hash'][:12]}…, "
                                 f"this sweep's is {expected[:12]}…: the file comes from a "
                                 "different scenario or --set. Use another --out.")
            versions = (row["swarmphys_version"], row["pymunk_version"])
            if versions != (__version__, pymunk.version):
                raise UsageError(f"{where} was run with swarmphys {versions[0]} and pymunk "
                                 f"{versions[1]}, this is swarmphys {__version__} with pymunk "
                                 f"{pymunk.version}: results would not be comparable")
            status = row.get("status", _results.OK)
            if status == _results.OK:
                done.add(run.run_id)
                failed.discard(run.run_id)
            elif status == _results.ERROR:
                failed.add(run.run_id)
            else:
                raise UsageError(f"{where} has status {status!r}, expected "
                                 f"{_results.OK} or {_results.ERROR}")
        return done, failed

    def _describe(self, row: dict[str, str]) -> str:
        return ", ".join(f"{k}={row[k]}" for k in [*self.params, "seed"])

    def describe(self, run: Run) -> str:
        """The run's grid point and seed, as ``K=V, ..., seed=S``."""
        return self._describe(self.cells(run, {}))


def plan_sweep(scenario_path: str | os.PathLike, params: dict[str, list] | None = None, *,
               seeds: int | None = None, overrides: list[str] = (),
               seed: int | None = None) -> Plan:
    """Read the scenario (or sweep file) and check every grid point, without running.

    Bad input raises :class:`ScenarioError` or :class:`UsageError` (exit 2),
    naming the ``--param`` or ``--set`` at fault.
    """
    path = os.fspath(scenario_path)
    text, data, lines = read_yaml_file(path)
    spec = read_sweep_file(path, data, text)
    params = dict(params or {})
    overrides = list(overrides)
    if spec is not None:
        params = {**spec.params, **params}
        overrides = spec.overrides + overrides
        seeds = spec.seeds if seeds is None else seeds
        seed = spec.seed if seed is None else seed
        path = spec.scenario
        text, data, lines = read_yaml_file(path)
        if isinstance(data, dict) and "sweep" in data:
            raise ScenarioError("expected a scenario, found another sweep file", file=path)
    seeds = 1 if seeds is None else seeds
    if not isinstance(seeds, int) or seeds < 1:
        raise UsageError(f"--seeds {seeds}: expected a positive number of seeds")
    if not params:
        raise UsageError("nothing to sweep: give at least one --param KEY=VALUES")
    base = scenario_from_data(data, file=path, lines=lines, overrides=overrides, seed=seed)
    seed_values = seed_list(base.seed, seeds)
    world = any(k.split(".")[0] in WORLD_SECTIONS for k in params)
    _check_starts(base, [base.seed] if world else seed_values, path, lines)
    set_keys = {parse_override(t)[0] for t in overrides}
    for key, values in params.items():
        parse_override(f"{key}=0")  # a well-formed dotted key
        if key == "seed":
            raise UsageError("--param seed: sweep seeds with --seeds N (and --seed FIRST)")
        if key in set_keys:
            raise UsageError(f"--param {key}: also given with --set; give it once")
        if not isinstance(values, list | tuple) or not values:
            raise UsageError(f"--param {key}: expected a non-empty list of values")
        texts = [value_text(v) for v in values]
        if len(set(texts)) != len(texts):
            raise UsageError(f"--param {key}: a value is repeated in {', '.join(texts)}")
    params = {k: list(v) for k, v in params.items()}
    pre = data
    for text in overrides:
        pre = _apply(pre, text)
    points = expand_grid(params)
    value_texts = {k: [value_text(v) for v in vs] for k, vs in params.items()}
    point_texts = [dict(zip(params, combo)) for combo in
                   itertools.product(*value_texts.values())]  # the order of expand_grid
    scenarios = []
    starts_checked: set[str] = set()
    for point, cells in zip(points, point_texts):
        texts = [f"{k}={t}" for k, t in cells.items()]
        try:
            sc = scenario_from_data(pre, file=path, lines=lines, overrides=texts, seed=base.seed)
        except ScenarioError as e:
            raise _as_param_error(e, point) from None
        if world:
            start = sc.model_dump_json(include={"arena", "obstacles", "robots"})
            if start not in starts_checked:
                _check_starts(sc, seed_values, path, lines, point)
                starts_checked.add(start)
        scenarios.append(sc)
    runs = []
    for i, cells in enumerate(point_texts):
        texts = tuple(overrides) + tuple(f"{k}={t}" for k, t in cells.items())
        runs.extend(Run(len(runs), i, s, texts) for s in seed_values)
    return Plan(scenario=path, data=data, params=params, seeds=seed_values, points=points,
                scenarios=scenarios, runs=runs,
                columns=[*params, "seed", *METRIC_COLUMNS, *_results.STATUS_COLUMNS],
                point_texts=point_texts)


def _apply(data: dict, text: str) -> dict:
    from .loading import apply_override

    return apply_override(data, *parse_override(text))


def _check_starts(sc: Scenario, seeds: list[int], path: str, lines: dict,
                  point: dict | None = None) -> None:
    """Check the start of the world of ``sc`` with every seed, as building the world in
    the run would: a formation with ``jitter`` or ``type: random`` may fit with one seed
    and not with another. Raises a :class:`ScenarioError` naming the file, the grid
    point and the seeds that fail."""
    from .world import check_start, static_space

    space = static_space(sc)
    failed: list[tuple[int, ScenarioError]] = []
    for s in seeds:
        try:
            check_start(sc, generator(s, "formation"), space)
        except ScenarioError as e:
            failed.append((s, e))
    if not failed:
        return
    s, e = failed[0]
    where = [f"seed {s}"]
    if len(seeds) > 1:
        bad = ", ".join(str(f[0]) for f in failed)
        where.append(f"{len(failed)} of the {len(seeds)} seeds {seeds[0]}..{seeds[-1]} fail: "
                     f"{bad}" if len(failed) > 1 else
                     f"the only one of the seeds {seeds[0]}..{seeds[-1]} that fails")
    if point is not None:
        where.append("grid point " + ", ".join(f"{k}={value_text(v)}" for k, v in point.items()))
    key = e.key or "robots.formation"
    raise ScenarioError(f"{e.message} (with {'; '.join(where)})", file=e.file or path,
                        line=lines.get(tuple(key.split("."))), key=key)


def _as_param_error(e: ScenarioError, point: dict) -> ScenarioError:
    """Point an error at the ``--param`` that caused it rather than at ``--set``."""
    for key, value in point.items():
        if e.file == f"--set {key}={value_text(value)}":
            return ScenarioError(e.message, file=f"--param {key} (value {value_text(value)})",
                                 key=e.key)
    where = ", ".join(f"{k}={value_text(v)}" for k, v in point.items())
    return ScenarioError(f"{e.message} (grid point {where})", file=e.file, line=e.line,
                         key=e.key)


# --- running ----------------------------------------------------------------------------

def run_one(run_id: int, data: dict, overrides: tuple[str, ...], seed: int
            ) -> tuple[int, dict]:
    """Run one sweep point: ``swarmphys run`` with these ``--set`` texts and ``--seed``.

    Module level and free of state so that worker processes and Dask workers can
    call it. Returns ``(run_id, metrics)``, metrics as :func:`flat_metrics` gives.
    """
    from .report import build_report, flat_metrics
    from .simulation import Simulation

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


def _plugin_modules(plan: Plan) -> tuple[str, ...]:
    """Modules that registered the behaviors the sweep's scenarios use, but for swarmphys'
    own and a script's ``__main__`` (which a ``spawn`` worker runs again itself)."""
    from .behaviors import registered_behaviors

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


def versions() -> tuple[str, str]:
    """(swarmphys, pymunk) versions of this process: a Dask worker's must match."""
    return __version__, pymunk.version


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


def run_sweep(scenario_path: str | os.PathLike, params: dict[str, list] | None = None, *,
              seeds: int | None = None, overrides: list[str] = (), jobs: int | None = None,
              out: str | os.PathLike = "results.csv", resume: bool = False, scheduler=None,
              progress: bool = True, seed: int | None = None) -> str:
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
    A run that raises is a row with ``status=error`` and the message, and the sweep
    goes on; after the last run, :class:`SweepFailed` (a :class:`SimulationError`)
    says how many failed. ``resume`` runs them again: the last row of a run wins.
    Raises :class:`SweepInterrupted` on Ctrl-C, after the finished rows are safe.
    """
    out = os.fspath(out)
    if out.endswith(".parquet"):
        raise UsageError(f"--out {out}: results are written as CSV, which can be appended to "
                         "safely row by row; convert a finished file with "
                         "swarmphys.sweep.read_results(path).to_parquet(...)")
    _check_out(out)
    plan = plan_sweep(scenario_path, params, seeds=seeds, overrides=overrides, seed=seed)
    output.check_distinct({"--out": out}, {"SCENARIO": resolve(scenario_path),
                                           "sweep.scenario": resolve(plan.scenario)})
    with output.locked(out, f"--out {out}"):
        return _run_plan(plan, out, resume=resume, jobs=jobs, scheduler=scheduler,
                         progress=progress)


def executor(todo: list[Run], plan: Plan, *, jobs: int | None = None, scheduler=None,
             work=attempt):
    """``(run, metrics, error)`` of each run of ``todo`` as it finishes: in this process
    (``jobs`` 1), in worker processes, or on a Dask cluster (``scheduler``), as a sweep
    runs them. ``work(run_id, data, overrides, seed, imports)`` does one run, returning
    ``(run_id, metrics, error)`` like :func:`attempt` (module level, or a picklable
    object, for the workers); ``swarmphys.envs.evaluate`` gives one that runs a policy."""
    jobs = default_jobs() if jobs is None else jobs
    if jobs < 1:
        raise UsageError(f"--jobs {jobs}: expected at least 1")
    if scheduler is not None:
        return _dask(todo, plan, scheduler, work)
    if jobs == 1 or len(todo) <= 1:
        return _serial(todo, plan, work)
    return _processes(todo, plan, min(jobs, len(todo)), work)


def _run_plan(plan: Plan, out: str, *, resume: bool, jobs: int | None, scheduler,
              progress: bool) -> str:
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
    source = executor(todo, plan, jobs=jobs, scheduler=scheduler)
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
    exception raised inside a cffi finalizer, such as pymunk freeing a space."""
    import signal

    noted: list[int] = []

    def handler(signum, frame):
        noted.append(signum)
        raise KeyboardInterrupt

    try:
        previous = signal.signal(signal.SIGINT, handler)
    except ValueError:  # not the main thread: signals are not ours to handle
        yield noted
        return
    try:
        yield noted
    finally:
        signal.signal(signal.SIGINT, previous)


def _check_out(out: str) -> None:
    output.check(out, "--out")


class Progress:
    """Runs done, rate and ETA: a tqdm bar on a terminal, a plain line every
    ``every`` seconds (and at the end) otherwise."""

    def __init__(self, total: int, initial: int = 0, *, enabled: bool = True,
                 stream=None, every: float = 10.0, retry: int = 0) -> None:
        self.total, self.done, self.initial = total, initial, initial
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.every = every
        self.start = self.last = time.monotonic()
        self.bar = None
        self._closed = False
        if enabled and getattr(self.stream, "isatty", lambda: False)():
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=initial, unit="run", desc="sweep",
                            file=self.stream, dynamic_ncols=True, smoothing=0.05)
        elif enabled and (initial or retry):
            again = f", {retry} failed runs to run again" if retry else ""
            self._print(f"sweep: resuming, {initial} of {total} runs already done{again}")

    def note(self, line: str) -> None:
        """A line of its own (above the bar on a terminal)."""
        if self.bar is not None:
            self.bar.write(line, file=self.stream)
        elif self.enabled:
            self._print(line)

    def update(self) -> None:
        self.done += 1
        if self.bar is not None:
            self.bar.update()
            return
        now = time.monotonic()
        if self.enabled and now - self.last >= self.every and self.done < self.total:
            self.last = now
            self._print(self._line(now))

    def _line(self, now: float) -> str:
        new = self.done - self.initial
        rate = new / (now - self.start) if now > self.start else 0.0
        left = self.total - self.done
        eta = f", ETA {_duration(left / rate)}" if rate > 0 and left else ""
        return (f"sweep: {self.done}/{self.total} runs ({100 * self.done / self.total:.0f}%), "
                f"{rate:.2f} runs/s{eta}")

    def _print(self, line: str) -> None:
        print(line, file=self.stream, flush=True)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if self.bar is not None:
            self.bar.close()
        elif self.enabled:
            now = time.monotonic()
            self._print(self._line(now) + f" in {_duration(now - self.start)}")


def _duration(seconds: float) -> str:
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}h{m:02d}m{s:02d}s" if h else f"{m}m{s:02d}s" if m else f"{s}s"
