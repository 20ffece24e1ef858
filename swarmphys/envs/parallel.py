"""The swarm as a PettingZoo ``ParallelEnv``: one agent per robot (docs/guide/learning.md)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from operator import attrgetter, itemgetter
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from swarmphys import Status

from ._core import (
    RewardLike,
    ScenarioLike,
    SwarmCore,
    episode_seed,
    real_actions,
    refuse_options,
)
from .render import Renderer

_dtype = attrgetter("dtype")
REAL_DTYPES = frozenset(np.dtype(t) for t in (np.float64, np.float32, np.float16, np.int64,
                                               np.int32, np.int16, np.int8, np.uint64,
                                               np.uint32, np.uint16, np.uint8))
"""Native dtypes of :data:`~swarmphys.envs._core.REAL_KINDS`: rows of these take the
one-pass check (any other goes through ``real_actions``, which says what is wrong)."""

STATUS_NAMES = tuple(s.name.lower() for s in sorted(Status))
"""Status code → the ``status`` of infos: active, arrived, crashed, failed."""


class SwarmParallelEnv(ParallelEnv):
    """A scenario's robots as agents ``robot_0 … robot_{N-1}`` acting at once; with
    groups (``robots`` a list), ``<group>_0 … <group>_{n-1}`` for each group's n robots,
    in id order.

    **Observation** of each agent: ``Box(float32, (R + 6,))`` by default, the terms of
    ``observation`` (or the scenario's ``learning.observation``) concatenated:
    ``lidar`` (R readings / range, 1 = no hit), ``target`` (target − position, m),
    ``leader`` (leader − position, m; 0 without a leader), ``velocity`` (m/s).

    **Action**: ``Box(-1, 1, (2,))`` × ``max_speed`` is the robot's target velocity,
    pursued by the same force-limited actuator as the behaviors (clipped to
    ``max_speed``); with ``residual`` it is added to the behaviors' sum first.
    Actions outside [-1, 1] are clipped; a wrong shape, NaN or an agent that is
    not alive raise ``ValueError``.

    **Episode end** for an agent: terminated when its robot arrives, crashes or
    fails, or the run ends ``all_done``/``all_arrived``; truncated at ``max_steps``
    or a stall. Finished agents leave ``agents`` unless ``keep_finished`` (then they
    stay, with zero observations and rewards, until the run ends).

    **Infos**: ``events`` (the robot's collision events of the step),
    ``status`` (``active``, ``arrived``, ``crashed``, ``failed``) and on the run's last
    step ``report`` (the run's report, as ``swarmphys run --report``, without its
    timing fields so that infos repeat bit for bit).

    Args:
        scenario: a Scenario, a path or a built-in name.
        render_mode: None, ``"rgb_array"`` or ``"human"``.
        max_steps: overrides the scenario's ``max_steps``.
        reward: ``{term: params}`` or a function of the StepOutcome; default the
            scenario's ``learning.reward``, else the default reward.
        observation: observation term names; default ``learning.observation``.
        residual: add the action to the behaviors' sum; default ``learning.residual``.
        action: ``"velocity"`` (default): (vx, vy) / ``max_speed``; ``"drive"``: a
            unicycle or differential robot's (v / ``max_speed``, ω /
            ``max_angular_speed``), v < 0 reversing (holonomic robots keep (vx, vy)).
        keep_finished: keep finished agents until the run ends; default
            ``learning.keep_finished``.
        render_size: (W, H) of ``render()``, px.
    """

    metadata = {"name": "swarmphys_v0", "render_modes": ["rgb_array", "human"],
                "render_fps": 10, "is_parallelizable": True}

    def __init__(self, scenario: ScenarioLike, render_mode: str | None = None,
                 max_steps: int | None = None, reward: RewardLike = None, *,
                 observation: Sequence[str] | None = None, residual: bool | None = None,
                 action: str = "velocity",
                 keep_finished: bool | None = None, render_size: tuple[int, int] = (640, 480)
                 ) -> None:
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode: expected None, 'rgb_array' or 'human', found "
                             f"{render_mode!r}")
        self.core = SwarmCore(scenario, max_steps=max_steps, observation=observation,
                              reward=reward, residual=residual, action=action,
                              keep_finished=keep_finished)
        self.render_mode = render_mode
        self.possible_agents = list(self.core.names)
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        lay = self.core.layout
        self._obs_space = spaces.Box(lay.low, lay.high, dtype=np.float32)
        self._act_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
        n = self.core.n
        self.state_space = spaces.Box(-np.inf, np.inf, (5 * n + 4,), dtype=np.float32)
        self._renderer = Renderer(self.core.sim, render_mode, render_size)
        self._zero = np.zeros(lay.width, np.float32)
        self.agents: list[str] = []
        self.np_random: np.random.Generator | None = None
        """The stream unseeded resets draw their episodes' seeds from (Gymnasium's
        convention); seeded by ``reset(seed)``."""
        self._act_as([])

    @property
    def scenario(self):
        return self.core.scenario

    @property
    def sim(self):
        """The Simulation underneath (read it; step it only through the env)."""
        return self.core.sim

    def observation_space(self, agent: str) -> spaces.Box:
        return self._obs_space

    def action_space(self, agent: str) -> spaces.Box:
        return self._act_space

    # --- episodes -------------------------------------------------------------------

    def reset(self, seed: int | None = None, options: dict | None = None
              ) -> tuple[dict[str, np.ndarray], dict[str, dict]]:
        """Step 0 of an episode: from ``seed`` (which also seeds ``np_random``), else
        from a seed drawn from ``np_random`` (the first unseeded reset: the
        scenario's own seed). ``options`` must be None or empty (ValueError)."""
        refuse_options(options, self.core.scenario)
        episode, self.np_random = episode_seed(seed, self.np_random, self.core.scenario)
        self.core.reset(episode)
        self._renderer.reset()
        alive = self.core.alive
        self._act_as([self.possible_agents[i] for i in alive])
        if self.core.keep_finished:
            self.agents = list(self.possible_agents) if len(alive) else []
        else:
            self.agents = list(self._acting)
        obs = self._observations()
        return obs, {a: {"status": self._status(self._index[a])} for a in self.agents}

    def _act_as(self, acting: list[str]) -> None:
        """Set the agents whose robots act in the next step (``core.alive``, in order),
        with what the common step reuses: a getter of their actions (a tuple, whose
        ``np.array`` is quicker than a list's) and an all-False dict of them, which
        ``dict.copy`` clones faster than ``dict.fromkeys`` builds it."""
        self._acting = acting
        self._actions_of = itemgetter(*acting) if len(acting) > 1 else \
            (lambda actions: tuple(actions[a] for a in acting))
        self._all_false = dict.fromkeys(acting, False)

    def _observations(self) -> dict[str, np.ndarray]:
        out = dict(zip(self._acting, self.core.obs))
        for a in self.agents:
            if a not in out:
                out[a] = self._zero.copy()
        return out

    def _status(self, i: int) -> str:
        return STATUS_NAMES[self.core.sim.status[i]]

    def step(self, actions: dict[str, Any]):
        core = self.core
        if type(actions) is not dict and not isinstance(actions, Mapping):
            raise TypeError(f"{core.scenario.name}: actions: expected a dict of agent name "
                            f"→ action (vx, vy), found {type(actions).__name__}")
        if not self.agents:
            raise ValueError(f"{core.scenario.name}: step: no agent is alive; call reset()"
                             if core._seed is not None else f"{core.scenario.name}: step: "
                             "no episode has begun; call reset() first")
        acting = self._acting
        try:
            rows = self._actions_of(actions)
        except (KeyError, TypeError, IndexError):
            rows = None
        if rows is None or len(actions) != len(acting):
            self._check_agents(actions)
            rows = [actions[a] for a in acting]
        stacked = None
        try:  # the common case, arrays of real numbers, checked in one pass
            if set(map(_dtype, rows)) <= REAL_DTYPES:
                stacked = np.array(rows, dtype=np.float64)
        except (AttributeError, ValueError):  # not arrays, or ragged: each checked below
            pass
        if stacked is None or stacked.shape != (len(acting), 2):
            stacked = np.array([real_actions(r, (2,), f"{core.scenario.name}: actions[{a!r}]")
                                for a, r in zip(acting, rows)], dtype=np.float64)
        rew, events = core.step(stacked, checked=True)
        if len(core.alive) == len(acting) and len(self.agents) == len(acting) \
                and not core.sim.done:
            # Nobody finished: the agents stay, every one active (the common step).
            if events is None:
                infos = {a: {"events": [], "status": "active"} for a in acting}
            else:
                infos = {a: {"events": e, "status": "active"} for a, e in zip(acting, events)}
            out = (dict(zip(acting, core.obs)), dict(zip(acting, rew.tolist())),
                   self._all_false.copy(), self._all_false.copy(), infos)
        else:
            out = self._finish_step(acting, rew, events)
        if self.render_mode == "human":
            self.render()
        return out

    def _check_agents(self, actions) -> None:
        """Raise ValueError for an action of an agent that is not alive or not an agent,
        or a missing action of an alive agent."""
        index = self._index
        live = set(self._acting)
        for a in actions:
            if a not in live and not (self.core.keep_finished and a in self.agents):
                what = "not an agent" if a not in index else "not alive"
                raise ValueError(f"actions: {a!r} is {what}; the alive agents are "
                                 f"{', '.join(sorted(live, key=index.get)) or 'none'}")
        missing = [a for a in live if a not in actions]
        if missing:
            raise ValueError(f"actions: no action for alive agent(s) "
                             f"{', '.join(sorted(missing, key=index.get))}")

    def _finish_step(self, acting: list[str], rew: np.ndarray, events):
        """The step's dicts when an agent finished, the run ended, or finished agents
        are kept; updates ``agents``."""
        core = self.core
        sim = core.sim
        index = self._index
        done = sim.done
        report = core.report(timing=False) if done else None
        if done:
            obs_rows = core.final_observation(np.array([index[a] for a in acting], np.int64))
        else:
            fresh = dict(zip(core.alive.tolist(), core.obs))
            obs_rows = [fresh.get(index[a], self._zero) for a in acting]
        keep = core.keep_finished
        observations, rewards, terms, truncs, infos = {}, {}, {}, {}, {}
        codes = sim.status.tolist()
        rew = rew.tolist()
        for k, a in enumerate(acting):
            status = STATUS_NAMES[codes[index[a]]]
            finished = status != "active"
            observations[a] = obs_rows[k] if not finished else self._zero.copy()
            rewards[a] = rew[k]
            if done:
                terms[a] = finished or not sim.truncated
            else:
                terms[a] = finished and not keep
            truncs[a] = done and not terms[a]
            infos[a] = {"events": events[k] if events is not None else [], "status": status}
        for a in self.agents:
            if a not in rewards:  # kept after finishing (keep_finished)
                observations[a] = self._zero.copy()
                rewards[a] = 0.0
                terms[a], truncs[a] = done, False
                infos[a] = {"events": [], "status": self._status(index[a])}
        if report is not None:
            for info in infos.values():
                info["report"] = report
        self.agents = [a for a in self.agents if not (terms[a] or truncs[a])]
        self._act_as([self.possible_agents[i] for i in core.alive])
        return observations, rewards, terms, truncs, infos

    # --- global view ----------------------------------------------------------------

    def state(self) -> np.ndarray:
        """Global state, float32 (5N + 4,): positions (N × 2, m; 0 out of the world),
        velocities (N × 2, m/s), status codes (N), leader (2, m; 0 without one),
        target (2, m)."""
        return global_state(self.core)

    def render(self):
        return self._renderer.render()

    def close(self) -> None:
        self._renderer.close()

    def __getstate__(self) -> dict:
        """Copies rebuild the Simulation (``SwarmCore.__getstate__``); a window or
        surface is not copied (the copy opens its own when it renders)."""
        state = {**self.__dict__, "_renderer": self._renderer.size}
        for k in ("_actions_of", "_all_false"):
            del state[k]
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._renderer = Renderer(self.core.sim, self.render_mode, state["_renderer"])
        self._act_as(self._acting)


def global_state(core: SwarmCore) -> np.ndarray:
    sim = core.sim
    pos = np.nan_to_num(np.asarray(sim.positions, dtype=float))
    vel = np.nan_to_num(sim.world.velocities())
    leader = sim.leader_position
    lead = np.zeros(2) if leader is None else np.nan_to_num(np.asarray(leader, dtype=float))
    return np.concatenate([pos.ravel(), vel.ravel(), sim.status.astype(float), lead,
                           np.asarray(sim.scenario.target.center, dtype=float)]
                          ).astype(np.float32)


def parallel_env(scenario: ScenarioLike, render_mode: str | None = None,
                 max_steps: int | None = None, reward: RewardLike = None,
                 **kwargs: Any) -> SwarmParallelEnv:
    """The swarm of ``scenario`` as a PettingZoo ``ParallelEnv``
    ([SwarmParallelEnv][swarmphys.envs.SwarmParallelEnv]).

    Args:
        scenario: a Scenario, a path or a built-in name (``"square9"``).
        render_mode: None, ``"rgb_array"`` (``render()`` gives H × W × 3 uint8) or
            ``"human"`` (a window).
        max_steps: overrides the scenario's ``max_steps`` (a truncation).
        reward: ``{term: params}`` of registered reward terms, or a function of the
            [StepOutcome][swarmphys.envs.StepOutcome] giving (M,) rewards; default the
            scenario's ``learning.reward``, else progress − collisions + arrival.
        **kwargs: ``observation`` (term names), ``residual``, ``keep_finished``,
            ``render_size`` (W, H) px.
    """
    return SwarmParallelEnv(scenario, render_mode=render_mode, max_steps=max_steps,
                            reward=reward, **kwargs)
