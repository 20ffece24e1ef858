"""The sensor registry: which ``robots.<name>`` sections a scenario may have.

A sensor is one module (docs/guide/extending.md): its section's pydantic model, a
:class:`SensorParams` subclass, and its class, a
:class:`~swarmphys.sensing.protocol.Sensor`, registered together with
:func:`register_sensor`. The scenario validates each group's sections against this
registry (:meth:`swarmphys.spec.robots.Robots._sensor_sections`), ``swarmphys
schema`` lists them, the hash covers them (they are part of the resolved data), and
a mistyped name gets a "did you mean".

The registry lives in ``spec/`` because validation asks it; the sensors' code lives
in ``sensing/``, a layer above. The built-in sensors are therefore found as plugins
are: :data:`BUILTIN_SENSORS` names their modules, imported on the first look into the
registry (``tests/test_layers.py`` checks each one is a ``sensing`` module).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from pydantic import BaseModel, ConfigDict

from ..errors import SwarmphysError
from .registry import Entry, Registry, prefixed_errors

BUILTIN_SENSORS = ("swarmphys.sensing.range_bearing",)
"""The built-in sensors' modules; each registers itself when imported (its
registration line is its ``@register_sensor``)."""

RESERVED: set[str] = set()
"""Names a sensor cannot take: the keys and attributes ``robots`` already has (the
scenario fills it in, :func:`reserve`). The lidar is one of them: it is the paper's and
keeps its section, default and hash; :mod:`swarmphys.sensing.observe` reads it."""


def reserve(model: type[BaseModel]) -> None:
    """Reserve the fields and attributes of ``model`` (the ``robots`` block)."""
    RESERVED.update(model.model_fields, (a for a in dir(model) if not a.startswith("_")))


class SensorParams(BaseModel):
    """Parameters of a sensor's ``robots.<name>`` section; subclass it to add a
    sensor's own. Frozen, unknown keys and non-finite numbers refused, a field's
    attribute docstring becomes its description in ``swarmphys schema``."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False,
                              use_attribute_docstrings=True)


SENSORS = Registry("sensor", SensorParams, BUILTIN_SENSORS)
"""Every registered sensor (:class:`~swarmphys.spec.registry.Entry`: its class is a
:class:`~swarmphys.sensing.protocol.Sensor`)."""


def register_sensor(name: str, params: type[SensorParams] = SensorParams
                    ) -> Callable[[type], type]:
    """Register a sensor under the section name scenarios give it (a decorator).

    The decorated class implements :class:`~swarmphys.sensing.protocol.Sensor`: it is
    built once per group whose ``robots`` mapping has a ``name:`` section, with that
    section validated into ``params``, and scans every step of the general and the
    small-swarm step (the compiled paths scan none, so a run with a sensor is outside
    their model and takes the general step: docs/guide/extending.md). A group without
    the section has no such sensor (and its scenario's hash is as before the sensor
    existed).

    Args:
        name: the key under ``robots`` (each group's own) in a scenario file.
        params: the section's model: :class:`SensorParams` or a subclass of it.

    Returns:
        A decorator that registers the class and returns it unchanged.

    Raises:
        SwarmphysError: ``name`` is already registered, is a key ``robots`` already
            has, or is not a Python identifier.

    Examples:
        ```python
        class BumperParams(SensorParams):
            reach: float = 0.02

        @register_sensor("bumper", BumperParams)
        class Bumper(Sensor):
            fields = ("bumped",)
            def scan(self, swarm, idx):
                ...
        ```

        and then ``robots: {bumper: {reach: 0.01}}`` in a scenario.
    """
    if not name.isidentifier():
        raise SwarmphysError(f"sensor name {name!r} must be an identifier (a YAML key "
                             f"and an attribute name)")
    return SENSORS.decorator(name, params, RESERVED.__contains__)


def unregister_sensor(name: str) -> None:
    """Remove a registered sensor (for tests and interactive sessions)."""
    SENSORS.remove(name)


def registered_sensors() -> dict[str, Entry]:
    """Name → entry of every registered sensor, the built-ins included."""
    return SENSORS.entries()


def validate_sections(extra: dict[str, Any]) -> list[dict[str, Any]]:
    """Validate a ``robots`` mapping's keys beyond its fields in place (each registered
    sensor's section becomes its params model); the problems as pydantic error details,
    an unknown key as ``extra_forbidden`` (the loader adds the "did you mean")."""
    from pydantic import ValidationError

    if not extra:
        return []
    known = registered_sensors()
    problems = []
    for key, value in list(extra.items()):
        entry = known.get(key)
        if entry is None:
            problems.append({"type": "extra_forbidden", "loc": (key,), "input": value})
            continue
        if isinstance(value, entry.params):
            continue
        try:
            extra[key] = entry.params.model_validate({} if value is None else value)
        except ValidationError as e:
            problems += prefixed_errors(e, key)
    return problems
