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


def small_yaml(max_steps: int, obstacle: float | None = None,
               weights: tuple[float, float] | None = (1.0, 0.5)) -> str:
    """The command-line tests' small scenario, as the YAML text a user writes: 3 robots in
    a line in a walled 3 × 2 m arena, seed 3, the target at (2.5, 1.0); with ``obstacle``
    a circle of that radius, m, at (1.5, 1.0); ``weights`` (avoid_collision,
    move_to_goal), None for the defaults. Text, not data: tests edit it
    (``.replace("max_steps: 25", ...)``) and name its lines (``small.yaml:14:``)."""
    lines = ["name: small", "seed: 3", "arena: {size: [3.0, 2.0], walls: true}", "robots:",
             "  count: 3", "  formation: {type: line, start: [0.5, 0.6], end: [0.5, 1.4]}"]
    if obstacle is not None:
        lines += ["obstacles:", f"  - {{type: circle, center: [1.5, 1.0], radius: {obstacle}}}"]
    lines.append("target: {center: [2.5, 1.0], radius: 0.3}")
    if weights is not None:
        lines += ["behaviors:", f"  avoid_collision: {{weight: {weights[0]}, gain: 0.05}}",
                  f"  move_to_goal: {{weight: {weights[1]}}}"]
    lines.append(f"max_steps: {max_steps}")
    return "\n".join(lines) + "\n"
