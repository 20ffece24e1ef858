"""Property-based tests of the physics over randomly generated valid scenarios.

For every scenario: no NaN or infinite state; no robot outside the arena or
inside an obstacle by more than :data:`TOLERANCE` of its radius, measured
every step with pymunk point queries; every robot accounted for at the end;
the same seed gives the same report. Example counts follow the hypothesis
profile (``tests/conftest.py``).
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmphys import Simulation, Status, scenario_from_data
from swarmphys.errors import ScenarioError
from swarmphys.output.report import build_report, deterministic_part

TOLERANCE = 0.15
"""Largest allowed penetration of a robot into an obstacle, wall or the arena
border, as a fraction of the robot radius."""

STEPS = 120
EXAMPLES = max(10, settings.default.max_examples // 4)

unit = st.floats(0, 1, allow_nan=False)


@st.composite
def scenarios(draw, dense=False):
    n = draw(st.integers(1, 40))
    r = draw(st.floats(0.03, 0.3))
    gap = draw(st.floats(0.002, 0.01) if dense else st.floats(0.002, 3 * r))
    spacing = 2 * r + gap
    cols = math.ceil(math.sqrt(n))
    rows = math.ceil(n / cols)
    gw, gh = (cols - 1) * spacing + 2 * r, (rows - 1) * spacing + 2 * r
    w = max(draw(st.floats(2, 10)), 2.5 * gw + 0.5)
    h = max(draw(st.floats(2, 8)), gh + 0.4)
    cx = 0.05 + gw / 2 + draw(unit) * (0.4 * w - gw - 0.05 if 0.4 * w > gw + 0.05 else 0)
    cy = gh / 2 + 0.2 + draw(unit) * (h - gh - 0.4)
    obstacles = []
    for _ in range(draw(st.integers(0, 4))):
        ox = draw(st.floats(0.55, 0.8)) * w
        oy = draw(st.floats(0.1, 0.9)) * h
        size = draw(st.floats(0.05, 0.1)) * w  # ≤ 0.1 w: never reaches the robots
        obstacles.append(draw(st.sampled_from([
            {"type": "circle", "center": [ox, oy], "radius": size},
            {"type": "box", "center": [ox, oy], "size": [size, 2 * size],
             "angle": draw(st.floats(-3, 3))},
            {"type": "wall", "points": [[ox, oy - size], [ox + size / 2, oy + size]],
             "thickness": draw(st.floats(0.01, 0.1))},
        ])))
    if dense:  # push a packed crowd into a corner, hard
        target = [w - 0.01, draw(st.sampled_from([0.01, h - 0.01]))]
    else:
        target = [draw(st.floats(0.85, 0.98)) * w, draw(st.floats(0.1, 0.9)) * h]
    leader = draw(st.sampled_from([{"type": "virtual"}, {"type": "robot", "id": n - 1}]))
    faults = []
    if draw(st.booleans()):
        faults.append({"kind": draw(st.sampled_from(["fail", "vanish", "motor_weak",
                                                     "lidar_off"])),
                       "robot": draw(st.integers(0, n - 1)),
                       "step": draw(st.integers(0, STEPS))})
    return {
        "name": "prop",
        "seed": draw(st.integers(0, 2**32)),
        "dt": draw(st.floats(0.02, 0.2)),
        "max_steps": STEPS,
        "arena": {"size": [w, h], "walls": True},
        "robots": {
            "count": n,
            "formation": {"type": "grid", "center": [cx, cy], "spacing": spacing},
            "radius": r,
            "mass": draw(st.floats(0.1, 10)),
            "max_speed": draw(st.floats(0.1, 3)),
            "max_force": draw(st.floats(0.5, 100)),
            "friction": draw(st.floats(0, 1)),
            "elasticity": draw(st.floats(0, 1)),
            "lidar": {"rays": draw(st.integers(1, 24)), "range": draw(st.floats(0.05, 1)),
                      "noise": draw(st.sampled_from([0.0, 0.01])),
                      "dropout": draw(st.sampled_from([0.0, 0.2]))},
        },
        "obstacles": obstacles,
        "target": {"center": target, "radius": draw(st.floats(0.1, 1.0)),
                   "on_arrival": draw(st.sampled_from(["remove", "stop", "continue"]))},
        "leader": leader,
        "behaviors": {
            "avoid_collision": {"weight": draw(st.floats(0, 10)), "gain": draw(st.floats(0, 1)),
                                "mode": draw(st.sampled_from(["perpendicular", "repulsive"]))},
            "move_to_goal": {"weight": draw(st.floats(0, 10)), "speed": draw(st.floats(0, 3))},
            "keep_distance": {"weight": draw(st.floats(0, 10)), "gain": draw(st.floats(0, 2))},
        },
        "collisions": {"crash_speed": draw(st.sampled_from([None, 0.5, 2.0]))},
        "communication": draw(st.sampled_from([{}, {"range": 0.5, "loss": 0.3}])),
        "faults": faults,
    }


def worst_penetration(sim) -> float:
    """Deepest penetration of any robot in the world into any non-robot shape
    (obstacles, walls, arena border), m; 0 when none touches."""
    w = sim.world
    r = w.radius
    worst = 0.0
    robot_shapes = set(w.shapes)
    for i in np.flatnonzero(w.in_world):
        p = w.bodies[i].position
        for hit in w.space.point_query(p, r, _ALL):
            if hit.shape not in robot_shapes:
                worst = max(worst, r - hit.distance)
    return worst


import pymunk  # noqa: E402

_ALL = pymunk.ShapeFilter()


def check_run(data):
    try:
        sc = scenario_from_data(data)
        sim = Simulation(sc)
    except ScenarioError:
        return None  # e.g. a fault on a robot id the draw did not leave; not a physics case
    w, h = sc.arena.size
    r = sc.robots.radius
    tol = TOLERANCE * r
    while sim.step():
        pos = sim.world.positions()
        inside = pos[sim.world.in_world]
        assert np.all(np.isfinite(inside)), "non-finite position"
        assert np.all(np.isfinite(sim.world.velocities())), "non-finite velocity"
        assert np.all(np.isfinite(sim.command)), "non-finite command"
        assert np.all(inside - r >= -tol) and np.all(inside[:, 0] + r <= w + tol) \
            and np.all(inside[:, 1] + r <= h + tol), "robot outside the arena"
        depth = worst_penetration(sim)
        assert depth <= tol, f"robot {depth / r:.0%} of its radius inside a shape"
    report = build_report(sim)
    rb = report["robots"]
    status = sim.status
    if sc.target.on_arrival == "continue":
        # arrivals stay in the swarm (and may crash or fail later)
        assert rb["active"] + rb["crashed"] + rb["failed"] == sc.robots.count
        assert not np.any(status == Status.ARRIVED)
    else:
        assert rb["active"] + rb["arrived"] + rb["crashed"] + rb["failed"] == sc.robots.count
        assert np.array_equal(status == Status.ARRIVED, sim.arrival_step >= 0)
    gone = ~sim.world.in_world
    vanished = {f["robot"] for f in report["faults"] if f["kind"] == "vanish"}
    removed = set(np.flatnonzero(status == Status.ARRIVED)) if \
        sc.target.on_arrival == "remove" else set()
    assert set(np.flatnonzero(gone)) == vanished | removed
    return sc, report


@pytest.mark.slow
@settings(max_examples=EXAMPLES)
@given(scenarios())
def test_random_scenarios_keep_the_physics_sound(data):
    out = check_run(data)
    if out is None:
        return
    sc, report = out
    again = build_report(Simulation(sc).run())
    assert deterministic_part(again) == deterministic_part(report)


@pytest.mark.slow
@settings(max_examples=max(5, EXAMPLES // 2))
@given(scenarios(dense=True))
def test_dense_crowds_pushed_into_a_corner_stay_out_of_the_walls(data):
    check_run(data)
