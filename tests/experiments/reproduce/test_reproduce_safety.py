"""``swarmphys reproduce`` never overwrites an input in --out, and ``--check`` and
``--resume`` refuse a results file no run could have written, naming its line."""

from __future__ import annotations

import csv
import io
import os

import pytest

pytest.importorskip("matplotlib")  # experiments.reproduce draws figures: the reproduce extra


from swarmphys.experiments.reproduce import pipeline  # noqa: E402

TINY = ["--w1", "1", "--w2", "0.3", "--seeds", "2", "--set", "max_steps=40", "--jobs", "1",
        "--quiet"]


def one_line(err: str) -> bool:
    return "Traceback" not in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("model, name", [
    (None, "README.md"), (None, "table1.md"), (None, "run.json"), (None, "claims.json"),
    (None, "figure6.png"), (None, "results.csv"), ("both", "README.md"),
    ("both", os.path.join("rigid", "claims.md")), ("sensitivity", "sensitivity/sensitivity.md"),
])
def test_no_output_overwrites_the_scenario_in_out(cli, tmp_path, model, name):
    """The scenario saved under any name reproduce writes into --out: refused before any
    run, the scenario byte for byte, nothing written."""
    out = tmp_path / "rp"
    scenario = out / name
    scenario.parent.mkdir(parents=True)
    scenario.write_text("# my scenario\nname: mine\n", encoding="utf-8")
    before = scenario.read_bytes()
    extra = {"both": ["--model", "both"], "sensitivity": ["--sensitivity"]}.get(model, [])
    code, stdout, err = cli("reproduce", "--out", out, "--scenario", scenario, *TINY, *extra)
    assert code == 2 and one_line(err), err
    assert f"--out {scenario}: is the input --scenario {scenario}" in err
    assert scenario.read_bytes() == before
    assert sorted(p.relative_to(out) for p in out.rglob("*") if p.is_file()) == [
        scenario.relative_to(out)]


def test_every_output_name_has_its_own_check():
    """The mechanism: one entry per output even though all share the option name."""
    from swarmphys.output.files import OutputError, check_distinct, in_folder

    names = pipeline.output_names(False, None)
    pairs = in_folder("--out", "rp", names)
    assert [p for _, p in pairs] == [os.path.join("rp", n) for n in names]
    for n in names:
        with pytest.raises(OutputError, match="is the input"):
            check_distinct(pairs, [("--scenario", os.path.join("rp", n))])


@pytest.fixture(scope="module")
def results_text(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro")
    from swarmphys.cli import main

    assert main(["reproduce", "--out", str(out), *TINY]) == 0
    return (out / "results.csv").read_text(encoding="utf-8")


def _tampered(text: str, column: str, value: str, line: int = 3) -> str:
    rows = list(csv.reader(io.StringIO(text)))
    rows[line - 1][rows[0].index(column)] = value
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(rows)
    return buf.getvalue()


BAD = [("arrived", "nan", "arrived is 'nan', expected a whole number ≥ 0"),
       ("arrived", "-5", "expected a whole number ≥ 0"),
       ("arrived", "1e308", "more than the count of robots (9)"),
       ("arrived", "2.5", "expected a whole number ≥ 0"),
       ("arrived", "", "arrived is empty"),
       ("arrived", "many", "expected a whole number ≥ 0"),
       ("last_arrival_step", "soon", "expected a whole number ≥ 0"),
       ("robot_robot_episodes", "inf", "expected a whole number ≥ 0"),
       ("mean_speed", "-0.1", "expected a finite number ≥ 0"),
       ("steps", "1e400", "expected a whole number ≥ 0")]


@pytest.mark.slow
@pytest.mark.parametrize("column, value, message", BAD)
def test_check_refuses_an_impossible_metric_naming_its_line(cli, tmp_path, results_text,
                                                            column, value, message):
    out = tmp_path / "rp"
    out.mkdir()
    csv_path = out / "results.csv"
    csv_path.write_text(_tampered(results_text, column, value), encoding="utf-8")
    code, stdout, err = cli("reproduce", "--out", out, "--check")
    assert code == 2 and one_line(err), err
    assert f"{csv_path}, line 3: {column}" in err and message in err, err
    for command in (["summarize", csv_path],
                    ["plot", csv_path, "--x", "w1", "--y", "arrived", "-o", tmp_path / "f.png"]):
        code, _, same = cli(*command)  # one reader, one validation: the same message
        assert code == 2 and same == err
    assert not (tmp_path / "f.png").exists()


@pytest.mark.slow
@pytest.mark.parametrize("column, value, message", BAD[:3])
def test_resume_refuses_an_impossible_metric_and_keeps_the_file(cli, tmp_path, results_text,
                                                                column, value, message):
    out = tmp_path / "rp"
    out.mkdir()
    csv_path = out / "results.csv"
    text = _tampered(results_text, column, value)
    csv_path.write_text(text, encoding="utf-8")
    code, stdout, err = cli("reproduce", "--out", out, "--resume", *TINY)
    assert code == 2 and one_line(err), err
    assert f"--resume {csv_path}, line 3: {column}" in err and message in err, err
    assert csv_path.read_text(encoding="utf-8") == text
    assert sorted(p.name for p in out.iterdir()) == ["results.csv"]


@pytest.mark.slow  # the module's reproduce run (results_text)
def test_a_failed_runs_empty_metrics_are_not_refused(cli, tmp_path, results_text):
    """An error row (empty metrics) stays readable: --check leaves it out with a note."""
    rows = list(csv.reader(io.StringIO(results_text)))
    header = rows[0]
    failed = [c if header[i] in (pipeline.W1, pipeline.W2, "seed", "scenario_hash",
                                 "swarmphys_version", "pymunk_version") else ""
              for i, c in enumerate(rows[2])]
    failed[header.index("status")], failed[header.index("error")] = "error", "boom"
    rows[2] = failed
    out = tmp_path / "rp"
    out.mkdir()
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(rows)
    (out / "results.csv").write_text(buf.getvalue(), encoding="utf-8")
    code, stdout, err = cli("reproduce", "--out", out, "--check")
    assert code == 0, err
    assert "1 failed runs" in err and "claim 1:" in stdout


@pytest.mark.slow  # the module's reproduce run (results_text)
@pytest.mark.parametrize("column, value", [(None, None), ("first_arrival_step", "nan"),
                                           ("leader_spread_max", "")])
def test_the_untouched_file_passes(cli, tmp_path, results_text, column, value):
    """As written, or with an optional metric empty ("nan" reads as empty, as in pandas)."""
    out = tmp_path / "rp"
    out.mkdir()
    text = _tampered(results_text, column, value) if column else results_text
    (out / "results.csv").write_text(text, encoding="utf-8")
    code, stdout, err = cli("reproduce", "--out", out, "--check")
    assert code == 0 and "claim 7:" in stdout, err


def _make(kind, path):
    if kind == "folder":
        path.mkdir()
        return "is a folder, expected the results CSV file"
    if kind == "fifo":
        os.mkfifo(path)
        return "is a FIFO (named pipe), expected the results CSV file"
    if kind == "loop":
        path.symlink_to(path.name)
        return "is a symbolic link loop, not a file"
    if kind == "dangling":
        path.symlink_to("gone.csv")
        return "is a symbolic link to gone.csv, which does not exist"
    if kind == "missing":
        return "does not exist"
    path.write_text(",".join([pipeline.W1, pipeline.W2, "seed", "arrived"]) + "\n")
    return "has a header but no rows"


@pytest.mark.parametrize("kind", ["folder", "fifo", "loop", "dangling", "missing", "header"])
def test_check_says_what_results_csv_is(cli, tmp_path, kind):
    out = tmp_path / "rp"
    out.mkdir()
    message = _make(kind, out / "results.csv")
    code, stdout, err = cli("reproduce", "--out", out, "--check")
    assert code == 2 and one_line(err), err
    assert f"--check: {out / 'results.csv'} {message}" in err
