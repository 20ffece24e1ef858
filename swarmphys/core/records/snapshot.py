"""What a picture of the swarm shows at one step, read from a running
:class:`~swarmphys.core.simulation.Simulation` or from a saved trajectory file
(:meth:`swarmphys.core.records.trajectory.Trajectory.snapshot`).

Both sources give equal :class:`Snapshot` values for the same step, so a
recording of a run and ``swarmphys render`` of its trajectory draw the same
pixels. Nothing here imports pygame; nothing here changes the simulation.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from .events import CATEGORIES

FLASH_STEPS = 5
"""A collision is flashed in the frames of this many steps, starting at its own."""

TRAIL_STEPS = 150
"""A trail shows a robot's centre over this many past steps."""


@dataclass(frozen=True)
class Snapshot:
    """The drawable state after ``step`` control steps (step 0: the start).

    positions: (N, 2) robot centres, m; NaN for robots no longer in the world.
    status: (N,) :class:`~swarmphys.core.swarm.status.Status` codes.
    leader: (2,) the leader the swarm steered by in this step, m; NaN when none.
    readings: (N, rays) float32 lidar readings of this step, m from the robot's
        surface; inf for no hit (and for robots that did not scan).
    collision_counts: collision events so far, per category of
        :data:`~swarmphys.core.records.events.CATEGORIES`.
    flashes: (K, 3) x, y (m) and age (steps, 0 = this step) of the collision
        events of the last :data:`FLASH_STEPS` steps.
    obstacles: (M, 3) x, y (m) and angle (rad) of each moving or pushable obstacle, in
        the order of the obstacles list (none without them).
    headings: (N,) robot headings, rad (NaN once removed), when they matter: a
        steered drive (``robots.drive`` unicycle or differential, drawn as a line to
        the rim) or a lidar that turns with the robots (``robots.lidar.frame: robot``,
        the rays are drawn from them); else None.
    """

    step: int
    time: float
    positions: np.ndarray
    status: np.ndarray
    leader: np.ndarray
    readings: np.ndarray
    collision_counts: tuple[int, ...]
    flashes: np.ndarray
    obstacles: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    headings: np.ndarray | None = None


def from_simulation(sim) -> Snapshot:
    """The current state of ``sim`` (read only)."""
    events = sim.collisions.events
    recent = []
    for e in reversed(events):  # events are appended in step order
        if e.step <= sim.steps - FLASH_STEPS:
            break
        recent.append((e.x, e.y, float(sim.steps - e.step)))
    counts = sim.collisions.counts()
    leader = sim.leader_position
    return Snapshot(
        step=sim.steps, time=sim.steps * sim.scenario.dt,
        positions=np.array(sim.positions, dtype=float), status=np.array(sim.status),
        leader=np.full(2, np.nan) if leader is None else np.array(leader, dtype=float),
        readings=np.asarray(sim.readings, dtype=np.float32),
        collision_counts=tuple(counts[c]["events"] for c in CATEGORIES),
        flashes=np.array(recent[::-1], dtype=float).reshape(-1, 3),
        obstacles=sim.world.obstacle_poses(),
        headings=np.array(sim.world.headings(), dtype=float)
        if sim.world.steered or any(lidar.robot_frame for lidar in sim.lidars) else None)


class Trail:
    """The robots' recent centres, one row per step (push every step, not every frame,
    so a trail looks the same at any drawing rate)."""

    def __init__(self, steps: int = TRAIL_STEPS) -> None:
        self._rows: deque[np.ndarray] = deque(maxlen=steps)

    def push(self, positions: np.ndarray) -> None:
        self._rows.append(np.array(positions, dtype=float))

    def clear(self) -> None:
        self._rows.clear()

    def points(self) -> np.ndarray:
        """(K, N, 2) centres, oldest first; NaN where a robot was not in the world."""
        if not self._rows:
            return np.empty((0, 0, 2))
        return np.stack(self._rows)


def frame_steps(steps: int, every: int) -> list[int]:
    """Steps a recording of a ``steps``-step run draws: step 0, every ``every``-th step,
    and the last step (so the end is always shown). 30 steps at every 3: 11 frames."""
    out = list(range(0, steps + 1, every))
    if out[-1] != steps:
        out.append(steps)
    return out
