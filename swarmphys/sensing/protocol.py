"""The ``Sensor`` protocol: what one module implements to add a sensor.

A sensor is one module with four parts (docs/guide/extending.md):

1. its scenario model, a :class:`~swarmphys.spec.sensors.SensorParams` subclass: the
   ``robots.<name>`` section of each group that has the sensor;
2. its scan, :meth:`Sensor.scan`: array-at-a-time over the group's scanning robots,
   from the :class:`Swarm` (numpy, or pymunk queries on ``swarm.world``);
3. its observation fields, :attr:`Sensor.fields`: the arrays its scan returns, which
   :func:`swarmphys.sensing.observe.observe` puts into the step's
   :class:`~swarmphys.sensing.observations.Observations` (``obs.<field>``);
4. its drawing, :meth:`Sensor.draw`, which the viewer calls with a :class:`Canvas` in
   world coordinates (the core never imports pygame: the viewer hands the canvas in).

It is registered with :func:`swarmphys.register_sensor`, whose signature is
:func:`swarmphys.register_behavior`'s.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, Protocol

import numpy as np

if TYPE_CHECKING:  # a sensor reads the world it is handed; the core builds it
    from ..core.physics.world import World
    from ..spec.scenario import Robots, Scenario

Color = tuple[int, int, int]


@dataclass(frozen=True)
class Swarm:
    """The whole swarm as a sensor sees it at one step (read only).

    positions: (N, 2) every robot's centre, m (NaN for a robot no longer in the world).
    members: (M,) ids of the active robots, ascending (those that scan and emit).
    headings: (N,) every robot's heading, rad from +x; None when nobody asked for it.
    world: the pymunk world, for queries; None when drawn from a saved trajectory.
    """

    positions: np.ndarray
    members: np.ndarray
    headings: np.ndarray | None = None
    world: World | None = None


class Canvas(Protocol):
    """What a sensor draws on, in metres and world coordinates (y up); the viewer
    implements it on its pygame surface (:class:`swarmphys.viz.draw.SurfaceCanvas`)."""

    def lines(self, starts: np.ndarray, ends: np.ndarray, color: Color,
              width: int = 1) -> None:
        """One segment from each row of ``starts`` (K, 2) to the same row of ``ends``."""

    def circles(self, centers: np.ndarray, radius: float, color: Color,
                width: int = 1) -> None:
        """A circle of ``radius`` m around each row of ``centers`` (K, 2) (0: filled)."""


class Sensor:
    """Base of every sensor; subclass it and register it with
    :func:`swarmphys.register_sensor`.

    One instance per group that has the sensor, built before the run with its
    validated section (``params``), its group's ``robots`` block and the scenario.
    """

    name: ClassVar[str] = ""
    """The section name it is registered under (set by ``register_sensor``)."""
    fields: ClassVar[tuple[str, ...]] = ()
    """The observation fields :meth:`scan` returns, each (M, ...) with one row per
    scanning robot; their names must differ from :class:`Observations`' own and from
    every other sensor's."""
    needs_headings: ClassVar[bool] = False
    """The scan reads :attr:`Swarm.headings` (so the step reads them from the world)."""

    def __init__(self, params: Any, robots: Robots, scenario: Scenario) -> None:
        self.params = params
        self.robots = robots
        self.scenario = scenario

    def scan(self, swarm: Swarm, idx: np.ndarray) -> dict[str, np.ndarray]:
        """The fields of robots ``idx`` (M,) (active robots of this group, ascending):
        field name → an array with M rows. Called once per step, after the leader
        estimate and the lidar, before the behaviors (on the general and the small-swarm
        step; the compiled whole run calls no sensor)."""
        raise NotImplementedError

    def draw(self, canvas: Canvas, swarm: Swarm, idx: np.ndarray) -> None:
        """Draw what robots ``idx`` sense (default: nothing). ``swarm.world`` is None
        when the picture comes from a saved trajectory, so a drawing computes from
        positions and headings (or draws nothing)."""
