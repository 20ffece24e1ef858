"""The compiled step's Python side (issue 22): :class:`Worlds`, B kinematic worlds of one
scenario as stacked arrays, and :class:`CompiledStep`, ``Simulation.step()`` on them.

The kernel they call, :func:`~swarmphys.core.paths.compiled_step.step_many`, lives in
:mod:`swarmphys.core.paths.compiled_step` with nothing but kernels, so an edit to these
classes recompiles no kernel (this file is not one of ``jit.KERNEL_MODULES``); the
module docstring there says what a step is and who calls it.
"""

from __future__ import annotations

import numba
import numpy as np

from ... import jit
from ...errors import SimulationError
from ...sensing.observe import observe
from ..swarm.status import ACTIVE
from . import small, whole_run
from .compiled_step import SENSE, step_many
from .step_paths import Scan


class Worlds:
    """B worlds of one scenario (``inputs``: its :class:`whole_run.Inputs`) as stacked
    arrays, row b world b: the state :func:`whole_run._act` changes, the sense of the
    step each world begins (its active robots ``idx[b, :m[b]]``, their positions and
    readings, every robot's leader estimate, ``led[b]``: it has a leader), and the last
    step's commands and events (``events``: rows kept per world and step; more are
    counted, not kept)."""

    def __init__(self, inputs: whole_run.Inputs, count: int, events: int = 1,
                 threads: int = 1) -> None:
        self.inputs = inputs
        self.threads = max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS))
        """numba threads :meth:`step` spreads the worlds over (1 by default: on a shared
        machine a parallel launch waits for every thread's core, docs/notes/performance.md)."""
        a = inputs.args
        self.statics = a[1:23] + a[24:]
        """:func:`step_many`'s arguments from ``r`` on: the scenario's, shared."""
        n, rays = inputs.pos.shape[0], inputs.ux.shape[1]
        self.count, self.n = count, n
        fresh = whole_run._fresh(inputs.pos, inputs.radius, inputs.contact_circles,
                                 inputs.contact_segments, inputs.contact_polys,
                                 inputs.has_stall, inputs.window, inputs.max_steps)
        (self.pos, self.status, self.in_world, self.moving, self.arrival_step, self.applied,
         self.ring, self.touch_rr, self.touch_c, self.touch_s, self.touch_p, self.gjk, self.fat,
         self.pairs, self.pending, self.removed, self.ints, self.floats) = (
            np.repeat(x[None], count, axis=0) for x in fresh)
        self.ev_int = np.zeros((count, events, 7), dtype=np.int64)
        self.ev_float = np.zeros((count, events, 3))
        self.crash_steps = np.zeros((count, n), dtype=np.int64)
        self.crash_robots = np.zeros((count, n), dtype=np.int64)
        self.tally = np.zeros((count, n, 3))
        self.counts = np.zeros((count, 2, 3), dtype=np.int64)
        """Each world's events and new episodes by category since its step 0."""
        self.idx = np.zeros((count, n), dtype=np.intp)
        self.m = np.zeros(count, dtype=np.int64)
        self.est = np.zeros((count, n, 2))
        self.has = np.zeros((count, n), dtype=np.bool_)
        self.point = np.zeros((count, 2))
        self.led = np.zeros(count, dtype=np.bool_)
        self.mine = np.zeros((count, n, 2))
        self.readings = np.full((count, n, rays), np.inf)
        self.command = np.zeros((count, n, 2))
        self.bad = np.full(count, -1, dtype=np.int64)
        self.ref = np.repeat(inputs.ref[None], count, axis=0)
        self.mode = np.full(count, SENSE, dtype=np.int64)

    def restart(self, b: int, pos0: np.ndarray, ref: np.ndarray) -> None:
        """World b at step 0 from the robots' starts ``pos0`` and reference distances
        ``ref`` (sensed at the next :meth:`step`, mode :data:`SENSE`)."""
        i = self.inputs
        fresh = whole_run._fresh(pos0, i.radius, i.contact_circles, i.contact_segments,
                                 i.contact_polys, i.has_stall, i.window, i.max_steps)
        for name, value in zip(("pos", "status", "in_world", "moving", "arrival_step",
                                "applied", "ring", "touch_rr", "touch_c", "touch_s", "touch_p",
                                "gjk", "fat", "pairs", "pending", "removed", "ints", "floats"),
                               fresh):
            getattr(self, name)[b] = value
        self.counts[b] = 0
        self.ref[b] = ref
        self.mode[b] = SENSE

    def step(self, commands: np.ndarray | None = None) -> None:
        """One :func:`step_many` call: the worlds in mode :data:`STEP` take their step
        (``commands``: (B, N, 2) every robot's velocity, m/s, of which the active ones'
        rows are used; None: the controller's own), and every world not in mode
        :data:`SKIP` is sensed for its next step."""
        given = commands is not None
        threads = numba.get_num_threads()
        numba.set_num_threads(self.threads)
        try:
            jit.call(self._step, commands if given else self.command, given)
        finally:
            numba.set_num_threads(threads)

    def _step(self, commands: np.ndarray, given: bool) -> None:
        step_many(self.mode, commands, given, self.pos,
                  self.status, self.in_world, self.moving, self.arrival_step, self.applied,
                  self.ring, self.touch_rr, self.touch_c, self.touch_s, self.touch_p,
                  self.gjk, self.fat, self.pairs,
                  self.pending, self.removed, self.ev_int, self.ev_float, self.crash_steps,
                  self.crash_robots, self.tally, self.counts, self.ints, self.floats, self.idx,
                  self.m, self.est, self.has, self.point, self.led, self.mine, self.readings,
                  self.command,
                  self.bad, self.ref, *self.statics)


class CompiledStep:
    """The phases of a :class:`~swarmphys.core.simulation.Simulation` on the compiled
    step (module docstring): ``begin`` stands for the leader and scan phases, ``act`` for
    the rest of the step; the simulation, its world and its collision recorder are left
    after each as the general kinematic step leaves them."""

    EVENTS = 256
    """Event rows a step keeps for the check against pymunk's (more are not checked)."""

    def __init__(self, sim) -> None:
        self.sim = sim
        self.inputs = whole_run.Inputs(sim)
        self.worlds = Worlds(self.inputs, 1, self.EVENTS)
        self.worlds.step()
        self._write = whole_run._BatchWriter(sim.world.space)
        self._one = np.ones(1, dtype=np.int64)

    def phases(self, general: dict) -> tuple[tuple, ...]:
        """The simulation's phases with this step's in place: ``begin`` as the leader
        phase and ``act`` as the behaviors phase, the others doing nothing (their
        observers still hear them, in order, after the whole step)."""
        mine = {"leader": self.begin, "behaviors": self.act}
        return tuple((p, mine.get(p, _nothing)) for p in general)

    def begin(self) -> None:
        sim, w = self.sim, self.worlds
        m = int(w.m[0])
        idx = w.idx[0, :m].astype(np.int64)
        world = sim.world
        pos, vel = world.positions(), world.velocities()
        if pos.tobytes() != w.pos[0].tobytes() or sim.status.tobytes() != \
                w.status[0].tobytes() or sim.arrival_step.tobytes() != w.arrival_step[0].tobytes():
            self.hand_over()   # changed from outside (World.teleport, revive, ...)
            sim._estimate_leader()
            sim._scan()
            return
        sim.leader_position = w.point[0].copy() if w.led[0] else None
        sim.metrics.leader_spread.update_exact(m, sim.leader_position)
        est, has = w.est[0].copy(), w.has[0].copy()
        sim.state.begin(pos, vel, idx, est, has)
        sim.state.sensed = observe(
            sim, idx, 0, pos[idx], vel[idx], est[idx], has[idx], sim.ref_distance[idx],
            sim._target, readings=w.readings[0, :m].copy(), swarm=(pos, idx))

    def act(self) -> None:
        sim, w = self.sim, self.worlds
        obs, idx = sim.state.sensed, sim.state.robots
        m = len(idx)
        start = w.pos[0].copy()
        w.mode[0] = 1
        w.step()
        if w.bad[0] >= 0:   # the general step raises what the controller's command is
            self.hand_over()
            sim._behaviors()
            return
        command = w.command[0, :m].copy()
        sim.last_scan = Scan(idx, obs.readings, command)
        applied = np.zeros_like(start)
        applied[idx] = command
        world, rec = sim.world, sim.collisions
        ints = w.ints[0]
        steps, nsub = int(ints[whole_run.STEPS]), int(ints[whole_run.NSUB])
        sim.steps = rec.step = steps
        sim.substeps = nsub
        sim.max_substeps = max(sim.max_substeps, nsub)
        before = len(rec.events)
        self._detect(start, applied, nsub)
        self._check(rec.events[before:], steps)
        rec.crash_pending.clear()
        for k in range(int(ints[whole_run.N_CRASH])):
            i = int(w.crash_robots[0, k])
            if sim.scenario.collisions.on_crash == "stop":
                world.stop_actuating(i)
            sim.crashes.append({"step": steps, "robot": i})
        how = sim.scenario.target.on_arrival
        for i in np.flatnonzero(w.arrival_step[0] == steps).tolist():
            if sim.leader.over == "all":   # where it arrived, should the general step take over
                sim.leader.arrived(i, w.removed[0, i])
            if how == "remove":
                world._take_out(i)   # World.remove refuses a Simulation's world
            elif how == "stop":
                world.stop_actuating(i)
        world._applied[:] = w.applied[0]
        world._raw = world._pos = world._vel = None   # moved, as KinematicWorld.step leaves it
        sim.status[:] = w.status[0]
        sim.arrival_step[:] = w.arrival_step[0]
        sim.positions = world.positions()
        sim.state.active = sim.status == ACTIVE
        mt = sim.metrics
        mt.min_separation = float(w.floats[0, whole_run.MIN_SEP])
        mt._speed_sum = float(w.floats[0, whole_run.SPEED_SUM])
        mt._speed_count = int(ints[whole_run.SPEED_COUNT])
        reason = small._REASONS[int(ints[whole_run.CODE])]
        if reason is not None:
            sim.end_reason = reason

    def hand_over(self) -> None:
        """The general step from here on, from the state this step left: the world, the
        recorder and the metrics are already the simulation's; the stall window is
        the kernel's."""
        from ..swarm.end_rules import Stall

        for rule in self.sim.end_rules.rules:
            if isinstance(rule, Stall):
                rule.ring[:] = self.worlds.ring[0]
        self.sim._leave_compiled_step()

    def _detect(self, start: np.ndarray, applied: np.ndarray, nsub: int) -> None:
        """The step's substeps through the world's pymunk space and the run's collision
        recorder (``whole_run._replay``'s arithmetic for one step)."""
        sim = self.sim
        world, rec = sim.world, sim.collisions
        world._read()   # the batch rows of the bodies
        parts = whole_run._substep_positions(start[None], applied[None], self._one * nsub,
                                             world._rows.copy(), world._n_rows,
                                             sim.scenario.dt, 1, 1)
        write = self._write
        write.use(parts)
        kept = world._applied
        world._applied = applied   # what velocity_of reads in the begins
        try:
            sub = sim.scenario.dt / nsub
            for k in range(nsub):
                write.positions(k)
                write.step(sub)
        finally:
            world._applied = kept
        if rec._error is not None:
            rec.raise_pending()

    def _check(self, events: list, steps: int) -> None:
        """pymunk's events of the step against the kernel's: the same steps, pairs,
        speeds and crashes (their order and robot–robot points are pymunk's)."""
        w = self.worlds
        n_ev = int(w.ints[0, whole_run.N_EV])
        if n_ev > self.EVENTS:
            return
        n = w.n
        mine = sorted((steps, whole_run.CATEGORIES[c], a, str(whole_run._other(self.inputs, o, n)),
                       s, bool(x))
                      for (_, c, a, o, _, _, x), (_, _, s) in zip(w.ev_int[0, :n_ev].tolist(),
                                                                 w.ev_float[0, :n_ev].tolist()))
        theirs = sorted(whole_run._signature(e) for e in events)
        if mine != theirs:
            whole_run.fallbacks[0] += 1
            raise SimulationError(f"step {steps}: the compiled step and pymunk found different "
                                  "contacts; run it with step='general' and report this")


def _nothing() -> None:
    pass

