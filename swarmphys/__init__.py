"""swarmphys: a physics-based 2D simulator of behavior-based robot swarms on pymunk.

The top-level names are imported on first use (PEP 562), so that ``import swarmphys``
and the command line's ``--help`` load neither numba nor pydantic's models until a
name that needs them is asked for; ``from swarmphys import Simulation`` works as ever.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

__version__ = "0.1.0"

_HOMES = {
    "Simulation": "core.simulation",
    "Status": "core.swarm.status",
    "World": "core.physics.world",
    "ScenarioError": "errors",
    "SimulationError": "errors",
    "SwarmphysError": "errors",
    "BehaviorParams": "spec.behaviors",
    "Observations": "sensing.observations",
    "register_behavior": "spec.behaviors",
    "SensorParams": "spec.sensors",
    "register_sensor": "spec.sensors",
    "Sensor": "sensing.protocol",
    "DriveSpec": "spec.drives",
    "register_drive": "spec.drives",
    "SteeredDrive": "core.physics.drive",
    "load_scenario": "spec.loading",
    "scenario_from_data": "spec.loading",
    "Scenario": "spec.scenario",
    "run_batch": "core.paths.whole_run",
}
"""Each top-level name → the module (below ``swarmphys``) that defines it."""

__all__ = [
    "BehaviorParams",
    "DriveSpec",
    "Observations",
    "Scenario",
    "ScenarioError",
    "Sensor",
    "SensorParams",
    "Simulation",
    "SimulationError",
    "Status",
    "SteeredDrive",
    "SwarmphysError",
    "World",
    "__version__",
    "load_scenario",
    "register_behavior",
    "register_drive",
    "register_sensor",
    "run_batch",
    "scenario_from_data",
]


def __getattr__(name: str):
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module 'swarmphys' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{home}"), name)
    globals()[name] = value  # once: later lookups do not come here
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_HOMES})


if TYPE_CHECKING:
    from .core.paths.whole_run import run_batch
    from .core.physics.drive import SteeredDrive
    from .core.physics.world import World
    from .core.simulation import Simulation
    from .core.swarm.status import Status
    from .errors import ScenarioError, SimulationError, SwarmphysError
    from .sensing.observations import Observations
    from .sensing.protocol import Sensor
    from .spec.behaviors import BehaviorParams, register_behavior
    from .spec.drives import DriveSpec, register_drive
    from .spec.loading import load_scenario, scenario_from_data
    from .spec.scenario import Scenario
    from .spec.sensors import SensorParams, register_sensor
