"""The drive registry: which ``robots.drive.type`` values a scenario may name beyond
the built-in ``holonomic``, ``unicycle`` and ``differential``.

A drive is one module (docs/guide/extending.md): its ``robots.drive`` model, a
:class:`DriveSpec` subclass, and its class, a
:class:`~swarmphys.core.physics.drive.SteeredDrive` that turns the behaviors' velocity into a
forward speed and a turning rate, registered together with :func:`register_drive`.
The scenario validates ``robots.drive`` against this registry
(:meth:`swarmphys.spec.robots.Robots._registered_drive`), ``swarmphys schema``
lists the drives, and the hash covers them (they are part of the resolved data).
"""

from __future__ import annotations

from collections.abc import Callable

from pydantic import BaseModel, ConfigDict

from .registry import Entry, Registry

BUILTIN_TYPES = ("holonomic", "unicycle", "differential")
"""The drives of ``spec/robots.py``'s ``Drive`` union, stepped by compiled code."""

BUILTIN_DRIVES: tuple[str, ...] = ()
"""Modules of registered drives shipped with swarmphys, imported on the first look into
the registry (none yet: the three built-in types are the union's)."""


class DriveSpec(BaseModel):
    """The ``robots.drive`` mapping of a registered drive; subclass it to add the
    drive's own parameters. ``type`` is the name it is registered under."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False,
                              use_attribute_docstrings=True)
    type: str


DRIVES = Registry("drive", DriveSpec, BUILTIN_DRIVES)
"""Every registered drive (:class:`~swarmphys.spec.registry.Entry`: its class is a
:class:`~swarmphys.core.physics.drive.SteeredDrive`)."""


def register_drive(name: str, params: type[DriveSpec] = DriveSpec
                   ) -> Callable[[type], type]:
    """Register a drive under the ``robots.drive.type`` scenarios give it (a decorator).

    The decorated class implements :class:`~swarmphys.core.physics.drive.SteeredDrive`: built
    once per group whose ``robots.drive.type`` is ``name``, with the validated mapping,
    it turns each step's target velocities into (v, ω) for the world to follow along
    the robots' headings, as a unicycle's are.

    Args:
        name: the value of ``robots.drive.type``.
        params: the mapping's model: :class:`DriveSpec` or a subclass of it.

    Returns:
        A decorator that registers the class and returns it unchanged.

    Raises:
        SwarmphysError: ``name`` is already registered or is a built-in type.
    """
    return DRIVES.decorator(name, params, BUILTIN_TYPES.__contains__)


def unregister_drive(name: str) -> None:
    """Remove a registered drive (for tests and interactive sessions)."""
    DRIVES.remove(name)


def registered_drives() -> dict[str, Entry]:
    """``type`` → entry of every registered drive (the built-in three apart)."""
    return DRIVES.entries()
