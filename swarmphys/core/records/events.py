"""Collision events, counted physically by pymunk collision handlers (SPEC §1.6).

One ``space.on_collision`` handler per pair of collision types
(robot–robot, robot–obstacle, robot–wall). The callbacks only *record*:
crashes they detect are applied by the simulation after the step.

An *event* is one contact begin between two shapes. An *episode* groups the
begins of one pair of entities (robot–robot, robot–obstacle k, robot–wall k)
that come within ``debounce_steps`` of that pair's last separation, so a
robot rattling against a wall is one episode of many events.

With the kinematic contact model (:mod:`swarmphys.core.physics.contacts`) the begin
callback also rejects the contact, so nothing pushes back; the relative
normal speed is then that of the robots' commanded velocities in the step the
overlap began, and the impulse is 0.

:class:`EventFeed` hands each step's rows to a sink; the events CSV that
``run --events`` writes from them is :class:`swarmphys.output.events.EventStream`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

import numpy as np
import pymunk

from ..physics.bodies import OBSTACLE, ROBOT, WALL, Entity, World
from ..swarm.faults import fault_row
from ..swarm.groups import Groups

CATEGORIES = ("robot_robot", "robot_obstacle", "robot_wall")
_CATEGORY = {ROBOT: "robot_robot", OBSTACLE: "robot_obstacle", WALL: "robot_wall"}


@dataclass
class CollisionEvent:
    """One contact begin.

    step: control step (1-based) during which the contact began.
    category: one of :data:`CATEGORIES`.
    robot: id of the (first) robot; other: the other entity ("robot:3",
        "obstacle:0", "wall:arena", "wall:2").
    x, y: contact point, m.
    normal_speed: |relative velocity · contact normal| at begin, m/s.
    impulse: |total impulse| the solver applied in the first substep of contact, N·s
        (0 with kinematic contacts: no solver acts).
    episode: id of the episode the event belongs to (0-based, run-wide).
    crash: the contact's normal speed exceeded its category's ``collisions.crash_speed``.
    """

    step: int
    category: str
    robot: int
    other: str
    x: float
    y: float
    normal_speed: float
    impulse: float
    episode: int
    crash: bool


@dataclass
class _Pair:
    episode: int
    touching: int = 0
    last_separation: int | None = None


class CollisionRecorder:
    """Installs the handlers and keeps events, episodes and pending crashes."""

    keep_watching_impulses = False
    """Once the post-solve handler is on, never switch it off: the plain, slower
    reference the impulses are tested against."""

    def __init__(self, world: World, debounce_steps: int, crash_speed=None,
                 groups: Groups | None = None) -> None:
        """crash_speed: m/s, one threshold (None: never) for every category, or a
        mapping category → threshold (``collisions.crash_speed``, SPEC §5).
        groups: count events and episodes per group too (:meth:`group_counts`)."""
        self.world = world
        self.groups = groups
        g = len(groups) if groups is not None else 0
        self._group_events = np.zeros((g, len(CATEGORIES)), dtype=np.int64)
        self._group_episodes = np.zeros((g, len(CATEGORIES)), dtype=np.int64)
        self.between_groups = {"events": 0, "episodes": 0}
        """Robot–robot events and episodes whose two robots are of different groups."""
        self.debounce = debounce_steps
        self.crash_speed = crash_thresholds(crash_speed)
        """Category → crash threshold, m/s (None: never)."""
        self._rigid = world.rigid
        self.step = 0
        self.events: list[CollisionEvent] = []
        """Events so far; a long run may drain it (``Simulation(keep_events=False)``),
        :meth:`counts` does not depend on it."""
        self.event_counts = {c: 0 for c in CATEGORIES}
        self.episodes = {c: 0 for c in CATEGORIES}
        self.crash_pending: set[int] = set()
        self._pairs: dict[tuple, _Pair] = {}
        self._open: dict[tuple, CollisionEvent] = {}
        self._n_episodes = 0
        self._post_solve_on = False
        self._error: BaseException | None = None
        self._guarded_post_solve = self._guard(self.post_solve)
        for other in (ROBOT, OBSTACLE, WALL):
            world.space.on_collision(ROBOT, other, begin=self._guard(self.begin),
                                     separate=self._guard(self.separate))

    def _guard(self, callback):
        """``callback`` keeping what it raises for :meth:`raise_pending`.

        pymunk calls handlers through cffi, which prints an exception raised in
        one and carries on: a Ctrl-C that lands in a callback would be lost, and
        a bug would only be a message on stderr.
        """
        def guarded(arb: pymunk.Arbiter, space: pymunk.Space, data) -> None:
            try:
                callback(arb, space, data)
            except BaseException as e:  # noqa: BLE001 - re-raised by raise_pending
                if self._error is None:
                    self._error = e
        return guarded

    def raise_pending(self) -> None:
        """Re-raise the first exception a callback raised since the last call
        (the simulation calls this after each step's physics)."""
        if self._error is not None:
            error, self._error = self._error, None
            raise error

    def _watch_impulses(self, on: bool) -> None:
        """Run the Python post_solve only while a begun contact waits for its impulse.

        pymunk would otherwise call it for every touching pair in every substep;
        switched off, pymunk calls a C no-op instead. Speed only: the same events
        get the same impulses.
        """
        on = on or (self.keep_watching_impulses and self._post_solve_on)
        fn = self._guarded_post_solve if on else pymunk.empty_callback
        for other in (ROBOT, OBSTACLE, WALL):
            self.world.space.on_collision(ROBOT, other, post_solve=fn)
        self._post_solve_on = on

    def counts(self) -> dict[str, dict[str, int]]:
        """Category → {"events": n, "episodes": n}."""
        ev = self.event_counts
        return {c: {"events": ev[c], "episodes": self.episodes[c]} for c in CATEGORIES}

    def group_counts(self, k: int) -> dict[str, dict[str, int]]:
        """:meth:`counts` of the events whose ``robot`` (the lower id of a robot–robot
        pair) is of group ``k``: over the groups they add up to :meth:`counts`."""
        return {c: {"events": int(self._group_events[k, j]),
                    "episodes": int(self._group_episodes[k, j])}
                for j, c in enumerate(CATEGORIES)}

    @property
    def watching_impulses(self) -> bool:
        """The post-solve handler is installed: a begun contact waits for its impulse."""
        return self._post_solve_on

    # --- the handlers pymunk calls: they record only -------------------------

    def _key(self, arb: pymunk.Arbiter) -> tuple[Entity, Entity]:
        a, b = arb.shapes
        ea, eb = self.world.entity_of[a], self.world.entity_of[b]
        if eb.kind == "robot" and eb.index < ea.index:
            ea, eb = eb, ea
        return ea, eb

    def begin(self, arb: pymunk.Arbiter, space: pymunk.Space, data) -> None:
        """pymunk's ``begin`` handler: a contact starts; one event, maybe an episode."""
        a, b = arb.shapes
        ea, eb = self._key(arb)
        category = _CATEGORY[b.collision_type]
        n = arb.normal
        if self._rigid:
            rel = b.body.velocity - a.body.velocity
        else:
            arb.process_collision = False
            rel = self.world.velocity_of(b) - self.world.velocity_of(a)
        speed = abs(rel.dot(n))
        pts = arb.contact_point_set.points
        x, y = (pts[0].point_a if pts else a.body.position)
        pair = self._pairs.get((ea, eb))
        new_episode = pair is None or (pair.touching == 0
                                       and self.step - pair.last_separation > self.debounce)
        if new_episode:
            pair = _Pair(episode=self._n_episodes)
            self._pairs[(ea, eb)] = pair
            self._n_episodes += 1
            self.episodes[category] += 1
        if self.groups is not None:
            self._count_groups(ea, eb, category, new_episode)
        pair.touching += 1
        threshold = self.crash_speed[category]
        crash = threshold is not None and speed > threshold
        if crash:
            for e in (ea, eb):
                if e.kind == "robot":
                    self.crash_pending.add(e.index)
        ev = CollisionEvent(step=self.step, category=category, robot=ea.index, other=str(eb),
                            x=float(x), y=float(y), normal_speed=float(speed), impulse=0.0,
                            episode=pair.episode, crash=crash)
        self.events.append(ev)
        self.event_counts[category] += 1
        if self._rigid:
            self._open[(a, b)] = ev
            if not self._post_solve_on:
                self._watch_impulses(True)

    def _count_groups(self, ea: Entity, eb: Entity, category: str, new_episode: bool) -> None:
        of = self.groups.of
        ga = of[ea.index]
        j = CATEGORIES.index(category)
        self._group_events[ga, j] += 1
        self._group_episodes[ga, j] += new_episode
        if eb.kind == "robot" and of[eb.index] != ga:
            self.between_groups["events"] += 1
            self.between_groups["episodes"] += int(new_episode)

    def post_solve(self, arb: pymunk.Arbiter, space: pymunk.Space, data) -> None:
        """pymunk's ``post_solve`` handler: the impulse of a contact's first substep."""
        if arb.is_first_contact:
            ev = self._open.pop(arb.shapes, None)
            if ev is not None:
                ev.impulse = float(arb.total_impulse.length)
                if not self._open:
                    self._watch_impulses(False)

    def separate(self, arb: pymunk.Arbiter, space: pymunk.Space, data) -> None:
        """pymunk's ``separate`` handler: a contact ends (debounce counts from here)."""
        if self._open.pop(arb.shapes, None) is not None and not self._open:
            self._watch_impulses(False)
        pair = self._pairs.get(self._key(arb))
        if pair is not None and pair.touching > 0:
            pair.touching -= 1
            if pair.touching == 0:
                pair.last_separation = self.step


def crash_thresholds(crash_speed) -> dict[str, float | None]:
    """``collisions.crash_speed`` (one speed, None, or one per category) as category →
    threshold, m/s (None: that category never crashes)."""
    if crash_speed is None or isinstance(crash_speed, (int, float)):
        return dict.fromkeys(CATEGORIES, crash_speed)
    get = crash_speed.get if isinstance(crash_speed, dict) else \
        (lambda c: getattr(crash_speed, c))
    return {c: get(c) for c in CATEGORIES}


EVENT_COLUMNS = tuple(f.name for f in fields(CollisionEvent))
"""Columns of the events CSV. Fault rows (category ``fault``) use the same columns."""
GROUP_COLUMNS = ("group", "other_group")
"""Columns the events CSV adds when ``robots`` is a list of groups: the group of
``robot``, and of ``other`` when it is a robot (else empty)."""


def event_columns(scenario) -> tuple[str, ...]:
    """The events CSV's columns for ``scenario``: :data:`EVENT_COLUMNS`, and
    :data:`GROUP_COLUMNS` after them when its ``robots`` is a list of groups."""
    return EVENT_COLUMNS + GROUP_COLUMNS if scenario.grouped else EVENT_COLUMNS


class EventFeed:
    """Observer of a :class:`~swarmphys.core.simulation.Simulation`: at the end of every
    step, hands ``sink`` that step's new event rows, the faults that fired and then
    the collision events (dicts keyed by :data:`EVENT_COLUMNS`).

    Counts what it has seen, so it works whether or not the simulation keeps its
    collision events (``keep_events``).
    """

    phases = ("reset", "end")

    def __init__(self, sink) -> None:
        self.sink = sink
        self._faults = 0
        self._events = 0

    def on_phase(self, sim, phase: str) -> None:
        if phase == "reset":
            self._faults = self._events = 0
            return
        faults = sim.faults_applied
        rows = [fault_row(rec) for rec in faults[self._faults:]]
        self._faults = len(faults)
        total = sum(sim.collisions.event_counts.values())
        new, self._events = total - self._events, total
        if new:
            events = sim.collisions.events
            rows += [asdict(e) for e in events[len(events) - new:]]
        if rows and sim.scenario.grouped:
            _name_groups(rows, sim.groups)
        self.sink(rows)


def _name_groups(rows: list[dict], groups: Groups) -> None:
    """Add :data:`GROUP_COLUMNS` to event rows."""
    for row in rows:
        row["group"] = groups.names[groups.of[row["robot"]]]
        other = row["other"]
        row["other_group"] = groups.names[groups.of[int(other[6:])]] \
            if other.startswith("robot:") else ""
