"""Every command that writes, in one table, attacked two ways: each output on each
input's path (refused, exit 2, the input byte for byte), and two outputs on one path
(refused, the path not created). The rule lives in one place,
:func:`swarmphys.output.files.check_distinct`; this test holds every command to it.

A command's outputs are file options (``--report PATH``) or the fixed files it writes
into a folder option (``reproduce --out DIR``: DIR/README.md, …); an input is put on an
output's path by giving the option that path, or, for a folder's files, by saving the
input under that name in the folder. Two folder files are put on one path by a link."""

from __future__ import annotations

import itertools
import os
from dataclasses import dataclass, field
from pathlib import Path

import pytest

pytest.importorskip("optuna")
pytest.importorskip("matplotlib")

from scenario_helpers import small_yaml

from swarmphys.cli import build_parser  # noqa: E402

SMALL = small_yaml(5, weights=None)


def _scenario(path: Path) -> None:
    path.write_text(SMALL, encoding="utf-8")


def _sweep_file(path: Path) -> None:
    path.write_text("sweep:\n  scenario: small.yaml\n  params:\n"
                    "    behaviors.move_to_goal.weight: [1.0]\n", encoding="utf-8")


def _cells(path: Path) -> None:
    path.write_text("w1,w2,arrived,steps\n1,2,9,220\n", encoding="utf-8")


def _results(path: Path) -> None:
    path.write_text("behaviors.move_to_goal.weight,seed,arrived\n1.0,1,2\n", encoding="utf-8")


def _npz(path: Path) -> None:
    import numpy as np

    with open(path, "wb") as fh:
        np.savez(fh, positions=np.zeros((2, 3, 2)))


def _study(path: Path) -> None:
    import optuna

    optuna.logging.set_verbosity(optuna.logging.ERROR)
    optuna.create_study(storage=f"sqlite:///{path}", study_name="mine")


@dataclass
class Writer:
    """A command with tiny arguments. ``argv`` holds ``{NAME}`` for each input's path and
    ``{DIR}`` for the output folder; ``inputs``: name → (option shown in the message,
    default file name, maker); ``outputs``: file options; ``folder``: (option, files
    written into ``DIR``); ``both``: options that are an input and an output."""

    argv: list[str]
    inputs: dict = field(default_factory=dict)
    outputs: list[str] = field(default_factory=list)
    folder: tuple[str, list[str]] | None = None
    both: list[str] = field(default_factory=list)
    soak: bool = False


def _reproduce_names():
    from swarmphys.experiments.reproduce import pipeline

    return pipeline.output_names(False, None)


CALIBRATE_FILES = ["trials.csv", "history.png", "fit_report.md", "best_kinematic.yaml",
                   "best_rigid.yaml", "study.db"]
"""What calibrate writes into --out (docs/guide/reproduction.md), the study by default."""


def _calibrate_names():
    return CALIBRATE_FILES


SCENARIO = ("SCENARIO", "small.yaml", _scenario)
WRITERS = {
    "run": Writer(["run", "{SCENARIO}", "--headless", "--quiet"], {"SCENARIO": SCENARIO},
                  ["--report", "--events", "--trajectory", "--record"]),
    "sweep": Writer(["sweep", "{SCENARIO}", "--no-progress", "--jobs", "1"],
                    {"SCENARIO": ("SCENARIO", "sweep.yaml", _sweep_file),
                     "sweep.scenario": ("sweep.scenario", "small.yaml", _scenario)},
                    ["--out"]),
    "reproduce": Writer(["reproduce", "--scenario", "{SCENARIO}", "--out", "{DIR}", "--w1", "1",
                         "--w2", "0.3", "--seeds", "1", "--jobs", "1", "--quiet"],
                        {"SCENARIO": ("--scenario", "small.yaml", _scenario)},
                        folder=("--out", _reproduce_names())),
    "calibrate": Writer(["calibrate", "--scenario", "{SCENARIO}", "--data", "{DATA}", "--out",
                         "{DIR}", "--param", "goal_speed", "--seeds", "1", "--report-seeds",
                         "1", "--trials", "1", "--quiet"],
                        {"SCENARIO": ("--scenario", "small.yaml", _scenario),
                         "DATA": ("--data", "cells.csv", _cells)},
                        folder=("--out", _calibrate_names()), both=["--storage"]),
    "render": Writer(["render", "{TRAJ}", "--quiet"], {"TRAJ": ("TRAJ.npz", "t.npz", _npz)},
                     ["-o"]),
    "plot": Writer(["plot", "{RESULTS}", "--x", "move_to_goal.weight", "--y", "arrived"],
                   {"RESULTS": ("RESULTS.csv", "r.pdf", _results)}, ["-o"]),
    "schema": Writer(["schema"], outputs=["-o"]),
    "bench": Writer(["bench", "--quick"], outputs=["--plot"]),
    "soak": Writer(["{SCENARIO}", "--steps", "5"], {"SCENARIO": SCENARIO},
                   ["--events", "--json"], soak=True),
}
"""Every command that writes a file (the soak is ``python -m swarmphys.tools.soak``)."""
READ_ONLY = {"validate", "scenarios", "summarize"}


def _folder_files(w: Writer) -> list[str]:
    return [f"{w.folder[0]} DIR/{n}" for n in w.folder[1]] if w.folder else []


def _cases():
    """(command, kind, input or None, output a, output b or None): every output on every
    input; every two file options on one path, and each against a folder file, and two
    folder files (by a link)."""
    for name, w in WRITERS.items():
        options, files = [*w.outputs, *w.both], _folder_files(w)
        for inp in w.inputs:
            for o in [*options, *files]:
                yield pytest.param(name, "on-input", inp, o, None, id=f"{name}:{o}={inp}")
        pairs = [*itertools.combinations(options, 2), *((o, files[0]) for o in options
                                                          if files)]
        if len(files) > 1:
            pairs.append((files[0], files[1]))
        for a, b in pairs:
            yield pytest.param(name, "shared", None, a, b, id=f"{name}:{a}={b}")


def test_the_table_holds_every_command_that_writes():
    sub = next(a for a in build_parser()._actions if getattr(a, "choices", None))
    assert set(sub.choices) - READ_ONLY == set(WRITERS) - {"soak"}
    assert all(WRITERS[c].inputs for c in WRITERS if c not in ("schema", "bench"))


def test_calibrate_checks_the_files_it_writes():
    from swarmphys.experiments.reproduce import calibrate

    assert [os.path.basename(p) for _, p in calibrate.output_paths("D")] == CALIBRATE_FILES


def _invoke(w: Writer, argv: list[str], capsys) -> tuple[int, str]:
    if w.soak:
        from swarmphys.tools.soak import main as soak

        code = soak(argv)
    else:
        from swarmphys.cli import main

        code = main(argv)
    return code, capsys.readouterr().err


def _snapshot(folder: Path) -> dict:
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else os.readlink(p)
                                        if p.is_symlink() else "folder")
            for p in sorted(folder.rglob("*"))}


@pytest.mark.slow
@pytest.mark.parametrize("command, kind, inp, a, b", list(_cases()))
def test_no_output_destroys_anything(tmp_path, capsys, monkeypatch, command, kind, inp, a, b):
    """Refused before any work: exit 2, one line, and tmp_path exactly as it was."""
    monkeypatch.setenv("SWARMPHYS_FIRST_RUN", "compile")
    monkeypatch.chdir(tmp_path)
    w = WRITERS[command]
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    files = _folder_files(w)

    def in_dir(option: str) -> Path:
        return out_dir / option.split("/", 1)[1]

    paths = {}
    for name, (_, default, make) in w.inputs.items():
        paths[name] = tmp_path / default
        if kind == "on-input" and name == inp and a in files:  # saved under an output's name
            paths[name] = in_dir(a)
            paths[name].parent.mkdir(parents=True, exist_ok=True)
        make(paths[name])
    extra: list[str] = []
    if kind == "on-input":
        if a not in files:
            extra = [a, str(paths[inp])]
        expected = "is the input"
    else:
        if b in files and a in files:  # two folder files on one path: a links to b
            in_dir(a).parent.mkdir(parents=True, exist_ok=True)
            in_dir(a).symlink_to(in_dir(b))
        else:
            shared = in_dir(b) if b in files else tmp_path / "shared.out"
            extra = [a, str(shared)] + ([] if b in files else [b, str(shared)])
        expected = "is also the"
    argv = [s.format(**{k: str(v) for k, v in paths.items()}, DIR=str(out_dir))
            for s in w.argv]
    before = _snapshot(tmp_path)
    code, err = _invoke(w, [*argv, *extra], capsys)
    assert code == 2, err
    assert expected in err and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert _snapshot(tmp_path) == before  # every input byte for byte, nothing new
