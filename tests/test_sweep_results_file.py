"""The results journal: every row reaches the operating system at once (a killed sweep
loses nothing finished), the disk at most every ``sync_seconds`` and on close."""

import swarmphys.experiments.results as results
from swarmphys.cli import main
from swarmphys.experiments.sweep import plan_sweep, value_text


def _count_fsyncs(monkeypatch) -> list[int]:
    calls: list[int] = []
    real = results.os.fsync
    monkeypatch.setattr(results.os, "fsync", lambda fd: (calls.append(fd), real(fd)))
    return calls


def test_rows_are_readable_before_close_and_synced_on_close(tmp_path, monkeypatch):
    calls = _count_fsyncs(monkeypatch)
    path = str(tmp_path / "r.csv")
    writer = results.ResultsWriter(path, ["a", "b"], sync_seconds=3600.0)
    writer.write_header()
    for k in range(50):
        writer.append({"a": str(k), "b": "x"})
        # another process reading the file now (a resume after kill -9) sees the row
        with open(path, encoding="utf-8") as fh:
            assert fh.read().splitlines()[-1] == f"{k},x"
    assert calls == []
    writer.close()
    assert len(calls) == 1
    writer.close()  # closing twice neither syncs again nor fails
    assert len(calls) == 1


def test_sync_seconds_zero_syncs_every_row(tmp_path, monkeypatch):
    calls = _count_fsyncs(monkeypatch)
    with results.ResultsWriter(str(tmp_path / "r.csv"), ["a"], sync_seconds=0.0) as w:
        for k in range(5):
            w.append({"a": str(k)})
        assert len(calls) == 5
    assert len(calls) == 5  # nothing left to sync on close


def test_plan_cells_are_the_yaml_texts_of_the_values(tmp_path):
    scenario = tmp_path / "s.yaml"
    scenario.write_text(_TINY, encoding="utf-8")
    w1, w2 = [0.1, 0.30000000000000004, 2.5], [1, 10.0]
    plan = plan_sweep(str(scenario), {"behaviors.avoid_collision.weight": w1,
                                      "behaviors.move_to_goal.weight": w2})
    assert len(plan.runs) == 6
    for run, point in zip(plan.runs, plan.points, strict=True):
        cells = plan.cells(run, {})
        assert cells["behaviors.avoid_collision.weight"] == value_text(
            point["behaviors.avoid_collision.weight"])
        assert cells["behaviors.move_to_goal.weight"] == value_text(
            point["behaviors.move_to_goal.weight"])
        assert run.overrides == tuple(f"{k}={cells[k]}" for k in plan.params)
    assert plan.cells(plan.runs[1], {})["behaviors.move_to_goal.weight"] == "10.0"
    assert plan.cells(plan.runs[2], {})["behaviors.avoid_collision.weight"] == (
        "0.30000000000000004")


_TINY = """\
name: tiny
seed: 5
dt: 0.1
max_steps: 10
arena: {size: [4.0, 3.0], walls: true}
robots:
  count: 2
  formation: {type: line, start: [0.5, 1.5], end: [0.9, 1.5]}
  radius: 0.1
target: {center: [3.0, 1.5], radius: 0.5}
"""


def test_a_ragged_file_is_one_line(tmp_path, capsys):
    ragged = tmp_path / "ragged.csv"
    ragged.write_text("a,seed\n1,2\n3,4,5\n6,7\n")
    assert main(["summarize", str(ragged)]) == 2
    err = capsys.readouterr().err
    assert err == (f"error: {ragged}: not a readable CSV: Error tokenizing data. C error: "
                   "Expected 2 fields in line 3, saw 3\n")


def test_a_binary_file_is_named_for_what_it_is(tmp_path, capsys):
    import numpy as np
    import pytest

    from swarmphys.errors import UsageError

    cases = {"zeros.csv": bytes(1000), "t.npz": None, "f.png": b"\x89PNG\r\n\x1a\n" + bytes(20),
             "latin.csv": "a,seed\né,1\n".encode("latin-1")}
    np.savez_compressed(tmp_path / "t.npz", positions=np.zeros((3, 2, 2)))
    for name, blob in cases.items():
        if blob is not None:
            (tmp_path / name).write_bytes(blob)
    expected = {"zeros.csv": "a binary file (it holds NUL bytes)",
                "t.npz": "a zip archive (a trajectory .npz?)", "f.png": "a PNG image",
                "latin.csv": "a binary or non-UTF-8 file (byte 7 is not UTF-8)"}
    for name, kind in expected.items():
        with pytest.raises(UsageError) as e:
            results.read_results(tmp_path / name)
        assert str(e.value) == f"{tmp_path / name}: {kind}, not a sweep results CSV"
    (tmp_path / "empty.csv").write_bytes(b"")
    (tmp_path / "open.csv").write_bytes(b"a,seed")
    with pytest.raises(UsageError, match="empty file"):
        results.read_results(tmp_path / "empty.csv")
    with pytest.raises(UsageError, match="no end"):
        results.read_results(tmp_path / "open.csv")
    assert main(["summarize", str(tmp_path / "zeros.csv")]) == 2
    assert capsys.readouterr().err == (f"error: {tmp_path / 'zeros.csv'}: a binary file (it "
                                       "holds NUL bytes), not a sweep results CSV\n")
