"""``swarmphys --help`` and ``swarmphys scenarios`` are instant: they load none of the
heavy libraries (checked in fresh interpreters, where ``sys.modules`` tells the truth);
the time itself is ``swarmphys bench``'s section 12."""

import subprocess
import sys

import pytest

HEAVY = ("numba", "pandas", "pydantic", "scipy", "matplotlib", "pymunk", "numpy")


def _loaded_after(code: str) -> list[str]:
    probe = (f"{code}\nimport sys\n"
             f"print(' '.join(m for m in {HEAVY!r} if m in sys.modules))")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    return done.stdout.split()


def test_importing_the_cli_and_building_its_parser_loads_nothing_heavy():
    assert _loaded_after("import swarmphys.cli as c\nc.build_parser()") == []


@pytest.mark.parametrize("argv", [["--help"], ["run", "--help"], ["scenarios"],
                                  ["sweep", "--help"], ["--version"]])
def test_help_and_scenarios_load_nothing_heavy(argv):
    code = ("import contextlib, io\nfrom swarmphys.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    try:\n"
            f"        main({argv!r})\n"
            "    except SystemExit:\n"
            "        pass")
    assert _loaded_after(code) == []


@pytest.mark.slow
def test_import_swarmphys_is_light_and_its_names_still_work():
    assert _loaded_after("import swarmphys") == []
    assert "numba" in _loaded_after("from swarmphys import Simulation")
    import swarmphys

    assert sorted(swarmphys.__all__) == sorted([*swarmphys._HOMES, "__version__"])
    for name in swarmphys.__all__:
        assert getattr(swarmphys, name) is not None
    with pytest.raises(AttributeError, match="no attribute 'Nope'"):
        swarmphys.Nope  # noqa: B018


def test_scenarios_lists_each_builtins_own_description(cli):
    from swarmphys import load_scenario
    from swarmphys.cli.scenarios import describe
    from swarmphys.spec.catalog import names

    rows = describe()
    assert [n for n, _, _ in rows] == names()
    for name, text, _ in rows:
        assert text == load_scenario(name).description, name
    code, out, _ = cli("scenarios")
    assert code == 0 and out.splitlines()[0].split()[0] == names()[0]


def test_the_step_paths_named_for_help_are_the_cores():
    from swarmphys.cli.run import STEP_PATHS
    from swarmphys.core.simulation import STEP_PATHS as CORE

    assert STEP_PATHS == CORE
