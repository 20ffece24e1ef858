"""Section 13 of ``swarmphys bench`` (extra ``rl``): ``SwarmVectorEnv.step``
agent-steps per second at B = 1, 16, 256 worlds."""

from __future__ import annotations

import time

import numpy as np

from ...spec.loading import load_scenario
from .common import CLOCK, _mark

VECTOR_SCENARIOS = ("paper/square9_kinematic", "paper/square9")
VECTOR_SIZES = (1, 16, 256)


def vector_envs(quick: bool = False) -> list[dict] | None:
    """Section 13: agent-steps per second of ``SwarmVectorEnv.step`` (None without
    ``rl``): robots × B × steps, zero actions (no policy time), at B = 1, 16, 256. The
    kinematic worlds take the compiled step (one thread, and at B = 256 two threads
    too); the rigid ones are stepped in turn in this process, and in 2 worker
    processes (over wall time: the workers' CPU is not this process's). The rest is
    over CPU time (of every thread). Episodes never end in the window (``max_steps``
    and ``stall.steps`` lifted just past it, so no autoreset is timed and the stall
    ring stays small), and the worlds are stepped a few times first (kernels loaded)."""
    try:
        from ...envs import SwarmVectorEnv
    except ImportError:
        return None
    rows = []
    budget = 2_000 if quick else 20_000  # world-steps per measurement
    runs = [(name, b, None, 1) for name in VECTOR_SCENARIOS for b in VECTOR_SIZES]
    runs.insert(len(VECTOR_SIZES), ("paper/square9_kinematic", VECTOR_SIZES[-1], None, 2))
    runs += [("paper/square9", b, 2, 1) for b in VECTOR_SIZES[1:]]
    for name, b, workers, threads in runs:
        steps = max(3, budget // b)
        sc = load_scenario(name, [f"max_steps={steps + 10}", f"stall.steps={steps + 10}"])
        venv = SwarmVectorEnv(sc, num_envs=b, workers=workers, threads=threads)
        try:
            venv.reset(seed=sc.seed)
            zero = np.zeros(venv.action_space.shape)
            for _ in range(2):
                venv.step(zero)
            c, w = CLOCK(), time.perf_counter()
            for _ in range(steps):
                venv.step(zero)
            cpu, wall = CLOCK() - c, time.perf_counter() - w
            path = "compiled" if venv._compiled is not None else \
                "in turn" if workers is None else "workers"
        finally:
            venv.close()
        agent_steps = sc.robot_count * b * steps
        rows.append({"scenario": name, "contacts": sc.physics.contacts, "num_envs": b,
                     "workers": workers or 1, "threads": threads, "path": path,
                     "robots": sc.robot_count, "steps": steps,
                     "cpu_s": cpu, "wall_s": wall,
                     "agent_steps_per_second": agent_steps / (cpu if workers is None
                                                              else wall),
                     "wall_agent_steps_per_second": agent_steps / wall,
                     "clock": "cpu" if workers is None else "wall"})
    return rows


def format_vector(rows: list[dict] | None, t: dict) -> list[str]:
    """Section 13 of the table: the vector environment's agent-steps per second."""
    if rows is None:
        return ["", "13. vector environments: not measured (pip install 'swarmphys[rl]')"]
    goal = t.get("vector_agent_steps_256", 1_000_000.0)
    out = ["", f"13. vector environments: SwarmVectorEnv agent-steps/s, zero actions (target ≥ "
           f"{goal:,.0f} for the kinematic square9 at B = 256); kinematic worlds on the "
           "compiled step (numba threads), rigid ones in turn in this process (CPU time of "
           "every thread) or in 2 worker processes (wall time); last column: all over wall "
           "time, which other load on the machine slows",
           f"   {'scenario':<26}{'contacts':<11}{'B':>5}{'path':>10}{'workers':>8}"
           f"{'threads':>8}{'steps':>7}{'agent-steps/s':>15}  clock{'wall time':>11}"]
    for r in rows:
        mark = ""
        if r["contacts"] == "kinematic" and r["num_envs"] == 256:
            mark = f"  {_mark(r['agent_steps_per_second'] >= goal)}"
        out.append(f"   {r['scenario']:<26}{r['contacts']:<11}{r['num_envs']:>5}"
                   f"{r.get('path', ''):>10}{r['workers']:>8}{r.get('threads', 1):>8}"
                   f"{r['steps']:>7}{r['agent_steps_per_second']:>15,.0f}"
                   f"  {r['clock']:<5}{r['wall_agent_steps_per_second']:>11,.0f}{mark}")
    return out
