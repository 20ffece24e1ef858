"""Names become file names only through one helper (swarmphys.output.names.file_stem),
and a name with a control character is refused when the scenario is read (issue 23:
a NUL passed ``validate`` and then broke ``--record``, ``render`` and the viewer;
``name: ../escaped`` put the viewer's screenshot outside ``screenshot_dir``)."""

import os
import subprocess
import sys

import pytest

from swarmphys.errors import ScenarioError
from swarmphys.output.names import MAX_STEM, file_stem
from swarmphys.spec.loading import load_scenario, scenario_from_data


@pytest.mark.parametrize(("name", "stem"), [
    ("square9", "square9"), ("paper-square9_kinematic", "paper-square9_kinematic"),
    ("../escaped", "escaped"), ("../../etc/passwd", "etc_passwd"), ("a/b\\c", "a_b_c"),
    ("..", "scenario"), ("", "scenario"), ("/", "scenario"), (".hidden", "hidden"),
    ("-rf", "rf"), ('a<b>c:d"e|f?g*h', "a_b_c_d_e_f_g_h"), ("two words", "two_words"),
    ("x\x00y\ny", "x_y_y"), ("naïve", "naïve"), ("end.", "end"), ("v1.2", "v1.2"),
])
def test_file_stem_keeps_a_name_inside_its_folder(name, stem):
    assert file_stem(name) == stem
    assert os.sep not in stem and "\x00" not in stem and not stem.startswith(".")


def test_file_stem_is_bounded():
    assert file_stem("w" * 10_000) == "w" * MAX_STEM


@pytest.mark.parametrize("bad", ["a\x00b", "line\nbreak", "tab\there", "bell\x07", "del\x7f",
                                 "c1\x85"])
@pytest.mark.parametrize("where", ["name", "group"])
def test_a_name_with_a_control_character_is_refused(bad, where):
    if where == "name":
        data = {"name": bad}
    else:
        data = {"robots": [{"name": bad, "count": 1,
                            "formation": {"type": "explicit", "positions": [[1, 1]]}}]}
    with pytest.raises(ScenarioError, match=r"name: U\+00[0-9A-F]{2} at position \d+ is a "
                                            r"control character"):
        scenario_from_data(data)


@pytest.mark.slow
def test_validate_refuses_a_nul_in_a_name_in_one_line(tmp_path):
    path = tmp_path / "nul.yaml"
    path.write_text('name: "square\\0nine"\n')
    done = subprocess.run([sys.executable, "-m", "swarmphys", "validate", str(path)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        f"error: {path}:1: name: U+0000 at position 6 is a control character; a name is "
        f"shown and becomes part of file names: use printable characters; found "
        f"'square\\x00nine'"]


def test_the_viewers_screenshot_of_an_escaping_name_stays_in_its_folder(tmp_path,
                                                                        monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    pygame = pytest.importorskip("pygame")
    from swarmphys import Simulation
    from swarmphys.viz.viewer import Viewer

    shots = tmp_path / "shots"
    shots.mkdir()
    sc = load_scenario("square9", ["name=../escaped", "max_steps=5"])
    v = Viewer(Simulation(sc), size=(200, 150), screenshot_dir=str(shots), frame_budget=None)
    try:
        path = v.screenshot()
    finally:
        pygame.display.quit()
    assert path == str(shots / "escaped-step000000.png")
    assert sorted(p.name for p in tmp_path.rglob("*.png")) == ["escaped-step000000.png"]
    assert os.path.dirname(path) == str(shots)
