"""Small scenarios built in Python for the core tests (few robots, few steps)."""

from __future__ import annotations

import copy
from typing import Any

from swarmphys import Simulation, scenario_from_data


def merge(base: dict, extra: dict) -> dict:
    """``base`` with ``extra`` merged in recursively: mappings merge, except tagged ones
    (with a ``type``, like a formation) and everything else, which replace."""
    out = copy.deepcopy(base)
    for k, v in extra.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict) and "type" not in v:
            out[k] = merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


BASE: dict[str, Any] = {
    "name": "test",
    "seed": 0,
    "dt": 0.1,
    "max_steps": 50,
    "arena": {"size": [4.0, 2.0], "walls": False},
    "robots": {
        "count": 1,
        "formation": {"type": "explicit", "positions": [[1.0, 1.0]]},
        "radius": 0.1,
        "lidar": {"rays": 12, "range": 0.5},
    },
    "target": {"center": [3.5, 1.0], "radius": 0.2},
    "behaviors": {"move_to_goal": {"weight": 0.0}},
}


def scenario(**sections: Any):
    """A validated scenario: :data:`BASE` with ``sections`` merged in."""
    return scenario_from_data(merge(BASE, sections))


def simulation(record_trajectory: bool = False, **sections: Any) -> Simulation:
    return Simulation(scenario(**sections), record_trajectory=record_trajectory)


def explicit(*positions: tuple[float, float], **robots: Any) -> dict:
    """A ``robots`` section placing one robot at each of ``positions``."""
    return {"count": len(positions),
            "formation": {"type": "explicit", "positions": [list(p) for p in positions]},
            **robots}
