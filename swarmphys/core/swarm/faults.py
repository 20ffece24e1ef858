"""Faults (scenario ``faults:``): what goes wrong with which robot, and when.

The paper's case for a virtual leader is fault tolerance; this module makes
the faults it argues about happen on schedule. A fault fires at a fixed
``step`` (at the start of control step ``step + 1``) or, with
``probability: p``, the first step a draw from the run's seeded fault
generator falls below p. Kinds:

- ``fail``: the robot stops and stays in the world as a static obstacle.
- ``vanish``: the robot leaves the world.
- ``leader_loss``: the leader robot fails (``leader: {type: robot, id: K}``:
  robot K; virtual leader: the active robot closest to it).
- ``lidar_off``: every reading of its lidar is none from then on.
- ``lidar_degrade``: extra Gaussian noise and dropout on its readings.
- ``motor_weak``: its actuator force limit is scaled by ``factor``.

The first three take the robot out of the swarm (status FAILED); the others
leave it active. Only active robots are hit: a fault that comes due for a
robot that has already arrived, crashed or failed does not fire.

:class:`FaultInjector` decides what fires, applies the world and sensor
side and the status change; the simulation keeps the records.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ...sensing.lidar import perturb
from ...spec.scenario import LeaderLossFault, RobotLeader, Scenario
from .leader import LeaderEstimator
from .status import ACTIVE, Status

if TYPE_CHECKING:
    from ..physics.bodies import World

LEAVES_SWARM = frozenset({"fail", "vanish", "leader_loss"})
"""Fault kinds after which the robot no longer belongs to the swarm (FAILED)."""

_PARAMS = ("noise", "dropout", "factor")


class FaultInjector:
    """The pending faults of one run and the per-robot sensor state they leave.

    lidar_off: (N,) bool, the robot's lidar reads nothing.
    extra_noise: (N,) extra reading noise σ, m. extra_dropout: (N,) extra loss probability.
    """

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        faults = list(scenario.faults)
        # file order within a step: a stable sort by step
        self._scheduled = sorted((f for f in faults if f.step is not None), key=lambda f: f.step)
        self._next = 0
        self._chance = [f for f in faults if f.probability is not None]
        n = scenario.robot_count
        self._range = np.repeat([g.lidar.range for g in scenario.groups],
                                [g.count for g in scenario.groups])
        self.lidar_off = np.zeros(n, dtype=bool)
        self.extra_noise = np.zeros(n)
        self.extra_dropout = np.zeros(n)
        self._lidar_faults = False

    @property
    def pending(self) -> bool:
        """Some fault may still fire."""
        return self._next < len(self._scheduled) or bool(self._chance)

    def due(self, steps: int, active: np.ndarray, rng: np.random.Generator) -> list:
        """The faults that come due before step ``steps + 1``, scheduled ones first.

        Draws one number per pending probabilistic fault whose robot is still
        active (nothing when there are none, so fault-free runs consume nothing).
        """
        out = []
        while self._next < len(self._scheduled) and self._scheduled[self._next].step <= steps:
            out.append(self._scheduled[self._next])
            self._next += 1
        if self._chance:
            self._chance = [f for f in self._chance
                            if isinstance(f, LeaderLossFault) or active[f.robot]]
        if self._chance:
            u = rng.random(len(self._chance))
            fire = u < np.array([f.probability for f in self._chance])
            out.extend(f for f, hit in zip(self._chance, fire) if hit)
            self._chance = [f for f, hit in zip(self._chance, fire) if not hit]
        return out

    def fire(self, steps: int, world: World, status: np.ndarray, leader: LeaderEstimator,
             rng: np.random.Generator) -> list[dict[str, Any]]:
        """Fire the faults due before step ``steps + 1``: apply each to the world and
        the sensors, mark the robots that leave the swarm FAILED in ``status``
        (in place); returns the records of the faults that fired."""
        if not self.pending:
            return []
        active = status == ACTIVE
        due = self.due(steps, active, rng)
        if not due:
            return []
        pos = world.positions().copy()
        fired = []
        for f in due:
            robot = self.target(f, pos, status == ACTIVE, leader)
            if robot is None:
                continue
            fired.append(self.apply(f, robot, world, steps, pos[robot]))
            if f.kind in LEAVES_SWARM:
                status[robot] = Status.FAILED
        return fired

    def target(self, fault, positions: np.ndarray, active: np.ndarray,
               leader: LeaderEstimator) -> int | None:
        """The robot ``fault`` hits now, or None when it cannot fire (robot not active);
        ``leader_loss`` of a virtual leader hits the active robot closest to it."""
        if isinstance(fault, LeaderLossFault):
            spec = self.scenario.leader
            if isinstance(spec, RobotLeader):
                return spec.id if active[spec.id] else None
            centre = leader.global_leader(positions, active)
            if centre is None:
                return None
            idx = np.flatnonzero(active)
            d = np.hypot(*(positions[idx] - centre).T)
            return int(idx[np.argmin(d)])
        return fault.robot if active[fault.robot] else None

    def apply(self, fault, robot: int, world: World, step: int,
              position: np.ndarray) -> dict[str, Any]:
        """Do what ``fault`` does to ``robot`` in the world and its sensors;
        return the record for the report and the events output."""
        kind = fault.kind
        apply_to_world(kind, robot, world, getattr(fault, "factor", 1.0))
        if kind == "lidar_off":
            self.lidar_off[robot] = True
            self._lidar_faults = True
        elif kind == "lidar_degrade":
            self._lidar_faults = True
            self.extra_noise[robot] = np.hypot(self.extra_noise[robot], fault.noise)
            self.extra_dropout[robot] = 1 - (1 - self.extra_dropout[robot]) * (1 - fault.dropout)
        rec: dict[str, Any] = {"step": step, "robot": int(robot), "kind": kind,
                               "x": float(position[0]), "y": float(position[1])}
        for p in _PARAMS:
            if hasattr(fault, p):
                rec[p] = getattr(fault, p)
        rec["trigger"] = "step" if fault.step is not None else "probability"
        return rec

    def degrade(self, idx: np.ndarray, readings: np.ndarray,
                rng: np.random.Generator) -> np.ndarray:
        """Readings (len(idx), R) of robots ``idx`` after lidar faults.

        Extra noise and dropout are drawn from ``rng`` only for degraded robots,
        and applied as ``robots.lidar``'s own (:func:`swarmphys.sensing.lidar.perturb`);
        ``idx`` are robots of one group (one lidar range).
        """
        if not self._lidar_faults:
            return readings
        off = self.lidar_off[idx]
        sigma = self.extra_noise[idx]
        drop = self.extra_dropout[idx]
        if not (off.any() or sigma.any() or drop.any()):
            return readings
        out = readings.copy()
        reach = self._range[idx[0]] if len(idx) else 0.0
        rows = np.flatnonzero((sigma > 0) & ~off)
        if len(rows):
            out[rows] = perturb(out[rows], sigma[rows, None], 0.0, reach, rng)
        rows = np.flatnonzero((drop > 0) & ~off)
        if len(rows):
            out[rows] = perturb(out[rows], 0.0, drop[rows, None], reach, rng)
        out[off] = np.inf
        return out


def apply_to_world(kind: str, robot: int, world: World, factor: float = 1.0) -> None:
    """What a fault of ``kind`` does to ``robot`` in the physical world: ``fail`` and
    ``leader_loss`` make it a static obstacle, ``vanish`` takes it out, ``motor_weak``
    scales its actuator's force limit by ``factor``; the lidar faults change nothing
    there. Shared with the bare-engine twin of ``swarmphys bench``."""
    if kind in ("fail", "leader_loss"):
        world.stop_actuating(robot)
    elif kind == "vanish":
        world._take_out(robot)   # World.remove refuses a Simulation's world
    elif kind == "motor_weak":
        world.set_max_force(robot, factor * world.max_force_of(robot))
    elif kind not in ("lidar_off", "lidar_degrade"):  # pragma: no cover - no other kind
        raise ValueError(f"unknown fault kind {kind!r}")


def fault_row(rec: dict[str, Any]) -> dict[str, Any]:
    """A fired fault as a row of the events CSV: category ``fault``, the kind in
    ``other``, the robot's position in x, y; the collision-only columns empty."""
    return {"step": rec["step"], "category": "fault", "robot": rec["robot"],
            "other": rec["kind"], "x": rec["x"], "y": rec["y"], "normal_speed": "",
            "impulse": "", "episode": "", "crash": ""}
