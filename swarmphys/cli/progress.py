"""Feedback on long commands: a step bar on a terminal, silence when piped.

``run`` (headless), ``run --record`` and ``render`` show a tqdm bar on stderr when
stderr is a terminal, after :data:`DELAY` s (a short run shows nothing); with stderr
redirected or piped, or with ``--quiet``, nothing is shown. A sweep has its own bar
(:mod:`swarmphys.experiments.sweep.progress`).
"""

from __future__ import annotations

import sys

DELAY = 1.0
"""Seconds before a bar appears: runs shorter than that print nothing."""

GIF_FRAMES_WARNING = 500
"""A GIF of more frames than this gets a warning before it is drawn: GIF frames are
drawn and compressed one by one (1,285 frames at 800 px took 287 s and 6 MB in one
measurement), where an MP4 or a larger ``--every`` is quicker and smaller."""


def on_terminal(stream=None) -> bool:
    stream = stream if stream is not None else sys.stderr
    return bool(getattr(stream, "isatty", lambda: False)())


def step_bar(total: int, desc: str, *, quiet: bool = False):
    """A tqdm bar of ``total`` steps on stderr, or None when it would not show."""
    if quiet or not on_terminal():
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="step", file=sys.stderr, delay=DELAY,
                dynamic_ncols=True, leave=False, smoothing=0.1)


def run_with_bar(sim, bar) -> None:
    """Step ``sim`` to its end, advancing ``bar``; without one, or on the compiled path
    (the whole run in one call, which a per-step loop would bypass), ``sim.run()``."""
    if bar is None or getattr(sim, "step_path", None) == "compiled":
        if bar is not None:
            bar.close()
        sim.run()
        return
    with bar:
        while sim.step():
            bar.update(sim.steps - bar.n)
        bar.update(sim.steps - bar.n)


def warn_big_gif(path: str, frames: int, every: int, what: str, *, upper: bool) -> None:
    """One line on stderr when a GIF would have more than :data:`GIF_FRAMES_WARNING`
    frames; ``upper``: ``frames`` is the most the run can draw (it may end sooner)."""
    if not path.lower().endswith(".gif") or frames <= GIF_FRAMES_WARNING:
        return
    factor = -(-frames // GIF_FRAMES_WARNING)
    print(f"warning: {what}: {'up to ' if upper else ''}{frames:,} GIF frames at --every "
          f"{every}: slow to write and a large file (1,285 frames took 287 s and 6 MB in "
          f"one measurement); --every {every * factor} draws at most about "
          f"{GIF_FRAMES_WARNING}, or record an .mp4", file=sys.stderr, flush=True)
