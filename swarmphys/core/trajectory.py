"""The trajectory file of a run: recorded step by step (:class:`TrajectoryRecorder`,
``Simulation(record_trajectory=True)``), written (:func:`write_trajectory`,
``swarmphys run --trajectory``) and read back (:class:`Trajectory`,
``swarmphys render``).

File format (``.npz``): ``positions`` (steps+1, N, 2) m (NaN once removed),
``status`` (steps+1, N) :class:`~swarmphys.core.status.Status` codes, ``dt``,
``radius`` and ``scenario`` (JSON); for drawing the run again also ``leader``
(steps+1, 2) m (NaN: no leader), ``readings`` (steps+1, N, rays) float32 m
(inf: no hit), ``collisions`` (events, 4): step, category index into
:data:`~swarmphys.core.events.CATEGORIES`, x, y (m) of each collision event,
``end_reason`` ("" while running), and, when the headings matter (a steered
``robots.drive``, or ``robots.lidar.frame: robot``), ``headings`` (steps+1, N)
rad (NaN once removed).
"""

from __future__ import annotations

import json
import os
import zipfile

import numpy as np

from ..errors import ScenarioError, UsageError
from ..spec.loading import scenario_from_data
from ..spec.scenario import Scenario
from .events import CATEGORIES
from .snapshot import FLASH_STEPS, Snapshot
from .status import Status


class TrajectoryRecorder:
    """Observer of a :class:`~swarmphys.core.simulation.Simulation`: keeps, at step 0 and
    after every step, each robot's position and status, the leader the swarm
    steered by and the lidar readings (float32), and the robots' headings when they
    matter (a steered drive, or a lidar in the robots' frame). Costs about
    (16 + 1 + 4 · rays) bytes per robot per step (8 more for headings)."""

    phases = ("reset", "end")

    def __init__(self) -> None:
        self.positions: list[np.ndarray] = []
        self.status: list[np.ndarray] = []
        self.leader: list[np.ndarray] = []
        self.readings: list[np.ndarray] = []
        self.obstacles: list[np.ndarray] = []
        """Poses of moving and pushable obstacles (:meth:`World.obstacle_poses
        <swarmphys.core.world.World.obstacle_poses>`); empty without them."""
        self.headings: list[np.ndarray] = []

    def on_phase(self, sim, phase: str) -> None:
        if phase == "reset":
            for rows in (self.positions, self.status, self.leader, self.readings,
                         self.obstacles, self.headings):
                rows.clear()
        elif len(self.positions) > sim.steps:
            return  # the step ended before its physics: nothing moved
        self.positions.append(sim.positions.copy())
        self.status.append(sim.status.copy())
        lp = sim.leader_position
        self.leader.append(np.full(2, np.nan) if lp is None
                           else np.asarray(lp, dtype=float).copy())
        self.readings.append(sim.readings.astype(np.float32))
        if sim.world.movers or sim.world.pushed:
            self.obstacles.append(sim.world.obstacle_poses())
        if sim.world.steered or any(lidar.robot_frame for lidar in sim.lidars):
            self.headings.append(np.array(sim.world.headings(), dtype=float))

    def arrays(self) -> dict[str, np.ndarray]:
        """The recorded rows stacked: positions, status, leader, readings, and headings
        and obstacles when they were recorded."""
        out = {"positions": np.stack(self.positions), "status": np.stack(self.status),
               "leader": np.stack(self.leader), "readings": np.stack(self.readings)}
        if self.headings:
            out["headings"] = np.stack(self.headings)
        if self.obstacles:
            out["obstacles"] = np.stack(self.obstacles)
        return out


def write_trajectory(sim, path: str | os.PathLike, what: str | None = None) -> None:
    """Write the trajectory ``sim`` recorded (``record_trajectory=True``) to ``path``
    (by the rules of :mod:`swarmphys.output.files`; ``what`` names it in errors)."""
    from ..output.files import write_file

    if sim.trajectory is None:
        raise ValueError("the simulation was not recording its trajectory")
    cat = {c: k for k, c in enumerate(CATEGORIES)}
    collisions = np.array([(e.step, cat[e.category], e.x, e.y) for e in sim.collisions.events],
                          dtype=float).reshape(-1, 4)
    rec = sim.trajectory.arrays()
    extra = {k: rec[k] for k in ("headings", "obstacles") if k in rec}

    def write(tmp: str) -> None:
        with open(tmp, "wb") as fh:
            np.savez_compressed(
                fh, positions=rec["positions"], status=rec["status"],
                dt=sim.scenario.dt, radius=sim.world.radius,
                scenario=json.dumps(sim.scenario.to_data(), sort_keys=True),
                leader=rec["leader"], readings=rec["readings"],
                collisions=collisions, end_reason=sim.end_reason or "", **extra)

    write_file(path, write, what)


class Trajectory:
    """A trajectory file written by :func:`write_trajectory`.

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
        rays = self.scenario.max_rays
        self.leader = data.get("leader", np.full((steps_1, 2), np.nan))
        self.readings = data.get("readings", np.full((steps_1, n, rays), np.inf, np.float32))
        self.collisions = data.get("collisions", np.empty((0, 4)))
        self.headings = data.get("headings")
        """(steps+1, N) headings, rad, or None (a holonomic run with a world-frame lidar)."""
        self.end_reason = str(data.get("end_reason", ""))
        self.obstacles = data.get("obstacles", np.zeros((steps_1, 0, 3)))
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
            flashes=np.column_stack([recent[:, 2], recent[:, 3], k - recent[:, 0]]),
            obstacles=self.obstacles[k],
            headings=None if self.headings is None else self.headings[k])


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
    not written by :func:`write_trajectory`, or edited); returns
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
              "readings": ((steps_1, n, scenario.max_rays), "f"),
              "headings": ((steps_1, n), "f")}
    for name, (shape, kind) in shapes.items():
        if name in data and (data[name].shape != shape or data[name].dtype.kind != kind):
            raise bad(name, f"floats of shape {shape}")
    mobile = sum(1 for ob in scenario.obstacles if not getattr(ob, "fixed", True))
    if "obstacles" in data and (data["obstacles"].shape != (steps_1, mobile, 3)
                                or data["obstacles"].dtype.kind != "f"):
        raise bad("obstacles", f"floats of shape {(steps_1, mobile, 3)}: x, y, angle of each "
                               "moving or pushable obstacle")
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
