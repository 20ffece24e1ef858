"""The substep rules (swarmphys/core/physics/substeps.py), each against numbers worked out by
hand: the ``speed`` rule, the fastest speed it is fed, the ``closing`` rule's formula
and the kinematic contacts' detection rule."""

import numpy as np

from swarmphys.core.physics.substeps import (
    MAX_SUBSTEPS,
    closing_rule,
    detection_rule,
    speed_bound,
    speed_rule,
)
from swarmphys.spec.loading import scenario_from_data


def test_the_speed_rule_is_the_scenarios_and_the_documented_formula():
    # ceil(2 v dt / (max_overlap r)) = 2 · v · 0.1 s / (0.1 · 0.1 m), at least physics.substeps
    sc = scenario_from_data({"physics": {"substeps": 4}})
    assert [speed_rule(sc, v) for v in (None, 0.5, 0.25, 0.1, 0.0)] == [20, 10, 5, 4, 4]
    assert [sc.substeps(v) for v in (None, 0.5, 0.25, 0.1, 0.0)] == [20, 10, 5, 4, 4]
    assert speed_rule(sc, 1e6) == speed_rule(sc, float("inf")) == MAX_SUBSTEPS == 1000
    assert speed_rule(sc, float("nan")) == MAX_SUBSTEPS


def test_the_speed_bound_is_the_fastest_speed_had_or_commanded():
    velocities = np.array([[3.0, 4.0], [0.0, 1.0]])            # 5 m/s and 1 m/s
    assert speed_bound(velocities, np.array([[0.0, 6.0]])) == 6.0
    assert speed_bound(velocities, np.array([[0.6, 0.8]])) == 5.0
    assert speed_bound(np.zeros((0, 2)), np.zeros((0, 2))) == 0.0


def test_the_closing_rule_is_the_documented_formula():
    # ceil(A dt / (max_overlap r)), at least the minimum and SPEC §1.5's 2 V dt / r
    assert closing_rule(2.0, 1.0, 0.1, 0.1, 0.1, 4) == 20      # the speed rule's head-on
    assert closing_rule(0.7, 1.0, 0.1, 0.1, 0.1, 4) == 7
    assert closing_rule(0.0, 1.0, 0.1, 0.1, 0.1, 1) == 2       # r/2 per substep at 1 m/s
    assert closing_rule(0.0, 20.0, 0.1, 0.1, 0.1, 4) == 40
    assert closing_rule(0.0, 0.0, 0.1, 0.1, 0.1, 4) == 4
    assert closing_rule(1e9, 1.0, 0.1, 0.1, 0.1, 4) == 1000    # MAX_SUBSTEPS


def test_the_detection_rule_moves_no_robot_more_than_half_a_radius():
    # max(1, ceil(2 v dt / r)) with dt = 0.1 s, r = 0.1 m: 2 v substeps
    assert detection_rule(0.3, 0.1, 0.1, False) == 1            # the paper's speeds: 0.6
    assert detection_rule(0.0, 0.1, 0.1, False) == 1
    assert detection_rule(1.0, 0.1, 0.1, False) == 2            # exactly 2, not 3
    assert detection_rule(1.26, 0.1, 0.1, False) == 3
    assert detection_rule(1e9, 0.1, 0.1, False) == MAX_SUBSTEPS
    assert detection_rule(1e9, 0.1, 0.1, True) == 1              # physics.detection: step
