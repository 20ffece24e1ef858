"""One command-line grammar (docs/reference/command-line.md, "One grammar"): the main
output is -o/--out (old spellings kept), -q/-v on every command, --max-steps, and help
for every option."""

import csv
import json

import pytest
from scenario_helpers import small_yaml

from swarmphys.cli import COMMANDS, build_parser

SMALL = small_yaml(400)


def _subparsers():
    parser = build_parser()
    sub = next(a for a in parser._actions if a.choices and a.dest == "command")
    return sub.choices


def test_every_option_of_every_command_has_help():
    missing = [f"{name} {a.option_strings or a.dest}" for name, p in _subparsers().items()
               for a in p._actions if not a.help]
    assert not missing, missing


def test_every_command_takes_quiet_and_verbose():
    for name, p in _subparsers().items():
        strings = {s for a in p._actions for s in a.option_strings}
        assert {"-q", "--quiet", "-v", "--verbose"} <= strings, name
    assert sorted(_subparsers()) == sorted(COMMANDS)


@pytest.mark.parametrize(("argv", "dest", "value"), [
    (["render", "t.npz", "{o}", "x.gif"], "output", "x.gif"),
    (["plot", "r.csv", "--x", "a", "--y", "b", "{o}", "f.png"], "output", "f.png"),
    (["schema", "{o}", "s.json"], "output", "s.json"),
    (["sweep", "square9", "{o}", "r.csv"], "out", "r.csv"),
    (["reproduce", "{o}", "dir"], "out", "dir"),
    (["calibrate", "{o}", "dir"], "out", "dir"),
])
@pytest.mark.parametrize("o", ["-o", "--out", "--output"])
def test_main_output_is_o_or_out_with_the_old_spellings_kept(argv, dest, value, o):
    args = build_parser().parse_args([a.replace("{o}", o) for a in argv])
    assert getattr(args, dest) == value


def test_max_steps_is_set_max_steps_in_command_line_order(cli, small, tmp_path):
    def steps(*extra):
        out = tmp_path / "r.json"
        assert cli("run", small, "--headless", "-q", "--report", out, *extra)[0] == 0
        return json.loads(out.read_text())["steps"]

    assert steps("--max-steps", "30") == 30
    assert steps("--max-steps", "30", "--set", "max_steps=20") == 20
    assert steps("--set", "max_steps=20", "--max-steps", "30") == 30
    with pytest.raises(SystemExit) as e:
        cli("run", small, "--headless", "--max-steps", "0")
    assert e.value.code == 2


def test_quiet_and_verbose(cli, small):
    code, out, err = cli("run", small, "--headless", "-q")
    assert (code, out) == (0, "")
    code, out, err = cli("run", small, "--headless", "-v", "--max-steps", "5")
    assert code == 0 and "steps" in out
    assert f"scenario small from {small}: 3 robots, seed 3, max_steps 5, hash" in err
    code, out, err = cli("run", small, "--headless", "--max-steps", "5")
    assert "scenario small from" not in err


@pytest.mark.slow  # 0.3 s or more in a warm quick run (testing.md)
def test_notes_go_through_the_swarmphys_logger(cli, small, capsys, tmp_path):
    import os

    from swarmphys.cli import _say_compiling
    from swarmphys.cli.common import configure_logging

    configure_logging(0, False)
    _say_compiling(os.getpid())
    assert "compiling the simulator's kernels" in capsys.readouterr().err
    configure_logging(0, True)  # why a run is slow shows also with --quiet
    _say_compiling(os.getpid())
    assert "compiling the simulator's kernels" in capsys.readouterr().err
    code, out, err = cli("run", small, "--record", tmp_path / "f/", "--every", "100", "-q")
    assert code == 0 and "recorded" not in err
    code, out, err = cli("run", small, "--record", tmp_path / "g/", "--every", "100")
    assert code == 0 and "recorded 5 frames" in err
    configure_logging()


@pytest.mark.parametrize("command", ["reproduce", "calibrate"])
def test_reproduce_and_calibrate_take_max_steps_as_run_and_sweep_do(command):
    parse = build_parser().parse_args
    args = parse([command, "--set", "max_steps=20", "--max-steps", "30", "--set", "dt=0.05"])
    assert args.overrides == ["max_steps=20", "max_steps=30", "dt=0.05"]
    helps = {name: next(a.help for a in p._actions if "--max-steps" in a.option_strings)
             for name, p in _subparsers().items() if name in ("run", "sweep", command)}
    assert len(set(helps.values())) == 1 and len(helps) == 3
    with pytest.raises(SystemExit) as e:
        parse([command, "--max-steps", "0"])
    assert e.value.code == 2


@pytest.mark.slow
def test_reproduce_writes_max_steps_in_run_json(cli, tmp_path):
    out = tmp_path / "r"
    code, _, err = cli("reproduce", "--scenario", "paper/square9_kinematic", "--w1", "1",
                       "--w2", "0.5,1", "--seeds", "1", "--jobs", "1", "--max-steps", "40",
                       "-q", "-o", out)
    assert code == 0, err
    meta = json.loads((out / "run.json").read_text())
    assert "max_steps=40" in meta["overrides"]
    with open(out / "results.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert {r["steps"] for r in rows} == {"40"}   # no run of these cells ends sooner
