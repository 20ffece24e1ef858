"""The window's input and stepping, driven by posted pygame events (SDL dummy driver)."""

import os

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

from swarmphys import Simulation, load_scenario  # noqa: E402
from swarmphys.output.report import build_report, deterministic_part  # noqa: E402

pygame = pytest.importorskip("pygame")
from swarmphys.viz.viewer import Viewer  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SQUARE9 = ROOT / "scenarios/square9.yaml"


@pytest.fixture
def viewer(tmp_path):
    v = Viewer(Simulation(load_scenario(SQUARE9, ["max_steps=120"])), size=(400, 340),
               screenshot_dir=str(tmp_path), frame_budget=None)
    yield v
    pygame.display.quit()


def press(*keys):
    for key in keys:
        char = {pygame.K_SPACE: " ", pygame.K_PLUS: "+", pygame.K_MINUS: "-"}.get(key, "")
        pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=key, mod=0, unicode=char,
                                             scancode=0))


def test_runs_one_step_per_frame_by_default(viewer):
    assert viewer.tick() and viewer.sim.steps == 1
    assert viewer.tick() and viewer.sim.steps == 2


def test_pause_stops_steps_and_right_arrow_advances_exactly_one(viewer):
    press(pygame.K_SPACE)
    viewer.tick()
    viewer.tick()
    assert viewer.paused and viewer.sim.steps == 0
    press(pygame.K_RIGHT)
    viewer.tick()
    assert viewer.sim.steps == 1
    viewer.tick()
    assert viewer.sim.steps == 1
    press(pygame.K_RIGHT, pygame.K_RIGHT)  # two presses in one frame: still one step
    viewer.tick()
    assert viewer.sim.steps == 2
    press(pygame.K_SPACE)
    viewer.tick()
    assert not viewer.paused and viewer.sim.steps == 3


def test_right_arrow_does_nothing_while_running(viewer):
    press(pygame.K_RIGHT)
    viewer.tick()
    assert viewer.sim.steps == 1


def test_plus_and_minus_change_steps_per_frame(viewer):
    press(pygame.K_PLUS, pygame.K_EQUALS)  # + on the main keyboard is shift+= on many layouts
    viewer.tick()
    assert viewer.speed == 4 and viewer.sim.steps == 4
    press(pygame.K_KP_PLUS)
    viewer.tick()
    assert viewer.sim.steps == 4 + 8
    press(pygame.K_MINUS, pygame.K_MINUS, pygame.K_KP_MINUS, pygame.K_MINUS)
    viewer.tick()  # 0.5 steps per frame: one step every second frame
    assert viewer.speed == 0.5 and viewer.sim.steps == 12
    viewer.tick()
    assert viewer.sim.steps == 13
    viewer.tick()
    viewer.tick()
    assert viewer.sim.steps == 14


def test_toggles_restart_screenshot_help(viewer, tmp_path):
    assert viewer.options.rays and viewer.options.trails
    press(pygame.K_l, pygame.K_t, pygame.K_h)
    viewer.tick()
    assert not viewer.options.rays and not viewer.options.trails and viewer.show_help
    press(pygame.K_QUESTION)
    viewer.tick()
    assert not viewer.show_help
    first, before = viewer.sim, viewer.sim.steps
    press(pygame.K_r)
    viewer.tick()
    assert before > 1 and viewer.sim is first and viewer.sim.steps == 1
    press(pygame.K_s)
    viewer.tick()
    shots = list(tmp_path.glob("*.png"))
    assert [p.name for p in shots] == ["square9-step000001.png"]
    assert pygame.image.load(str(shots[0])).get_size() == (400, 340)


@pytest.mark.parametrize("key", ["q", "ESCAPE"])
def test_q_and_escape_quit(viewer, key):
    press(getattr(pygame, f"K_{key}"))
    assert viewer.tick() is False
    assert viewer.sim.steps == 0


def test_window_close_quits(viewer):
    pygame.event.post(pygame.event.Event(pygame.QUIT))
    assert viewer.tick() is False


def test_resizing_rescales_the_world(viewer):
    viewer.screen = pygame.display.set_mode((800, 680), pygame.RESIZABLE)
    viewer.tick()
    from swarmphys.viz.draw import TARGET, Transform, bar_height, frame_pixels

    tf = Transform.fit((8.0, 6.0), 800, 680 - bar_height(3))
    x, y = tf.to_px((6.5, 3.0)).tolist()
    assert tuple(frame_pixels(viewer.screen)[y, x]) == TARGET
    assert tf.scale == pytest.approx(97.5)


def test_report_is_the_same_with_the_window(viewer):
    press(*[pygame.K_PLUS] * 5)  # 32 steps per frame
    while not viewer.sim.done:
        viewer.tick()
    headless = Simulation(load_scenario(SQUARE9, ["max_steps=120"])).run()
    assert viewer.sim.steps == headless.steps == 120
    assert deterministic_part(build_report(viewer.sim)) == \
        deterministic_part(build_report(headless))
    viewer.tick()  # a finished run stays on screen
    assert viewer.sim.steps == 120


def test_frame_budget_spreads_steps_over_frames(viewer):
    viewer.frame_budget = 0.0  # every frame is over budget after its first step
    press(*[pygame.K_PLUS] * 4)
    viewer.tick()
    assert viewer.speed == 16 and viewer.sim.steps == 1


def test_run_loop_returns_when_q_is_pressed(viewer):
    press(pygame.K_q)
    assert viewer.run() is viewer.sim


def test_run_command_finishes_the_run_after_the_window_closes(monkeypatch, tmp_path, capsys):
    """Closing the window early does not change the report: the run goes on headless."""
    import json

    from swarmphys.cli import main
    from swarmphys.cli import run as run_module
    from swarmphys.viz import viewer as viewer_module

    def quit_after_three_frames(self):
        for _ in range(3):
            self.tick()
        return self.sim

    monkeypatch.setattr(run_module, "window_possible", lambda: True)
    monkeypatch.setattr(viewer_module.Viewer, "run", quit_after_three_frames)
    args = [str(SQUARE9), "--set", "max_steps=60", "--quiet"]
    assert main(["run", *args, "--report", str(tmp_path / "w.json")]) == 0
    assert "window closed at step 3" in capsys.readouterr().err
    assert main(["run", *args, "--headless", "--report", str(tmp_path / "h.json")]) == 0
    w, h = (deterministic_part(json.loads((tmp_path / f).read_text()))
            for f in ("w.json", "h.json"))
    assert w == h and w["steps"] == 60


def test_no_display_falls_back_to_headless(monkeypatch, capsys):
    from swarmphys.cli import main
    from swarmphys.cli import run as run_module

    monkeypatch.setattr(run_module, "has_display", lambda: False)
    assert main(["run", str(SQUARE9), "--set", "max_steps=5", "--quiet"]) == 0
    assert "no display found: running headless" in capsys.readouterr().err


def test_restart_starts_the_events_file_again(tmp_path):
    from swarmphys.output.events import EventStream

    def events_of(run_in_viewer: bool) -> str:
        path = tmp_path / f"ev-{run_in_viewer}.csv"
        stream = EventStream(str(path))
        sim = Simulation(load_scenario(ROOT / "tests/data/square9_v1.yaml", ["max_steps=150"]))
        sim.attach(stream)
        if run_in_viewer:
            v = Viewer(sim, size=(400, 340), frame_budget=None)
            while v.sim.steps < 140:  # past the first robot–obstacle contacts
                v.tick()
            press(pygame.K_r)
            v.tick()
            sim = v.sim
            pygame.display.quit()
        sim.run()
        stream.close()
        return path.read_text()

    restarted, plain = events_of(True), events_of(False)
    assert plain.count("\n") > 1  # the run has collision rows to compare
    assert restarted == plain
