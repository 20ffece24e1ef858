"""The compiled run's inputs straight from a scenario: no Simulation, no pymunk world
(issue 22).

``Simulation(sc)`` builds a pymunk space, its bodies and shapes, and the objects of
every phase: about 1.3 ms for the paper's nine robots, more than the compiled run
itself takes for a few hundred steps. A batch of runs (``whole_run.run_batch``, the
sweeps, ``reproduce`` and ``calibrate``) needs none of it for a run inside the
compiled model: :class:`Start` holds the run at step 0 (the start from its formation,
the shapes' arrays from its obstacles and arena, the lidar, controller and end rules
``Simulation(sc)`` would make), ``whole_run.inputs_of`` asks the model's refusal of it
and fills the kernel's ``Inputs``, and :class:`Ended` holds what a report reads of the
ended run. The Simulation is built only where it is needed: a run outside the model,
one the kernel hands back (a non-finite command), and a start only pymunk can judge.

Bit for bit the same inputs: the arrays are made by the code the world's builder and
``Inputs(sim)`` run (``world.start_positions``, ``world.check_start_apart``,
``small.control_inputs``, the leader estimate, the end rules, the lidar's polygon rows),
a segment's normal is pymunk's own (a ``pymunk.Segment`` without a space, made once per
segment), and a fixed box's or polygon's vertices are pymunk's hull (a ``pymunk.Poly``
without a body or a space).
tests/core/test_run_inputs.py checks every argument against ``Inputs(Simulation(sc))``.
"""

from __future__ import annotations

import struct
from functools import lru_cache

import numpy as np
import pymunk

from ...sensing.lidar import CastLidar, cast_polys
from ...sensing.observe import build_sensors
from ...spec.geometry import box_corners
from ...spec.scenario import BoxObstacle, CircleObstacle, PolygonObstacle, Scenario, WallObstacle
from ...spec.seeding import generator
from ..physics.drive import DriveParams
from ..physics.world import ARENA, BORDER_THICKNESS, Entity, check_start_apart, start_positions
from ..records.events import CATEGORIES, crash_thresholds
from ..records.metrics import Metrics
from ..records.observers import WallTimer
from ..swarm.controller import Controller
from ..swarm.end_rules import EndRules
from ..swarm.leader import LeaderEstimator
from ..swarm.status import ACTIVE
from .poly_contact import POLY_HEAD

CLEARANCE = 1e-6
"""m: a start this close to touching an obstacle or a wall (beyond the world's own
1e-9) is left to the pymunk world to judge (:meth:`Start.of` gives None)."""


def poly_rows(polys: list) -> np.ndarray:
    """(P, 8 + 2K) one row per polygon (vertices (k, 2) in pymunk's order, rounding radius,
    entity code, category): k, code, category, radius, its box (``cpPolyShapeCacheData``:
    l, b, r, t, the radius added), then the K x and the K y of its vertices (K the most
    any has; the first k used). Its shapes sit on the static body, whose transform is the
    identity, so these are pymunk's world-frame vertices."""
    k = max((len(v) for v, _, _, _ in polys), default=0)
    rows = np.zeros((len(polys), POLY_HEAD + 2 * k))
    for p, (v, radius, code, cat) in enumerate(polys):
        lo, hi = v.min(axis=0), v.max(axis=0)
        rows[p, :POLY_HEAD] = (len(v), code, cat, radius, lo[0] - radius, lo[1] - radius,
                               hi[0] + radius, hi[1] + radius)
        rows[p, POLY_HEAD:POLY_HEAD + len(v)] = v[:, 0]
        rows[p, POLY_HEAD + k:POLY_HEAD + k + len(v)] = v[:, 1]
    return rows


class WorldFacts:
    """What ``whole_run.refusal`` reads of a world, for a world not built: the
    contacts are kinematic and every static shape is a circle or a segment
    (:meth:`Start.of` only makes one for such a scenario), so it holds no shape."""

    rigid = False
    wall_shapes: list = []
    obstacle_shapes: list = []

    def __init__(self, count: int, steered: bool) -> None:
        self.count = count
        self.steered = steered


def _plain(sc: Scenario) -> bool:
    """The scenario's world would be a kinematic one of fixed circles, boxes, polygons and
    segments only, of one group of holonomic robots: what :class:`WorldFacts` stands for."""
    if sc.physics.contacts != "kinematic" or sc.grouped or sc.arena.map is not None:
        return False
    for ob in sc.obstacles:
        if isinstance(ob, CircleObstacle | BoxObstacle | PolygonObstacle):
            if not ob.fixed:
                return False
        elif not isinstance(ob, WallObstacle):
            return False
    return True


def _normal(a: tuple[float, float], b: tuple[float, float], r: float) -> tuple[float, float]:
    """Chipmunk's normal of the segment a → b (``cpSegmentShape``'s ``n``), made once
    per segment: the cache is keyed on the floats' bytes, since 0.0 and -0.0 are equal
    keys of a tuple but can give normals of other signs ((1, -0) against (1, 0))."""
    return _normal_of(struct.pack("<5d", *a, *b, r))


@lru_cache(maxsize=1024)
def _normal_of(key: bytes) -> tuple[float, float]:
    ax, ay, bx, by, r = struct.unpack("<5d", key)
    return tuple(pymunk.Segment(None, (ax, ay), (bx, by), r).normal)


def _vertices(points: list) -> np.ndarray:
    """The vertices of the static ``pymunk.Poly`` of ``points``, (k, 2), in pymunk's order:
    its convex hull (``cpConvexHull``), from a ``pymunk.Poly`` made without a body or a
    space (the static body's transform is the identity)."""
    return np.array([tuple(v) for v in pymunk.Poly(None, points).get_vertices()], dtype=float)


def _shapes(sc: Scenario) -> tuple[list, list, list, list]:
    """The static shapes in the world's order (the border, then each obstacle's):
    circles (x, y, r, entity code, category), segments (ax, ay, bx, by, nx, ny, r,
    code, category), polygons (vertices (k, 2), rounding radius, code, category; a box
    is one) and each code's entity, as ``Inputs(sim)`` reads them."""
    circles, segments, polys, entities = [], [], [], []
    if sc.arena.walls:
        w, h = sc.arena.size
        t = BORDER_THICKNESS / 2
        corners = [(-t, -t), (w + t, -t), (w + t, h + t), (-t, h + t)]
        entities.append(Entity("wall", ARENA))
        for a, b in zip(corners, corners[1:] + corners[:1]):
            a, b = (float(a[0]), float(a[1])), (float(b[0]), float(b[1]))
            segments.append((*a, *b, *_normal(a, b, t), t, 0, 2))
    for k, ob in enumerate(sc.obstacles):
        code = len(entities)
        if isinstance(ob, CircleObstacle):
            entities.append(Entity("obstacle", k))
            cx, cy = ob.center
            circles.append((float(cx), float(cy), float(ob.radius), code, 1))
            continue
        if isinstance(ob, BoxObstacle | PolygonObstacle):
            entities.append(Entity("obstacle", k))
            points = box_corners(ob) if isinstance(ob, BoxObstacle) else \
                [tuple(p) for p in ob.points]
            polys.append((_vertices(points), 0.0, code, 1))
            continue
        r = ob.thickness / 2
        for a, b in zip(ob.points, ob.points[1:]):
            a, b = (float(a[0]), float(a[1])), (float(b[0]), float(b[1]))
            segments.append((*a, *b, *_normal(a, b, r), r, code, 2))
        if len(ob.points) > 1:   # an entity gets its code at its first shape
            entities.append(Entity("wall", k))
    return circles, segments, polys, entities


def _clear(pos: np.ndarray, radius: float, circles: list, segments: list,
           polys: list = ()) -> bool:
    """Every robot starts more than :data:`CLEARANCE` beyond the world check's limit
    from every static shape: the world's ``point_query_nearest`` check would pass. A
    polygon counts as its edges (each a segment of radius 0), and a centre inside it
    as touching."""
    x, y = pos[:, 0:1], pos[:, 1:2]
    limit = radius + CLEARANCE
    if circles:
        c = np.array(circles)
        if (np.hypot(x - c[:, 0], y - c[:, 1]) - c[:, 2] < limit).any():
            return False
    edges = [s[:4] + (s[6],) for s in segments]
    for v, r, _, _ in polys:
        w = np.roll(v, -1, axis=0)
        if (((w[:, 0] - v[:, 0]) * (y - v[:, 1]) - (w[:, 1] - v[:, 1]) * (x - v[:, 0]))
                >= 0).all(axis=1).any():   # a centre inside (counter-clockwise hull)
            return False
        edges += [(*a, *b, r) for a, b in zip(v.tolist(), w.tolist())]
    if edges:
        s = np.array(edges)
        ax, ay, dx, dy = s[:, 0], s[:, 1], s[:, 2] - s[:, 0], s[:, 3] - s[:, 1]
        t = np.clip(((x - ax) * dx + (y - ay) * dy) / (dx * dx + dy * dy), 0.0, 1.0)
        if (np.hypot(x - (ax + t * dx), y - (ay + t * dy)) - s[:, 4] < limit).any():
            return False
    return True


class Start:
    """A run of a scenario at step 0 without its Simulation: what ``whole_run.refusal``
    reads of a Simulation, as ``Simulation(sc)`` makes it (its default lidar,
    controller and end rules; :class:`WorldFacts` for its world), and the start.
    :meth:`of` makes one; ``whole_run.inputs_of`` asks the refusal, then
    :meth:`fill` writes the kernel's inputs."""

    def __init__(self, sc: Scenario, pos: np.ndarray, circles: list, segments: list,
                 polys: list, entities: list) -> None:
        view = sc.group_view(0)
        n = len(pos)
        self.scenario = sc
        self.world = WorldFacts(n, bool(DriveParams.of(sc.robots, n).steered))
        self.lidar = CastLidar(view.robots.lidar, view.robots.radius)
        self.sensors = build_sensors(sc)
        self.controller = Controller(view)
        self.end_rules = EndRules.of(sc, pos)
        self.pos = pos
        self._shapes = circles, segments, polys, entities

    @classmethod
    def of(cls, sc: Scenario) -> Start | None:
        """The start of ``Simulation(sc)``'s run; None when only the Simulation can make
        it (a world other than :func:`_plain`'s, a start within :data:`CLEARANCE` of a
        shape). Raises the ScenarioError ``Simulation(sc)`` raises for a start outside
        the arena or robots that overlap."""
        if not _plain(sc):
            return None
        pos = start_positions(sc, generator(sc.seed, "formation"))
        check_start_apart(sc, pos)
        circles, segments, polys, entities = _shapes(sc)
        if not _clear(pos, float(sc.robots.radius), circles, segments, polys):
            return None
        return cls(sc, pos, circles, segments, polys, entities)

    def fill(self, inputs) -> None:
        """Write ``Inputs(Simulation(sc))``'s arrays into ``inputs`` (an empty
        ``whole_run.Inputs``), bit for bit."""
        sc, pos = self.scenario, self.pos
        circles, segments, polys, entities = self._shapes
        n = len(pos)
        radius = float(sc.robots.radius)
        inputs.pos = np.array(pos, dtype=float)
        inputs.radius = radius
        inputs.radii = np.full(n, radius)
        inputs.circles = np.array([c[:3] for c in circles], dtype=float).reshape(-1, 3)
        inputs.segments = np.array([s[:7] for s in segments], dtype=float).reshape(-1, 7)
        inputs.polys, inputs.poly_count, inputs.poly_box = cast_polys([v for v, *_ in polys])
        inputs.entities = entities
        inputs.contact_circles = np.array(circles, dtype=float).reshape(-1, 5)
        inputs.contact_segments = np.array(segments, dtype=float).reshape(-1, 9)
        inputs.contact_polys = poly_rows(polys)
        leader, has, _ = LeaderEstimator(sc).estimate_all(pos, np.ones(n, dtype=bool))
        ref = np.where(has, np.hypot(*(pos - leader).T), 0.0)
        inputs.finish(sc, self.lidar, self.controller, crash_thresholds(sc.collisions.crash_speed),
                      self.end_rules, ref)
        inputs.start = self


class _Books:
    """What a report reads of the collision recorder: the counts by category."""

    def __init__(self) -> None:
        self.event_counts = dict.fromkeys(CATEGORIES, 0)
        self.episodes = dict.fromkeys(CATEGORIES, 0)

    def counts(self) -> dict[str, dict[str, int]]:
        return {c: {"events": self.event_counts[c], "episodes": self.episodes[c]}
                for c in CATEGORIES}


class Ended:
    """A run of ``whole_run.inputs_of``'s scenario with what ``build_report`` reads of a
    Simulation, for ``whole_run.outcome`` to fill with the compiled run's outcome (no
    world: a model run has no pushable obstacle, no faults and one group)."""

    world = None
    step_path = "compiled"

    def __init__(self, sc: Scenario, inputs) -> None:
        n = len(inputs.pos)
        self.scenario = sc
        self.lidar = inputs.start.lidar
        self.timer = WallTimer()
        self.collisions = _Books()
        self.metrics = Metrics(inputs.radius, None)
        self.status = np.full(n, ACTIVE, dtype=np.int8)
        self.arrival_step = np.full(n, -1, dtype=np.int64)
        self.steps, self.end_reason, self.max_substeps = 0, None, 0
        self.crashes: list[dict] = []
        self.faults_applied: list[dict] = []
        self.leader_position = None

    @property
    def wall_time(self) -> float:
        return self.timer.wall_time
