"""The whole swarm as one Gymnasium env: a shared (centralised) policy sees every robot."""

from __future__ import annotations

from collections.abc import Sequence

import gymnasium
import numpy as np
from gymnasium import spaces

from ._core import RewardLike, ScenarioLike, SwarmCore, episode_seed, real_actions, refuse_options
from .parallel import global_state
from .render import Renderer


class SwarmEnv(gymnasium.Env):
    """A scenario as one Gymnasium environment over all N robots.

    **Observation**: ``Box(float32, (N, K))``, row i robot i's observation (the terms
    of :class:`~swarmphys.envs.SwarmParallelEnv`); zero rows for robots no longer
    in the swarm. **Action**: ``Box(-1, 1, (N, 2))``, row i × ``max_speed`` robot i's
    target velocity (clipped; ignored for robots not in the swarm). **Reward**: the
    sum of the robots' rewards. **Terminated**: the run ended ``all_done`` or
    ``all_arrived``; **truncated**: ``max_steps`` or a stall. ``info``: ``alive`` (N,)
    bool, the robots that act next; ``rewards`` (N,) each robot's reward of the step (0
    for robots that did not act), for a policy shared by the robots; on the last step
    ``report``.

    Args:
        scenario: a Scenario, a path or a built-in name.
        render_mode: None, ``"rgb_array"`` or ``"human"``.
        max_steps: overrides the scenario's ``max_steps``.
        reward: as for [parallel_env][swarmphys.envs.parallel_env].
        observation: observation term names; default ``learning.observation``.
        residual: add the action to the behaviors' sum; default ``learning.residual``.
        action: ``"velocity"`` (default): (vx, vy) / ``max_speed``; ``"drive"``: a
            unicycle or differential robot's (v / ``max_speed``, ω /
            ``max_angular_speed``), v < 0 reversing (holonomic robots keep (vx, vy)).
        render_size: (W, H) of ``render()``, px.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 10}

    def __init__(self, scenario: ScenarioLike, render_mode: str | None = None,
                 max_steps: int | None = None, reward: RewardLike = None, *,
                 observation: Sequence[str] | None = None, residual: bool | None = None,
                 action: str = "velocity",
                 render_size: tuple[int, int] = (640, 480)) -> None:
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode: expected None, 'rgb_array' or 'human', found "
                             f"{render_mode!r}")
        self.core = SwarmCore(scenario, max_steps=max_steps, observation=observation,
                              reward=reward, residual=residual, action=action)
        n, lay = self.core.n, self.core.layout
        self.render_mode = render_mode
        self.observation_space = spaces.Box(np.tile(lay.low, (n, 1)), np.tile(lay.high, (n, 1)),
                                            dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (n, 2), dtype=np.float32)
        self._renderer = Renderer(self.core.sim, render_mode, render_size)

    @property
    def sim(self):
        """The Simulation underneath (read it; step it only through the env)."""
        return self.core.sim

    def _observation(self) -> np.ndarray:
        core = self.core
        if len(core.alive) == core.n:
            return core.obs  # a fresh array each step: nothing to copy
        out = np.zeros((core.n, core.layout.width), np.float32)
        out[core.alive] = core.obs
        return out

    def _info(self) -> dict:
        alive = np.zeros(self.core.n, bool)
        alive[self.core.alive] = True
        return {"alive": alive}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Step 0 of an episode: from ``seed`` (which also seeds ``np_random``), else
        from a seed drawn from ``np_random`` (the first unseeded reset: the
        scenario's own seed). ``options`` must be None or empty (ValueError)."""
        core = self.core
        refuse_options(options, core.scenario)
        episode, self._np_random = episode_seed(seed, self._np_random, core.scenario)
        self._np_random_seed = episode if seed is not None or self._np_random_seed is None \
            else self._np_random_seed
        core.reset(episode)
        return self._observation(), self._info()

    def step(self, action):
        core = self.core
        a = real_actions(action, (core.n, 2), f"{core.scenario.name}: action")
        alive = core.alive
        if not len(alive):
            core.step(a)  # raises: before reset, or after the episode's end
        own = (a.copy() if a is action else a) if len(alive) == core.n else a[alive]
        rewards, _ = core.step(own, want_events=False, checked=True)
        sim = core.sim
        info = self._info()
        per_robot = np.zeros(core.n)
        per_robot[alive] = rewards
        info["rewards"] = per_robot
        if sim.done:
            info["report"] = core.report(timing=False)
            obs = core.final_observation(np.arange(core.n))
        else:
            obs = self._observation()
        if self.render_mode == "human":
            self.render()
        return obs, float(rewards.sum()), bool(sim.terminated), bool(sim.truncated), info

    def state(self) -> np.ndarray:
        return global_state(self.core)

    def __getstate__(self) -> dict:
        """Copies rebuild the Simulation (``SwarmCore.__getstate__``); a window or
        surface is not copied (the copy opens its own when it renders)."""
        return {**self.__dict__, "_renderer": self._renderer.size}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._renderer = Renderer(self.core.sim, self.render_mode, state["_renderer"])

    def render(self):
        return self._renderer.render()

    def close(self) -> None:
        self._renderer.close()
