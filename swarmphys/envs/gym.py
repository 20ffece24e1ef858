"""The whole swarm as one Gymnasium env: a shared (centralised) policy sees every robot."""

from __future__ import annotations

from collections.abc import Sequence

import gymnasium
import numpy as np
from gymnasium import spaces

from ._core import RewardLike, ScenarioLike, SwarmCore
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
        render_size: (W, H) of ``render()``, px.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 10}

    def __init__(self, scenario: ScenarioLike, render_mode: str | None = None,
                 max_steps: int | None = None, reward: RewardLike = None, *,
                 observation: Sequence[str] | None = None, residual: bool | None = None,
                 render_size: tuple[int, int] = (640, 480)) -> None:
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode: expected None, 'rgb_array' or 'human', found "
                             f"{render_mode!r}")
        self.core = SwarmCore(scenario, max_steps=max_steps, observation=observation,
                              reward=reward, residual=residual)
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
        super().reset(seed=seed)
        self.core.reset(seed)
        return self._observation(), self._info()

    def step(self, action):
        core = self.core
        a = np.asarray(action)
        if a.dtype.kind not in "fiu" or a.shape != (core.n, 2):
            raise ValueError(f"action: expected an array of shape ({core.n}, 2) of real "
                             f"numbers, found shape {a.shape} and dtype {a.dtype}")
        alive = core.alive
        rewards, _ = core.step(a if len(alive) == core.n else a[alive], want_events=False)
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

    def render(self):
        return self._renderer.render()

    def close(self) -> None:
        self._renderer.close()
