"""The behavior-based controller: ``V = Σ_b w_b · V_b`` (eq. 1; eq. 4 with the
paper's two behaviors), clipped to ``max_speed``. The result is each robot's
*target* velocity, which the actuator pursues with bounded force."""

from __future__ import annotations

import numpy as np

from .behaviors import Observations, get_behavior
from .errors import SimulationError
from .scenario import Scenario


class Controller:
    """The scenario's behaviors with their validated parameters and weights."""

    def __init__(self, scenario: Scenario) -> None:
        self.terms = []
        for name, raw in scenario.behaviors.items():
            entry = get_behavior(name)
            params = entry.params.model_validate(raw)
            self.terms.append((name, entry.fn, params))
        self.max_speed = scenario.robots.max_speed

    def command(self, obs: Observations, max_speed: np.ndarray | float | None = None) -> np.ndarray:
        """(N, 2) target velocities, m/s: the weighted sum, each clipped to ``max_speed``."""
        total = np.zeros((len(obs.positions), 2))
        for name, fn, params in self.terms:
            if params.weight != 0.0:
                total += params.weight * _checked(name, fn(obs, params), total.shape)
        return clip_speed(total, self.max_speed if max_speed is None else max_speed)


def _checked(name: str, v, shape: tuple[int, int]) -> np.ndarray:
    """A behavior's output as an (N, 2) finite array; anything else is a failure of the run
    (a behavior added from Python can return anything)."""
    v = np.asarray(v, dtype=float)
    if v.shape != shape:
        raise SimulationError(f"behavior {name!r} returned an array of shape {v.shape}, "
                              f"expected {shape} (one velocity per active robot)")
    if not np.all(np.isfinite(v)):
        raise SimulationError(f"behavior {name!r} returned a non-finite velocity")
    return v


def clip_speed(v: np.ndarray, max_speed: np.ndarray | float) -> np.ndarray:
    """Scale rows of ``v`` whose norm exceeds ``max_speed`` back onto it, keeping direction."""
    speed = np.hypot(v[:, 0], v[:, 1])
    limit = np.broadcast_to(np.asarray(max_speed, dtype=float), speed.shape)
    over = speed > limit
    scale = np.divide(limit, speed, out=np.ones_like(speed), where=over)
    return v * scale[:, None]
