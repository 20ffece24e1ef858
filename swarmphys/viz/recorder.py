"""Recording a run as frames: an animated GIF, an MP4 video or a folder of PNGs.

Frames are drawn off-screen on a plain pygame ``Surface`` (no window, no
display needed) by :func:`swarmphys.viz.draw.draw_frame`, at step 0, every
``every``-th step and the last step (:func:`swarmphys.core.records.snapshot.frame_steps`),
and encoded by imageio (GIF through Pillow, MP4 through imageio-ffmpeg's
bundled ffmpeg). A PNG folder needs only pygame.

GIF and MP4 files are written to a temporary file next to the output and
renamed when complete: a failed recording leaves any earlier file intact.
"""

from __future__ import annotations

import importlib
import os
import re
from collections.abc import Callable

import numpy as np

from ..core.records.snapshot import Trail, frame_steps, from_simulation
from ..core.records.trajectory import Trajectory
from ..core.simulation import Simulation
from ..errors import MissingDependencyError, UsageError
from ..output import files as output
from ..spec.scenario import Scenario
from .draw import DrawOptions, draw_frame, fitted_size, frame_pixels, import_pygame

VIDEO_SUFFIXES = (".mp4", ".mov", ".mkv", ".avi", ".webm")
RECORD_WIDTH = 800
"""Default width of recorded frames, px; the height follows the arena's aspect."""
MAX_SIDE = 8192
"""Largest frame width or height, px (see docs/guide/viewer.md: an 8192 × 8192 frame is
256 MiB per copy, and pygame crashes past 2 GiB)."""
FRAME_NAME = re.compile(r"step_\d{6,}\.png")


def output_kind(path: str) -> str:
    """"gif", "video" or "frames" (a folder: ends with a slash, exists, or has no suffix)."""
    suffix = os.path.splitext(path.rstrip("/\\"))[1].lower()
    if path.endswith(("/", os.sep)) or os.path.isdir(path) or not suffix:
        return "frames"
    if suffix == ".gif":
        return "gif"
    if suffix in VIDEO_SUFFIXES:
        return "video"
    raise UsageError(f"{path}: cannot record to {suffix} files; expected .gif, "
                     f"{', '.join(VIDEO_SUFFIXES)} or a folder (ending in /) for PNG frames")


def check_output(path: str, option: str, force: bool = False) -> str:
    """Fail before any simulation when ``path`` cannot be recorded to; returns its kind.

    A PNG folder that already holds files is refused unless ``force``: its frames
    would be written over, or mixed with the earlier recording's.
    """
    kind = output_kind(path)
    if kind in ("gif", "video"):
        _require("imageio", f"{option} {path}")
    import_pygame("viewer" if kind == "frames" else "video")
    if kind == "video":
        ffmpeg = _require("imageio_ffmpeg", f"{option} {path}")
        try:
            ffmpeg.get_ffmpeg_exe()
        except RuntimeError as e:
            raise MissingDependencyError(f"{option} {path}: no ffmpeg found ({e}); "
                                         "pip install 'swarmphys[video]'") from None
    if kind != "frames":
        output.check(path, option)
        return kind
    target = path.rstrip("/\\") or "."
    folder = os.path.dirname(os.path.abspath(target))
    if not os.path.isdir(folder):
        raise UsageError(f"{option} {path}: folder {folder} does not exist")
    output.check_folder(target, option)
    if not force and os.path.isdir(target) and os.listdir(target):
        raise UsageError(f"{option} {path}: the folder is not empty; its PNG frames would "
                         "be written over (add --force, or choose an empty folder)")
    return kind


def _require(module: str, what: str):
    try:
        return importlib.import_module(module)
    except ImportError:
        raise MissingDependencyError(
            f"{what} needs {module}: pip install 'swarmphys[video]'") from None


def default_size(scenario: Scenario, width: int = RECORD_WIDTH) -> tuple[int, int]:
    """``width`` and the height that fits the arena and the status bar at that width
    (even numbers, as video encoders want): :func:`~swarmphys.viz.draw.fitted_size`."""
    return fitted_size(scenario, width)


def parse_size(text: str | None, scenario: Scenario) -> tuple[int, int]:
    """``WIDTH`` or ``WIDTHxHEIGHT`` in pixels (None: :func:`default_size`)."""
    if text is None:
        return default_size(scenario)
    try:
        parts = [int(p) for p in text.lower().split("x")]
    except ValueError:
        parts = []
    size = None
    if len(parts) == 1 and 64 <= parts[0] <= MAX_SIDE:
        size = default_size(scenario, parts[0])
    elif len(parts) == 2 and 64 <= min(parts) and max(parts) <= MAX_SIDE:
        size = parts[0], parts[1]
    if size is None:
        raise UsageError(f"--size {text}: expected WIDTH or WIDTHxHEIGHT in pixels, each "
                         f"from 64 to {MAX_SIDE}")
    if max(size) > MAX_SIDE:
        raise UsageError(f"--size {text}: this arena's frames would be {size[0]}x{size[1]} "
                         f"px, more than {MAX_SIDE} high; give a smaller width")
    return size


class _ImageioWriter:
    """GIF or video through imageio, into a temporary file that becomes the output on
    close (:class:`swarmphys.output.files.Replacement`)."""

    def __init__(self, path: str, kind: str, fps: float, what: str | None = None) -> None:
        import imageio.v2 as iio

        self.path = path
        self._out = output.replacing(path, what)
        self.tmp = self._out.tmp
        try:
            if kind == "gif":
                # GIF delays are in 1/100 s; Pillow merges identical consecutive frames
                self._w = iio.get_writer(self.tmp, mode="I", duration=1000.0 / fps, loop=0)
            else:
                self._w = iio.get_writer(self.tmp, fps=fps, macro_block_size=2,
                                         ffmpeg_log_level="error")
        except BaseException:
            self._out.discard()
            raise

    def write(self, frame: np.ndarray, step: int) -> None:
        with output.converted(self._out.what):
            self._w.append_data(frame)

    def close(self) -> None:
        try:
            with output.converted(self._out.what):
                self._w.close()
        except BaseException:
            self._out.discard()
            raise
        self._out.commit()

    def abort(self) -> None:
        try:
            self._w.close()
        finally:
            self._out.discard()


class _PngFolderWriter:
    """``step_NNNNNN.png`` per frame, named by the step it shows, each written by the
    rules of :mod:`swarmphys.output.files`. With ``force``, frames left by an earlier
    recording that this one did not write are removed at the end."""

    def __init__(self, path: str, what: str | None = None, force: bool = False) -> None:
        self.path = path.rstrip("/\\") or "."
        self.what = what or path
        self.force = force
        self.written: set[str] = set()
        with output.converted(self.what):
            os.makedirs(self.path, exist_ok=True)

    def write(self, frame: np.ndarray, step: int) -> None:
        pygame = import_pygame()
        h, w, _ = frame.shape
        surf = pygame.image.frombuffer(np.ascontiguousarray(frame).tobytes(), (w, h), "RGB")
        name = f"step_{step:06d}.png"
        output.write_file(os.path.join(self.path, name),
                          lambda tmp: pygame.image.save(surf, tmp), self.what)
        self.written.add(name)

    def close(self) -> None:
        if not self.force:
            return
        with output.converted(self.what):
            for name in os.listdir(self.path):
                if FRAME_NAME.fullmatch(name) and name not in self.written:
                    os.unlink(os.path.join(self.path, name))

    def abort(self) -> None:
        pass


def open_writer(path: str, fps: float, what: str | None = None, force: bool = False):
    """The writer of ``path``'s kind; ``what`` names it in messages (``--record out.gif``),
    ``force`` lets a PNG folder that holds files be written over."""
    kind = output_kind(path)
    if kind == "frames":
        return _PngFolderWriter(path, what, force)
    return _ImageioWriter(path, kind, fps, what)


class Recorder:
    """Draws snapshots off-screen and hands the pixels to a writer.

    Call :meth:`push` with the robots' positions after every step (trails
    need every step) and :meth:`write` for the steps to be drawn. Use as a
    context manager: an exception discards the unfinished file.
    """

    def __init__(self, writer, scenario: Scenario, size: tuple[int, int],
                 options: DrawOptions | None = None) -> None:
        self.writer = writer
        self.scenario = scenario
        self.options = options or DrawOptions()
        try:
            self.surface = import_pygame().Surface(size)
        except BaseException:
            writer.abort()  # no ``with`` block yet to discard the unfinished file
            raise
        self.trail = Trail()
        self.frames = 0

    def push(self, positions: np.ndarray) -> None:
        self.trail.push(positions)

    def write(self, snap) -> None:
        draw_frame(self.surface, self.scenario, snap, self.trail.points(), self.options)
        self.writer.write(frame_pixels(self.surface), snap.step)
        self.frames += 1

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.writer.close()
        else:
            self.writer.abort()


def record_run(sim: Simulation, recorder: Recorder, every: int = 1,
               on_step: Callable[[int], None] | None = None) -> None:
    """Run ``sim`` to its end, drawing step 0, every ``every``-th step and the last.

    The simulation runs exactly the steps it runs without recording: drawing
    only reads its state. ``on_step(steps)`` is called after each step (a progress bar).
    """
    recorder.push(sim.positions)
    recorder.write(from_simulation(sim))
    written = sim.steps
    while not sim.done:
        before = sim.steps
        sim.step()
        if on_step is not None:
            on_step(sim.steps)
        if sim.steps == before:
            continue
        recorder.push(sim.positions)
        if sim.steps % every == 0:
            recorder.write(from_simulation(sim))
            written = sim.steps
    if written != sim.steps:
        recorder.write(from_simulation(sim))


def render_trajectory(traj: Trajectory, recorder: Recorder, every: int = 1,
                      on_step: Callable[[int], None] | None = None) -> None:
    """Draw a saved run: the same frames :func:`record_run` draws for the live run.
    ``on_step(k)`` is called at each step ``k`` (a progress bar)."""
    due = set(frame_steps(traj.steps, every))
    for k in range(traj.steps + 1):
        if on_step is not None:
            on_step(k)
        recorder.push(traj.positions[k])
        if k in due:
            recorder.write(traj.snapshot(k))
