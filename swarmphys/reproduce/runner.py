"""A minimal grid runner with the row format of :func:`swarmphys.sweep.run_sweep`.

Used by :mod:`.pipeline` only when :mod:`swarmphys.sweep` is not installed;
it is kept separate so that it can be dropped once ``sweep`` is always there.
One row per (grid point, seed): each parameter's dotted key, ``seed``, then the
:func:`swarmphys.report.flat_metrics` columns. Seeds are ``base + 0 … base + n − 1``
with ``base`` the scenario's seed. Runs are independent processes' work
(Mesa-style picklable task tuples handed to a module-level function).
"""

from __future__ import annotations

import csv
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from typing import Any

from ..loading import load_scenario
from ..report import atomic_write, build_report, flat_metrics
from ..simulation import Simulation

Task = tuple[str, tuple[str, ...], tuple[tuple[str, Any], ...], int]


def run_one(task: Task) -> dict[str, Any]:
    """One run: scenario path, base overrides, grid point, seed → one results row."""
    path, overrides, point, seed = task
    sets = list(overrides) + [f"{k}={v!r}" if isinstance(v, str) else f"{k}={v}"
                              for k, v in point]
    sc = load_scenario(path, sets, seed)
    sim = Simulation(sc).run()
    return {**dict(point), "seed": seed, **flat_metrics(build_report(sim))}


def run_grid(scenario_path: str, params: dict[str, list], *, seeds: int = 1,
             overrides=(), jobs: int | None = None, out: str = "results.csv",
             progress: bool = True) -> str:
    """Run every combination of ``params`` for ``seeds`` seeds; write the CSV ``out``."""
    from itertools import product

    base = load_scenario(scenario_path, list(overrides)).seed
    keys = list(params)
    tasks: list[Task] = [(scenario_path, tuple(overrides), tuple(zip(keys, combo)), base + s)
                         for combo in product(*(params[k] for k in keys))
                         for s in range(seeds)]
    rows: list[dict[str, Any]] = []
    jobs = jobs or os.cpu_count() or 1
    if jobs == 1:
        for t in tasks:
            rows.append(run_one(t))
            _progress(progress, len(rows), len(tasks))
    else:
        with ProcessPoolExecutor(jobs) as pool:
            for row in pool.map(run_one, tasks, chunksize=1):
                rows.append(row)
                _progress(progress, len(rows), len(tasks))

    def write(tmp: str) -> None:
        with open(tmp, "w", newline="", encoding="utf-8") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)

    atomic_write(out, write)
    return out


def _progress(on: bool, done: int, total: int) -> None:
    """``done/total`` on one rewritten line on a terminal; every 10 % into a file."""
    if not on:
        return
    if sys.stderr.isatty():
        print(f"\r  {done}/{total} runs", end="\n" if done == total else "",
              file=sys.stderr, flush=True)
    elif done == total or done % max(1, total // 10) == 0:
        print(f"  {done}/{total} runs", file=sys.stderr, flush=True)
