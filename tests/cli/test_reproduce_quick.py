"""``reproduce --quick`` runs the calibrated model (the README's pitch), as
``--calibrated`` does, unless a scenario is named; the pipeline itself is replaced by a
recorder here (what it does with a scenario is tests/experiments/reproduce's)."""

import pytest

pytest.importorskip("matplotlib")

from swarmphys.experiments.reproduce import pipeline  # noqa: E402


@pytest.fixture
def calls(monkeypatch):
    seen = []

    def record(kind):
        def run(out, **kw):
            seen.append((kind, kw))
            raise SystemExit(0)  # stop before tables: only the choice is under test
        return run

    monkeypatch.setattr(pipeline, "reproduce", record("one"))
    monkeypatch.setattr(pipeline, "reproduce_models", record("both"))
    return seen


def test_quick_runs_both_calibrated_scenarios_as_calibrated_does(cli, tmp_path, calls):
    with pytest.raises(SystemExit):
        cli("reproduce", "--quick", "--out", tmp_path / "r")
    kind, kw = calls[0]
    assert kind == "both" and kw["scenarios"] == dict(pipeline.CALIBRATED)


@pytest.mark.parametrize(("argv", "scenario"), [
    (["--model", "kinematic"], "paper/calibrated_kinematic"),
    (["--model", "rigid"], "paper/calibrated_rigid"),
    (["--scenario", "paper/square9"], "paper/square9"),
])
def test_quick_with_one_model_or_a_scenario(cli, tmp_path, calls, argv, scenario):
    with pytest.raises(SystemExit):
        cli("reproduce", "--quick", "--out", tmp_path / "r", *argv)
    kind, kw = calls[0]
    assert kind == "one" and kw["scenario"] == scenario


def test_quick_says_which_model_it_runs(tmp_path, calls, capsys):
    from swarmphys.cli import main

    with pytest.raises(SystemExit):
        main(["reproduce", "--quick", "--model", "rigid", "--out", str(tmp_path / "r")])
    err = capsys.readouterr().err
    assert "--quick runs the calibrated model (paper/calibrated_rigid)" in err
