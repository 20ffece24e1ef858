"""A behavior that fails the run once a robot crosses ``x`` (m), for tests of sweeps
whose runs fail at run time. Importable by name, so that ``spawn`` workers and Dask
workers register it too (:func:`swarmphys.experiments.sweep.attempt` imports it). Setting the
environment variable ``TRIPWIRE_DISARMED`` before the workers start stands for the
fix of the cause (a bug in a plugin, a machine short of memory): the scenario, and so
the runs a resume must repeat, stay the same."""

from __future__ import annotations

import math
import os
from typing import Literal

import numpy as np

from swarmphys.spec.behaviors import BehaviorParams, register_behavior, registered_behaviors


class TripwireParams(BehaviorParams):
    x: float = math.inf
    """A robot centre past this x, m, fails the run."""
    kind: Literal["nonfinite", "raise"] = "nonfinite"
    """``nonfinite``: return NaN velocities (the controller's SimulationError); ``raise``: a
    plain RuntimeError, as a bug in a behavior would."""


def register() -> None:
    """Register the behavior (again, after a test unregistered it)."""
    if "tripwire" not in registered_behaviors():
        register_behavior("tripwire", TripwireParams)(tripwire)


def tripwire(obs, p):
    if not os.environ.get("TRIPWIRE_DISARMED") and np.any(obs.positions[:, 0] > p.x):
        if p.kind == "raise":
            raise RuntimeError(f"tripwire at x = {p.x} m crossed")
        return np.full(obs.positions.shape, np.nan)
    return np.zeros(obs.positions.shape)


register()
