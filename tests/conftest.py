"""Hypothesis profiles: ``ci`` (default, a few minutes for the property and fuzz
suites together, the same examples every run) and ``long`` (25× the examples,
freshly random): ``HYPOTHESIS_PROFILE=long python -m pytest tests/test_properties.py
tests/spec/test_loading.py``."""

import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

settings.register_profile("ci", max_examples=100, deadline=None, derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("long", max_examples=2500, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

# A first run with numba's cache cold steps small swarms interpreted and compiles
# in a background process (swarmphys.tools.warmup): never in tests unless a test asks.
os.environ.setdefault("SWARMPHYS_FIRST_RUN", "compile")


@pytest.fixture
def cli(capsys):
    """``cli(*argv)`` runs ``swarmphys ARGV`` in this process: (exit code, stdout, stderr)."""
    from swarmphys.cli import main

    def run(*argv) -> tuple[int, str, str]:
        code = main([str(a) for a in argv])
        out, err = capsys.readouterr()
        return code, out, err

    return run


@pytest.fixture
def small(request, tmp_path) -> Path:
    """``tmp_path/small.yaml`` holding the requesting test module's ``SMALL`` scenario
    (each command-line test file keeps the small scenario its checks were written for)."""
    path = tmp_path / "small.yaml"
    path.write_text(request.module.SMALL)
    return path
