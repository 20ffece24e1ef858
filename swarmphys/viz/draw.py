"""Drawing a :class:`~swarmphys.core.records.snapshot.Snapshot` onto a pygame ``Surface``.

Pure drawing: it reads the scenario and the snapshot and never changes
either. The look follows the paper's Figure 4: a white arena, grey
obstacles, the target in red, the robots as discs. The world frame has y up;
:class:`Transform` maps metres to pixels (y down) and fits the arena into
whatever surface size it is given, so a resized window rescales the world.

pygame is imported lazily by :func:`import_pygame`, with an install hint.
"""

from __future__ import annotations

import functools
import importlib
import math
import os
from dataclasses import dataclass

import numpy as np

from ..core.physics.world import random_layout
from ..core.records.events import CATEGORIES
from ..core.records.snapshot import FLASH_STEPS, Snapshot
from ..core.swarm.status import Status
from ..errors import MissingDependencyError
from ..sensing.observe import build_sensors
from ..sensing.protocol import Swarm
from ..spec.scenario import (
    BoxObstacle,
    CircleObstacle,
    PolygonObstacle,
    RandomObstacles,
    Scenario,
    WallObstacle,
    obstacle_center,
)

BACKGROUND = (215, 215, 210)
FLOOR = (255, 255, 255)
BORDER = (0, 0, 0)
OBSTACLE = (110, 110, 110)
TARGET = (220, 20, 20)
ROBOT_COLORS = {
    Status.ACTIVE: (30, 90, 200),
    Status.ARRIVED: (20, 150, 60),
    Status.CRASHED: (20, 20, 20),
    Status.FAILED: (120, 120, 120),
}
GROUP_COLORS = ((30, 90, 200), (140, 60, 200), (0, 150, 160), (160, 100, 40),
                (210, 60, 140), (90, 110, 20))
"""Each group's colour, cycled (a list of ``robots``): its active robots, its target and
waypoints and its leader. The first is the one-group look's active blue."""
OUTLINE = (0, 0, 0)
LEADER = (200, 0, 200)
RAY_MISS = (200, 205, 220)
RAY_HIT = (235, 95, 0)
TRAIL = (150, 180, 235)
FLASH = (255, 190, 0)
BAR = (30, 32, 40)
BAR_TEXT = (235, 235, 235)

MARGIN = 10
"""Pixels between the arena and the surface's edge."""
FONT_SIZE = 18
LINE_HEIGHT = 16
SEPARATOR = "   |   "
CATEGORY_LABELS = {"robot_robot": "robot-robot", "robot_obstacle": "robot-obstacle",
                   "robot_wall": "robot-wall"}


def import_pygame(extra: str = "viewer"):
    """pygame, or a :class:`MissingDependencyError` naming the ``extra`` that installs it."""
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    try:
        return importlib.import_module("pygame")
    except ImportError:
        raise MissingDependencyError(
            f"drawing needs pygame: pip install 'swarmphys[{extra}]'") from None


@dataclass(frozen=True)
class DrawOptions:
    rays: bool = True
    """Lidar rays: hits to the hit point in orange, misses over the full range in pale blue."""
    trails: bool = True
    status_bar: bool = True
    """The text bar at the bottom (off: only the arena, e.g. for a figure)."""


@dataclass(frozen=True)
class Transform:
    """World (m, y up) → pixels (y down): ``px = x0 + s·x``, ``py = y0 − s·y``."""

    scale: float
    """Pixels per metre."""
    x0: float
    y0: float
    """Pixel position of the world origin (the arena's lower-left corner)."""

    @classmethod
    def fit(cls, arena: tuple[float, float], width: int, height: int) -> Transform:
        """The largest scale at which the arena fits ``width`` × ``height`` px with a
        margin, centred."""
        w, h = arena
        s = max(min((width - 2 * MARGIN) / w, (height - 2 * MARGIN) / h), 1e-3)
        return cls(scale=s, x0=(width - s * w) / 2, y0=(height + s * h) / 2)

    def to_px(self, xy) -> np.ndarray:
        """Integer pixel coordinates of world points ``(..., 2)``."""
        xy = np.asarray(xy, dtype=float)
        px = np.empty(xy.shape)
        px[..., 0] = self.x0 + self.scale * xy[..., 0]
        px[..., 1] = self.y0 - self.scale * xy[..., 1]
        return np.rint(px).astype(np.int64)

    def length(self, metres: float, minimum: int = 1) -> int:
        return max(minimum, round(self.scale * metres))


def group_color(k: int) -> tuple[int, int, int]:
    return GROUP_COLORS[k % len(GROUP_COLORS)]


def _group_slices(sc: Scenario, n: int) -> list[slice]:
    """Each group's robot ids (robot ids run over the groups in order)."""
    out, first = [], 0
    for g in sc.groups:
        out.append(slice(first, min(first + g.count, n)))
        first += g.count
    return out


def _counts(status: np.ndarray) -> tuple[int, int, int, int]:
    return (len(status), *(int(np.sum(status == s)) for s in (Status.ARRIVED,
                                                               Status.CRASHED,
                                                               Status.FAILED)))


def status_lines(scenario: Scenario, snap: Snapshot) -> list[str]:
    """The status bar's pieces of text for a snapshot: step, robots (and each group's,
    for a list of groups), collisions, weights (:func:`draw_frame` packs them into lines
    that fit its width)."""
    st = snap.status
    groups = [_counts(st[ids]) for ids in _group_slices(scenario, len(st))] \
        if scenario.grouped else []
    return _pieces(scenario, snap.step, snap.time, _counts(st), groups,
                   snap.collision_counts)


def _pieces(sc: Scenario, step: int, t: float, counts: tuple[int, int, int, int],
            groups: list[tuple[int, int, int, int]], collision_counts) -> list[str]:
    collisions = "  ".join(f"{CATEGORY_LABELS[c]} {k}"
                           for c, k in zip(CATEGORIES, collision_counts))
    weights = "  ".join(f"{k} {v:g}" for k, v in sorted(sc.weights().items()))
    n, arrived, crashed, failed = counts
    per_group = [f"{name} {n}: {a} arrived, {c} crashed, {f} failed"
                 for name, (n, a, c, f) in zip(sc.group_names(), groups)]
    return [f"{sc.name}   step {step}   t {t:.1f} s",
            f"robots {n}: {arrived} arrived, {crashed} crashed, {failed} failed",
            *per_group, f"collisions {collisions}", f"weights {weights}"]


def widest_status_lines(sc: Scenario, n: int) -> list[str]:
    """The status pieces with the widest numbers a run can show, so that the bar's
    layout (and so the arena's scale) stays the same from frame to frame."""
    groups = [(g.count,) * 4 for g in sc.groups] if sc.grouped else []
    return _pieces(sc, sc.max_steps, sc.max_steps * sc.dt, (n,) * 4, groups, (88888,) * 3)


def pack_lines(pieces: list[str], width: int, widest: list[str] | None = None) -> list[str]:
    """Join pieces of text with wide gaps into as few lines as fit ``width`` px;
    ``widest``: the same pieces at their widest, which decide the grouping."""
    font = _font(FONT_SIZE)
    groups: list[list[int]] = []
    text = ""
    for k, piece in enumerate(widest or pieces):
        if groups and font.size(text + SEPARATOR + piece)[0] <= width - 16:
            groups[-1].append(k)
            text += SEPARATOR + piece
        else:
            groups.append([k])
            text = piece
    return [SEPARATOR.join(pieces[k] for k in g) for g in groups]


def bar_height(lines: int) -> int:
    return 8 + LINE_HEIGHT * lines


def fitted_size(scenario: Scenario, width: int = 800) -> tuple[int, int]:
    """``width`` and the height that fits the arena and the status bar at that width
    (even numbers, as video encoders want): a recording's and ``render()``'s default."""
    w, h = scenario.arena.size
    s = (width - 2 * MARGIN) / w
    widest = widest_status_lines(scenario, scenario.robot_count)
    height = round(s * h) + 2 * MARGIN + bar_height(len(pack_lines(widest, width)))
    return width + width % 2, height + height % 2


@functools.lru_cache(maxsize=4)
def _font(size: int):
    pygame = import_pygame()
    pygame.font.init()
    return pygame.font.Font(None, size)


def draw_text(surface, lines: list[str], x: int, y: int, color=BAR_TEXT) -> None:
    font = _font(FONT_SIZE)
    for k, line in enumerate(lines):
        surface.blit(font.render(line, True, color), (x, y + k * LINE_HEIGHT))


def draw_frame(surface, scenario: Scenario, snap: Snapshot, trail: np.ndarray | None = None,
               options: DrawOptions | None = None, extra_lines: list[str] | tuple[str, ...] = ()
               ) -> Transform:
    """Draw the whole picture: arena, obstacles, target, trails, rays, robots, leader,
    collision flashes, and a status bar at the bottom. Returns the transform used.

    trail: (K, N, 2) past centres (:meth:`~swarmphys.core.records.snapshot.Trail.points`).
    extra_lines: more status-bar text (the viewer's speed and keys), on lines of their own.
    """
    pygame = import_pygame()
    options = options or DrawOptions()
    width, height = surface.get_size()
    lines = []
    if options.status_bar:
        lines = pack_lines(status_lines(scenario, snap), width,
                           widest_status_lines(scenario, len(snap.status)))
        lines += pack_lines(list(extra_lines), width)
    bar = bar_height(len(lines)) if lines else 0
    surface.fill(BACKGROUND)
    tf = Transform.fit(scenario.arena.size, width, height - bar)
    _draw_arena(pygame, surface, scenario, tf, snap.obstacles)
    if options.trails and trail is not None and len(trail) > 1:
        _draw_trails(pygame, surface, trail, tf)
    if options.rays:
        _draw_rays(pygame, surface, scenario, snap, tf)
        _draw_sensors(SurfaceCanvas(pygame, surface, tf), scenario, snap)
    _draw_robots(pygame, surface, scenario, snap, tf)
    _draw_leader(pygame, surface, scenario, snap, tf)
    _draw_flashes(pygame, surface, scenario, snap, tf)
    if lines:
        pygame.draw.rect(surface, BAR, (0, height - bar, width, bar))
        draw_text(surface, lines, 8, height - bar + 5)
    return tf


def _draw_arena(pygame, surface, sc: Scenario, tf: Transform,
                poses: np.ndarray | None = None) -> None:
    w, h = sc.arena.size
    (left, top), (right, bottom) = tf.to_px([(0.0, h), (w, 0.0)])
    surface.fill(FLOOR, (left, top, right - left, bottom - top))
    walls = sc.arena.map_walls()
    if walls is not None:
        for x0, y0, x1, y1 in walls.rects.tolist():
            pygame.draw.polygon(surface, OBSTACLE,
                                tf.to_px([(x0, y0), (x1, y0), (x1, y1), (x0, y1)]).tolist())
    for ob in _posed(_concrete_obstacles(sc), poses):
        if isinstance(ob, CircleObstacle):
            pygame.draw.circle(surface, OBSTACLE, tuple(tf.to_px(ob.center)),
                               tf.length(ob.radius))
        elif isinstance(ob, (BoxObstacle, PolygonObstacle)):
            pygame.draw.polygon(surface, OBSTACLE, tf.to_px(_outline(ob)).tolist())
        elif isinstance(ob, WallObstacle):
            pts = tf.to_px(ob.points).tolist()
            thick = tf.length(ob.thickness)
            pygame.draw.lines(surface, OBSTACLE, False, pts, thick)
            for p in pts:
                pygame.draw.circle(surface, OBSTACLE, p, thick // 2)
    if sc.arena.walls:
        pygame.draw.rect(surface, BORDER, (left - 2, top - 2, right - left + 4,
                                           bottom - top + 4), 2)
    if not sc.grouped:
        t = sc.target
        pygame.draw.circle(surface, TARGET, tuple(tf.to_px(t.center)), tf.length(t.radius))
        if sc.robots.waypoints is None:
            return
    for k, g in enumerate(sc.groups):
        t = sc.group_target(k)
        goals = [t.center] if g.waypoints is None else g.waypoints
        ring = group_color(k) if sc.grouped else TARGET
        fill = _tint(ring) if sc.grouped else TARGET
        radius = tf.length(t.radius)
        for p in goals[:-1]:
            pygame.draw.circle(surface, ring, tuple(tf.to_px(p)), radius, 2)
        pygame.draw.circle(surface, fill, tuple(tf.to_px(goals[-1])), radius)
        if sc.grouped:
            pygame.draw.circle(surface, ring, tuple(tf.to_px(goals[-1])), radius, 2)


def _tint(color: tuple[int, int, int]) -> tuple[int, int, int]:
    """A group's target fill: its colour halfway to white, so its robots show on it."""
    return tuple((c + 255) // 2 for c in color)


def _posed(obstacles: list, poses: np.ndarray | None) -> list:
    """The obstacles with each moving or pushable one where ``poses`` (x, y, angle of its
    centre, in list order) puts it; as they start when there are no poses."""
    if poses is None or len(poses) == 0:
        return obstacles
    out, rows = [], iter(poses.tolist())
    for ob in obstacles:
        if getattr(ob, "fixed", True):
            out.append(ob)
            continue
        x, y, a = next(rows)
        if isinstance(ob, CircleObstacle):
            out.append(ob.model_copy(update={"center": (x, y)}))
        elif isinstance(ob, BoxObstacle):
            out.append(ob.model_copy(update={"center": (x, y), "angle": ob.angle + a}))
        else:
            cx, cy = obstacle_center(ob)
            c, s = math.cos(a), math.sin(a)
            pts = [(x + c * (px - cx) - s * (py - cy), y + s * (px - cx) + c * (py - cy))
                   for px, py in _outline(ob)]
            out.append(ob.model_copy(update={"points": pts}))
    return out


_LAYOUTS: dict[str, dict[int, list]] = {}


def _concrete_obstacles(sc: Scenario) -> list:
    """The scenario's obstacles, each random entry replaced by the obstacles it places
    with the scenario's seed (worked out once per scenario)."""
    if not any(isinstance(ob, RandomObstacles) for ob in sc.obstacles):
        return list(sc.obstacles)
    key = sc.digest()
    if key not in _LAYOUTS:
        if len(_LAYOUTS) > 8:
            _LAYOUTS.clear()
        _LAYOUTS[key] = random_layout(sc)
    layout = _LAYOUTS[key]
    out = []
    for k, ob in enumerate(sc.obstacles):
        out.extend(layout.get(k, []) if isinstance(ob, RandomObstacles) else [ob])
    return out


def _outline(ob) -> list[tuple[float, float]]:
    """Corners of a box, or the convex hull of a polygon (what pymunk collides with)."""
    if isinstance(ob, BoxObstacle):
        hw, hh = ob.size[0] / 2, ob.size[1] / 2
        c, s = math.cos(ob.angle), math.sin(ob.angle)
        return [(ob.center[0] + c * x - s * y, ob.center[1] + s * x + c * y)
                for x, y in ((-hw, -hh), (hw, -hh), (hw, hh), (-hw, hh))]
    import pymunk

    return [tuple(v) for v in pymunk.Poly(None, [tuple(p) for p in ob.points]).get_vertices()]


def _draw_trails(pygame, surface, trail: np.ndarray, tf: Transform) -> None:
    px = tf.to_px(np.nan_to_num(trail))
    ok = np.isfinite(trail[..., 0])
    for i in range(trail.shape[1]):
        pts = px[ok[:, i], i]
        if len(pts) > 1:
            pygame.draw.lines(surface, TRAIL, False, pts.tolist(), 1)


def _draw_rays(pygame, surface, sc: Scenario, snap: Snapshot, tf: Transform) -> None:
    """Each ray from the robot's surface: to the hit point if the reading has one,
    else over the full range."""
    first = 0
    for g in sc.groups:
        _draw_group_rays(pygame, surface, g, snap, tf, slice(first, first + g.count))
        first += g.count


def _draw_group_rays(pygame, surface, g, snap: Snapshot, tf: Transform, ids: slice) -> None:
    lid = g.lidar
    r = g.radius
    positions, status = snap.positions[ids], snap.status[ids]
    scanned = np.isfinite(positions[:, 0]) & (status == Status.ACTIVE)
    if not np.any(scanned):
        return
    ang = lid.ray_angles()
    if lid.frame == "robot" and snap.headings is not None:  # the rays turn with each robot
        ang = snap.headings[ids][scanned][:, None] + ang[None, :]
    d = np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    pos = positions[scanned][:, None, :]
    reading = snap.readings[ids][scanned][:, :lid.rays].astype(float)
    hit = np.isfinite(reading)
    reach = r + np.where(hit, reading, lid.range)
    start = tf.to_px(pos + r * d)
    end = tf.to_px(pos + reach[..., None] * d)
    for a, b, h in zip(start.reshape(-1, 2).tolist(), end.reshape(-1, 2).tolist(),
                       hit.ravel().tolist()):
        if h:
            pygame.draw.line(surface, RAY_HIT, a, b, 2)
            pygame.draw.circle(surface, RAY_HIT, b, 3)
        else:
            pygame.draw.line(surface, RAY_MISS, a, b, 1)


class SurfaceCanvas:
    """The :class:`~swarmphys.sensing.protocol.Canvas` a sensor draws on: world
    coordinates in metres onto the pygame surface, through the frame's transform."""

    def __init__(self, pygame, surface, tf: Transform) -> None:
        self._pygame, self._surface, self._tf = pygame, surface, tf

    def lines(self, starts, ends, color, width: int = 1) -> None:
        draw = self._pygame.draw.line
        for a, b in zip(self._tf.to_px(starts).tolist(), self._tf.to_px(ends).tolist()):
            draw(self._surface, color, a, b, width)

    def circles(self, centers, radius: float, color, width: int = 1) -> None:
        r = self._tf.length(radius)
        for c in self._tf.to_px(centers).tolist():
            self._pygame.draw.circle(self._surface, color, c, r, width)


def _draw_sensors(canvas: SurfaceCanvas, sc: Scenario, snap: Snapshot) -> None:
    """Each group's registered sensors draw what its active robots sense (their
    :meth:`~swarmphys.sensing.protocol.Sensor.draw`), from the snapshot's state."""
    sensors = build_sensors(sc)
    if not any(sensors):
        return
    active = np.isfinite(snap.positions[:, 0]) & (snap.status == Status.ACTIVE)
    swarm = Swarm(positions=snap.positions, members=np.flatnonzero(active),
                  headings=snap.headings)
    first = 0
    for g, group in zip(sc.groups, sensors):
        idx = first + np.flatnonzero(active[first:first + g.count])
        first += g.count
        for sensor in group:
            if len(idx):
                sensor.draw(canvas, swarm, idx)


def _draw_robots(pygame, surface, sc: Scenario, snap: Snapshot, tf: Transform) -> None:
    """Discs in their status colour, each at its group's radius; with headings, a line
    from the centre to the rim along each heading."""
    each = np.array([g.radius for g in sc.groups for _ in range(g.count)])
    n = len(snap.positions)
    each = np.concatenate([each, np.full(max(n - len(each), 0), each[-1])])[:n]
    radii = [tf.length(r, minimum=2) for r in each]
    px = tf.to_px(np.nan_to_num(snap.positions))
    rim = None
    if snap.headings is not None:
        h = np.nan_to_num(snap.headings)
        rim = tf.to_px(np.nan_to_num(snap.positions) + each[:, None] *
                       np.stack([np.cos(h), np.sin(h)], axis=1))
    active = [ROBOT_COLORS[Status.ACTIVE]] * n
    if sc.grouped:
        for k, ids in enumerate(_group_slices(sc, n)):
            active[ids] = [group_color(k)] * (ids.stop - ids.start)
    for i in np.flatnonzero(np.isfinite(snap.positions[:, 0])):
        c = tuple(px[i])
        rad = radii[i]
        status = Status(int(snap.status[i]))
        pygame.draw.circle(surface, active[i] if status == Status.ACTIVE
                           else ROBOT_COLORS[status], c, rad)
        if rad >= 4:
            pygame.draw.circle(surface, OUTLINE, c, rad, 1)
        if rim is not None:
            pygame.draw.line(surface, OUTLINE, c, tuple(rim[i]), 2 if rad >= 8 else 1)


def leader_per_group(sc: Scenario) -> bool:
    """Whether each group steers by a leader of its own (``leader: {type: virtual,
    scope: group}`` and more than one group), as
    :class:`~swarmphys.core.swarm.leader.LeaderEstimator` decides it."""
    return (len(sc.groups) > 1 and sc.leader is not None
            and getattr(sc.leader, "type", None) == "virtual"
            and getattr(sc.leader, "scope", None) == "group")


def group_leaders(sc: Scenario, snap: Snapshot) -> np.ndarray:
    """(G, 2) each group's leader at the snapshot: eq. (3), the mean of the group's
    active robots at the drawn positions (NaN for a group with none active). Read from
    the snapshot alone, so that a recording and ``render`` of its trajectory agree."""
    ok = np.isfinite(snap.positions[:, 0]) & (snap.status == Status.ACTIVE)
    out = np.full((len(sc.groups), 2), np.nan)
    for k, ids in enumerate(_group_slices(sc, len(snap.positions))):
        if ok[ids].any():
            out[k] = snap.positions[ids][ok[ids]].mean(axis=0)
    return out


def _draw_leader(pygame, surface, sc: Scenario, snap: Snapshot, tf: Transform) -> None:
    """A hollow diamond on a white rim, so it shows on a target too, that leaves the
    robot under it visible: the swarm's leader in magenta or, with a leader per group,
    each group's leader in the group's colour (never the swarm's mean, which no robot
    steers by then)."""
    if leader_per_group(sc):
        for k, point in enumerate(group_leaders(sc, snap)):
            if np.all(np.isfinite(point)):
                _diamond(pygame, surface, tf, point, sc.groups[k].radius, group_color(k))
        return
    if np.all(np.isfinite(snap.leader)):
        _diamond(pygame, surface, tf, snap.leader, sc.groups[0].radius, LEADER)


def _diamond(pygame, surface, tf: Transform, point, radius: float, color) -> None:
    x, y = tf.to_px(point).tolist()
    k = tf.length(1.6 * radius, minimum=5)
    corners = [(x - k, y), (x, y - k), (x + k, y), (x, y + k)]
    pygame.draw.polygon(surface, FLOOR, corners, 5)
    pygame.draw.polygon(surface, color, corners, 3)


def _draw_flashes(pygame, surface, sc: Scenario, snap: Snapshot, tf: Transform) -> None:
    """A ring at each recent contact point, larger than a robot, shrinking as it ages."""
    base = tf.length(sc.groups[0].radius, minimum=3)
    for x, y, age in snap.flashes.tolist():
        rad = max(3, round(base * (0.6 + 1.2 * (1.0 - age / FLASH_STEPS))))
        pygame.draw.circle(surface, FLASH, tuple(tf.to_px((x, y))), rad, 3)


def frame_pixels(surface) -> np.ndarray:
    """(height, width, 3) uint8 RGB copy of a surface."""
    pygame = import_pygame()
    w, h = surface.get_size()
    return np.frombuffer(pygame.image.tobytes(surface, "RGB"), np.uint8).reshape(h, w, 3).copy()
