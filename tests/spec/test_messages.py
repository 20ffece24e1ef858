"""Errors in the project's voice: no pydantic phrasing reaches a user, mistyped names
get a "did you mean", a wall given motion is told walls cannot move."""

import pytest

from swarmphys import ScenarioError, load_scenario

PYDANTIC = ("Input should", "Input tag", "instance of", "Field required", "validation error",
            "Unable to extract tag", "List should have", "Value error")


def message(*overrides: str) -> str:
    with pytest.raises(ScenarioError) as info:
        load_scenario("square9", list(overrides))
    return str(info.value)


@pytest.mark.parametrize(("override", "expected"), [
    ("robots.drive={type: unicyle}", "robots.drive: unknown type 'unicyle'; did you mean "
     "'unicycle'? expected one of: 'holonomic', 'unicycle', 'differential'"),
    ("target=5", "target: expected a mapping (key: value, ...); found 5"),
    ("robots.lidar=3", "robots.lidar: expected a mapping (key: value, ...); found 3"),
    ("behaviors.avoid_colision={weight: 1}", "behaviors.avoid_colision: unknown behavior "
     "'avoid_colision'; did you mean 'avoid_collision'? registered: avoid_collision, "
     "keep_distance, move_to_goal"),
    ("obstacles=[{type: wall, points: [[1, 1], [2, 2]], motion: {angular_velocity: 1}}]",
     "obstacles.0.motion: walls cannot move: a wall is static; give the motion to a circle, "
     "box or polygon obstacle"),
    ("obstacles=[{type: wall, points: [[1, 1], [2, 2]], pushable: {mass: 1}}]",
     "obstacles.0.pushable: walls cannot be pushed"),
    ("robots.formation={type: gird}", "unknown type 'gird'; did you mean 'grid'?"),
    ("robots.formation={spacing: 1}", "robots.formation: needs a 'type' key"),
    ("robots.count=abc", "robots.count: expected an integer; found 'abc'"),
    ("max_steps=1.5", "max_steps: expected an integer; found 1.5"),
    ("robots.count=-1", "robots.count: expected a number greater than or equal to 1; found -1"),
    ("target.on_arrival=remve", "target.on_arrival: found 'remve'; did you mean 'remove'? "
     "expected 'remove', 'stop' or 'continue'"),
    ("robots.formation={type: explicit, positions: []}",
     "robots.formation.positions: expected at least 1 item, found 0"),
    ("arena.size=[1]", "arena.size.1: required key missing"),
    ("name=5", "name: expected text; found 5"),
])
def test_messages_say_what_was_expected_in_our_words(override, expected):
    text = message(override)
    assert text.startswith(f"--set {override}: ")
    assert expected in text
    assert not any(p in text for p in PYDANTIC), text


def test_a_behavior_far_from_any_gets_the_list_only():
    text = message("behaviors.zzz={weight: 1}")
    assert "did you mean" not in text and "registered: avoid_collision" in text


def test_a_bad_file_is_voiced_with_its_line(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("name: s\nrobots:\n  count: 2\n  drive: {type: unicyle}\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert str(info.value).startswith(f"{path}:4: robots.drive: unknown type 'unicyle'; "
                                      "did you mean 'unicycle'?")
