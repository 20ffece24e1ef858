"""Section 7 of ``swarmphys bench`` (extra ``rl``): the learning environments' step
against ``Simulation.step`` with the same commands."""

from __future__ import annotations

import numpy as np

from ...core.simulation import Simulation
from ...spec.loading import load_scenario
from .common import CLOCK, WHOLE_SWARM_STEPS, _endless, _mark

EXACT_ACTIONS = {"square9": ["robots.max_speed=0.5"]}
"""Overrides for the env section's follow check: an env action is a command / top
speed, and × top speed gives the command back bit for bit only for a power of two
(square9's fitted 0.445 m/s differs in the last bit, and the runs part)."""


def _env_pair(name: str, kind: str, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """CPU s of each ``Simulation.step`` and of each env step, over one fresh run each,
    stepped in turn (which goes first alternates) so that both meet the same load on a
    shared machine: entry k of both is the same step of the same state. The env is fed
    the commands the built-in controller gives, computed outside the timer: a policy's
    time is not the environment's."""
    from ...core.swarm.controller import Controller
    from ...envs import SwarmEnv, parallel_env

    sc = _endless(name, EXACT_ACTIONS.get(name, []))
    sim = Simulation(sc)
    env = parallel_env(sc) if kind == "parallel" else SwarmEnv(sc)
    env.reset(seed=sc.seed)
    ctl, speed = Controller(sc), sc.robots.max_speed
    names = [f"robot_{i}" for i in range(sc.robots.count)]
    t_sim, t_env = [], []
    n = 0
    while n < steps:
        act = ctl.command(env.sim.sensed) / speed
        alive = np.flatnonzero(env.sim.active)
        if kind == "parallel":
            act = {names[i]: act[k] for k, i in enumerate(alive)}
        else:
            full = np.zeros((len(names), 2))
            full[alive] = act
            act = full
        if n % 2:
            c = CLOCK()
            env.step(act)
            t_env.append(CLOCK() - c)
        c = CLOCK()
        going = sim.step()
        t_sim.append(CLOCK() - c)
        if not n % 2:
            c = CLOCK()
            env.step(act)
            t_env.append(CLOCK() - c)
        n += 1
        if not going:
            break
    if not np.array_equal(env.sim.positions, sim.positions, equal_nan=True):
        raise RuntimeError(f"the {kind} env did not follow the simulation on {name}")
    return np.array(t_sim), np.array(t_env)


def env_overhead(quick: bool = False) -> list[dict] | None:
    """Section 7: the environments' step against the Simulation's (None without ``rl``).

    ``ratio``, checked against the target, is the median over steps of env / sim for
    the same step: a burst of load on a shared machine slows one step of one side
    threefold, which moves a ratio of totals but not the median of the pairs.
    ``ratio_of_totals`` is beside it."""
    try:
        import gymnasium  # noqa: F401
        import pettingzoo  # noqa: F401
    except ImportError:
        return None
    rows = []
    for name, kind, steps, reps in (("square9", "parallel", WHOLE_SWARM_STEPS["square9"],
                                     1 if quick else 7),
                                    ("crowd1000", "gym", 5 if quick else 30,
                                     1 if quick else 3)):
        _env_pair(name, kind, 3)  # warm-up: kernels loaded, caches filled
        pairs = [_env_pair(name, kind, steps) for _ in range(reps)]
        t_sim = np.concatenate([p[0] for p in pairs])
        t_env = np.concatenate([p[1] for p in pairs])
        n = len(t_sim)
        robots = load_scenario(name).robots.count
        rows.append({"scenario": name, "env": kind, "robots": robots, "steps": n,
                     "sim_ms_per_step": 1000 * t_sim.sum() / n,
                     "env_ms_per_step": 1000 * t_env.sum() / n,
                     "ratio": float(np.median(t_env / t_sim)),
                     "ratio_of_totals": float(t_env.sum() / t_sim.sum()),
                     "agent_steps_per_second": robots * n / t_env.sum()})
    return rows


def format_envs(rows: list[dict] | None, t: dict) -> list[str]:
    """Section 7 of the table: the learning environments against Simulation.step."""
    if rows is None:
        return ["", "7. learning environments: not measured (pip install 'swarmphys[rl]')"]
    out = ["", f"7. learning environments: env step / Simulation.step, same commands (targets: "
           f"ParallelEnv ≤ {t['env_parallel']:.1f}×, SwarmEnv with 1,000 robots ≤ "
           f"{t['env_gym_1000']:.1f}×)",
           "   ratio: the median over steps of env / sim for the same step; totals: the ratio "
           "of the summed times",
           f"   {'scenario':<11}{'env':<10}{'robots':>7}{'steps':>6}{'sim ms':>9}{'env ms':>9}"
           f"{'ratio':>7}{'totals':>8}{'agent-steps/s':>15}"]
    for r in rows:
        goal = t["env_parallel"] if r["env"] == "parallel" else t["env_gym_1000"]
        out.append(f"   {r['scenario']:<11}{r['env']:<10}{r['robots']:>7}{r['steps']:>6}"
                   f"{r['sim_ms_per_step']:>9.3f}{r['env_ms_per_step']:>9.3f}{r['ratio']:>7.2f}"
                   f"{r['ratio_of_totals']:>8.2f}{r['agent_steps_per_second']:>15,.0f}  "
                   f"{_mark(r['ratio'] <= goal)}")
    return out
