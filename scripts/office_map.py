"""Draw ``swarmphys/scenarios/maps/office.png``, the map of the built-in ``office``
scenario: 160 × 120 px at 0.05 m per pixel (8 × 6 m), black walls on white.

Run ``python scripts/office_map.py`` to rebuild it; the PNG is committed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

RES = 0.05
W, H = 160, 120
OUT = Path(__file__).resolve().parent.parent / "swarmphys" / "scenarios" / "maps" / "office.png"


def wall(img: np.ndarray, x0: float, y0: float, x1: float, y1: float) -> None:
    """Fill the world rectangle [x0, x1] × [y0, y1] m (y up) with black."""
    c0, c1 = round(x0 / RES), round(x1 / RES)
    r0, r1 = H - round(y1 / RES), H - round(y0 / RES)
    img[r0:r1, c0:c1] = 0


def main() -> None:
    img = np.full((H, W), 255, dtype=np.uint8)
    wall(img, 4.0, 0.0, 4.15, 2.4)     # the dividing wall, a 1.2 m door at y 2.4..3.6
    wall(img, 4.0, 3.6, 4.15, 6.0)
    wall(img, 0.0, 4.6, 2.4, 4.75)     # a store room in the start room's top-left corner
    wall(img, 2.4, 5.3, 2.55, 6.0)
    wall(img, 5.2, 0.9, 6.0, 1.4)      # two desks and a cabinet in the target room
    wall(img, 5.2, 4.6, 6.0, 5.1)
    wall(img, 7.5, 2.0, 8.0, 2.3)
    OUT.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(img).save(OUT, optimize=True)


if __name__ == "__main__":
    main()
