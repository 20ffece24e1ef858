"""One run of a scenario: the fixed sequence of phases of SPEC §1, once per step.

Each step: faults due → leader (eq. 3) → lidar → behaviors and weighted sum
(eq. 1/4) → actuation → physics substeps (collision handlers record) →
crashes → arrivals → metrics → end check. Collision callbacks only record;
the world changes between steps.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict
from enum import IntEnum

import numpy as np

from . import jit
from .behaviors import Observations
from .closing import ClosingRule
from .controller import BehaviorOutputError, Controller
from .errors import SimulationError
from .events import CollisionRecorder
from .faults import LEAVES_SWARM, FaultInjector, fault_row
from .jit import kernel
from .leader import LeaderEstimator
from .lidar import LIDARS, add_noise
from .metrics import Metrics
from .scenario import Scenario
from .seeding import generator
from .world import World, build_world


class Status(IntEnum):
    """A robot's status: one code per robot in [Simulation.status][swarmphys.Simulation].

    Only ACTIVE robots sense, actuate and count for the leader (eq. 3).

    | code | name | the robot |
    |---|---|---|
    | 0 | `ACTIVE` | is in the swarm |
    | 1 | `ARRIVED` | reached the target and left the swarm (1) |
    | 2 | `CRASHED` | hit something faster than `collisions.crash_speed`; now an obstacle |
    | 3 | `FAILED` | was taken by a `fail`, `vanish` or `leader_loss` fault |

    (1) With `on_arrival: remove` or `stop`. With `continue` an arrived robot
    stays ACTIVE: its arrival is only counted (`arrival_step`).
    """

    ACTIVE = 0
    ARRIVED = 1
    """Reached the target and left the swarm (``on_arrival: remove`` or ``stop``)."""
    CRASHED = 2
    FAILED = 3


_ACTIVE = int(Status.ACTIVE)  # a plain int: comparing with an IntEnum member is slower


@kernel
def _speed_bound(velocities, command):
    """Fastest speed any body has or is commanded this step, m/s.

    The actuator only brings a robot toward its command, so within the step
    no robot outruns the larger of the two, and contacts only exchange it.
    """
    fastest = 0.0
    for i in range(velocities.shape[0]):
        fastest = max(fastest, np.hypot(velocities[i, 0], velocities[i, 1]))
    for i in range(command.shape[0]):
        fastest = max(fastest, np.hypot(command[i, 0], command[i, 1]))
    return fastest


class Simulation:
    """One run of a scenario: [step][swarmphys.Simulation.step] advances one control
    period ``dt`` (the paper's "step"); [run][swarmphys.Simulation.run] steps to the end.

    The world is built, and the robots placed, when the ``Simulation`` is
    made: step 0 is the starting state, and ``steps`` counts the steps run.

    **A step** runs these phases, in this order (SPEC §1, paper §3):

    | phase | what happens |
    |---|---|
    | faults | the faults due fire (1) |
    | leader | each active robot's leader: the mean of the robots it hears (eq. 3) |
    | scan | lidar of the active robots, with noise, dropout and lidar faults |
    | behaviors | the behaviors' velocities, weighted and summed (eq. 1/4), clipped to `max_speed` |
    | actuation | the sums become target velocities, pursued with at most `max_force` |
    | physics | `steps` += 1; pymunk advances `dt` in substeps (2) |
    | events | robots in a contact faster than `collisions.crash_speed` crash |
    | arrivals | robots whose centre is within the target radius arrive (`on_arrival`) |
    | metrics | minimum robot gap, mean speed; the trajectory row when recording |
    | end | the end rules below; then the step's event rows go to `event_sink` |

    (1) `fail`, `vanish` and `leader_loss` make their robot FAILED. If then no
    robot is active, the run ends (`all_done`) and the step is not counted.

    (2) As many substeps as the fastest robot needs (SPEC §1.5). Collision
    callbacks only record: the world changes between phases, never inside
    the physics. With a physical leader (`leader: {type: robot}`) the leader
    is that robot while it is active.

    **Status codes**, one per robot in `status` ([Status][swarmphys.Status]):

    | code | status | senses and actuates |
    |---|---|---|
    | 0 | `ACTIVE` | yes |
    | 1 | `ARRIVED` | no (left the world, or parked as an obstacle) |
    | 2 | `CRASHED` | no (an obstacle) |
    | 3 | `FAILED` | no |

    **End reasons**, in `end_reason` (None while running), checked in this
    order at the end of a step. As in Gymnasium, a run is *terminated* when
    the swarm has nothing left to do and *truncated* when a limit stopped it
    first:

    | end reason | kind | when |
    |---|---|---|
    | `all_done` | terminated | no robot is active (all arrived, crashed or failed) |
    | `all_arrived` | terminated | every active robot has arrived (`on_arrival: continue`) |
    | `max_steps` | truncated | `max_steps` steps have run |
    | `stall` | truncated | no active robot moved over `stall.distance` in `stall.steps` steps |
    | `non_finite` | failed | a command, or a robot's state after the physics, was not finite |

    A `non_finite` run is neither: `step` raises a
    [SimulationError][swarmphys.SimulationError] naming the step and the robot,
    and `steps` counts only the good steps.

    **Randomness** comes from one `SeedSequence(scenario.seed)`, with one
    child generator each for the formation, the sensors, the faults and the
    communication, so that turning on lidar noise does not move the starting
    positions. The same scenario and seed give the same numbers bit for bit.

    Args:
        scenario: the scenario to run.
        lidar: the lidar implementation: `"fast"` (a compiled ray caster) or
            `"segment"` (one pymunk segment query per ray), which give the same
            readings bit for bit.
        record_trajectory: keep every robot's position, status, leader and
            readings at every step (`trajectory`, for `swarmphys render`); 16
            bytes per robot per step for the positions alone.
        event_sink: called at the end of every step with that step's new event
            rows (faults, then collisions; one dict per row, keyed by the
            columns of the events CSV).
        keep_events: keep collision events in `collisions.events`; a long run
            with a sink can drop them (the counts stay exact).

    Attributes:
        scenario (Scenario): the scenario being run.
        steps (int): steps run so far.
        status (numpy.ndarray): (N,) int8 [Status][swarmphys.Status] code of every robot.
        arrival_step (numpy.ndarray): (N,) step at which each robot arrived; -1: not (yet).
        end_reason (str | None): why the run ended (table above); None while running.
        positions (numpy.ndarray): (N, 2) robot centres after the last step, m; NaN once removed.
        leader_position (numpy.ndarray | None): (2,) the swarm's leader, m; None without one.
        crashes (list[dict]): `{"step", "robot"}` of each crash, in order.
        faults_applied (list[dict]): each fault that fired: step, robot, kind and position.
        max_substeps (int): the most physics substeps a step has used.
        wall_time (float): wall-clock time spent in `step`, s, less the time spent
            compiling or loading the compiled kernels.

    Examples:
        ```python
        from swarmphys import Simulation, load_scenario

        sim = Simulation(load_scenario("scenarios/square9.yaml"))
        while sim.step():
            pass
        assert sim.done and sim.end_reason in ("all_done", "stall")
        ```
    """

    clock = time.perf_counter
    """Clock of ``wall_time`` and ``phase_times`` (``swarmphys bench`` uses CPU time).
    ``wall_time`` leaves out the time spent compiling or loading kernels
    (:mod:`swarmphys.jit`): it is the simulator's time only."""

    def __init__(self, scenario: Scenario, *, lidar: str = "fast",
                 record_trajectory: bool = False,
                 event_sink: Callable[[list[dict]], None] | None = None,
                 keep_events: bool = True) -> None:
        self.scenario = scenario
        seed = scenario.seed
        self.sensor_rng = generator(seed, "sensors")
        self.fault_rng = generator(seed, "faults")
        self.comm_rng = generator(seed, "communication")
        self.world: World = build_world(scenario, generator(seed, "formation"))
        self.lidar = LIDARS[lidar](scenario.robots.lidar, scenario.robots.radius)
        self.controller = Controller(scenario)
        self.leader = LeaderEstimator(scenario, self.comm_rng)
        self.collisions = CollisionRecorder(world=self.world,
                                            debounce_steps=scenario.collisions.debounce_steps,
                                            crash_speed=scenario.collisions.crash_speed)
        self.metrics = Metrics(scenario.robots.radius)
        self.substeps = scenario.physics.substeps
        """Physics substeps of the last step: raised by ``physics.substep_rule``."""
        self.closing: ClosingRule | None = (
            ClosingRule(scenario, self.world) if scenario.physics.substep_rule == "closing"
            else None)
        self.max_substeps = 0
        n = self.world.count
        self.status = np.full(n, Status.ACTIVE, dtype=np.int8)
        self.arrival_step = np.full(n, -1, dtype=np.int64)
        self.steps = 0
        self.end_reason: str | None = None
        self.wall_time = 0.0
        self.phase_times = dict.fromkeys(("lidar", "controller", "physics", "bookkeeping"), 0.0)
        """Wall time, s, spent in each phase so far (``swarmphys bench``)."""
        self.crashes: list[dict] = []
        self.faults_applied: list[dict] = []
        self.faults = FaultInjector(scenario)
        self.event_sink = event_sink
        self.keep_events = keep_events
        self._events_sent = 0
        self._fault_rows: list[dict] = []

        pos = self.world.positions()
        leader, has, self.leader_position = self.leader.estimate_all(pos, self.active)
        self.ref_distance = np.where(has, np.hypot(*(pos - leader).T), 0.0)
        self.positions = pos
        self._scan = (np.arange(n), np.full((n, scenario.robots.lidar.rays), np.inf),
                      np.zeros((n, 2)))
        self._target = np.asarray(scenario.target.center, dtype=float)
        # positions of the last stall.steps steps; none needed when max_steps ends the
        # run first (N × stall.steps × 16 bytes: 80 MB for 10,000 robots × 500 steps)
        window = scenario.stall.steps
        self._stall_ring = np.empty((window + 1, n, 2)) if window < scenario.max_steps else None
        if self._stall_ring is not None:
            self._stall_ring[0] = pos
        self.trajectory: list[np.ndarray] | None = [pos.copy()] if record_trajectory else None
        self.status_history: list[np.ndarray] | None = (
            [self.status.copy()] if record_trajectory else None)
        self.leader_history: list[np.ndarray] | None = (
            [self._leader_row()] if record_trajectory else None)
        self.readings_history: list[np.ndarray] | None = (
            [self.readings.astype(np.float32)] if record_trajectory else None)
        """Per step: the leader the swarm steered by (NaN: none) and the lidar
        readings (float32, m), for drawing a recorded run (``swarmphys render``)."""

    # --- state ----------------------------------------------------------------

    @property
    def active(self) -> np.ndarray:
        """(N,) bool: robots still in the swarm (status ACTIVE)."""
        return self.status == _ACTIVE

    @property
    def readings(self) -> np.ndarray:
        """(N, R) the last step's lidar readings, m (``inf``: none, or not scanning)."""
        idx, readings, _ = self._scan
        if len(idx) == len(self.status):
            return readings
        out = np.full((len(self.status), readings.shape[1]), np.inf)
        out[idx] = readings
        return out

    @property
    def command(self) -> np.ndarray:
        """(N, 2) the last step's target velocities, m/s (zero for robots not commanded)."""
        idx, _, command = self._scan
        if len(idx) == len(self.status):
            return command
        out = np.zeros((len(self.status), 2))
        out[idx] = command
        return out

    @property
    def done(self) -> bool:
        """The run has ended (``end_reason`` is set); ``step`` does nothing more."""
        return self.end_reason is not None

    @property
    def time(self) -> float:
        """Simulated time, s."""
        return self.steps * self.scenario.dt

    # --- the step ---------------------------------------------------------------

    def step(self) -> bool:
        """Run one step, the phases in the class's table.

        Returns:
            True while the run goes on, False once it has ended (and on every
                later call, which does nothing).
        """
        if self.done:
            return False
        jit.poll()
        clock = self.clock
        t0 = clock()
        k0 = jit.seconds()
        self._apply_faults()
        if self._check_end_before():
            self._emit_events()
            self.wall_time += clock() - t0 - (jit.seconds() - k0)
            return False
        sc = self.scenario
        world = self.world
        pos = world.positions()
        vel = world.velocities()
        active = self.status == _ACTIVE
        idx = np.flatnonzero(active)
        everyone = len(idx) == len(pos)
        rows = (lambda a: a) if everyone else (lambda a: a[idx])

        leader, has, self.leader_position = self.leader.estimate_all(pos, active)
        self.leader.record_spread(rows(leader), rows(has), self.leader_position)
        t1 = clock()
        readings = self.sense(idx, rows(pos))
        t2 = clock()
        obs = Observations(positions=rows(pos), velocities=rows(vel), readings=readings,
                           ray_angles=self.lidar.angles, leader=rows(leader),
                           has_leader=rows(has), target=self._target,
                           ref_distance=rows(self.ref_distance))
        command = self._checked_command(obs, idx)
        world.set_targets(idx, command)
        self._scan = (idx, readings, command)
        t3 = clock()

        self.steps += 1
        self.collisions.step = self.steps
        if self.closing is None:
            self.substeps = sc.substeps(_speed_bound(vel, command))
        else:
            self.substeps = self.closing.substeps(pos, vel, idx, command)
        self.max_substeps = max(self.max_substeps, self.substeps)
        world.step(sc.dt / self.substeps, self.substeps)
        self._check_finite()
        self.collisions.raise_pending()
        t4 = clock()

        if self.collisions.crash_pending:
            self._apply_crashes()
        self._arrivals(world.positions())
        pos = world.positions()
        self.positions = pos
        active = self.status == _ACTIVE
        self.metrics.update(pos, world.in_world, world.velocities(), active)
        if self.trajectory is not None:
            self.trajectory.append(pos.copy())
            self.status_history.append(self.status.copy())
            self.leader_history.append(self._leader_row())
            self.readings_history.append(self.readings.astype(np.float32))
        self._check_end_after(pos, active)
        self._emit_events()
        t5 = clock()
        pt = self.phase_times
        pt["lidar"] += t2 - t1
        pt["controller"] += t3 - t2
        pt["physics"] += t4 - t3
        pt["bookkeeping"] += (t1 - t0) + (t5 - t4)
        self.wall_time += t5 - t0 - (jit.seconds() - k0)
        return not self.done

    def run(self) -> Simulation:
        """Step until the run ends.

        Returns:
            This simulation, ended: ``Simulation(sc).run().end_reason``.
        """
        while self.step():
            pass
        return self

    def _leader_row(self) -> np.ndarray:
        lp = self.leader_position
        return np.full(2, np.nan) if lp is None else np.asarray(lp, dtype=float).copy()

    # --- phases -------------------------------------------------------------------

    def _checked_command(self, obs: Observations, idx: np.ndarray) -> np.ndarray:
        """The controller's command; a non-finite one stops the run (SimulationError)
        before it reaches the physics, naming the robot and the step."""
        step = self.steps + 1
        try:
            command = self.controller.command(obs)
        except BehaviorOutputError as e:
            self.end_reason = "non_finite"
            who = "" if e.row is None else f"robot {int(idx[e.row])}: "
            raise SimulationError(f"step {step}: {who}{e}") from None
        bad = _first_non_finite(command, command, np.ones(len(command), dtype=np.bool_))
        if bad >= 0:
            self.end_reason = "non_finite"
            raise SimulationError(f"step {step}: robot {int(idx[bad])}: the controller "
                                  f"commanded a non-finite velocity {tuple(command[bad])}")
        return command

    def _check_finite(self) -> None:
        """Stop the run when the physics made a robot's state non-finite; the step is
        not counted, so a report shows the state after the last good step."""
        world = self.world
        bad = _first_non_finite(world.positions(), world.velocities(), world.in_world)
        if bad >= 0:
            self.end_reason = "non_finite"
            self.steps -= 1
            raise SimulationError(
                f"step {self.steps + 1}: robot {bad}: the physics made its state non-finite "
                f"(position {tuple(world.positions()[bad])}, velocity "
                f"{tuple(world.velocities()[bad])})")

    def sense(self, idx: np.ndarray, positions: np.ndarray) -> np.ndarray:
        """Lidar readings of robots ``idx`` with the scenario's noise and dropout."""
        exact = self.lidar.scan(self.world, idx, positions)
        noisy = add_noise(exact, self.scenario.robots.lidar, self.sensor_rng)
        return self.faults.degrade(idx, noisy, self.fault_rng)

    def _apply_faults(self) -> None:
        if not self.faults.pending:
            return
        due = self.faults.due(self.steps, self.active, self.fault_rng)
        if not due:
            return
        pos = self.world.positions().copy()
        for f in due:
            robot = self.faults.target(f, pos, self.active)
            if robot is None:
                continue
            rec = self.faults.apply(f, robot, self.world, self.steps, pos[robot])
            if f.kind in LEAVES_SWARM:
                self.status[robot] = Status.FAILED
            self.faults_applied.append(rec)
            if self.event_sink is not None:
                self._fault_rows.append(fault_row(rec))

    def _emit_events(self) -> None:
        """Hand this step's new rows to the sink; drop the events unless kept."""
        events = self.collisions.events
        if self.event_sink is not None:
            rows = self._fault_rows + [asdict(e) for e in events[self._events_sent:]]
            self._fault_rows = []
            self.event_sink(rows)
        if self.keep_events:
            self._events_sent = len(events)
        else:
            events.clear()

    def _apply_crashes(self) -> None:
        pending = self.collisions.crash_pending
        for i in sorted(pending):
            if self.status[i] == Status.ACTIVE:
                self.status[i] = Status.CRASHED
                self.world.stop_actuating(i)
                self.crashes.append({"step": self.steps, "robot": i})
        pending.clear()

    def _arrivals(self, pos: np.ndarray) -> None:
        t = self.scenario.target
        for i in _new_arrivals(pos, self._target, t.radius, self.status, self.arrival_step):
            self.arrival_step[i] = self.steps
            if t.on_arrival == "remove":
                self.status[i] = Status.ARRIVED
                self.world.remove(int(i))
            elif t.on_arrival == "stop":
                self.status[i] = Status.ARRIVED
                self.world.stop_actuating(int(i))

    def _check_end_before(self) -> bool:
        if _ACTIVE not in self.status:
            self.end_reason = "all_done"
        return self.done

    def _check_end_after(self, pos: np.ndarray, active: np.ndarray) -> None:
        sc = self.scenario
        ring = self._stall_ring
        if ring is not None:
            window = len(ring) - 1
            ring[self.steps % len(ring)] = pos
        remaining = _not_arrived(active, self.arrival_step)
        if remaining < 0:
            self.end_reason = "all_done"
        elif remaining == 0:
            self.end_reason = "all_arrived"
        elif self.steps >= sc.max_steps:
            self.end_reason = "max_steps"
        elif ring is not None and self.steps >= window:
            before = ring[(self.steps - window) % len(ring)]
            if _still(pos, before, active, sc.stall.distance):
                self.end_reason = "stall"


@kernel
def _first_non_finite(pos, vel, rows):
    """First i with ``rows[i]`` whose position or velocity is not finite, else −1."""
    for i in range(pos.shape[0]):
        if rows[i] and not (math.isfinite(pos[i, 0]) and math.isfinite(pos[i, 1])
                            and math.isfinite(vel[i, 0]) and math.isfinite(vel[i, 1])):
            return i
    return -1


@kernel
def _new_arrivals(pos, center, radius, status, arrival_step):
    """Indices of active robots not yet arrived whose centre is within ``radius`` of
    ``center`` (SPEC §1.7); removed robots (NaN) never are."""
    out = []
    for i in range(pos.shape[0]):
        if status[i] == _ACTIVE and arrival_step[i] < 0 and \
                np.hypot(pos[i, 0] - center[0], pos[i, 1] - center[1]) <= radius:
            out.append(i)
    return np.array(out, dtype=np.int64)


@kernel
def _not_arrived(active, arrival_step):
    """Active robots that have not arrived; −1 when no robot is active."""
    count, left = 0, 0
    for i in range(active.shape[0]):
        if active[i]:
            count += 1
            if arrival_step[i] < 0:
                left += 1
    return left if count else -1


@kernel
def _still(pos, before, active, distance):
    """No active robot moved more than ``distance`` m between ``before`` and ``pos``."""
    for i in range(pos.shape[0]):
        if active[i] and not \
                np.hypot(pos[i, 0] - before[i, 0], pos[i, 1] - before[i, 1]) <= distance:
            return False
    return True
