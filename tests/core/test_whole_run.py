"""The compiled path (swarmphys.core.paths.whole_run) gives the general kinematic step's numbers
bit for bit: the report (less its timings and ``step_path``), every event row, and every
step's positions, statuses, leader and readings. Scenarios outside its model take the
general step; forcing the compiled path on them is refused with the reason."""

import json

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st

from swarmphys import Simulation, load_scenario
from swarmphys.cli import main
from swarmphys.core.paths import whole_run
from swarmphys.errors import ScenarioError, UsageError
from swarmphys.output.report import build_report
from swarmphys.spec.loading import scenario_from_data

UNPINNED = ("wall_time_s", "steps_per_second", "step_path")


def record(sc, step: str) -> dict:
    rows: list[dict] = []
    sim = Simulation(sc, record_trajectory=True, event_sink=rows.extend, step=step)
    sim.run()
    report = build_report(sim)
    assert report["step_path"] == ("compiled" if step == "auto" else step)
    for k in UNPINNED:
        report.pop(k)
    return {"report": json.dumps(report, sort_keys=True), "events": rows,
            **sim.trajectory.arrays(), "steps": sim.steps}


def same(sc) -> dict:
    """Run ``sc`` on both paths; assert every output equal; return the compiled one."""
    before = whole_run.fallbacks[0]
    fast, general = record(sc, "auto"), record(sc, "general")
    assert whole_run.fallbacks[0] == before, "the compiled run handed the run back"
    assert fast["report"] == general["report"]
    assert fast["events"] == general["events"]
    for key in ("positions", "status", "leader", "readings"):
        a, b = fast[key], general[key]
        assert a.shape == b.shape and a.dtype == b.dtype
        assert a.tobytes() == b.tobytes(), key   # NaN rows of removed robots included
    return fast


CELLS = [(0.6, 0.1), (1.0, 0.2), (9.1, 2.1), (8.6, 2.5), (4.0, 6.0)]
"""Cells of the paper grid: three of its tables' rows, one of Table 2's zeros and one
where the paper says nothing."""


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper/calibrated_kinematic", "paper/square9_kinematic"])
@pytest.mark.parametrize(("w1", "w2"), CELLS)
def test_paper_grid_cells_at_three_seeds(name, w1, w2):
    for seed in (1, 2, 3):
        sc = load_scenario(name, [f"behaviors.avoid_collision.weight={w1}",
                                  f"behaviors.move_to_goal.weight={w2}", "max_steps=1500"],
                           seed=seed)
        same(sc)


@pytest.mark.slow
def test_the_cells_make_contacts_of_every_kind_the_grid_has():
    """Robot–robot and robot–obstacle events, crashes and arrivals: what the test above
    compares is not empty."""
    sc = load_scenario("paper/square9_kinematic", ["behaviors.avoid_collision.weight=1.0",
                                                   "behaviors.move_to_goal.weight=0.2"])
    report = json.loads(same(sc)["report"])
    assert report["collisions"]["robot_robot"]["events"] > 0
    assert report["collisions"]["robot_obstacle"]["events"] > 0
    assert report["crashes"] and report["robots"]["arrived"] > 0


@pytest.mark.slow
@pytest.mark.parametrize("overrides", [
    ["robots.count=64", "max_steps=1500"],
    ["robots.count=64", "max_steps=1500", "target.on_arrival=stop",
     "collisions.crash_speed=0.3", "behaviors.avoid_collision.weight=0.3"],
])
def test_a_crowd_with_many_contacts_in_one_substep(overrides):
    """64 robots (the model's most) across crowd100's circles, rotated box, polygon and
    wall: many robot–robot events, begins that share a substep (pymunk's order, through
    the replay), parked robots and walls."""
    sc = load_scenario("crowd100", ["physics.contacts=kinematic", *overrides])
    assert {o.type for o in sc.obstacles} == {"circle", "box", "polygon", "wall"}
    report = json.loads(same(sc)["report"])
    assert report["collisions"]["robot_robot"]["events"] > 20
    assert report["collisions_total"]["events"] > 50


def base(**extra) -> dict:
    data = {
        "name": "random", "seed": 1, "dt": 0.1, "max_steps": 250,
        "physics": {"contacts": "kinematic"},
        "arena": {"size": [4.0, 3.0], "walls": True},
        "robots": {"count": 4, "formation": {"type": "explicit",
                                             "positions": [[0.5, 0.5], [1.0, 0.5],
                                                           [1.5, 0.5], [2.0, 0.5]]},
                   "radius": 0.1, "max_speed": 0.5, "lidar": {"rays": 12, "range": 0.5}},
        "obstacles": [],
        "target": {"center": [3.5, 1.5], "radius": 0.3, "on_arrival": "remove"},
        "behaviors": {"avoid_collision": {"weight": 1.0, "gain": 0.01},
                      "move_to_goal": {"weight": 0.3, "speed": 1.0}},
        "collisions": {"crash_speed": None, "debounce_steps": 5},
        "stall": {"steps": 100, "distance": 0.01},
    }
    data.update(extra)
    return data


coord = st.floats(0.15, 1.85, allow_nan=False)
row = st.floats(0.15, 1.35, allow_nan=False)


@st.composite
def scenarios(draw):
    """Random in-model scenarios: robots started anywhere (some nearly touching), circle,
    box (axis-aligned and rotated) and polygon obstacles, walls with corners, the arena
    border, every crash policy and arrival."""
    n = draw(st.integers(2, 12))
    gap = draw(st.sampled_from([1e-9, 0.005, 0.02, 0.1]))   # robots all but touching, or not
    cells = draw(st.permutations([(c, r) for c in range(6) for r in range(4)]))[:n]
    pos = [[0.2 + (0.2 + gap) * c + draw(st.floats(0, gap / 4)),
            0.2 + (0.2 + gap) * r + draw(st.floats(0, gap / 4))] for c, r in cells]
    obstacles = []
    for _ in range(draw(st.integers(0, 4))):
        obstacles.append({"type": "circle", "center": [draw(coord), draw(row)],
                          "radius": draw(st.floats(0.05, 0.3))})
    for _ in range(draw(st.integers(0, 2))):
        w, h = draw(st.floats(0.05, 0.5)), draw(st.floats(0.05, 0.5))
        obstacles.append({"type": "box", "center": [draw(coord), draw(row)], "size": [w, h],
                          "angle": draw(st.sampled_from([0.0, 0.0, np.pi / 4])
                                        | st.floats(-np.pi, np.pi))})
    if draw(st.booleans()):   # a convex polygon: m points around (x, y), never degenerate
        x, y, m = draw(coord), draw(row), draw(st.integers(3, 6))
        turns = [(k + draw(st.floats(-0.3, 0.3))) * 2 * np.pi / m for k in range(m)]
        radii = [draw(st.floats(0.05, 0.3)) for _ in range(m)]
        obstacles.append({"type": "polygon", "points": [
            [x + q * float(np.cos(a)), y + q * float(np.sin(a))] for a, q in zip(turns, radii)]})
    tx, ty = draw(coord), draw(row)
    mx, my = np.mean(pos, axis=0)
    way = float(np.hypot(tx - mx, ty - my))
    if draw(st.booleans()) and way > 0.3:
        # a box on a robot's way (the swarm heads along target − mean): into its end face,
        # along its edge's line, grazing it (r = 0.1, r ± 1e-9) or at its corner
        ux, uy = (tx - mx) / way, (ty - my) / way
        h = draw(st.floats(0.1, 0.4))
        side = h / 2 + draw(st.sampled_from([-h / 2, 0.0, 0.1, 0.1 + 1e-9, 0.1 - 1e-9, 0.05]))
        ahead = draw(st.floats(0.3, 0.7)) * way
        x0, y0 = pos[-1]
        obstacles.append({"type": "box", "size": [draw(st.floats(0.1, 0.5)), h],
                          "center": [x0 + ux * ahead - uy * side, y0 + uy * ahead + ux * side],
                          "angle": float(np.arctan2(uy, ux))
                          + draw(st.sampled_from([0.0, 0.0, np.pi / 4]))})
    if draw(st.booleans()):   # a wall with a corner: corner contacts
        x, y = draw(st.floats(0.5, 1.5)), draw(st.floats(0.6, 1.2))
        obstacles.append({"type": "wall", "points": [[x, y - 0.5], [x, y], [x + 0.4, y]],
                          "thickness": draw(st.floats(0.02, 0.2))})
    if draw(st.booleans()) and pos:   # grazing: a robot heading past an obstacle's rim
        cx, cy = pos[0][0] + 0.6, pos[0][1]
        r = draw(st.floats(0.05, 0.3))
        pos[0][1] = cy + draw(st.sampled_from([r + 0.1, r + 0.1 + 1e-9, r + 0.1 - 1e-9]))
        obstacles.append({"type": "circle", "center": [cx, cy], "radius": r})
    crash = draw(st.sampled_from([None, 0.05, 0.3, {"robot_robot": 0.1, "robot_obstacle": None,
                                                     "robot_wall": 0.2}]))
    data = base(
        seed=draw(st.integers(1, 1000)),
        max_steps=draw(st.integers(60, 250)),
        arena={"size": [2.0, 1.5], "walls": draw(st.booleans())},
        obstacles=obstacles,
        target={"center": [tx, ty],
                "radius": draw(st.floats(0.05, 0.4)),
                "on_arrival": draw(st.sampled_from(["remove", "stop", "stop", "continue"]))},
        behaviors={"avoid_collision": {"weight": draw(st.sampled_from([0.0, 0.1])
                                                      | st.floats(0.0, 1.0)),
                                       "gain": draw(st.floats(0.0005, 0.05)),
                                       "mode": draw(st.sampled_from(["perpendicular",
                                                                     "repulsive"]))},
                   "move_to_goal": {"weight": draw(st.floats(0.05, 3.0)),
                                    "speed": draw(st.floats(0.05, 1.0))},
                   "keep_distance": {"weight": draw(st.sampled_from([0.0, 0.2])),
                                     "gain": 1.0}},
        collisions={"crash_speed": crash, "debounce_steps": draw(st.integers(0, 8))},
        stall={"steps": draw(st.integers(20, 80)), "distance": 0.01},
        leader={"type": "virtual",
                "over": draw(st.sampled_from(["active", "unarrived", "all"]))},
    )
    data["robots"]["count"] = n
    data["robots"]["formation"] = {"type": "explicit", "positions": pos}
    data["robots"]["max_speed"] = draw(st.floats(0.1, 1.5))
    return data


def in_model(data: dict):
    """The scenario of ``data`` when it is inside the compiled run's model (hypothesis
    drops the example otherwise)."""
    try:
        sc = scenario_from_data(data)
        assume(whole_run.refusal(Simulation(sc)) is None)
    except ScenarioError:   # robots overlapping at the start
        assume(False)
    return sc


@pytest.mark.slow
@settings(max_examples=120, deadline=None, suppress_health_check=list(HealthCheck))
@given(scenarios())
def test_random_in_model_scenarios(data):
    sc = in_model(data)
    out = same(sc)
    report = json.loads(out["report"])
    for category, n in report["collisions"].items():
        event(f"{category} events: {'some' if n['events'] else 'none'}")
    event(f"crashes: {'some' if report['crashes'] else 'none'}")
    hit = {data["obstacles"][int(e["other"].split(":")[1])]["type"] for e in out["events"]
           if e["other"].startswith("obstacle:")}
    for kind in ("box", "polygon"):
        event(f"{kind} events: {'some' if kind in hit else 'none'}")


def test_outside_the_model_takes_the_general_step_and_forcing_it_is_refused():
    for name, overrides, reason in (
            ("square9", [], "contacts other than kinematic"),
            ("square9", ["physics.contacts=kinematic", "robots.lidar.noise=0.01"], "noise"),
            ("crowd100", ["physics.contacts=kinematic"], "more than 64"),
    ):
        sc = load_scenario(name, [*overrides, "max_steps=20"])
        sim = Simulation(sc)
        assert reason in whole_run.refusal(sim)
        sim.run()
        assert sim.step_path in ("small", "general")
        with pytest.raises(UsageError, match=reason):
            Simulation(sc, step="compiled")


R = 0.1
"""The robots' radius in :func:`box_world`."""

BOX_WORLDS = {
    "face": {"type": "box", "center": [2.0, 1.5], "size": [0.4, 0.6]},
    "graze_missing": {"type": "box", "center": [2.0, 1.5 - R - 0.3 - 1e-9], "size": [0.4, 0.6]},
    "graze_at_r": {"type": "box", "center": [2.0, 1.5 - R - 0.3], "size": [0.4, 0.6]},
    "graze_inside": {"type": "box", "center": [2.0, 1.5 - R - 0.3 + 1e-9], "size": [0.4, 0.6]},
    "edge_line": {"type": "box", "center": [2.0, 1.5 - 0.3], "size": [0.4, 0.6]},
    "corner": {"type": "box", "center": [2.0, 1.5 - 0.05 - 0.3], "size": [0.4, 0.6]},
    "rotated": {"type": "box", "center": [2.0, 1.45], "size": [0.5, 0.3], "angle": 0.3},
    "diamond": {"type": "box", "center": [2.0, 1.5], "size": [0.4, 0.4], "angle": np.pi / 4},
    "polygon": {"type": "polygon",
                "points": [[1.8, 1.3], [2.2, 1.25], [2.35, 1.6], [2.0, 1.85], [1.75, 1.6]]},
}
"""One robot at (0.4, 1.5) driven along y = 1.5 at a target beyond an obstacle: into a
box's face, grazing its top face (its gap ``r`` + 1e-9, ``r``, ``r`` − 1e-9), with its
centre on the line of the top face (the edge's line past the corner, where GJK's start
decides the normal), at a corner, into a rotated box, a box corner first and a polygon."""


def box_world(obstacle: dict, speed: float = 0.5, crash=None, on_crash: str = "stop") -> dict:
    """:data:`BOX_WORLDS`' run: the robot drives straight (no avoidance) through the
    obstacle (kinematic contacts never push) or crashes into it (``crash``, m/s)."""
    data = base(max_steps=120, obstacles=[obstacle],
                target={"center": [3.6, 1.5], "radius": 0.2, "on_arrival": "stop"},
                behaviors={"avoid_collision": {"weight": 0.0, "gain": 0.01},
                           "move_to_goal": {"weight": 1.0, "speed": speed}},
                collisions={"crash_speed": crash, "debounce_steps": 2, "on_crash": on_crash})
    data["robots"].update(count=1, radius=R, max_speed=speed,
                          formation={"type": "explicit", "positions": [[0.4, 1.5]]})
    return data


def obstacle_events(out: dict) -> list[dict]:
    return [e for e in out["events"] if e["category"] == "robot_obstacle"]


@pytest.mark.parametrize("case", list(BOX_WORLDS))
def test_a_robot_driven_into_boxes_and_polygons(case):
    """The general path's report, events (with pymunk's point) and trajectory, at one
    substep a step and at three (1.5 m/s), with crashes that stop the robot and not."""
    seen = []
    for speed, crash in ((0.5, None), (1.5, None), (1.5, 0.2)):
        sc = scenario_from_data(box_world(BOX_WORLDS[case], speed, crash))
        assert whole_run.refusal(Simulation(sc)) is None
        out = same(sc)
        seen.append(obstacle_events(out))
        if crash is not None and case in ("face", "corner", "rotated", "diamond", "polygon"):
            assert json.loads(out["report"])["crashes"]   # head-on: the normal speed is v
    if case == "graze_missing":
        assert not any(seen)
    elif case != "graze_at_r":   # at r to the last bit, either answer is pymunk's
        assert all(seen)


@st.composite
def box_runs(draw):
    """:func:`box_world` at random: a box (any size and angle) or a convex polygon on the
    robot's way, from head-on to just missing it (its edge's line, r ± 1e-9 beside it,
    a corner), at any speed, with any crash policy."""
    speed = draw(st.floats(0.1, 1.5))
    if draw(st.booleans()):
        w, h = draw(st.floats(0.1, 0.6)), draw(st.floats(0.1, 0.6))
        angle = draw(st.sampled_from([0.0, np.pi / 2, np.pi / 4]) | st.floats(-np.pi, np.pi))
        reach = abs(h / 2 * np.cos(angle)) + abs(w / 2 * np.sin(angle))   # its half height
        side = draw(st.sampled_from([0.0, reach, reach + R, reach + R + 1e-9, reach + R - 1e-9])
                    | st.floats(-reach - R, reach + R))
        obstacle = {"type": "box", "center": [2.0, 1.5 - side], "size": [w, h], "angle": angle}
    else:
        k = draw(st.integers(3, 7))
        angles = sorted(draw(st.lists(st.floats(0, 2 * np.pi), min_size=k, max_size=k,
                                      unique=True)))
        radii = draw(st.lists(st.floats(0.15, 0.5), min_size=k, max_size=k))
        dy = draw(st.floats(-0.6, 0.6))
        obstacle = {"type": "polygon", "points": [
            [2.0 + a * np.cos(t), 1.5 + dy + a * np.sin(t)] for a, t in zip(radii, angles)]}
    crash = draw(st.sampled_from([None, 0.05, 0.3]))
    data = box_world(obstacle, speed, crash, draw(st.sampled_from(["stop", "continue"])))
    data["collisions"]["debounce_steps"] = draw(st.integers(0, 5))
    data["target"]["center"] = [3.6, 1.5 + draw(st.sampled_from([0.0]) | st.floats(-1.0, 1.0))]
    return data


@pytest.mark.slow
@settings(max_examples=80, deadline=None, suppress_health_check=list(HealthCheck))
@given(box_runs())
def test_random_box_and_polygon_runs(data):
    out = same(in_model(data))
    event(f"{data['obstacles'][0]['type']} events: "
          f"{'some' if obstacle_events(out) else 'none'}")
    event(f"crashes: {'some' if json.loads(out['report'])['crashes'] else 'none'}")


def test_boxes_and_polygons_are_in_the_model_and_moving_ones_are_not():
    for obstacle in BOX_WORLDS.values():
        assert whole_run.refusal(Simulation(scenario_from_data(box_world(obstacle)))) is None
    moving = {**BOX_WORLDS["face"], "motion": {"angular_velocity": 0.5}}
    sim = Simulation(scenario_from_data(box_world(moving)))
    assert "motion" in whole_run.refusal(sim)
    sim.run()
    assert sim.step_path == "general"


def test_a_watched_run_takes_the_compiled_step():
    """Something watches the steps: the whole-run call cannot stand in, and the compiled
    step (swarmphys.core.paths.compiled_step, tests/core/test_compiled_step.py) takes them."""
    sc = load_scenario("paper/square9_kinematic", ["max_steps=50"])

    class Watch:
        phases = ("end",)
        seen = 0

        def on_phase(self, sim, phase):
            Watch.seen += 1

    sim = Simulation(sc)
    sim.attach(Watch())
    sim.run()
    assert sim.step_path == "compiled" and Watch.seen == 50 and sim.stepper is not None
    stepped = Simulation(sc, step="compiled")
    assert stepped.step() and stepped.steps == 1 and stepped.step_path == "compiled"
    sim = Simulation(sc, step="compiled")
    sim.attach(Watch())
    assert sim.run().steps == 50 and sim.step_path == "compiled"
    whole = Simulation(sc, step="compiled").run()
    assert whole.step_path == "compiled" and whole.steps == 50 and whole.stepper is None
    with pytest.raises(UsageError, match="expected one of"):
        Simulation(sc, step="fast")


@pytest.mark.slow
def test_the_world_is_left_where_the_run_ended():
    sc = load_scenario("paper/square9_kinematic")
    fast, general = Simulation(sc).run(), Simulation(sc, step="general").run()
    assert fast.step_path == "compiled"
    assert np.array_equal(fast.world.positions(), general.world.positions(), equal_nan=True)
    assert np.array_equal(fast.world.in_world, general.world.in_world)
    assert np.array_equal(fast.readings, general.readings)
    assert np.array_equal(fast.command, general.command)


def test_cli_step_compiled_on_a_rigid_scenario_exits_2(tmp_path, capsys):
    code = main(["run", "square9", "--headless", "--quiet", "--step", "compiled"])
    assert code == 2
    assert "contacts other than kinematic" in capsys.readouterr().err
    out = tmp_path / "r.json"
    assert main(["run", "paper/square9_kinematic", "--headless", "--quiet", "--set",
                 "max_steps=30", "--report", str(out)]) == 0
    assert json.loads(out.read_text())["step_path"] == "compiled"
    assert main(["run", "paper/square9_kinematic", "--headless", "--quiet", "--set",
                 "max_steps=30", "--step", "general", "--report", str(out)]) == 0
    assert json.loads(out.read_text())["step_path"] == "general"
    assert main(["run", "paper/square9_kinematic", "--headless", "--quiet",
                 "--step", "small"]) == 2


READINGS = [
    ["behaviors.avoid_collision.falloff=inverse_square"],
    ["behaviors.avoid_collision.falloff=linear", "behaviors.avoid_collision.rays=sum"],
    ["behaviors.avoid_collision.side=obstacles"],
    ["behaviors.avoid_collision.rays=sum", "behaviors.avoid_collision.mode=repulsive"],
    ["robots.clip=avoid_collision"],
    ["robots.clip=move_to_goal", "behaviors.avoid_collision.side=obstacles"],
    ["collisions.on_crash=continue"],
    ["physics.detection=step", "collisions.on_crash=continue"],
]
"""The paper's readings (the science issue's keys) the compiled run carries."""


@pytest.mark.slow
@pytest.mark.parametrize("reading", READINGS)
def test_the_readings_of_the_paper_on_the_compiled_path(reading):
    for w1, w2 in ((1.0, 0.2), (9.5, 2.0)):
        sc = load_scenario("paper/calibrated_kinematic",
                           [*reading, f"behaviors.avoid_collision.weight={w1}",
                            f"behaviors.move_to_goal.weight={w2}", "max_steps=1200"])
        assert whole_run.refusal(Simulation(sc)) is None
        same(sc)


@pytest.mark.slow
@pytest.mark.parametrize("on_arrival", ["remove", "stop", "continue"])
@pytest.mark.parametrize("on_crash", ["stop", "continue"])
def test_leader_over_on_the_compiled_path(on_arrival, on_crash):
    """Every ``leader.over`` reading, with arrivals that remove, park or keep the robots
    and crashes that park them or not: the leader each reading gives differs, and the
    compiled run gives it bit for bit."""
    leaders = {}
    for over in ("active", "unarrived", "all"):
        sc = load_scenario("paper/calibrated_kinematic", [
            f"leader.over={over}", f"target.on_arrival={on_arrival}",
            f"collisions.on_crash={on_crash}", "behaviors.avoid_collision.weight=9.5",
            "behaviors.move_to_goal.weight=2.0", "max_steps=900"])
        assert whole_run.refusal(Simulation(sc)) is None
        out = same(sc)
        report = json.loads(out["report"])
        assert report["robots"]["arrived"] > 0 and report["crashes"]
        leaders[over] = out["leader"]
    if on_arrival != "continue" or on_crash == "stop":
        assert len({v.tobytes() for v in leaders.values()}) > 1
