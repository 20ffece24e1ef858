"""swarmphys: a physics-based 2D simulator of behavior-based robot swarms on pymunk."""

__version__ = "0.1.0"

from .core.simulation import Simulation  # noqa: E402
from .core.status import Status  # noqa: E402
from .core.world import World  # noqa: E402
from .errors import ScenarioError, SimulationError, SwarmphysError  # noqa: E402
from .spec.behaviors import BehaviorParams, Observations, register_behavior  # noqa: E402
from .spec.loading import load_scenario, scenario_from_data  # noqa: E402
from .spec.scenario import Scenario  # noqa: E402

__all__ = [
    "BehaviorParams",
    "Observations",
    "Scenario",
    "ScenarioError",
    "Simulation",
    "SimulationError",
    "Status",
    "SwarmphysError",
    "World",
    "__version__",
    "load_scenario",
    "register_behavior",
    "scenario_from_data",
]
