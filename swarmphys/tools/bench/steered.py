"""Section 11 of ``swarmphys bench``: steps/s of 1,000 steered robots (unicycles with a
robot-frame lidar)."""

from __future__ import annotations

from .common import UNICYCLE, _mark
from .scale import time_steps


def drives(quick: bool = False) -> list[dict]:
    """Section 11: 1,000 unicycles, as shipped (crowd1000_unicycle) and at crowd1000's
    own overlap bound (crowd1000 with the same drive)."""
    n = 20 if quick else 100
    rows = [time_steps("crowd1000_unicycle", n), time_steps("crowd1000", n, "fast", UNICYCLE)]
    rows[1]["scenario"] = "crowd1000 + unicycle"
    return rows


def format_drives(rows: list[dict], t: dict) -> list[str]:
    """Section 11 of the table: 1,000 steered robots."""
    if not rows:
        return []
    goal = t.get("steps_per_s_unicycle_1000", 100.0)
    out = ["", f"11. steered drives, 1,000 unicycles (target ≥ {goal:.0f} steps/s as shipped)"]
    for k, r in enumerate(rows):
        mark = f"  {_mark(r['steps_per_second'] >= goal)}" if k == 0 else ""
        out.append(f"   {r['scenario']:<21}{r['robots']:>6} robots {r['steps_per_second']:>8.1f} "
                   f"steps/s   max_overlap {r['max_overlap']:g}, {r['mean_substeps']:.1f} "
                   f"substeps{mark}")
    return out
