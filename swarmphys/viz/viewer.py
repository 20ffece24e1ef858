"""The interactive window of ``swarmphys run``: watch, pause, step, speed up.

One frame (:meth:`Viewer.tick`) = handle the queued input, run as many
control steps as the speed asks for, draw once. The window is paced to
``fps`` frames per second and never drives the model differently: the
simulation takes the same steps it takes headless, only more or fewer of
them per frame, so its report is the same.

Keys (also shown by ``H`` or ``?``):

====================  ==========================================
space                 pause / resume
→                     one step (while paused)
+ / −                 faster / slower (steps per frame ×2 / ÷2)
L                     lidar rays on / off
T                     trails on / off
R                     restart the run (same scenario and seed)
S                     screenshot PNG in the current folder
Esc / Q               quit
H / ?                 this list
====================  ==========================================
"""

from __future__ import annotations

import os
import sys
import time
from collections import deque
from dataclasses import replace

from ..core.records.snapshot import Trail, from_simulation
from ..core.simulation import Simulation
from ..core.swarm.status import Status
from ..errors import SwarmphysError
from ..output import files as output
from ..output.names import file_stem
from .draw import (
    BAR,
    BAR_TEXT,
    FLOOR,
    LEADER,
    RAY_HIT,
    ROBOT_COLORS,
    TARGET,
    DrawOptions,
    draw_frame,
    draw_text,
    group_color,
    import_pygame,
)

SPEEDS = (0.125, 0.25, 0.5, 1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 1024)
"""Steps per frame the + and − keys go through (below 1: one step every few frames)."""
DEFAULT_SPEED = 1
FPS = 60
FRAME_BUDGET = 0.1
"""s of stepping per frame at most: the window answers keys at 10 frames/s or more."""

HELP = [
    ("space", "pause / resume"),
    ("right arrow", "one step (while paused)"),
    ("+ / −", "faster / slower"),
    ("L", "lidar rays on / off"),
    ("T", "trails on / off"),
    ("R", "restart"),
    ("S", "screenshot (PNG)"),
    ("Esc / Q", "quit"),
    ("H / ?", "this help"),
]


class WindowError(SwarmphysError):
    """The display refused a window (the run can go on headless)."""


class Viewer:
    """A window showing ``sim``. Reads the simulation and calls only ``step()`` and,
    on restart, ``reset()``.

    sim: the run to show.
    size: initial window size, px (resizable).
    fps: frames per second the window is paced to.
    frame_budget: at most this much wall time, s, is spent stepping in one frame,
        so that a high speed on a large swarm keeps the window responsive (the
        steps simply spread over more frames); None: always the full speed.
    """

    def __init__(self, sim: Simulation, *, size: tuple[int, int] = (1000, 800),
                 fps: int = FPS, screenshot_dir: str = ".",
                 frame_budget: float | None = FRAME_BUDGET) -> None:
        self.pygame = pygame = import_pygame()
        try:
            pygame.display.init()
            pygame.font.init()
            pygame.display.set_caption(f"swarmphys: {sim.scenario.name}")
            self.screen = pygame.display.set_mode(size, pygame.RESIZABLE)
        except pygame.error as e:
            pygame.display.quit()
            raise WindowError(f"cannot open a window: {e}") from None
        self.clock = pygame.time.Clock()
        self.sim = sim
        self.fps = fps
        self.frame_budget = frame_budget
        self.screenshot_dir = screenshot_dir
        self.options = DrawOptions()
        self.paused = False
        self.running = True
        self.show_help = False
        self.speed_index = SPEEDS.index(DEFAULT_SPEED)
        self.trail = Trail()
        self.trail.push(sim.positions)
        self._credit = 0.0
        self._single_step = False
        self._rate: deque[tuple[float, int]] = deque(maxlen=2 * fps)

    @property
    def speed(self) -> float:
        """Steps per frame."""
        return SPEEDS[self.speed_index]

    # --- one frame -----------------------------------------------------------

    def tick(self) -> bool:
        """Handle queued events, advance the simulation, draw. False once quit."""
        for event in self.pygame.event.get():
            self.handle(event)
        if not self.running:
            return False
        self.advance()
        self.draw()
        self.pygame.display.flip()
        return True

    def handle(self, event) -> None:
        pg = self.pygame
        if event.type == pg.QUIT:
            self.running = False
        elif event.type == pg.KEYDOWN:
            key, char = event.key, getattr(event, "unicode", "")
            if key in (pg.K_ESCAPE, pg.K_q):
                self.running = False
            elif key == pg.K_SPACE:
                self.paused = not self.paused
                self._credit = 0.0
            elif key == pg.K_RIGHT:
                if self.paused:
                    self._single_step = True
            elif key in (pg.K_PLUS, pg.K_EQUALS, pg.K_KP_PLUS) or char == "+":
                self.speed_index = min(self.speed_index + 1, len(SPEEDS) - 1)
            elif key in (pg.K_MINUS, pg.K_KP_MINUS) or char == "-":
                self.speed_index = max(self.speed_index - 1, 0)
            elif key == pg.K_l:
                self.options = replace(self.options, rays=not self.options.rays)
            elif key == pg.K_t:
                self.options = replace(self.options, trails=not self.options.trails)
            elif key == pg.K_r:
                self.restart()
            elif key == pg.K_s:
                self.screenshot()
            elif key in (pg.K_h, pg.K_QUESTION) or char == "?":
                self.show_help = not self.show_help

    def advance(self) -> int:
        """Run the steps this frame is due; returns how many ran."""
        if self.sim.done:
            return 0
        if self.paused:
            n, self._single_step = int(self._single_step), False
        else:
            self._credit += self.speed
            n = int(self._credit)
            self._credit -= n
        ran = 0
        deadline = None if self.frame_budget is None else time.perf_counter() + self.frame_budget
        for _ in range(n):
            before = self.sim.steps
            self.sim.step()
            if self.sim.steps != before:
                self.trail.push(self.sim.positions)
                ran += 1
            if self.sim.done or (deadline is not None and time.perf_counter() > deadline):
                break
        self._rate.append((time.perf_counter(), self.sim.steps))
        return ran

    # --- actions ---------------------------------------------------------------

    def restart(self) -> None:
        """The run again from step 0, same scenario and seed (:meth:`Simulation.reset`:
        its observers, e.g. an events file, start again too)."""
        self.sim.reset()
        self.trail.clear()
        self.trail.push(self.sim.positions)
        self._credit = 0.0
        self._rate.clear()

    def screenshot(self) -> str | None:
        """Save the window's picture (without the help overlay) as a PNG; returns its path
        (None, with a line on stderr, when it cannot be written)."""
        path = os.path.join(self.screenshot_dir,   # the name sanitised: no "../", no NUL
                            f"{file_stem(self.sim.scenario.name)}-step{self.sim.steps:06d}.png")
        help_shown, self.show_help = self.show_help, False
        self.draw()
        self.show_help = help_shown
        try:
            output.write_file(path, lambda tmp: self.pygame.image.save(self.screen, tmp))
        except output.OutputError as e:  # the run goes on; the window says nothing else
            print(f"screenshot not saved: {e}", file=sys.stderr)
            return None
        print(f"screenshot: {path}", file=sys.stderr)
        return path

    # --- drawing ---------------------------------------------------------------

    def status_extra(self) -> list[str]:
        sim = self.sim
        speed = self.speed
        per_frame = f"{speed:g} steps/frame" if speed >= 1 else f"1 step per {1 / speed:g} frames"
        rate = ""
        if len(self._rate) > 1 and self._rate[-1][0] > self._rate[0][0]:
            (t0, s0), (t1, s1) = self._rate[0], self._rate[-1]
            rate = f"   {(s1 - s0) / (t1 - t0):,.0f} steps/s"
        state = (f"ended: {sim.end_reason}" if sim.done
                 else "paused (right arrow: one step)" if self.paused else "running")
        return [f"speed {per_frame}{rate}   {self.clock.get_fps():.0f} fps", state, "H: keys"]

    def draw(self) -> None:
        draw_frame(self.screen, self.sim.scenario, from_simulation(self.sim),
                   self.trail.points(), self.options, extra_lines=self.status_extra())
        if self.show_help:
            self._draw_help()

    def _draw_help(self) -> None:
        pg = self.pygame
        lines = [k for k, _ in HELP]
        sc = self.sim.scenario
        legend = [("target", TARGET), ("active", ROBOT_COLORS[Status.ACTIVE])]
        if sc.grouped:  # each group's active robots, target and leader in its colour
            legend = [(f"group {name}", group_color(k))
                      for k, name in enumerate(sc.group_names())]
        legend += [("arrived", ROBOT_COLORS[Status.ARRIVED]),
                  ("crashed", ROBOT_COLORS[Status.CRASHED]),
                  ("failed", ROBOT_COLORS[Status.FAILED]), ("leader", LEADER),
                  ("lidar hit", RAY_HIT)]
        w, h = 320, 16 * (len(lines) + len(legend)) + 30
        box = pg.Surface((w, h), pg.SRCALPHA)
        box.fill((*BAR, 225))
        draw_text(box, lines, 12, 10, BAR_TEXT)
        draw_text(box, [v for _, v in HELP], 110, 10, BAR_TEXT)
        y0 = 20 + 16 * len(lines)
        for k, (name, color) in enumerate(legend):
            pg.draw.circle(box, color, (20, y0 + 16 * k + 6), 6)
            draw_text(box, [name], 34, y0 + 16 * k, FLOOR)
        self.screen.blit(box, (20, 20))

    # --- the loop ----------------------------------------------------------------

    def run(self) -> Simulation:
        """Show frames until quit; returns the simulation."""
        try:
            while self.tick():
                self.clock.tick(self.fps)
        finally:
            self.pygame.display.quit()
        return self.sim


def window_size(sim: Simulation, longest: int = 1000) -> tuple[int, int]:
    """A first window size that fits the arena's aspect with the status bar."""
    from .draw import MARGIN, bar_height

    w, h = sim.scenario.arena.size
    s = min(longest / w, 0.8 * longest / h)
    return round(s * w) + 2 * MARGIN, round(s * h) + 2 * MARGIN + bar_height(3)


def view(sim: Simulation, args=None) -> Simulation:
    """Open the window on ``sim`` and return it (``R`` restarts it from step 0).
    ``args`` (the ``run`` command's options) is not used yet."""
    return Viewer(sim, size=window_size(sim)).run()
