"""The trajectory file of a run: recorded step by step (:class:`TrajectoryRecorder`,
``Simulation(record_trajectory=True)``), written (:func:`write_trajectory`,
``swarmphys run --trajectory``) and read back (:class:`Trajectory`,
``swarmphys render``).

File format (``.npz``): ``positions`` (steps+1, N, 2) m (NaN once removed),
``status`` (steps+1, N) :class:`~swarmphys.core.swarm.status.Status` codes, ``dt``,
``radius`` and ``scenario`` (JSON); for drawing the run again also ``leader``
(steps+1, 2) m (NaN: no leader), ``readings`` (steps+1, N, rays) float32 m
(inf: no hit), ``collisions`` (events, 4): step, category index into
:data:`~swarmphys.core.records.events.CATEGORIES`, x, y (m) of each collision event,
``end_reason`` ("" while running), and, when the headings matter (a steered
``robots.drive``, or ``robots.lidar.frame: robot``), ``headings`` (steps+1, N)
rad (NaN once removed).
"""

from __future__ import annotations

import functools
import json
import math
import os
import zipfile

import numpy as np

from ...errors import ScenarioError, UsageError
from ...spec.loading import scenario_from_data
from ...spec.scenario import Scenario
from ..swarm.status import Status
from .events import CATEGORIES
from .snapshot import FLASH_STEPS, Snapshot

MAX_IN_MEMORY = 2**29
"""Largest trajectory (bytes, by :func:`estimate_bytes`) kept in memory; a larger one
is written to disk step by step (:meth:`TrajectoryRecorder.spill`), so that a run's
memory does not grow with its steps. 512 MiB: stacking the rows to write them
doubles it."""

COLUMNS = ("positions", "status", "leader", "readings", "obstacles", "headings")


def estimate_bytes(scenario: Scenario) -> int:
    """Bytes a trajectory of ``scenario`` takes at most (a run of ``max_steps``):
    per snapshot, each robot's position (16), status (1), readings (4 a ray) and
    heading (8, counted whether or not it is kept), the leader (16) and 24 per
    moving or pushable obstacle."""
    robot = 16 + 1 + 4 * scenario.max_rays + 8
    mobile = sum(1 for ob in scenario.obstacles if not getattr(ob, "fixed", True))
    return (scenario.max_steps + 1) * (scenario.robot_count * robot + 16 + 24 * mobile)


class TrajectoryRecorder:
    """Observer of a :class:`~swarmphys.core.simulation.Simulation`: keeps, at step 0 and
    after every step, each robot's position and status, the leader the swarm
    steered by and the lidar readings (float32), and the robots' headings when they
    matter (a steered drive, or a lidar in the robots' frame). Costs about
    (16 + 1 + 4 · rays) bytes per robot per step (8 more for headings), in memory,
    or on disk after :meth:`spill`."""

    phases = ("reset", "end")

    def __init__(self) -> None:
        self.positions: list[np.ndarray] = []
        self.status: list[np.ndarray] = []
        self.leader: list[np.ndarray] = []
        self.readings: list[np.ndarray] = []
        self.obstacles: list[np.ndarray] = []
        """Poses of moving and pushable obstacles (:meth:`World.obstacle_poses
        <swarmphys.core.physics.world.World.obstacle_poses>`); empty without them."""
        self.headings: list[np.ndarray] = []
        self._spill: _Spill | None = None
        self.error: str | None = None
        """Why the spilled recording stopped (a write to its files failed), or None."""

    def spill(self, directory: str | os.PathLike) -> None:
        """From now on keep the rows in files in ``directory`` (the rows recorded so
        far move there): memory stays flat whatever the steps. :meth:`close` frees
        the files."""
        if self._spill is None:
            self._spill = _Spill(directory)
            self._spill.extend(self)

    @property
    def spilled(self) -> bool:
        return self._spill is not None

    def close(self) -> None:
        """Free the files of :meth:`spill` (the recording is gone)."""
        if self._spill is not None:
            self._spill.close()

    def on_phase(self, sim, phase: str) -> None:
        if phase == "reset":
            for rows in (self.positions, self.status, self.leader, self.readings,
                         self.obstacles, self.headings):
                rows.clear()
            if self._spill is not None:
                self._spill.clear()
        elif self.error is not None or self.rows > sim.steps:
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
        if self._spill is not None:
            try:
                self._spill.extend(self)
            except OSError as e:     # the run goes on; write_trajectory says why not
                self.error = f"writing its rows at step {sim.steps} failed: {e.strerror or e}"
                self.close()
                for name in COLUMNS:
                    getattr(self, name).clear()

    @property
    def rows(self) -> int:
        """Snapshots recorded (step 0 and one per step since)."""
        return len(self.positions) + (self._spill.rows if self._spill is not None else 0)

    def arrays(self) -> dict[str, np.ndarray]:
        """The recorded rows stacked: positions, status, leader, readings, and headings
        and obstacles when they were recorded (read-only maps of the files after
        :meth:`spill`)."""
        if self._spill is not None:
            return self._spill.arrays()
        out = {"positions": np.stack(self.positions), "status": np.stack(self.status),
               "leader": np.stack(self.leader), "readings": np.stack(self.readings)}
        if self.headings:
            out["headings"] = np.stack(self.headings)
        if self.obstacles:
            out["obstacles"] = np.stack(self.obstacles)
        return out


class _Spill:
    """The rows of a :class:`TrajectoryRecorder` in one raw file per column (C order,
    a row after the other, as the ``.npy`` data of the stacked array). The files are
    anonymous (:func:`tempfile.TemporaryFile`): nothing is left behind, even when
    the process is killed."""

    def __init__(self, directory: str | os.PathLike) -> None:
        self.directory = os.fspath(directory)
        self.rows = 0
        self.row: dict[str, tuple[tuple[int, ...], np.dtype]] = {}
        self.files: dict[str, object] = {}

    def extend(self, rec: TrajectoryRecorder) -> None:
        """Move the rows ``rec`` holds in memory to the files."""
        import tempfile

        for name in COLUMNS:
            rows = getattr(rec, name)
            if not rows:
                continue
            if name not in self.files:
                self.files[name] = tempfile.TemporaryFile(  # noqa: SIM115 - closed in close()
                    prefix=".swarmphys-trajectory-", dir=self.directory)
                self.row[name] = (rows[0].shape, rows[0].dtype)
            fh = self.files[name]
            for r in rows:
                fh.write(np.ascontiguousarray(r).tobytes())
        self.rows += len(rec.positions)
        for name in COLUMNS:
            getattr(rec, name).clear()

    def clear(self) -> None:
        self.close()
        self.files, self.row, self.rows = {}, {}, 0

    def arrays(self) -> dict[str, np.ndarray]:
        out = {}
        for name, fh in self.files.items():
            fh.flush()
            shape, dtype = self.row[name]
            n = self.rows    # every column gets a row at every snapshot
            out[name] = np.memmap(fh, dtype=dtype, mode="r", shape=(n, *shape)) \
                if n and np.prod(shape) else np.empty((n, *shape), dtype)
        return out

    def close(self) -> None:
        for fh in self.files.values():
            fh.close()


def write_trajectory(sim, path: str | os.PathLike, what: str | None = None) -> None:
    """Write the trajectory ``sim`` recorded (``record_trajectory=True``) to ``path``
    (by the rules of :mod:`swarmphys.output.files`; ``what`` names it in errors). A
    spilled recording is copied into the file a chunk at a time: the same arrays as
    :func:`numpy.savez_compressed` of the stacked rows writes."""
    from ...output.files import OutputError, write_file

    if sim.trajectory is None:
        raise ValueError("the simulation was not recording its trajectory")
    if sim.trajectory.error is not None:
        raise OutputError(f"{what or os.fspath(path)}: not written: {sim.trajectory.error}")
    cat = {c: k for k, c in enumerate(CATEGORIES)}
    collisions = np.array([(e.step, cat[e.category], e.x, e.y) for e in sim.collisions.events],
                          dtype=float).reshape(-1, 4)
    spill = sim.trajectory._spill
    rec = sim.trajectory.arrays() if spill is None else spill.files  # the files stream
    extra = {k: rec[k] for k in ("headings", "obstacles") if k in rec}
    members = dict(
        positions=rec["positions"], status=rec["status"],
        dt=sim.scenario.dt, radius=sim.world.radius,
        scenario=json.dumps(sim.scenario.to_data(), sort_keys=True),
        leader=rec["leader"], readings=rec["readings"],
        collisions=collisions, end_reason=sim.end_reason or "", **extra)

    def write(tmp: str) -> None:
        with open(tmp, "wb") as fh:
            if spill is not None:
                _savez_streamed(fh, members, spill)
            else:
                np.savez_compressed(fh, **members)

    write_file(path, write, what)


CHUNK_BYTES = 16 * 2**20


def _savez_streamed(fh, members: dict, spill: _Spill) -> None:
    """:func:`numpy.savez_compressed`'s layout (one deflated ``NAME.npy`` per array,
    zip64, the header ``write_array`` writes), the spilled columns copied from their
    files ``CHUNK_BYTES`` at a time: memory stays flat while the file is written."""
    from numpy.lib import format as npy

    with zipfile.ZipFile(fh, mode="w", compression=zipfile.ZIP_DEFLATED,
                         allowZip64=True) as z:
        for name, value in members.items():
            if name in spill.files:
                shape, dtype = spill.row[name]
                head = {"descr": npy.dtype_to_descr(dtype), "fortran_order": False,
                        "shape": (spill.rows, *shape)}
                src = spill.files[name]
                src.flush()
                src.seek(0)
                chunks = iter(functools.partial(src.read, CHUNK_BYTES), b"")
            else:
                a = np.asanyarray(value)
                head = npy.header_data_from_array_1_0(a)
                chunks = iter([a.tobytes()])
            with z.open(name + ".npy", "w", force_zip64=True) as out:
                # version 1.0 unless the header is too long for it, as write_array does
                try:
                    npy.write_array_header_1_0(out, head)
                except ValueError:
                    npy.write_array_header_2_0(out, head)
                for chunk in chunks:
                    out.write(chunk)


class Trajectory:
    """A trajectory file written by :func:`write_trajectory`.

    Files written before ``leader``, ``readings``, ``collisions`` were saved
    still load: they draw without leader marker, rays and flashes.
    """

    def __init__(self, path: str | os.PathLike) -> None:
        path = os.fspath(path)
        try:
            _check_sizes(path)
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


DEFLATE_MOST = 1032
"""Deflate expands at most about 1032 : 1 (zlib's technical notes), so a member whose
stated size is more than this times its compressed size is not what it says."""


def _check_sizes(path: str) -> None:
    """Refuse, before anything is allocated, an ``.npz`` whose arrays claim more data
    than the file holds: each member's ``.npy`` header (read alone) must state exactly
    the bytes its zip entry holds, and those must fit in the compressed bytes on disk
    (1 : 1 stored, at most :data:`DEFLATE_MOST` : 1 deflated). Loading it then
    allocates at most what the file can hold."""
    from numpy.lib import format as npy

    with zipfile.ZipFile(path) as z:
        infos = z.infolist()
        if sum(i.compress_size for i in infos) > os.path.getsize(path):
            raise UsageError(f"{path}: not a swarmphys trajectory: its zip entries state "
                             "more bytes than the file holds")
        for info in infos:
            name = info.filename.removesuffix(".npy")
            most = info.compress_size * (DEFLATE_MOST if info.compress_type else 1) + 64
            if info.file_size > most:
                raise UsageError(f"{path}: {name}: states {info.file_size} bytes "
                                 f"uncompressed from {info.compress_size} on disk: more "
                                 "than compression can give; the file is damaged")
            with z.open(info) as fh:
                version = npy.read_magic(fh)
                shape, _, dtype = (npy.read_array_header_1_0(fh) if version == (1, 0)
                                   else npy.read_array_header_2_0(fh))
                header = fh.tell()
            claims = math.prod(shape) * dtype.itemsize
            if claims != info.file_size - header:
                raise UsageError(
                    f"{path}: {name}: its header claims an array of shape {shape} of "
                    f"{dtype} ({_bytes(claims)}), but the file holds "
                    f"{_bytes(info.file_size - header)} of it; the file is damaged or "
                    "not a swarmphys trajectory")


def _bytes(n: int) -> str:
    for unit, size in (("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n} bytes"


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
