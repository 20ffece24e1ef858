"""Soak benchmark: one very long run, memory measured at intervals, events streamed.

A swarm that arrives is done, so a long run needs robots to come back:
:class:`RespawningSimulation` puts each robot that arrived (``on_arrival:
remove``) back at its own starting position as soon as that spot is free
(nothing within one radius of the robot's surface), as a fresh active robot.
A swarm can also get stuck (square9 stalls with most robots short of the
target, SPEC §1.7): when it stalls, or nobody has arrived for ``lap_steps``
steps, the run starts a new *lap*, every robot back at its start displaced
by up to ``lap_jitter`` m (a seeded generator of its own), so laps differ.
Everything else is the ordinary :class:`~swarmphys.core.simulation.Simulation`.

Run: ``python -m swarmphys.tools.soak --steps 1000000 --events soak.csv --json soak.json``.
Prints one line per interval (step, RSS, Python objects, arrivals) and a
summary: RSS growth after warm-up is the number to watch (flat = no leak).
The events CSV is written as the run goes (flushed every second), so it
survives a kill. ``--event-heavy`` makes the robots keep colliding
(:data:`EVENT_HEAVY`): the event stream's memory is soaked too.

``--resets N`` soaks the other way a long session uses memory: N × (reset, one
step) of a Simulation (``--env``: a ``SwarmEnv``), RSS sampled as above; each
reset builds a new world, so whatever one leaves behind adds up.
"""

from __future__ import annotations

import argparse
import gc
import json
import sys
import time

import numpy as np
import pymunk

from ..core.records.events import event_columns
from ..core.simulation import Simulation
from ..core.swarm.end_rules import EndRules, Stall, Swarm
from ..core.swarm.status import Status
from ..output import files as output
from ..output.events import EventStream
from ..spec.loading import load_scenario
from ..spec.seeding import generator

DEFAULT_SCENARIO = "square9"
"""A built-in scenario (:mod:`swarmphys.spec.catalog`)."""

EVENT_HEAVY = ["behaviors.keep_distance.weight=1", "behaviors.keep_distance.distance=0.05",
               "collisions.crash_speed=null"]
"""``--event-heavy``: the robots pulled together (``keep_distance`` toward a 5 cm
distance from their leader) and never crashing, so they keep bumping: square9 makes
~450 collision events per 1,000 steps this way (~10 without)."""


class Respawner:
    """Observer that keeps a swarm coming back (see the module docstring); uses only
    the simulation's and the world's public life-cycle API."""

    phases = ("reset", "arrivals", "end")

    def __init__(self, lap_steps: int, lap_jitter: float) -> None:
        self.lap_steps = lap_steps
        self.lap_jitter = lap_jitter

    def on_phase(self, sim: Simulation, phase: str) -> None:
        if phase == "reset":
            self._start(sim)
        elif phase == "arrivals":
            arrived = int(np.sum(sim.arrival_step >= 0))
            new, self._arrived = arrived - self._arrived, arrived
            self.arrivals += new
            if new:
                self._last_progress = sim.steps
            self._respawn_gone(sim)
        elif not sim.done:
            swarm = Swarm.of(sim.active, sim.arrival_step)
            stalled = self.stall is not None and self.stall.reached(sim, swarm) \
                and sim.steps - self._lap_step >= self.stall.window
            if stalled or sim.steps - self._last_progress >= self.lap_steps:
                self._new_lap(sim)

    def _start(self, sim: Simulation) -> None:
        sc = sim.scenario
        self.starts = sim.world.positions().copy()
        self.respawns = self.arrivals = self.laps = 0
        self.lap_rng = generator(sc.seed, "soak_laps")
        self.stall = Stall(sc.stall.steps, sc.stall.distance, self.starts) \
            if sc.stall.steps < sc.max_steps else None
        self._arrived = 0
        self._last_progress = self._lap_step = 0

    def _respawn_gone(self, sim: Simulation) -> None:
        for i in np.flatnonzero((sim.status == Status.ARRIVED) & ~sim.world.in_world):
            self._respawn(sim, int(i))

    def _new_lap(self, sim: Simulation) -> None:
        """Every robot back at its start, at rest; the stall window starts over."""
        starts = self.starts + self.lap_rng.uniform(-self.lap_jitter, self.lap_jitter,
                                                    self.starts.shape)
        for i in np.flatnonzero(sim.status == Status.ACTIVE):
            sim.world.teleport(int(i), starts[i])
        self._respawn_gone(sim)
        if self.stall is not None:
            self.stall.reset(starts)
        self._last_progress = self._lap_step = sim.steps
        self.laps += 1

    def _respawn(self, sim: Simulation, i: int) -> None:
        start = (float(self.starts[i, 0]), float(self.starts[i, 1]))
        radius = float(sim.world.radii[i])
        if sim.world.space.point_query_nearest(start, 2 * radius,
                                               pymunk.ShapeFilter()) is not None:
            return
        sim.revive(i, start)
        self._arrived -= 1
        self.respawns += 1


class RespawningSimulation(Simulation):
    """A simulation whose arrived robots return to their starts: a run that never
    runs out of robots. ``respawns`` counts the returns, ``arrivals`` every arrival,
    ``laps`` the restarts after a stall (:class:`Respawner`)."""

    def __init__(self, scenario, lap_steps: int = 1000, lap_jitter: float = 0.05,
                 **kwargs) -> None:
        if scenario.target.on_arrival != "remove":
            raise ValueError("respawning needs target.on_arrival: remove")
        super().__init__(scenario, end_rules=lambda sc, pos: EndRules.of(sc, pos, stall=False),
                         **kwargs)
        self.respawner = Respawner(lap_steps, lap_jitter)
        self.attach(self.respawner)

    @property
    def starts(self) -> np.ndarray:
        """(N, 2) where each robot comes back, m."""
        return self.respawner.starts

    @property
    def respawns(self) -> int:
        return self.respawner.respawns

    @property
    def arrivals(self) -> int:
        return self.respawner.arrivals

    @property
    def laps(self) -> int:
        return self.respawner.laps


def rss_bytes() -> int:
    """Resident set size of this process, bytes."""
    try:
        import psutil
    except ImportError:  # Linux without psutil
        with open("/proc/self/statm") as fh:
            import os

            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    return psutil.Process().memory_info().rss


def soak(scenario, steps: int, interval: int, events: str | None,
         lap_steps: int = 1000, log=print) -> dict:
    """Run ``steps`` steps of a respawning swarm; sample memory every ``interval`` steps."""
    sc = scenario.model_copy(update={"max_steps": steps})
    stream = EventStream(events, what=f"--events {events}",
                         columns=event_columns(sc)) if events else None
    sim = RespawningSimulation(sc, lap_steps=lap_steps, event_sink=stream.write if stream else None,
                               keep_events=False)
    samples = []

    def sample() -> None:
        samples.append({"step": sim.steps, "rss_mb": rss_bytes() / 2**20,
                        "objects": len(gc.get_objects()), "arrivals": sim.arrivals,
                        "laps": sim.laps,
                        "events": sum(v["events"] for v in sim.collisions.counts().values()),
                        "wall_s": time.perf_counter() - t0})
        s = samples[-1]
        log(f"step {s['step']:>9}  rss {s['rss_mb']:8.2f} MB  objects {s['objects']:>8}  "
            f"arrivals {s['arrivals']:>7}  laps {s['laps']:>5}  events {s['events']:>7}  "
            f"{s['wall_s']:8.1f} s")

    t0 = time.perf_counter()
    try:
        sample()
        while sim.steps < steps and sim.step():
            if sim.steps % interval == 0:
                sample()
        if samples[-1]["step"] != sim.steps:
            sample()
    finally:
        if stream is not None:
            stream.close()
    return _summary(samples, {
        "scenario": sc.name, "steps": sim.steps, "end_reason": sim.end_reason,
        "arrivals": sim.arrivals, "respawns": sim.respawns, "laps": sim.laps,
        "events_written": stream.rows if stream else None,
        "events": samples[-1]["events"], "wall_s": time.perf_counter() - t0})


def soak_resets(scenario, resets: int, interval: int, env: bool = False, log=print) -> dict:
    """``resets`` × (reset, one step) of one :class:`Simulation` (or, ``env``, of a
    ``SwarmEnv``: its reset and one zero action); memory sampled every ``interval``.

    Each reset builds a new world (the same bits as a fresh run), so anything a world
    leaves behind adds up here (issue 23: 24.6 MiB over 3,000 resets before the
    batch buffers freed their C arrays). Warm-up is the first tenth: pymunk's shapes,
    joints and handlers hold themselves in reference cycles, so an old world is freed
    by CPython's full collections only, which come every few hundred resets; until
    the first ones RSS climbs to that high-water mark (~35 MB on square9), then stays.
    """
    if env:
        from ..envs import SwarmEnv

        gym = SwarmEnv(scenario)
        gym.reset(seed=scenario.seed)
        action = np.zeros(gym.action_space.shape)

        def once() -> None:
            gym.reset()
            gym.step(action)
    else:
        sim = Simulation(scenario)

        def once() -> None:
            sim.reset()
            sim.step()
    samples: list[dict] = []
    t0 = time.perf_counter()

    def sample(k: int) -> None:
        samples.append({"resets": k, "rss_mb": rss_bytes() / 2**20,
                        "objects": len(gc.get_objects()), "wall_s": time.perf_counter() - t0})
        s = samples[-1]
        log(f"reset {k:>7}  rss {s['rss_mb']:8.2f} MB  objects {s['objects']:>8}  "
            f"{s['wall_s']:8.1f} s")

    sample(0)
    for k in range(1, resets + 1):
        once()
        if k % interval == 0 or k == resets:
            sample(k)
    warm = next((k for k, s in enumerate(samples) if s["resets"] >= resets // 10), 1)
    return _summary(samples, {"scenario": scenario.name, "mode": "env" if env else "simulation",
                              "resets": resets, "wall_s": time.perf_counter() - t0}, warm)


def _summary(samples: list[dict], head: dict, warm: int = 1) -> dict:
    """``head`` and RSS at the start, after warm-up (sample ``warm``: the first interval
    of a long run; the first tenth of a reset soak, see :func:`soak_resets`), at the end."""
    warm = samples[min(warm, len(samples) - 1)]
    rss = [s["rss_mb"] for s in samples]
    return {**head, "rss_mb_start": rss[0], "rss_mb_after_warmup": warm["rss_mb"],
            "rss_mb_end": rss[-1], "rss_mb_max": max(rss),
            "rss_growth_after_warmup_mb": rss[-1] - warm["rss_mb"],
            "objects_after_warmup": warm["objects"], "objects_end": samples[-1]["objects"],
            "samples": samples}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m swarmphys.tools.soak", description=__doc__.split(
        "\n\n")[0])
    p.add_argument("scenario", nargs="?", default=str(DEFAULT_SCENARIO),
                   help="scenario file or built-in name (default: square9)")
    p.add_argument("--steps", type=int, default=1_000_000)
    p.add_argument("--resets", type=int, default=None, metavar="N",
                   help="instead of one long run: N × (reset, one step), memory sampled "
                        "(a reset builds a new world; what one leaves behind adds up)")
    p.add_argument("--env", action="store_true",
                   help="with --resets: reset a SwarmEnv instead of a Simulation "
                        "(needs the rl extra)")
    p.add_argument("--event-heavy", action="store_true",
                   help="robots pulled together and never crashing, so they keep "
                        "colliding: " + " ".join(f"--set {o}" for o in EVENT_HEAVY))
    p.add_argument("--interval", type=int, default=None,
                   help="steps between memory samples (default: steps / 20)")
    p.add_argument("--events", metavar="EVENTS.csv", help="stream events here")
    p.add_argument("--lap-steps", type=int, default=1000,
                   help="start a new lap when nobody arrived for this many steps")
    p.add_argument("--json", metavar="OUT.json", help="write the summary and samples")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="K=V")
    args = p.parse_args(argv)
    if args.steps < 1 or (args.resets is not None and args.resets < 1):
        p.error("--steps and --resets must be positive")
    if args.interval is not None and args.interval < 1:
        p.error("--interval must be positive")
    if args.env and args.resets is None:
        p.error("--env needs --resets")
    if args.resets is not None and args.events:
        p.error("--events is for the long run; --resets writes none")
    interval = args.interval or max(1, (args.resets or args.steps) // 20)
    overrides = [*(EVENT_HEAVY if args.event_heavy else []), *args.overrides]
    from ..errors import ScenarioError, UsageError
    from ..spec.catalog import resolve

    try:
        output.check_distinct({"--events": args.events, "--json": args.json},
                              {"SCENARIO": resolve(args.scenario)})
        output.check(args.events, "--events")
        output.check(args.json, "--json")
        sc = load_scenario(args.scenario, overrides)
        if args.resets is not None:
            result = soak_resets(sc, args.resets, interval, env=args.env)
        else:
            result = soak(sc, args.steps, interval, args.events, lap_steps=args.lap_steps)
        if args.json:
            output.write_text(args.json, json.dumps(result, indent=2) + "\n",
                              f"--json {args.json}")
    except (ScenarioError, UsageError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    done = f"{result['resets']} resets" if args.resets is not None else \
        f"{result['steps']} steps, {result['events']} events"
    print(f"{done} in {result['wall_s']:.1f} s; "
          f"RSS {result['rss_mb_after_warmup']:.2f} MB after warm-up → "
          f"{result['rss_mb_end']:.2f} MB at the end "
          f"({result['rss_growth_after_warmup_mb']:+.2f} MB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
