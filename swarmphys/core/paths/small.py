"""The small-swarm step: a few compiled passes where the general step makes a dozen calls.

With nine robots the physics of a step costs about 30 µs, and every numpy or
numba call the step makes costs about a microsecond whatever its size, so the
general step (:class:`swarmphys.core.simulation.Simulation`) spent more time
joining its phases than in the engine. For swarms of up to :data:`SMALL_UP_TO`
robots that use only what this module models (the checks of :func:`refusal` and
the scenario model :data:`MODEL`), the simulation steps with :class:`SmallStep`, the
``small`` path's strategy (:mod:`swarmphys.core.paths.step_paths`), which runs five of its
phases in fewer calls:

- leader: the batch read, then one pass for the active robots, their mean
  (eq. 3) and every robot's estimate (everyone hears everyone);
- scan: the fast lidar's cast alone (the model has no noise, fault, robot frame or
  moving shape); the observations are made only when ``sim.sensed`` is read (at once
  when the group has registered sensors, which scan every step);
- behaviors: one pass for the goal direction, every behavior, the weighted
  sum (eq. 1/4), the clip to ``max_speed`` and the finite check, when the
  controller is the built-in one with built-in behaviors only
  (:func:`controller_refusal`); for any other (a learning environment's policy,
  a behavior registered from Python) the general phase, which calls the
  controller as the general step does, while the other phases stay this module's;
- arrivals: one test whether anyone arrives (then the general phase);
- metrics and end: one pass for the minimum gap, the speeds and their sum,
  the tally and the end rules in their order.

The faults, actuation, physics and events phases are the general step's own.
Each pass evaluates, robot by robot, exactly the expressions of the code it
stands for, in the same order (``leader._active_mean``,
``behaviors._goal_direction``, ``_avoid``, ``_keep_distance``,
``controller._add_weighted``, ``_clip``, ``_first_non_finite_row``,
``metrics._min_dist2``, ``_speeds`` and numpy's pairwise ``sum``,
``end_rules._tally``, ``_still``), so a run gives the same numbers bit for bit
on either path (``tests/core/test_small.py``, ``tests/test_golden.py``,
``tests/core/test_jit.py``; docs/notes/performance.md). The avoidance and its
readings (``falloff``, ``rays``, ``side``) are behaviors/builtin.py's own kernels
(``avoid_side``, ``avoid_magnitude``), called from the pass: every kernel's cache
key holds a digest of all kernel files (:mod:`swarmphys.jit`), so a caller in
another file recompiles when they change. These kernels are also the compiled
path's (:mod:`swarmphys.core.paths.whole_run`), which calls :func:`_leader_pass`,
:func:`_control_pass` and :func:`_book`.
"""

from __future__ import annotations

import math

import numpy as np

from ...behaviors import builtin as bh
from ...jit import kernel
from ...sensing import observations as seen
from ...sensing.lidar import CastLidar, StaticShapes
from ...sensing.observe import observe
from ...sensing.raycast import cast_scan
from ...spec import scenario as spec
from ..physics.world import World
from ..swarm.controller import Controller, non_finite, run_stopped
from ..swarm.end_rules import AllArrived, EndRules, MaxSteps, NoneActive, Stall
from ..swarm.status import ACTIVE, ALL_ARRIVED, ALL_DONE, MAX_STEPS, NON_FINITE, STALL
from .step_paths import Model, Scan

SMALL_UP_TO = 64
"""Swarms of at most this many robots take the small-swarm step (when :func:`refusal`
finds nothing it does not model); larger ones the general step, whose per-call
costs no longer matter there. At most 128: :func:`pairwise_sum`'s limit."""

_AVOID, _GOAL, _KEEP = 0, 1, 2
_TERMS = {"avoid_collision": (_AVOID, bh.avoid_collision),
          "move_to_goal": (_GOAL, bh.move_to_goal),
          "keep_distance": (_KEEP, bh.keep_distance)}
"""The behaviors modelled here: name → (code, the registered function it stands for)."""

_REASONS = (None, ALL_DONE, ALL_ARRIVED, MAX_STEPS, STALL)
"""End codes of :func:`_book` → end reasons, in the order :meth:`EndRules.of` checks them."""

MODEL = Model({
    spec.Scenario: {"name", "description", "seed", "dt", "max_steps", "physics", "arena",
                    "robots", "obstacles", "target", "leader", "behaviors", "collisions",
                    "stall", "communication", "faults", "learning"},
    spec.Physics: {"substeps", "max_overlap", "damping", "iterations", "substep_rule",
                   "contacts"},
    spec.Arena: {"size", "walls"},
    spec.Robots: {"count", "formation", "radius", "mass", "max_speed", "max_force",
                  "friction", "elasticity", "lidar", "clip"},
    spec.Lidar: {"rays", "range", "noise", "dropout"},   # a world-frame lidar all around
    spec.CircleObstacle: {"type", "center", "radius"},
    spec.BoxObstacle: {"type", "center", "size", "angle"},
    spec.PolygonObstacle: {"type", "points"},
    spec.WallObstacle: {"type", "points", "thickness"},
    spec.Target: {"center", "radius", "on_arrival"},
    spec.VirtualLeader: {"type"},
    spec.Communication: {"range", "loss"},
    spec.Stall: {"steps", "distance"},
}, opaque={"formation", "collisions", "learning", "behaviors", "faults"})
"""The scenario the small-swarm step models (:class:`~swarmphys.core.paths.step_paths.Model`):
every block with the keys it knows. Formations, collisions and the learning block are
not looked into: they change the start, the events or an environment, never the
arithmetic here; the behaviors, faults and the rest are checked by :func:`refusal`."""


def refusal(sim, model: Model = MODEL) -> str | None:
    """Why ``sim`` cannot take the small-swarm step, or None when it can (``model``: the
    scenario blocks and keys it models)."""
    sc, world = sim.scenario, sim.world
    if sc.grouped:
        return "robots as a list of groups"
    if world.count > min(SMALL_UP_TO, 128):
        return f"{world.count} robots (more than {SMALL_UP_TO})"
    if type(world) is not World or not world.rigid:
        return "contacts other than rigid"
    if sc.physics.substep_rule != "speed":
        return f"substep rule {sc.physics.substep_rule}"
    why = sensing_refusal(sim)
    if why is not None:
        return why
    if type(sim.end_rules) is not EndRules or [type(r) for r in sim.end_rules.rules] not in (
            [NoneActive, AllArrived, MaxSteps], [NoneActive, AllArrived, MaxSteps, Stall]):
        return "end rules other than the scenario's"
    return model.outside(sc)


def sensing_refusal(sim) -> str | None:
    """What both compiled paths (this step and the whole run) refuse of what a robot
    senses and hears: a lidar other than the cast one, noise or dropout, faults, and
    restricted communication; None when there is none of these."""
    sc = sim.scenario
    if type(sim.lidar) is not CastLidar:
        return f"the {sim.lidar.name} lidar"
    if sc.robots.lidar.noise > 0 or sc.robots.lidar.dropout > 0:
        return "lidar noise or dropout"
    if sc.faults:
        return "faults"
    if sc.communication.range is not None or sc.communication.loss > 0:
        return "restricted communication"
    return None


def controller_refusal(sim) -> str | None:
    """Why the behaviors phase of ``sim``'s small-swarm step is the general one (the
    controller's own ``command``, as the general step calls it), or None when it is
    this module's compiled pass: the built-in controller with built-in behaviors only."""
    if type(sim.controller) is not Controller:
        return f"the controller {type(sim.controller).__name__}"
    for name, fn, _, _ in sim.controller.terms:
        if name not in _TERMS or _TERMS[name][1] is not fn:
            return f"the behavior {name!r}"
    return None


def control_inputs(sc, lidar, controller) -> tuple:
    """What :func:`_control_pass` reads of a run besides its robots, from the scenario,
    its (world-frame) lidar and its built-in controller (None: no compiled pass, no
    terms): ((1, R) ray cosines and sines, the terms' codes and weights, perpendicular
    avoidance, the parameters in the pass's order). The small step, the whole run and
    its inputs built from a scenario alone (:mod:`swarmphys.core.paths.run_inputs`) all read
    them here."""
    cos_ray, sin_ray = seen.ray_directions(lidar.angles)  # (1, R): a world-frame lidar
    terms_of = controller.terms if controller is not None else []
    n = len(terms_of)
    terms = np.empty(n, dtype=np.int64)
    weights = np.empty(n)
    avoid_gain, perpendicular, goal_speed = 0.0, True, 0.0
    keep_gain, keep_distance = 0.0, math.nan
    falloff, sum_rays, by_obstacles = 0, False, False
    clip = controller.clip if controller is not None else None
    clip_code = -1 if clip is None else -2
    for k, (name, _, p, _) in enumerate(terms_of):
        terms[k], weights[k] = _TERMS[name][0], p.weight
        if name == clip:
            clip_code = k
        if name == "avoid_collision":
            avoid_gain, perpendicular = p.gain, p.mode == "perpendicular"
            falloff, sum_rays = bh.FALLOFFS[p.falloff], p.rays == "sum"
            by_obstacles = p.side == "obstacles"
        elif name == "move_to_goal":
            goal_speed = p.speed
        else:
            keep_gain = p.gain
            keep_distance = math.nan if p.distance is None else p.distance
    wrap = by_obstacles and seen.rays_wrap(lidar.angles)
    params = np.array([avoid_gain, goal_speed, keep_gain, keep_distance,
                       sc.robots.max_speed, bh.MIN_READING, bh.SIDE_EPS, falloff,
                       sum_rays, by_obstacles, lidar.spec.range, wrap,
                       clip_code], dtype=float)
    return cos_ray, sin_ray, terms, weights, perpendicular, params


class SmallStep:
    """The small path (:class:`~swarmphys.core.paths.step_paths.StepPath`): the phases of
    :class:`swarmphys.core.simulation.Simulation` that the small-swarm step runs its
    own way (module docstring), for one run."""

    name = "small"
    """Its ``step_path``."""
    model = MODEL
    """The scenario blocks and keys it models (:func:`refusal` checks the rest)."""

    @classmethod
    def refusal(cls, sim) -> str | None:
        """Why ``sim``'s run is outside this path's model (:func:`refusal`), or None."""
        return refusal(sim, cls.model)

    def __init__(self, sim) -> None:
        self.sim = sim
        sc = sim.scenario
        self.target = np.asarray(sc.target.center, dtype=float)
        lidar = sim.lidar
        self.compiled = controller_refusal(sim) is None
        """The behaviors phase is :func:`_control_pass`; else the general one, which calls
        the controller (a learning environment's policy, say) as the general step does."""
        (cos_ray, sin_ray, self.terms, self.weights, self.perpendicular, self.params) = \
            control_inputs(sc, lidar, sim.controller if self.compiled else None)
        self.cos_ray, self.sin_ray = cos_ray[0], sin_ray[0]
        """The rays' world-frame directions; :attr:`params`: those of :func:`_control_pass`,
        in its order."""
        self._cast = (cos_ray, sin_ray, lidar.radius, lidar.radius + lidar.spec.range,
                      StaticShapes(sim.world))
        """What ``CastLidar.scan`` hands :func:`cast_scan` besides the robots: the rays, the
        lidar's radius and reach, the static shapes (the model has no others)."""
        self.target_radius = sc.target.radius
        stall = [r for r in sim.end_rules.rules if isinstance(r, Stall)]
        self.stall = stall[0] if stall else None
        self.max_steps = sc.max_steps
        self._no_ring = np.empty((1, sim.world.count, 2))
        self._reason: str | None = None
        self.world = sim.world
        self.radius = sim.world.radius   # robots of one group: one radius for the run
        self.radii = np.ascontiguousarray(sim.world.radii, dtype=np.float64)
        self._lead = self.target
        self._pos = self._readings = None

    def phases(self, general: dict) -> tuple[tuple, ...]:
        """The simulation's phases, (name, function) in order, with this step's in place
        of the general ones (``general``: name → the simulation's own, in order)."""
        mine = {"leader": self.leader, "scan": self.scan, "arrivals": self.arrivals,
                "metrics": self.metrics, "end": self.end}
        if self.compiled:
            mine["behaviors"] = self.behaviors
        self._arrivals = general["arrivals"]
        return tuple((p, mine.get(p, run)) for p, run in general.items())

    # --- the phases -------------------------------------------------------------

    def leader(self) -> None:
        sim = self.sim
        world = sim.world
        pos, vel = world.positions(), world.velocities()
        point, idx, est, has = _leader_pass(pos, sim.status)
        m = len(idx)
        self._lead = point if m else self.target   # every robot's leader (or none)
        if not m:
            point = None
        sim.leader_position = point
        sim.metrics.leader_spread.update_exact(m, point)
        sim.state.begin(pos, vel, idx, est, has)

    def scan(self) -> None:
        """The fast lidar's cast alone (``CastLidar.scan`` for static shapes):
        :func:`refusal` leaves no noise, dropout or lidar fault, no moving or pushable
        obstacle, and a world-frame lidar (what ``Simulation.sense`` would add is
        nothing). The Observations are made only when someone reads ``sim.sensed`` (the
        compiled behaviors pass reads the arrays), unless the group has registered
        sensors: those scan every step, here as in the general step."""
        now = self.sim.state
        self._pos = pos = now.rows(now.positions)
        ux, uy, radius, reach, s = self._cast
        self._readings = cast_scan(now.robots, pos, now.positions, self.radii, ux, uy, radius,
                                   reach, s.circles, s.segments, s.polys, s.poly_count,
                                   s.poly_box)
        self._swarm = (now.positions, now.robots)
        if self.sim.sensors[0]:   # a registered sensor scans every step, as in the general step
            now.sensed = self._observations()
        else:
            now.sense_later(self._observations)

    def _observations(self) -> seen.Observations:
        """The step's Observations, through :func:`~swarmphys.sensing.observe.observe`
        with the readings the scan took."""
        now, sim = self.sim.state, self.sim
        return observe(sim, now.robots, 0, self._pos, now.rows(now.velocities),
                       now.rows(now.leader), now.rows(now.has_leader),
                       now.rows(sim.ref_distance), self.target, readings=self._readings,
                       swarm=self._swarm)

    def behaviors(self) -> None:
        sim = self.sim
        now = sim.state
        idx, pos, readings, lead = now.robots, self._pos, self._readings, self._lead
        command, bad = _control_pass(
            readings, self.cos_ray, self.sin_ray, pos, lead[0], lead[1], len(idx) > 0,
            self.target, now.rows(sim.ref_distance), self.terms, self.weights,
            self.perpendicular, self.params)
        if bad >= 0:
            sim.end_reason = NON_FINITE
            raise run_stopped(sim.steps + 1, idx, non_finite(command, bad)) from None
        sim.last_scan = Scan(idx, readings, command)

    def arrivals(self) -> None:
        sim = self.sim
        if _arriving(sim.world.positions(), self.target, self.target_radius, sim.status,
                     sim.arrival_step):
            self._arrivals()

    def metrics(self) -> None:
        sim = self.sim
        world = sim.world
        pos = sim.positions = world.positions()
        stall = self.stall
        ring = stall.ring if stall is not None else self._no_ring
        window, distance = (stall.window, stall.distance) if stall is not None else (0, 0.0)
        gap, speed_sum, count, code = _book(
            pos, world.velocities(), world.in_world, sim.status, sim.arrival_step,
            self.radius, sim.steps, self.max_steps, stall is not None, ring, window,
            distance)
        sim.metrics.add_step(gap, speed_sum, count)
        self._reason = _REASONS[code]

    def end(self) -> None:
        if self._reason is not None:
            self.sim.end_reason = self._reason


# --- the passes -------------------------------------------------------------------


@kernel(inline="always")
def _leader_pass(positions, status):
    """The leader of every robot when everyone hears everyone (leader.py's
    ``estimate_all``): (the mean of the active robots (2,), summed row by row as
    ``_active_mean`` sums them; the active robots' indices; (N, 2) every robot's
    estimate, the mean; (N,) has a leader), zero and False when none is active."""
    n = positions.shape[0]
    point, idx = np.zeros(2), np.empty(n, dtype=np.intp)
    est, has = np.zeros((n, 2)), np.zeros(n, dtype=np.bool_)
    return point, idx[:_leader_into(positions, status, point, idx, est, has)], est, has


@kernel(inline="always")
def _leader_into(positions, status, point, idx, est, has):
    """:func:`_leader_pass` written into ``point`` (2,), ``idx`` (N,), ``est`` (N, 2) and
    ``has`` (N,), every entry (arrays the compiled run makes once a run): returns how
    many robots are active, the first entries of ``idx``."""
    n = positions.shape[0]
    sx = sy = 0.0
    count = 0
    for i in range(n):
        if status[i] == ACTIVE:
            if count == 0:
                sx, sy = positions[i, 0], positions[i, 1]
            else:
                sx += positions[i, 0]
                sy += positions[i, 1]
            idx[count] = i
            count += 1
    point[0] = point[1] = 0.0
    if count:
        point[0], point[1] = sx / count, sy / count
    for i in range(n):
        est[i, 0], est[i, 1] = point[0], point[1]
        has[i] = count > 0
    return count


@kernel
def _arriving(pos, center, radius, status, arrival_step):
    """Some robot arrives now: simulation.py's ``_new_arrivals`` finds one."""
    for i in range(pos.shape[0]):
        if status[i] == ACTIVE and arrival_step[i] < 0 and \
                within(pos[i, 0] - center[0], pos[i, 1] - center[1], radius):
            return True
    return False


WITHIN_MARGIN = 1e-12
"""Relative margin of :func:`within`'s test on the squares, far above their rounding
(a few 1e-16) and far below any distance that matters."""


@kernel
def within(dx, dy, radius):
    """``np.hypot(dx, dy) <= radius``, the same answer, with libm's ``hypot`` called only
    when ``dx² + dy²`` lies within :data:`WITHIN_MARGIN` of ``radius²`` (a robot's
    arrival or stall test is far from its edge in almost every step). The squares'
    rounding (≤ 2⁻⁵² relative) and ``hypot``'s (< 1 ulp) cannot cross the margin; the
    shortcut is taken only for a radius in [1e-140, 1e140], where neither square
    underflows nor overflows near the edge, and NaN takes ``hypot``."""
    if 1e-140 <= radius <= 1e140:
        d2, r2 = dx * dx + dy * dy, radius * radius
        if d2 <= r2 * (1.0 - WITHIN_MARGIN):
            return True
        if d2 >= r2 * (1.0 + WITHIN_MARGIN):
            return False
    return np.hypot(dx, dy) <= radius


@kernel(inline="always")
def _control_pass(readings, cos_ray, sin_ray, positions, lx, ly, has, target, ref, terms,
                  weights, perpendicular, params):
    """The controller's command (M, 2) and the first robot whose command is not finite
    (−1: none): :func:`_control_into` of a new array."""
    out = np.empty((readings.shape[0], 2))
    return out, _control_into(out, readings, cos_ray, sin_ray, positions, lx, ly, has, target,
                              ref, terms, weights, perpendicular, params)


@kernel(inline="always")
def _control_into(out, readings, cos_ray, sin_ray, positions, lx, ly, has, target, ref, terms,
                  weights, perpendicular, params):
    """The controller's command written into ``out[:M]``; returns the first robot whose
    command is not finite (−1: none). For each robot, every behavior of ``terms`` (codes, in the
    controller's order) as behaviors/builtin.py computes it, ``total += weight · v`` in that
    order from zero (eq. 1/4), then clipped to ``max_speed`` (controller.py).
    Every robot's leader is (lx, ly) (everyone hears everyone). The avoidance is
    behaviors/builtin.py's own rule (``avoid_side``, ``avoid_magnitude``), with its readings.
    ``params``: the avoidance gain, the goal speed, the keep-distance gain and
    distance (NaN: each robot's ``ref``), ``max_speed``, ``MIN_READING``, ``SIDE_EPS``
    (kept in their slots, read by behaviors/builtin.py's kernels themselves), the falloff code,
    ``rays: sum``, ``side: obstacles``, the lidar range, whether the rays wrap, and
    ``robots.clip`` (−1 the sum, −2 nothing, k ≥ 0 the term of ``terms[k]``)."""
    avoid_gain, goal_speed, keep_gain, keep_distance = params[0], params[1], params[2], params[3]
    max_speed = params[4]
    falloff, sum_rays, by_obstacles = int(params[7]), params[8] != 0.0, params[9] != 0.0
    lidar_range, wrap, clip = params[10], params[11] != 0.0, int(params[12])
    m, rays = readings.shape
    gx = gy = 0.0
    dx, dy = target[0] - lx, target[1] - ly
    norm = np.hypot(dx, dy)
    if has and norm > 0:
        gx, gy = dx / norm, dy / norm
    bad = -1
    for i in range(m):
        tx = ty = 0.0
        for t in range(terms.shape[0]):
            vx = vy = 0.0
            if terms[t] == 0:  # avoid_collision: behaviors._avoid, its readings included
                r = readings[i]
                k, d = 0, r[0]
                for j in range(1, rays):
                    if r[j] < d:
                        k, d = j, r[j]
                if math.isfinite(d):
                    side = 1.0
                    if perpendicular:
                        side = bh.avoid_side(r, cos_ray, sin_ray, k, gx, gy, by_obstacles,
                                             wrap)
                    if not sum_rays:
                        mag = bh.avoid_magnitude(d, avoid_gain, falloff, lidar_range)
                        if perpendicular:
                            vx, vy = mag * (side * -sin_ray[k]), mag * (side * cos_ray[k])
                        else:
                            vx, vy = mag * -cos_ray[k], mag * -sin_ray[k]
                    else:
                        for j in range(rays):
                            if not math.isfinite(r[j]):
                                continue
                            mag = bh.avoid_magnitude(r[j], avoid_gain, falloff, lidar_range)
                            if perpendicular:
                                vx += mag * (side * -sin_ray[j])
                                vy += mag * (side * cos_ray[j])
                            else:
                                vx += mag * -cos_ray[j]
                                vy += mag * -sin_ray[j]
            elif terms[t] == 1:  # move_to_goal: speed × the goal direction
                vx, vy = goal_speed * gx, goal_speed * gy
            else:  # keep_distance: behaviors._keep_distance
                rx, ry = lx - positions[i, 0], ly - positions[i, 1]
                dist = np.hypot(rx, ry)
                if has and dist > 0:
                    r = ref[i] if math.isnan(keep_distance) else keep_distance
                    f = keep_gain * (dist - r) / dist
                    vx, vy = f * rx, f * ry
            if t == clip:   # robots.clip: this weighted term alone is clipped
                cx, cy = 0.0 + weights[t] * vx, 0.0 + weights[t] * vy
                speed = np.hypot(cx, cy)
                scale = max_speed / speed if speed > max_speed else 1.0
                tx += cx * scale
                ty += cy * scale
            else:
                tx += weights[t] * vx
                ty += weights[t] * vy
        if clip == -1:   # robots.clip: sum
            speed = np.hypot(tx, ty)
            scale = max_speed / speed if speed > max_speed else 1.0
            out[i, 0], out[i, 1] = tx * scale, ty * scale
        else:
            out[i, 0], out[i, 1] = tx, ty
        if bad < 0 and not (math.isfinite(out[i, 0]) and math.isfinite(out[i, 1])):
            bad = i
    return bad


@kernel(inline="always")
def pairwise_sum(a, n):
    """numpy's pairwise sum of ``a[:n]`` for n ≤ 128 (``np.add.reduce`` on contiguous
    doubles: a plain loop below 8 values, eight accumulators up to 128; it halves
    longer arrays, which a small swarm never has), so the mean speed has the
    general step's bits."""
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[i]
        return res
    r0, r1, r2, r3, r4, r5, r6, r7 = a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7]
    i = 8
    while i < n - n % 8:   # the eight accumulators as scalars: no array a call
        r0, r1, r2, r3 = r0 + a[i], r1 + a[i + 1], r2 + a[i + 2], r3 + a[i + 3]
        r4, r5, r6, r7 = r4 + a[i + 4], r5 + a[i + 5], r6 + a[i + 6], r7 + a[i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[i]
        i += 1
    return res


@kernel(inline="always")
def _book(pos, vel, in_world, status, arrival_step, radius, steps, max_steps, has_stall,
          ring, window, distance):
    """The metrics and the end rules of a step: (minimum gap of the robots in the world,
    m; the active robots' speed sum, m/s, and count; end code of :data:`_REASONS`).

    As metrics.py (``_min_dist2`` over all pairs, ``_speeds``, numpy's sum) and
    end_rules.py (``_tally``; the rules in order, the stall ring written only when
    the earlier rules did not end the run, ``_still``)."""
    n = pos.shape[0]
    best = np.inf
    for i in range(n):
        if in_world[i]:
            for j in range(i + 1, n):
                if in_world[j]:
                    dx, dy = pos[j, 0] - pos[i, 0], pos[j, 1] - pos[i, 1]
                    best = min(best, dx * dx + dy * dy)
    gap = math.sqrt(best) - 2 * radius if best < np.inf else np.inf
    speeds = np.empty(n)
    count = left = 0
    for i in range(n):
        if status[i] == ACTIVE:
            speeds[count] = np.hypot(vel[i, 0], vel[i, 1])
            count += 1
            if arrival_step[i] < 0:
                left += 1
    speed_sum = pairwise_sum(speeds, count)
    if count == 0:
        return gap, speed_sum, count, 1
    if left == 0:
        return gap, speed_sum, count, 2
    if steps >= max_steps:
        return gap, speed_sum, count, 3
    if has_stall:
        slot = steps % ring.shape[0]
        for i in range(n):
            ring[slot, i, 0], ring[slot, i, 1] = pos[i, 0], pos[i, 1]
        if steps >= window:
            before = ring[(steps - window) % ring.shape[0]]
            for i in range(n):
                if status[i] == ACTIVE and not \
                        within(pos[i, 0] - before[i, 0], pos[i, 1] - before[i, 1], distance):
                    return gap, speed_sum, count, 0
            return gap, speed_sum, count, 4
    return gap, speed_sum, count, 0
