"""The compiled path: a whole kinematic run in one compiled call (issue 22).

For a scenario inside its model (:func:`refusal`: ``physics.contacts: kinematic``,
up to :data:`UP_TO` robots of one group, the built-in behaviors and controller, a
virtual leader everyone hears, over any ``leader.over`` reading, a noiseless
world-frame lidar, circle, box and polygon obstacles, walls and the arena border, no
faults),
:func:`_run` steps the whole run in one numba call: the leader, the scan, the
behaviors, the kinematic move in substeps, the contacts with their events, episodes
and crashes, the arrivals, the metrics and the end rules, in the order and with the
arithmetic of the general step, calling the very kernels that step calls
(``small._leader_pass``, ``raycast.cast_scan``, ``small._control_pass`` in the forms
that write into arrays made once a run, ``_leader_into``, ``cast_scan_into`` and
``_control_into``, which those call too; ``small._book``), inlined into it. So the
report, the events and the trajectory are those of the general kinematic path, bit
for bit (tests/core/test_whole_run.py, tests/test_golden.py).

**Contacts** are pymunk's, reproduced: per substep, a robot that moves and a
shape it could touch (another robot in the world that does not move as well,
an obstacle circle, box or polygon, a wall segment) touch when their bounding boxes intersect
(``cpBBIntersects``) and Munk2D's narrow phase finds a contact:

- circle–circle (``CircleToCircle``): ``|c₂ − c₁|² < (r₁ + r₂)²``, normal
  ``n = (c₂ − c₁) · (1/|c₂ − c₁|)`` (``(1, 0)`` at distance 0), point ``c₁ + n·r₁``;
- circle–segment (``CircleToSegment``): the closest point ``q = a + (b − a)·t``,
  ``t = clamp₀₁(((b − a)·(c − a)) / |b − a|²)``, then ``|q − c|² < (r + r_s)²``,
  ``n = (q − c) · (1/|q − c|)``, point ``c + n·r``;
- circle–polygon (``CircleToPoly``; boxes and polygons): GJK (``GJKRecurse``, EPA,
  ``ClosestPointsNew``) on the polygon's vertices minus c, from the collision id the
  broad phase cached for the pair, touching when the distance ``d ≤ r + ρ``, normal
  the edge's ``rperp(δ)·(1/(|δ| + DBL_MIN))`` or, at a vertex, ``p·(1/(|p| + DBL_MIN))``,
  point ``LerpT(c, c, t) + n·r`` (:mod:`~swarmphys.core.paths.poly_contact`, which also keeps
  the cached id and the robot's fattened leaf box as pymunk's tree does);

and the event's point is pymunk's ``point_a``, ``p + (q − p)`` for the robot's body
position p and the contact point q. A begin comes where a pair starts touching and a
separate where it stops, in the same substep as pymunk's (all the substep's
begins before its separates, as ``cpSpaceStep`` calls them).

Two things of an event are pymunk's broad phase's own choice: which of two
robots is the arbiter's first shape (its ``point_a`` is on that robot), and the
order of the begins that one substep reports. A run with a robot–robot event,
or with two begins in one substep, therefore has its events up to the last such
step taken from pymunk itself: the recorded commands are replayed through the
world's own space with the run's :class:`~swarmphys.core.records.events.CollisionRecorder`
(only the detection: a few µs a step), checked against the kernel's events, and
the later episodes numbered on.
"""

from __future__ import annotations

import math
import weakref

import numpy as np
import pymunk
import pymunk.batch as pb
from pymunk._chipmunk_cffi import lib as _chipmunk

from ... import jit
from ...behaviors import builtin as bh
from ...jit import kernel, parallel_kernel, prange
from ...sensing.lidar import StaticShapes
from ...sensing.raycast import cast_scan_into
from ...spec import scenario as spec
from ..physics.world import WALL, Entity
from ..records.events import CATEGORIES, CollisionEvent, _Pair
from ..swarm.end_rules import EndRules, Stall
from ..swarm.leader import OVER, _active_mean, leader_members
from ..swarm.status import ACTIVE, Status
from . import small
from .poly_contact import POLY_HEAD, circle_to_poly, fattened
from .run_inputs import poly_rows
from .step_paths import Scan

ARRIVED, CRASHED = int(Status.ARRIVED), int(Status.CRASHED)

UP_TO = 64
"""The compiled run models swarms of at most this many robots."""

(STEPS, EPISODES, N_EV, N_CRASH, FLAGGED, SPEED_COUNT, SPREAD_STEPS, ROBOT_STEPS, MAX_SUB,
 NSUB, CODE, WITHOUT) = range(12)
N_INTS = 12
"""The slots of a world's counters (``ints``, int64) that :func:`_act` reads and writes:
steps run, episodes opened, events and crashes written, the last step with a
robot–robot begin or two begins in one substep, the speed count, the leader-spread steps
and robot-steps, the most substeps, the last step's substeps, its end code and the
robot-steps without a leader (``leader.over`` with no member left)."""
MIN_SEP, SPEED_SUM = 0, 1
"""The slots of a world's float counters (``floats``): the minimum gap, the speed sum."""

_ON_ARRIVAL = {"remove": 0, "stop": 1, "continue": 2}

fallbacks = [0]
"""Runs the compiled path handed back to the general step (a non-finite command, or
events that pymunk's replay did not confirm); the tests check it stays 0."""


def refusal(sim) -> str | None:
    """Why ``sim``'s run is outside the compiled run's model, or None when it is inside.
    The reasons are public: ``swarmphys run --step compiled`` prints them."""
    from ..physics.contacts import KinematicWorld
    from .run_inputs import WorldFacts

    sc, world = sim.scenario, sim.world
    if type(world) is not KinematicWorld and type(world) is not WorldFacts:
        return "contacts other than kinematic" if world.rigid else \
            f"the world {type(world).__name__}"
    if sc.grouped:
        return "robots as a list of groups"
    if world.count > UP_TO:
        return f"{world.count} robots (more than {UP_TO})"
    if world.steered:
        return "a steered drive"
    why = small.sensing_refusal(sim)
    if why is not None:
        return why
    if any(sim.sensors):
        return "registered sensors (the compiled run scans none)"
    if type(sim.end_rules) is not EndRules or [type(r) for r in sim.end_rules.rules][3:] \
            not in ([], [Stall]) or len(sim.end_rules.rules) < 3:
        return "end rules other than the scenario's"
    why = small.controller_refusal(sim)
    if why is not None:
        return why
    for name, _, p, _ in sim.controller.terms:
        why = MODEL.outside(p, f"behaviors.{name}")
        if why is not None:
            return why
    why = MODEL.outside(sc.collisions, "collisions")
    if why is not None:
        return why
    for s in world.wall_shapes + [s for g in world.obstacle_shapes for s in g]:
        if not isinstance(s, (pymunk.Circle, pymunk.Segment, pymunk.Poly)):
            return f"a {type(s).__name__} shape"
    return MODEL.outside(sc)


MODEL = small.MODEL.extended({
    spec.Physics: {"detection"}, spec.VirtualLeader: {"over"},
    bh.AvoidCollisionParams: {"weight", "gain", "mode", "falloff", "rays", "side"},
    bh.MoveToGoalParams: {"weight", "speed"},
    bh.KeepDistanceParams: {"weight", "gain", "distance"},
    spec.Collisions: {"crash_speed", "debounce_steps", "on_crash"},
    spec.CrashSpeeds: {"robot_robot", "robot_obstacle", "robot_wall"}})
"""The scenario blocks and keys the compiled run models: the small step's
(:data:`small.MODEL`), ``physics.detection``, ``leader.over``, and the keys of the
built-in behaviors' parameters and of ``collisions`` (which the scenario's own check
leaves opaque: :func:`refusal` asks about each behavior's block and ``collisions``
itself). The one list of what the compiled paths know."""


class Inputs:
    """Everything :func:`_run` reads, as arrays: of a simulation at step 0
    (``Inputs(sim)``), or of a scenario alone, with no Simulation and no pymunk world
    (:func:`inputs_of`, which fills an ``Inputs()``): the same bits
    (tests/core/test_run_inputs.py)."""

    def __init__(self, sim=None, *, inside: bool = False) -> None:
        """``inside``: ``refusal(sim)`` is None (so the controller is the built-in one)."""
        if sim is None:
            return
        sc, world = sim.scenario, sim.world
        self.pos = np.array(world.positions(), dtype=float)
        self.radius = float(world.radius)
        self.radii = np.ascontiguousarray(world.radii, dtype=np.float64)
        st = StaticRows.of(world)
        self.circles, self.segments = st.circles, st.segments
        self.polys, self.poly_count, self.poly_box = st.polys, st.poly_count, st.poly_box
        self.entities = st.entities
        self.contact_circles, self.contact_segments = st.contact_circles, st.contact_segments
        self.contact_polys = st.contact_polys
        controller = sim.controller if inside or small.controller_refusal(sim) is None \
            else None
        self.finish(sc, sim.lidar, controller, sim.collisions.crash_speed, sim.end_rules,
                    sim.ref_distance)

    @staticmethod
    def keep(sim) -> Inputs:
        """``Inputs(sim, inside=True)``, built with the Simulation (at its start or reset)
        and kept for its ``run()`` (:meth:`at_start`)."""
        inputs = Inputs(sim, inside=True)
        inputs._sources, inputs._key = _sources(sim)
        _KEPT[sim] = inputs
        return inputs

    @staticmethod
    def at_start(sim) -> Inputs:
        """``Inputs(sim, inside=True)`` for ``sim``'s run, the same bits: the inputs
        :meth:`keep` made with the Simulation, with the robots' positions read again,
        while what the rest was read from is the same (the scenario, the world and its
        :class:`StaticRows`, the lidar, the controller and each of its terms, the end
        rules and their rules, the reference distances: the same objects, which a reset
        or a part replaced changes; and the same controller clip, stall distances and
        crash thresholds), else built again. An array changed in place is not seen
        (docs/notes/performance.md, "perf9's whole run, the third cut")."""
        kept = _KEPT.get(sim)
        if kept is None or kept._key != _sources(sim)[1]:
            return Inputs.keep(sim)
        kept.pos = np.array(sim.world.positions(), dtype=float)
        kept.args = (kept.pos, *kept.args[1:])
        return kept

    def finish(self, sc, lidar, controller, crash_speed: dict, end_rules: EndRules,
               ref: np.ndarray) -> None:
        """The inputs the world does not hold, from the run's lidar, built-in controller
        (None: commands from outside, a learning environment's), crash thresholds
        (category → m/s or None), end rules and reference distances (m), then
        :attr:`args`."""
        self.target = np.asarray(sc.target.center, dtype=float)
        self.ux, self.uy = lidar._ux, lidar._uy
        self.reach = lidar.radius + lidar.spec.range
        self.lidar_radius = float(lidar.radius)
        cos_ray, sin_ray, self.terms, self.weights, self.perpendicular, self.params = \
            small.control_inputs(sc, lidar, controller)
        self.cos_ray, self.sin_ray = cos_ray[0], sin_ray[0]
        self.ref = np.ascontiguousarray(ref, dtype=float)
        thr = crash_speed
        self.crash = np.array([math.nan if thr[c] is None else thr[c] for c in CATEGORIES])
        self.debounce = sc.collisions.debounce_steps
        stall = [r for r in end_rules.rules if isinstance(r, Stall)]
        self.has_stall = bool(stall)
        self.window = stall[0].window if stall else 0
        self.max_steps = sc.max_steps
        self.stall_distance = stall[0].distance if stall else 0.0
        self.on_arrival = _ON_ARRIVAL[sc.target.on_arrival]
        self.args = (self.pos, self.radius, self.radii, sc.dt, sc.max_steps, self.target,
                     sc.target.radius, self.on_arrival, self.ux, self.uy, self.reach,
                     self.lidar_radius, self.circles, self.segments, self.polys,
                     self.poly_count, self.poly_box, self.cos_ray, self.sin_ray, self.terms,
                     self.weights, self.perpendicular, self.params, self.ref,
                     self.contact_circles, self.contact_segments, self.contact_polys,
                     self.crash, self.debounce,
                     self.has_stall, self.window, self.stall_distance, spec.MAX_SUBSTEPS,
                     sc.collisions.on_crash == "stop", sc.physics.detection == "step",
                     OVER[getattr(sc.leader, "over", "active")])


class StaticRows:
    """A world's static shapes as :class:`Inputs` holds them: the lidar's rows
    (:class:`~swarmphys.sensing.lidar.StaticShapes`: ``circles``, ``segments``,
    ``polys``, ``poly_count``, ``poly_box``) and the contact rows (``contact_circles``,
    ``contact_segments``, ``contact_polys``, each shape's entity code and category,
    ``entities`` each code's entity).

    They do not change while the shapes do not, so :meth:`of` builds them once per
    world and shape list: ``Simulation`` asks for them when it is built, for a run on
    the compiled path, and ``Inputs(sim)`` reuses them (docs/notes/performance.md,
    "perf9's whole run"). The cache is keyed on the shapes themselves (the world's
    ``wall_shapes`` and ``obstacle_shapes`` lists, compared shape by shape): a shape
    added to or taken from those lists is seen. A shape's geometry cannot change
    through pymunk's API but its ``unsafe_set_*`` methods, which the cache, like the
    lidar's own, does not see."""

    def __init__(self, world, key: tuple) -> None:
        self.key = key
        st = StaticShapes(world)
        self.circles, self.segments = st.circles, st.segments
        self.polys, self.poly_count, self.poly_box = st.polys, st.poly_count, st.poly_box
        self.entities: list = []
        codes: dict = {}
        circles, segments, polys = [], [], []
        for s in key:
            e = world.entity_of[s]
            code = codes.setdefault(e, len(codes))
            if code == len(self.entities):
                self.entities.append(e)
            cat = 2 if s.collision_type == WALL else 1
            if isinstance(s, pymunk.Circle):
                circles.append((*s.offset, s.radius, code, cat))
            elif isinstance(s, pymunk.Poly):
                polys.append((np.array([tuple(v) for v in s.get_vertices()]), s.radius, code,
                              cat))
            else:
                segments.append((*s.a, *s.b, *s.normal, s.radius, code, cat))
        self.contact_circles = np.array(circles, dtype=float).reshape(-1, 5)
        self.contact_segments = np.array(segments, dtype=float).reshape(-1, 9)
        self.contact_polys = poly_rows(polys)

    @staticmethod
    def of(world) -> StaticRows:
        """``world``'s rows, built on the first call and again whenever its shapes differ
        from those they were built from. The arrays are shared: read them only."""
        key = (*world.wall_shapes, *[s for g in world.obstacle_shapes for s in g])
        rows = _STATIC_ROWS.get(world)
        if rows is None or rows.key != key:
            rows = _STATIC_ROWS[world] = StaticRows(world, key)
        return rows


_STATIC_ROWS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
"""Each live world's :class:`StaticRows` (:meth:`StaticRows.of`)."""

_KEPT: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
"""Each live Simulation's :class:`Inputs`, made with it (:meth:`Inputs.keep`)."""


def _sources(sim) -> tuple[tuple, tuple]:
    """What :class:`Inputs` reads of ``sim`` besides the robots' positions: (the objects,
    a key of their ids, the controller's clip, the stall rules' distances and the crash
    thresholds). The objects include each of the controller's terms (a list's entries: a
    behavior's frozen parameters are changed by replacing its term). The kept inputs
    hold the objects, so their ids name no other object while they live."""
    rules, controller = sim.end_rules, sim.controller
    objects = (sim.scenario, sim.world, StaticRows.of(sim.world), sim.lidar, controller,
               *getattr(controller, "terms", ()), rules, *rules.rules, sim.ref_distance)
    return objects, (*map(id, objects), getattr(controller, "clip", None),
                     *(r.distance for r in rules.rules if isinstance(r, Stall)),
                     *sim.collisions.crash_speed.items())


def inputs_of(sc) -> Inputs | None:
    """``Inputs(Simulation(sc))``, bit for bit, built without the Simulation and its
    pymunk world (:class:`~swarmphys.core.paths.run_inputs.Start`); None when the run is
    outside the model or only its Simulation can tell: then build the Simulation.
    Raises the ScenarioError ``Simulation(sc)`` raises for a start outside the arena or
    robots that overlap."""
    from .run_inputs import Start

    start = Start.of(sc)
    if start is None or refusal(start) is not None:
        return None
    inputs = Inputs()
    start.fill(inputs)
    return inputs


def watched(sim) -> bool:
    """Something watches ``sim``'s steps that the compiled run cannot stand in for: an
    observer other than the timer, the trajectory recorder and event feeds."""
    if not _UNWATCHING:
        from ..records.events import EventFeed
        from ..records.observers import WallTimer
        from ..records.trajectory import TrajectoryRecorder

        _UNWATCHING.extend(((WallTimer, TrajectoryRecorder), EventFeed))
    exact, feed = _UNWATCHING
    for ob in sim._observers:
        if type(ob) in exact or isinstance(ob, feed):
            continue
        return True
    return False


_UNWATCHING: list = []
"""The observer types a whole run stands in for (:func:`watched`), imported on its
first call: the timer and trajectory recorder exactly, and event feeds."""


def run(sim) -> bool:
    """Run ``sim`` (at step 0, inside the model) to its end in one compiled call and
    leave it as the stepwise run would: True; False (nothing changed) when the run
    must take the general step after all (:data:`fallbacks`)."""
    timer = sim.timer
    start, compiling = timer.clock(), jit.seconds()
    inputs = Inputs.at_start(sim)
    record = sim.trajectory is not None
    out = _run(*inputs.args, record)
    if out[0] < 0:   # a non-finite command: the general step raises its error
        fallbacks[0] += 1
        return False
    result = _Result(out, inputs)
    if result.flagged_last > 0 and not _replay(sim, inputs, result):
        fallbacks[0] += 1
        sim._start()
        return False
    _fill(sim, inputs, result)
    timer.wall_time += timer.clock() - start - (jit.seconds() - compiling)
    sim.step_path = "compiled"
    for ob in sim._observers:
        if "end" in ob.phases and ob is not timer and ob is not sim.trajectory:
            ob.on_phase(sim, "end")
    return True


class _Result:
    """:func:`_run`'s outputs by name."""

    def __init__(self, out, inputs: Inputs) -> None:
        (self.steps, self.code, self.status, self.arrival_step, self.pos, self.crash_steps,
         self.crash_robots, self.ev_int, self.ev_float, self.n_events, self.min_sep,
         self.speed_sum, self.speed_count, self.spread_steps, self.robot_steps,
         self.max_substeps, self.substeps, self.leader, self.has_leader, self.idx,
         self.readings, self.command, self.applied, self.start_log, self.traj_pos,
         self.traj_status,
         self.traj_leader, self.traj_readings, self.flagged_last, self.without) = out
        self.n_crashes = len(self.crash_steps)


def _other(inputs: Inputs, code: int, n: int):
    return Entity("robot", code) if code < n else inputs.entities[code - n]


def _events(inputs: Inputs, res: _Result, n: int, after: int) -> list[tuple]:
    """The kernel's events of steps > ``after``: (event, pair key, new episode)."""
    rows = []
    for k in range(res.n_events):
        step, cat, robot, other, _, new, crash = (int(v) for v in res.ev_int[k])
        if step <= after:
            continue
        x, y, speed = res.ev_float[k]
        eb = _other(inputs, other, n)
        ev = CollisionEvent(step=step, category=CATEGORIES[cat], robot=robot, other=str(eb),
                            x=float(x), y=float(y), normal_speed=float(speed), impulse=0.0,
                            episode=int(res.ev_int[k, 4]), crash=bool(crash))
        rows.append((ev, (Entity("robot", robot), eb), bool(new)))
    return rows


def _replay(sim, inputs: Inputs, res: _Result) -> bool:
    """Steps 1 … ``res.flagged_last`` again through the world's pymunk space and the
    run's collision recorder, with the positions the kernel moved the robots to: pymunk's
    own events of those steps (their order and robot–robot points). Only the detection
    runs: each substep writes the positions (:func:`_substep_positions`, the arithmetic
    of ``contacts._positions``) and steps the space, as ``KinematicWorld.step`` does.
    False when pymunk's events differ from the kernel's in anything but their order
    within a step and their points."""
    world, rec = sim.world, sim.collisions
    space = world.space
    dt = sim.scenario.dt
    changes: dict[int, list[tuple[int, str]]] = {}
    if sim.scenario.collisions.on_crash == "stop":
        for s, i in zip(res.crash_steps.tolist(), res.crash_robots.tolist()):
            changes.setdefault(s, []).append((i, "stop"))
    on_arrival = sim.scenario.target.on_arrival
    if on_arrival != "continue":
        for i, s in enumerate(res.arrival_step.tolist()):
            if s >= 0:
                changes.setdefault(s, []).append((i, on_arrival))
    last = int(res.flagged_last)
    write = _BatchWriter(space)
    positions, step = write.positions, write.step
    applied, substeps = res.applied, res.substeps.tolist()
    kept = world._applied
    t = 1
    while t <= last:
        world.invalidate()
        world._read()
        rows, n_rows = world._rows.copy(), world._n_rows
        end = min(min((c for c in changes if c >= t), default=last), last)
        parts = _substep_positions(res.start_log, res.applied, res.substeps, rows, n_rows, dt,
                                   t, end)
        write.use(parts)
        k = 0
        for u in range(t, end + 1):
            rec.step = u
            world._applied = applied[u - 1]   # what velocity_of reads in the begins
            ns = substeps[u - 1]
            sub = dt / ns
            for _ in range(ns):
                positions(k)
                step(sub)
                k += 1
            if rec._error is not None:
                rec.raise_pending()
            rec.crash_pending.clear()
        world._applied = kept
        kept[:] = applied[end - 1]
        for i, how in changes.get(end, ()):
            if how == "remove":
                world._take_out(i)   # World.remove refuses a Simulation's world
            else:
                world.stop_actuating(i)
        kept = world._applied
        t = end + 1
    world._applied = kept
    world.invalidate()
    n = world.count
    mine = sorted(_signature(ev) for ev, _, _ in _events(inputs, res, n, 0)
                  if ev.step <= last)
    theirs = sorted(_signature(ev) for ev in rec.events)
    return mine == theirs


@kernel
def _substep_positions(start, velocity, substeps, rows, n_rows, dt, t0, t1):
    """(substeps of steps t0 … t1, bodies · 2): every batch row's x, y after each part
    of each step, robot i (row ``rows[i]``, −1: not a moving body) moved from its
    start ``start[t − 1, i]`` by ``velocity[t − 1, i] · dt`` as ``contacts._positions``
    moves it."""
    total = 0
    for t in range(t0, t1 + 1):
        total += substeps[t - 1]
    out = np.zeros((total, 2 * n_rows))
    row = 0
    for t in range(t0, t1 + 1):
        n = substeps[t - 1]
        for k in range(1, n + 1):
            frac = k / n
            for i in range(rows.shape[0]):
                r = rows[i]
                if r < 0:
                    continue
                mx, my = velocity[t - 1, i, 0] * dt, velocity[t - 1, i, 1] * dt
                sx, sy = start[t - 1, i, 0], start[t - 1, i, 1]
                if k == n:
                    out[row, 2 * r], out[row, 2 * r + 1] = sx + mx, sy + my
                else:
                    out[row, 2 * r], out[row, 2 * r + 1] = sx + mx * frac, sy + my * frac
            row += 1
    return out


class _BatchWriter:
    """``pymunk.batch.set_space_bodies(space, POSITION, ...)`` and ``space.step``, the
    same C calls (``cpSpaceEachBody`` with pymunk's batch setter, ``cpSpaceStep``) with
    the Python set-up made once: the replay's substeps cost the engine's own time."""

    def __init__(self, space: pymunk.Space) -> None:
        from pymunk._chipmunk_cffi import ffi, lib

        self.ffi, self.lib, self.space = ffi, lib, space
        self._floats = ffi.new("pmFloatArray *")
        self._ints = ffi.new("pmIntArray *")
        self._data = ffi.new("pmBatchedData *")
        self._data.fields = pb.BodyFields.POSITION.value
        self._data.floatArray = self._floats
        self._data.intArray = self._ints
        self._setter = ffi.addressof(lib, "pmSpaceBodySetIteratorFuncBatched")

    def use(self, parts: np.ndarray) -> None:
        """Positions to write: (substeps, bodies · 2)."""
        self._parts = parts
        self._base = self.ffi.from_buffer("cpFloat[]", parts)
        self._width = parts.shape[1]
        self._floats.max = self._width

    def positions(self, k: int) -> None:
        """Write row ``k`` of the positions into the space's bodies."""
        self._floats.arr = self._base + k * self._width
        self._floats.num = 0
        self.lib.cpSpaceEachBody(self.space._space, self._setter, self._data)

    def step(self, dt: float) -> None:
        space = self.space
        space._locked = True
        try:
            self.lib.cpSpaceStep(space._space, dt)
        finally:
            space._locked = False


def _signature(ev: CollisionEvent) -> tuple:
    return (ev.step, ev.category, ev.robot, ev.other, ev.normal_speed, ev.crash)


def _fill(sim, inputs: Inputs, res: _Result) -> None:
    """Leave ``sim`` in the state of the ended stepwise run."""
    n = sim.world.count
    rec = sim.collisions
    after = int(res.flagged_last) if res.flagged_last > 0 else 0
    pairs = {}
    if after:
        pairs = {k: p.episode for k, p in rec._pairs.items()}
        counter = rec._n_episodes
    else:
        counter = 0
    for ev, key, new in _events(inputs, res, n, after):
        if after:
            if new:
                pairs[key] = ev.episode = counter
                counter += 1
            else:
                ev.episode = pairs[key]
        else:
            counter = max(counter, ev.episode + 1)
        rec.events.append(ev)
        rec.event_counts[ev.category] += 1
        rec.episodes[ev.category] += new
        rec._pairs[key] = _Pair(ev.episode)
    rec._n_episodes = counter
    rec.crash_pending.clear()
    rec.step = int(res.steps)
    sim.steps = int(res.steps)
    sim.status[:] = res.status
    sim.arrival_step[:] = res.arrival_step
    sim.end_reason = small._REASONS[int(res.code)]
    sim.crashes = [{"step": int(s), "robot": int(i)}
                   for s, i in zip(res.crash_steps, res.crash_robots)]
    sim.max_substeps = int(res.max_substeps)
    if res.steps:
        sim.substeps = int(res.substeps[res.steps - 1])
    m = sim.metrics
    m.min_separation = float(res.min_sep)
    m._speed_sum, m._speed_count = float(res.speed_sum), int(res.speed_count)
    ls = m.leader_spread
    ls.steps, ls._robot_steps = int(res.spread_steps), int(res.robot_steps)
    ls._without = float(res.without)
    sim.leader_position = res.leader.copy() if res.has_leader else None
    idx = res.idx.astype(np.int64)
    sim.last_scan = Scan(idx, res.readings, res.command)
    _sync_world(sim, res, after > 0)
    sim.positions = res.pos   # what sim.world.positions() reads back now, bit for bit
    if sim.trajectory is not None:
        tr = sim.trajectory
        steps = int(res.steps)
        tr.positions[:] = list(res.traj_pos[:steps + 1])
        tr.status[:] = list(res.traj_status[:steps + 1])
        tr.leader[:] = list(res.traj_leader[:steps + 1])
        tr.readings[:] = list(res.traj_readings[:steps + 1])


def _sync_world(sim, res: _Result, replayed: bool) -> None:
    """The world's bodies where the run left them: removed, parked or at their ends.
    ``replayed``: pymunk's replay stepped the world, and may have parked or removed
    robots already; else every robot is still a dynamic body, as at step 0. A position
    is set by ``cpBodySetPosition``, the C call of pymunk's ``Body.position`` setter,
    without the setter's Python around it."""
    world = sim.world
    parks = sim.scenario.target.on_arrival == "stop"
    bodies, static = world.bodies, pymunk.Body.STATIC
    status = res.status.tolist()
    for i, (x, y) in enumerate(res.pos.tolist()):
        if not math.isfinite(x):
            world._take_out(i)
            continue
        body = bodies[i]
        if replayed and body.body_type == static:
            continue
        _set_position(body._body, (x, y))
        s = status[i]
        if s == CRASHED or (parks and s == ARRIVED):
            world.stop_actuating(i)
    world.invalidate()
    applied = world._applied
    if len(res.idx) and res.steps:
        last = res.applied[res.steps - 1]
        if min(status) == max(status) == ACTIVE:
            applied[:] = last
        else:
            applied[:] = 0.0
            active = res.status == ACTIVE
            applied[active] = last[active]
    else:
        applied[:] = 0.0


_set_position = _chipmunk.cpBodySetPosition
"""``cpBodySetPosition`` (what ``Body.position = p`` calls)."""


# --- the compiled run -------------------------------------------------------------


@kernel
def _circle_contact(px, py, r, cx, cy, cr):
    """Munk2D's ``CircleToCircle`` of the robot (p, r) and the circle (c, cr), with the
    ``cpBBIntersects`` of their boxes first: (touching, n x, n y) with n from p to c."""
    if not (px - r <= cx + cr and cx - cr <= px + r and py - r <= cy + cr
            and cy - cr <= py + r):
        return False, 0.0, 0.0
    mindist = r + cr
    dx, dy = cx - px, cy - py
    distsq = dx * dx + dy * dy
    if distsq < mindist * mindist:
        dist = math.sqrt(distsq)
        if dist != 0.0:
            inv = 1.0 / dist
            return True, dx * inv, dy * inv
        return True, 1.0, 0.0
    return False, 0.0, 0.0


@kernel
def _segment_contact(px, py, r, ax, ay, bx, by, tnx, tny, sr):
    """Munk2D's ``CircleToSegment`` of the robot (p, r) and the segment (a, b) of radius
    ``sr`` (no tangents), after the boxes' ``cpBBIntersects``: (touching, n x, n y)."""
    lo_x, hi_x = (ax, bx) if ax < bx else (bx, ax)
    lo_y, hi_y = (ay, by) if ay < by else (by, ay)
    if not (px - r <= hi_x + sr and lo_x - sr <= px + r and py - r <= hi_y + sr
            and lo_y - sr <= py + r):
        return False, 0.0, 0.0
    sdx, sdy = bx - ax, by - ay
    f = (sdx * (px - ax) + sdy * (py - ay)) / (sdx * sdx + sdy * sdy)
    f = f if f < 1.0 else 1.0
    t = 0.0 if 0.0 > f else f
    qx, qy = ax + sdx * t, ay + sdy * t
    mindist = r + sr
    dx, dy = qx - px, qy - py
    distsq = dx * dx + dy * dy
    if distsq < mindist * mindist:
        dist = math.sqrt(distsq)
        if dist != 0.0:
            inv = 1.0 / dist
            return True, dx * inv, dy * inv
        return True, tnx, tny
    return False, 0.0, 0.0


@kernel
def _poly_contact(px, py, r, cpolys, box, ids, now, geo):
    """The robot at (px, py) against every contact polygon (``run_inputs.poly_rows``) in one
    substep, as ``cpSpaceStep``'s broad phase then ``CircleToPoly`` test them
    (:mod:`~swarmphys.core.paths.poly_contact`): its leaf kept or re-inserted (``box``, its
    fattened box), each pair's GJK from its cached id (``ids``, kept unless the leaf was
    re-inserted); ``now`` each pair's touching and ``geo`` its normal and robot-side
    point (n x, n y, q x, q y)."""
    kept = fattened(px, py, r, box)
    k = (cpolys.shape[1] - POLY_HEAD) // 2
    for s in range(cpolys.shape[0]):
        touching, nx, ny, qx, qy, new = circle_to_poly(
            px, py, r, cpolys[s, POLY_HEAD:POLY_HEAD + k], cpolys[s, POLY_HEAD + k:],
            int(cpolys[s, 0]), cpolys[s, 3], cpolys[s, 4:8], ids[s] if kept else 0)
        if not kept:
            ids[s] = 0   # MarkLeafQuery's test of a re-inserted leaf keeps no id
        elif new >= 0:
            ids[s] = new
        now[s] = touching
        geo[s, 0], geo[s, 1], geo[s, 2], geo[s, 3] = nx, ny, qx, qy


@kernel
def _run(pos0, r, radii, dt, max_steps, target, target_radius, on_arrival, ux, uy, reach,
         lidar_radius, circles, segments, polys, poly_count, poly_box, cos_ray, sin_ray,
         terms, weights, perpendicular, params, ref, ccircles, csegments, cpolys, crash_speed,
         debounce, has_stall, window, stall_distance, max_substeps_cap, stops, once, over,
         record):
    """The whole run (module docstring); returns the tuple :class:`_Result` names.
    ``stops``: ``collisions.on_crash: stop``; ``once``: ``physics.detection: step``;
    ``over``: ``leader.over`` as :data:`~swarmphys.core.swarm.leader.OVER` codes it."""
    n = pos0.shape[0]
    rays = ux.shape[1]
    (pos, status, in_world, moving, arrival_step, applied, ring, touch_rr, touch_c, touch_s,
     touch_p, gjk, fat, pairs, pending, removed, ints, floats) = _fresh(
        pos0, r, ccircles, csegments, cpolys, has_stall, window, max_steps)
    cap = max_steps + 1 if record else 1
    traj_pos = np.empty((cap, n, 2))
    traj_status = np.empty((cap, n), dtype=np.int8)
    traj_leader = np.empty((cap, 2))
    traj_readings = np.empty((cap, n, rays), dtype=np.float32)
    applied_log = np.empty((max_steps, n, 2))   # rows 0 … steps − 1 written, never more
    start_log = np.empty((max_steps, n, 2))
    substep_log = np.empty(max_steps, dtype=np.int64)
    ev_cap = 64
    ev_int = np.zeros((ev_cap, 7), dtype=np.int64)
    ev_float = np.zeros((ev_cap, 3))
    crash_steps = np.zeros(max(n, 8), dtype=np.int64)
    crash_robots = np.zeros(max(n, 8), dtype=np.int64)
    tally = np.zeros((n, 3))
    counts = np.zeros((2, 3), dtype=np.int64)
    steps = 0
    code = 0
    point, idx, est, has = small._leader_pass(pos, status)
    (s_point, s_idx, s_est, s_has, s_mine, s_out, s_first, s_who, s_txy, s_scratch, s_ref,
     s_command) = _scratch(n, rays)
    readings = s_out[:0]
    command = s_command[:0]
    if record:
        traj_pos[0] = pos
        traj_status[0] = status
        if len(idx):
            traj_leader[0] = point
        else:
            traj_leader[0, 0] = traj_leader[0, 1] = np.nan
        traj_readings[0] = np.inf
    has_leader = len(idx) > 0
    rules = _rules(r, dt, max_steps, target_radius, on_arrival, debounce, has_stall, window,
                   stall_distance, max_substeps_cap, stops, once, over, True)
    while True:
        point, idx, est, has, mine, readings, members = _sense(
            pos, status, arrival_step, in_world, removed, over, radii, ux, uy, lidar_radius,
            reach, circles, segments, polys, poly_count, poly_box, s_point, s_idx, s_est, s_has,
            s_mine, s_out, s_first, s_who, s_txy, s_scratch)
        m = len(idx)
        has_leader = members > 0
        _count_leader(ints, m, has_leader)
        command, bad = _command(readings, mine, idx, est, has, ref, target, cos_ray, sin_ray,
                                terms, weights, perpendicular, params, s_ref, s_command)
        if bad >= 0:
            return _aborted(n, rays)
        # actuation
        applied[:] = 0.0
        for k in range(m):
            applied[idx[k], 0], applied[idx[k], 1] = command[k, 0], command[k, 1]
        applied_log[ints[STEPS]] = applied
        start_log[ints[STEPS]] = pos
        ev_int, ev_float, crash_steps, crash_robots = _act(
            pos, status, in_world, moving, arrival_step, applied, ring, touch_rr, touch_c,
            touch_s, touch_p, gjk, fat, pairs, pending, removed, ev_int, ev_float, crash_steps,
            crash_robots, tally, counts, ints, floats, target, ccircles, csegments, cpolys,
            crash_speed, rules)
        steps, code = ints[STEPS], ints[CODE]
        substep_log[steps - 1] = ints[NSUB]
        if record:
            traj_pos[steps] = pos
            traj_status[steps] = status
            if has_leader:
                traj_leader[steps] = point
            else:
                traj_leader[steps, 0] = traj_leader[steps, 1] = np.nan
            traj_readings[steps] = np.inf
            for k in range(m):
                for j in range(rays):
                    traj_readings[steps, idx[k], j] = readings[k, j]
        if code != 0:
            break
    n_crash, n_ev = ints[N_CRASH], ints[N_EV]
    return (steps, code, status, arrival_step, pos, crash_steps[:n_crash],
            crash_robots[:n_crash], ev_int[:n_ev], ev_float[:n_ev], n_ev, floats[MIN_SEP],
            floats[SPEED_SUM], ints[SPEED_COUNT], ints[SPREAD_STEPS], ints[ROBOT_STEPS],
            ints[MAX_SUB], substep_log[:steps], point, has_leader, idx, readings, command,
            applied_log[:steps], start_log[:steps], traj_pos, traj_status, traj_leader,
            traj_readings, ints[FLAGGED], ints[WITHOUT])

@kernel
def _fresh(pos0, r, ccircles, csegments, cpolys, has_stall, window, max_steps):
    """A world's state at step 0, the arrays :func:`_act` changes: (positions, status,
    in the world, moving (a dynamic body: not parked, not removed), arrival steps,
    applied velocities, the stall ring, contacts robot i against robot j > i and
    against each static circle, segment and polygon, each robot–polygon pair's cached
    GJK id and each robot's fattened leaf box (:mod:`~swarmphys.core.paths.poly_contact`; the
    box the robot was inserted with at its start), the pairs' (3, pairs) episode, touching
    count and last separation, pending crashes, where each robot arrived (NaN until it
    does; written under ``leader.over: all``), the counters ``ints`` and ``floats``).
    The stall ring holds ``min(window, max_steps) + 1`` rows: a window longer than the
    run is never read."""
    n = pos0.shape[0]
    nc, ns_, np_ = ccircles.shape[0], csegments.shape[0], cpolys.shape[0]
    n_ent = _entity_count(ccircles, csegments, cpolys)
    fat = np.full((n, 4), np.nan)
    for i in range(n):
        fattened(pos0[i, 0], pos0[i, 1], r, fat[i])
    ring = np.empty((min(window, max_steps) + 1 if has_stall else 1, n, 2))
    for k in range(ring.shape[0]):
        ring[k] = pos0
    n_pairs = n * n + n * max(n_ent, 1)
    pairs = np.zeros((3, n_pairs), dtype=np.int64)
    pairs[0] = -1
    return (pos0.copy(), np.zeros(n, dtype=np.int8), np.ones(n, dtype=np.bool_),
            np.ones(n, dtype=np.bool_), np.full(n, -1, dtype=np.int64), np.zeros((n, 2)), ring,
            np.zeros((n, n), dtype=np.bool_), np.zeros((n, max(nc, 1)), dtype=np.bool_),
            np.zeros((n, max(ns_, 1)), dtype=np.bool_), np.zeros((n, max(np_, 1)), dtype=np.bool_),
            np.zeros((n, max(np_, 1)), dtype=np.int64), fat, pairs, np.zeros(n, dtype=np.bool_),
            np.full((n, 2), np.nan), np.zeros(N_INTS, dtype=np.int64), np.array([np.inf, 0.0]))


@kernel(inline="always")
def _scratch(n, rays):
    """The arrays a step's leader, scan and behaviors phases write into, made once a run
    (allocating them every step cost more than their arithmetic): the leader's point,
    the active robots' indices, every robot's estimate and has-leader, the active
    robots' positions and readings, the scan's grid (cell starts, robots, centres) and
    ray scratch (:func:`~swarmphys.sensing.raycast.cast_scan_into`), their reference
    distances and commands."""
    return (np.zeros(2), np.empty(n, dtype=np.intp), np.zeros((n, 2)), np.zeros(n, dtype=np.bool_),
            np.empty((n, 2)), np.full((n, rays), np.inf), np.empty(4 * n + 66, dtype=np.intp),
            np.empty(n, dtype=np.intp), np.empty((n, 2)), np.empty((3, rays)), np.empty(n),
            np.empty((n, 2)))


@kernel(inline="always")
def _leader_over(pos, status, arrival_step, in_world, removed, over, point, idx, est, has):
    """The leader pass under ``leader.over`` (``over`` 0: :func:`small._leader_pass`
    itself): (the mean, eq. 3, of :func:`~swarmphys.core.swarm.leader.leader_members`, summed
    by :func:`~swarmphys.core.swarm.leader._active_mean` as ``LeaderEstimator.global_leader``
    sums it; the active robots' indices; every robot's estimate, the mean; has a
    leader; the members counted), written into ``point``, ``idx`` (room for N), ``est``
    and ``has``."""
    idx = idx[:small._leader_into(pos, status, point, idx, est, has)]
    if over == 0:
        return point, idx, est, has, len(idx)
    mpos, mask = leader_members(pos, status, arrival_step, in_world, removed, over)
    x, y, count = _active_mean(mpos, mask)
    point[:] = 0.0
    est[:] = 0.0
    has[:] = False
    if count:
        point[0], point[1] = x, y
        est[:, 0], est[:, 1] = x, y
        has[:] = True
    return point, idx, est, has, count


@kernel(inline="always")
def _count_leader(ints, m, has_leader):
    """``LeaderSpread.update_exact`` of a step's ``m`` active robots in ``ints``."""
    ints[ROBOT_STEPS] += m
    if not has_leader:
        ints[WITHOUT] += m
    elif m:
        ints[SPREAD_STEPS] += 1


@kernel(inline="always")
def _sense(pos, status, arrival_step, in_world, removed, over, radii, ux, uy, lidar_radius,
           reach, circles, segments, polys, poly_count, poly_box, point, idx, est, has, mine,
           out, first, who, txy, scratch):
    """The leader and scan phases of a step (everyone hears everyone:
    :func:`_leader_over`, as the small step under ``leader.over: active``; the lidar
    ``cast_scan``): (the leader, the active robots' indices, every robot's estimate and
    has-leader, the active robots' positions (M, 2), their readings (M, rays), the
    leader's members counted), in the arrays given (:func:`_scratch`)."""
    point, idx, est, has, members = _leader_over(pos, status, arrival_step, in_world,
                                                 removed, over, point, idx, est, has)
    m = len(idx)
    mine = mine[:m]
    for k in range(m):
        mine[k, 0], mine[k, 1] = pos[idx[k], 0], pos[idx[k], 1]
    cast_scan_into(out, first, who, txy, scratch, idx, mine, pos, radii, ux, uy, lidar_radius,
                   reach, circles, segments, polys, poly_count, poly_box)
    return point, idx, est, has, mine, out[:m], members


@kernel(inline="always")
def _command(readings, mine, idx, est, has, ref, target, cos_ray, sin_ray, terms, weights,
             perpendicular, params, ref_m, command):
    """The behaviors phase: ``small._control_into`` of the robots :func:`_sense` found,
    with the leader the first of them hears: ((M, 2) command, ``command[:M]``, first
    non-finite row or −1); ``ref_m`` (N,): room for their reference distances."""
    m = len(idx)
    ref_m = ref_m[:m]
    for k in range(m):
        ref_m[k] = ref[idx[k]]
    lx, ly = (est[idx[0], 0], est[idx[0], 1]) if m else (target[0], target[1])
    lhas = m > 0 and has[idx[0]]
    command = command[:m]
    return command, small._control_into(command, readings, cos_ray, sin_ray, mine, lx, ly, lhas,
                                        target, ref_m, terms, weights, perpendicular, params)


@kernel(inline=jit.into("_run"))
def _act(pos, status, in_world, moving, arrival_step, applied, ring, touch_rr, touch_c,
         touch_s, touch_p, gjk, fat, pairs, pending, removed, ev_int, ev_float, crash_steps,
         crash_robots, tally, counts, ints, floats, target, ccircles, csegments, cpolys,
         crash_speed, rules):
    """A step after its actuation (``applied``: the robots' velocities, m/s): the
    kinematic move in substeps with the contacts, their events and episodes, the
    crashes, the arrivals, the metrics and the end rules, on one world's state (the
    arrays are changed in place; ``ints`` and ``floats`` hold the counters of
    :data:`N_INTS`' slots). Events are written from row ``ints[N_EV]`` on, growing the
    arrays when ``grow`` (else rows past the end are counted, not written); ``tally``
    (N, 3) counts each robot's new episodes by category, ``counts`` (2, 3) the events and
    the new episodes by category; ``rules`` the run's scalars (:func:`_rules`). Returns
    the event and crash arrays (new ones when they grew)."""
    (r, dt, max_steps, target_radius, on_arrival, debounce, has_stall, window, stall_distance,
     max_substeps_cap, stops, once, over, grow) = rules
    n = pos.shape[0]
    nc, ns_, np_ = ccircles.shape[0], csegments.shape[0], cpolys.shape[0]
    n_static = nc + ns_ + np_
    n_ent = _entity_count(ccircles, csegments, cpolys)
    poly_now = np.zeros((n, max(np_, 1)), dtype=np.bool_)
    poly_geo = np.zeros((n, max(np_, 1), 4))
    pair_episode, pair_touching, pair_last_sep = pairs[0], pairs[1], pairs[2]
    steps, n_episodes, n_ev, n_crash = ints[STEPS], ints[EPISODES], ints[N_EV], ints[N_CRASH]
    flagged_last, speed_count, max_sub = ints[FLAGGED], ints[SPEED_COUNT], ints[MAX_SUB]
    min_sep, speed_sum = floats[MIN_SEP], floats[SPEED_SUM]
    ev_cap = ev_int.shape[0]
    # physics: contact_substeps as KinematicWorld.detection_substeps
    steps += 1
    fastest = max(_fastest(applied), 0.0)
    needed = math.ceil(2.0 * fastest * dt / r - 1e-12)
    nsub = 1 if once else min(max(1, needed), max_substeps_cap)
    max_sub = max(max_sub, nsub)
    start = pos.copy()
    frac_n = nsub
    for k in range(1, nsub + 1):
        frac = k / frac_n
        for i in range(n):
            if moving[i]:
                mx, my = applied[i, 0] * dt, applied[i, 1] * dt
                if k == nsub:
                    pos[i, 0], pos[i, 1] = start[i, 0] + mx, start[i, 1] + my
                else:
                    pos[i, 0], pos[i, 1] = start[i, 0] + mx * frac, start[i, 1] + my * frac
        if np_:   # the broad phase's leaves and the polygons' GJK, once a substep
            for i in range(n):
                if moving[i]:
                    _poly_contact(pos[i, 0], pos[i, 1], r, cpolys, fat[i], gjk[i], poly_now[i],
                                  poly_geo[i])
        begins = 0
        # begins (all of them), then separates, as cpSpaceStep
        for pass_ in range(2):
            for i in range(n):
                if not in_world[i]:
                    continue
                px, py = pos[i, 0], pos[i, 1]
                for j in range(i + 1, n):
                    if not in_world[j]:
                        continue
                    was = touch_rr[i, j]
                    if pass_ == 1 and not was:
                        continue   # no separate: the narrow phase would change nothing
                    now = False
                    nx = ny = 0.0
                    if moving[i] or moving[j]:
                        now, nx, ny = _circle_contact(px, py, r, pos[j, 0], pos[j, 1], r)
                    if pass_ == 0 and now and not was:
                        rvx = applied[j, 0] - applied[i, 0]
                        rvy = applied[j, 1] - applied[i, 1]
                        speed = abs(rvx * nx + rvy * ny)
                        x = px + ((px + nx * r) - px)
                        y = py + ((py + ny * r) - py)
                        if grow and n_ev == ev_cap:
                            ev_int, ev_float, ev_cap = _grow(ev_int, ev_float, ev_cap)
                        n_episodes, crash_hit = _begin(
                            ev_int, ev_float, n_ev, steps, 0, i, j, i * n + j, x, y,
                            speed, crash_speed[0], debounce, pair_episode, pair_touching,
                            pair_last_sep, n_episodes, counts, tally)
                        if crash_hit:
                            pending[i] = True
                            pending[j] = True
                        n_ev += 1
                        begins += 1
                        flagged_last = steps
                        touch_rr[i, j] = True
                    elif pass_ == 1 and not now:
                        _separate(i * n + j, steps, pair_touching, pair_last_sep)
                        touch_rr[i, j] = False
                # the static shapes, circles then segments then polygons, in one loop (a
                # parked robot and a static shape: pymunk no longer tests the pair, static
                # against static, and separates it in the next substep)
                for s in range(n_static):
                    if s < nc:
                        was = touch_c[i, s]
                    elif s < nc + ns_:
                        was = touch_s[i, s - nc]
                    else:
                        was = touch_p[i, s - nc - ns_]
                    if pass_ == 1 and not was:
                        continue   # no separate, and no begin in this pass
                    now, nx, ny = False, 0.0, 0.0
                    if s < nc:
                        if moving[i]:
                            now, nx, ny = _circle_contact(px, py, r, ccircles[s, 0],
                                                          ccircles[s, 1], ccircles[s, 2])
                        qx, qy = px + nx * r, py + ny * r
                        e, cat = int(ccircles[s, 3]), int(ccircles[s, 4])
                    elif s < nc + ns_:
                        t = s - nc
                        if moving[i]:
                            now, nx, ny = _segment_contact(
                                px, py, r, csegments[t, 0], csegments[t, 1], csegments[t, 2],
                                csegments[t, 3], csegments[t, 4], csegments[t, 5],
                                csegments[t, 6])
                        qx, qy = px + nx * r, py + ny * r
                        e, cat = int(csegments[t, 7]), int(csegments[t, 8])
                    else:
                        t = s - nc - ns_
                        now = poly_now[i, t]
                        nx, ny = poly_geo[i, t, 0], poly_geo[i, t, 1]
                        qx, qy = poly_geo[i, t, 2], poly_geo[i, t, 3]
                        e, cat = int(cpolys[t, 1]), int(cpolys[t, 2])
                    if now == was:
                        continue   # _static_touch would change nothing (no begin, no separate)
                    flag, ev_int, ev_float, ev_cap, n_ev, n_episodes, begins = _static_touch(
                        pass_, now, nx, ny, qx, qy, was, i, e, cat, px, py, r, n, n_ent,
                        steps, applied, crash_speed, debounce, grow, ev_int, ev_float, ev_cap,
                        n_ev, n_episodes, begins, pair_episode, pair_touching, pair_last_sep,
                        pending, counts, tally)
                    if s < nc:
                        touch_c[i, s] = flag
                    elif s < nc + ns_:
                        touch_s[i, s - nc] = flag
                    else:
                        touch_p[i, s - nc - ns_] = flag
        if begins > 1:
            flagged_last = steps
    # crashes (simulation._apply_crashes); the rows grown before the loop, which then
    # reassigns no array (a loop that may costs numba a reference count a robot)
    new_crashes = 0
    for i in range(n):
        if pending[i] and status[i] == ACTIVE:
            new_crashes += 1
    while n_crash + new_crashes > crash_steps.shape[0]:
        crash_steps = np.concatenate((crash_steps, np.zeros_like(crash_steps)))
        crash_robots = np.concatenate((crash_robots, np.zeros_like(crash_robots)))
    for i in range(n):
        if pending[i]:
            pending[i] = False
            if status[i] == ACTIVE:
                if stops:   # collisions.on_crash: continue only counts the crash
                    status[i] = CRASHED
                    moving[i] = False
                    applied[i, 0] = applied[i, 1] = 0.0
                crash_steps[n_crash], crash_robots[n_crash] = steps, i
                n_crash += 1
    # arrivals (simulation._arrivals / _arrive)
    for i in range(n):
        if status[i] == ACTIVE and arrival_step[i] < 0 and small.within(
                pos[i, 0] - target[0], pos[i, 1] - target[1], target_radius):
            arrival_step[i] = steps
            if over == 2:   # LeaderEstimator.arrived: it counts where it arrived
                removed[i, 0], removed[i, 1] = pos[i, 0], pos[i, 1]
            if on_arrival == 0:
                status[i] = ARRIVED
                in_world[i] = False
                moving[i] = False
                applied[i, 0] = applied[i, 1] = 0.0
                pos[i, 0] = pos[i, 1] = np.nan
                for j in range(n):   # pymunk separates its contacts on removal
                    a, b = min(i, j), max(i, j)
                    if touch_rr[a, b]:
                        _separate(a * n + b, steps, pair_touching, pair_last_sep)
                        touch_rr[a, b] = False
                for s in range(nc):
                    if touch_c[i, s]:
                        _separate(n * n + i * max(n_ent, 1) + int(ccircles[s, 3]), steps,
                                  pair_touching, pair_last_sep)
                        touch_c[i, s] = False
                for s in range(ns_):
                    if touch_s[i, s]:
                        _separate(n * n + i * max(n_ent, 1) + int(csegments[s, 7]), steps,
                                  pair_touching, pair_last_sep)
                        touch_s[i, s] = False
                for s in range(np_):
                    if touch_p[i, s]:
                        _separate(n * n + i * max(n_ent, 1) + int(cpolys[s, 1]), steps,
                                  pair_touching, pair_last_sep)
                        touch_p[i, s] = False
            elif on_arrival == 1:
                status[i] = ARRIVED
                moving[i] = False
                applied[i, 0] = applied[i, 1] = 0.0
    # metrics and end rules: small._book, as the small step
    gap, ssum, count, code = small._book(pos, applied, in_world, status, arrival_step, r,
                                         steps, max_steps, has_stall, ring, window,
                                         stall_distance)
    if gap < min_sep:
        min_sep = gap
    speed_sum += ssum
    speed_count += count
    ints[STEPS], ints[EPISODES], ints[N_EV], ints[N_CRASH] = steps, n_episodes, n_ev, n_crash
    ints[FLAGGED], ints[SPEED_COUNT], ints[MAX_SUB] = flagged_last, speed_count, max_sub
    ints[NSUB], ints[CODE] = nsub, code
    floats[MIN_SEP], floats[SPEED_SUM] = min_sep, speed_sum
    return ev_int, ev_float, crash_steps, crash_robots


@kernel(inline="always")
def _rules(r, dt, max_steps, target_radius, on_arrival, debounce, has_stall, window,
           stall_distance, max_substeps_cap, stops, once, over, grow):
    """:func:`_act`'s scalars in one tuple, so that its call takes 30 arguments and numba
    can inline it (CPython compiles a call of more as ``f(*args)``, which numba's
    inliner refuses); a tuple of scalars costs no reference count. ``grow``: the event
    arrays grow when full (the whole run) or count the rows past their end (the
    compiled step)."""
    return (r, dt, max_steps, target_radius, on_arrival, debounce, has_stall, window,
            stall_distance, max_substeps_cap, stops, once, over, grow)


@kernel(inline="always")
def _fastest(applied):
    """The largest ``np.hypot`` of the rows of ``applied`` (N, 2) (0 for none), from
    ``hypot`` of only the rows whose ``vx² + vy²`` lies within ``small.WITHIN_MARGIN``
    of the largest: any other row's ``hypot`` is smaller (the rounding of the squares
    and of ``hypot`` cannot cross the margin), so the maximum is the same double. With
    a non-finite row, or the largest square outside [1e-280, 1e280] (where it could
    underflow or overflow), every row's ``hypot``."""
    top, plain = 0.0, True
    for i in range(applied.shape[0]):
        s = applied[i, 0] * applied[i, 0] + applied[i, 1] * applied[i, 1]
        plain = plain and math.isfinite(s)
        top = max(top, s)
    plain = plain and 1e-280 <= top <= 1e280
    fastest = 0.0
    for i in range(applied.shape[0]):
        if plain and applied[i, 0] * applied[i, 0] + applied[i, 1] * applied[i, 1] < \
                top * (1.0 - small.WITHIN_MARGIN):
            continue
        fastest = max(fastest, np.hypot(applied[i, 0], applied[i, 1]))
    return fastest


@kernel
def _aborted(n, rays):
    """:func:`_run`'s outputs of a run handed back (steps −1)."""
    e = np.zeros(0, dtype=np.int64)
    return (-1, 0, np.zeros(n, dtype=np.int8), np.zeros(n, dtype=np.int64), np.zeros((n, 2)),
            e, e, np.zeros((0, 7), dtype=np.int64), np.zeros((0, 3)), 0, 0.0, 0.0, 0, 0, 0,
            0, e, np.zeros(2), False, np.zeros(0, dtype=np.intp), np.zeros((0, rays)),
            np.zeros((0, 2)), np.zeros((0, n, 2)), np.zeros((0, n, 2)), np.zeros((1, n, 2)),
            np.zeros((1, n), dtype=np.int8), np.zeros((1, 2)),
            np.zeros((1, n, rays), dtype=np.float32), 0, 0)


@kernel
def _grow(ev_int, ev_float, cap):
    """The event arrays with twice the room."""
    new_int = np.zeros((2 * cap, ev_int.shape[1]), dtype=np.int64)
    new_float = np.zeros((2 * cap, ev_float.shape[1]))
    new_int[:cap] = ev_int
    new_float[:cap] = ev_float
    return new_int, new_float, 2 * cap


@kernel
def _begin(ev_int, ev_float, k, step, cat, robot, other, pair, x, y, speed, threshold,
           debounce, pair_episode, pair_touching, pair_last_sep, n_episodes, counts, tally):
    """``CollisionRecorder.begin``: event ``k`` (step, category, robot, other code,
    episode, new episode, crash; x, y, normal speed) and the pair's episode, counted in
    ``counts`` (2, 3: events, new episodes by category) and a new episode in ``tally``
    (N, 3) for each robot of the pair; returns (episodes so far, the contact crashes)."""
    new = pair_episode[pair] < 0 or (pair_touching[pair] == 0
                                     and step - pair_last_sep[pair] > debounce)
    counts[0, cat] += 1
    if new:
        pair_episode[pair] = n_episodes
        n_episodes += 1
        counts[1, cat] += 1
        tally[robot, cat] += 1.0
        if other < tally.shape[0]:
            tally[other, cat] += 1.0
    pair_touching[pair] += 1
    crash = not math.isnan(threshold) and speed > threshold
    if k < ev_int.shape[0]:   # else counted only (a step's buffer that is full)
        ev_int[k, 0], ev_int[k, 1], ev_int[k, 2], ev_int[k, 3] = step, cat, robot, other
        ev_int[k, 4], ev_int[k, 5], ev_int[k, 6] = pair_episode[pair], new, crash
        ev_float[k, 0], ev_float[k, 1], ev_float[k, 2] = x, y, speed
    return n_episodes, crash


@kernel(inline="always")
def _entity_count(ccircles, csegments, cpolys):
    """How many static entities the contact rows name (their largest entity code + 1):
    the width of the robot–entity block of the pairs' books."""
    n_ent = 0
    for s in range(ccircles.shape[0]):
        n_ent = max(n_ent, int(ccircles[s, 3]) + 1)
    for s in range(csegments.shape[0]):
        n_ent = max(n_ent, int(csegments[s, 7]) + 1)
    for s in range(cpolys.shape[0]):
        n_ent = max(n_ent, int(cpolys[s, 1]) + 1)
    return n_ent


@kernel
def _static_touch(pass_, now, nx, ny, qx, qy, was, i, e, cat, px, py, r, n, n_ent, steps,
                  applied, crash_speed, debounce, grow, ev_int, ev_float, ev_cap, n_ev,
                  n_episodes, begins, pair_episode, pair_touching, pair_last_sep, pending,
                  counts, tally):
    """Robot ``i`` against one static shape of entity ``e`` (category ``cat``) in pass
    ``pass_`` of a substep (0: begins, 1: separates, as ``cpSpaceStep``), ``now`` its
    narrow phase's answer with normal (nx, ny) and robot-side contact point (qx, qy)
    (``cpCollisionInfoPushContact``'s first point): the begin's event (its point
    pymunk's ``point_a``, p + (q − p)), episode and crash, or the separate. Returns the
    pair's new touching flag and the event books."""
    pair = n * n + i * max(n_ent, 1) + e
    if pass_ == 0 and now and not was:
        if grow and n_ev == ev_cap:
            ev_int, ev_float, ev_cap = _grow(ev_int, ev_float, ev_cap)
        speed = abs((0.0 - applied[i, 0]) * nx + (0.0 - applied[i, 1]) * ny)
        x = px + (qx - px)
        y = py + (qy - py)
        n_episodes, crash_hit = _begin(
            ev_int, ev_float, n_ev, steps, cat, i, n + e, pair, x, y, speed,
            crash_speed[cat], debounce, pair_episode, pair_touching, pair_last_sep,
            n_episodes, counts, tally)
        if crash_hit:
            pending[i] = True
        return True, ev_int, ev_float, ev_cap, n_ev + 1, n_episodes, begins + 1
    if pass_ == 1 and was and not now:
        _separate(pair, steps, pair_touching, pair_last_sep)
        return False, ev_int, ev_float, ev_cap, n_ev, n_episodes, begins
    return was, ev_int, ev_float, ev_cap, n_ev, n_episodes, begins


@kernel
def _separate(pair, step, pair_touching, pair_last_sep):
    """``CollisionRecorder.separate``."""
    if pair_touching[pair] > 0:
        pair_touching[pair] -= 1
        if pair_touching[pair] == 0:
            pair_last_sep[pair] = step



# --- batches of runs ----------------------------------------------------------------


def run_batch(scenarios, overrides=None, seeds=None, *, chunk: int = 64) -> list[dict]:
    """The reports of many runs (``build_report``'s dicts), in order, each equal but for
    its timing fields to ``build_report(Simulation(sc).run())`` of the same run.

    Args:
        scenarios: one scenario (a ``Scenario``, a file or a built-in name) or a list
            of them.
        overrides: with one scenario, a list of ``--set`` lists (``[["w=1"], ["w=2"]]``),
            one run set each; default one set, none.
        seeds: each run set at each of these seeds; default the scenario's own.
        chunk: runs are prepared ``chunk`` at a time, and those inside the compiled run's
            model go into one compiled call that spreads them over numba's threads
            (``numba.prange``; ``NUMBA_NUM_THREADS`` or ``numba.set_num_threads``),
            their inputs built from the scenarios alone, with no Simulation and no
            pymunk world (:mod:`swarmphys.core.paths.run_inputs`); the others run one by one
            as ``Simulation(sc).run()`` runs them. Neither the chunking nor the threads
            change a number.

    Returns:
        One report per run, ordered by scenario (or override set), then seed. A run's
        ``wall_time_s`` is its share of its chunk's time.
    """
    from ...spec.loading import folder_of, read_yaml_file, scenario_from_data
    from ...spec.scenario import Scenario

    many = isinstance(scenarios, (list, tuple))
    if many and overrides is not None:
        raise ValueError("run_batch: overrides go with one scenario, not a list of them")
    runs = []
    for sc in (scenarios if many else [scenarios]):
        if isinstance(sc, Scenario):
            data, where = sc.to_data(), {}
        else:   # read once, validated with each run's overrides as load_scenario does
            _, data, lines = read_yaml_file(sc)
            where = {"file": str(sc), "lines": lines, "base": folder_of(str(sc))}
        for ov in (overrides if overrides is not None else [[]]):
            for seed in (seeds if seeds is not None else [None]):
                if isinstance(sc, Scenario) and not ov and seed is None:
                    runs.append(sc)
                else:
                    runs.append(scenario_from_data(data, overrides=list(ov), seed=seed,
                                                   **where))
    reports: list = []
    step = max(1, chunk)
    for start in range(0, len(runs), step):   # at most a chunk's runs prepared at once
        reports.extend(reports_of(runs[start:start + step], chunk=chunk))
    return reports


def reports_of(runs, *, chunk: int = 64, catch: bool = False) -> list:
    """The report of each of ``runs`` (scenarios, or Simulations at step 0 as built), in
    order: those inside the compiled run's model ``chunk`` at a time in one compiled
    call, the others one by one by ``Simulation.run()``, as :func:`run_batch` describes.
    A scenario's Simulation is built only when its run needs one
    (:mod:`swarmphys.core.paths.run_inputs`): outside the model, a start only pymunk can
    judge, or a run the kernel hands back.

    catch: a run that raises gives its exception in its place rather than raising it
        (a sweep's failed row), and so does each run of a chunk whose compiled call
        itself raised; otherwise the first run's exception, in order, is raised after
        every run ran.
    """
    from ...output.report import build_report
    from ...spec.scenario import Scenario
    from ..simulation import Simulation
    from .run_inputs import Ended

    reports: list = [None] * len(runs)
    groups: dict[tuple, list[tuple[int, object, Inputs]]] = {}
    for k, sim in enumerate(runs):
        if isinstance(sim, Scenario):
            inputs = _caught(lambda sc=sim: inputs_of(sc))
            if isinstance(inputs, Exception):
                reports[k] = inputs
                continue
            if inputs is not None:
                groups.setdefault(_signature_of(inputs), []).append(
                    (k, Ended(sim, inputs), inputs))
                continue
            sim = _caught(lambda sc=sim: Simulation(sc))
            if isinstance(sim, Exception):
                reports[k] = sim
                continue
        if sim._whole_refusal is not None:
            reports[k] = _caught(lambda sim=sim: build_report(sim.run()))
            continue
        inputs = _caught(lambda sim=sim: Inputs(sim))
        if isinstance(inputs, Exception):
            reports[k] = inputs
            continue
        groups.setdefault(_signature_of(inputs), []).append((k, sim, inputs))
    for members in groups.values():
        for start in range(0, len(members), max(1, chunk)):
            part = members[start:start + max(1, chunk)]
            failed = _caught(lambda part=part: _run_chunk(part, reports, build_report))
            if isinstance(failed, Exception):   # the chunk's call itself: each run's row
                for k, _, _ in part:
                    if reports[k] is None:
                        reports[k] = failed
    if not catch:
        for r in reports:
            if isinstance(r, Exception):
                raise r
    return reports


def _caught(fn):
    try:
        return fn()
    except Exception as e:  # noqa: BLE001 - the caller decides (reports_of's catch)
        return e


def _signature_of(inputs: Inputs) -> tuple:
    """Runs whose arrays have the same shapes go into one compiled call together."""
    return tuple((a.shape, a.dtype.str) if isinstance(a, np.ndarray) else type(a).__name__
                 for a in inputs.args)


def _run_chunk(part, reports, build_report) -> None:
    from ... import jit

    clock = part[0][1].timer.clock
    t0, c0 = clock(), jit.seconds()
    args = [np.stack([np.asarray(inputs.args[a]) for _, _, inputs in part])
            for a in range(len(part[0][2].args))]   # every argument, one row per run
    out = jit.call(_run_many, *args)
    share = (clock() - t0 - (jit.seconds() - c0)) / len(part)
    (steps, code, status, arrival, crash_steps, crash_robots, n_crash, counts, episodes,
     min_sep, speed_sum, speed_count, spread_steps, robot_steps, max_sub, leader,
     has_leader, without) = out
    for b, (k, sim, _) in enumerate(part):
        if steps[b] < 0:   # a non-finite command (the general step raises its error),
            # or more crashes than a row holds: the run alone, with its Simulation
            reports[k] = _caught(lambda sim=sim: build_report(_simulation(sim).run()))
            continue
        outcome(sim, steps[b], code[b], status[b], arrival[b],
                zip(crash_steps[b, :n_crash[b]].tolist(), crash_robots[b, :n_crash[b]].tolist()),
                counts[b], episodes[b], min_sep[b], speed_sum[b], speed_count[b],
                spread_steps[b], robot_steps[b], without[b], max_sub[b],
                leader[b] if has_leader[b] else None)
        sim.timer.wall_time = share
        sim.step_path = "compiled"
        reports[k] = build_report(sim)


def _simulation(run):
    """``run``'s Simulation at step 0: itself, or built for a scenario's
    :class:`~swarmphys.core.paths.run_inputs.Ended`."""
    from ..simulation import Simulation
    from .run_inputs import Ended

    return Simulation(run.scenario) if isinstance(run, Ended) else run


def outcome(sim, steps, code, status, arrival, crashes, counts, episodes, min_sep,
            speed_sum, speed_count, spread_steps, robot_steps, without, max_sub,
            leader) -> None:
    """Leave ``sim`` with a compiled run's outcome, what its report reads: ``crashes``
    (step, robot) pairs, ``counts`` and ``episodes`` by category, ``without`` the
    robot-steps without a leader, ``leader`` None when the last step had none;
    ``step_path`` "compiled"."""
    rec = sim.collisions
    for j, c in enumerate(CATEGORIES):
        rec.event_counts[c] = int(counts[j])
        rec.episodes[c] = int(episodes[j])
    sim.steps = int(steps)
    sim.status[:] = status
    sim.arrival_step[:] = arrival
    sim.end_reason = small._REASONS[int(code)]
    sim.crashes = [{"step": int(s), "robot": int(i)} for s, i in crashes]
    sim.max_substeps = int(max_sub)
    m = sim.metrics
    m.min_separation = float(min_sep)
    m._speed_sum, m._speed_count = float(speed_sum), int(speed_count)
    ls = m.leader_spread
    ls.steps, ls._robot_steps = int(spread_steps), int(robot_steps)
    ls._without = float(without)
    sim.leader_position = None if leader is None else np.array(leader, dtype=float)
    sim.step_path = "compiled"


@parallel_kernel
def _run_many(pos0, r, radii, dt, max_steps, target, target_radius, on_arrival, ux, uy,
              reach, lidar_radius, circles, segments, polys, poly_count, poly_box, cos_ray,
              sin_ray, terms, weights, perpendicular, params, ref, ccircles, csegments, cpolys,
              crash_speed, debounce, has_stall, window, stall_distance, max_substeps_cap,
              stops, once, over):
    """:func:`_run` of B runs (every argument stacked, one row per run), spread over
    numba's threads: what their reports need, one row per run."""
    b_count, n = pos0.shape[0], pos0.shape[1]
    steps = np.zeros(b_count, dtype=np.int64)
    code = np.zeros(b_count, dtype=np.int64)
    status = np.zeros((b_count, n), dtype=np.int8)
    arrival = np.zeros((b_count, n), dtype=np.int64)
    crash_steps = np.zeros((b_count, n), dtype=np.int64)
    crash_robots = np.zeros((b_count, n), dtype=np.int64)
    n_crash = np.zeros(b_count, dtype=np.int64)
    counts = np.zeros((b_count, 3), dtype=np.int64)
    episodes = np.zeros((b_count, 3), dtype=np.int64)
    min_sep = np.zeros(b_count)
    speed_sum = np.zeros(b_count)
    speed_count = np.zeros(b_count, dtype=np.int64)
    spread_steps = np.zeros(b_count, dtype=np.int64)
    robot_steps = np.zeros(b_count, dtype=np.int64)
    max_sub = np.zeros(b_count, dtype=np.int64)
    leader = np.zeros((b_count, 2))
    has_leader = np.zeros(b_count, dtype=np.bool_)
    without = np.zeros(b_count, dtype=np.int64)
    for b in prange(b_count):
        out = _run(pos0[b], r[b], radii[b], dt[b], max_steps[b], target[b], target_radius[b],
                   on_arrival[b], ux[b], uy[b], reach[b], lidar_radius[b], circles[b],
                   segments[b], polys[b], poly_count[b], poly_box[b], cos_ray[b], sin_ray[b],
                   terms[b], weights[b], perpendicular[b], params[b], ref[b], ccircles[b],
                   csegments[b], cpolys[b], crash_speed[b], debounce[b], has_stall[b],
                   window[b], stall_distance[b], max_substeps_cap[b], stops[b], once[b],
                   over[b], False)
        steps[b], code[b] = out[0], out[1]
        if out[0] < 0:
            continue
        if len(out[5]) > n:   # more crashes than robots (on_crash: continue): run it alone
            steps[b] = -1
            continue
        status[b] = out[2]
        arrival[b] = out[3]
        k = len(out[5])
        n_crash[b] = k
        crash_steps[b, :k] = out[5]
        crash_robots[b, :k] = out[6]
        ev = out[7]
        for e in range(ev.shape[0]):
            counts[b, ev[e, 1]] += 1
            episodes[b, ev[e, 1]] += ev[e, 5]
        min_sep[b], speed_sum[b], speed_count[b] = out[10], out[11], out[12]
        spread_steps[b], robot_steps[b], max_sub[b] = out[13], out[14], out[15]
        leader[b] = out[17]
        has_leader[b] = out[18]
        without[b] = out[29]
    return (steps, code, status, arrival, crash_steps, crash_robots, n_crash, counts,
            episodes, min_sep, speed_sum, speed_count, spread_steps, robot_steps, max_sub,
            leader, has_leader, without)
