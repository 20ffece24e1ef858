"""The ``learning`` section: settings of the learning environments."""

from __future__ import annotations

from typing import Any

from .fields import Spec


class Learning(Spec):
    """Settings of the learning environments (``swarmphys.envs``, docs/guide/learning.md);
    ``swarmphys run`` ignores them. Term names are checked by the environment, whose
    registries they name (the core does not import it)."""

    observation: tuple[str, ...] = ("lidar", "target", "leader", "velocity")
    """Observation terms, in the order they are concatenated."""
    reward: dict[str, dict[str, Any]] = {}
    """Reward term name → its parameters (always including ``weight``); empty: the
    default reward."""
    residual: bool = False
    """Add the action to the behaviors' sum instead of replacing it."""
    keep_finished: bool = False
    """Finished robots stay agents with zero observations."""
