"""Drawing: colours land at the pixels the world→pixel transform says (worked by hand)."""

import os

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from swarmphys import Simulation, Status, load_scenario, scenario_from_data  # noqa: E402
from swarmphys.core.records.snapshot import Snapshot, from_simulation  # noqa: E402
from swarmphys.viz.draw import (  # noqa: E402
    GROUP_COLORS,
    LEADER,
    OBSTACLE,
    OUTLINE,
    RAY_HIT,
    RAY_MISS,
    ROBOT_COLORS,
    TARGET,
    DrawOptions,
    Transform,
    draw_frame,
    frame_pixels,
    status_lines,
)

pygame = pytest.importorskip("pygame")
ROOT = Path(__file__).resolve().parents[2]
BARE = DrawOptions(status_bar=False)


def test_transform_by_hand():
    # 800 × 606 px for an 8 × 6 m arena, 10 px margin: scale min(780/8, 586/6) = 97.5 px/m,
    # the arena is 780 × 585 px, centred: origin at x 10, y (606 + 585) / 2 = 595.5
    tf = Transform.fit((8.0, 6.0), 800, 606)
    assert tf.scale == 97.5 and tf.x0 == 10.0 and tf.y0 == 595.5
    assert tf.to_px((6.5, 3.0)).tolist() == [644, 303]
    assert tf.to_px([(0.0, 0.0), (8.0, 6.0)]).tolist() == [[10, 596], [790, 10]]


def test_square9_start_frame_has_target_and_robots_where_expected():
    sim = Simulation(load_scenario(ROOT / "tests/data/square9_v1.yaml"))   # no jitter
    surf = pygame.Surface((800, 646))  # two status lines: 40 px bar, 606 px for the arena
    draw_frame(surf, sim.scenario, from_simulation(sim))
    px = frame_pixels(surf)
    assert tuple(px[303, 644]) == TARGET  # target (6.5, 3.0), see test_transform_by_hand
    assert tuple(px[303, 400]) == OBSTACLE  # obstacle centre (4.0, 3.0)
    # grid centre (1.5, 3.0), spacing 0.4: x 1.1 1.5 1.9 → 117 156 195; y 3.4 3.0 2.6 → 264 303 342
    for y in (264, 303, 342):
        for x in (117, 156, 195):
            assert tuple(px[y, x]) == ROBOT_COLORS[Status.ACTIVE], (x, y)
    # the virtual leader (eq. 3) sits on the middle robot: a hollow diamond around it,
    # 1.6 radii = 16 px across, that leaves the robot visible
    assert tuple(px[303, 156 - 16]) == LEADER


def _one_robot(**lidar):
    data = {"name": "one", "arena": {"size": [4.0, 3.0]},
            "robots": {"count": 1, "formation": {"type": "explicit", "positions": [[2.0, 1.5]]},
                       "lidar": {"rays": 4, "range": 0.5, **lidar}},
            "target": {"center": [3.5, 1.5], "radius": 0.2}}
    return scenario_from_data(data)


def _snap(status, readings, headings=None):
    return Snapshot(step=0, time=0.0, positions=np.array([[2.0, 1.5]]),
                    status=np.array([status], np.int8), leader=np.full(2, np.nan),
                    readings=np.array([readings], np.float32), collision_counts=(0, 0, 0),
                    flashes=np.empty((0, 3)),
                    headings=None if headings is None else np.array(headings))


def test_robot_frame_rays_are_drawn_from_the_heading():
    sc = _one_robot(frame="robot")
    surf = pygame.Surface((420, 320))
    # heading 90°: ray 0 (the hit) points +y, up on screen; ray 3 (270°) along +x
    tf = draw_frame(surf, sc, _snap(Status.ACTIVE, [0.2, np.inf, np.inf, np.inf],
                                    headings=[np.pi / 2]), options=BARE)
    px = frame_pixels(surf)
    cx, cy = tf.to_px((2.0, 1.5)).tolist()
    assert tuple(px[cy - 20, cx]) == RAY_HIT
    assert tuple(px[cy, cx + 20]) == RAY_MISS
    assert tuple(px[cy, cx + 58]) == RAY_MISS


@pytest.mark.parametrize("heading, along, across", [
    (0.0, (1, 0), (0, 1)),            # +x: to the right on screen
    (np.pi / 2, (0, -1), (1, 0)),     # +y: up on screen
])
def test_heading_is_a_line_from_the_centre_to_the_rim(heading, along, across):
    sc = _one_robot()
    surf = pygame.Surface((420, 320))
    tf = draw_frame(surf, sc, _snap(Status.ACTIVE, [np.inf] * 4, np.array([heading])),
                    options=DrawOptions(rays=False, status_bar=False))
    px = frame_pixels(surf)
    cx, cy = tf.to_px((2.0, 1.5)).tolist()  # (210, 160), 10 px radius at 100 px/m
    for k in (2, 5, 8):  # along the heading, inside the disc: the outline colour
        assert tuple(px[cy + k * along[1], cx + k * along[0]]) == OUTLINE
    for k in (-5, 5):  # across it and behind the centre: the disc's own colour
        assert tuple(px[cy + k * across[1], cx + k * across[0]]) == ROBOT_COLORS[Status.ACTIVE]
    assert tuple(px[cy - 5 * along[1], cx - 5 * along[0]]) == ROBOT_COLORS[Status.ACTIVE]
    plain = pygame.Surface((420, 320))
    draw_frame(plain, sc, _snap(Status.ACTIVE, [np.inf] * 4),
               options=DrawOptions(rays=False, status_bar=False))
    assert tuple(frame_pixels(plain)[cy + 5 * along[1], cx + 5 * along[0]]) == \
        ROBOT_COLORS[Status.ACTIVE]


def test_hit_rays_differ_from_misses_and_stop_at_the_hit():
    sc = _one_robot()
    surf = pygame.Surface((420, 320))  # 4 × 3 m + 10 px margins: 100 px/m, origin (10, 310)
    tf = draw_frame(surf, sc, _snap(Status.ACTIVE, [0.2, np.inf, np.inf, np.inf]), options=BARE)
    assert (tf.scale, tf.x0, tf.y0) == (100.0, 10.0, 310.0)
    px = frame_pixels(surf)
    cx, cy = tf.to_px((2.0, 1.5)).tolist()
    # ray 0 (+x) hit 0.2 m beyond the 0.1 m surface: orange up to 0.3 m from the centre
    assert tuple(px[cy, cx + 20]) == RAY_HIT
    assert tuple(px[cy, cx + 40]) != RAY_HIT
    # ray 1 (+y, up on screen) missed: pale over the whole range, to 0.6 m from the centre
    assert tuple(px[cy - 40, cx]) == RAY_MISS
    assert tuple(px[cy - 58, cx]) == RAY_MISS
    no_rays = pygame.Surface((420, 320))
    draw_frame(no_rays, sc, _snap(Status.ACTIVE, [0.2, np.inf, np.inf, np.inf]),
               options=DrawOptions(rays=False, status_bar=False))
    assert tuple(frame_pixels(no_rays)[cy, cx + 20]) != RAY_HIT


@pytest.mark.parametrize("status", list(Status))
def test_robot_colour_follows_its_status(status):
    sc = _one_robot()
    surf = pygame.Surface((420, 320))
    tf = draw_frame(surf, sc, _snap(status, [np.inf] * 4), options=BARE)
    cx, cy = tf.to_px((2.0, 1.5)).tolist()
    assert (cx, cy) == (210, 160)
    assert tuple(frame_pixels(surf)[cy, cx]) == ROBOT_COLORS[status]
    assert len(set(ROBOT_COLORS.values())) == len(Status)


def test_drawing_does_not_change_the_simulation():
    sc = load_scenario(ROOT / "scenarios/square9.yaml", ["max_steps=40"])
    drawn, plain = Simulation(sc), Simulation(sc)
    surf = pygame.Surface((400, 340))
    while drawn.step():
        draw_frame(surf, sc, from_simulation(drawn))
    plain.run()
    assert drawn.steps == plain.steps == 40
    np.testing.assert_array_equal(drawn.positions, plain.positions)
    np.testing.assert_array_equal(drawn.readings, plain.readings)


def test_groups_draw_each_robot_at_its_groups_radius_and_each_groups_target():
    """groups.yaml: west robots have r = 0.1 m, east ones 0.15 m, so an east disc covers
    (0.15 / 0.1)² = 2.25 × the pixels of a west one; both targets are drawn."""
    sim = Simulation(load_scenario("groups"))
    surf = pygame.Surface((800, 606))
    draw_frame(surf, sim.scenario, from_simulation(sim), options=BARE)
    px = frame_pixels(surf)
    tf = Transform.fit((8.0, 6.0), 800, 606)

    def disc_pixels(i, color):
        x, y = tf.to_px(sim.world.positions()[i]).tolist()
        k = tf.length(0.2)
        return int(np.all(px[y - k:y + k + 1, x - k:x + k + 1] == np.array(color),
                          axis=-1).sum())

    west, east = disc_pixels(0, GROUP_COLORS[0]), disc_pixels(6, GROUP_COLORS[1])
    assert 2.0 < east / west < 2.5
    # each target's disc, r = 0.8 m, mostly bare: its group's colour halfway to white
    for center, color in (((6.8, 3.0), (142, 172, 227)), ((1.2, 3.0), (197, 157, 227))):
        x, y = tf.to_px(center).tolist()
        k = tf.length(0.8)
        fill = np.all(px[y - k:y + k + 1, x - k:x + k + 1] == np.array(color), axis=-1).sum()
        assert fill > 0.5 * np.pi * k * k


def test_groups_draw_each_groups_leader_in_its_colour_not_the_swarms_mean():
    """groups.yaml, leader.scope group: west's leader is its grid centre (1.2, 3.0), east's
    (6.8, 3.0); the swarm's mean (3.44, 3.0), which no robot steers by, has no diamond.
    800 × 606 px: 97.5 px/m, origin (10, 595.5) (test_transform_by_hand)."""
    sim = Simulation(load_scenario("groups"))
    surf = pygame.Surface((800, 606))
    draw_frame(surf, sim.scenario, from_simulation(sim), options=BARE)
    px = frame_pixels(surf)
    # west (127, 303), diamond half-width 1.6 · 0.1 m · 97.5 = 16 px;
    # east (673, 303), 1.6 · 0.15 m · 97.5 = 23 px: the diamond's left corner
    assert tuple(px[303, 127 - 16]) == GROUP_COLORS[0]
    assert tuple(px[303, 673 - 23]) == GROUP_COLORS[1]
    # the swarm's mean: x 10 + 3.44 · 97.5 = 345; floor there, no magenta anywhere
    assert tuple(px[303, 345 - 20]) == (255, 255, 255)
    assert not np.all(px == np.array(LEADER), axis=-1).any()


def test_groups_leader_follows_the_groups_active_robots():
    """West's robots 0, 1, 2 (y 3.175) crash: west's leader is the mean of 3, 4, 5, at
    (1.2, 2.825) → pixel (127, 320); east keeps its own."""
    sc = load_scenario("groups")
    snap = from_simulation(Simulation(sc))
    status = snap.status.copy()
    status[:3] = Status.CRASHED
    moved = Snapshot(**{**snap.__dict__, "status": status})
    from swarmphys.viz.draw import group_leaders

    np.testing.assert_allclose(group_leaders(sc, moved), [[1.2, 2.825], [6.8, 3.0]])
    surf = pygame.Surface((800, 606))
    draw_frame(surf, sc, moved, options=BARE)
    assert tuple(frame_pixels(surf)[320, 127 - 16]) == GROUP_COLORS[0]


def test_status_bar_counts_each_group():
    sc = load_scenario("groups")
    snap = from_simulation(Simulation(sc))
    status = snap.status.copy()
    status[[0, 1]] = Status.ARRIVED
    status[7] = Status.CRASHED
    lines = status_lines(sc, Snapshot(**{**snap.__dict__, "status": status}))
    assert "robots 10: 2 arrived, 1 crashed, 0 failed" in lines
    assert "west 6: 2 arrived, 0 crashed, 0 failed" in lines
    assert "east 4: 0 arrived, 1 crashed, 0 failed" in lines
    one = load_scenario(ROOT / "tests/data/square9_v1.yaml")
    assert not any(line.startswith("group") for line in
                   status_lines(one, from_simulation(Simulation(one))))
