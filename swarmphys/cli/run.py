"""``swarmphys run SCENARIO``: one run, a window when there is a display,
headless otherwise, with a summary table and the files asked for."""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

from .common import (
    LOG,
    NOTICE,
    add_recording_options,
    add_scenario_options,
    check_output_path,
    has_display,
    scenario_file,
)
from .progress import run_with_bar, step_bar, warn_big_gif

if TYPE_CHECKING:
    from ..core.simulation import Simulation

STEP_PATHS = ("auto", "general", "small", "compiled")
"""``core.simulation.STEP_PATHS``, named here so that ``--help`` needs no core import
(tests/cli/test_fast_start.py checks the two are equal)."""


def add_parser(sub) -> None:
    p = sub.add_parser("run", help="run one scenario",
                       description="Run a scenario. Opens a window when a display is present "
                                   "(unless --headless); headless prints a summary table.")
    add_scenario_options(p)
    p.add_argument("--headless", action="store_true", help="no window, print a summary")
    p.add_argument("--report", metavar="OUT.json",
                   help="write the run report (JSON); - for standard output")
    p.add_argument("--events", metavar="EVENTS.csv",
                   help="stream one row per collision event and fired fault, as they happen; "
                        "- for standard output")
    p.add_argument("--trajectory", metavar="TRAJ.npz",
                   help="write every robot's position at every step")
    p.add_argument("--lidar", default="fast",
                   help="lidar implementation: fast (default) or segment, the per-ray pymunk "
                        "query it is proven equal to")
    p.add_argument("--step", default="auto", choices=STEP_PATHS,
                   help="the step's path: auto (default: the fastest that models the "
                        "scenario), general, small (the small-swarm step) or compiled (a "
                        "whole kinematic run in one compiled call, headless only); the "
                        "numbers are the same on every path")
    add_recording_options(p)
    p.add_argument("--record", metavar="OUT", help="record the run without a window: OUT.gif, "
                   "OUT.mp4, or a folder FRAMES/ of PNGs (needs the 'video' extra for GIF/MP4)")
    p.set_defaults(func=run)


INTERPRETED = ("first run on this machine: the kernels compile in the background for the "
               "next runs; this one steps them in Python (same results, slower)")
"""Said on stderr when a small swarm's first run is interpreted (:mod:`swarmphys.tools.warmup`)."""


def make_simulation(path: str, overrides: list[str], seed: int | None, **kwargs) -> Simulation:
    """Load a scenario and build its world; world-level errors name the file too."""
    from ..core.simulation import Simulation
    from ..errors import naming_file
    from ..spec.loading import load_scenario, read_yaml_file
    from ..tools import warmup

    sc = load_scenario(path, overrides, seed)
    if warmup.first_run(sc.robot_count, sc.max_rays):
        LOG.log(NOTICE, INTERPRETED)
    LOG.debug(f"scenario {sc.name} from {path}: {sc.robot_count} robots, seed {sc.seed}, "
              f"max_steps {sc.max_steps}, hash {sc.digest()[:12]}")
    with naming_file(path, lambda: read_yaml_file(path)[2], overrides):
        return Simulation(sc, **kwargs)


def run(args) -> int:
    from ..core.records.events import event_columns
    from ..core.records.trajectory import write_trajectory
    from ..errors import SimulationError, UsageError
    from ..output.events import EventStream
    from ..output.files import check_distinct, check_stdout
    from ..output.report import write_report
    from ..sensing.lidar import LIDARS

    if args.lidar not in LIDARS:
        raise UsageError(f"--lidar {args.lidar}: expected one of {', '.join(sorted(LIDARS))}")
    outputs = {f"--{o}": getattr(args, o) for o in ("report", "events", "trajectory", "record")}
    check_distinct(outputs, {"SCENARIO": scenario_file(args.scenario)})
    table_to = sys.stderr if check_stdout(outputs) else sys.stdout
    for option in ("report", "events", "trajectory"):
        check_output_path(getattr(args, option), f"--{option}")
    if args.record:
        from ..viz.recorder import check_output

        check_output(args.record, "--record", force=args.force)
    sim = make_simulation(args.scenario, args.overrides, args.seed, lidar=args.lidar,
                          record_trajectory=args.trajectory is not None, step=args.step)
    if sim.scenario.arena.map is not None:   # an input known once the scenario is read
        check_distinct(outputs, {"SCENARIO": scenario_file(args.scenario),
                                 "arena.map": sim.scenario.arena.map})
    if args.trajectory:
        bound_trajectory(sim, args.trajectory)
    size = None
    if args.record:
        from ..viz.recorder import parse_size

        size = parse_size(args.size, sim.scenario)  # a bad --size fails before any file opens
    stream = EventStream(args.events, what=f"--events {args.events}",
                         columns=event_columns(sim.scenario)) if args.events else None
    if stream is not None:
        sim.attach(stream)
    failure = None
    try:
        sim = _run(sim, args, size)
    except SimulationError as e:  # the outputs still get the state of the last good step
        failure = e
    finally:
        if stream is not None:
            stream.close()
    report = sim.report()
    if args.report:
        write_report(report, args.report, f"--report {args.report}")
        LOG.debug(f"wrote the report to {args.report}")
    if args.trajectory:
        write_trajectory(sim, args.trajectory, f"--trajectory {args.trajectory}")
        sim.trajectory.close()
        LOG.debug(f"wrote the trajectory to {args.trajectory}")
    if not args.quiet:
        print(summary_table(report), file=table_to)
    if failure is not None:
        raise SimulationError(f"{failure}; the outputs hold the state after step "
                              f"{sim.steps}") from None
    return 0


def bound_trajectory(sim: Simulation, path: str) -> None:
    """Keep the ``--trajectory`` rows of a run too long for memory on disk, beside
    ``path``, as they come (:data:`~swarmphys.core.records.trajectory.MAX_IN_MEMORY`); refuse,
    before the run, one whose rows the disk there cannot hold (the estimate is for
    ``max_steps``)."""
    import os
    import shutil

    from ..core.records.trajectory import MAX_IN_MEMORY, estimate_bytes
    from ..errors import UsageError

    need = estimate_bytes(sim.scenario)
    if need <= MAX_IN_MEMORY:
        return
    folder = os.path.dirname(os.path.abspath(path))
    free = shutil.disk_usage(folder).free
    if need > free:
        raise UsageError(
            f"--trajectory {path}: {sim.scenario.max_steps} steps of "
            f"{sim.scenario.robot_count} robots with {sim.scenario.max_rays} rays need up "
            f"to {need / 2**30:.3g} GiB, {free / 2**30:.3g} GiB free in {folder}; lower "
            f"max_steps, the robots or the rays, or write it elsewhere")
    sim.trajectory.spill(folder)


def _run(sim: Simulation, args, size: tuple[int, int] | None) -> Simulation:
    """Run to the end: recording ``size`` frames, headless or in the window (then finished
    headless)."""
    if args.record:
        record(sim, args, size)
    elif args.headless or not window_possible():
        run_with_bar(sim, step_bar(sim.scenario.max_steps, sim.scenario.name,
                                   quiet=args.quiet))
    else:
        from ..viz.viewer import WindowError, view

        try:
            sim = view(sim, args)
        except WindowError as e:
            LOG.warning(f"{e}: running headless")
        else:
            if not sim.done:
                LOG.warning(f"window closed at step {sim.steps}: finishing the run headless "
                         "(Ctrl-C stops)")
        sim.run()
    return sim


def window_possible() -> bool:
    """Whether the viewer can open; says in one line why not."""
    from ..errors import MissingDependencyError
    from ..viz.draw import import_pygame

    if not has_display():
        LOG.warning("no display found: running headless")
        return False
    try:
        import_pygame()
    except MissingDependencyError as e:
        LOG.warning(f"no window: {e}; running headless")
        return False
    return True


def record(sim, args, size: tuple[int, int]) -> None:
    """Run to the end while drawing ``size`` frames into ``--record`` (no window)."""
    from ..core.records.snapshot import frame_steps
    from ..viz.recorder import Recorder, open_writer, record_run

    what = f"--record {args.record}"
    warn_big_gif(args.record, len(frame_steps(sim.scenario.max_steps, args.every)),
                 args.every, what, upper=True)
    writer = open_writer(args.record, args.fps, what, force=args.force)
    bar = step_bar(sim.scenario.max_steps, "recording", quiet=args.quiet)
    with Recorder(writer, sim.scenario, size) as rec:
        if bar is None:
            record_run(sim, rec, every=args.every)
        else:
            with bar:
                record_run(sim, rec, every=args.every,
                           on_step=lambda n: bar.update(n - bar.n))
    LOG.info(f"recorded {rec.frames} frames to {args.record}")


def summary_table(r: dict) -> str:
    """A short human-readable table of a report."""
    from ..core.records.events import CATEGORIES

    rb = r["robots"]
    last = r["last_arrival_step"]
    rows = [
        ("scenario", f"{r['scenario']} (seed {r['seed']})"),
        ("weights", ", ".join(f"{k}={v:g}" for k, v in r["weights"].items())),
        ("steps", f"{r['steps']} (end: {r['end_reason']})"),
        ("robots", f"{rb['count']}: {rb['arrived']} arrived, {rb['crashed']} crashed, "
                   f"{rb['failed']} failed, {rb['active']} still active"),
    ]
    for name, g in r.get("groups", {}).items():
        gb = g["robots"]
        rows.append((f"  group {name}", f"{gb['count']}: {gb['arrived']} arrived, "
                     f"{gb['crashed']} crashed, {gb['failed']} failed, "
                     f"{g['collisions_total']['events']} collision events"))
    rows.append(("last arrival", "-" if last is None else f"step {last}"))
    for c in CATEGORIES:
        n = r["collisions"][c]
        rows.append((f"{c.replace('_', '-')} collisions",
                     f"{n['events']} events, {n['episodes']} episodes"))
    if "collisions_between_groups" in r:
        n = r["collisions_between_groups"]
        rows.append(("between groups", f"{n['events']} events, {n['episodes']} episodes"))
    sep = r["min_robot_separation"]
    rows.append(("min robot gap", "-" if sep is None else f"{sep:.4f} m"))
    sps = r["steps_per_second"]
    rows.append(("speed", "-" if sps is None else f"{sps:,.0f} steps/s "
                 f"({r['wall_time_s']:.2f} s wall)"))
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)
