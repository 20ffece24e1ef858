"""One run of a scenario: the fixed sequence of phases of SPEC §1, once per step.

Collision callbacks only record; the world changes between phases, never
inside the physics. Everything that watches a run (recording the trajectory,
streaming events, timing the phases) is an observer (:mod:`swarmphys.core.records.observers`).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from .. import jit
from ..errors import SimulationError, UsageError
from ..jit import kernel
from ..sensing.lidar import LIDARS, add_noise
from ..sensing.observations import Observations
from ..sensing.observe import build_sensors, observe
from ..spec.loading import scenario_from_data
from ..spec.scenario import Scenario
from ..spec.seeding import generator
from .paths import stepped_worlds, whole_run
from .paths.small import SmallStep
from .paths.step_paths import PHASES, Scan, StepState
from .physics.closing import ClosingRule
from .physics.substeps import speed_bound, speed_rule
from .physics.world import World, build_world
from .records.events import CollisionRecorder, EventFeed
from .records.metrics import Metrics
from .records.observers import PhaseTimer, WallTimer
from .records.trajectory import TrajectoryRecorder
from .swarm.controller import BehaviorOutputError, Controller, checked_command, run_stopped
from .swarm.end_rules import EndRules
from .swarm.faults import FaultInjector
from .swarm.goals import Goals
from .swarm.leader import LeaderEstimator
from .swarm.status import ACTIVE, NON_FINITE, TERMINATED, TRUNCATED, Status

__all__ = ["PHASES", "STEP_PATHS", "CompiledRun", "GeneralStep", "Scan", "Simulation",
           "Status", "StepState"]

STEP_PATHS = ("auto", "general", "small", "compiled")
"""The step's paths (``Simulation(step=...)``, ``swarmphys run --step``): ``general``
the phases one by one; ``small`` the small-swarm step (:mod:`swarmphys.core.paths.small`);
``compiled`` the whole kinematic run in one compiled call
(:mod:`swarmphys.core.paths.whole_run`); ``auto`` the fastest that models the scenario.
Every path gives the same numbers."""

class GeneralStep:
    """The general path (:class:`~swarmphys.core.paths.step_paths.StepPath`): the phases one
    by one, the Simulation's own (its class's table). It models every scenario."""

    name = "general"
    """Its ``step_path``."""

    @classmethod
    def refusal(cls, sim) -> str | None:
        """None: every run is inside its model."""
        return None

    def __init__(self, sim) -> None:
        pass

    def phases(self, general: dict) -> tuple[tuple, ...]:
        """The general phases themselves, in order."""
        return tuple(general.items())


class CompiledRun:
    """The compiled path: a whole kinematic run in one compiled call
    (:mod:`swarmphys.core.paths.whole_run`), for [run][swarmphys.Simulation.run] when
    nothing watches the steps but the timer, the trajectory and event feeds. It steps
    nothing: a run it hands back (``whole_run.fallbacks``) takes the general step."""

    name = "compiled"
    """Its ``step_path``."""

    @staticmethod
    def refusal(sim) -> str | None:
        """Why ``sim``'s run is outside its model (public: ``--step compiled`` prints
        it), or None (``whole_run.refusal``)."""
        return whole_run.refusal(sim)

    @staticmethod
    def watched(sim) -> bool:
        """Something watches ``sim``'s steps that the whole run cannot stand in for."""
        return whole_run.watched(sim)

    @staticmethod
    def run(sim) -> bool:
        """Run ``sim``, at step 0, to its end; False when it must take the general step."""
        return whole_run.run(sim)

    @staticmethod
    def prepare(sim) -> None:
        """What the compiled run reads of ``sim`` but its positions, built once with the
        world (``whole_run.StaticRows``, ``whole_run.Inputs.keep``), so each run (and the
        compiled step) reuses it."""
        whole_run.Inputs.keep(sim)


STEPWISE = {"auto": (SmallStep, GeneralStep), "general": (GeneralStep,),
            "small": (SmallStep,), "compiled": (GeneralStep,)}
"""For each ``step`` choice, the stepwise paths in order of preference: the first whose
``refusal`` is None steps the run. A forced choice has one, and a run outside its model
is a UsageError. ``compiled``'s is the step a whole run hands back to
(``whole_run.fallbacks``); while it is not itself a compiled path (``name ==
"compiled"``), ``step="compiled"`` runs whole runs only. A compiled stepwise path goes
in its place and first in ``auto``'s."""

PATHS = {"general": GeneralStep, "small": SmallStep, "compiled": CompiledRun}
"""Every path by its ``step_path`` (:meth:`Simulation.refusal`)."""


class Simulation:
    """One run of a scenario: [step][swarmphys.Simulation.step] advances one control
    period ``dt`` (the paper's "step"); [run][swarmphys.Simulation.run] steps to the end.

    The world is built, and the robots placed, when the ``Simulation`` is
    made: step 0 is the starting state, and ``steps`` counts the steps run.
    [reset][swarmphys.Simulation.reset] goes back to step 0, with the same
    bits as a fresh ``Simulation``.

    **A step** runs these phases, in this order (SPEC §1, paper §3), each
    followed by the observers that asked for it (one hook,
    [attach][swarmphys.Simulation.attach]):

    | phase | what happens |
    |---|---|
    | faults | the faults due fire (1) |
    | leader | each active robot's leader: the mean of the robots it hears (eq. 3) |
    | scan | lidar of the active robots, with noise, dropout and lidar faults |
    | behaviors | the behaviors' velocities, weighted and summed (eq. 1/4), clipped to `max_speed` |
    | actuation | the sums become target velocities, pursued with at most `max_force` (3) |
    | physics | `steps` += 1; pymunk advances `dt` in substeps (2) |
    | events | robots in a contact faster than `collisions.crash_speed` crash (`on_crash`) |
    | arrivals | robots whose centre is within the target radius arrive (`on_arrival`) |
    | metrics | minimum robot gap, mean speed |
    | end | the end rules decide; then observers record and stream the step |

    (1) `fail`, `vanish` and `leader_loss` make their robot FAILED. If then no
    robot is active, the run ends (`all_done`) and the step is not counted.

    (2) As many substeps as `physics.substep_rule` asks (SPEC §1.5): `speed`
    from the fastest robot (or moving or pushable obstacle), `closing` from the
    fastest approach of robots that can touch within the step (with moving or
    pushable obstacles, `closing` falls back to `speed`). Collision callbacks only record: the world
    changes between phases, never inside the physics. With a physical leader
    (`leader: {type: robot}`) the leader is that robot while it is active.

    (3) With `physics.contacts: kinematic` (:mod:`swarmphys.core.physics.contacts`) they are
    the velocities the robots move at: each position advances by exactly
    command × dt, and the substeps are only those contact detection needs.

    **Status codes**, one per robot in `status` ([Status][swarmphys.Status]):

    | code | status | senses and actuates |
    |---|---|---|
    | 0 | `ACTIVE` | yes |
    | 1 | `ARRIVED` | no (left the world, or parked as an obstacle) |
    | 2 | `CRASHED` | no (an obstacle) |
    | 3 | `FAILED` | no |

    **End reasons**, in `end_reason` (None while running), checked in this
    order at the end of a step by the end rules (`swarmphys.core.swarm.end_rules`). As
    in Gymnasium, a run is *terminated* when the swarm has nothing left to
    do and *truncated* when a limit stopped it first (`terminated`,
    `truncated`):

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

    **Hooks**: where a caller may change or watch a run, through public API only:

    | hook | how | by default |
    |---|---|---|
    | observers | [attach][swarmphys.Simulation.attach] | timer; trajectory, events if asked |
    | end rules | `end_rules=`: (scenario, start positions) → `EndRules` | the rules above |
    | timing | `timer=`: a `WallTimer` or a `PhaseTimer` | `WallTimer` |
    | respawn | [revive][swarmphys.Simulation.revive]: a robot back in the swarm | none |

    All are optional: a plain `Simulation(scenario)` runs the scenario as SPEC §1 says.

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
            readings at every step (`trajectory`, a `TrajectoryRecorder`, for
            `swarmphys render`); 16 bytes per robot per step for the positions alone.
        event_sink: called at the end of every step with that step's new event
            rows (faults, then collisions; one dict per row, keyed by the
            columns of the events CSV).
        keep_events: keep collision events in `collisions.events`; a long run
            with a sink can drop them (the counts stay exact).
        end_rules: a function of (scenario, starting positions) giving the end
            rules; default `EndRules.of` (`swarmphys.core.swarm.end_rules`).
        controller: a function of the scenario giving the controller, whose
            `command(obs)` turns the behaviors' observations into (M, 2) target
            velocities; default `Controller` (the weighted behaviors, eq. 1/4). The
            protocol (`swarmphys.core.swarm.controller`): a controller may hold, as
            `finite_command`, the very array it returns when its maker already checked
            it finite (a learning environment's policy), which the step then does not
            check again; every other command is.
        timer: the observer behind `wall_time`: a `WallTimer` by default, or a
            `PhaseTimer` that also times each group of phases
            (`swarmphys.core.records.observers`).
        step: the step's path (`STEP_PATHS`): `"auto"` (default) takes the fastest
            one that models the scenario: [run][swarmphys.Simulation.run] makes a
            kinematic run inside `swarmphys.core.paths.whole_run.refusal`'s model in one
            compiled call when nothing but the timer, the trajectory and event feeds
            watches its steps, and steps it with the compiled step
            (`swarmphys.core.paths.stepped_worlds`) when something does (unless an observer
            watches a phase inside the step: then the general step); outside that
            model it steps the small-swarm step where `swarmphys.core.paths.small.refusal`
            allows it, else the general one. `"general"`, `"small"` and `"compiled"`
            force a path; a scenario outside its model raises a `UsageError` naming
            the reason ([refusal][swarmphys.Simulation.refusal] gives it without
            raising). The numbers are the same on every path; `step_path` says which
            one ran. Each path is a strategy object (`swarmphys.core.paths.step_paths`:
            `GeneralStep`, `SmallStep`, `CompiledRun`) that declares the model it covers.

    Attributes:
        scenario (Scenario): the scenario being run.
        steps (int): steps run so far.
        status (numpy.ndarray): (N,) int8 [Status][swarmphys.Status] code of every robot.
        arrival_step (numpy.ndarray): (N,) step at which each robot arrived; -1: not (yet).
        end_reason (str | None): why the run ended (table above); None while running.
        positions (numpy.ndarray): (N, 2) robot centres after the last step, m; NaN once removed.
        leader_position (numpy.ndarray | None): (2,) the swarm's leader, m; None without one.
        last_scan (Scan): the robots that scanned in the last step, their
            readings and their commands.
        crashes (list[dict]): `{"step", "robot"}` of each crash, in order.
        faults_applied (list[dict]): each fault that fired: step, robot, kind and position.
        max_substeps (int): the most physics substeps a step has used.
        state (StepState): what the phases of the current step hand each other
            (`swarmphys.core.paths.step_paths`): the robots at its start, their leader,
            what they sensed.
        path (GeneralStep | SmallStep): the strategy that steps the run.
        small (SmallStep | None): the small-swarm step this run takes
            (:mod:`swarmphys.core.paths.small`: up to 64 robots and only what it models, the
            same numbers in fewer compiled calls), or None: the general step.
        end_rules (EndRules): the rules that decide the end.
        step_path (str): the path that ran (or will run) the steps: `"general"`,
            `"small"` or `"compiled"` (the report's `step_path`).
        timer (WallTimer | PhaseTimer): the timing observer.

    Examples:
        ```python
        from swarmphys import Simulation, load_scenario

        sim = Simulation(load_scenario("square9"))
        while sim.step():
            pass
        assert sim.done and sim.end_reason in ("all_done", "stall")
        sim.reset(seed=2)   # step 0 again, as a fresh Simulation with seed 2
        ```
    """

    def __init__(self, scenario: Scenario, *, lidar: str = "fast",
                 record_trajectory: bool = False,
                 event_sink: Callable[[list[dict]], None] | None = None,
                 keep_events: bool = True,
                 end_rules: Callable[[Scenario, np.ndarray], EndRules] = EndRules.of,
                 controller: Callable[[Scenario], Controller] = Controller,
                 timer: WallTimer | PhaseTimer | None = None, step: str = "auto") -> None:
        if step not in STEP_PATHS:
            raise UsageError(f"step {step!r}: expected one of {', '.join(STEP_PATHS)}")
        self._step_choice = step
        self.scenario = scenario
        self.keep_events = keep_events
        self._lidar_name = lidar
        self._end_rules_of = end_rules
        self._controller_of = controller
        self._hooks: dict[str, list] = {p: [] for p in ("reset", "begin", *PHASES)}
        self._observers: list = []
        self._renderer = None  # render()'s, made on its first call
        self.timer = timer if timer is not None else WallTimer()
        self.trajectory: TrajectoryRecorder | None = \
            TrajectoryRecorder() if record_trajectory else None
        self._general = {"leader": self._estimate_leader, "scan": self._scan,
                         "behaviors": self._behaviors, "actuation": self._actuate,
                         "physics": self._physics, "events": self._apply_crashes,
                         "arrivals": self._arrivals, "metrics": self._measure, "end": self._end}
        self._start()
        self.attach(self.timer)
        if self.trajectory is not None:
            self.attach(self.trajectory)
        if event_sink is not None:
            self.attach(EventFeed(event_sink))

    def _start(self) -> None:
        """Everything of a run at step 0, from the scenario and its seed."""
        sc = self.scenario
        seed = sc.seed
        self.sensor_rng = generator(seed, "sensors")
        self.fault_rng = generator(seed, "faults")
        self.comm_rng = generator(seed, "communication")
        self.world: World = build_world(sc, generator(seed, "formation"))
        self.world.owned_by("Simulation")   # World.add and World.remove are refused
        self.groups = self.world.groups
        """Each robot's group (:class:`~swarmphys.core.swarm.groups.Groups`)."""
        views = [sc.group_view(k) for k in range(len(sc.groups))]
        self.lidars = [LIDARS[self._lidar_name](v.robots.lidar, v.robots.radius)
                       for v in views]
        """Each group's lidar."""
        self.lidar = self.lidars[0]
        """A first-group alias: group 0's lidar, ``lidars[0]``."""
        self.sensors = build_sensors(sc)
        """Each group's registered sensors (:mod:`swarmphys.sensing.protocol`)."""
        self.controllers = [self._controller_of(v) for v in views]
        """Each group's controller (its behaviors and ``max_speed``)."""
        self.controller = self.controllers[0]
        """A first-group alias: group 0's controller, ``controllers[0]``."""
        self.leader = LeaderEstimator(sc, self.comm_rng, self.groups)
        self.collisions = CollisionRecorder(world=self.world,
                                            debounce_steps=sc.collisions.debounce_steps,
                                            crash_speed=sc.collisions.crash_speed,
                                            groups=self.groups if sc.grouped else None)
        self.metrics = Metrics(self.world.radius,
                               None if self.groups.uniform else self.groups.radius)
        self.goals = Goals(sc, self.groups)
        """Each robot's current goal and waypoint (:class:`~swarmphys.core.swarm.goals.Goals`)."""
        self.faults = FaultInjector(sc)
        self.substeps = sc.physics.substeps
        """Physics substeps of the last step: raised by ``physics.substep_rule``
        (kinematic contacts: as many as contact detection needs,
        :mod:`swarmphys.core.physics.contacts`)."""
        self.closing: ClosingRule | None = (
            ClosingRule(sc, self.world)
            if sc.physics.substep_rule == "closing" and self.world.rigid
            and not (self.world.movers or self.world.pushed) else None)
        self.max_substeps = 0
        n = self.world.count
        self.status = np.full(n, Status.ACTIVE, dtype=np.int8)
        self.arrival_step = np.full(n, -1, dtype=np.int64)
        self.steps = 0
        self.end_reason: str | None = None
        self.crashes: list[dict] = []
        self.faults_applied: list[dict] = []
        pos = self.world.positions()
        leader, has, self.leader_position = self.leader.estimate_all(pos, self.active)
        self.ref_distance = np.where(has, np.hypot(*(pos - leader).T), 0.0)
        self.positions = pos
        self.last_scan = Scan(np.arange(n), np.full((n, sc.max_rays), np.inf),
                              np.zeros((n, 2)))
        self.end_rules = self._end_rules_of(sc, pos)
        self._target = np.asarray(sc.target.center, dtype=float)
        self.state = StepState()
        """What the phases of the current step hand each other
        (:class:`~swarmphys.core.paths.step_paths.StepState`)."""
        self.path = self._choose_path()
        """The stepwise path's strategy (:data:`STEPWISE`): a ``GeneralStep`` or a
        ``SmallStep`` (:mod:`swarmphys.core.paths.step_paths`)."""
        if self._whole_refusal is None:
            CompiledRun.prepare(self)
        self._stepper: stepped_worlds.CompiledStep | None = None
        self.small = self.path if isinstance(self.path, SmallStep) else None
        """The small-swarm step (:mod:`swarmphys.core.paths.small`) when this run takes it,
        else None: the same numbers in fewer compiled calls."""
        phases = self.path.phases(self._general)
        self._sense_phases, self._act_phases = phases[:2], phases[2:]

    def _choose_path(self):
        """The stepwise path's strategy; sets ``step_path``, and refuses a forced path
        whose model the scenario is outside of (UsageError)."""
        choice = self._step_choice
        self._whole_refusal = CompiledRun.refusal(self)
        if choice == "compiled" and self._whole_refusal is not None:
            raise UsageError(f"step 'compiled' does not model this run: "
                             f"{self._whole_refusal}")
        for path in STEPWISE[choice]:
            why = path.refusal(self)
            if why is None:
                self.step_path = "compiled" if choice == "compiled" else path.name
                if choice == "auto" and path is GeneralStep and self._whole_refusal is None:
                    self.step_path = "compiled"   # the whole-run call, or the compiled step
                return path(self)
        raise UsageError(f"step {choice!r} does not model this run: {why}")

    @property
    def stepper(self) -> stepped_worlds.CompiledStep | None:
        """The compiled step when this run on the compiled path is stepped one step at a
        time (something watches its steps), else None (the whole run in one call, or
        another path)."""
        return self._stepper

    def refusal(self, path: str) -> str | None:
        """Why the path ``path`` (``"general"``, ``"small"`` or ``"compiled"``) does not
        model this run, or None when it does: the reason a run takes another path.
        ``Simulation(step=path)`` raises a UsageError with it."""
        if path not in PATHS:
            raise UsageError(f"path {path!r}: expected one of {', '.join(PATHS)}")
        if path == "compiled":
            return self._whole_refusal
        return PATHS[path].refusal(self)

    def _take_compiled_step(self) -> None:
        """At the first step of a run on the compiled path that is stepped (something
        watches its steps): the compiled step (:mod:`swarmphys.core.paths.stepped_worlds`),
        unless an observer watches a phase inside it (then the general step; forced,
        a UsageError)."""
        inside = {"behaviors", "actuation", "physics", "events", "arrivals", "metrics"}
        for ob in self._observers:
            watched = inside.intersection(ob.phases)
            if watched:
                if self._step_choice == "compiled":
                    raise UsageError(f"step 'compiled' steps its phases as one: the observer "
                                     f"{type(ob).__name__} watches {', '.join(sorted(watched))}")
                self._leave_compiled_step()
                return
        self._stepper = stepped_worlds.CompiledStep(self)
        phases = self._stepper.phases(self._general)
        self._sense_phases, self._act_phases = phases[:2], phases[2:]

    def _leave_compiled_step(self) -> None:
        """The general step from here on (the world is as the compiled step left it)."""
        self._stepper = None
        self.step_path = "general"
        phases = tuple(self._general.items())
        self._sense_phases, self._act_phases = phases[:2], phases[2:]

    def _whole_run(self) -> bool:
        """Run to the end in one compiled call when this run takes the compiled path
        (``step``); True when it did."""
        if self._step_choice not in ("auto", "compiled") or self._whole_refusal is not None \
                or self.steps or self.done or self.state.begun:
            return False
        if CompiledRun.watched(self):
            return False   # the compiled step takes it (begin_step)
        if CompiledRun.run(self):
            return True
        self.step_path = self.path.name   # the general step raises what the kernel stopped at
        return False

    def reset(self, seed: int | None = None) -> Simulation:
        """Start the run again from step 0: the same bits as a fresh ``Simulation``.

        Observers stay attached and hear ``"reset"``.

        Args:
            seed: the seed of the new run instead of the scenario's own.

        Returns:
            This simulation, at step 0 (``scenario.seed`` is the new seed).
        """
        if seed is not None and seed != self.scenario.seed:
            self.scenario = scenario_from_data(self.scenario.to_data(), seed=seed)
        self._start()
        for observer in self._observers:
            if "reset" in observer.phases:
                observer.on_phase(self, "reset")
        return self

    def revive(self, i: int, position) -> None:
        """Robot ``i`` back in the swarm as a fresh robot at ``position`` (x, y) m, at
        rest (``World.respawn``): ACTIVE, not arrived, at its group's first waypoint.
        Its lidar faults, if any, stay."""
        self.world.respawn(i, position)
        self.status[i] = Status.ACTIVE
        self.arrival_step[i] = -1
        self.goals.restart(i)

    # --- the one hook -------------------------------------------------------------

    def attach(self, observer) -> None:
        """Call ``observer.on_phase(self, phase)`` after each phase it names.

        The phases are ``"reset"`` (step 0 is ready: now, and after each
        [reset][swarmphys.Simulation.reset]), ``"begin"`` (a step starts) and
        the phases of a step, in the class's table; every step reaches
        ``"end"``. An observer reads the simulation and should not change it.

        Args:
            observer (Observer): has ``phases``, a tuple of the phase names it wants, and
                ``on_phase(sim, phase)``.

        Raises:
            ValueError: ``observer.phases`` names a phase that does not exist.
        """
        unknown = set(observer.phases) - set(self._hooks)
        if unknown:
            raise ValueError(f"{type(observer).__name__} asks for unknown phases "
                             f"{sorted(unknown)}; the phases are {', '.join(self._hooks)}")
        self._observers.append(observer)
        for phase in observer.phases:
            self._hooks[phase].append(observer.on_phase)
        if "reset" in observer.phases:
            observer.on_phase(self, "reset")

    def _notify(self, phase: str) -> None:
        for hook in self._hooks[phase]:
            hook(self, phase)

    # --- state ----------------------------------------------------------------

    @property
    def active(self) -> np.ndarray:
        """(N,) bool: robots still in the swarm."""
        return self.status == ACTIVE

    @property
    def readings(self) -> np.ndarray:
        """(N, R) the last step's lidar readings, m (``inf``: none, or not scanning)."""
        return self.last_scan.whole("readings", len(self.status), np.inf)

    @property
    def command(self) -> np.ndarray:
        """(N, 2) the last step's target velocities, m/s (zero for robots not commanded)."""
        return self.last_scan.whole("command", len(self.status), 0.0)

    @property
    def done(self) -> bool:
        """The run has ended (``end_reason`` is set); ``step`` does nothing more."""
        return self.end_reason is not None

    @property
    def terminated(self) -> bool:
        """The run ended because the swarm had nothing left to do."""
        return self.end_reason in TERMINATED

    @property
    def truncated(self) -> bool:
        """The run was cut short: ``max_steps`` or a stall."""
        return self.end_reason in TRUNCATED

    @property
    def time(self) -> float:
        """Simulated time, s."""
        return self.steps * self.scenario.dt

    @property
    def wall_time(self) -> float:
        """Wall time spent in [step][swarmphys.Simulation.step], s, less the time spent
        compiling kernels (``timer``; per group of phases with a ``PhaseTimer``)."""
        return self.timer.wall_time

    # --- the step ---------------------------------------------------------------

    def begin_step(self) -> bool:
        """Run the next step up to its scan (the phases faults, leader and scan), so that
        what the robots sense ([sensed][swarmphys.Simulation.sensed]) is known before
        their commands are decided; [step][swarmphys.Simulation.step] finishes it.
        Calling it again before ``step`` does nothing. A learning environment observes
        here, between the two halves; the numbers are those of an undivided step.

        Returns:
            True when the step waits for ``step``; False once the run has ended
                (also when the faults that fired left no robot active).
        """
        if self.done:
            return False
        if self.state.begun:
            return True
        if self.world.count != len(self.status):   # the kernels' arrays are sized by it
            raise SimulationError(f"the world has {self.world.count} robots, the simulation "
                                  f"{len(self.status)}: robots are added only to worlds of "
                                  f"one's own")
        if self.step_path == "compiled" and self._stepper is None and not self.steps:
            self._take_compiled_step()
        hooks = self._hooks
        self._notify("begin")
        fired = self._apply_faults()
        self._notify("faults")
        if fired and self._end(self.active, at_start=True):
            self._notify("end")
            if not self.keep_events:
                self.collisions.events.clear()
            return False
        for phase, run in self._sense_phases:
            run()
            for hook in hooks[phase]:
                hook(self, phase)
        return True

    @property
    def sensed(self) -> Observations | tuple[Observations, ...] | None:
        """What the behaviors see in the step begun by
        [begin_step][swarmphys.Simulation.begin_step] (None when no step is begun); a
        scenario of several groups gives one Observations per group, in group order."""
        return self.state.sensed

    @property
    def sensed_robots(self) -> np.ndarray | None:
        """(M,) ascending indices of the robots the step begun by
        [begin_step][swarmphys.Simulation.begin_step] senses and commands (the robots
        active at its start; of all groups); None when no step is begun."""
        state = self.state
        return state.robots if state.begun else None

    def step(self) -> bool:
        """Run one step, the phases in the class's table (the rest of it, after
        [begin_step][swarmphys.Simulation.begin_step]).

        Returns:
            True while the run goes on, False once it has ended (and on every
                later call, which does nothing).
        """
        if not self.begin_step():
            return False
        jit.poll()
        hooks = self._hooks
        for phase, run in self._act_phases:  # behaviors, ..., end: see PHASES
            run()
            for hook in hooks[phase]:
                hook(self, phase)
        self.state.sensed = None
        if not self.keep_events:
            self.collisions.events.clear()
        return not self.done

    def run(self) -> Simulation:
        """Step until the run ends.

        Returns:
            This simulation, ended: ``Simulation(sc).run().end_reason``.
        """
        if self._whole_run():
            return self
        while self.step():
            pass
        return self

    # --- the run seen from outside (imported on first use: the core needs neither) --

    def report(self) -> dict:
        """The run report (SPEC §4) as of now: the dict ``swarmphys run --report`` writes,
        built by the same code (``swarmphys.output.report``)."""
        from ..output.report import build_report  # upward on purpose: docs/reference/layout.md

        return build_report(self)

    def render(self, mode: str = "rgb_array", size: tuple[int, int] | None = None):
        """A picture of the current step, drawn as the viewer draws it.

        Args:
            mode: ``"rgb_array"``: returns an (H, W, 3) ``uint8`` array;
                ``"human"``: draws into a window (opened on the first call, closed
                by [close][swarmphys.Simulation.close]) and returns None.
            size: (W, H) pixels of the first call's picture (default 800 wide, the
                height from the arena).

        Rendering reads the simulation and never changes it. pygame (the viewer
        extra) is imported here, on the first call.
        """
        if self._renderer is None:
            from ..viz.render import SimRenderer  # upward on purpose: layout.md

            self._renderer = SimRenderer(self, size)
        return self._renderer.render(mode)

    def close(self) -> None:
        """Close [render][swarmphys.Simulation.render]'s window, if one is open."""
        if self._renderer is not None:
            self._renderer.close()

    # --- phases -------------------------------------------------------------------

    def _checked_command(self, obs: Observations, idx: np.ndarray,
                         controller: Controller | None = None) -> np.ndarray:
        """The controller's command (``controller.checked_command``: checked finite
        unless it is the controller's ``finite_command``); a command that is not
        stops the run (SimulationError) before it reaches the physics, naming the robot
        and the step."""
        try:
            return checked_command(controller or self.controller, obs)
        except BehaviorOutputError as e:
            self.end_reason = NON_FINITE
            raise run_stopped(self.steps + 1, idx, e) from None

    def _check_finite(self) -> None:
        """Stop the run when the physics made a robot's state non-finite; the step is
        not counted, so a report shows the state after the last good step."""
        world = self.world
        bad = _first_non_finite(world.positions(), world.velocities(), world.in_world)
        if bad >= 0:
            self.end_reason = NON_FINITE
            self.steps -= 1
            raise SimulationError(
                f"step {self.steps + 1}: robot {bad}: the physics made its state non-finite "
                f"(position {tuple(world.positions()[bad])}, velocity "
                f"{tuple(world.velocities()[bad])})")

    def lidar_headings(self, idx: np.ndarray, group: int = 0) -> np.ndarray | None:
        """(len(idx),) headings of robots ``idx`` (of group ``group``), rad, when their
        lidar turns with the robots (``lidar.frame: robot``); None for a world-frame lidar."""
        if not self.lidars[group].robot_frame:
            return None
        return self.world.headings()[idx]

    def sense(self, idx: np.ndarray, positions: np.ndarray,
              headings: np.ndarray | None = None, group: int = 0) -> np.ndarray:
        """Lidar readings of robots ``idx`` (all of group ``group``) with their lidar's
        noise and dropout; ``headings`` as :meth:`lidar_headings` gives them (read here
        when None)."""
        lidar = self.lidars[group]
        if headings is None:
            headings = self.lidar_headings(idx, group)
        exact = lidar.scan(self.world, idx, positions, headings)
        noisy = add_noise(exact, lidar.spec, self.sensor_rng)
        return self.faults.degrade(idx, noisy, self.fault_rng)

    def _apply_faults(self) -> bool:
        """Fire the faults due; True if any did (only then can the swarm be empty
        before the physics: an empty swarm ended the step before)."""
        if not self.faults.pending:
            return False
        fired = self.faults.fire(self.steps, self.world, self.status, self.leader,
                                 self.fault_rng)
        self.faults_applied += fired
        return bool(fired)

    def _estimate_leader(self) -> None:
        world = self.world
        pos = world.positions()
        vel = world.velocities()
        active = self.status == ACTIVE
        idx = np.flatnonzero(active)
        if self.leader.over == "active":
            leader, has, self.leader_position = self.leader.estimate_all(pos, active)
        else:  # leader.over: the mean is over other robots than the active ones
            leader, has, self.leader_position = self.leader.estimate_all(
                *self.leader.members(pos, self.status, self.arrival_step, world.in_world))
        now = self.state
        now.begin(pos, vel, idx, leader, has)
        truth = self.leader_position
        if self.leader.per_group and not self.leader.everyone_hears_everyone:
            truth = self.leader.group_truth(pos, active)[idx]
        self.metrics.leader_spread.record(now.rows(leader), now.rows(has), truth,
                                          exact=self.leader.everyone_hears_everyone)

    def _scan(self) -> None:
        now = self.state
        swarm = (now.positions, now.robots)
        if len(self.groups) == 1 and self.goals.waypoints[0] is None:
            now.sensed = observe(
                self, now.robots, 0, now.rows(now.positions), now.rows(now.velocities),
                now.rows(now.leader), now.rows(now.has_leader), now.rows(self.ref_distance),
                self._target, swarm=swarm)
            return
        sensed, now.group_rows = [], []
        for k in range(len(self.groups)):
            rows = self.groups.rows(k, now.robots)
            idx = now.robots[rows]
            sensed.append(observe(
                self, idx, k, now.positions[idx], now.velocities[idx], now.leader[idx],
                now.has_leader[idx], self.ref_distance[idx], self.goals.final[k],
                goals=None if self.goals.waypoints[k] is None else self.goals.current[idx],
                swarm=swarm))
            now.group_rows.append(rows)
        now.sensed = sensed[0] if len(sensed) == 1 else tuple(sensed)

    def _behaviors(self) -> None:
        state = self.state
        obs, robots = state.sensed, state.robots
        if not state.group_rows:
            self.last_scan = Scan(robots, obs.readings, self._checked_command(obs, robots))
            return
        parts = (obs,) if isinstance(obs, Observations) else obs
        readings = np.full((len(robots), self.scenario.max_rays), np.inf)
        command = np.zeros((len(robots), 2))
        for k, (rows, part) in enumerate(zip(state.group_rows, parts)):
            readings[rows, :part.readings.shape[1]] = part.readings
            command[rows] = self._checked_command(part, robots[rows], self.controllers[k])
        self.last_scan = Scan(robots, readings, command)

    def _actuate(self) -> None:
        scan = self.last_scan
        self.world.set_targets(scan.robots, scan.command)

    def _physics(self) -> None:
        self.steps += 1
        self.collisions.step = self.steps
        now, command = self.state, self.last_scan.command
        if not self.world.rigid:
            self.substeps = self.world.detection_substeps()
        elif self.closing is None:
            fastest = speed_bound(now.velocities, command)
            if self.world.movers or self.world.pushed:
                fastest = max(fastest, self.world.obstacle_speed())
            self.substeps = speed_rule(self.scenario, fastest)
        else:
            self.substeps = self.closing.substeps(now.positions, now.velocities, now.robots,
                                                  command)
        self.max_substeps = max(self.max_substeps, self.substeps)
        self.world.step(self.scenario.dt / self.substeps, self.substeps)
        self._check_finite()
        self.collisions.raise_pending()

    def _apply_crashes(self) -> None:
        pending = self.collisions.crash_pending
        if not pending:
            return
        stops = self.scenario.collisions.on_crash == "stop"
        for i in sorted(pending):
            if self.status[i] == Status.ACTIVE:
                if stops:  # collisions.on_crash: continue only counts the crash
                    self.status[i] = Status.CRASHED
                    self.world.stop_actuating(i)
                self.crashes.append({"step": self.steps, "robot": i})
        pending.clear()

    def _arrivals(self) -> None:
        pos = self.world.positions()
        if len(self.groups) == 1 and self.goals.waypoints[0] is None:
            self._arrive(_new_arrivals(pos, self._target, self.scenario.target.radius,
                                       self.status, self.arrival_step), self.scenario.target)
            return
        for k, target in enumerate(self.groups.targets):
            self._arrive(self.goals.arrivals(k, pos, self.status, self.arrival_step), target)

    def _arrive(self, robots: np.ndarray, target) -> None:
        for i in robots:
            self.arrival_step[i] = self.steps
            if self.leader.over == "all":
                self.leader.arrived(i, self.world.positions()[i])
            if target.on_arrival == "remove":
                self.status[i] = Status.ARRIVED
                self.world._take_out(int(i))
            elif target.on_arrival == "stop":
                self.status[i] = Status.ARRIVED
                self.world.stop_actuating(int(i))

    def _measure(self) -> None:
        world = self.world
        self.positions = world.positions()
        active = self.state.active = self.status == ACTIVE
        self.metrics.update(self.positions, world.in_world, world.velocities(), active)

    def _end(self, active: np.ndarray | None = None, at_start: bool = False) -> bool:
        """Let the end rules decide (``active``: after the metrics, the robots they
        counted); True once the run has ended."""
        if active is None:
            active = self.state.active
        reason = self.end_rules.decide(self, active, at_start=at_start)
        if reason is not None:
            self.end_reason = reason
        return self.done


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
        if status[i] == ACTIVE and arrival_step[i] < 0 and \
                np.hypot(pos[i, 0] - center[0], pos[i, 1] - center[1]) <= radius:
            out.append(i)
    return np.array(out, dtype=np.int64)
