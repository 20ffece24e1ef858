"""B worlds of one scenario as a Gymnasium vector environment (docs/guide/learning.md,
"Vector environments").

This first version steps the B :class:`~swarmphys.envs.SwarmEnv` worlds in turn, in
this process, for kinematic and rigid contacts alike: it is Gymnasium's own
``SyncVectorEnv`` (so autoreset, infos and seeding are exactly Gymnasium's), with the
environments' one action check on the whole batch. A compiled step of B kinematic
worlds (issue 22's kernel) is not on main yet; when it lands, kinematic worlds can
step through it here, with the same numbers.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

import numpy as np
from gymnasium.vector import AutoresetMode, SyncVectorEnv

from ._core import RewardLike, ScenarioLike, real_actions, resolve_scenario
from .gym import SwarmEnv


class SwarmVectorEnv(SyncVectorEnv):
    """``num_envs`` independent worlds of ``scenario`` as one
    ``gymnasium.vector.VectorEnv``: observations (B, N, K), actions (B, N, 2), rewards,
    terminations and truncations (B,), infos batched as Gymnasium batches them (each
    key with its ``_key`` mask).

    **Autoreset** as Gymnasium defines it (``autoreset_mode``, default next-step: the
    step after a world's episode ended resets it, ignoring its action, with reward 0;
    same-step: the ending step resets at once, the ended episode's last observation
    and info in ``info["final_obs"]``, ``info["final_info"]``; disabled: reset worlds
    with ``reset(options={"reset_mask": mask})``). An autoreset continues the world's
    ``np_random`` stream (``SwarmEnv.reset``).

    **Seeds**: ``reset(seed=s)`` gives world i the seed s + i (a list gives each its
    own); the first ``reset()`` without a seed uses the scenario's seed as s, so that
    the worlds differ and repeat run to run; later unseeded resets continue each
    world's stream.

    World i is, bit for bit, a ``SwarmEnv(scenario, ...)`` reset with world i's seed
    and stepped with row i of the actions.

    Args:
        scenario: a Scenario, a path or a built-in name.
        num_envs: B, the number of worlds (≥ 1).
        render_mode, max_steps, reward, observation, residual, action, render_size: as
            for :class:`~swarmphys.envs.SwarmEnv` (``render()`` gives one frame per
            world).
        autoreset_mode: an ``AutoresetMode`` or its value (``"NextStep"``, …).
    """

    def __init__(self, scenario: ScenarioLike, num_envs: int, render_mode: str | None = None,
                 max_steps: int | None = None, reward: RewardLike = None, *,
                 observation: Sequence[str] | None = None, residual: bool | None = None,
                 action: str = "velocity", render_size: tuple[int, int] = (640, 480),
                 autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) \
                or num_envs < 1:
            raise ValueError(f"num_envs: expected a whole number ≥ 1, found {num_envs!r}")
        sc = resolve_scenario(scenario, max_steps)
        make = functools.partial(SwarmEnv, sc, render_mode, None, reward,
                                 observation=observation, residual=residual, action=action,
                                 render_size=render_size)
        super().__init__([make] * int(num_envs), autoreset_mode=autoreset_mode)
        self.scenario = sc
        self.render_mode = render_mode
        n = sc.robot_count
        self._action_shape = (self.num_envs, n, 2)
        self._seeded = False

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict | None = None):
        if seed is None and not self._seeded:
            seed = self.scenario.seed
        if isinstance(seed, np.integer):
            seed = int(seed)
        if isinstance(seed, bool) or (
                seed is not None and not isinstance(seed, (int, list, tuple))):
            raise ValueError(f"{self.scenario.name}: seed: expected None, a whole number or a "
                             f"list of {self.num_envs}, found {seed!r}")
        if isinstance(seed, tuple):
            seed = list(seed)
        self._seeded = True
        return super().reset(seed=seed, options=options)

    def step(self, actions):
        a = real_actions(actions, self._action_shape, f"{self.scenario.name}: actions")
        return super().step(a)
