"""``reproduce --quick`` runs the calibrated model (the README's pitch), unless a
scenario is named; the pipeline itself is replaced by a recorder here (what it does
with a scenario is tests/experiments/reproduce's)."""

import pytest

pytest.importorskip("matplotlib")

from swarmphys.experiments.reproduce import pipeline  # noqa: E402


@pytest.fixture
def calls(monkeypatch):
    seen = []

    def reproduce(out, **kw):
        seen.append(kw)
        raise SystemExit(0)  # stop before tables: only the choice is under test

    monkeypatch.setattr(pipeline, "reproduce", reproduce)
    return seen


@pytest.mark.parametrize(("argv", "scenario"), [
    ([], "paper/calibrated_rigid"),
    (["--model", "kinematic"], "paper/calibrated_kinematic"),
    (["--scenario", "paper/square9"], "paper/square9"),
])
def test_quick_runs_the_calibrated_scenario_unless_one_is_named(cli, tmp_path, calls, argv,
                                                                 scenario):
    with pytest.raises(SystemExit):
        cli("reproduce", "--quick", "--out", tmp_path / "r", *argv)
    assert calls[0]["scenario"] == scenario


def test_quick_says_which_model_it_runs(tmp_path, calls, capsys):
    from swarmphys.cli import main

    with pytest.raises(SystemExit):
        main(["reproduce", "--quick", "--out", str(tmp_path / "r")])
    err = capsys.readouterr().err
    assert "--quick runs the calibrated model (paper/calibrated_rigid)" in err
