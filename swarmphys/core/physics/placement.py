"""Random obstacles (an ``obstacles`` entry ``{random: {count, type, size, keep_out}}``).

Each entry places its ``count`` obstacles one after another by rejection sampling
from the run's seeded ``obstacles`` generator (:mod:`swarmphys.spec.seeding`; a
stream of its own, so no other draw moves). A candidate is drawn as: its size
uniformly from ``size`` (one number: no draw), then its centre uniformly where
the whole shape lies in ``region`` (default the arena). It is kept when

* it overlaps no obstacle, wall, map wall or border shape already in the world
  (pymunk's own shape query: the fixed obstacles and the random ones placed
  before it, of this and of earlier entries),
* every robot's start is at least ``keep_out`` from it, surface to surface,
* the target's circle is at least ``keep_out`` from it;

else it is drawn again, at most :data:`TRIES` times per obstacle, after which
the scenario is refused (exit 2, naming the entry) with how many were placed.
Entries are placed in list order, after the robots' starts are known and
checked. The same scenario and seed give the same layout, bit for bit.
"""

from __future__ import annotations

import numpy as np
import pymunk

from ...errors import ScenarioError
from ...spec.scenario import BoxObstacle, CircleObstacle, RandomObstacles, Scenario, box_corners

TRIES = 1000
"""Candidates drawn for one obstacle before the scenario is refused."""


def has_random(scenario: Scenario) -> bool:
    """The scenario has a random obstacles entry."""
    return any(isinstance(ob, RandomObstacles) for ob in scenario.obstacles)


def place(scenario: Scenario, k: int, entry: RandomObstacles, space: pymunk.Space,
          starts: np.ndarray, rng: np.random.Generator
          ) -> list[tuple[CircleObstacle | BoxObstacle, pymunk.Shape]]:
    """The obstacles of entry ``k`` and their shapes, each shape added to ``space`` (on
    its static body) as soon as it is placed, so that the next ones keep clear of it.

    starts: (N, 2) the robots' starting centres, m. Raises :class:`ScenarioError`
    (key ``obstacles.k.random``) when one finds no place in :data:`TRIES` draws.
    """
    spec = entry.random
    lo, hi = spec.size_range
    (x0, y0), (x1, y1) = spec.region or ((0.0, 0.0), scenario.arena.size)
    r_robot = max(g.radius for g in scenario.groups)
    clear_robot = r_robot + spec.keep_out
    goals = _goals(scenario, spec.keep_out)
    placed: list[tuple[CircleObstacle | BoxObstacle, pymunk.Shape]] = []
    for j in range(spec.count):
        for _ in range(TRIES):
            size = lo if lo == hi else float(rng.uniform(lo, hi))
            half = size / 2
            if x1 - x0 < size or y1 - y0 < size:
                continue
            c = (float(rng.uniform(x0 + half, x1 - half)),
                 float(rng.uniform(y0 + half, y1 - half)))
            if not _clear_of_points(spec.type, c, half, starts, clear_robot):
                continue
            if not all(_clear_of_points(spec.type, c, half, point, clear)
                       for point, clear in goals):
                continue
            ob = _obstacle(spec.type, c, size)
            shape = _shape(space.static_body, ob)
            shape.cache_bb()
            if space.shape_query(shape):
                continue
            space.add(shape)
            placed.append((ob, shape))
            break
        else:
            where = f"[[{x0:g}, {y0:g}], [{x1:g}, {y1:g}]]"
            raise ScenarioError(
                f"placed {j} of {spec.count} {spec.type} obstacles: the next found no free "
                f"place in {TRIES} random tries (region {where}, size {lo:g}..{hi:g} m, "
                f"keep_out {spec.keep_out:g} m from {len(starts)} robots and the target); "
                f"use fewer or smaller obstacles, a smaller keep_out or a larger region",
                key=f"obstacles.{k}.random")
    return placed


def _clear_of_points(kind: str, c, half: float, points: np.ndarray, gap: float) -> bool:
    """Every point (robot centre, target centre) is farther than ``gap`` from the
    circle of radius ``half`` or the axis-aligned square of half side ``half`` at c."""
    if len(points) == 0:
        return True
    ok = np.isfinite(points[:, 0])
    dx = points[ok, 0] - c[0]
    dy = points[ok, 1] - c[1]
    if kind == "circle":
        d = np.hypot(dx, dy) - half
    else:
        d = np.hypot(np.maximum(np.abs(dx) - half, 0.0), np.maximum(np.abs(dy) - half, 0.0))
    return bool(np.all(d >= gap))


def _obstacle(kind: str, c, size: float) -> CircleObstacle | BoxObstacle:
    if kind == "circle":
        return CircleObstacle(type="circle", center=c, radius=size / 2)
    return BoxObstacle(type="box", center=c, size=(size, size))


def _shape(body: pymunk.Body, ob) -> pymunk.Shape:
    """The shape :mod:`swarmphys.core.physics.world` gives a fixed obstacle of the same spec."""
    if isinstance(ob, CircleObstacle):
        return pymunk.Circle(body, ob.radius, ob.center)
    return pymunk.Poly(body, box_corners(ob))


def _goals(scenario, keep_out: float) -> list[tuple[np.ndarray, float]]:
    """(1, 2) point and clearance, m, of every place robots go: each group's target
    centre or waypoints, each kept ``keep_out`` beyond its target radius."""
    out = []
    for k, g in enumerate(scenario.groups):
        t = scenario.group_target(k)
        points = [t.center] if g.waypoints is None else g.waypoints
        for p in points:
            item = (np.asarray(p, dtype=float)[None, :], t.radius + keep_out)
            if not any(np.array_equal(item[0], q) and item[1] == c for q, c in out):
                out.append(item)
    return out
