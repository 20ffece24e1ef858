"""Pictures of a running environment from the existing drawing (:mod:`swarmphys.draw`):
an off-screen surface for ``rgb_array``, a window for ``human``. Reads the simulation,
never changes it; pygame is imported only when a picture is asked for."""

from __future__ import annotations

import numpy as np
from gymnasium import logger

from swarmphys.core.records.snapshot import from_simulation
from swarmphys.viz.draw import draw_frame, frame_pixels, import_pygame


class Renderer:
    def __init__(self, sim, mode: str | None, size: tuple[int, int]) -> None:
        self.sim = sim
        self.mode = mode
        self.size = tuple(int(v) for v in size)
        self._surface = None
        self._pygame = None

    def reset(self) -> None:
        pass

    def render(self) -> np.ndarray | None:
        """rgb_array: (H, W, 3) uint8; human: draws the window and returns None;
        no render mode: None with a warning, as Gymnasium's own environments do."""
        if self.mode is None:
            logger.warn("You are calling render method without specifying any render mode. "
                        "You can specify the render_mode at initialization, e.g. "
                        f'parallel_env("{self.sim.scenario.name}", render_mode="rgb_array")'
                        " or gym.make(..., render_mode=\"rgb_array\")")
            return None
        surface = self._target()
        draw_frame(surface, self.sim.scenario, from_simulation(self.sim))
        if self.mode == "rgb_array":
            return frame_pixels(surface)
        pg = self._pygame
        pg.event.pump()
        pg.display.flip()
        return None

    def _target(self):
        if self._surface is None:
            pg = self._pygame = import_pygame()
            pg.font.init()
            if self.mode == "human":
                pg.display.init()
                pg.display.set_caption(f"swarmphys: {self.sim.scenario.name}")
                self._surface = pg.display.set_mode(self.size)
            else:
                self._surface = pg.Surface(self.size)
        return self._surface

    def close(self) -> None:
        if self._pygame is not None and self.mode == "human":
            self._pygame.display.quit()
        self._surface = None
