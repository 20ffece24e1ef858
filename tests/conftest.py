"""Hypothesis profiles: ``ci`` (default, a few minutes for the property and fuzz
suites together, the same examples every run) and ``long`` (25× the examples,
freshly random): ``HYPOTHESIS_PROFILE=long python -m pytest tests/test_properties.py
tests/spec/test_loading.py``."""

import os
import signal
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

settings.register_profile("ci", max_examples=100, deadline=None, derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("long", max_examples=2500, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

# A suite started in the background of a non-interactive shell (a CI runner, `cmd &`)
# inherits SIGINT ignored (POSIX), and so would every process a test starts; the tests of
# Ctrl-C need it as a user at a terminal has it.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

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


PRIVATE_COLD_COMPILES = (
    "tests/core/test_jit.py::test_every_kernel_runs_with_numbas_bounds_checks",
    "tests/tools/test_warmup.py::test_cold_first_run_then_background_compile_then_a_compiled_run",
)
"""The tests that compile every kernel cold into a cache of their own (a subprocess with
its own ``NUMBA_CACHE_DIR``): a third of the suite's CPU. They run first, one after the
other on one worker, while the other worker compiles the checkout's cache (which they
never use) and runs the rest (docs/reference/testing.md)."""


def pytest_collection_modifyitems(items):
    first = [item for item in items if item.nodeid in PRIVATE_COLD_COMPILES]
    items[:] = first + [item for item in items if item.nodeid not in PRIVATE_COLD_COMPILES]


@pytest.hookimpl(tryfirst=True, optionalhook=True)
def pytest_xdist_make_scheduler(config, log):
    """``-n N`` (pytest-xdist): whole test files to the workers, in collection order (a
    module's fixtures made once, on one worker), and the private cold compiles as one unit
    handed out first. Another ``--dist`` is left to xdist."""
    if config.getvalue("dist") != "load":
        return None
    from xdist.scheduler import LoadScopeScheduling

    class ByFile(LoadScopeScheduling):
        def _split_scope(self, nodeid: str) -> str:
            return "cold compiles" if nodeid in PRIVATE_COLD_COMPILES else nodeid.split("::")[0]

    config.option.loadscopereorder = False
    return ByFile(config, log)
