"""Inputs that must get a clear answer (issue 11): empty and cut-short files, sizes,
numbers that would overflow the physics or the controller, degenerate geometry.

Each is exit 2 at validation with a message naming file, key and bound, or, for
what only a run can show, exit 1 naming the robot and the step with the outputs
holding the state before it.
"""

import json
import math
import os
import threading

import numpy as np
import pymunk
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from scenario_helpers import BASE, merge

from swarmphys.cli import main
from swarmphys.core.physics.world import OBSTACLE
from swarmphys.core.simulation import Simulation
from swarmphys.errors import ScenarioError, SimulationError
from swarmphys.sensing.lidar import CastLidar, SegmentQueryLidar
from swarmphys.sensing.raycast import circle_alpha, closest_distance, segment_shape_alpha
from swarmphys.spec.behaviors import register_behavior, unregister_behavior
from swarmphys.spec.loading import MAX_FILE_BYTES, load_scenario, read_yaml_file, scenario_from_data
from swarmphys.spec.scenario import (
    MASS_MAX,
    MASS_MIN,
    MAX_OBSTACLE_SHAPES,
    MAX_ROBOTS,
    MAX_STALL_BYTES,
    RESOLUTION,
)

SQUARE9 = os.path.join(os.path.dirname(__file__), "..", "..", "scenarios", "square9.yaml")


def cli(capsys, *argv):
    rc = main(list(argv))
    return rc, capsys.readouterr().err


def error_of(data) -> ScenarioError:
    with pytest.raises(ScenarioError) as info:
        scenario_from_data(data)
    return info.value


# --- empty, cut short, too big -------------------------------------------------


def test_an_empty_file_is_refused(capsys, tmp_path):
    for name, text in [("empty", ""), ("blank", "\n  \n"), ("comments", "# only a comment\n")]:
        p = tmp_path / f"{name}.yaml"
        p.write_text(text)
        rc, err = cli(capsys, "run", str(p), "--headless", "--quiet")
        assert rc == 2, name
        assert err.startswith(f"error: {p}: ") and "Traceback" not in err
        assert ("the file is empty" in err) == (name != "comments"), err
    assert "no scenario keys" in err


def test_a_file_cut_short_is_refused(capsys, tmp_path):
    with open(SQUARE9) as f:
        full = f.read()
    cut = full[: full.index("max_steps") + len("max_steps: 1")]  # "max_steps: 1" of "1000"
    p = tmp_path / "cut.yaml"
    p.write_text(cut)
    rc, err = cli(capsys, "run", str(p), "--headless", "--quiet")
    assert rc == 2
    assert f"{p}:{cut.count(chr(10)) + 1}: the file does not end with a newline" in err
    p.write_text(cut + "\n")  # the same text, declared complete, runs
    assert isinstance(load_scenario(p).max_steps, int)


def test_reading_stops_past_the_size_limit(tmp_path):
    big = tmp_path / "big.yaml"
    with open(big, "wb") as f:
        f.truncate(4 * MAX_FILE_BYTES)  # sparse: zeros, as /dev/zero would give
    with pytest.raises(ScenarioError, match="larger than 4 MiB"):
        read_yaml_file(big)


def test_a_fifo_that_never_ends_is_cut_at_the_limit(tmp_path):
    fifo = tmp_path / "endless.yaml"
    os.mkfifo(fifo)
    written = []

    def feed():
        chunk = b"# " + b"x" * 65_533 + b"\n"
        try:
            with open(fifo, "wb") as f:
                for _ in range(4 * MAX_FILE_BYTES // len(chunk)):
                    f.write(chunk)
                    written.append(len(chunk))
        except BrokenPipeError:
            pass

    t = threading.Thread(target=feed, daemon=True)
    t.start()
    with pytest.raises(ScenarioError, match="larger than"):
        read_yaml_file(fifo)
    t.join(10)
    assert not t.is_alive()
    assert sum(written) < 2 * MAX_FILE_BYTES  # the reader stopped, the writer got EPIPE


def test_obstacle_and_robot_limits():
    circle = {"type": "circle", "center": [3.0, 3.0], "radius": 0.1}
    scenario_from_data({"obstacles": [circle] * MAX_OBSTACLE_SHAPES})
    e = error_of({"obstacles": [circle] * (MAX_OBSTACLE_SHAPES + 1)})
    assert e.key == "obstacles" and e.message == "10,001 items; at most 10,000"
    points = [[1.0 + i * 1e-3, 5.5] for i in range(MAX_OBSTACLE_SHAPES + 1)]
    wall = {"type": "wall", "points": points[:-1]}
    scenario_from_data({"obstacles": [wall, circle]})  # 9,999 segments + 1 circle
    e = error_of({"obstacles": [{"type": "wall", "points": points}, circle]})
    assert "10,001 shapes" in e.message
    e = error_of({"robots": {"count": MAX_ROBOTS + 1}})
    assert e.key == "robots.count"
    e = error_of({"robots": {"formation": {"type": "explicit",
                                           "positions": [[1, 1]] * (MAX_ROBOTS + 1)}}})
    assert e.key == "robots.formation.positions" and "at most 100,000" in e.message


def test_crowd10000_still_loads():
    sc = load_scenario(os.path.join(os.path.dirname(SQUARE9), "crowd10000.yaml"))
    assert sc.robots.count == 10_000


def test_a_stall_window_too_big_for_memory_is_refused():
    e = error_of({"stall": {"steps": 1_000_000_000}, "max_steps": 2_000_000_000})
    assert e.key == "stall.steps"
    most = MAX_STALL_BYTES // (16 * 9) - 1
    assert f"stall.steps ≤ {most}" in e.message
    scenario_from_data({"stall": {"steps": most}, "max_steps": 2_000_000_000})
    scenario_from_data({"stall": {"steps": 1_000_000_000}})  # ≥ max_steps: no window kept


# --- numbers that would overflow -------------------------------------------------


@pytest.mark.parametrize("key", [
    "behaviors.move_to_goal.weight", "behaviors.move_to_goal.speed",
    "behaviors.avoid_collision.weight", "behaviors.avoid_collision.gain",
    "behaviors.keep_distance.weight", "behaviors.keep_distance.gain",
    "robots.max_speed", "robots.max_force", "robots.lidar.range", "robots.lidar.noise",
])
def test_huge_numbers_are_refused(capsys, key):
    rc, err = cli(capsys, "validate", SQUARE9, "--set", f"{key}=1e308")
    assert rc == 2 and f"{key}: " in err and "Traceback" not in err


@pytest.mark.parametrize("setting, words", [
    ("robots.radius=1e-170", "below 8e-09 m"),
    ("robots.mass=1e-200", "from 1e-150 to 1e+150 kg"),
    ("robots.mass=1e200", "from 1e-150 to 1e+150 kg"),
    ("physics.max_overlap=1e-300", "greater than or equal to 0.01"),
    ("dt=1e-300", "greater than or equal to 0.000001"),
    ("arena.size=[1e-300, 1e-300]", "greater than or equal to 0.001"),
    ("robots.max_speed=100000", "m per step, more than 1000 × the arena's larger side"),
])
def test_values_that_break_the_physics_are_refused(capsys, setting, words):
    rc, err = cli(capsys, "run", SQUARE9, "--headless", "--quiet", "--set", setting)
    assert rc == 2 and words in err and "Traceback" not in err, err


@pytest.mark.parametrize("mass", [MASS_MIN, MASS_MAX])
def test_the_lightest_and_heaviest_allowed_robots_stay_finite(mass):
    """Beyond ~1.3e-154 and ~6.7e153 kg Chipmunk's joint inverts a 1/m² that overflows
    or underflows: the issue's 1e-200 kg robot never moved."""
    data = merge(BASE, {"robots": {"mass": mass, "max_force": 1e9}, "max_steps": 3,
                        "behaviors": {"move_to_goal": {"weight": 1.0}}})
    sim = Simulation(scenario_from_data(data)).run()
    moved = np.hypot(*(sim.positions[0] - [1.0, 1.0]))
    assert np.all(np.isfinite(sim.positions)) and np.all(np.isfinite(sim.world.velocities()))
    # the light one reaches its commanded 1 m/s at once; F/m = 1e-141 m/s² barely moves the other
    assert moved > 0.25 if mass == MASS_MIN else 0 <= moved < 1e-100


def test_the_fault_message_names_its_key_once(capsys):
    rc, err = cli(capsys, "validate", SQUARE9, "--set", "faults=[{kind: fail, robot: 20, step: 1}]")
    assert rc == 2 and err.count("faults.0.robot") == 1
    assert err.rstrip().endswith("faults.0.robot: 20 is not a robot id (0..8)")


def test_negative_list_indices_are_refused(capsys):
    ob = "obstacles=[{type: circle, center: [3, 3], radius: 0.1}]"
    for index in ("-1", "1", "+0", "0x0"):
        rc, err = cli(capsys, "validate", SQUARE9, "--set", ob, "--set",
                      f"obstacles.{index}.radius=0.2")
        assert rc == 2 and f"obstacles.{index}: expected a list index from 0 to 0" in err
    assert cli(capsys, "validate", SQUARE9, "--set", ob, "--set", "obstacles.0.radius=0.2")[0] == 0


# --- behaviors from Python, and the run-time check ------------------------------------


def _python_behavior_run(tmp_path, fn, steps=5):
    register_behavior("test_odd")(fn)
    data = merge(BASE, {"robots": {"count": 2, "formation": {
        "type": "explicit", "positions": [[1.0, 1.0], [1.5, 1.0]]}}, "max_steps": steps})
    data["behaviors"] = {"move_to_goal": {"weight": 0.2}, "test_odd": {"weight": 1.0}}
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("output, words", [
    (lambda n: np.zeros((n, 2)) + 1j, "complex128 values, expected real numbers"),
    (lambda n: np.full((n, 2), 1e308), "× weight 10 overflows"),
])
def test_python_behavior_output_that_is_not_a_real_velocity(capsys, tmp_path, output, words):
    try:
        path = _python_behavior_run(tmp_path, lambda o, p: output(len(o.positions)))
        rc, err = cli(capsys, "run", str(path), "--headless", "--quiet",
                      "--set", "behaviors.test_odd.weight=10")
        assert rc == 1 and "simulation failed: step 1: " in err and words in err, err
    finally:
        unregister_behavior("test_odd")


def test_a_non_finite_command_stops_the_run_and_keeps_the_state_before(capsys, tmp_path):
    def late_nan(o, p):
        v = np.zeros((len(o.positions), 2))
        if late_nan.calls == 3:
            v[1] = np.nan
        late_nan.calls += 1
        return v

    late_nan.calls = 0
    report = tmp_path / "r.json"
    try:
        path = _python_behavior_run(tmp_path, late_nan)
        rc, err = cli(capsys, "run", str(path), "--headless", "--quiet", "--report", str(report))
    finally:
        unregister_behavior("test_odd")
    assert rc == 1
    assert "simulation failed: step 4: robot 1: behavior 'test_odd' returned a non-finite" in err
    assert "the outputs hold the state after step 3" in err
    r = json.loads(report.read_text())
    assert r["steps"] == 3 and r["end_reason"] == "non_finite"


def test_a_non_finite_physics_state_names_the_robot_and_the_step():
    data = merge(BASE, {"max_steps": 10, "robots": {"count": 3, "formation": {
        "type": "line", "start": [1.0, 1.0], "end": [2.0, 1.0]}}})
    sim = Simulation(scenario_from_data(data))
    sim.step()
    sim.step()
    body = sim.world.bodies[2]
    body.velocity = (math.inf, 0.0)  # as an overflowing solver would leave it
    sim.world.invalidate()
    with pytest.raises(SimulationError, match=r"^step 3: robot 2: the physics made its state"):
        sim.step()
    assert sim.steps == 2 and sim.end_reason == "non_finite"


# --- degenerate geometry ----------------------------------------------------------------


@pytest.mark.parametrize("obstacle, key", [
    ("{type: wall, points: [[3, 3], [3, 3]]}", "obstacles.0.points: points 1 and 2 are 0 m"),
    ("{type: wall, points: [[3, 3], [4, 3], [4, 3]]}", "obstacles.0.points: points 2 and 3"),
    ("{type: polygon, points: [[3, 3], [3, 3], [3, 3]]}", "obstacles.0.points: the outline"),
    ("{type: polygon, points: [[3, 3], [4, 3], [5, 3]]}", "obstacles.0.points: the outline"),
    ("{type: box, center: [3, 3], size: [1e-300, 1e-300]}", "obstacles.0.size: side 1e-300"),
    ("{type: box, center: [3, 3], size: [1, 1e-12]}", "obstacles.0.size: side 1e-12"),
    ("{type: circle, center: [3, 3], radius: 1e-300}", "obstacles.0.radius: radius 1e-300"),
    ("{type: wall, points: [[3, 3], [4, 3]], thickness: 1e-300}", "obstacles.0.thickness"),
])
def test_validate_refuses_degenerate_geometry(capsys, obstacle, key):
    rc, err = cli(capsys, "validate", SQUARE9, "--set", f"obstacles=[{obstacle}]")
    assert rc == 2 and key in err, err


def test_the_smallest_allowed_shapes_are_accepted():
    s = 8.0 * RESOLUTION * 1.01
    scenario_from_data({"obstacles": [
        {"type": "wall", "points": [[3, 3], [3 + s, 3]]},
        {"type": "box", "center": [3, 4], "size": [s, s]},
        {"type": "polygon", "points": [[5, 5], [5 + 2 * s, 5], [5, 5 + 2 * s]]},
    ]})


@pytest.mark.parametrize("a, b", [((3.0, 3.0), (3.0, 3.0)), ((3.0, 3.0), (3.0 + 1e-200, 3.0)),
                                  ((3.0, 3.0), (3.0, 3.0 - 1e-170))])
def test_the_kernel_never_divides_by_zero_and_matches_pymunk(a, b):
    """Segments of zero (or underflowing) squared length: the compiled arithmetic gives
    what Chipmunk's IEEE division gives, for starts inside, near and far."""
    space = pymunk.Space()
    seg = pymunk.Segment(space.static_body, a, b, 0.05)
    space.add(seg)  # pymunk caches the shape's world geometry when it is added
    for p in [(3.0, 3.0), (3.02, 3.01), (2.9, 3.0), (3.0, 3.2), (3.5, 2.5)]:
        for angle in np.linspace(0, 2 * np.pi, 12, endpoint=False):
            end = (p[0] + 0.5 * math.cos(angle), p[1] + 0.5 * math.sin(angle))
            info = seg.segment_query(p, end, 0.0)
            want = info.alpha if info is not None else math.inf
            got = segment_shape_alpha(*p, *end, *seg.a, *seg.b, *seg.normal, seg.radius)
            assert got == want, (p, angle)
        want_d = seg.point_query(p).distance + seg.radius
        assert closest_distance(*p, *a, *b) == pytest.approx(want_d, abs=1e-15)
    assert circle_alpha(1.0, 1.0, 1.0, 1.0, 1.0, 1.2, 0.1) == math.inf  # a ray of length 0


def test_the_fast_lidar_reads_degenerate_shapes_without_dividing_by_zero():
    """Shapes validation refuses, put in the world by hand. Segments of zero length
    read as the pymunk reference reads them. Polygons whose vertices coincide have
    zero normals, so the point test calls every start inside them; pymunk first
    culls by the (empty) bounding box, so the two lidars may differ there, but the
    fast one still never divides by zero and reads within [0, range]."""
    sc = scenario_from_data(merge(BASE, {"arena": {"size": [6.0, 6.0]}, "robots": {
        "count": 3, "formation": {
            "type": "explicit", "positions": [[2.9, 3.0], [3.1, 3.3], [3.4, 2.8]]}}}))
    segments = [((3.0, 3.0), (3.0, 3.0)), ((3.2, 2.9), (3.2 + 1e-200, 2.9))]
    polygons = [[(3.3, 3.1)] * 3, [(3.25, 3.0), (3.25 + 1e-300, 3.0), (3.25, 3.0 + 1e-300)]]
    for kind, same in (("segments", True), ("polygons", False)):
        sim = Simulation(sc)
        body = sim.world.space.static_body
        shapes = ([pymunk.Segment(body, a, b, 0.02) for a, b in segments] if same
                  else [pymunk.Poly(body, pts) for pts in polygons])
        for s in shapes:
            s.collision_type = OBSTACLE
        sim.world.space.add(*shapes)
        sim.world.obstacle_shapes.append(shapes)
        idx = np.arange(3)
        pos = sim.world.positions()
        fast = CastLidar(sc.robots.lidar, sc.robots.radius).scan(sim.world, idx, pos)
        ref = SegmentQueryLidar(sc.robots.lidar, sc.robots.radius).scan(sim.world, idx, pos)
        if same:
            assert np.array_equal(fast, ref) and np.isfinite(fast).any(), kind
        hit = fast[np.isfinite(fast)]
        assert np.all((hit >= 0) & (hit <= sc.robots.lidar.range)), kind


# --- property: near the bounds, refused (exit 2) or finite -----------------------------


def _near(bound: float, upper: bool = True):
    """A value at or just inside ``bound`` (an upper or lower one), and one time in 20
    just outside it, so that about half the scenarios are valid."""
    inside = [1.0, 1 - 1e-9, 0.5] if upper else [1.0, 1 + 1e-9, 2.0]
    outside = 1 + 1e-9 if upper else 1 - 1e-9
    return st.sampled_from([bound * f for f in inside * 6 + [outside]])


@st.composite
def near_bounds(draw):
    from swarmphys.spec.scenario import (
        ARENA_MAX,
        ARENA_MIN,
        DT_MIN,
        MAX_GAIN,
        MAX_WEIGHT,
        STEP_REACH,
    )

    w = draw(st.one_of(_near(ARENA_MIN, upper=False), _near(ARENA_MAX), st.just(8.0)))
    h = draw(st.one_of(st.just(w), _near(ARENA_MIN, upper=False), st.just(6.0)))
    side = max(w, h)
    dt = draw(st.one_of(_near(DT_MIN, upper=False), st.just(0.1), _near(10.0)))
    radius = draw(st.one_of(_near(RESOLUTION * side, upper=False), st.just(0.02 * min(w, h))))
    speed = draw(st.one_of(_near(min(STEP_REACH * side / dt, 1e9)),
                           st.sampled_from([1.0] * 9 + [1e308])))
    size = draw(st.one_of(_near(RESOLUTION * side, upper=False), st.just(0.05 * min(w, h))))
    x, y = 0.5 * w, 0.25 * h
    obstacles = draw(st.lists(st.sampled_from([
        {"type": "circle", "center": [x, y], "radius": size},
        {"type": "box", "center": [x, y], "size": [size, 2 * size],
         "angle": draw(st.floats(-7, 7))},
        {"type": "polygon", "points": [[x, y], [x + size, y], [x, y + size]]},
        {"type": "wall", "points": [[x, y], [x + size, y]], "thickness": size},
    ]), max_size=3))
    return {
        "dt": dt, "max_steps": 3,
        "arena": {"size": [w, h], "walls": draw(st.booleans())},
        "physics": {"max_overlap": draw(st.one_of(_near(0.01, upper=False), st.just(1.0)))},
        "robots": {"count": 2, "radius": radius, "max_speed": speed,
                   "mass": draw(st.one_of(_near(MASS_MIN, upper=False), _near(MASS_MAX),
                                          st.just(1.0))),
                   "max_force": draw(st.one_of(st.just(1e9), st.just(1e-300), st.just(10.0))),
                   "formation": {"type": "line", "start": [0.3 * w, 0.7 * h],
                                 "end": [0.7 * w, 0.7 * h]},
                   "lidar": {"range": draw(st.one_of(st.just(0.25 * side), _near(1e9)))}},
        "target": {"center": [0.9 * w, 0.9 * h], "radius": 0.05 * min(w, h)},
        "obstacles": obstacles,
        "behaviors": {
            "avoid_collision": {"weight": draw(_near(MAX_WEIGHT)), "gain": draw(_near(MAX_GAIN))},
            "move_to_goal": {"weight": draw(_near(MAX_WEIGHT)), "speed": draw(_near(MAX_GAIN))},
            "keep_distance": {"weight": draw(_near(MAX_WEIGHT)), "gain": draw(_near(MAX_GAIN))},
        },
    }


@pytest.mark.slow
@given(near_bounds())
@settings(max_examples=max(20, settings.default.max_examples // 2))
def test_near_the_bounds_a_scenario_is_refused_or_runs_finite(tmp_path_factory, data):
    path = tmp_path_factory.mktemp("near") / "s.yaml"
    path.write_text(yaml.safe_dump(data))
    try:
        sc = load_scenario(path)
        sim = Simulation(sc)
    except ScenarioError as e:
        assert e.file == str(path) and e.message  # what the CLI prints with exit 2
        return
    for _ in range(3):
        if not sim.step():
            break
        in_world = sim.world.in_world
        assert np.all(np.isfinite(sim.world.positions()[in_world]))
        assert np.all(np.isfinite(sim.world.velocities()[in_world]))
        assert np.all(np.isfinite(sim.command))


# --- groups (issue 15 item 3) ---------------------------------------------------

GROUPS_BAD = [
    ("  - count: 4\n    formation: {type: grid, center: [1.5, 3.0], spacing: 0.4}\n"
     "  - count: 0\n", "robots.1.count", 5, "greater than or equal to 1; found 0"),
    ("  - {name: a, count: 2}\n  - {name: a, count: 1, formation: {type: grid, center: "
     "[5, 3], spacing: 0.4}}\n", "robots.1.name", 4, "'a' is already the name of group 0"),
    ("  - {count: 2, waypoints: []}\n", "robots.0.waypoints", 3, "at least 1 item"),
    ("  - {count: 2, radius: 0.1}\n  - {count: 2, radius: 0.1}\n", "robots", 2,
     "robots 0 and 2 overlap at the start"),
    ("  - {count: 2, behaviors: {move_to_goal: {speeed: 1}}}\n",
     "robots.0.behaviors.move_to_goal.speeed", 3, "unknown key"),
]


@pytest.mark.parametrize("groups, key, line, what", GROUPS_BAD)
def test_bad_groups_exit_2_naming_file_line_and_key(tmp_path, capsys, groups, key, line, what):
    path = tmp_path / "g.yaml"
    path.write_text(f"name: g\nrobots:\n{groups}")
    rc, err = cli(capsys, "validate", str(path))
    assert rc == 2 and "Traceback" not in err
    assert err.startswith(f"error: {path}:{line}: {key}: ") and what in err


def test_an_empty_list_of_groups_names_the_robots_key(tmp_path, capsys):
    path = tmp_path / "g.yaml"
    path.write_text("name: g\nrobots: []\n")
    rc, err = cli(capsys, "validate", str(path))
    assert rc == 2 and f"{path}:2: robots: expected at least 1 item, found 0" in err


def test_groups_count_robot_ids_over_all_groups():
    two = [{"count": 2}, {"count": 3, "formation": {"type": "grid", "center": [5, 3],
                                                     "spacing": 0.4}}]
    assert scenario_from_data({"robots": two, "leader": {"type": "robot", "id": 4}})
    assert "leader.id: 5 is not a robot id (0..4)" in str(
        error_of({"robots": two, "leader": {"type": "robot", "id": 5}}))
    assert "faults.0.robot" in str(error_of({"robots": two, "faults": [
        {"step": 1, "robot": 5, "kind": "fail"}]}))


def test_the_closing_rule_refuses_groups_of_different_radius_or_mass():
    two = [{"count": 2}, {"count": 1, "radius": 0.2,
                          "formation": {"type": "grid", "center": [5, 3], "spacing": 0.4}}]
    e = error_of({"robots": two, "physics": {"substep_rule": "closing"}})
    assert e.key == "physics.substep_rule" and "one radius and one mass" in str(e)
    assert scenario_from_data({"robots": two})          # the speed rule takes any groups


def test_a_mapping_without_the_new_keys_keeps_its_data_and_hash():
    """A scenario without groups has no group key and no leader scope in its data, so
    its hash is the one it had before groups existed."""
    sc = load_scenario(SQUARE9)
    data = sc.to_data()
    assert set(data["robots"]) == {"count", "formation", "radius", "mass", "max_speed",
                                   "max_force", "friction", "elasticity", "lidar"}
    assert data["leader"] == {"type": "virtual"}
    assert scenario_from_data(data).digest() == sc.digest()
    grouped = scenario_from_data({**data, "robots": [data["robots"]]})
    assert grouped.digest() != sc.digest() and grouped.to_data()["robots"] == [data["robots"]]


def test_group_keys_override_by_index(capsys):
    rc, err = cli(capsys, "validate", "groups", "--set", "robots.1.count=0")
    assert rc == 2 and "--set robots.1.count=0: robots.1.count:" in err
    sc = load_scenario("groups", ["robots.0.max_speed=0.4"])
    assert sc.groups[0].max_speed == 0.4 and sc.group_names() == ["west", "east"]


# --- strict number types -------------------------------------------------------------


@pytest.mark.parametrize("key, value, kind", [
    ("collisions.crash_speed", True, "number"),            # was read as 1 m/s
    ("collisions.crash_speed.robot_wall", True, "number"),
    ("robots.count", True, "integer"),                      # was read as 1 robot
    ("robots.count", False, "integer"),
    ("dt", "0.1", "number"),                                # was read as 0.1 s
    ("dt", True, "number"),
    ("max_steps", "50", "integer"),
    ("robots.radius", "1e-1", "number"),
    ("behaviors.move_to_goal.weight", True, "number"),
    ("obstacles", [{"type": "circle", "center": ["1", 1.0], "radius": 0.2}], "number"),
    ("robots.count", 2.0, "integer"),
])
def test_bools_strings_and_floats_are_not_numbers_of_another_kind(key, value, kind):
    data = merge(BASE, {})
    node = data
    *parents, last = key.split(".")
    for p in parents:
        node = node.setdefault(p, {})
    node[last] = value
    with pytest.raises(ScenarioError, match=f"expected an? {kind}; found "):
        scenario_from_data(data)


def test_ints_are_numbers_and_exponents_are_floats_in_files(tmp_path):
    sc = scenario_from_data(merge(BASE, {"dt": 1, "robots": {"max_force": 3}}))
    assert sc.dt == 1.0 and isinstance(sc.dt, float) and sc.robots.max_force == 3.0
    assert scenario_from_data(merge(BASE, {"seed": np.int64(4)})).seed == 4
    text = yaml.safe_dump(merge(BASE, {})) + "physics: {substeps: 4}\n"
    text = text.replace("max_steps: 50", "max_steps: 50\ncommunication: {range: 1e3}")
    path = tmp_path / "s.yaml"
    path.write_text(text)
    assert yaml.safe_load(text)["communication"]["range"] == "1e3"   # YAML 1.1: a string
    assert load_scenario(path).communication.range == 1000.0
    path.write_text(text.replace("range: 1e3", "range: '1e3'"))
    with pytest.raises(ScenarioError, match="communication.range: expected a number; "
                                            "found '1e3'"):
        load_scenario(path)


def _number_schemas(schema, path=(), out=None):
    """(path, type, strict) of every float and int schema inside a pydantic core schema."""
    out = [] if out is None else out
    if isinstance(schema, dict):
        if schema.get("type") in ("float", "int"):
            out.append((path, schema["type"], schema.get("strict", False)))
        for k, v in schema.items():
            _number_schemas(v, (*path, k), out)
    elif isinstance(schema, list):
        for i, v in enumerate(schema):
            _number_schemas(v, (*path, i), out)
    return out


def test_every_number_of_the_scenario_and_its_built_in_parameters_is_strict():
    """A key added later with a bare ``float`` or ``int`` would take ``true`` and "0.1"
    again: every number schema of the scenario, of the built-in behaviors' and of the
    built-in reward terms' parameters is strict (spec.scenario.Float / Int)."""
    from swarmphys.envs.rewards import REWARDS
    from swarmphys.spec.behaviors import registered_behaviors
    from swarmphys.spec.scenario import Scenario

    builtin = [e for e in registered_behaviors().values()
               if e.fn.__module__ == "swarmphys.behaviors.builtin"]
    assert len(builtin) >= 3
    models = [Scenario, *(e.params for e in builtin),
              *(e.params for e in REWARDS.values() if e.fn.__module__ == "swarmphys.envs.rewards")]
    for model in models:
        found = _number_schemas(model.__pydantic_core_schema__)
        assert found, model
        assert [f for f in found if not f[2]] == [], model.__name__
