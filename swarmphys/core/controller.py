"""A name kept from before the cut of ``core/``: the examples import the controller from here.
The module is :mod:`swarmphys.core.swarm.controller`, and this name is that very module
(``sys.modules``), so patching one patches the other."""

import importlib
import sys

sys.modules[__name__] = importlib.import_module("swarmphys.core.swarm.controller")
