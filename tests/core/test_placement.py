"""Random obstacles (``obstacles: [{random: {...}}]``): seeded, never overlapping each
other, the fixed obstacles, the robots (+ keep_out) or the target (+ keep_out), inside
their region; refused with exit 2 when they cannot fit; no other draw moves."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import yaml
from scenario_helpers import BASE, scenario

from swarmphys import Simulation
from swarmphys.cli import main
from swarmphys.core.physics.placement import TRIES
from swarmphys.core.physics.world import build_world, random_layout
from swarmphys.errors import ScenarioError
from swarmphys.spec.scenario import BoxObstacle, CircleObstacle
from swarmphys.spec.seeding import generator

ROBOTS = {"count": 12, "radius": 0.1,
          "formation": {"type": "random", "region": [[0.5, 0.5], [3.5, 5.5]],
                        "min_separation": 0.05}}
FIXED = {"type": "circle", "center": [5.0, 3.0], "radius": 0.6}
TARGET = {"center": [8.0, 3.0], "radius": 0.5}


def placed(seed: int, kind: str = "circle", keep_out: float = 0.3, count: int = 25,
           size=(0.2, 0.5), region=None):
    entry = {"count": count, "type": kind, "size": list(size), "keep_out": keep_out}
    if region is not None:
        entry["region"] = region
    sc = scenario(seed=seed, arena={"size": [10.0, 6.0], "walls": True}, robots=ROBOTS,
                  target=TARGET, obstacles=[FIXED, {"random": entry}])
    world = build_world(sc, generator(seed, "formation"))
    return sc, world


def gap(a, b) -> float:
    """Surface gap of two obstacles (circles, or axis-aligned squares; a square against
    a circle by the circle's distance to the square), m; negative: they overlap."""
    if isinstance(a, BoxObstacle) and isinstance(b, BoxObstacle):
        dx = abs(a.center[0] - b.center[0]) - (a.size[0] + b.size[0]) / 2
        dy = abs(a.center[1] - b.center[1]) - (a.size[1] + b.size[1]) / 2
        if dx < 0 and dy < 0:
            return max(dx, dy)
        return float(np.hypot(max(dx, 0.0), max(dy, 0.0)))
    if isinstance(a, BoxObstacle):
        a, b = b, a
    if isinstance(b, BoxObstacle):
        return point_gap(b, a.center) - a.radius
    return float(np.hypot(a.center[0] - b.center[0], a.center[1] - b.center[1])
                 - a.radius - b.radius)


def point_gap(ob, p) -> float:
    if isinstance(ob, CircleObstacle):
        return float(np.hypot(p[0] - ob.center[0], p[1] - ob.center[1]) - ob.radius)
    h = ob.size[0] / 2
    dx, dy = abs(p[0] - ob.center[0]) - h, abs(p[1] - ob.center[1]) - h
    return float(np.hypot(max(dx, 0.0), max(dy, 0.0)))


def layout(world) -> list[tuple]:
    return [(type(ob).__name__, *ob.center, getattr(ob, "radius", None),
             getattr(ob, "size", None)) for ob in world.placed[1]]


def test_same_seed_same_layout_other_seed_another():
    a, b, c = (layout(placed(s)[1]) for s in (3, 3, 4))
    assert len(a) == 25 and a == b and a != c


@pytest.mark.parametrize("kind", ["circle", "box"])
@pytest.mark.parametrize("seed", range(4))
def test_never_overlaps_and_keeps_out(kind, seed):
    keep_out = 0.3
    sc, world = placed(seed, kind, keep_out)
    obs = world.placed[1]
    assert len(obs) == 25
    fixed = CircleObstacle(**FIXED)
    sizes = []
    for ob in obs:
        assert isinstance(ob, CircleObstacle if kind == "circle" else BoxObstacle)
        side = 2 * ob.radius if kind == "circle" else ob.size[0]
        sizes.append(side)
        assert 0.2 <= side <= 0.5
        half = side / 2
        assert half <= ob.center[0] <= 10.0 - half and half <= ob.center[1] <= 6.0 - half
        assert gap(ob, fixed) > 0
        for p in world.positions():
            assert point_gap(ob, p) - 0.1 >= keep_out - 1e-12
        assert point_gap(ob, TARGET["center"]) - TARGET["radius"] >= keep_out - 1e-12
    for a, b in itertools.combinations(obs, 2):
        assert gap(a, b) > -1e-12
    assert len(set(sizes)) == len(sizes)            # drawn from the range, one each


def test_a_region_holds_them():
    _, world = placed(0, "box", region=[[5.0, 0.0], [10.0, 2.0]], count=8)
    for ob in world.placed[1]:
        h = ob.size[0] / 2
        assert 5.0 + h <= ob.center[0] <= 10.0 - h and h <= ob.center[1] <= 2.0 - h


def test_no_other_draw_moves():
    """The robots' random starts and the lidar noise are those of the same scenario
    without the random obstacles (the placement has its own stream); the obstacles lie
    far from the robots, so nothing else differs."""
    noisy = {**ROBOTS, "lidar": {"rays": 12, "range": 0.5, "noise": 0.01}}
    far = [{"random": {"count": 5, "size": 0.3, "region": [[8.5, 0.0], [10.0, 2.0]]}}]
    runs = []
    for obstacles in ([], far):
        sim = Simulation(scenario(seed=5, arena={"size": [10.0, 6.0]}, robots=noisy,
                                  target=TARGET, obstacles=obstacles, max_steps=1))
        start = sim.world.positions().copy()
        sim.step()
        runs.append((start, sim.readings.copy()))
    assert np.array_equal(runs[0][0], runs[1][0])
    assert np.array_equal(runs[0][1], runs[1][1]) and np.isfinite(runs[0][1]).any()


def test_the_world_and_the_viewer_agree_and_events_name_the_member():
    sc = scenario(seed=1, arena={"size": [4.0, 2.0], "walls": True},
                  robots={"count": 1, "formation": {"type": "explicit", "positions": [[0.5, 1.0]]}},
                  target={"center": [3.7, 1.0], "radius": 0.1},
                  behaviors={"move_to_goal": {"weight": 1.0, "speed": 0.5}},
                  obstacles=[{"random": {"count": 1, "size": 0.6, "type": "box",
                                         "region": [[1.5, 0.6], [2.3, 1.4]]}}],
                  max_steps=60)
    sim = Simulation(sc)
    assert random_layout(sc) == sim.world.placed
    sim.run()
    hits = {e.other for e in sim.collisions.events}
    assert hits == {"obstacle:0.0"}


@pytest.mark.slow
def test_refused_with_exit_2_when_they_cannot_fit(tmp_path, capsys):
    data = {"arena": {"size": [3.0, 3.0]}, "robots": {"count": 1, "formation": {
        "type": "explicit", "positions": [[1.5, 1.5]]}},
        "target": {"center": [2.5, 2.5], "radius": 0.2},
        "obstacles": [{"random": {"count": 40, "size": 0.5, "type": "box"}}]}
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data, default_flow_style=False))
    with pytest.raises(ScenarioError) as info:
        Simulation(scenario(**data))
    assert info.value.key == "obstacles.0.random"
    assert f"in {TRIES} random tries" in info.value.message and "of 40 box" in info.value.message
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    line = path.read_text().splitlines().index("- random:") + 1   # the line of its key
    assert len(err.splitlines()) == 1 and f"s.yaml:{line}: obstacles.0.random:" in err, err
    assert main(["run", str(path), "--headless"]) == 2


@pytest.mark.parametrize("entry, key, words", [
    ({"count": 3}, "obstacles.0.random.size", "key missing"),
    ({"count": 3, "size": [0.4, 0.2]}, "obstacles.0.random.size", "min ≤ max"),
    ({"count": 0, "size": 0.2}, "obstacles.0.random.count", "greater than or equal to 1"),
    ({"count": 3, "size": 0.2, "type": "wall"}, "obstacles.0.random.type", "'circle' or 'box'"),
    ({"count": 3, "size": 0.2, "keep_out": -1}, "obstacles.0.random.keep_out", "greater"),
    ({"count": 3, "size": 0.2, "region": [[2, 2], [1, 1]]}, "obstacles.0.random.region",
     "x1 > x0"),
])
def test_bad_random_entries_name_their_key(entry, key, words):
    with pytest.raises(ScenarioError) as info:
        scenario(obstacles=[{"random": entry}])
    assert info.value.key == key and words in info.value.message


@pytest.mark.parametrize("region", [
    [[3.0, 0.5], [4.5, 1.5]],      # partly outside: past the right side (the arena is 4 × 2)
    [[-0.5, 0.5], [1.0, 1.5]],     # partly outside: left of the origin
    [[5.0, 3.0], [6.0, 4.0]],      # entirely outside
])
def test_a_region_not_inside_the_arena_is_refused(tmp_path, capsys, region):
    """A region that leaves the arena would put obstacles outside it (beyond the border
    walls, where no robot goes): refused, naming the key and the arena's box."""
    entry = {"count": 2, "size": 0.2, "region": region}
    with pytest.raises(ScenarioError) as info:
        scenario(obstacles=[{"random": entry}])
    assert info.value.key == "obstacles.0.random.region"
    assert "is not inside the 4 × 2 m arena [[0, 0], [4, 2]]" in info.value.message
    data = {**BASE, "obstacles": [{"random": entry}]}
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data, default_flow_style=False))
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    line = path.read_text().splitlines().index("    region:") + 1
    assert len(err.splitlines()) == 1 and f"s.yaml:{line}: obstacles.0.random.region:" in err, err


def test_a_region_as_large_as_the_arena_is_the_default():
    """The arena's own box is inside it: the same layout as no region."""
    entry = {"count": 3, "size": 0.2}
    runs = [Simulation(scenario(seed=4, obstacles=[{"random": e}])).world.placed
            for e in (entry, {**entry, "region": [[0.0, 0.0], [4.0, 2.0]]})]
    assert runs[0] == runs[1] and len(runs[0][0]) == 3


@pytest.mark.parametrize("entry, key, words", [
    ({"random": {"count": 3, "size": 0.2, "sise": 1}}, "obstacles.0.random.sise",
     "did you mean 'size'? expected one of: count, keep_out, region, size, type"),
    ({"random": {"count": 3, "size": 0.2}, "type": "circle"}, "obstacles.0.type",
     "unknown key; expected one of: random"),
])
def test_unknown_keys_of_a_random_entry_list_its_own_keys(entry, key, words):
    """The hints come from the arm the entry is read as (a random placement), not from
    the circle its ``type`` would name."""
    with pytest.raises(ScenarioError) as info:
        scenario(obstacles=[entry])
    assert info.value.key == key and words in info.value.message, info.value.message
