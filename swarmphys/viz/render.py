"""``Simulation.render(mode)``: a picture of a running simulation from the viewer's
drawing, in a step loop, as Gymnasium's and IR-SIM's ``render()`` give one.

``rgb_array`` draws off-screen and returns an (H, W, 3) ``uint8`` array; ``human``
draws into a window (opened on the first call) and returns None. Rendering reads the
simulation and never changes it, so a rendered run has the bits of an unrendered one.
pygame is imported on the first call, never before.
"""

from __future__ import annotations

import numpy as np

from ..core.records.snapshot import Trail, from_simulation
from ..errors import UsageError
from .draw import draw_frame, fitted_size, frame_pixels, import_pygame

MODES = ("rgb_array", "human")


class SimRenderer:
    """Draws one simulation; keeps its surface (and window) from call to call.

    The trail shows the robots' centres at the steps that were rendered (a renderer
    sees only those), up to the viewer's 150.
    """

    def __init__(self, sim, size: tuple[int, int] | None = None) -> None:
        self.sim = sim
        self.size = tuple(int(v) for v in size) if size is not None \
            else fitted_size(sim.scenario)
        self.mode: str | None = None
        self._surface = None
        self._pygame = None
        self.trail = Trail()
        self._last_step = -1

    def render(self, mode: str) -> np.ndarray | None:
        if mode not in MODES:
            raise UsageError(f"render mode {mode!r}: expected one of {', '.join(MODES)}")
        surface = self._target(mode)
        sim = self.sim
        if sim.steps < self._last_step:  # reset: a new run, a new trail
            self.trail.clear()
        if sim.steps != self._last_step:
            self.trail.push(sim.positions)
            self._last_step = sim.steps
        draw_frame(surface, sim.scenario, from_simulation(sim), self.trail.points())
        if mode == "rgb_array":
            return frame_pixels(surface)
        pg = self._pygame
        pg.event.pump()
        pg.display.flip()
        return None

    def _target(self, mode: str):
        if self._surface is not None and mode == self.mode:
            return self._surface
        self.close()
        pg = self._pygame = import_pygame()
        pg.font.init()
        if mode == "human":
            pg.display.init()
            pg.display.set_caption(f"swarmphys: {self.sim.scenario.name}")
            try:
                self._surface = pg.display.set_mode(self.size)
            except pg.error as e:
                raise UsageError(f"render('human'): cannot open a window ({e}); "
                                 "use render('rgb_array') without a display") from None
        else:
            self._surface = pg.Surface(self.size)
        self.mode = mode
        return self._surface

    def close(self) -> None:
        """Close the window, if one is open."""
        if self._pygame is not None and self.mode == "human":
            self._pygame.display.quit()
        self._surface = None
        self.mode = None
