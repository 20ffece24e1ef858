"""The machinery both environments share: a Simulation whose controller is the policy,
observed between the halves of each step (``Simulation.begin_step``)."""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable, Mapping
from dataclasses import replace
from typing import Any, Union

import numpy as np
from gymnasium.utils import seeding

from swarmphys import (
    Scenario,
    Simulation,
    SimulationError,
    Status,
    load_scenario,
    scenario_from_data,
)
from swarmphys.core.physics.drive import DriveParams, direct_commands
from swarmphys.core.records.events import CATEGORIES
from swarmphys.core.swarm.controller import Controller
from swarmphys.output.report import build_report, deterministic_part

from ._kernels import after_step, clip_over, settle, settle_constants, take_actions
from .observations import DEFAULT_OBSERVATION, ObservationLayout
from .rewards import Reward, StepOutcome

_CATEGORY_INDEX = {c: k for k, c in enumerate(CATEGORIES)}
CRASHED, FAILED, ARRIVED = int(Status.CRASHED), int(Status.FAILED), int(Status.ARRIVED)

ScenarioLike = Union[Scenario, str, os.PathLike]
"""A Scenario, a scenario file's path, or a built-in scenario's name."""
RewardLike = Union[Mapping[str, Mapping[str, Any]], Callable[[StepOutcome], np.ndarray], None]
"""``{term: params}`` of registered reward terms, a function of the StepOutcome, or
None (the scenario's ``learning.reward``, else the default reward)."""


CLIP_TOLERANCE = 1e-12
"""Relative excess over ``max_speed`` a command may keep: the controller's own clip
leaves some speeds a rounding error above it, and clipping those again would change
their bits, so a policy that passes the controller's commands could not reproduce a run."""


HISTORY_LIMIT = 64 * 2**20
"""Bytes of an episode's actions an environment keeps for copies (16 B per robot and
step: 466,000 steps of square9's nine robots, 419 of 10,000 robots); beyond, the
episode can no longer be copied (a clear TypeError), and memory stays bounded."""


class PolicyController:
    """The controller the environment gives the Simulation for one group: the policy's
    target velocities (``action``, m/s, one row per active robot of the group), clipped
    to ``max_speed`` (within :data:`CLIP_TOLERANCE`); with ``residual`` added to the
    behaviors' sum (eq. 1/4) first."""

    def __init__(self, scenario: Scenario, residual: bool) -> None:
        self.base = Controller(scenario) if residual else None
        self.max_speed = scenario.robots.max_speed
        self.action: np.ndarray | None = None
        self.slow = True
        """False when no row of ``action`` is over the limit (the env checked it)."""
        self.finite_command: np.ndarray | None = None
        """``action`` when :meth:`command` returns it as it is (the env checked it finite,
        clipped and scaled it; no residual, no row over the limit): the Simulation does
        not check it again (the controller protocol, :mod:`swarmphys.core.swarm.controller`)."""

    def act(self, action: np.ndarray, slow: bool) -> None:
        """The next step's ``action``, already checked finite by the env; ``slow``: some
        row may be over the limit."""
        self.action, self.slow = action, slow
        self.finite_command = action if self.base is None and not slow else None

    def command(self, obs) -> np.ndarray:
        v = self.action
        if self.base is not None:
            v = self.base.command(obs) + v
        elif not self.slow:
            return v
        return clip_over(np.ascontiguousarray(v, dtype=float), self.max_speed,
                         self.max_speed * (1.0 + CLIP_TOLERANCE))


class DirectDrive:
    """The world's drive (:class:`~swarmphys.core.physics.drive.DriveParams`) for an env whose
    steered robots take (v, ω) actions (``action="drive"``): their (v, ω) are the
    policy's, as the drive can follow them (``drive.direct_commands``); holonomic robots
    keep the drive's rule. Everything else is the drive's own."""

    def __init__(self, base) -> None:
        self.base = base
        n = len(base.kind)
        self.v, self.w = np.zeros(n), np.zeros(n)
        """(N,) each robot's commanded forward speed (m/s) and turning rate (rad/s)."""

    def __getattr__(self, name: str):
        return getattr(self.base, name)

    def commands(self, idx, velocity, heading):
        v, w = self.base.commands(idx, velocity, heading)
        b = self.base
        dv, dw = direct_commands(self.v[idx], self.w[idx], b.kind[idx], b.max_speed[idx],
                                 b.max_omega[idx], b.half_base[idx])
        steered = b.kind[idx] != 0
        return np.where(steered, dv, v), np.where(steered, dw, w)


REAL_KINDS = "fiu"
"""NumPy dtype kinds an action may have: floats and integers (not bool, complex, text
or objects, which ``float()`` would silently turn into numbers or drop a part of)."""


def real_actions(action, shape: tuple[int, ...], what: str) -> np.ndarray:
    """``action`` as a float64 array of ``shape``, or ValueError naming ``what``: the one
    check of an action's type and shape, for every environment (a ParallelEnv agent's
    (2,), a SwarmEnv's (N, 2), a vector env's (B, N, 2))."""
    try:
        a = np.asarray(action)
    except (ValueError, TypeError):  # ragged nested lists
        raise ValueError(f"{what}: expected an array of shape {shape} of real numbers "
                         f"(floats or integers), found ragged nested lists") from None
    if a.dtype.kind not in REAL_KINDS or a.shape != shape:
        kind = {"b": "bool", "c": "complex", "U": "text", "S": "bytes", "O": "objects"
                }.get(a.dtype.kind, str(a.dtype))
        raise ValueError(f"{what}: expected an array of shape {shape} of real numbers "
                         f"(floats or integers), found "
                         + (f"shape {a.shape}" if a.shape != shape else f"{kind} values"))
    return a if a.dtype == np.float64 else a.astype(np.float64)


def episode_seed(seed, rng: np.random.Generator | None, scenario: Scenario
                 ) -> tuple[int, np.random.Generator]:
    """The seed of the episode a ``reset(seed)`` starts, and the environment's
    ``np_random`` after it (Gymnasium's convention): a given seed seeds both; without
    one the episode's seed is drawn from ``rng``, the stream continuing, and the very
    first unseeded reset takes the scenario's own ``seed`` (so ``reset()`` of a fresh
    environment is the scenario's run)."""
    if seed is None:
        if rng is not None:
            return int(rng.integers(0, 2**31 - 1)), rng
        seed = scenario.seed
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"{scenario.name}: seed: expected a whole number ≥ 0, found {seed!r}")
    return int(seed), seeding.np_random(int(seed))[0]


class UnusedOptionsWarning(UserWarning):
    """``reset(options=...)`` was given options, and the environments take none."""


def refuse_options(options, scenario: Scenario) -> None:
    """``reset(options=...)``: the environments take no options (a run's settings are
    the scenario's), so non-empty ``options`` are refused loudly, never dropped
    silently: an :class:`UnusedOptionsWarning` names them (not an error, because
    PettingZoo's own ``parallel_api_test`` passes a dummy ``{"options": 1}``, and
    wrappers forward theirs), and anything that is not a mapping is a ValueError."""
    if options is None:
        return
    if not isinstance(options, Mapping):
        raise ValueError(f"{scenario.name}: reset: options: expected None or a dict, found "
                         f"{type(options).__name__} {options!r}")
    if options:
        warnings.warn(f"{scenario.name}: reset: options {dict(options)!r} are not used: the "
                      "environment takes no options (set the run through the scenario, "
                      "e.g. load_scenario(name, overrides))", UnusedOptionsWarning,
                      stacklevel=3)


def resolve_scenario(scenario, max_steps: int | None) -> Scenario:
    """A Scenario from a Scenario, a path or a built-in name; ``max_steps`` overrides."""
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    if max_steps is not None:
        if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) \
                or max_steps < 1:
            raise ValueError(f"{sc.name}: max_steps: expected a whole number ≥ 1, found "
                             f"{max_steps!r}")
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
                 keep_finished: bool | None = None, action: str = "velocity") -> None:
        sc = resolve_scenario(scenario, max_steps)
        learning = sc.learning
        self.scenario = sc
        try:
            self.layout = ObservationLayout(
                observation if observation is not None
                else (learning.observation if learning else DEFAULT_OBSERVATION), sc)
            if callable(reward) and not isinstance(reward, Mapping):
                self.reward: Callable[[StepOutcome], np.ndarray] = reward
            else:
                key = "reward" if reward is not None else "learning.reward"
                self.reward = Reward(reward if reward is not None
                                     else (learning.reward if learning else None), key)
        except ValueError as e:  # name the scenario, as every env error does
            raise ValueError(f"{sc.name}: {e}") from None
        self.fast_reward: Reward | None = self.reward if isinstance(self.reward, Reward) \
            and self.reward.compiled else None
        """The reward when its terms are all built-in (summed in one compiled pass on a
        step without collisions), else None (a callable reward gets its StepOutcome)."""
        self.residual = bool(residual if residual is not None
                             else (learning.residual if learning else False))
        self.keep_finished = bool(keep_finished if keep_finished is not None
                                  else (learning.keep_finished if learning else False))
        groups = sc.groups
        counts = [g.count for g in groups]
        self.n = sc.robot_count
        self.start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        """(G + 1,) first robot id of each group, then N (ids run over the groups)."""
        self.names = ([f"robot_{i}" for i in range(self.n)] if not sc.grouped else
                      [f"{name}_{j}" for name, c in zip(sc.group_names(), counts)
                       for j in range(c)])
        """Each robot's agent name: ``robot_<id>``, or ``<group>_<j>`` (j-th of its group)."""
        drive = DriveParams.of_groups(groups, counts)
        self.action_mode = action
        if action not in ("velocity", "drive"):
            raise ValueError(f"{sc.name}: action: expected 'velocity' or 'drive', found "
                             f"{action!r}")
        if action == "drive" and not drive.steered:
            raise ValueError(f"{sc.name}: action='drive' takes (v, ω) for unicycle or "
                             "differential robots, and every robot here is holonomic "
                             "(robots.drive); use action='velocity'")
        self.steered = drive.kind != 0
        """(N,) the robot's action is (v, ω) (``action="drive"`` and a steered drive)."""
        if action != "drive":
            self.steered = np.zeros(self.n, bool)
        self._max_omega = drive.max_omega
        self._max_speed = drive.max_speed
        self._limit_of = self._max_speed * (1.0 + CLIP_TOLERANCE)
        self.simple = not sc.grouped and sc.robots.waypoints is None
        """One group and one target: the step's passes are the compiled ones."""
        self.max_speed = groups[0].max_speed
        self._target = np.asarray(sc.target.center, dtype=float)
        self._radius = sc.target.radius
        self._limit = self.max_speed * (1.0 + CLIP_TOLERANCE)
        self._target_xyr = (float(self._target[0]), float(self._target[1]), float(self._radius))
        self._radius_of = np.repeat([sc.group_target(k).radius for k in range(len(groups))],
                                    counts)
        self._group_of = np.repeat(np.arange(len(groups)), counts)
        legs = max(len(g.waypoints or ()) for g in groups) or 1
        self._remaining = np.zeros((len(groups), legs))
        """[k, j]: the route's length from group k's waypoint j on to its last, m."""
        for k, g in enumerate(groups):
            if g.waypoints is not None:
                w = np.asarray(g.waypoints, dtype=float)
                leg = np.hypot(*np.diff(w, axis=0).T)
                self._remaining[k, :len(w)] = np.concatenate([np.cumsum(leg[::-1])[::-1], [0]])
        fast = self.fast_reward
        self._settle_consts = settle_constants(
            self._target_xyr, self.layout.inv_range, fast.table, self.layout.codes
        ) if fast is not None and self.layout.compiled and self.simple else None
        """:func:`~swarmphys.envs._kernels.settle`'s constants; None when the reward or
        the observation has a term that is not built-in, or there are groups or
        waypoints (then the step takes the passes one by one, and the reward function
        its StepOutcome)."""
        self.policies: list[PolicyController] = []
        self.sim = Simulation(sc, controller=self._bind)
        self._install_drive()
        self._init = {"observation": self.layout.names, "reward": reward,
                      "residual": self.residual, "keep_finished": self.keep_finished,
                      "action": action}
        """What a copy is rebuilt from (:meth:`__getstate__`), with ``scenario``."""
        self._seed: int | None = None
        self._history: list[np.ndarray] | None = []
        """The episode's actions so far (checked, float64): a copy replays them. None
        once they outgrew :data:`HISTORY_LIMIT` (then the episode cannot be copied)."""
        self._history_bytes = 0
        self.record = True
        """Keep the episode's actions for copies (a vector env's worlds do not)."""
        self.alive = np.arange(0)
        self.obs = np.zeros((0, self.layout.width), np.float32)

    def _bind(self, view: Scenario) -> PolicyController:
        """The controller of the next group (the Simulation asks for one per group, in
        group order, whenever it starts a run)."""
        if len(self.policies) == len(self.start) - 1:
            self.policies = []
        self.policies.append(PolicyController(view, self.residual))
        return self.policies[-1]

    @property
    def copyable(self) -> bool:
        """A copy of this episode can be made: its actions so far are kept (not once they
        outgrew :data:`HISTORY_LIMIT`, nor in a vector env's worlds)."""
        return self._history is not None

    @property
    def policy(self) -> PolicyController:
        """The first group's controller (the only one without groups)."""
        return self.policies[0]

    def _install_drive(self) -> None:
        """``action="drive"``: the new world's drive takes the policy's (v, ω)."""
        self._direct = None
        if self.steered.any():
            world = self.sim.world
            self._direct = world.drive = DirectDrive(world.drive)

    # --- episodes -----------------------------------------------------------------

    def reset(self, seed: int) -> None:
        """Step 0 of an episode from ``seed`` (the environments choose it:
        :func:`episode_seed`)."""
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed: expected a whole number ≥ 0, found {seed!r}")
        self._seed = int(seed)
        self._history, self._history_bytes = ([] if self.record else None), 0
        self.sim.reset(seed=self._seed)
        self._install_drive()
        self._episodes = sum(self.sim.collisions.episodes.values())
        """Collision episodes so far: only a step's contacts open one, and only through
        :meth:`step`, which counts them again after a step with contact begins."""
        self._observe(self.sim.begin_step())

    def __getstate__(self) -> dict[str, Any]:
        """A copy (``copy.deepcopy``, ``pickle``) is rebuilt, not copied: pymunk's space,
        its batch buffers and the compiled kernels cannot be copied. It is the same
        environment made again from the scenario and the same arguments, reset to the
        episode's seed, with the episode's actions so far replayed: the same state,
        bit for bit (same scenario + seed + actions = same numbers). A ``reward``
        function must be picklable (a lambda is not) for ``pickle``."""
        if self._history is None:
            if not self.record:
                raise TypeError(f"{self.scenario.name}: a world of a SwarmVectorEnv keeps "
                                "no record of its actions, so it cannot be copied")
            raise TypeError(f"{self.scenario.name}: this episode cannot be copied: its "
                            f"actions so far outgrew the {HISTORY_LIMIT // 2**20} MiB kept "
                            "to replay them; copy the environment earlier in the episode "
                            "or after reset()")
        return {"scenario": self.scenario, "init": self._init, "seed": self._seed,
                "history": list(self._history)}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(state["scenario"], **state["init"])
        if state["seed"] is not None:
            self.reset(state["seed"])
            for a in state["history"]:
                self.step(a, want_events=False, checked=True)

    def _observe(self, began: bool) -> None:
        """``alive`` and ``obs`` of the step begun (``began``: ``begin_step``'s answer)."""
        sim = self.sim
        if began:
            self.alive = sim.sensed_robots
            self.obs = self.layout.build(self._with_headings(sim.sensed, self.alive))
        else:
            self.alive = np.arange(0)
            self.obs = np.zeros((0, self.layout.width), np.float32)

    def _with_headings(self, sensed, robots: np.ndarray):
        """``sensed`` with each robot's heading filled in when a term reads it and the
        behaviors' observations leave it out (a world-frame lidar)."""
        if not self.layout.wants_heading:
            return sensed
        parts = sensed if isinstance(sensed, tuple) else (sensed,)
        headings = self.sim.world.headings()
        out, lo = [], 0
        for part in parts:
            m = len(part.positions)
            if part.headings is None:
                part = replace(part, headings=headings[robots[lo:lo + m]])
            out.append(part)
            lo += m
        return tuple(out) if isinstance(sensed, tuple) else out[0]

    def final_observation(self, robots: np.ndarray) -> np.ndarray:
        """Observations of ``robots`` in the final state of an ended run (sensed once more:
        the run's streams are no longer used), zeros for robots out of the swarm."""
        from swarmphys.sensing.observe import observe

        sim = self.sim
        out = np.zeros((len(robots), self.layout.width), np.float32)
        active = sim.active
        pos = sim.world.positions()
        vel = sim.world.velocities()
        leader, has, _ = sim.leader.estimate_all(   # eq. (3) over leader.over's members
            *sim.leader.members(pos, sim.status, sim.arrival_step, sim.world.in_world))
        goals = sim.goals
        for k in range(len(self.start) - 1):
            rows = np.flatnonzero(active[robots] & (self._group_of[robots] == k))
            if not len(rows):
                continue
            idx = robots[rows]
            obs = observe(sim, idx, k, pos[idx], vel[idx], leader[idx], has[idx],
                          sim.ref_distance[idx], goals.final[k],
                          goals=None if goals.waypoints[k] is None else goals.current[idx],
                          headings=sim.world.headings()[idx] if self.layout.wants_heading
                          else None, swarm=(pos, np.flatnonzero(active)))
            out[rows] = self.layout.build_group(obs, k)
        return out

    # --- one step -----------------------------------------------------------------

    def step(self, actions: np.ndarray, want_events: bool = True, checked: bool = False
             ) -> tuple[np.ndarray, list[list[dict]] | None]:
        """Advance one step with (M, 2) actions of ``alive`` in [-1, 1] (× ``max_speed``:
        target velocities; with ``action="drive"``, a steered robot's (v / max_speed,
        ω / max_angular_speed)), clipped. Returns the rewards (M,) and each robot's
        collision events of the step (None when the step had none, or not
        ``want_events``). A wrong shape or a non-finite action raises ValueError naming
        the robot, before anything is stepped. ``checked``: ``actions`` is known to be
        a float64 array of that shape that the caller will not change (the ParallelEnv
        built it; it is kept for copies, :meth:`__getstate__`)."""
        sim = self.sim
        robots = self.alive
        m = len(robots)
        if m == 0:
            raise ValueError(f"{self.scenario.name}: step: the episode has ended; call "
                             "reset()" if self._seed is not None else
                             f"{self.scenario.name}: step: no episode has begun; call "
                             "reset() first")
        a = actions if checked else real_actions(actions, (m, 2), "actions")
        command = np.empty((m, 2))
        work = np.zeros((3, m))  # before the step, the collision term, the rewards
        if self.simple and self._direct is None:
            tx, ty, radius = self._target_xyr
            bad = take_actions(a, self.max_speed, self._limit, sim.sensed.positions, tx, ty,
                               radius, command, work)
        else:
            bad = self._commands(a, robots, command, work)
        if bad >= 0:
            raise ValueError(f"{self.names[int(robots[bad])]}: action "
                             f"{tuple(a[bad].tolist())} is not finite")
        if self._history is not None:
            self._history.append(a if checked else a.copy())
            self._history_bytes += a.nbytes
            if self._history_bytes > HISTORY_LIMIT:
                self._history = None
        collisions = sim.collisions
        n_events = len(collisions.events)
        if len(self.policies) == 1:
            self.policy.act(command, bad == -2)
        else:
            cut = np.searchsorted(robots, self.start)
            for k, policy in enumerate(self.policies):
                policy.act(command[cut[k]:cut[k + 1]], bad == -2)
        try:
            sim.step()
            began = sim.begin_step()
        except SimulationError as e:  # a behavior's bad output, non-finite state: say where
            raise SimulationError(f"{self.scenario.name}: {e}") from None
        episodes = events = per_robot = None
        if len(collisions.events) > n_events:
            episodes, events, per_robot = self._tally(robots, collisions.events[n_events:],
                                                      self._episodes, want_events)
            self._episodes = sum(collisions.episodes.values())
        if began and self._settle(robots, work, episodes):
            return work[2], per_robot
        self._observe(began)
        before = work[0]
        after = np.empty(m)
        arrived = np.empty(m, np.bool_)
        if self.simple:
            tx, ty, radius = self._target_xyr
            after_step(sim.positions, sim.status, sim.arrival_step, robots, sim.steps, tx,
                       ty, radius, after, arrived)
        else:
            arrived[:] = sim.arrival_step[robots] == sim.steps
            after[:] = self._route(robots, sim.positions[robots])
            after[arrived | (sim.status[robots] == ARRIVED)] = 0.0
            gone = np.isnan(after)  # out of the world (removed): no progress counted
            after[gone] = before[gone]
        fast = self.fast_reward
        rewards = None if fast is None else fast.compiled_sum(before, after, arrived, episodes)
        if rewards is None:
            if episodes is None:
                episodes, events = np.zeros((m, 3)), np.zeros((m, 3))
            status = sim.status[robots]
            outcome = StepOutcome(robots=robots, before=before, after=after,
                                  episodes=episodes, events=events, arrived=arrived,
                                  crashed=status == CRASHED, failed=status == FAILED,
                                  dt=self.scenario.dt)
            rewards = self._reward_of(outcome, m)
        return rewards, per_robot

    def _commands(self, a: np.ndarray, robots: np.ndarray, command: np.ndarray,
                  work: np.ndarray) -> int:
        """:func:`~swarmphys.envs._kernels.take_actions` for groups, waypoints and (v, ω)
        actions, in numpy: each robot's own ``max_speed``, its route's length to go into
        ``work[0]``, and the (v, ω) of steered robots into the world's drive (their
        command: v along the heading, for the Simulation's substeps). Returns what
        ``take_actions`` returns."""
        finite = np.isfinite(a).all(axis=1)
        if not finite.all():
            return int(np.flatnonzero(~finite)[0])
        c = np.clip(a, -1.0, 1.0)
        command[:] = c * self._max_speed[robots, None]
        steered = self.steered[robots]
        if steered.any():
            ids = robots[steered]
            v = command[steered, 0]
            self._direct.v[ids] = v
            self._direct.w[ids] = c[steered, 1] * self._max_omega[ids]
            th = self.sim.world.headings()[ids]
            command[steered] = v[:, None] * np.stack([np.cos(th), np.sin(th)], axis=1)
        work[0] = self._route(robots, self.sim.positions[robots])
        over = np.hypot(command[:, 0], command[:, 1]) > self._limit_of[robots]
        return -2 if over.any() else -1

    def _route(self, robots: np.ndarray, pos: np.ndarray) -> np.ndarray:
        """(M,) each robot's distance to go, m: to its goal's edge (``max(0, |p − c| −
        r)``, as :func:`~swarmphys.envs._kernels.take_actions`), with waypoints the
        distance to the current one plus the route's length from it to the last."""
        goals = self.sim.goals
        cur = goals.current[robots]
        rest = self._remaining[self._group_of[robots], goals.index[robots]]
        d = np.hypot(pos[:, 0] - cur[:, 0], pos[:, 1] - cur[:, 1]) + rest
        return np.maximum(d - self._radius_of[robots], 0.0)

    def _settle(self, robots: np.ndarray, work: np.ndarray, episodes: np.ndarray | None
                ) -> bool:
        """The rewards of the step just made into ``work[2]``, and ``alive`` and ``obs`` of
        the one begun, in one compiled call (:func:`~swarmphys.envs._kernels.settle`):
        True when the reward and the observation are built-in terms only and every
        reward is finite; else False, and nothing is set."""
        consts = self._settle_consts
        if consts is None:
            return False
        sim = self.sim
        obs = sim.sensed
        alive = sim.sensed_robots
        if episodes is not None and episodes.any():
            work[1] = self.fast_reward.collision_term(episodes, len(robots))
        out = np.empty((len(alive), self.layout.width), np.float32)
        if settle(sim.positions, sim.status, sim.arrival_step, robots, sim.steps, consts,
                  work, obs.readings, obs.positions, obs.leader, obs.has_leader,
                  obs.velocities, out) >= 0:
            return False
        self.alive, self.obs = alive, out
        return True

    def _tally(self, robots, new, n_episodes, want_events):
        """(M, 3) new collision episodes and contact begins of each robot, by category,
        and each robot's events as rows of the events CSV (None unless ``want_events``)."""
        m = len(robots)
        lookup = np.full(self.n, -1, np.int64)
        lookup[robots] = np.arange(m)
        row = lookup.tolist()
        episodes = np.zeros((m, 3))
        events = np.zeros((m, 3))
        per_robot = [[] for _ in range(m)] if want_events else None
        for e in new:
            c = _CATEGORY_INDEX[e.category]
            first = e.episode >= n_episodes
            for who in (e.robot, _robot_of(e.other)):
                k = -1 if who is None else row[who]
                if k >= 0:
                    events[k, c] += 1
                    episodes[k, c] += first
                    if per_robot is not None:
                        per_robot[k].append(dict(e.__dict__))
        return episodes, events, per_robot

    def _reward_of(self, outcome: StepOutcome, m: int) -> np.ndarray:
        rewards = np.asarray(self.reward(outcome), dtype=float)
        if rewards.shape != (m,) or not np.isfinite(rewards).all():
            raise ValueError(f"reward: expected {m} finite numbers, found {rewards!r}")
        return rewards

    def report(self, timing: bool = True) -> dict[str, Any]:
        """The run's report (``swarmphys run --report``); ``timing=False`` leaves out the
        wall-time fields, so that it repeats bit for bit (the infos' copy)."""
        report = build_report(self.sim)
        return report if timing else deterministic_part(report)


def _robot_of(other: str) -> int | None:
    return int(other[6:]) if other.startswith("robot:") else None
