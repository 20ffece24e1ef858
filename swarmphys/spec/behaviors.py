"""Behaviors: each maps the swarm's observations to one velocity per robot.

A behavior is a function ``f(obs, params) -> (N, 2) array`` of velocities in
m/s, registered under the name YAML uses for it, with a pydantic model of its
parameters (which always include ``weight``, the ``w_b`` of eq. (1)).
The controller sums ``w_b · V_b`` over the scenario's behaviors.

Adding one from Python::

    from swarmphys.spec.behaviors import BehaviorParams, register_behavior

    class SpinParams(BehaviorParams):
        speed: float = 0.1

    @register_behavior("spin", SpinParams)
    def spin(obs, p):
        rel = obs.positions - obs.leader
        return p.speed * np.stack([-rel[:, 1], rel[:, 0]], axis=1)

and then ``behaviors: {spin: {weight: 1.0, speed: 0.2}}`` in a scenario.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from ..errors import SwarmphysError
from .fields import Float
from .limits import MAX_WEIGHT

if TYPE_CHECKING:
    from ..sensing.observations import Observations

BUILTIN_BEHAVIORS = ("swarmphys.behaviors.builtin",)
"""The built-in behaviors' modules, imported by name on the first look into the
registry (the behaviors are a layer above the scenario, which validates its
``behaviors`` section here); each registers its behaviors when imported."""


class BehaviorParams(BaseModel):
    """Parameters every behavior has; subclass it to add a behavior's own.

    A pydantic model: the ``behaviors.<name>`` block of a scenario is validated
    into it (unknown keys, wrong types and non-finite numbers are a
    [ScenarioError][swarmphys.ScenarioError] naming file, line and key), and
    the behavior function receives the instance. Fields are frozen; a field's
    attribute docstring becomes its description in ``swarmphys schema``.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False,
                              use_attribute_docstrings=True)
    weight: Float = Field(1.0, ge=0, le=MAX_WEIGHT)
    """w_b of eq. (1)."""


BehaviorFn = Callable[["Observations", Any], np.ndarray]


@dataclass(frozen=True)
class BehaviorEntry:
    name: str
    fn: BehaviorFn
    params: type[BehaviorParams]
    trusted: bool = False
    """Always returns a finite (N, 2) array (the built-in behaviors), so the
    controller need not check its output."""


_REGISTRY: dict[str, BehaviorEntry] = {}


def register_behavior(name: str, params: type[BehaviorParams] = BehaviorParams
                      ) -> Callable[[BehaviorFn], BehaviorFn]:
    """Register a behavior under the name scenarios give it (a decorator).

    A behavior is a function ``fn(obs, params)`` of the step's
    [Observations][swarmphys.Observations] and its validated parameters that
    returns an (N, 2) array of velocities, m/s, one row per row of ``obs``. The
    controller adds ``params.weight`` × that array over the scenario's
    behaviors (eq. 1) and clips each robot's sum to ``robots.max_speed``. An
    output of the wrong shape or with a non-finite value stops the run with a
    [SimulationError][swarmphys.SimulationError] naming the behavior.

    Args:
        name: the key under ``behaviors:`` in a scenario file.
        params: the behavior's parameters: [BehaviorParams][swarmphys.BehaviorParams]
            or a subclass of it.

    Returns:
        A decorator that registers ``fn`` and returns it unchanged.

    Raises:
        SwarmphysError: ``name`` is already registered.

    Examples:
        ```python
        class SwirlParams(BehaviorParams):
            speed: float = 0.1

        @register_behavior("swirl", SwirlParams)
        def swirl(obs, p):
            rel = obs.positions - obs.leader
            return p.speed * np.stack([-rel[:, 1], rel[:, 0]], axis=1)
        ```

        and then ``behaviors: {swirl: {weight: 0.5, speed: 0.2}}`` in a scenario.
    """
    return register_builtin(name, params, trusted=False)


def register_builtin(name: str, params: type[BehaviorParams], trusted: bool
               ) -> Callable[[BehaviorFn], BehaviorFn]:
    """register_behavior's decorator; ``trusted`` only for the built-ins (see
    :attr:`BehaviorEntry.trusted`), never for a user's behavior."""

    def deco(fn: BehaviorFn) -> BehaviorFn:
        _load_builtins()
        if name in _REGISTRY:
            raise SwarmphysError(f"behavior {name!r} is already registered")
        _REGISTRY[name] = BehaviorEntry(name, fn, params, trusted=trusted)
        return fn

    return deco


def unregister_behavior(name: str) -> None:
    """Remove a registered behavior (for tests and interactive sessions)."""
    _load_builtins()
    _REGISTRY.pop(name, None)


def registered_behaviors() -> dict[str, BehaviorEntry]:
    _load_builtins()
    return dict(_REGISTRY)


def get_behavior(name: str) -> BehaviorEntry:
    _load_builtins()
    try:
        return _REGISTRY[name]
    except KeyError:
        known = ", ".join(sorted(_REGISTRY))
        raise ValueError(f"unknown behavior {name!r}; registered: {known}") from None


def validate_behavior_params(name: str, params: Any) -> dict[str, Any]:
    """Validate one ``behaviors.<name>`` block; returns it with defaults filled in."""
    entry = get_behavior(name)
    if params is None:
        params = {}
    return entry.params.model_validate(params).model_dump()


def _load_builtins() -> None:
    """Import the built-in behaviors' modules once, before any look into the registry,
    so that they come first in it, as when they were defined here."""
    if not _LOADED:
        _LOADED.append(True)
        for module in BUILTIN_BEHAVIORS:
            importlib.import_module(module)


_LOADED: list[bool] = []
