"""Shared by the environment tests: Gymnasium's ``check_env`` with warnings as errors."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest

INFINITE_BOUND = re.compile(r"A Box observation space (minimum|maximum) value is "
                            r"-?infinity")
"""The one warning allowed, and only for spaces that do have an infinite bound: rigid
robots can be pushed faster than their motors drive them, so nothing bounds their
velocity term, nor, on an open floor (``arena.walls: false``), their position relative
to anything (``swarmphys.envs.observations.speed_bound``, ``position_box``)."""


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: long tests (the quick tier is -m 'not slow')")


@pytest.fixture
def strict_check_env():
    """``check(env, **kw)``: ``check_env(env, **kw)`` with every warning an error, but for
    :data:`INFINITE_BOUND` when the observation space has an infinite bound. Returns
    whether it had one."""
    from gymnasium.utils.env_checker import check_env

    def check(env, **kw) -> bool:
        space = env.observation_space
        infinite = bool(np.isinf(space.low).any() or np.isinf(space.high).any())
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            if infinite:
                warnings.filterwarnings("ignore", message=".*" + INFINITE_BOUND.pattern)
            check_env(env, **kw)
        return infinite

    return check
