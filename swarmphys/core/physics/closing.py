"""The ``closing`` substep rule (``physics.substep_rule: closing``, SPEC §5).

pymunk moves bodies before it detects contacts, so a contact that begins in
a substep of length h shows an overlap as large as the approach in that
substep: approach speed × h. The ``speed`` rule bounds every approach by
twice the fastest speed of the step. ``closing`` bounds only the approaches
that can become a contact within this step, and takes the substeps

    n = max(physics.substeps, ceil(A dt / (max_overlap r)), ceil(2 V dt / r))

(:func:`swarmphys.core.physics.substeps.closing_rule`, beside the other substep rules)
with A the fastest such approach, m/s, and V the fastest speed any robot has
or is commanded (the last term is SPEC §1.5's half a radius of motion per
substep, below ``physics.substeps`` at the shipped speeds). A robot–robot
impact then overlaps by at most ``max_overlap`` r, exactly as under ``speed``;
a robot's impact on a static shape by at most ``max_overlap`` r too (under
``speed`` by half of it, a side effect of the head-on factor 2).

Why A bounds every approach of the step (the argument of
:func:`swarmphys.core.physics.substeps.speed_bound`, applied cluster by cluster):

1. A robot on its own only follows its actuator: the pivot joint moves its
   velocity v straight toward the command c, damping shrinks it by at most
   ``kept = damping ** dt``, so v stays in the quadrilateral of v0, c,
   kept·v0, kept·c. Its speed stays ≤ V_i = max(|v0|, |c|) and v stays
   within δ_i = max(|c − v0|, |kept·c − v0|, (1 − kept)|v0|) of v0.
2. Contacts only exchange speed (the ``speed`` rule's premise): a push can
   pass along a chain of touching robots, so a robot may reach any speed of
   the robots it can touch within the step, directly or through others.
   Robots are therefore joined into *clusters*, the least fixed point of:
   i and j are in one cluster when their gap is at most their largest
   relative speed × dt. A robot alone keeps its velocity within δ_i of v0_i
   (1.); a robot of a cluster C may have any velocity of speed up to
   R_C = max over its members of |v0_k| + δ_k. The largest relative speed is
   therefore |e_i − e_j| + ρ_i + ρ_j with (e, ρ) = (v0_i, δ_i) alone and
   (0, R_C) in a cluster: robots moving together (v0 and c alike) are not
   joined however close they are. No robot outside a cluster can touch it
   within the step, so every speed in cluster C stays ≤ U_C, the largest
   V_k of its members.
3. Approach bounds, per cluster:
   * a single robot: no robot–robot contact; toward a static shape (an
     obstacle, a wall, the border, a parked or failed robot) within V_i dt:
     at most V_i;
   * two robots and no static shape within reach: until they touch, each
     follows only its actuator (1.), so their relative velocity stays within
     δ_i + δ_j of w0 = v0_j − v0_i, and the line of centres n̂ turns by at
     most τ = min(2, 2 D / d0, D⊥ / r): their relative position moves by at
     most D = (|w0| + δ_i + δ_j) dt, across n̂0 by at most
     D⊥ = (|w0 × n̂0| + δ_i + δ_j) dt, and stays ≥ 2 r apart until they touch
     (d0: the distance of the centres now; |â − b̂| ≤ 2 |a − b| / |a|). The
     approach along the line of centres is then at most
     max(0, −n̂0·w0 + |w0| τ + δ_i + δ_j), and never more than V_i + V_j;
   * three or more robots, or two with a static shape within reach: the
     push of a chain, or a bounce off a static shape (which reverses a
     velocity), can turn any speed of the cluster toward any other robot of
     it: at most 2 U_C, the ``speed`` rule inside the cluster (static shapes
     within U_C dt of a member count).

A is never above the ``speed`` rule's 2 V, so ``closing`` never takes more
substeps than ``speed``. Every robot has one mass, so a contact between two
robots mixes their velocities; robots of different masses would need a
larger bound (a light robot hit by a heavy one can leave faster than both).

Pairs that can touch: above :data:`ALL_PAIRS_UP_TO` robots they come from a
uniform grid of the robots built by the lidar's own counting sort
(:func:`swarmphys.sensing.raycast._sort_into_cells`), with cells wide enough that
any such pair is in neighbouring cells; in smaller swarms from all pairs, in
one compiled call. Static shapes are checked by distance (polygons by their
faces' planes, a lower bound of the distance). Kernels: compiled for speed
(:func:`swarmphys.jit.kernel`: their cache key covers every kernel file, so
the substep formula they call in :mod:`swarmphys.core.physics.substeps` recompiles them
when it changes); the grid is sorted between two calls.
"""

from __future__ import annotations

import math

import numpy as np
import pymunk

from ...jit import kernel
from ...sensing.raycast import _sort_into_cells, poly_normals
from .bodies import World
from .substeps import _closing_rule

MARGIN = 1e-9
"""Relative margin of the reach tests (× (1 + largest |coordinate|), m), as the lidar's
grid: far above rounding, far below any distance that matters."""

ALL_PAIRS_UP_TO = 64
"""Swarms of at most this many robots test all pairs (one compiled call, no grid)."""

_jit = kernel


class ClosingRule:
    """The closing-speed substep count of each step of one world.

    The world's static shapes are read once (obstacles and walls never move);
    parked, crashed and failed robots are static too and are read every step.
    """

    def __init__(self, scenario, world: World) -> None:
        ph = scenario.physics
        self.radius = min(g.radius for g in scenario.groups)
        self.dt = scenario.dt
        self.kept = ph.damping ** scenario.dt
        self.max_overlap = ph.max_overlap
        self.minimum = ph.substeps
        self.static = static_shapes(world)
        """(S, W) the obstacles, walls and border, one row each (:func:`static_shapes`)."""
        self.approach_speed = 0.0
        """A of the last step: the fastest approach that can become a contact, m/s."""
        self.speed = 0.0
        """V of the last step: the fastest speed any robot has or is commanded, m/s."""

    def substeps(self, positions: np.ndarray, velocities: np.ndarray, idx: np.ndarray,
                 command: np.ndarray) -> int:
        """Physics substeps of a step: the module's n.

        positions, velocities: (N, 2) every robot's (NaN: not in the world; robots
        not in ``idx`` are static); ``command`` (len(idx), 2) the target velocities
        of the robots ``idx``. Sets :attr:`approach_speed` and :attr:`speed`.
        """
        idx = np.asarray(idx, dtype=np.intp)
        command = np.ascontiguousarray(command, dtype=np.float64)
        consts = (self.radius, self.dt, self.kept, self.max_overlap, self.minimum)
        if len(positions) <= ALL_PAIRS_UP_TO:
            n, self.approach_speed, self.speed = _closing_all_pairs(
                positions, velocities, idx, command, self.static, *consts)
            return n
        lo_x, lo_y, h, cells_x, cells_y, valid = _grid(positions, velocities, idx, command,
                                                       self.radius, self.dt, self.kept)
        first, who, txy = _sort_into_cells(positions, lo_x, lo_y, h, cells_x, cells_y, valid)
        n, self.approach_speed, self.speed = _closing_grid(
            positions, velocities, idx, command, self.static, *consts,
            first, who, txy, lo_x, lo_y, h, cells_x, cells_y)
        return n


def static_shapes(world: World) -> np.ndarray:
    """The world's obstacle and wall shapes as one (S, W) array, a row per shape:
    kind (0 circle, 1 segment, 2 polygon), its bounding box (min x, min y, max x,
    max y, with the shape's radius), then circle x, y, radius; segment ax, ay, bx, by,
    radius; polygon K and each face's outward unit normal and offset (nx, ny, n·v).

    The shapes sit on the static body, whose transform is the identity, so their own
    coordinates are the world's.
    """
    rows = []
    for s in list(world.wall_shapes) + [s for group in world.obstacle_shapes for s in group]:
        bb = s.cache_bb()
        box = [bb.left, bb.bottom, bb.right, bb.top]
        if isinstance(s, pymunk.Circle):
            rows.append([0.0, *box, *s.offset, s.radius])
        elif isinstance(s, pymunk.Segment):
            rows.append([1.0, *box, *s.a, *s.b, s.radius])
        elif isinstance(s, pymunk.Poly):
            v = np.array([tuple(p) for p in s.get_vertices()], dtype=float)
            nx, ny = poly_normals(np.ascontiguousarray(v[:, 0]), np.ascontiguousarray(v[:, 1]))
            faces = np.column_stack([nx, ny, nx * v[:, 0] + ny * v[:, 1] + s.radius])
            rows.append([2.0, *box, float(len(v)), *faces.ravel()])
        else:
            raise TypeError(f"unhandled shape {type(s).__name__}")
    width = max((len(r) for r in rows), default=5)
    out = np.zeros((len(rows), width))
    for k, r in enumerate(rows):
        out[k, :len(r)] = r
    return out


@_jit
def _envelopes(vel, idx, command, n, kept):
    """Per robot: the speed bound V_i and velocity spread δ_i of the module's argument (1.)
    and whether it moves (in ``idx``); and the fastest V."""
    speed = np.zeros(n)
    delta = np.zeros(n)
    moving = np.zeros(n, dtype=np.bool_)
    fastest = 0.0
    for k in range(idx.shape[0]):
        i = idx[k]
        vx, vy = vel[i, 0], vel[i, 1]
        cx, cy = command[k, 0], command[k, 1]
        v0, c = np.hypot(vx, vy), np.hypot(cx, cy)
        speed[i] = max(v0, c)
        delta[i] = max(np.hypot(cx - vx, cy - vy),
                       np.hypot(kept * cx - vx, kept * cy - vy), (1.0 - kept) * v0)
        moving[i] = True
        fastest = max(fastest, speed[i])
    return speed, delta, moving, fastest


@_jit
def _fastest_reach(vel, idx, delta):
    """R: the largest |v0_i| + δ_i, m/s."""
    reach = 0.0
    for k in range(idx.shape[0]):
        i = idx[k]
        reach = max(reach, np.hypot(vel[i, 0], vel[i, 1]) + delta[i])
    return reach


@_jit
def _extent(pos):
    """lo_x, lo_y, hi_x, hi_y of the robots in the world (zeros if none), their count,
    and the margin eps."""
    lo_x, lo_y, hi_x, hi_y = math.inf, math.inf, -math.inf, -math.inf
    valid = 0
    for i in range(pos.shape[0]):
        x, y = pos[i, 0], pos[i, 1]
        if not (math.isfinite(x) and math.isfinite(y)):
            continue
        valid += 1
        lo_x, hi_x = min(lo_x, x), max(hi_x, x)
        lo_y, hi_y = min(lo_y, y), max(hi_y, y)
    if valid == 0:
        lo_x = lo_y = hi_x = hi_y = 0.0
    eps = MARGIN * (1.0 + max(abs(lo_x), abs(hi_x), abs(lo_y), abs(hi_y)))
    return lo_x, lo_y, hi_x, hi_y, valid, eps


@_jit
def _grid(pos, vel, idx, command, r, dt, kept):
    """Origin, cell side and cells of the robot grid: cells at least 2 r + 2 R dt + 2 eps
    wide (R the largest |v0| + δ), so the centres of two robots that can touch within
    the step are at most one cell apart, doubled (as the lidar's) while there would be
    more than 4 N + 64."""
    speed, delta, moving, fastest = _envelopes(vel, idx, command, pos.shape[0], kept)
    reach = _fastest_reach(vel, idx, delta)
    lo_x, lo_y, hi_x, hi_y, valid, eps = _extent(pos)
    h = 2.0 * r + 2.0 * reach * dt + 2.0 * eps
    while ((hi_x - lo_x) / h + 1.0) * ((hi_y - lo_y) / h + 1.0) > 4.0 * valid + 64.0:
        h *= 2.0
    return lo_x, lo_y, h, int((hi_x - lo_x) / h) + 1, int((hi_y - lo_y) / h) + 1, valid


@_jit
def _reach(pos, vel, idx, command, r, dt, kept):
    """What both pair searches start from: each robot's V_i, δ_i and whether it moves, the
    fastest V, the margin eps, and the cut: the largest centre distance, m, of two robots
    that can touch within the step (2 r + 2 R dt + eps)."""
    speed, delta, moving, fastest = _envelopes(vel, idx, command, pos.shape[0], kept)
    eps = _extent(pos)[5]
    cut = 2.0 * r + 2.0 * _fastest_reach(vel, idx, delta) * dt + eps
    return speed, delta, moving, fastest, eps, cut


@_jit
def _closing_all_pairs(pos, vel, idx, command, static, r, dt, kept, max_overlap, minimum):
    """(n, A, V) from all pairs (small swarms)."""
    n = pos.shape[0]
    speed, delta, moving, fastest, eps, cut = _reach(pos, vel, idx, command, r, dt, kept)
    if fastest == 0.0:
        return minimum, 0.0, 0.0
    pairs = np.empty((n * n, 2), dtype=np.intp)
    dist = np.empty(n * n)
    m = 0
    for i in range(n):
        if not moving[i]:
            continue
        for j in range(n):
            if j == i or (moving[j] and j < i) or not math.isfinite(pos[j, 0]):
                continue
            d = np.hypot(pos[j, 0] - pos[i, 0], pos[j, 1] - pos[i, 1])
            if d <= cut:
                pairs[m, 0], pairs[m, 1], dist[m] = i, j, d
                m += 1
    a = _fastest_approach(pos, vel, speed, delta, moving, r, dt, eps, pairs[:m], dist[:m],
                          static)
    return _closing_rule(a, fastest, dt, r, max_overlap, minimum), a, fastest


@_jit
def _closing_grid(pos, vel, idx, command, static, r, dt, kept, max_overlap, minimum, first,
                  who, txy, lo_x, lo_y, h, cells_x, cells_y):
    """(n, A, V) from the pairs in neighbouring cells of the grid."""
    n = pos.shape[0]
    speed, delta, moving, fastest, eps, cut = _reach(pos, vel, idx, command, r, dt, kept)
    if fastest == 0.0:
        return minimum, 0.0, 0.0
    cut2 = (cut * (1.0 + 1e-12)) ** 2   # a looser square: never drops a pair within cut
    cap = 8 * n + 8
    pairs = np.empty((cap, 2), dtype=np.intp)
    dist = np.empty(cap)
    m = 0
    for i in range(n):
        if not moving[i]:
            continue
        px, py = pos[i, 0], pos[i, 1]
        gx0, gy0 = int((px - lo_x) / h), int((py - lo_y) / h)
        for gx in range(max(gx0 - 1, 0), min(gx0 + 1, cells_x - 1) + 1):
            for gy in range(max(gy0 - 1, 0), min(gy0 + 1, cells_y - 1) + 1):
                c = gx * cells_y + gy
                for k in range(first[c], first[c + 1]):
                    j = who[k]
                    if j == i or (moving[j] and j < i):
                        continue        # each moving pair once; static partners always
                    dx, dy = txy[k, 0] - px, txy[k, 1] - py
                    if dx * dx + dy * dy > cut2:
                        continue
                    d = np.hypot(dx, dy)
                    if d > cut:
                        continue
                    if m == cap:
                        cap *= 2
                        grown = np.empty((cap, 2), dtype=np.intp)
                        grown[:m] = pairs[:m]
                        pairs = grown
                        longer = np.empty(cap)
                        longer[:m] = dist[:m]
                        dist = longer
                    pairs[m, 0], pairs[m, 1], dist[m] = i, j, d
                    m += 1
    a = _fastest_approach(pos, vel, speed, delta, moving, r, dt, eps, pairs[:m], dist[:m],
                          static)
    return _closing_rule(a, fastest, dt, r, max_overlap, minimum), a, fastest


@_jit
def _find(parent, i):
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@_jit
def _static_within(px, py, static, reach):
    """True when some static shape (a row of :func:`static_shapes`) is within ``reach``
    of the point (px, py) (the robot's centre; ``reach`` includes its radius)."""
    for s in range(static.shape[0]):
        if (px < static[s, 1] - reach or px > static[s, 3] + reach
                or py < static[s, 2] - reach or py > static[s, 4] + reach):
            continue
        kind = static[s, 0]
        if kind == 0.0:
            gap = np.hypot(px - static[s, 5], py - static[s, 6]) - static[s, 7]
        elif kind == 1.0:
            ax, ay = static[s, 5], static[s, 6]
            dx, dy = static[s, 7] - ax, static[s, 8] - ay
            den = dx * dx + dy * dy
            t = 0.0 if den == 0.0 else ((px - ax) * dx + (py - ay) * dy) / den
            t = min(max(t, 0.0), 1.0)
            gap = np.hypot(px - (ax + t * dx), py - (ay + t * dy)) - static[s, 9]
        else:
            gap = -math.inf     # the farthest face plane: at most the true distance
            for k in range(int(static[s, 5])):
                f = 6 + 3 * k
                gap = max(gap, static[s, f] * px + static[s, f + 1] * py - static[s, f + 2])
        if gap <= reach:
            return True
    return False


@_jit
def _fastest_approach(pos, vel, speed, delta, moving, r, dt, eps, pairs, dist, static):
    """A of the module's argument (2., 3.), m/s, from the candidate ``pairs`` (i moving;
    j moving with i < j, or static) and their centre distances."""
    n = pos.shape[0]
    parent = np.arange(n)
    top = speed.copy()                  # U of each cluster, at its root
    reach = np.zeros(n)                 # R of each cluster of two or more, at its root
    size = np.ones(n, dtype=np.intp)
    merged = True
    while merged:                       # the least fixed point of (2.)
        merged = False
        for p in range(pairs.shape[0]):
            i, j = pairs[p, 0], pairs[p, 1]
            if not moving[j]:
                continue
            a, b = _find(parent, i), _find(parent, j)
            if a == b:
                continue
            if size[a] == 1 and size[b] == 1:
                rel = np.hypot(vel[j, 0] - vel[i, 0], vel[j, 1] - vel[i, 1]) \
                    + delta[i] + delta[j]
            elif size[a] == 1:
                rel = np.hypot(vel[i, 0], vel[i, 1]) + delta[i] + reach[b]
            elif size[b] == 1:
                rel = reach[a] + np.hypot(vel[j, 0], vel[j, 1]) + delta[j]
            else:
                rel = reach[a] + reach[b]
            if dist[p] - 2.0 * r > rel * dt + eps:
                continue
            ra = reach[a] if size[a] > 1 else np.hypot(vel[i, 0], vel[i, 1]) + delta[i]
            rb = reach[b] if size[b] > 1 else np.hypot(vel[j, 0], vel[j, 1]) + delta[j]
            if size[a] < size[b]:
                a, b = b, a
            parent[b] = a
            size[a] += size[b]
            top[a] = max(top[a], top[b])
            reach[a] = max(ra, rb, top[a])
            merged = True

    touches_static = np.zeros(n, dtype=np.bool_)
    pair_bound = np.zeros(n)
    for p in range(pairs.shape[0]):
        i, j = pairs[p, 0], pairs[p, 1]
        a = _find(parent, i)
        if not moving[j]:               # a parked, crashed or failed robot
            if dist[p] - 2.0 * r <= top[a] * dt + eps:  # (top: V_i of a robot alone)
                touches_static[a] = True
            continue
        if _find(parent, j) != a or size[a] != 2:
            continue
        d = dist[p]
        wx, wy = vel[j, 0] - vel[i, 0], vel[j, 1] - vel[i, 1]
        w = np.hypot(wx, wy)
        spread = delta[i] + delta[j]
        bound = math.inf
        if d > 0.0:
            nx, ny = (pos[j, 0] - pos[i, 0]) / d, (pos[j, 1] - pos[i, 1]) / d
            toward = -(nx * wx + ny * wy)
            across = abs(nx * wy - ny * wx)
            turn = min(2.0, 2.0 * (w + spread) * dt / d, (across + spread) * dt / r)
            bound = max(0.0, toward + w * turn + spread)
        pair_bound[a] = min(bound, speed[i] + speed[j])
    for i in range(n):
        if moving[i]:
            a = _find(parent, i)
            if not touches_static[a] and _static_within(pos[i, 0], pos[i, 1], static,
                                                        r + top[a] * dt + eps):
                touches_static[a] = True

    fastest = 0.0
    for i in range(n):
        if not moving[i] or parent[i] != i:
            continue
        if size[i] >= 3 or (size[i] == 2 and touches_static[i]):
            fastest = max(fastest, 2.0 * top[i])
        elif size[i] == 2:
            fastest = max(fastest, pair_bound[i])
        elif touches_static[i]:
            fastest = max(fastest, top[i])
    return fastest
