"""The machinery both environments share: a Simulation whose controller is the policy,
observed between the halves of each step (``Simulation.begin_step``)."""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping
from dataclasses import asdict
from typing import Any, Union

import numpy as np
from numba import njit

from swarmphys import Scenario, Simulation, Status, load_scenario, scenario_from_data
from swarmphys.core.controller import Controller, clip_speed
from swarmphys.output.report import build_report, deterministic_part

from .observations import DEFAULT_OBSERVATION, ObservationLayout
from .rewards import CATEGORIES, Reward, StepOutcome

_CATEGORY_INDEX = {c: k for k, c in enumerate(CATEGORIES)}

ScenarioLike = Union[Scenario, str, os.PathLike]
"""A Scenario, a scenario file's path, or a built-in scenario's name."""
RewardLike = Union[Mapping[str, Mapping[str, Any]], Callable[[StepOutcome], np.ndarray], None]
"""``{term: params}`` of registered reward terms, a function of the StepOutcome, or
None (the scenario's ``learning.reward``, else the default reward)."""


CLIP_TOLERANCE = 1e-12
"""Relative excess over ``max_speed`` a command may keep: the controller's own clip
leaves some speeds a rounding error above it, and clipping those again would change
their bits, so a policy that passes the controller's commands could not reproduce a run."""


class PolicyController:
    """The controller the environment gives the Simulation: the policy's target
    velocities (``action``, m/s, one row per active robot), clipped to ``max_speed``
    (within :data:`CLIP_TOLERANCE`); with ``residual`` added to the behaviors' sum
    (eq. 1/4) first."""

    def __init__(self, scenario: Scenario, residual: bool) -> None:
        self.base = Controller(scenario) if residual else None
        self.max_speed = scenario.robots.max_speed
        self.action: np.ndarray | None = None

    def command(self, obs) -> np.ndarray:
        v = self.action
        if self.base is not None:
            v = self.base.command(obs) + v
        speed = np.hypot(v[:, 0], v[:, 1])
        over = speed > self.max_speed * (1.0 + CLIP_TOLERANCE)
        if over.any():
            v = clip_speed(v, np.where(over, self.max_speed, np.inf))
        return v


def resolve_scenario(scenario, max_steps: int | None) -> Scenario:
    """A Scenario from a Scenario, a path or a built-in name; ``max_steps`` overrides."""
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    if max_steps is not None:
        if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) \
                or max_steps < 1:
            raise ValueError(f"max_steps: expected a whole number ≥ 1, found {max_steps!r}")
        sc = scenario_from_data(sc.to_data(), seed=sc.seed,
                                overrides=[f"max_steps={int(max_steps)}"])
    return sc


class SwarmCore:
    """One episode after another of a scenario, stepped with the policy's actions.

    ``alive`` (after :meth:`reset` and each :meth:`step`): robot indices that act in the
    coming step, ascending; ``obs``: their (M, width) float32 observations.
    """

    def __init__(self, scenario, *, max_steps: int | None = None,
                 observation=None, reward=None, residual: bool | None = None,
                 keep_finished: bool | None = None) -> None:
        sc = resolve_scenario(scenario, max_steps)
        learning = sc.learning
        self.scenario = sc
        self.layout = ObservationLayout(
            observation if observation is not None
            else (learning.observation if learning else DEFAULT_OBSERVATION), sc)
        if callable(reward) and not isinstance(reward, Mapping):
            self.reward: Callable[[StepOutcome], np.ndarray] = reward
        else:
            key = "reward" if reward is not None else "learning.reward"
            self.reward = Reward(reward if reward is not None
                                 else (learning.reward if learning else None), key)
        self.residual = bool(residual if residual is not None
                             else (learning.residual if learning else False))
        self.keep_finished = bool(keep_finished if keep_finished is not None
                                  else (learning.keep_finished if learning else False))
        self.n = sc.robots.count
        self.max_speed = sc.robots.max_speed
        self._target = np.asarray(sc.target.center, dtype=float)
        self._radius = sc.target.radius
        self.policy = PolicyController(sc, self.residual)
        self.sim = Simulation(sc, controller=lambda s: self._bind(s))
        self._seed: int | None = None
        self.alive = np.arange(0)
        self.obs = np.zeros((0, self.layout.width), np.float32)

    def _bind(self, scenario: Scenario) -> PolicyController:
        self.policy = PolicyController(scenario, self.residual)
        return self.policy

    # --- episodes -----------------------------------------------------------------

    def reset(self, seed: int | None = None) -> None:
        """Step 0 of an episode. ``seed``: that seed's streams; None: the scenario's own
        seed the first time, then the last seed + 1 (a new episode each reset)."""
        if seed is None:
            seed = self.scenario.seed if self._seed is None else self._seed + 1
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed: expected a whole number ≥ 0, found {seed!r}")
        self._seed = int(seed)
        self.sim.reset(seed=self._seed)
        self._observe()

    def _observe(self) -> None:
        sim = self.sim
        if sim.begin_step():
            self.alive = np.flatnonzero(sim.active)
            self.obs = self.layout.build(sim.sensed)
        else:
            self.alive = np.arange(0)
            self.obs = np.zeros((0, self.layout.width), np.float32)

    def final_observation(self, robots: np.ndarray) -> np.ndarray:
        """Observations of ``robots`` in the final state of an ended run (sensed once more:
        the run's streams are no longer used), zeros for robots out of the swarm."""
        sim = self.sim
        out = np.zeros((len(robots), self.layout.width), np.float32)
        active = sim.active
        rows = np.flatnonzero(active[robots])
        if len(rows):
            from swarmphys import Observations

            idx = robots[rows]
            pos = sim.world.positions()
            vel = sim.world.velocities()
            leader, has, _ = sim.leader.estimate_all(pos, active)
            headings = sim.lidar_headings(idx)
            obs = Observations(positions=pos[idx], velocities=vel[idx],
                               readings=sim.sense(idx, pos[idx], headings),
                               ray_angles=sim.lidar.angles, leader=leader[idx],
                               has_leader=has[idx], target=self._target,
                               ref_distance=sim.ref_distance[idx], headings=headings)
            out[rows] = self.layout.build(obs)
        return out

    # --- one step -----------------------------------------------------------------

    def check_actions(self, actions: np.ndarray) -> np.ndarray:
        """(M, 2) actions of the alive robots as float64 in [-1, 1] (clipped), or a
        ValueError naming the robot."""
        a = np.asarray(actions)
        m = len(self.alive)
        if a.dtype.kind not in "fiu" or a.shape != (m, 2):
            raise ValueError(f"actions: expected {m} × 2 real numbers (one (vx, vy) in "
                             f"[-1, 1] per alive robot), found an array of shape {a.shape} "
                             f"and dtype {a.dtype}")
        a = a.astype(float, copy=False)
        if not np.isfinite(a).all():
            bad = np.flatnonzero(~np.isfinite(a).all(axis=1))[0]
            raise ValueError(f"robot_{int(self.alive[bad])}: action "
                             f"{tuple(a[bad].tolist())} is not finite")
        return np.minimum(np.maximum(a, -1.0), 1.0)

    def step(self, actions: np.ndarray) -> tuple[StepOutcome, np.ndarray, list[list[dict]]]:
        """Advance one step with (M, 2) actions of ``alive`` in [-1, 1] (× ``max_speed``:
        target velocities). Returns the outcome, the rewards (M,) and each robot's
        collision events of the step."""
        sim = self.sim
        if len(self.alive) == 0:
            raise ValueError("step: the episode has ended; call reset()")
        robots = self.alive
        a = self.check_actions(actions)
        before = self._edge_distance(sim.sensed.positions)
        n_events = len(sim.collisions.events)
        n_episodes = sum(sim.collisions.episodes.values())
        self.policy.action = a * self.max_speed
        sim.step()
        steps = sim.steps
        self._observe()
        episodes = np.zeros((len(robots), 3))
        events = np.zeros((len(robots), 3))
        per_robot: list[list[dict]] = [[] for _ in robots]
        new = sim.collisions.events[n_events:]
        if new:
            row = {int(r): k for k, r in enumerate(robots)}
            for e in new:
                for who in (e.robot, _robot_of(e.other)):
                    k = row.get(who)
                    if k is not None:
                        c = _CATEGORY_INDEX[e.category]
                        events[k, c] += 1
                        episodes[k, c] += e.episode >= n_episodes
                        per_robot[k].append(asdict(e))
        status = sim.status[robots]
        arrived = sim.arrival_step[robots] == steps
        after = np.where(arrived | (status == Status.ARRIVED), 0.0,  # removed: NaN position
                         self._edge_distance(sim.positions[robots]))
        outcome = StepOutcome(
            robots=robots, before=before, after=after, episodes=episodes,
            events=events, arrived=arrived,
            crashed=status == Status.CRASHED, failed=status == Status.FAILED,
            dt=sim.scenario.dt)
        rewards = np.asarray(self.reward(outcome), dtype=float)
        if rewards.shape != (len(robots),) or not np.isfinite(rewards).all():
            raise ValueError(f"reward: expected {len(robots)} finite numbers, found "
                             f"{rewards!r}")
        return outcome, rewards, per_robot

    def _edge_distance(self, pos: np.ndarray) -> np.ndarray:
        return _edge_distance(pos, self._target[0], self._target[1], self._radius)

    def report(self, timing: bool = True) -> dict[str, Any]:
        """The run's report (``swarmphys run --report``); ``timing=False`` leaves out the
        wall-time fields, so that it repeats bit for bit (the infos' copy)."""
        report = build_report(self.sim)
        return report if timing else deterministic_part(report)


@njit(cache=True)
def _edge_distance(pos, tx, ty, radius):
    """(M,) ``max(0, |p − c| − r)``, m: distance from each centre to the target's edge."""
    out = np.empty(pos.shape[0])
    for i in range(pos.shape[0]):
        out[i] = max(math.hypot(pos[i, 0] - tx, pos[i, 1] - ty) - radius, 0.0)
    return out


def _robot_of(other: str) -> int | None:
    return int(other[6:]) if other.startswith("robot:") else None
