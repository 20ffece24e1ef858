"""Outputs never destroy anything: device nodes, FIFOs and symlinks are written through,
an output on an input's path is refused, errors are one line with exit 2, temporary
files never stay behind, and two sweeps cannot share one results file."""

import csv
import io
import json
import os
import stat
import subprocess
import sys
import threading
import time
from pathlib import Path

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from scenario_helpers import small_yaml

from swarmphys.cli import main  # noqa: E402

SMALL = small_yaml(25, obstacle=0.2, weights=(0.0, 1.0))
NULL = os.makedev(1, 3)
FULL = os.makedev(1, 7)


def one_line_error(err: str) -> bool:
    return "Traceback" not in err and len(err.strip().splitlines()) == 1


def leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.rglob(".swarmphys-*"))


def char_device(path: Path, dev: int = NULL) -> None:
    os.mknod(path, 0o666 | stat.S_IFCHR, dev)


class Drain:
    """Reads a FIFO in a thread, opening it again after each writer closes, until
    :meth:`finish`; so a writer never blocks and the test never hangs."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.chunks: list[bytes] = []
        self.stop = False
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while not self.stop:
            with open(self.path, "rb") as fh:  # blocks until a writer opens
                self.chunks.append(fh.read())

    def finish(self, timeout: float = 30.0) -> bytes:
        self.stop = True
        deadline = time.monotonic() + timeout
        while self.thread.is_alive() and time.monotonic() < deadline:
            try:  # wake a reader blocked in open(); no reader: ENXIO, nothing to wake
                os.close(os.open(self.path, os.O_WRONLY | os.O_NONBLOCK))
            except OSError:
                pass
            self.thread.join(0.1)
        assert not self.thread.is_alive(), "the FIFO reader did not finish"
        return b"".join(self.chunks)


# --- one writer at a time ----------------------------------------------------------------


def test_report_to_a_device_node_leaves_the_node(cli, tmp_path, small):
    null = tmp_path / "null"
    char_device(null)
    code, _, err = cli("run", small, "--headless", "--quiet", "--report", null)
    assert code == 0, err
    st = os.lstat(null)
    assert stat.S_ISCHR(st.st_mode) and st.st_rdev == NULL
    assert leftovers(tmp_path) == []


def test_report_through_a_symlink_updates_the_target(cli, tmp_path, small):
    real = tmp_path / "real"
    real.mkdir()
    (real / "r.json").write_text("old")
    link = tmp_path / "link.json"
    link.symlink_to(real / "r.json")
    assert cli("run", small, "--headless", "--quiet", "--report", link)[0] == 0
    assert link.is_symlink() and os.readlink(link) == str(real / "r.json")
    assert json.loads((real / "r.json").read_text())["scenario"] == "small"
    assert leftovers(tmp_path) == []


def test_replacing_keeps_the_old_files_mode(tmp_path):
    from swarmphys.output import files as output

    path = tmp_path / "r.txt"
    path.write_text("old")
    path.chmod(0o640)
    output.write_text(path, "new")
    assert path.read_text() == "new" and stat.S_IMODE(path.stat().st_mode) == 0o640


@pytest.mark.parametrize("option", ["--report", "--events", "--trajectory"])
def test_an_output_on_the_scenario_is_refused(cli, small, option):
    before = small.read_bytes()
    code, out, err = cli("run", small, "--headless", option, small)
    assert code == 2 and "is the input SCENARIO" in err and one_line_error(err)
    assert out == "" and small.read_bytes() == before


def test_an_output_through_a_link_to_the_scenario_is_refused(cli, tmp_path, small):
    link = tmp_path / "alias.json"
    link.symlink_to(small)
    hard = tmp_path / "hard.csv"
    os.link(small, hard)
    before = small.read_bytes()
    assert cli("run", small, "--headless", "--report", link)[0] == 2
    assert cli("run", small, "--headless", "--events", hard)[0] == 2
    assert small.read_bytes() == before


@pytest.mark.parametrize("first,second,name", [
    ("--events", "--report", "x"),
    ("--record", "--trajectory", "a.gif"),
])
def test_two_outputs_on_one_path_are_refused_before_the_run(cli, tmp_path, small,
                                                            first, second, name):
    path = tmp_path / name
    code, out, err = cli("run", small, "--headless", first, path, second, path)
    assert code == 2 and "is also the" in err and one_line_error(err)
    assert first in err and second in err
    assert out == "" and not path.exists()


def test_two_outputs_may_share_a_device_node(cli, tmp_path, small):
    null = tmp_path / "null"
    char_device(null)
    assert cli("run", small, "--headless", "--quiet", "--events", null,
               "--report", null)[0] == 0
    assert stat.S_ISCHR(os.lstat(null).st_mode)


def test_events_to_a_full_disk_is_one_line_and_exit_2(cli, tmp_path, small):
    full = tmp_path / "full"
    char_device(full, FULL)
    report = tmp_path / "r.json"
    code, out, err = cli("run", small, "--headless", "--events", full,
                         "--report", report)
    assert code == 2 and one_line_error(err)
    assert f"--events {full}: cannot write: No space left on device" in err
    assert stat.S_ISCHR(os.lstat(full).st_mode) and not report.exists()


def test_report_to_a_full_disk_keeps_nothing_behind(cli, tmp_path, small):
    full = tmp_path / "full"
    char_device(full, FULL)
    code, _, err = cli("run", small, "--headless", "--quiet", "--report", full)
    assert code == 2 and one_line_error(err) and "No space left on device" in err
    assert stat.S_ISCHR(os.lstat(full).st_mode) and leftovers(tmp_path) == []


@pytest.mark.parametrize("where", ["file", "device"])
def test_an_output_under_something_that_is_not_a_folder(cli, tmp_path, small, where):
    """As /proc/x or /sys/x would be for a root user: the message, not a traceback."""
    parent = tmp_path / "parent"
    if where == "file":
        parent.write_text("a regular file")
    else:
        char_device(parent)
    for argv in (["run", small, "--headless", "--report", parent / "r.json"],
                 ["run", small, "--headless", "--events", parent / "e.csv"],
                 ["schema", "-o", parent / "s.json"],
                 ["sweep", small, "--param", "max_steps=5", "--jobs", "1", "--no-progress",
                  "--out", parent / "r.csv"]):
        code, _, err = cli(*argv)
        assert code == 2 and f"{parent} is not a folder" in err and one_line_error(err), argv


def test_an_unwritable_name_found_after_the_run_is_one_line(cli, tmp_path, small):
    """The name is too long for the file system: only the final rename can tell."""
    report = tmp_path / ("r" * 300 + ".json")
    code, _, err = cli("run", small, "--headless", "--quiet", "--report", report)
    assert code == 2 and one_line_error(err) and "File name too long" in err
    assert leftovers(tmp_path) == []


def test_schema_to_a_directory_is_exit_2(cli, tmp_path):
    code, out, err = cli("schema", "-o", tmp_path)
    assert code == 2 and "is a directory" in err and one_line_error(err) and out == ""


def test_bench_plot_is_checked_before_the_benchmark(cli, monkeypatch, tmp_path):
    import swarmphys.tools.bench

    def ran(**kwargs):
        raise AssertionError("the benchmark ran before --plot was checked")

    monkeypatch.setattr(swarmphys.tools.bench, "run_benchmarks", ran)
    code, _, err = cli("bench", "--quick", "--plot", tmp_path / "x.txt")
    assert code == 2 and "expected a file ending in .png" in err and one_line_error(err)
    code, _, err = cli("bench", "--quick", "--plot", tmp_path / "no" / "x.png")
    assert code == 2 and "does not exist" in err


@pytest.mark.slow
def test_huge_size_is_refused_and_leaves_no_temp_file(tmp_path, small):
    pytest.importorskip("imageio")   # without it, --record is refused for that first
    gif = tmp_path / "a.gif"
    proc = subprocess.run([sys.executable, "-m", "swarmphys", "run", str(small), "--record",
                           str(gif), "--size", "30000x30000"], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert "from 64 to 8192" in proc.stderr and one_line_error(proc.stderr)
    assert not gif.exists() and leftovers(tmp_path) == []


def test_width_whose_height_passes_the_bound_is_refused(cli, tmp_path, small):
    pytest.importorskip("imageio")   # without it, --record is refused for that first
    tall = tmp_path / "tall.yaml"
    tall.write_text(SMALL.replace("size: [3.0, 2.0]", "size: [1.0, 2.0]"))
    code, _, err = cli("run", tall, "--record", tmp_path / "a.gif", "--size", "8000")
    assert code == 2 and "more than 8192 high" in err


def test_a_recorder_that_fails_to_start_removes_its_temp_file(monkeypatch, tmp_path, small):
    pytest.importorskip("imageio")
    from swarmphys import load_scenario
    from swarmphys.viz.draw import import_pygame
    from swarmphys.viz.recorder import Recorder, open_writer

    pygame = import_pygame()

    def no_memory(size):
        raise pygame.error("Out of memory")

    monkeypatch.setattr(pygame, "Surface", no_memory)
    with pytest.raises(pygame.error):
        Recorder(open_writer(str(tmp_path / "a.gif"), 10), load_scenario(small), (64, 64))
    assert leftovers(tmp_path) == [] and not (tmp_path / "a.gif").exists()


def test_ctrl_c_while_recording_leaves_no_file(cli, monkeypatch, tmp_path, small):
    pytest.importorskip("imageio")
    import swarmphys.viz.recorder

    def interrupted(sim, recorder, every=1):
        recorder.write(swarmphys.viz.recorder.from_simulation(sim))
        raise KeyboardInterrupt

    monkeypatch.setattr(swarmphys.viz.recorder, "record_run", interrupted)
    gif = tmp_path / "a.gif"
    assert cli("run", small, "--record", gif)[0] == 130
    assert not gif.exists() and leftovers(tmp_path) == []


@pytest.mark.slow
def test_sigterm_while_recording_leaves_no_file(tmp_path, small):
    """``kill`` or ``timeout`` (SIGTERM) cleans up like Ctrl-C: exit 143, no GIF and no
    temporary file left in the output's folder."""
    pytest.importorskip("imageio")
    slow = tmp_path / "slow.yaml"
    slow.write_text(SMALL.replace("max_steps: 25", "max_steps: 100000")
                    .replace("target: {center: [2.5, 1.0], radius: 0.3}",
                             "target: {center: [2.5, 1.0], radius: 0.3, on_arrival: continue}"))
    gif = tmp_path / "a.gif"
    proc = subprocess.Popen([sys.executable, "-m", "swarmphys", "run", str(slow), "--quiet",
                             "--record", str(gif), "--size", "64", "--set", "stall.steps=100000"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while not leftovers(tmp_path) and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert leftovers(tmp_path), "the recording never started"
        proc.terminate()
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 143, err
    assert err.strip().splitlines()[-1] == "terminated", err
    assert "Traceback" not in err
    assert not gif.exists() and leftovers(tmp_path) == []


def test_render_refuses_a_folder_that_holds_files_unless_forced(cli, tmp_path, small):
    pytest.importorskip("pygame")
    traj = tmp_path / "t.npz"
    short = tmp_path / "short.yaml"
    short.write_text(SMALL.replace("max_steps: 25", "max_steps: 4"))
    assert cli("run", short, "--headless", "--quiet", "--trajectory", traj)[0] == 0
    frames = tmp_path / "frames"
    frames.mkdir()
    (frames / "notes.txt").write_text("mine")
    stale = frames / "step_000099.png"
    stale.write_bytes(b"an earlier, longer recording")
    code, _, err = cli("render", traj, "-o", f"{frames}/", "--quiet")
    assert code == 2 and "not empty" in err and "--force" in err and one_line_error(err)
    assert sorted(p.name for p in frames.iterdir()) == ["notes.txt", "step_000099.png"]
    assert cli("render", traj, "-o", f"{frames}/", "--quiet", "--force")[0] == 0
    names = sorted(p.name for p in frames.iterdir())
    assert names == ["notes.txt"] + [f"step_{k:06d}.png" for k in range(5)]
    assert (frames / "notes.txt").read_text() == "mine"


def test_render_onto_its_own_trajectory_is_refused(cli, tmp_path, small):
    traj = tmp_path / "t.gif"  # a trajectory named like a recording
    assert cli("run", small, "--headless", "--quiet", "--trajectory", traj)[0] == 0
    before = traj.read_bytes()
    code, _, err = cli("render", traj, "-o", traj)
    assert code == 2 and "is the input TRAJ.npz" in err and traj.read_bytes() == before


# --- sweeps: one results file, one sweep -------------------------------------------------


@pytest.mark.slow
def test_a_second_sweep_on_the_same_out_exits_2(cli, tmp_path, small):
    out = tmp_path / "results.csv"
    slow = tmp_path / "slow.yaml"
    slow.write_text(SMALL.replace("max_steps: 25", "max_steps: 400"))
    first = subprocess.Popen(
        [sys.executable, "-m", "swarmphys", "sweep", str(slow), "--param",
         "max_steps=300,301,302,303,304,305", "--jobs", "1", "--no-progress", "--out",
         str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while not (out.exists() and out.read_text().count("\n") >= 1):
            assert first.poll() is None and time.monotonic() < deadline, first.communicate()
            time.sleep(0.05)
        code, _, err = cli("sweep", slow, "--param", "max_steps=300,301,302,303,304,305",
                           "--jobs", "1", "--no-progress", "--out", out, "--resume")
        assert code == 2 and f"--out {out}: another sweep is writing this file" in err
        assert one_line_error(err)
        assert first.wait(timeout=120) == 0, first.communicate()
    finally:
        if first.poll() is None:
            first.kill()
            first.wait()
    rows = list(csv.DictReader(out.open()))
    assert sorted(r["max_steps"] for r in rows) == [str(300 + k) for k in range(6)]


def test_a_sweep_out_on_the_scenario_is_refused(cli, small):
    before = small.read_bytes()
    code, _, err = cli("sweep", small, "--param", "max_steps=5", "--out", small)
    assert code == 2 and "is the input SCENARIO" in err and small.read_bytes() == before


# --- every writer leaves a device node, a FIFO and a symlink as they were ----------------


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    """A scenario, its trajectory and a sweep's results, made once."""
    folder = tmp_path_factory.mktemp("inputs")
    scenario = folder / "small.yaml"
    scenario.write_text(SMALL)
    traj = folder / "t.npz"
    results = folder / "results.csv"
    assert main(["run", str(scenario), "--headless", "--quiet", "--trajectory", str(traj)]) == 0
    assert main(["sweep", str(scenario), "--param", "behaviors.move_to_goal.weight=0.5,1",
                 "--jobs", "1", "--no-progress", "--out", str(results)]) == 0
    return {"scenario": scenario, "traj": traj, "results": results}


def _json(data: bytes) -> None:
    assert isinstance(json.loads(data), dict | list)


def _csv_with(column: str):
    def check(data: bytes) -> None:
        assert column in next(csv.reader(io.StringIO(data.decode())))
    return check


def _npz(data: bytes) -> None:
    assert np.load(io.BytesIO(data))["positions"].shape[1:] == (3, 2)


def _magic(prefix: bytes, at: int = 0):
    def check(data: bytes) -> None:
        assert data[at:at + len(prefix)] == prefix
    return check


def _run(*options):
    return lambda i, path: ["run", i["scenario"], "--headless", "--quiet", *options, path]


WRITERS = {
    # name: (file name, argv from (inputs, output path), check of the bytes written)
    "run --report": ("r.json", _run("--report"), _json),
    "run --events": ("e.csv", _run("--events"), _csv_with("normal_speed")),
    "run --trajectory": ("t.npz", _run("--trajectory"), _npz),
    "run --record gif": ("a.gif", _run("--every", "8", "--size", "64", "--record"),
                         _magic(b"GIF8")),
    "run --record mp4": ("a.mp4", _run("--every", "8", "--size", "64", "--record"),
                         _magic(b"ftyp", 4)),
    "run --record frames/": ("frames", _run("--every", "8", "--size", "64", "--record"),
                             None),
    "render -o gif": ("b.gif", lambda i, p: ["render", i["traj"], "--every", "8", "--size",
                                             "64", "--quiet", "-o", p], _magic(b"GIF8")),
    "sweep --out": ("s.csv", lambda i, p: ["sweep", i["scenario"], "--param", "max_steps=5,6",
                                           "--jobs", "1", "--no-progress", "--out", p],
                    _csv_with("seed")),
    "plot -o": ("p.png", lambda i, p: ["plot", i["results"], "--x", "w2", "--y", "arrived",
                                       "-o", p], _magic(b"\x89PNG")),
    "schema -o": ("s.json", lambda i, p: ["schema", "-o", p], _json),
    "soak --events": ("e.csv", lambda i, p: ["soak", i["scenario"], "--steps", "20",
                                             "--interval", "20", "--events", p],
                      _csv_with("normal_speed")),
    "soak --json": ("s.json", lambda i, p: ["soak", i["scenario"], "--steps", "20",
                                            "--interval", "20", "--json", p], _json),
    "bench --plot": ("b.png", None, _magic(b"\x89PNG")),
    "viewer screenshot": ("small-step000000.png", None, _magic(b"\x89PNG")),
}


def _write(name: str, inputs: dict, path: Path) -> int:
    """Run the writer ``name`` onto ``path``; its exit code."""
    if name == "bench --plot":
        from swarmphys.tools.bench import plot_scaling

        rows = [{"robots": n, "ms_per_step": 0.01 * n} for n in (10, 100, 1000)]
        plot_scaling({"rows": rows, "slope": 1.0, "slope_from_100": None}, str(path))
        return 0
    if name == "viewer screenshot":
        from swarmphys import Simulation, load_scenario
        from swarmphys.viz.viewer import Viewer

        viewer = Viewer(Simulation(load_scenario(inputs["scenario"])), size=(200, 160),
                        screenshot_dir=str(path.parent), frame_budget=None)
        try:
            return 0 if viewer.screenshot() == str(path) else 1
        finally:
            viewer.pygame.display.quit()
    argv = [str(a) for a in WRITERS[name][1](inputs, path)]
    if argv[0] == "soak":
        from swarmphys.tools.soak import main as soak

        return soak(argv[1:])
    return main(argv)


@pytest.mark.parametrize("kind", ["device", "fifo", "symlink"])
@pytest.mark.parametrize("name", list(WRITERS))
def test_every_writer_leaves_nodes_and_links_as_they_were(name, kind, inputs, tmp_path,
                                                          capsys):
    if "gif" in name or "mp4" in name or "frames" in name or "screenshot" in name:
        pytest.importorskip("pygame")
    if "gif" in name:
        pytest.importorskip("imageio")
    if "mp4" in name:
        pytest.importorskip("imageio_ffmpeg")
    if "plot" in name:
        pytest.importorskip("matplotlib")
    filename, _, check = WRITERS[name]
    folder = tmp_path / "out"
    folder.mkdir()
    path = folder / filename
    drain = None
    if kind == "device":
        char_device(path)
    elif kind == "fifo":
        os.mkfifo(path)
        drain = Drain(path)
    else:
        real = tmp_path / "real"
        real.mkdir()
        target = real / filename
        if name.endswith("frames/"):
            target.mkdir()
        else:  # a sweep continues a results file only with --resume: give it an empty one
            target.write_bytes(b"" if name.startswith("sweep") else b"old")
        path.symlink_to(target)
    try:
        code = _write(name, inputs, path)
    finally:
        data = drain.finish() if drain else None
    err = capsys.readouterr().err
    folder_output = name.endswith("frames/")
    if kind == "device":
        st = os.lstat(path)
        assert stat.S_ISCHR(st.st_mode) and st.st_rdev == NULL
    elif kind == "fifo":
        assert stat.S_ISFIFO(os.lstat(path).st_mode)
        if not folder_output:
            check(data)
    else:
        assert path.is_symlink() and os.readlink(path) == str(target)
        if folder_output:
            assert sorted(p.name for p in target.iterdir())[0] == "step_000000.png"
        else:
            check(target.read_bytes())
    if folder_output and kind != "symlink":  # a PNG folder cannot be a device or a FIFO
        assert code == 2 and "exists and is not a folder" in err and one_line_error(err)
    else:
        assert code == 0, err
    assert leftovers(tmp_path) == []


@pytest.mark.slow
def test_reproduce_leaves_nodes_and_links_as_they_were(inputs, tmp_path, capsys):
    """One run for the three kinds (it draws ten figures): a device node as claims.json,
    a FIFO as README.md and a symlink as table1.md."""
    pytest.importorskip("matplotlib")
    out = tmp_path / "out"
    out.mkdir()
    char_device(out / "claims.json")
    os.mkfifo(out / "README.md")
    drain = Drain(out / "README.md")
    target = tmp_path / "table.md"
    target.write_text("old")
    (out / "table1.md").symlink_to(target)
    try:
        code = main(["reproduce", "--out", str(out), "--scenario", str(inputs["scenario"]),
                     "--w1", "1", "--w2", "1", "--seeds", "1", "--jobs", "1", "--quiet"])
    finally:
        readme = drain.finish()
    assert code == 0, capsys.readouterr().err
    assert os.lstat(out / "claims.json").st_rdev == NULL
    assert stat.S_ISFIFO(os.lstat(out / "README.md").st_mode)
    assert readme.startswith(b"# Reproduction of the paper's experiment")
    assert (out / "table1.md").is_symlink() and "Table 1" in target.read_text()
    assert (out / "run.json").is_file() and leftovers(tmp_path) == []
