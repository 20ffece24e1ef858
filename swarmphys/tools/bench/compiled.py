"""Section 12 of ``swarmphys bench``: the compiled path (:mod:`swarmphys.core.paths.whole_run`)
against the general kinematic step, and a seed of the calibrated kinematic grid through
``run_batch``."""

from __future__ import annotations

import time

import numpy as np

from ...core.simulation import Simulation
from ...spec.loading import load_scenario
from .common import CLOCK, SWEEP_VALUES, _mark


def compiled_run(quick: bool = False, name: str = "paper/square9_kinematic",
                 sample: int | None = None) -> dict:
    """Section 12: CPU µs per step of whole runs of ``name``, compiled (``step="auto"``)
    and general (``step="general"``) alternately, medians; and a calibrated kinematic
    grid seed estimated from ``sample`` random cells run by ``run_batch``."""
    from ...core.paths import whole_run

    sc = load_scenario(name)
    Simulation(sc).run()
    Simulation(sc, step="general").run()
    runs: dict[str, list[float]] = {"compiled": [], "general": [], "kernel": [], "replay": []}
    steps = 0
    for _ in range(3 if quick else 15):
        for way in ("compiled", "general"):
            sim = Simulation(sc, step="auto" if way == "compiled" else way)
            c = CLOCK()
            sim.run()
            runs[way].append((CLOCK() - c) / sim.steps * 1e6)
            steps = sim.steps
        sim = Simulation(sc)
        inputs = whole_run.Inputs(sim)
        c = CLOCK()
        res = whole_run._Result(whole_run._run(*inputs.args, False), inputs)
        runs["kernel"].append((CLOCK() - c) / res.steps * 1e6)
        c = CLOCK()
        whole_run._replay(sim, inputs, res)
        runs["replay"].append((CLOCK() - c) / max(1, res.flagged_last) * 1e6)
        replayed = int(res.flagged_last)
    out = {"scenario": name, "steps": steps, "replayed_steps": replayed,
           **{f"{k}_us_per_step": float(np.median(v)) for k, v in runs.items()}}
    out["speedup"] = out["general_us_per_step"] / out["compiled_us_per_step"]
    out["grid"] = grid_seed(sample or (40 if quick else 400))
    out["trial"] = calibration_trial(100 if quick else 1000)
    return out


def grid_seed(sample: int, seed: int = 0) -> dict:
    """A seed of the calibrated kinematic paper grid (``paper/calibrated_kinematic``
    over w1, w2 ∈ 0.1..10): ``sample`` random cells at seed 1 through ``run_batch``
    (chunks of 64 over numba's threads), CPU and wall time per run, × 10,000."""
    import numba

    from ...core.paths.whole_run import run_batch

    rng = np.random.default_rng(seed)
    cells = rng.choice(len(SWEEP_VALUES) ** 2, size=sample, replace=False)
    overrides = [[f"behaviors.avoid_collision.weight={SWEEP_VALUES[k // 100]}",
                  f"behaviors.move_to_goal.weight={SWEEP_VALUES[k % 100]}"] for k in cells]
    run_batch("paper/calibrated_kinematic", overrides[:2])   # compiled and warm
    cpu, wall = time.process_time(), time.perf_counter()
    reports = run_batch("paper/calibrated_kinematic", overrides)
    cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    n = len(SWEEP_VALUES) ** 2
    return {"sample": sample, "threads": numba.get_num_threads(),
            "mean_steps": float(np.mean([r["steps"] for r in reports])),
            "compiled": sum(r["step_path"] == "compiled" for r in reports),
            "cpu_ms_per_run": 1000 * cpu / sample, "wall_ms_per_run": 1000 * wall / sample,
            "estimated_seconds_cpu": cpu / sample * n,
            "estimated_seconds_wall": wall / sample * n,
            "parts_ms_per_run": _run_parts(overrides)}


def _run_parts(overrides: list[list[str]]) -> dict[str, float]:
    """Where a batched run's CPU goes, one run after another on one thread, as
    ``run_batch`` makes it: the scenario (validation with the run's ``--set``s), the
    kernel's inputs from the scenario alone (``whole_run.inputs_of``: no Simulation, no
    pymunk world), the kernel, and the report of its outcome; and, for comparison, the
    Simulation (its pymunk world, lidar, controller, recorders and refusal checks) that
    ``Inputs(sim)`` would read them from."""
    import numba

    from ...spec.catalog import resolve
    from ...spec.loading import read_yaml_file

    _, data, _ = read_yaml_file(resolve("paper/calibrated_kinematic"))
    parts = dict.fromkeys(("scenario", "inputs", "kernel", "report", "simulation"), 0.0)
    threads = numba.get_num_threads()
    numba.set_num_threads(1)   # a batch of one: no thread waits for a core
    try:
        _parts_of(overrides, data, parts)
    finally:
        numba.set_num_threads(threads)
    return {k: 1000 * v / len(overrides) for k, v in parts.items()}


def _parts_of(overrides: list[list[str]], data: dict, parts: dict[str, float]) -> None:
    from ...core.paths import whole_run
    from ...core.paths.run_inputs import Ended
    from ...output.report import build_report, flat_metrics
    from ...spec.loading import scenario_from_data

    for ov in overrides:
        marks = [time.process_time()]
        sc = scenario_from_data(data, overrides=ov, seed=1)
        marks.append(time.process_time())
        inputs = whole_run.inputs_of(sc)
        marks.append(time.process_time())
        whole_run._run(*inputs.args, False)
        marks.append(time.process_time())
        c = time.process_time()   # the batch's call of one run, untimed: its own cost
        whole_run._run_many(*[np.stack([np.asarray(a)]) for a in inputs.args])
        many = time.process_time() - c
        reports = [None]   # that call again, then the outcome and the report
        c = time.process_time()
        whole_run._run_chunk([(0, Ended(sc, inputs), inputs)], reports, build_report)
        flat_metrics(reports[0])
        marks.append(marks[-1] + time.process_time() - c - many)
        c = time.process_time()
        Simulation(sc)
        marks.append(marks[-1] + time.process_time() - c)
        for key, a, b in zip(parts, marks, marks[1:]):
            parts[key] += b - a


def calibration_trial(cells: int = 1000, seeds: tuple[int, ...] = (1, 2, 3)) -> dict:
    """One ``calibrate`` trial's runs as the objective makes them
    (:func:`~swarmphys.experiments.reproduce.fit.evaluate`: ``cells`` cells of the band
    sample, ``--cells sample``, × ``seeds``) on ``paper/calibrated_kinematic``, in this
    process on numba's threads: wall and CPU s."""
    import numba

    from ...experiments.reproduce import fit
    from ...spec.catalog import resolve
    from ...spec.loading import read_yaml_file

    _, data, _ = read_yaml_file(resolve("paper/calibrated_kinematic"))
    sample = fit.band_sample(cells, min(300, cells // 3))
    fit.evaluate(data, [], sample[:2], seeds[:1])   # compiled and warm
    cpu, wall = time.process_time(), time.perf_counter()
    m = fit.evaluate(data, [], sample, seeds)
    return {"cells": len(sample), "seeds": len(seeds), "threads": numba.get_num_threads(),
            "seconds_wall": time.perf_counter() - wall, "seconds_cpu": time.process_time() - cpu,
            "mae": float(m["mae"])}


def format_compiled(res: dict | None, t: dict) -> list[str]:
    """Section 12 of the table: the compiled path."""
    if res is None:
        return []
    g = res["grid"]
    return ["", f"12. compiled path: {res['scenario']} ({res['steps']} steps), CPU µs per step, "
            "medians of fresh whole runs alternating",
            f"   general {res['general_us_per_step']:.1f}   compiled "
            f"{res['compiled_us_per_step']:.1f} (kernel {res['kernel_us_per_step']:.1f} a step, "
            f"pymunk replay {res['replay_us_per_step']:.1f} a step over "
            f"{res['replayed_steps']} steps)",
            f"   {res['speedup']:.1f}× faster (target ≥ {t['compiled_speedup']:.0f}×)  "
            f"{_mark(res['speedup'] >= t['compiled_speedup'])}",
            f"   calibrated kinematic grid seed, {g['sample']} cells through run_batch on "
            f"{g['threads']} threads ({g['compiled']} compiled, {g['mean_steps']:.0f} steps "
            f"a run): {g['cpu_ms_per_run']:.2f} ms CPU, {g['wall_ms_per_run']:.2f} ms wall a run",
            f"   estimate {g['estimated_seconds_wall']:.0f} s wall, "
            f"{g['estimated_seconds_cpu']:.0f} s CPU for 10,000 runs "
            f"(target ≤ {t['grid_seed_seconds']:.0f} s wall)  "
            f"{_mark(g['estimated_seconds_wall'] <= t['grid_seed_seconds'])}",
            "   a run's CPU, ms: " + ", ".join(f"{k} {v:.2f}"
                                              for k, v in g["parts_ms_per_run"].items()),
            *_format_trial(res.get("trial"), t)]


def _format_trial(tr: dict | None, t: dict) -> list[str]:
    if tr is None:
        return []
    return [f"   a calibration trial, {tr['cells']} cells × {tr['seeds']} seeds on "
            f"{tr['threads']} threads: {tr['seconds_wall']:.1f} s wall, "
            f"{tr['seconds_cpu']:.1f} s CPU (target ≤ {t['trial_seconds']:.0f} s wall)  "
            f"{_mark(tr['seconds_wall'] <= t['trial_seconds'])}"]
