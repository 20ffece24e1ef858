"""Recording: frame schedule, GIF/MP4/PNG output, render == record, reports unchanged."""

import json
import os
import sys

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from swarmphys import Simulation, load_scenario  # noqa: E402
from swarmphys.cli import main  # noqa: E402
from swarmphys.core.records.snapshot import frame_steps  # noqa: E402
from swarmphys.core.records.trajectory import Trajectory, write_trajectory  # noqa: E402
from swarmphys.errors import MissingDependencyError, UsageError  # noqa: E402
from swarmphys.output.report import build_report, deterministic_part  # noqa: E402
from swarmphys.viz.recorder import (  # noqa: E402
    Recorder,
    check_output,
    default_size,
    output_kind,
    record_run,
    render_trajectory,
)

iio = pytest.importorskip("imageio.v3")
ROOT = Path(__file__).resolve().parents[2]
SQUARE9 = str(ROOT / "scenarios/square9.yaml")
# no avoidance: the swarm runs into the obstacle, so there are collisions to flash
BUMPY = ["behaviors.avoid_collision.weight=0", "max_steps=95"]
FAST = str(ROOT / "tests" / "data" / "square9_v1.yaml")
"""With BUMPY, a run whose robots reach the obstacle within 95 steps and bump along it
(square9 drives at the paper's 3 cm/s and crashes at a touch)."""


class Frames:
    """A writer that keeps the frames."""

    def __init__(self):
        self.frames, self.steps = [], []

    def write(self, frame, step):
        self.frames.append(frame)
        self.steps.append(step)

    def close(self):
        pass

    def abort(self):
        pass


def assert_renders_as(recorded: Frames, traj, every: int) -> None:
    """Rendering the trajectory file gives the recorded run's frames, step for step."""
    rendered = Frames()
    with Recorder(rendered, traj.scenario, (400, 340)) as rec:
        render_trajectory(traj, rec, every=every)
    assert rendered.steps == recorded.steps
    for a, b in zip(recorded.frames, rendered.frames):
        np.testing.assert_array_equal(a, b)


def test_frame_schedule_is_start_every_nth_and_last():
    assert frame_steps(30, 3) == list(range(0, 31, 3))  # 11 frames: 0, 3, ..., 30
    assert frame_steps(31, 3) == [*range(0, 31, 3), 31]
    assert frame_steps(0, 5) == [0]


def test_output_kinds(tmp_path):
    assert output_kind("a.gif") == "gif"
    assert output_kind("a.MP4") == "video"
    assert output_kind("frames/") == "frames"
    assert output_kind(str(tmp_path)) == "frames"
    with pytest.raises(UsageError, match=r"\.txt"):
        output_kind("a.txt")
    with pytest.raises(UsageError, match="does not exist"):
        check_output(str(tmp_path / "no" / "a.gif"), "--record")


@pytest.mark.slow
def test_gif_of_30_steps_every_3_has_11_frames(tmp_path):
    out = tmp_path / "run.gif"
    rc = main(["run", SQUARE9, "--set", "max_steps=30", "--record", str(out), "--every", "3",
               "--fps", "10", "--quiet"])
    assert rc == 0
    frames = iio.imread(out)
    assert frames.shape == (11, *default_size(load_scenario(SQUARE9))[::-1], 3)
    assert iio.immeta(out, index=0)["duration"] == 100  # ms, from --fps 10


@pytest.mark.parametrize("drive", [None, "{type: unicycle, max_angular_speed: 2.0}"])
def test_render_of_the_trajectory_gives_the_recorded_frames(drive):
    turned = [f"robots.drive={drive}", "target.center=[6.5, 4.5]"] if drive else []
    sc = load_scenario(FAST, BUMPY + turned)
    live = Simulation(sc, record_trajectory=True)
    recorded = Frames()
    with Recorder(recorded, sc, (400, 340)) as rec:
        record_run(live, rec, every=4)
    assert live.collisions.events, "the test needs collision flashes"
    assert recorded.steps == frame_steps(95, 4) == [*range(0, 95, 4), 95]

    import tempfile

    with tempfile.TemporaryDirectory() as d:
        write_trajectory(live, os.path.join(d, "t.npz"))
        traj = Trajectory(os.path.join(d, "t.npz"))
    # headings are stored (and drawn) only for a steered drive
    assert (traj.headings is not None) == (drive is not None)
    if drive:
        assert traj.headings.shape == (96, 9) and traj.headings[0].tolist() == [0.0] * 9
        assert np.all(traj.headings[-1] > 0.1)  # all turned toward the raised target
    assert_renders_as(recorded, traj, every=4)
    assert not np.array_equal(recorded.frames[0], recorded.frames[-1])


@pytest.mark.slow
def test_render_command_reproduces_the_recorded_gif(tmp_path):
    rec, traj, again = tmp_path / "rec.gif", tmp_path / "t.npz", tmp_path / "again.gif"
    assert main(["run", FAST, *sum((["--set", s] for s in BUMPY), []), "--record", str(rec),
                 "--every", "5", "--size", "400", "--trajectory", str(traj), "--quiet"]) == 0
    assert main(["render", str(traj), "-o", str(again), "--every", "5", "--size", "400",
                 "--quiet"]) == 0
    a, b = iio.imread(rec), iio.imread(again)
    assert len(a) == len(frame_steps(95, 5)) == 20
    assert a.shape[2] == 400
    np.testing.assert_array_equal(a, b)


def test_png_folder_names_frames_by_step(tmp_path):
    out = tmp_path / "frames"
    assert main(["run", SQUARE9, "--set", "max_steps=7", "--record", f"{out}/", "--every", "3",
                 "--size", "320x260", "--quiet"]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == ["step_000000.png", "step_000003.png", "step_000006.png",
                     "step_000007.png"]
    assert iio.imread(out / names[0]).shape == (260, 320, 3)


def test_mp4(tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    import imageio.v2

    out = tmp_path / "run.mp4"
    assert main(["run", SQUARE9, "--set", "max_steps=9", "--record", str(out), "--every", "3",
                 "--quiet"]) == 0
    with imageio.v2.get_reader(out) as r:
        assert r.count_frames() == 4
        assert r.get_data(0).shape == (646, 800, 3)


@pytest.mark.slow
def test_reports_are_identical_with_and_without_recording(tmp_path):
    args = [FAST, *sum((["--set", s] for s in BUMPY), []), "--quiet", "--headless"]
    assert main(["run", *args, "--report", str(tmp_path / "plain.json")]) == 0
    assert main(["run", *args, "--report", str(tmp_path / "rec.json"),
                 "--record", str(tmp_path / "f/"), "--every", "7"]) == 0
    plain, rec = (deterministic_part(json.loads((tmp_path / f).read_text()))
                  for f in ("plain.json", "rec.json"))
    assert plain["collisions_total"]["events"] > 0
    assert plain == rec


def test_recording_reads_state_only():
    sc = load_scenario(FAST, BUMPY)
    plain = Simulation(sc).run()
    drawn = Simulation(sc)
    with Recorder(Frames(), sc, (200, 180)) as rec:
        record_run(drawn, rec, every=1)
    assert deterministic_part(build_report(plain)) == deterministic_part(build_report(drawn))
    np.testing.assert_array_equal(plain.positions, drawn.positions)


def test_missing_imageio_names_the_extra(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "imageio", None)  # import imageio now raises ImportError
    with pytest.raises(MissingDependencyError, match=r"pip install 'swarmphys\[video\]'"):
        check_output(str(tmp_path / "a.gif"), "--record")
    out = tmp_path / "a.gif"
    assert main(["run", SQUARE9, "--record", str(out), "--quiet"]) == 2
    assert "swarmphys[video]" in capsys.readouterr().err
    assert not out.exists()


def test_missing_pygame_names_the_extra(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "pygame", None)
    assert main(["run", SQUARE9, "--record", str(tmp_path / "f/"), "--quiet"]) == 2
    assert "pip install 'swarmphys[viewer]'" in capsys.readouterr().err
    assert main(["render", str(tmp_path / "t.npz"), "-o", str(tmp_path / "a.gif")]) == 2
    assert "pip install 'swarmphys[video]'" in capsys.readouterr().err
    assert not (tmp_path / "f").exists()


def test_failed_recording_keeps_the_earlier_file(tmp_path):
    out = tmp_path / "run.gif"
    out.write_bytes(b"earlier")
    sc = load_scenario(SQUARE9, ["max_steps=5"])
    from swarmphys.viz.recorder import open_writer

    with pytest.raises(RuntimeError):
        with Recorder(open_writer(str(out), 10), sc, (200, 180)) as rec:
            rec.push(np.zeros((9, 2)))
            raise RuntimeError("stop")
    assert out.read_bytes() == b"earlier"
    assert [p.name for p in tmp_path.iterdir()] == ["run.gif"]


def test_old_trajectory_files_still_render(tmp_path):
    sim = Simulation(load_scenario(SQUARE9, ["max_steps=6"]), record_trajectory=True).run()
    old = tmp_path / "old.npz"
    np.savez_compressed(old, positions=sim.trajectory.arrays()["positions"],
                        status=sim.trajectory.arrays()["status"], dt=0.1, radius=0.1,
                        scenario=json.dumps(sim.scenario.to_data(), sort_keys=True))
    traj = Trajectory(old)
    assert traj.steps == 6 and np.isnan(traj.leader).all()
    assert main(["render", str(old), "-o", str(tmp_path / "f/"), "--quiet"]) == 0
    assert len(list((tmp_path / "f").iterdir())) == 7


def test_render_bad_input_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.npz"
    bad.write_text("not a zip")
    assert main(["render", str(bad), "-o", str(tmp_path / "x.gif")]) == 2
    assert "not a swarmphys trajectory" in capsys.readouterr().err
    assert main(["render", str(tmp_path / "none.npz"), "-o", str(tmp_path / "x.gif")]) == 2
    with pytest.raises(SystemExit) as e:  # argparse's own usage error
        main(["run", SQUARE9, "--record", str(tmp_path / "x.gif"), "--every", "0"])
    assert e.value.code == 2
    assert not (tmp_path / "x.gif").exists()


def test_render_of_arrays_that_do_not_fit_is_a_one_line_error(tmp_path, capsys):
    sim = Simulation(load_scenario(SQUARE9, ["max_steps=6"]), record_trajectory=True).run()
    good = tmp_path / "good.npz"
    write_trajectory(sim, good)
    arrays = dict(np.load(good))
    steps_1, n = arrays["status"].shape
    cases = {
        "positions of wrong shape": ({"positions": arrays["positions"][:, :, :1]},
                                     "positions: expected floats of shape (steps + 1, robots, "
                                     "2), found float64 of shape (7, 9, 1)"),
        "status shorter than positions": ({"status": arrays["status"][:-1]},
                                          f"status: expected integers of shape ({steps_1}, "
                                          f"{n}), one per robot per snapshot of positions, "
                                          f"found int8 of shape ({steps_1 - 1}, {n})"),
        "readings of another length": ({"readings": arrays["readings"][:-2]},
                                       "readings: expected floats of shape (7, 9, 12), "
                                       "found float32 of shape (5, 9, 12)"),
        "leader of wrong width": ({"leader": arrays["leader"][:, :1]},
                                  "leader: expected floats of shape (7, 2)"),
        "unknown status codes": ({"status": arrays["status"] + 7}, "status: codes [7] are not"),
        "collisions past the end": ({"collisions": np.array([[99.0, 0, 1, 1]])},
                                    "collisions: steps must be in 0..6, in order"),
        "scenario not JSON": ({"scenario": np.array("{robots: 9")}, "scenario: not JSON"),
        "scenario of an array": ({"scenario": np.arange(3)},
                                 "scenario: expected the scenario's JSON text"),
        "scenario not valid": ({"scenario": np.array(json.dumps({"robots": {"count": -1}}))},
                               "the stored scenario is not valid"),
    }
    for name, (change, expected) in cases.items():
        bad = tmp_path / "bad.npz"
        np.savez_compressed(bad, **{**arrays, **change})
        out = tmp_path / "x.gif"
        assert main(["render", str(bad), "-o", str(out)]) == 2, name
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith(f"error: {bad}"), (name, err)
        assert expected in err, (name, err)
        assert not out.exists()


def test_a_robot_frame_run_renders_as_it_was_recorded(tmp_path):
    """The robots' headings are in the file, so the turned rays are drawn again."""
    sc = load_scenario(FAST, [*BUMPY, "max_steps=110", "robots.lidar.frame=robot",
                                 "robots.lidar.angle_start=-1.5707963267948966",
                                 "robots.lidar.angle_end=1.5707963267948966"])
    live = Simulation(sc, record_trajectory=True)
    recorded = Frames()
    with Recorder(recorded, sc, (400, 340)) as rec:
        record_run(live, rec, every=10)
    write_trajectory(live, tmp_path / "t.npz")
    traj = Trajectory(tmp_path / "t.npz")
    assert traj.headings.shape == (111, 9)
    assert np.count_nonzero(traj.headings[-1]), "contacts turn some robots"
    np.testing.assert_array_equal(traj.headings[-1], live.world.headings())
    assert_renders_as(recorded, traj, every=10)


def test_world_frame_trajectories_hold_no_headings(tmp_path):
    live = Simulation(load_scenario(SQUARE9, ["max_steps=3"]), record_trajectory=True).run()
    write_trajectory(live, tmp_path / "t.npz")
    with np.load(tmp_path / "t.npz") as z:
        assert "headings" not in z.files
    assert Trajectory(tmp_path / "t.npz").headings is None


def _forged(path, good, shape, stated=None):
    """``good``'s members, but positions.npy's header claims ``shape`` (its data left
    as it was); ``stated``: the zip entry's uncompressed size forged too."""
    import zipfile

    from numpy.lib import format as npy

    arrays = dict(np.load(good))
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for name, a in arrays.items():
            with z.open(name + ".npy", "w", force_zip64=True) as fh:
                head = npy.header_data_from_array_1_0(a)
                if name == "positions":
                    head["shape"] = shape
                npy.write_array_header_1_0(fh, head)
                fh.write(a.tobytes())
    if stated is not None:   # the uncompressed size of the central directory's entry
        raw = bytearray(path.read_bytes())
        entry = raw.index(b"PK\x01\x02")
        while raw[entry + 46:entry + 46 + 13] != b"positions.npy":
            entry = raw.index(b"PK\x01\x02", entry + 4)
        raw[entry + 24:entry + 28] = stated.to_bytes(4, "little")
        path.write_bytes(bytes(raw))
        with zipfile.ZipFile(path) as z:
            assert z.getinfo("positions.npy").file_size == stated


@pytest.mark.parametrize("forge, expected", [
    ({"shape": (30_000_000, 9, 2)},
     "positions: its header claims an array of shape (30000000, 9, 2) of float64 (4.02 GiB), "
     "but the file holds 1008 bytes of it"),  # 7 snapshots × 9 robots × 2 × 8
    ({"shape": (20_000_000, 9, 2), "stated": 20_000_000 * 9 * 2 * 8 + 128},
     "positions: states 2880000128 bytes uncompressed from"),
])
def test_render_checks_the_array_sizes_against_the_file_before_allocating(
        tmp_path, capsys, forge, expected):
    import tracemalloc

    sim = Simulation(load_scenario(SQUARE9, ["max_steps=6"]), record_trajectory=True).run()
    good = tmp_path / "good.npz"
    write_trajectory(sim, good)
    bad = tmp_path / "bad.npz"
    _forged(bad, good, **forge)
    tracemalloc.start()
    try:
        code = main(["render", str(bad), "-o", str(tmp_path / "x.gif")])
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and err.startswith(f"error: {bad}: "), err
    assert expected in err
    assert peak < 50 * 2**20
    assert not (tmp_path / "x.gif").exists()
