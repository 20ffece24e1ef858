"""Sweeps send chunks of runs inside the compiled run's model through compiled calls of
many runs (issue 22 item 3): the results file is the per-run path's, row for row and
bit for bit (but for the wall time), in any chunking, with any processes and threads;
runs outside the model, and runs that fail, keep their rows in their places."""

import csv
import importlib

import numba
import pytest

from swarmphys.core.paths import whole_run
from swarmphys.experiments.sweep import SweepFailed, executors, plan_sweep, run_sweep

KINEMATIC = """\
name: tiny-kinematic
seed: 5
dt: 0.1
max_steps: 150
physics: {contacts: kinematic}
arena: {size: [4.0, 3.0], walls: true}
robots:
  count: 6
  formation: {type: grid, center: [0.8, 1.5], spacing: 0.3, jitter: 0.04}
  radius: 0.1
  lidar: {rays: 12, range: 0.5}
obstacles:
  - {type: circle, center: [1.7, 1.5], radius: 0.25}
target: {center: [2.7, 1.5], radius: 0.4}
leader: {type: virtual}
behaviors:
  avoid_collision: {weight: 1.0, gain: 0.01}
  move_to_goal: {weight: 1.0, speed: 0.5}
collisions: {crash_speed: {robot_robot: 0.05, robot_obstacle: 0.05, robot_wall: 0.05}}
"""
W1 = "behaviors.avoid_collision.weight"
W2 = "behaviors.move_to_goal.weight"
GRID = {W1: [0.1, 1.0, 4.0], W2: [0.3, 1.0, 2.0]}


@pytest.fixture
def kinematic(tmp_path):
    path = tmp_path / "kinematic.yaml"
    path.write_text(KINEMATIC)
    return str(path)


def without_wall_time(path) -> list[list[str]]:
    """The file's rows as text, in order, the wall time's column left out."""
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    k = rows[0].index("wall_time_s")
    return [r[:k] + r[k + 1:] for r in rows]


@pytest.fixture
def per_run(kinematic, tmp_path):
    """The per-run path's file (one run a task, in this process)."""
    out = run_sweep(kinematic, GRID, seeds=3, jobs=1, out=tmp_path / "per-run.csv",
                    progress=False, chunk=1)
    return without_wall_time(out)


@pytest.fixture
def counted(monkeypatch):
    """How many runs went through compiled calls of many runs, and in how many calls."""
    seen = {"runs": 0, "calls": 0}
    real = whole_run._run_chunk

    def spy(part, reports, build_report):
        seen["runs"] += len(part)
        seen["calls"] += 1
        return real(part, reports, build_report)

    monkeypatch.setattr(whole_run, "_run_chunk", spy)
    return seen


@pytest.mark.parametrize(("chunk", "threads"), [(None, 2), (64, 1), (4, 2), (5, 1)])
def test_chunks_in_this_process_give_the_per_run_file(kinematic, tmp_path, per_run, counted,
                                                      chunk, threads):
    was = numba.get_num_threads()
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    try:
        out = run_sweep(kinematic, GRID, seeds=3, jobs=1, out=tmp_path / "chunked.csv",
                        progress=False, chunk=chunk)
    finally:
        numba.set_num_threads(was)
    rows = without_wall_time(out)
    assert rows == per_run
    assert len(rows) == 1 + 27
    assert counted["runs"] == 27   # every run in a compiled batch, none one by one
    size = 7 if chunk is None else chunk   # the default: ⌈27 runs / (4 × 1 process)⌉
    assert counted["calls"] == -(-27 // size)
    arrived = [int(r[per_run[0].index("arrived")]) for r in rows[1:]]
    crashed = [int(r[per_run[0].index("crashed")]) for r in rows[1:]]
    assert len(set(arrived)) > 1 and sum(crashed) > 0   # the grid is not one outcome


def test_the_default_chunk_follows_the_first_grid_point(kinematic, tmp_path):
    plan = plan_sweep(kinematic, GRID, seeds=3)
    assert executors.chunk_size(plan.runs, plan, 1) == 7     # about 4 chunks a process
    assert executors.chunk_size(plan.runs, plan, 2) == 4
    big = plan.runs * 100
    assert executors.chunk_size(big, plan, 2) == executors.CHUNK
    rigid = plan_sweep(kinematic, GRID, overrides=["physics.contacts=rigid"])
    assert executors.chunk_size(rigid.runs, rigid, 1) == 1
    noisy = plan_sweep(kinematic, GRID, overrides=["robots.lidar.noise=0.01"])
    assert executors.chunk_size(noisy.runs, noisy, 1) == 1   # outside the model


def test_runs_outside_the_model_keep_their_places_in_a_chunk(kinematic, tmp_path, counted):
    grid = {"robots.lidar.noise": [0.0, 0.01], W2: [0.3, 2.0]}
    per = run_sweep(kinematic, grid, seeds=2, jobs=1, out=tmp_path / "a.csv", progress=False,
                    chunk=1)
    calls = counted["runs"]
    chunked = run_sweep(kinematic, grid, seeds=2, jobs=1, out=tmp_path / "b.csv",
                        progress=False, chunk=3)
    assert without_wall_time(chunked) == without_wall_time(per)
    assert counted["runs"] - calls == 4   # noise 0: compiled; noise 0.01: one by one


@pytest.mark.slow
@pytest.mark.parametrize("chunk", [None, 5])
def test_chunks_in_worker_processes_give_the_per_run_file(kinematic, tmp_path, per_run, chunk):
    out = run_sweep(kinematic, GRID, seeds=3, jobs=2, out=tmp_path / "chunked.csv",
                    progress=False, chunk=chunk)
    assert without_wall_time(out) == per_run   # the same rows, in the same order


def worker_threads() -> int:
    return numba.get_num_threads()


@pytest.mark.slow
def test_processes_times_threads_stay_within_the_cores():
    cores = executors.default_jobs()
    for jobs in (1, 2, cores + 1):
        with executors.worker_pool(jobs) as pool:
            threads = {f.result() for f in [pool.submit(worker_threads)
                                            for _ in range(2 * jobs)]}
        assert threads == {max(1, min(numba.config.NUMBA_NUM_THREADS, cores // jobs))}
        assert jobs * max(threads) <= max(cores, jobs)


@pytest.mark.slow
def test_a_dask_cluster_gets_chunks(kinematic, tmp_path, per_run, dask_scheduler, monkeypatch):
    tasks = []
    real = executors._chunks_in_order

    def spy(futures):
        tasks.extend(futures.values())
        return real(futures)

    monkeypatch.setattr(executors, "_chunks_in_order", spy)
    out = run_sweep(kinematic, GRID, seeds=3, out=tmp_path / "dask.csv", progress=False,
                    scheduler=dask_scheduler)
    assert without_wall_time(out) == per_run
    assert [len(t) for t in tasks] == [7, 7, 7, 6]   # 27 runs in four tasks, not 27


TRIP = "behaviors.tripwire.x"
KIND = "behaviors.tripwire.kind"


@pytest.fixture
def tripwired(tmp_path):
    importlib.import_module("tripwire").register()
    path = tmp_path / "tripwired.yaml"
    path.write_text(KINEMATIC.replace("speed: 0.5}\n", "speed: 0.5}\n  tripwire: {x: 10.0}\n"))
    yield str(path)
    from swarmphys.spec.behaviors import unregister_behavior

    unregister_behavior("tripwire")


def test_failed_runs_in_a_chunk_are_the_per_run_error_rows(tripwired, tmp_path):
    grid = {TRIP: [10.0, 1.3], KIND: ["nonfinite", "raise"]}
    files = []
    for chunk in (1, 3):
        with pytest.raises(SweepFailed) as e:
            run_sweep(tripwired, grid, seeds=2, jobs=1, out=tmp_path / f"{chunk}.csv",
                      progress=False, chunk=chunk)
        assert (e.value.failed, e.value.total) == (4, 8)
        files.append(without_wall_time(tmp_path / f"{chunk}.csv"))
    assert files[0] == files[1]
    error = files[0][0].index("error")
    assert sum(1 for r in files[0][1:] if r[error].startswith("RuntimeError: tripwire")) == 2


def test_calibrates_cells_go_in_compiled_batches_with_the_per_run_numbers(kinematic, counted):
    from swarmphys.experiments.reproduce import fit
    from swarmphys.experiments.reproduce.paper import KnownCell
    from swarmphys.experiments.sweep import run_one
    from swarmphys.spec.loading import read_yaml_file

    _, data, _ = read_yaml_file(kinematic)
    cells = [KnownCell(w1, w2, 0, None, "test") for w1 in GRID[W1] for w2 in GRID[W2]]
    got = fit.run_cells(data, ["max_steps=120"], cells, seed=6)
    want = [run_one(0, data, ("max_steps=120", f"{W1}={c.w1}", f"{W2}={c.w2}"), 6)[1]
            for c in cells]

    def pinned(rows):
        return [{k: v for k, v in r.items() if k != "wall_time_s"} for r in rows]

    assert pinned(got) == pinned(want)
    assert counted["runs"] == len(cells)
    assert len({r["arrived"] for r in got}) > 1


def test_a_chunk_whose_compiled_call_fails_gives_each_of_its_runs_the_error(
        kinematic, tmp_path, monkeypatch):
    """A failure of the chunk's call itself (not of one run) becomes every one of its
    runs' error row, the other chunks' rows are as usual, and the sweep says how many
    failed: it is not a failure of the pool."""
    from swarmphys.core.simulation import Simulation
    from swarmphys.spec.loading import load_scenario

    def broken(*args):
        raise MemoryError("the chunk's arrays")

    sims = [Simulation(load_scenario(kinematic, [f"{W1}={w}"])) for w in (0.1, 1.0, 4.0)]
    monkeypatch.setattr(whole_run, "_run_many", broken)
    reports = whole_run.reports_of(sims, chunk=2, catch=True)
    assert [type(r) for r in reports] == [MemoryError] * 3
    with pytest.raises(MemoryError, match="the chunk's arrays"):
        whole_run.reports_of([Simulation(load_scenario(kinematic))], catch=False)
    with pytest.raises(SweepFailed) as e:
        run_sweep(kinematic, {W1: [0.1, 1.0]}, seeds=2, jobs=1, out=tmp_path / "b.csv",
                  progress=False, chunk=2)
    assert (e.value.failed, e.value.total) == (4, 4)
    rows = without_wall_time(tmp_path / "b.csv")
    error = rows[0].index("error")
    assert all(r[error].startswith("MemoryError: the chunk's arrays") for r in rows[1:])


@pytest.mark.slow
def test_calibrates_spawn_workers_import_the_scenarios_plugin_behaviors(tripwired):
    """``fit.run_cells`` with jobs > 1 starts ``spawn`` workers, which know only what
    they import: the module that registered the scenario's behavior goes with the
    chunks, so the runs equal the in-process ones (the tripwire never trips here)."""
    from swarmphys.experiments.reproduce import fit
    from swarmphys.experiments.reproduce.paper import KnownCell
    from swarmphys.spec.loading import read_yaml_file

    _, data, _ = read_yaml_file(tripwired)
    cells = [KnownCell(w1, 1.0, 0, None, "test") for w1 in GRID[W1]]
    here = fit.run_cells(data, ["max_steps=60"], cells, seed=3)
    there = fit.run_cells(data, ["max_steps=60"], cells, seed=3, jobs=2)

    def pinned(rows):
        return [{k: v for k, v in r.items() if k != "wall_time_s"} for r in rows]

    assert pinned(there) == pinned(here)


@pytest.mark.slow   # 1.5-6 s: the first compiled call of the process loads the kernels
def test_grid_cells_give_the_rows_they_gave_before_the_planning_was_sped_up(tmp_path):
    """Twelve cells of the calibrated kinematic grid at seed 1, swept now, against the rows
    the same cells had in a whole grid seed run before validation stopped deep-copying
    the data and finding the built-in's folder per cell (tests/data/grid_seed1_cells.csv,
    from ``reproduce --calibrated --model kinematic --seeds 1`` at 929bd41): the same
    rows, in the same order, bit for bit but for the wall time."""
    from pathlib import Path

    expected = Path(__file__).parents[1] / "data" / "grid_seed1_cells.csv"
    out = tmp_path / "cells.csv"
    run_sweep("paper/calibrated_kinematic", {W1: [0.1, 3.7, 10.0], W2: [0.1, 0.5, 2.0, 9.9]},
              seeds=1, jobs=1, out=out, progress=False)
    with open(out, newline="") as fh:
        got = [{k: v for k, v in r.items() if k != "wall_time_s"} for r in csv.DictReader(fh)]
    with open(expected, newline="") as fh:
        want = list(csv.DictReader(fh))
    assert got == want
