"""Feedback on long work: a step bar on a terminal (a real pty), nothing when piped; a
warning before a GIF of many frames."""

import fcntl
import os
import pty
import struct
import subprocess
import sys
import termios

import pytest
from scenario_helpers import small_yaml

from swarmphys.cli import progress

SMALL = small_yaml(60)

NO_DELAY = ("import sys, swarmphys.cli.progress as p; p.DELAY = 0; "
            "from swarmphys.cli import main; sys.exit(main(sys.argv[1:]))")


def _on_a_pty(argv, cwd) -> tuple[int, str]:
    """Run ``swarmphys ARGV`` (bars without delay) with stderr on a pseudo-terminal."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))  # 100 columns
    proc = subprocess.Popen([sys.executable, "-c", NO_DELAY, *map(str, argv)], cwd=cwd,
                            stdout=subprocess.DEVNULL, stderr=slave)
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 4096)
        except OSError:  # EIO: the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    return proc.wait(timeout=300), b"".join(chunks).decode(errors="replace")


@pytest.mark.slow
def test_headless_run_shows_a_step_bar_on_a_terminal(tmp_path, small):
    code, err = _on_a_pty(["run", small, "--headless"], tmp_path)
    assert code == 0, err
    assert "small:" in err and "/60" in err and "step/s" in err


@pytest.mark.slow
def test_quiet_run_shows_no_bar_on_a_terminal(tmp_path, small):
    code, err = _on_a_pty(["run", small, "--headless", "--quiet"], tmp_path)
    assert code == 0, err
    assert "step/s" not in err


@pytest.mark.slow
def test_piped_run_shows_no_bar(tmp_path, small):
    done = subprocess.run([sys.executable, "-c", NO_DELAY, "run", str(small), "--headless"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "step/s" not in done.stderr and "\r" not in done.stderr


@pytest.mark.slow
def test_render_shows_a_bar_on_a_terminal(tmp_path, small):
    traj = tmp_path / "t.npz"
    assert subprocess.run([sys.executable, "-m", "swarmphys", "run", str(small), "--headless",
                           "--quiet", "--trajectory", str(traj)], cwd=tmp_path).returncode == 0
    code, err = _on_a_pty(["render", traj, "-o", tmp_path / "frames/", "--every", "20"],
                          tmp_path)
    assert code == 0, err
    assert "rendering:" in err and "/61" in err and "step/s" in err


def test_gif_warning_names_the_frames_and_a_cure(capsys):
    progress.warn_big_gif("a.gif", 1285, 1, "--record a.gif", upper=True)
    err = capsys.readouterr().err
    assert err.startswith("warning: --record a.gif: up to 1,285 GIF frames at --every 1:")
    assert "--every 3 draws at most about 500" in err
    progress.warn_big_gif("a.gif", 500, 1, "x", upper=False)
    progress.warn_big_gif("a.mp4", 5000, 1, "x", upper=False)
    assert capsys.readouterr().err == ""


@pytest.mark.slow  # 0.4 s warm (testing.md's 0.4 s rule)
def test_record_and_render_warn_before_a_big_gif(cli, small, tmp_path, monkeypatch):
    pytest.importorskip("imageio")
    monkeypatch.setattr(progress, "GIF_FRAMES_WARNING", 20)
    tiny = ("--size", "96x64")   # what is checked is the warning, not the frames
    code, _, err = cli("run", small, "--record", tmp_path / "a.gif", "--every", "2",
                       "--trajectory", tmp_path / "t.npz", *tiny)
    assert code == 0, err
    assert "warning: --record " in err and "up to 31 GIF frames at --every 2" in err
    steps = __import__("numpy").load(tmp_path / "t.npz")["positions"].shape[0] - 1
    code, _, err = cli("render", tmp_path / "t.npz", "-o", tmp_path / "b.gif", *tiny)
    assert code == 0, err
    assert f": {steps + 1:,} GIF frames at --every 1" in err
    code, _, err = cli("render", tmp_path / "t.npz", "-o", tmp_path / "c.gif", "--every", "5",
                       *tiny)
    assert "warning" not in err


@pytest.mark.slow
def test_record_shows_a_bar_on_a_terminal(tmp_path, small):
    code, err = _on_a_pty(["run", small, "--record", tmp_path / "frames/", "--every", "20"],
                          tmp_path)
    assert code == 0, err
    assert "recording:" in err and "/60" in err
