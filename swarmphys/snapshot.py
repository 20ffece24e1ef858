"""What a picture of the swarm shows at one step, read from a running
:class:`~swarmphys.simulation.Simulation` or from a saved trajectory file.

Both sources give equal :class:`Snapshot` values for the same step, so a
recording of a run and ``swarmphys render`` of its trajectory draw the same
pixels. Nothing here imports pygame; nothing here changes the simulation.
"""

from __future__ import annotations

import json
import os
import zipfile
from collections import deque
from dataclasses import dataclass

import numpy as np

from .errors import ScenarioError, UsageError
from .events import CATEGORIES
from .loading import scenario_from_data
from .scenario import Scenario
from .simulation import Simulation, Status

FLASH_STEPS = 5
"""A collision is flashed in the frames of this many steps, starting at its own."""

TRAIL_STEPS = 150
"""A trail shows a robot's centre over this many past steps."""


@dataclass(frozen=True)
class Snapshot:
    """The drawable state after ``step`` control steps (step 0: the start).

    positions: (N, 2) robot centres, m; NaN for robots no longer in the world.
    status: (N,) :class:`~swarmphys.simulation.Status` codes.
    leader: (2,) the leader the swarm steered by in this step, m; NaN when none.
    readings: (N, rays) float32 lidar readings of this step, m from the robot's
        surface; inf for no hit (and for robots that did not scan).
    collision_counts: collision events so far, per category of
        :data:`~swarmphys.events.CATEGORIES`.
    flashes: (K, 3) x, y (m) and age (steps, 0 = this step) of the collision
        events of the last :data:`FLASH_STEPS` steps.
    """

    step: int
    time: float
    positions: np.ndarray
    status: np.ndarray
    leader: np.ndarray
    readings: np.ndarray
    collision_counts: tuple[int, ...]
    flashes: np.ndarray


def from_simulation(sim: Simulation) -> Snapshot:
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
        flashes=np.array(recent[::-1], dtype=float).reshape(-1, 3))


class Trajectory:
    """A trajectory file written by :func:`swarmphys.report.write_trajectory`.

    Files written before ``leader``, ``readings``, ``collisions`` were saved
    still load: they draw without leader marker, rays and flashes.
    """

    def __init__(self, path: str | os.PathLike) -> None:
        path = os.fspath(path)
        try:
            with np.load(path, allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
        except FileNotFoundError:
            raise UsageError(f"{path}: no such file") from None
        except (OSError, ValueError, zipfile.BadZipFile, EOFError) as e:
            raise UsageError(f"{path}: not a swarmphys trajectory (.npz) file: {e}") from None
        missing = [k for k in ("positions", "status", "scenario") if k not in data]
        if missing:
            raise UsageError(f"{path}: not a swarmphys trajectory: missing {', '.join(missing)}")
        self.path = path
        self.scenario: Scenario = _stored_scenario(path, data["scenario"])
        self.positions = data["positions"]
        self.status = data["status"]
        steps_1, n = _check_arrays(path, data, self.scenario)
        rays = self.scenario.robots.lidar.rays
        self.leader = data.get("leader", np.full((steps_1, 2), np.nan))
        self.readings = data.get("readings", np.full((steps_1, n, rays), np.inf, np.float32))
        self.collisions = data.get("collisions", np.empty((0, 4)))
        self.end_reason = str(data.get("end_reason", ""))
        self._event_steps = self.collisions[:, 0]
        self._event_cats = self.collisions[:, 1].astype(int)

    @property
    def steps(self) -> int:
        """Control steps in the file (its last snapshot is this step)."""
        return len(self.positions) - 1

    def snapshot(self, k: int) -> Snapshot:
        upto = np.searchsorted(self._event_steps, k, side="right")
        since = np.searchsorted(self._event_steps, k - FLASH_STEPS, side="right")
        recent = self.collisions[since:upto]
        counts = np.bincount(self._event_cats[:upto], minlength=len(CATEGORIES))
        return Snapshot(
            step=k, time=k * self.scenario.dt, positions=self.positions[k],
            status=self.status[k], leader=self.leader[k], readings=self.readings[k],
            collision_counts=tuple(int(c) for c in counts),
            flashes=np.column_stack([recent[:, 2], recent[:, 3], k - recent[:, 0]]))


def _stored_scenario(path: str, stored: np.ndarray) -> Scenario:
    if stored.shape != () or stored.dtype.kind != "U":
        raise UsageError(f"{path}: scenario: expected the scenario's JSON text, found an array "
                         f"of {stored.dtype} and shape {stored.shape}")
    try:
        data = json.loads(str(stored))
    except ValueError as e:
        raise UsageError(f"{path}: scenario: not JSON ({e})") from None
    try:
        return scenario_from_data(data, file=path)
    except ScenarioError as e:
        raise ScenarioError(f"the stored scenario is not valid: {e.message}", file=path,
                            key=e.key) from None


def _check_arrays(path: str, data: dict, scenario: Scenario) -> tuple[int, int]:
    """Refuse arrays whose shapes, lengths, types or codes do not fit together (a file
    not written by :func:`swarmphys.report.write_trajectory`, or edited); returns
    (snapshots, robots)."""

    def bad(name: str, expected: str) -> UsageError:
        a = data[name]
        return UsageError(f"{path}: {name}: expected {expected}, found {a.dtype} of shape "
                          f"{a.shape}")

    pos, status = data["positions"], data["status"]
    if pos.ndim != 3 or pos.shape[0] < 1 or pos.shape[2] != 2 or pos.dtype.kind != "f":
        raise bad("positions", "floats of shape (steps + 1, robots, 2)")
    steps_1, n = pos.shape[:2]
    if np.isinf(pos).any():
        raise UsageError(f"{path}: positions: infinite values (NaN marks a robot no longer "
                         "in the world)")
    if status.shape != (steps_1, n) or status.dtype.kind not in "iu":
        raise bad("status", f"integers of shape {(steps_1, n)}, one per robot per snapshot "
                            "of positions")
    codes = {int(c) for c in Status}
    unknown = sorted(set(np.unique(status).tolist()) - codes)
    if unknown:
        raise UsageError(f"{path}: status: codes {unknown} are not robot states "
                         f"{sorted(codes)}")
    shapes = {"leader": ((steps_1, 2), "f"),
              "readings": ((steps_1, n, scenario.robots.lidar.rays), "f")}
    for name, (shape, kind) in shapes.items():
        if name in data and (data[name].shape != shape or data[name].dtype.kind != kind):
            raise bad(name, f"floats of shape {shape}")
    if "collisions" in data:
        c = data["collisions"]
        if c.ndim != 2 or c.shape[1] != 4 or c.dtype.kind != "f":
            raise bad("collisions", "floats of shape (events, 4): step, category, x, y")
        steps, cats = c[:, 0], c[:, 1]
        if not (np.all((steps >= 0) & (steps < steps_1)) and np.all(np.diff(steps) >= 0)):
            raise UsageError(f"{path}: collisions: steps must be in 0..{steps_1 - 1}, "
                             "in order")
        if not np.all((cats >= 0) & (cats < len(CATEGORIES)) & (cats == np.floor(cats))):
            raise UsageError(f"{path}: collisions: categories must be 0..{len(CATEGORIES) - 1}")
    return steps_1, n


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
