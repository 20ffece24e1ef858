"""``swarmphys render TRAJ.npz -o OUT``: draw a saved trajectory again, without
re-simulating, into a GIF, an MP4 or a folder of PNG frames."""

from __future__ import annotations

from .common import LOG, add_output_option, add_recording_options


def add_parser(sub) -> None:
    p = sub.add_parser("render", help="draw a saved trajectory into a GIF, MP4 or PNG frames",
                       description="Draw a trajectory written by `run --trajectory` into "
                                   "OUT.gif, OUT.mp4 or a folder FRAMES/ of PNGs. With the "
                                   "same --fps/--every/--size it gives the frames `run "
                                   "--record` gives.")
    p.add_argument("trajectory", metavar="TRAJ.npz", help="trajectory file of `run --trajectory`")
    add_output_option(p, "output", required=True,
                      help="OUT.gif, OUT.mp4 or FRAMES/ (GIF and MP4 need the 'video' extra)")
    add_recording_options(p)
    p.set_defaults(func=render)


def render(args) -> int:
    from ..core.records.trajectory import Trajectory
    from ..output.files import check_distinct
    from ..viz.recorder import Recorder, check_output, open_writer, parse_size, render_trajectory

    check_distinct({"-o": args.output}, {"TRAJ.npz": args.trajectory})
    check_output(args.output, "-o", force=args.force)
    from ..core.records.snapshot import frame_steps
    from .progress import step_bar, warn_big_gif

    traj = Trajectory(args.trajectory)
    size = parse_size(args.size, traj.scenario)
    what = f"-o {args.output}"
    warn_big_gif(args.output, len(frame_steps(traj.steps, args.every)), args.every, what,
                 upper=False)
    writer = open_writer(args.output, args.fps, what, force=args.force)
    bar = step_bar(traj.steps + 1, "rendering", quiet=args.quiet)
    with Recorder(writer, traj.scenario, size) as rec:
        if bar is None:
            render_trajectory(traj, rec, every=args.every)
        else:
            with bar:
                render_trajectory(traj, rec, every=args.every,
                                  on_step=lambda k: bar.update(k + 1 - bar.n))
    LOG.info(f"rendered {rec.frames} frames of {traj.steps} steps to {args.output}")
    return 0
