"""Outputs on standard output (SPEC §5: ``--report -``, ``--events -``), through a real
pipe: ``/dev/stdout`` of a pipe resolves to ``/proc/<pid>/fd/pipe:[…]``, which only a
subprocess shows."""

import csv
import io
import json
import subprocess
import sys

import pytest
from scenario_helpers import small_yaml

SMALL = small_yaml(400, obstacle=0.3)

TIMING = ("wall_time_s", "steps_per_second")


def swarmphys(*argv, cwd) -> subprocess.CompletedProcess:
    """``swarmphys ARGV`` in a subprocess whose stdout and stderr are pipes."""
    return subprocess.run([sys.executable, "-m", "swarmphys", *map(str, argv)], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def _untimed(report: dict) -> dict:
    return {k: v for k, v in report.items() if k not in TIMING}


@pytest.mark.slow
@pytest.mark.parametrize("name", ["-", "/dev/stdout"])
def test_report_to_stdout_through_a_pipe(tmp_path, small, name, cli):
    """The pipe gets the JSON alone (the summary table goes to stderr), the same report
    as a file gets (written in this process: the pipe is the subprocess's), and no file
    named ``-`` appears."""
    proc = swarmphys("run", small, "--headless", "--report", name, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    piped = json.loads(proc.stdout)
    assert "min robot gap" in proc.stderr and "min robot gap" not in proc.stdout
    assert not (tmp_path / "-").exists()
    assert cli("run", small, "--headless", "--quiet", "--report", tmp_path / "r.json")[0] == 0
    on_disk = json.loads((tmp_path / "r.json").read_text())
    assert _untimed(piped) == _untimed(on_disk)
    assert piped["steps"] > 0


@pytest.mark.slow
@pytest.mark.parametrize("name", ["-", "/dev/stdout"])
def test_events_to_stdout_through_a_pipe(tmp_path, small, name, cli):
    proc = swarmphys("run", small, "--headless", "--events", name, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert cli("run", small, "--headless", "--quiet", "--events", tmp_path / "e.csv")[0] == 0
    on_disk = (tmp_path / "e.csv").read_text()
    assert proc.stdout == on_disk
    rows = list(csv.DictReader(io.StringIO(proc.stdout)))
    assert rows and rows[0]["category"] == "robot_obstacle"
    assert "min robot gap" in proc.stderr
    assert not (tmp_path / "-").exists()


@pytest.mark.slow
def test_report_and_events_both_on_stdout_are_refused(tmp_path, small):
    proc = swarmphys("run", small, "--headless", "--report", "-", "--events", "/dev/stdout",
                     cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert proc.stderr.strip().splitlines()[-1] == (
        "error: --report and --events: only one output can go to standard output; "
        "give the others a file path")
    assert "Traceback" not in proc.stderr


@pytest.mark.slow
def test_a_reader_that_stops_early_ends_the_run_quietly(tmp_path, small):
    """``… --events - | head -1``: the broken pipe is the reader's choice, not an error."""
    cmd = [sys.executable, "-m", "swarmphys", "run", str(small), "--headless", "--quiet",
           "--events", "-"]
    with subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE) as proc:
        assert proc.stdout.readline().startswith(b"step,category")
        proc.stdout.close()
        err = proc.stderr.read().decode()
        code = proc.wait(timeout=300)
    assert code == 0, err
    assert "Traceback" not in err and "error" not in err
