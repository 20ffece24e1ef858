"""Obstacle outlines as pymunk sees them: a box's corners, a polygon's convex hull,
the point an obstacle turns about, and the check that an outline is not degenerate."""

from __future__ import annotations

import math

from .obstacles import BoxObstacle, PolygonObstacle


def box_corners(ob: BoxObstacle) -> list[tuple[float, float]]:
    """The box's four corners, m, counter-clockwise (the vertices pymunk is given)."""
    hw, hh = ob.size[0] / 2, ob.size[1] / 2
    c, s = math.cos(ob.angle), math.sin(ob.angle)
    return [(ob.center[0] + c * x - s * y, ob.center[1] + s * x + c * y)
            for x, y in ((-hw, -hh), (hw, -hh), (hw, hh), (-hw, hh))]


def polygon_hull(ob: PolygonObstacle) -> list[tuple[float, float]]:
    """The convex hull pymunk makes of the points (its own ``cpConvexHull``)."""
    import pymunk

    return [tuple(v) for v in pymunk.Poly(None, [tuple(p) for p in ob.points]).get_vertices()]


def obstacle_center(ob) -> tuple[float, float]:
    """The point a moving or pushable obstacle turns about and its ``motion`` path
    starts at: a circle's or box's centre, a polygon's (convex hull's) centroid, m."""
    if isinstance(ob, PolygonObstacle):
        import pymunk

        c = pymunk.Poly(None, [tuple(p) for p in ob.points]).center_of_gravity
        return (float(c[0]), float(c[1]))
    return (float(ob.center[0]), float(ob.center[1]))


def check_outline(key: str, pts: list[tuple[float, float]], smallest: float, rel: str) -> None:
    """A convex outline whose every edge and whose width (2 × area / longest edge)
    are at least ``smallest``: else the lidar's and pymunk's edge normals and
    closest points divide by (nearly) zero."""
    edges = [math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(pts, pts[1:] + pts[:1])]
    loc = [(x - pts[0][0], y - pts[0][1]) for x, y in pts]  # no cancellation far from 0
    area2 = abs(sum(a[0] * b[1] - b[0] * a[1] for a, b in zip(loc, loc[1:] + loc[:1])))
    width = area2 / max(edges) if len(pts) >= 3 and max(edges) > 0 else 0.0
    if len(pts) < 3 or not min(edges) >= smallest or not width >= smallest:
        raise ValueError(f"{key}: the outline is degenerate (shortest edge {min(edges):.4g} m, "
                         f"width {width:.4g} m); both must be at least {smallest:.4g} m "
                         f"({rel})")
