"""The step's observations, built in one place: :func:`observe`.

The general step, the small-swarm step and the learning environments all build a
group's :class:`~swarmphys.sensing.observations.Observations` here: the lidar's readings
(with the scenario's noise, dropout and faults, through the simulation's ``sense``),
its angles, frame and range, the leader and goal fields the caller has estimated, and
the fields of every registered sensor the group has (:mod:`swarmphys.sensing.protocol`).
"""

from __future__ import annotations

from dataclasses import fields
from typing import TYPE_CHECKING

import numpy as np

from ..errors import SimulationError, SwarmphysError
from ..spec.sensors import registered_sensors
from .observations import Observations
from .protocol import Sensor, Swarm

if TYPE_CHECKING:
    from ..spec.scenario import Scenario


def build_sensors(scenario: Scenario) -> list[tuple[Sensor, ...]]:
    """Each group's registered sensors (the lidar apart), in the order its ``robots``
    block gives their sections; an empty tuple for a group with none."""
    out: list[tuple[Sensor, ...]] = []
    known = None
    for g in scenario.groups:
        sections = g.sensors
        if not sections:
            out.append(())
            continue
        known = known or registered_sensors()
        group = tuple(known[name].cls(params, g, scenario) for name, params in sections.items())
        taken = {f.name for f in fields(Observations)}
        for sensor in group:
            clash = taken.intersection(sensor.fields)
            if clash:
                raise SwarmphysError(f"sensor {sensor.name!r}: its field {min(clash)!r} is "
                                     f"already an observation field; rename it")
            taken.update(sensor.fields)
        out.append(group)
    return out


def observe(sim, idx: np.ndarray, group: int, positions: np.ndarray,
            velocities: np.ndarray, leader: np.ndarray, has_leader: np.ndarray,
            ref_distance: np.ndarray, target: np.ndarray, *, goals: np.ndarray | None = None,
            headings: np.ndarray | None = None, swarm: tuple | None = None,
            readings: np.ndarray | None = None) -> Observations:
    """The observations of robots ``idx`` (M,) of group ``group`` of simulation ``sim``.

    ``positions``, ``velocities``, ``leader``, ``has_leader`` and ``ref_distance`` are
    those robots' rows (M, ...); ``target`` the group's (2,) target and ``goals`` its
    robots' own goals (waypoints) or None. ``headings`` (M,), rad, is what
    ``obs.headings`` holds when the lidar is in the world frame (an environment that
    observes headings); a robot-frame lidar's own headings always win. ``swarm``:
    (every robot's positions (N, 2), the active robots' ids), which the group's
    registered sensors scan. ``readings`` (M, rays), m: the lidar's, when the caller
    has cast them already (the small step's compiled scan); else they are sensed here.
    """
    lidar = sim.lidars[group]
    lidar_headings = sim.lidar_headings(idx, group)
    if readings is None:
        readings = sim.sense(idx, positions, lidar_headings, group)
    sensors = sim.sensors[group]
    extra = scan(sensors, sim, idx, swarm) if sensors else None
    return Observations(
        positions=positions, velocities=velocities, readings=readings,
        ray_angles=lidar.angles, leader=leader, has_leader=has_leader, target=target,
        ref_distance=ref_distance, goals=goals,
        headings=headings if lidar_headings is None else lidar_headings,
        lidar_range=lidar.spec.range, extra=extra)


def scan(sensors: tuple[Sensor, ...], sim, idx: np.ndarray, swarm: tuple | None
         ) -> dict[str, np.ndarray]:
    """Every field of ``sensors`` for robots ``idx``; a field missing, unexpected or
    without one row per robot stops the run with a SimulationError naming the sensor."""
    world = sim.world
    positions, members = swarm if swarm is not None else (world.positions(), idx)
    headings = world.headings() if any(s.needs_headings for s in sensors) else None
    view = Swarm(positions=positions, members=members, headings=headings, world=world)
    out: dict[str, np.ndarray] = {}
    for s in sensors:
        values = s.scan(view, idx)
        if not isinstance(values, dict) or set(values) != set(s.fields):
            got = sorted(values) if isinstance(values, dict) else type(values).__name__
            raise SimulationError(f"sensor {s.name!r}: scan returned {got}; expected the "
                                  f"fields {sorted(s.fields)}")
        for name, a in values.items():
            a = np.asarray(a)
            if a.ndim == 0 or len(a) != len(idx):
                raise SimulationError(f"sensor {s.name!r}: field {name!r} has shape "
                                      f"{a.shape}; expected {len(idx)} rows, one per robot")
            out[name] = a
    return out
