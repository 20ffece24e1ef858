"""Hypothesis profiles: ``ci`` (default, a few minutes for the property and fuzz
suites together, the same examples every run) and ``long`` (25× the examples,
freshly random): ``HYPOTHESIS_PROFILE=long python -m pytest tests/test_properties.py
tests/test_fuzz_loading.py``."""

import os

from hypothesis import HealthCheck, settings

settings.register_profile("ci", max_examples=100, deadline=None, derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("long", max_examples=2500, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

# A first run with numba's cache cold steps small swarms interpreted and compiles
# in a background process (swarmphys.tools.warmup): never in tests unless a test asks.
os.environ.setdefault("SWARMPHYS_FIRST_RUN", "compile")
