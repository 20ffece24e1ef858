"""Watching a run from outside: the one hook of
:class:`~swarmphys.core.simulation.Simulation` (``sim.attach(observer)``).

An observer has a ``phases`` tuple, the phase names it wants to hear of, and
``on_phase(sim, phase)``, called right after each of them (``"reset"``: the
state at step 0 is ready, after construction or :meth:`Simulation.reset
<swarmphys.core.simulation.Simulation.reset>`; ``"begin"``: a step starts; then
the step's phases, ending with ``"end"``, which every step reaches). It reads
the simulation; the ones here never change it. The others in swarmphys are
:class:`~swarmphys.core.records.trajectory.TrajectoryRecorder` and
:class:`~swarmphys.core.records.events.EventFeed`.
"""

from __future__ import annotations

import time
from typing import Protocol

from ... import jit


class Observer(Protocol):
    phases: tuple[str, ...]

    def on_phase(self, sim, phase: str) -> None: ...


class WallTimer:
    """Wall time spent in steps, s: what the report's ``wall_time_s`` is. Leaves out
    the time spent compiling or loading kernels (:mod:`swarmphys.jit`): it is the
    simulator's time only.

    clock: a function returning seconds, ``time.perf_counter`` by default
    (``swarmphys bench`` times CPU time).
    """

    phases = ("reset", "begin", "end")

    def __init__(self, clock=time.perf_counter) -> None:
        self.clock = clock
        self.wall_time = 0.0
        self._start = self._jit = 0.0

    def on_phase(self, sim, phase: str) -> None:
        if phase == "end":
            self.wall_time += self.clock() - self._start - (jit.seconds() - self._jit)
        elif phase == "begin":
            self._start, self._jit = self.clock(), jit.seconds()
        else:
            self.wall_time = 0.0


GROUPS = {"leader": "bookkeeping", "scan": "lidar", "actuation": "controller",
          "physics": "physics", "end": "bookkeeping"}
"""Phase that closes each timed group → group: the faults and the leader are
bookkeeping, the scan is the lidar, behaviors and actuation the controller, then
the physics, and the events, arrivals, metrics and end check bookkeeping again."""


class PhaseTimer:
    """Wall time per group of phases (``times``, for ``swarmphys bench``'s phase
    shares) and in all (``wall_time``, less compiling as :class:`WallTimer`): a
    profiler, attached when wanted (``Simulation(timer=PhaseTimer(clock))``).

    clock: a function returning seconds, ``time.perf_counter`` by default.
    """

    phases = ("reset", "begin", *GROUPS)

    def __init__(self, clock=time.perf_counter) -> None:
        self.clock = clock
        self.wall_time = 0.0
        self.times = dict.fromkeys(("lidar", "controller", "physics", "bookkeeping"), 0.0)
        self._start = self._mark = self._jit = 0.0

    def on_phase(self, sim, phase: str) -> None:
        now = self.clock()
        group = GROUPS.get(phase)
        if group is not None:
            self.times[group] += now - self._mark
            self._mark = now
            if phase == "end":
                self.wall_time += now - self._start - (jit.seconds() - self._jit)
        elif phase == "begin":
            self._start = self._mark = now
            self._jit = jit.seconds()
        else:
            self.wall_time = 0.0
            self.times = dict.fromkeys(self.times, 0.0)
