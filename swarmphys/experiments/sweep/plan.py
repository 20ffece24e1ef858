"""Planning a sweep: everything is checked before the first run (every grid point's
scenario, the start of each distinct world with every seed), and the runs, their
results rows and the checks of a resumed file follow from the :class:`Plan`."""

from __future__ import annotations

import itertools
import os
from dataclasses import dataclass, field

import pymunk

from ... import __version__
from ...errors import ScenarioError, UsageError, key_path, override_of
from ...output.report import METRIC_COLUMNS
from ...spec.loading import (
    OVERRIDE,
    folder_of,
    parse_override,
    portable,
    read_yaml_file,
    scenario_from_data,
)
from ...spec.scenario import Scenario
from ...spec.seeding import generator
from .. import results as _results
from .grid import expand_grid, seed_list, value_text
from .sweep_file import read_sweep_file
from .worker import versions

WORLD_SECTIONS = ("robots", "arena", "obstacles", "target")
"""Parameters under these keys change the starting world: the start of each distinct
world is checked with every seed up front (a formation that does not fit fails before
the sweep starts); otherwise only the base scenario's, with every seed."""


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
    folder = folder_of(path)   # once: finding a built-in's file takes 0.5 ms
    base = scenario_from_data(data, file=path, lines=lines, overrides=overrides, seed=seed,
                              base=folder)
    seed_values = seed_list(base.seed, seeds)
    world = any(k.split(".")[0] in WORLD_SECTIONS for k in params)
    _check_starts(base, [base.seed] if world else seed_values, path, lines,
                  overrides=overrides)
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
            sc = scenario_from_data(pre, file=path, lines=lines, overrides=texts, seed=base.seed,
                                    base=folder)
        except ScenarioError as e:
            raise _as_param_error(e, point) from None
        if world:
            start = sc.model_dump_json(include={"arena", "obstacles", "robots"})
            if start not in starts_checked:
                _check_starts(sc, seed_values, path, lines, point, overrides)
                starts_checked.add(start)
        scenarios.append(sc)
    runs = []
    worker_data, worker_sets = portable(data, overrides, folder)   # once, not per point
    for i, cells in enumerate(point_texts):
        _, texts = portable(None, [f"{k}={t}" for k, t in cells.items()], folder)
        runs.extend(Run(len(runs), i, s, worker_sets + texts) for s in seed_values)
    return Plan(scenario=path, data=worker_data, params=params,
                seeds=seed_values, points=points,
                scenarios=scenarios, runs=runs,
                columns=[*params, "seed", *METRIC_COLUMNS, *_results.STATUS_COLUMNS],
                point_texts=point_texts)


def _apply(data: dict, text: str) -> dict:
    from ...spec.loading import apply_override

    return apply_override(data, *parse_override(text))


def _check_starts(sc: Scenario, seeds: list[int], path: str, lines: dict,
                  point: dict | None = None, overrides: list[str] = ()) -> None:
    """Check the start of the world of ``sc`` with every seed, as building the world in
    the run would: a formation with ``jitter`` or ``type: random``, or random obstacles,
    may fit with one seed and not with another. Raises a :class:`ScenarioError` naming
    the seeds that fail, the grid point, and the ``--param`` or ``--set`` that set the
    failing key (:func:`~swarmphys.errors.override_of`), else the file and line."""
    from ...core.physics.world import check_start, static_space

    space = static_space(sc)
    failed: list[tuple[int, ScenarioError]] = []
    for s in seeds:
        try:
            check_start(sc, generator(s, "formation"), space, generator(s, "obstacles"))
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
    message = f"{e.message} (with {'; '.join(where)})"
    params = [f"{k}={value_text(v)}" for k, v in (point or {}).items()]
    param = override_of(key, params)
    if param is not None:
        k, _, v = param.partition("=")
        raise ScenarioError(message, file=f"--param {k} (value {v})", key=key)
    over = override_of(key, overrides)
    if over is not None:
        raise ScenarioError(message, file=f"{OVERRIDE} {over}", key=key)
    raise ScenarioError(message, file=e.file or path, line=lines.get(key_path(key)), key=key)


def _as_param_error(e: ScenarioError, point: dict) -> ScenarioError:
    """Point an error at the ``--param`` that caused it rather than at ``--set``."""
    for key, value in point.items():
        if e.file == f"--set {key}={value_text(value)}":
            return ScenarioError(e.message, file=f"--param {key} (value {value_text(value)})",
                                 key=e.key)
    where = ", ".join(f"{k}={value_text(v)}" for k, v in point.items())
    return ScenarioError(f"{e.message} (grid point {where})", file=e.file, line=e.line,
                         key=e.key)
