"""Maps from images (``arena.map``): the dark pixels become few boxes that cover exactly
them, placed with row 0 at the top; lidar readings off a PNG of known walls; bad maps are
exit 2 naming ``arena.map``."""

from __future__ import annotations

import math
import os
import struct
import zlib

import numpy as np
import pytest
import yaml
from PIL import Image

from swarmphys import Simulation, load_scenario
from swarmphys.cli import main
from swarmphys.core.physics.world import MAP, Entity
from swarmphys.errors import ScenarioError
from swarmphys.sensing.lidar import SegmentQueryLidar
from swarmphys.spec import maps
from swarmphys.spec.maps import MAX_MAP_BYTES, MAX_MAP_PIXELS, load_map, rectangles


def png(path, pixels: np.ndarray) -> str:
    Image.fromarray(pixels).save(path)
    return str(path)


def png_header(path, width: int, height: int) -> None:
    """A PNG with only its header chunks: Pillow reads the size without pixels."""
    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + \
            struct.pack(">I", zlib.crc32(kind + data))
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IEND", b""))


def scenario_file(tmp_path, extra: dict | None = None, **arena) -> str:
    data = {"name": "map", "max_steps": 3,
            "arena": {"map": "plan.png", "resolution": 0.1, **arena},
            "robots": {"count": 1, "formation": {"type": "explicit", "positions": [[2.0, 1.5]]},
                       "radius": 0.1, "lidar": {"rays": 4, "range": 3.0}},
            "behaviors": {"move_to_goal": {"weight": 0.0}},
            "target": {"center": [0.5, 0.5], "radius": 0.1}}
    data.update(extra or {})
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


def cover(rects: np.ndarray, shape) -> np.ndarray:
    """How many rectangles cover each pixel."""
    n = np.zeros(shape, dtype=int)
    for c0, r0, c1, r1 in rects:
        n[r0:r1, c0:c1] += 1
    return n


@pytest.mark.parametrize("seed", range(5))
def test_rectangles_cover_exactly_the_dark_pixels_once(seed):
    mask = np.random.default_rng(seed).random((37, 53)) < 0.4
    rects = rectangles(mask)
    assert np.array_equal(cover(rects, mask.shape), mask.astype(int))


def test_straight_walls_become_one_box_each():
    mask = np.zeros((100, 120), dtype=bool)
    mask[10:13, 5:115] = True          # a long horizontal wall
    mask[20:90, 60:64] = True          # a long vertical wall
    mask[95:100, 0:120] = True         # the bottom band
    assert rectangles(mask).tolist() == [[5, 10, 115, 13], [60, 20, 64, 90], [0, 95, 120, 100]]


def test_row_zero_is_the_top_and_the_lower_left_corner_the_origin(tmp_path):
    img = np.full((30, 40), 255, dtype=np.uint8)
    img[0, 0] = 0                      # top-left pixel
    img[29, 39] = 0                    # bottom-right pixel
    walls = load_map(png(tmp_path / "m.png", img), 0.5)
    assert walls.pixels == (40, 30) and walls.extent == (20.0, 15.0)
    assert walls.rects.tolist() == [[0.0, 14.5, 0.5, 15.0], [19.5, 0.0, 20.0, 0.5]]


def test_dark_means_below_half_grey_and_opaque(tmp_path):
    rgba = np.zeros((1, 4, 4), dtype=np.uint8)
    rgba[0, 0] = (127, 127, 127, 255)  # dark grey, opaque: wall
    rgba[0, 1] = (128, 128, 128, 255)  # half grey: free
    rgba[0, 2] = (0, 0, 0, 0)          # transparent black: free
    rgba[0, 3] = (255, 0, 0, 255)      # pure red, luminance 76: wall
    walls = load_map(png(tmp_path / "m.png", rgba), 1.0)
    assert walls.rects.tolist() == [[0.0, 0.0, 1.0, 1.0], [3.0, 0.0, 4.0, 1.0]]
    grey16 = np.array([[0, 32767, 32768, 65535]], dtype=np.uint16)
    Image.fromarray(grey16).save(tmp_path / "g.png")
    assert load_map(str(tmp_path / "g.png"), 1.0).rects.tolist() == [[0.0, 0.0, 2.0, 1.0]]


def test_a_png_of_known_walls_gives_the_expected_lidar_readings(tmp_path):
    """A 40 × 30 px map at 0.1 m: a wall at x ∈ [3.0, 3.2] m and a band at y ∈ [2.5, 3.0];
    a robot of radius 0.1 at (2.0, 1.5) reads 3.0 − 2.0 − 0.1 = 0.9 m along +x and
    2.5 − 1.5 − 0.1 = 0.9 m along +y; −x and −y see nothing within 3 m (no border)."""
    img = np.full((30, 40), 255, dtype=np.uint8)
    img[:, 30:32] = 0
    img[0:5, :] = 0
    png(tmp_path / "plan.png", img)
    sc = load_scenario(scenario_file(tmp_path, walls=False))
    assert sc.arena.size == (4.0, 3.0)
    sim = Simulation(sc)
    sim.begin_step()
    expected = [3.0 - 2.0 - 0.1, 2.5 - 1.5 - 0.1, math.inf, math.inf]
    assert sim.sensed.readings[0].tolist() == pytest.approx(expected, abs=1e-12)
    exact = SegmentQueryLidar(sc.robots.lidar, sc.robots.radius)
    assert np.array_equal(exact.scan(sim.world, np.array([0]), sim.world.positions()),
                          sim.sensed.readings)
    assert len(sim.world.wall_shapes) == 2
    assert all(sim.world.entity_of[s] == Entity("wall", MAP) for s in sim.world.wall_shapes)
    assert str(Entity("wall", MAP)) == "wall:map"


def test_a_robot_driven_into_a_map_wall_is_a_robot_wall_collision(tmp_path):
    img = np.full((30, 40), 255, dtype=np.uint8)
    img[:, 30:32] = 0
    png(tmp_path / "plan.png", img)
    sc = load_scenario(scenario_file(
        tmp_path, {"max_steps": 40, "target": {"center": [3.8, 1.5], "radius": 0.1},
                   "behaviors": {"move_to_goal": {"weight": 1.0, "speed": 0.5}}}, walls=False))
    sim = Simulation(sc).run()
    walls = [e for e in sim.collisions.events if e.other == "wall:map"]
    assert walls and walls[0].category == "robot_wall"
    assert sim.positions[0, 0] < 3.0 - 0.1 + 0.01   # stopped at the wall's face


def test_the_hash_covers_the_map_pixels(tmp_path):
    img = np.full((30, 40), 255, dtype=np.uint8)
    png(tmp_path / "plan.png", img)
    path = scenario_file(tmp_path)
    before = load_scenario(path).digest()
    img[0, 0] = 0
    png(tmp_path / "plan.png", img)
    os.utime(tmp_path / "plan.png", ns=(1, 1))   # a new version even on a coarse clock
    assert load_scenario(path).digest() != before


def test_the_office_map_becomes_seven_boxes():
    sim = Simulation(load_scenario("office"))
    boxes = [s for s in sim.world.wall_shapes if sim.world.entity_of[s].index == MAP]
    assert len(boxes) == 7
    assert sim.scenario.arena.size == (8.0, 6.0)


@pytest.mark.parametrize("case", ["missing", "folder", "not an image", "too many pixels",
                                  "zero resolution", "no resolution",
                                  "huge header", "bomb header"])
@pytest.mark.filterwarnings("error")
def test_bad_maps_exit_2_naming_the_key(tmp_path, capsys, case):
    png(tmp_path / "plan.png", np.full((30, 40), 255, dtype=np.uint8))
    arena, key, words = {}, "arena.map", []
    if case == "missing":
        arena, words = {"map": "nowhere.png"}, ["map file not found", "nowhere.png"]
    elif case == "folder":
        os.mkdir(tmp_path / "dir.png")
        arena, words = {"map": "dir.png"}, ["not a regular file"]
    elif case == "not an image":
        (tmp_path / "text.png").write_text("not a picture\n")
        arena, words = {"map": "text.png"}, ["not an image"]
    elif case == "too many pixels":
        png(tmp_path / "big.png", np.zeros((MAX_MAP_PIXELS // 1000 + 1, 1000), dtype=np.uint8))
        arena, words = {"map": "big.png"}, ["4,001,000 pixels", "at most 4,000,000"]
    elif case in ("huge header", "bomb header"):  # a 45-byte PNG that claims the size
        side = 100_000 if case == "huge header" else 12_000
        png_header(tmp_path / "big.png", side, side)
        arena = {"map": "big.png"}
        words = ["more than 4,000,000 pixels"] if side == 100_000 else \
            ["12000 × 12000 = 144,000,000 pixels"]
    elif case == "zero resolution":
        arena, key, words = {"resolution": 0}, "arena.resolution", ["greater than 0"]
    elif case == "no resolution":
        arena, key, words = {"resolution": None}, "arena.resolution", ["needs a resolution"]
    path = scenario_file(tmp_path, **arena)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.key == key and info.value.line in (2, 3)
    assert main(["validate", path]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"s.yaml:{info.value.line}: {key}:" in err
    assert all(w in err for w in words), err


def test_a_map_file_over_the_byte_cap_is_refused_before_it_is_read(tmp_path, capsys,
                                                                   monkeypatch):
    """A valid PNG padded (sparsely: no disk used) one byte past MAX_MAP_BYTES: Pillow
    would read it (it stops at IEND), but the size is refused from the file's stat,
    before a byte of it is read."""
    plan = tmp_path / "plan.png"
    png(plan, np.full((30, 40), 255, dtype=np.uint8))
    path = scenario_file(tmp_path)
    assert load_scenario(path).arena.map == str(plan)
    with open(plan, "r+b") as f:
        f.truncate(MAX_MAP_BYTES + 1)

    def no_read(*args, **kwargs):
        raise AssertionError("the map was opened")

    monkeypatch.setattr(maps, "open", no_read, raising=False)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.key == "arena.map"
    assert f"{MAX_MAP_BYTES + 1:,} bytes; at most {MAX_MAP_BYTES:,}" in info.value.message
    assert main(["validate", path]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "s.yaml:" in err and "arena.map:" in err, err


@pytest.mark.parametrize("sets, file_arena, key", [
    (["arena.map=plan.png"], {"size": [8.0, 6.0]}, "arena.resolution"),   # no resolution
    (["arena.map=dot.png"], {"map": "plan.png", "resolution": 0.0005}, "arena.resolution"),
])
def test_an_error_a_set_causes_names_the_set(tmp_path, capsys, sets, file_arena, key):
    """``--set arena.map=X`` that leaves the map without a resolution (or too small at
    the file's resolution): the error is the --set's, not the file's arena line."""
    png(tmp_path / "plan.png", np.full((30, 40), 255, dtype=np.uint8))
    png(tmp_path / "dot.png", np.full((1, 1), 255, dtype=np.uint8))
    data = yaml.safe_load(open(scenario_file(tmp_path)))
    data["arena"] = file_arena
    data["robots"]["formation"]["positions"] = [[0.0002, 0.0002]]
    data["robots"]["radius"] = 0.0001
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ScenarioError) as info:
        load_scenario(path, sets)
    assert info.value.file == f"--set {sets[0]}" and info.value.line is None
    assert info.value.key == key
    assert main(["validate", str(path), "--set", sets[0]]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"error: --set {sets[0]}: {key}:"), err


# --- transparency in every form Pillow reports, float images, unread modes ------------

def _walls(path) -> list:
    return maps.dark_pixels(str(path))[0].astype(int).tolist()


def test_a_colour_key_is_free_space_in_rgb_grey_bilevel_and_16_bit_pngs(tmp_path):
    rgb = np.array([[(0, 0, 0), (10, 10, 10), (255, 255, 255), (0, 0, 1)]], dtype=np.uint8)
    Image.fromarray(rgb).save(tmp_path / "rgb.png", transparency=(0, 0, 0))
    assert Image.open(tmp_path / "rgb.png").info["transparency"] == (0, 0, 0)
    assert _walls(tmp_path / "rgb.png") == [[0, 1, 0, 1]]     # the key is exactly (0, 0, 0)
    grey = np.array([[0, 10, 255, 11]], dtype=np.uint8)
    Image.fromarray(grey).save(tmp_path / "l.png", transparency=10)
    assert _walls(tmp_path / "l.png") == [[1, 0, 0, 1]]
    bits = Image.fromarray(np.array([[0, 255, 0]], dtype=np.uint8)).convert("1")
    bits.save(tmp_path / "1.png", transparency=0)
    assert Image.open(tmp_path / "1.png").mode == "1"
    assert _walls(tmp_path / "1.png") == [[0, 0, 0]]
    g16 = Image.fromarray(np.array([[0, 500, 40000, 501]], dtype=np.uint16))
    g16.save(tmp_path / "g16.png", transparency=500)
    assert Image.open(tmp_path / "g16.png").mode.startswith("I")
    assert _walls(tmp_path / "g16.png") == [[1, 0, 0, 1]]


def test_palette_transparency_as_index_bytes_or_rgba_palette_is_free_space(tmp_path):
    def palette_image():
        im = Image.new("P", (4, 1))
        im.putpalette([0, 0, 0, 255, 255, 255, 20, 20, 20, 0, 0, 0])
        im.putdata([0, 1, 2, 3])
        return im

    palette_image().save(tmp_path / "index.png", transparency=2)
    assert _walls(tmp_path / "index.png") == [[1, 0, 0, 1]]
    palette_image().save(tmp_path / "bytes.png", transparency=bytes([255, 255, 255, 0]))
    assert _walls(tmp_path / "bytes.png") == [[1, 0, 1, 0]]
    im = Image.new("P", (3, 1))
    im.putpalette([0, 0, 0, 255, 0, 0, 0, 0, 255, 255, 255, 255], "RGBA")
    im.putdata([0, 1, 2])
    assert im.has_transparency_data and "transparency" not in im.info
    # no file format keeps an RGBA palette as it is (PNG writes it as tRNS bytes)
    assert maps.wall_mask(im, "m.png").astype(int).tolist() == [[1, 0, 0]]
    im.save(tmp_path / "rgba.png")
    assert _walls(tmp_path / "rgba.png") == [[1, 0, 0]]


def test_a_float_tiff_is_luminance_in_zero_to_one(tmp_path):
    f = np.array([[0.0, 0.49, 0.5, 1.0]], dtype=np.float32)
    Image.fromarray(f, mode="F").save(tmp_path / "f.tif")
    assert Image.open(tmp_path / "f.tif").mode == "F"
    assert _walls(tmp_path / "f.tif") == [[1, 1, 0, 0]]      # not all walls
    Image.fromarray(f * 255, mode="F").save(tmp_path / "f255.tif")
    with pytest.raises(maps.MapError, match=r"mode F.*\[0, 1\].*values in \[0, 255\]"):
        maps.dark_pixels(str(tmp_path / "f255.tif"))


def test_a_mode_that_is_not_read_is_refused_naming_it(tmp_path, capsys):
    Image.new("CMYK", (40, 30), (0, 0, 0, 0)).save(tmp_path / "plan.tif")
    path = scenario_file(tmp_path, map="plan.tif")
    assert main(["validate", path]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "arena.map:" in err
    assert "is an image of mode CMYK, which is not read as walls" in err
