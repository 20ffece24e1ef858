"""Keys added after scenario hashes were first written: left out of the resolved data
while at their default, so an older scenario keeps its hash (:meth:`Scenario.to_data
<swarmphys.spec.scenario.Scenario.to_data>`)."""

from __future__ import annotations

from typing import Any

from .limits import FULL_CIRCLE

NEUTRAL_DEFAULTS: dict[tuple[str, ...], Any] = {
    ("physics", "substep_rule"): "speed",
    ("physics", "contacts"): "rigid",
    ("robots", "lidar", "frame"): "world",
    ("robots", "lidar", "angle_start"): 0.0,
    ("robots", "lidar", "angle_end"): FULL_CIRCLE,
    ("robots", "name"): None,
    ("robots", "target"): None,
    ("robots", "waypoints"): None,
    ("robots", "behaviors"): None,
    ("leader", "scope"): "group",
    ("robots", "drive"): {"type": "holonomic"},
    ("robots", "formation", "heading"): 0.0,
    ("arena", "map"): None,
    ("arena", "resolution"): None,
    # the readings of the paper (docs/reference/model.md, "Readings of the paper")
    ("physics", "detection"): "substeps",
    ("robots", "clip"): "sum",
    ("leader", "over"): "active",
    ("collisions", "on_crash"): "stop",
    ("behaviors", "avoid_collision", "falloff"): "inverse",
    ("behaviors", "avoid_collision", "rays"): "closest",
    ("behaviors", "avoid_collision", "side"): "rays",
    ("robots", "behaviors", "avoid_collision", "falloff"): "inverse",
    ("robots", "behaviors", "avoid_collision", "rays"): "closest",
    ("robots", "behaviors", "avoid_collision", "side"): "rays",
}
"""Key path → default of keys added after scenario hashes were first written."""


def drop_neutral(node: Any, path: tuple[str, ...], default: Any) -> None:
    """Delete ``path`` below ``node`` where it holds ``default``; a list on the way
    (groups of robots) is followed into each of its entries."""
    if isinstance(node, list):
        for item in node:
            drop_neutral(item, path, default)
    elif isinstance(node, dict) and path[0] in node:
        if len(path) > 1:
            drop_neutral(node[path[0]], path[1:], default)
        elif node[path[0]] == default:
            del node[path[0]]

