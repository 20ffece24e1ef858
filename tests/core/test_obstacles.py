"""Moving (``motion``) and pushable obstacles: a kinematic obstacle is exactly on its
hand-computed path at every step (loop, bounce, rotation), the lidar sees it there (the
fast lidar bit for bit the segment lidar), contacts with it are robot–obstacle; a
pushable box moves when pushed, stays put below its floor friction, is never pushed
through a wall, and its displacement is in the report; bad input names its key."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scenario_helpers import explicit, scenario

from swarmphys import Simulation
from swarmphys.errors import ScenarioError
from swarmphys.output.report import build_report
from swarmphys.sensing.lidar import SegmentQueryLidar

FAR = explicit((0.3, 0.3))          # a robot out of the way, so that the run goes on
STILL = {"move_to_goal": {"weight": 0.0}}


def run_mover(motion: dict, steps: int, ob: dict | None = None, **extra):
    ob = ob or {"type": "circle", "center": [1.0, 1.0], "radius": 0.1}
    sim = Simulation(scenario(arena={"size": [4.0, 3.0], "walls": False}, robots=FAR,
                              behaviors=STILL, max_steps=steps + 5,
                              obstacles=[{**ob, "motion": motion}], **extra))
    body = sim.world.movers[0][1].body
    out = [tuple(body.position)]
    for _ in range(steps):
        sim.step()
        out.append(tuple(body.position))
    return sim, out


def test_a_loop_is_followed_exactly():
    """Centre (1, 1) → (2, 1) → (2, 2) → back to (1, 1) at 0.5 m/s, dt 0.1: 0.05 m a step;
    the loop is 2 + √2 m long."""
    _, pos = run_mover({"waypoints": [[2.0, 1.0], [2.0, 2.0]], "speed": 0.5}, 80)
    d = 0.5 / math.sqrt(2)
    expected = {0: (1.0, 1.0), 10: (1.5, 1.0), 20: (2.0, 1.0), 30: (2.0, 1.5), 40: (2.0, 2.0),
                50: (2.0 - d, 2.0 - d)}
    loop = 2 + math.sqrt(2)
    s = 0.05 * 80 - loop                     # second lap: 4 − 3.414 = 0.586 m along
    expected[80] = (1.0 + s, 1.0)
    for k, p in expected.items():
        assert pos[k] == pytest.approx(p, abs=1e-12), k


def test_a_bounce_retraces_its_path():
    """(1, 1) → (2, 1) and back at 0.5 m/s: x = 1 + 0.05 k up to step 20, then back."""
    _, pos = run_mover({"waypoints": [[2.0, 1.0]], "speed": 0.5, "mode": "bounce"}, 60)
    for k in range(61):
        s = (0.05 * k) % 2.0
        x = 1.0 + (s if s <= 1.0 else 2.0 - s)
        assert pos[k] == pytest.approx((x, 1.0), abs=1e-12), k


def test_a_turning_box_is_at_its_angle_and_its_corners_where_they_should_be():
    box = {"type": "box", "center": [2.0, 1.5], "size": [0.4, 0.2]}
    sim, pos = run_mover({"angular_velocity": math.pi / 2}, 10, box)
    body = sim.world.movers[0][1].body
    assert pos[-1] == (2.0, 1.5) and body.angle == pytest.approx(math.pi / 2, abs=1e-15)
    corners = sorted((round(x, 12), round(y, 12)) for x, y in
                     (body.local_to_world(v) for v in sim.world.movers[0][1].shapes[0]
                      .get_vertices()))
    assert corners == [(1.9, 1.3), (1.9, 1.7), (2.1, 1.3), (2.1, 1.7)]


def test_the_lidar_sees_a_moving_obstacle_where_it_is():
    """A robot of radius 0.1 at (0.5, 1) and a circle of radius 0.2 moving from x = 3 toward
    x = 1.5 at 0.5 m/s: at the scan of step k + 1 its centre is at 3 − 0.05 k, and ray 0
    (+x) reads 3 − 0.05 k − 0.2 − 0.5 − 0.1."""
    sim = Simulation(scenario(
        arena={"size": [4.0, 3.0], "walls": False},
        robots=explicit((0.5, 1.0), lidar={"rays": 4, "range": 2.5}), behaviors=STILL,
        obstacles=[{"type": "circle", "center": [3.0, 1.0], "radius": 0.2,
                    "motion": {"waypoints": [[1.5, 1.0]], "speed": 0.5}}], max_steps=40))
    for k in range(20):
        sim.begin_step()
        assert sim.sensed.readings[0, 0] == pytest.approx(3 - 0.05 * k - 0.8, abs=1e-12)
        sim.step()


@pytest.mark.parametrize("contacts", ["rigid", "kinematic"])
def test_fast_lidar_is_the_segment_lidar_on_moving_and_pushed_obstacles(contacts):
    obstacles = [
        {"type": "box", "center": [1.0, 2.0], "size": [0.4, 0.3], "angle": 0.3,
         "motion": {"waypoints": [[3.0, 2.0], [3.0, 1.0]], "speed": 0.5, "mode": "bounce",
                    "angular_velocity": 1.0}},
        {"type": "circle", "center": [3.5, 2.5], "radius": 0.2,
         "motion": {"waypoints": [[1.5, 2.5]], "speed": 0.3}},
        {"type": "polygon", "points": [[1.5, 0.4], [2.1, 0.4], [1.8, 0.9]],
         "motion": {"angular_velocity": -2.0}}]
    if contacts == "rigid":
        obstacles.append({"type": "polygon", "points": [[2.4, 0.3], [3.0, 0.3], [2.7, 0.9]],
                          "pushable": {"mass": 0.3, "friction": 0.2}})
    sc = scenario(arena={"size": [4.0, 3.0], "walls": True},
                  robots=explicit((0.4, 0.4), (0.4, 1.5), (2.0, 1.5), (0.5, 2.6),
                                  lidar={"rays": 24, "range": 1.0}),
                  target={"center": [3.6, 0.4], "radius": 0.1},
                  behaviors={"avoid_collision": {"weight": 1.0},
                             "move_to_goal": {"weight": 0.3}},
                  physics={"contacts": contacts}, obstacles=obstacles, max_steps=200,
                  stall={"steps": 1000})
    sim = Simulation(sc)
    ref = SegmentQueryLidar(sc.robots.lidar, sc.robots.radius)
    hits = 0
    while sim.begin_step():
        now = sim.state
        exact = ref.scan(sim.world, now.robots, now.rows(now.positions))
        np.testing.assert_array_equal(exact, sim.sensed.readings)
        hits += int(np.isfinite(exact).sum())
        sim.step()
    assert sim.steps > 100 and hits > 100


def test_a_moving_box_that_hits_a_robot_is_a_robot_obstacle_contact():
    """A box sweeping right at 0.5 m/s hits a robot that is told to stand still: one
    robot–obstacle event at about the box's speed, and the box shoves the robot."""
    sim = Simulation(scenario(
        arena={"size": [4.0, 3.0], "walls": False}, robots=explicit((2.025, 1.0)),
        behaviors=STILL, max_steps=35,
        obstacles=[{"type": "box", "center": [1.0, 1.0], "size": [0.2, 0.4],
                    "motion": {"waypoints": [[3.0, 1.0]], "speed": 0.5}}]))
    sim.run()
    ev = sim.collisions.events[0]
    assert (ev.category, ev.other) == ("robot_obstacle", "obstacle:0")
    # the box's face starts at x = 1.1 and moves 0.05 m a step, the robot's surface is
    # at 1.925: contact in step 17
    assert ev.step == 17 and ev.normal_speed == pytest.approx(0.5, abs=0.05)
    assert sim.positions[0, 0] > 2.025 + 0.2          # pushed along


def test_kinematic_contacts_count_a_moving_obstacle_passing_through_a_robot():
    sim = Simulation(scenario(
        arena={"size": [4.0, 3.0], "walls": False}, robots=explicit((2.025, 1.0)),
        behaviors=STILL, max_steps=35, physics={"contacts": "kinematic"},
        obstacles=[{"type": "box", "center": [1.0, 1.0], "size": [0.2, 0.4],
                    "motion": {"waypoints": [[3.0, 1.0]], "speed": 0.5}}]))
    sim.run()
    assert [e.step for e in sim.collisions.events] == [17]
    assert sim.collisions.events[0].normal_speed == pytest.approx(0.5, rel=1e-9)
    assert tuple(sim.positions[0]) == (2.025, 1.0)      # nothing pushes


def test_substeps_count_a_fast_obstacle():
    """A 4 m/s mover beside robots at rest: the speed rule takes ceil(2 · 4 · 0.1 /
    (0.1 · 0.1)) = 80 substeps, and the closing rule falls back to it."""
    for rule in ("speed", "closing"):
        sim, _ = run_mover({"waypoints": [[3.0, 1.0]], "speed": 4.0, "mode": "bounce"}, 3,
                           physics={"substep_rule": rule})
        assert sim.max_substeps == 80 and sim.closing is None


def push_scenario(force: float, mass: float, friction: float = 0.4, wall: bool = False,
                  steps: int = 150):
    pos = [[0.4 + 0.25 * i, 0.35 + 0.25 * j] for i in range(4) for j in range(9)]
    obstacles = [{"type": "box", "center": [2.3, 1.3], "size": [0.6, 0.6],
                  "pushable": {"mass": mass, "friction": friction}}]
    if wall:
        obstacles.append({"type": "wall", "points": [[3.2, 0.0], [3.2, 2.6]],
                          "thickness": 0.05})
    return scenario(arena={"size": [4.0, 2.6], "walls": True}, max_steps=steps,
                    robots={"count": len(pos), "formation": {"type": "explicit",
                                                             "positions": pos},
                            "max_force": force},
                    target={"center": [3.9, 1.3], "radius": 0.05, "on_arrival": "continue"},
                    behaviors={"move_to_goal": {"weight": 1.0, "speed": 1.0}},
                    obstacles=obstacles, stall={"steps": 10_000})


def corners_x(sim) -> float:
    p = sim.world.pushed[0][1]
    return max(p.body.local_to_world(v)[0] for v in p.shapes[0].get_vertices())


@pytest.mark.parametrize("force, mass", [(10.0, 2.0), (100.0, 0.5), (100.0, 20.0)])
def test_a_box_pushed_into_a_wall_by_many_robots_never_goes_through(force, mass):
    """36 robots drive a box into a 5 cm wall (its face at x = 3.175) for 15 s: the box's
    corners never pass the face by more than a centimetre (contact slop and overlap)."""
    sim = Simulation(push_scenario(force, mass, wall=True))
    deepest = 0.0
    while sim.step():
        deepest = max(deepest, corners_x(sim))
    assert 3.175 - 0.01 < deepest < 3.175 + 0.01      # it reached the wall, not beyond
    report = build_report(sim)["pushable"][0]
    assert report["obstacle"] == "obstacle:0"
    assert report["displacement"] == pytest.approx(math.hypot(
        report["end"][0] - 2.3, report["end"][1] - 1.3), abs=1e-12)
    assert 0.5 < report["displacement"] < 0.6         # 3.175 − 0.3 − 2.3 = 0.575


def test_a_box_moves_only_when_pushed_harder_than_its_floor_friction():
    """The floor holds a 1 kg box with μ m g = 0.5 · 9.81 = 4.9 N: a robot that starts
    touching it (no run-up, no impact) and pushes with at most 2 N does not move it, one
    pushing with 20 N does; a box nobody touches stays put."""
    def push(force):
        sim = Simulation(scenario(
            arena={"size": [4.0, 2.0], "walls": False},
            robots=explicit((1.3, 1.0), max_force=force), max_steps=100,
            behaviors={"move_to_goal": {"weight": 1.0, "speed": 1.0}},
            target={"center": [3.8, 1.0], "radius": 0.05},
            obstacles=[{"type": "box", "center": [1.6, 1.0], "size": [0.4, 0.4],
                        "pushable": {"mass": 1.0, "friction": 0.5}},
                       {"type": "circle", "center": [2.0, 0.3], "radius": 0.1,
                        "pushable": {"mass": 1.0}}]))
        sim.run()
        return [p.displacement for _, p in sim.world.pushed]
    weak, strong = push(2.0), push(20.0)
    assert weak[0] < 1e-6 and strong[0] > 0.5
    assert weak[1] == strong[1] == 0.0


def test_reports_without_pushable_obstacles_have_no_pushable_key():
    sim = Simulation(scenario(max_steps=3))
    sim.run()
    assert "pushable" not in build_report(sim)
    data = scenario(obstacles=[{"type": "circle", "center": [2.0, 1.0], "radius": 0.1}]).to_data()
    assert data["obstacles"][0] == {"type": "circle", "center": [2.0, 1.0], "radius": 0.1}


@pytest.mark.parametrize("ob, physics, key, words", [
    ({"motion": {"speed": 1.0}}, {}, "obstacles.0.motion", "needs waypoints"),
    ({"motion": {}}, {}, "obstacles.0.motion", "needs waypoints"),
    ({"motion": {"waypoints": [[1.0, 1.0]]}}, {}, "obstacles.0.motion", "waypoints and speed"),
    ({"motion": {"waypoints": [[2.0, 1.0]], "speed": 1.0}}, {}, "obstacles.0.motion.waypoints",
     "0 m long"),
    ({"motion": {"waypoints": [[1.0, 1.0]], "speed": 1.0, "mode": "pingpong"}}, {},
     "obstacles.0.motion.mode", "'loop' or 'bounce'"),
    ({"motion": {"angular_velocity": 1.0}, "pushable": {"mass": 1.0}}, {}, "obstacles.0",
     "either moving"),
    ({"pushable": {"mass": 0.0}}, {}, "obstacles.0.pushable.mass", "greater than 0"),
    ({"pushable": {"mass": 1.0, "friction": -1}}, {}, "obstacles.0.pushable.friction",
     "greater"),
    ({"pushable": {"mass": 1.0}}, {"contacts": "kinematic"}, "obstacles.0.pushable",
     "contacts: rigid"),
])
def test_bad_motion_and_pushable_name_their_key(ob, physics, key, words):
    with pytest.raises(ScenarioError) as info:
        scenario(obstacles=[{"type": "circle", "center": [2.0, 1.0], "radius": 0.1, **ob}],
                 physics=physics)
    assert info.value.key == key and words in info.value.message, info.value


def test_walls_cannot_move():
    with pytest.raises(ScenarioError) as info:
        scenario(obstacles=[{"type": "wall", "points": [[2, 0], [2, 1]],
                             "motion": {"angular_velocity": 1.0}}])
    assert info.value.key == "obstacles.0.motion"
    assert info.value.message.startswith("walls cannot move: a wall is static")


def test_trajectory_files_keep_the_obstacles_poses(tmp_path):
    """Each frame holds the moving and pushable obstacles' poses, in list order; the file
    gives back the snapshots of the run."""
    from swarmphys.core.records.snapshot import from_simulation
    from swarmphys.core.records.trajectory import Trajectory, write_trajectory

    sc = scenario(arena={"size": [4.0, 3.0], "walls": False}, robots=FAR, behaviors=STILL,
                  max_steps=12, stall={"steps": 1000},
                  obstacles=[{"type": "circle", "center": [3.0, 2.5], "radius": 0.1},
                             {"type": "box", "center": [1.0, 1.0], "size": [0.2, 0.4],
                              "motion": {"waypoints": [[3.0, 1.0]], "speed": 0.5,
                                         "angular_velocity": 0.5}},
                             {"type": "circle", "center": [2.0, 2.0], "radius": 0.2,
                              "pushable": {"mass": 1.0}}])
    sim = Simulation(sc, record_trajectory=True)
    live = [from_simulation(sim).obstacles]
    while sim.step():
        live.append(from_simulation(sim).obstacles)
    live.append(from_simulation(sim).obstacles)
    path = tmp_path / "t.npz"
    write_trajectory(sim, path)
    traj = Trajectory(path)
    assert traj.obstacles.shape == (13, 2, 3)
    assert len(live) == 13
    for k in range(13):
        np.testing.assert_array_equal(traj.snapshot(k).obstacles, live[k])
    np.testing.assert_allclose(traj.snapshot(10).obstacles, [[1.5, 1.0, 0.5], [2.0, 2.0, 0.0]],
                               atol=1e-12)


@pytest.mark.parametrize("feature, words", [
    ({"obstacles": [{"type": "circle", "center": [2.0, 1.0], "radius": 0.1,
                     "motion": {"angular_velocity": 1.0}}]}, "motion"),
    ({"obstacles": [{"type": "circle", "center": [2.0, 1.0], "radius": 0.1,
                     "pushable": {"mass": 1.0}}]}, "pushable"),
    ({"obstacles": [{"random": {"count": 2, "size": 0.2, "region": [[2, 0], [3, 2]]}}]},
     "RandomObstacles"),
    ("office", "arena.map"),
])
def test_the_small_swarm_step_refuses_the_new_obstacles_and_maps(feature, words):
    """Issue 16's small-swarm step models none of these: such runs take the general step."""
    from swarmphys import load_scenario
    from swarmphys.core.paths import small

    sim = Simulation(load_scenario(feature) if isinstance(feature, str)
                     else scenario(max_steps=3, **feature))
    assert sim.small is None and words in small.refusal(sim)
    assert Simulation(scenario(max_steps=3)).small is not None
