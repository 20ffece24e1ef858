"""Loading scenarios: every kind of bad input is a ScenarioError naming the file, the line
and the dotted key; ``--set`` overrides are applied and validated like the file."""

import textwrap
from pathlib import Path

import pytest

from swarmphys import Simulation, load_scenario, scenario_from_data
from swarmphys.errors import ScenarioError
from swarmphys.spec.loading import apply_override, parse_override

ROOT = Path(__file__).resolve().parent.parent

GOOD = """\
name: good
arena: {size: [4.0, 2.0], walls: true}
robots:
  count: 2
  formation: {type: line, start: [1.0, 1.0], end: [1.5, 1.0]}
obstacles:
  - {type: circle, center: [3.0, 1.0], radius: 0.2}
behaviors:
  avoid_collision: {weight: 1.0, gain: 0.05}
  move_to_goal: {weight: 0.2}
max_steps: 5
"""


def write(tmp_path, text, name="s.yaml") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def error_of(tmp_path, text, overrides=(), build=False) -> ScenarioError:
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:
        sc = load_scenario(path, list(overrides))
        if build:
            Simulation(sc)
    return info.value


def test_good_file_loads_with_defaults(tmp_path):
    sc = load_scenario(write(tmp_path, GOOD))
    assert sc.name == "good" and sc.robots.count == 2
    assert sc.behaviors["move_to_goal"] == {"weight": 0.2, "speed": 1.0}
    assert sc.robots.lidar.rays == 12                       # default filled in


@pytest.mark.parametrize("path", sorted((ROOT / "scenarios").glob("*.yaml")), ids=str)
def test_shipped_scenarios_load_and_build(path):
    Simulation(load_scenario(path))


# --- each kind of bad input: (edit of GOOD, key, line, words of the message) -------------

BAD = {
    "wrong type": (("count: 2", "count: two"), "robots.count", 4, ["integer", "'two'"]),
    "unknown key": (("count: 2", "cuont: 2"), "robots.cuont", 4,
                    ["unknown key", "did you mean 'count'"]),
    "unknown top-level key": (("max_steps: 5", "max_step: 5"), "max_step", 11,
                              ["did you mean 'max_steps'"]),
    "negative count": (("count: 2", "count: -3"), "robots.count", 4,
                       ["greater than or equal to 1", "-3"]),
    "negative radius": (("radius: 0.2", "radius: -0.2"), "obstacles.0.radius", 7,
                        ["greater than 0", "-0.2"]),
    "unknown behavior": (("move_to_goal:", "move_to_gaol:"), "behaviors.move_to_gaol", 10,
                         ["unknown behavior 'move_to_gaol'", "move_to_goal"]),
    "bad behavior param": (("gain: 0.05", "gian: 0.05"), "behaviors.avoid_collision.gian",
                           9, ["did you mean 'gain'"]),
    "bad formation type": (("type: line", "type: hexagon"), "robots.formation", 5,
                           ["hexagon", "grid"]),
    "formation key of another type": (("end: [1.5, 1.0]", "spacing: 0.4"),
                                      "robots.formation.end", 5,
                                      ["Field required", "robots.formation.spacing: unknown key"]),
    "not finite": (("max_steps: 5", "dt: .nan"), "dt", 11, ["finite"]),
    "bad literal": (("behaviors:", "target: {on_arrival: vanish}\nbehaviors:"),
                    "target.on_arrival", 8, ["'remove'", "'vanish'"]),
    "leader id out of range": (("max_steps: 5", "leader: {type: robot, id: 2}"), "leader.id",
                               11, ["not a robot id"]),
    "explicit count mismatch": (
        ("formation: {type: line, start: [1.0, 1.0], end: [1.5, 1.0]}",
         "formation: {type: explicit, positions: [[1.0, 1.0], [1.5, 1.0], [2.0, 1.0]]}"),
        "robots", 3, ["3 positions but count is 2"]),
    "position with three numbers": (
        ("formation: {type: line, start: [1.0, 1.0], end: [1.5, 1.0]}",
         "formation: {type: explicit, positions: [[1.0, 1.0], [1.5, 1.0, 0.0]]}"),
        "robots.formation.positions.1", 5, ["at most 2"]),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_names_file_line_and_key(tmp_path, case):
    (old, new), key, line, words = BAD[case]
    assert old in GOOD
    e = error_of(tmp_path, GOOD.replace(old, new, 1))
    assert (e.key, e.line) == (key, line), str(e)
    assert e.file.endswith("s.yaml")
    text = str(e)
    assert text.startswith(f"{e.file}:{line}: {key}: ")
    for w in words:
        assert w in text


def test_several_problems_are_all_reported(tmp_path):
    e = error_of(tmp_path, GOOD.replace("count: 2", "count: 0").replace("max_steps: 5",
                                                                        "max_steps: x"))
    assert e.key == "max_steps" or e.key == "robots.count"
    assert ":4: robots.count:" in str(e) and ":11: max_steps:" in str(e)


@pytest.mark.parametrize("text, line, words", [
    ("name: x\nrobots: {count: 2\n", 3, ["YAML error"]),
    ("name: x\n  seed: 1\n", 2, ["YAML error"]),
    ("name: a\nseed: 1\nname: b\n", 3, ["duplicate key 'name'"]),
    ("robots:\n  count: 2\n  count: 3\n", 3, ["duplicate key 'count'"]),
    ("name: !!python/object:os.system x\n", 1, ["object tags are refused"]),
])
def test_yaml_problems_name_the_line(tmp_path, text, line, words):
    e = error_of(tmp_path, text)
    assert e.line == line, str(e)
    for w in words:
        assert w in str(e)


def test_python_object_tag_is_never_executed(tmp_path):
    marker = tmp_path / "executed"
    e = error_of(tmp_path, f'name: !!python/object/apply:os.system ["touch {marker}"]\n')
    assert "python/object/apply" in str(e) and e.line == 1
    assert not marker.exists()


def test_top_level_must_be_a_mapping(tmp_path):
    e = error_of(tmp_path, "- 1\n- 2\n")
    assert "expected a mapping" in str(e) and e.line == 1


@pytest.mark.parametrize("make, words", [
    (lambda d: d / "missing.yaml", ["missing.yaml", "file not found"]),
    (lambda d: d, ["is a directory"]),
    (lambda d: (d / "bin.yaml").write_bytes(b"name: \xff\xfe\n") and d / "bin.yaml",
     ["not UTF-8"]),
])
def test_unreadable_files(tmp_path, make, words):
    path = make(tmp_path)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    for w in words:
        assert w in str(info.value)


# --- errors found when the world is built -------------------------------------------


@pytest.mark.parametrize("old, new, words", [
    ("end: [1.5, 1.0]", "end: [1.1, 1.0]", ["robots 0 and 1 overlap", "0.1 m apart"]),
    ("start: [1.0, 1.0]", "start: [5.0, 1.0]", ["robot 0", "not inside"]),
    ("start: [1.0, 1.0]", "start: [1.0, 1.95]", ["robot 0", "not inside"]),
    ("center: [3.0, 1.0]", "center: [1.5, 1.1]", ["robot 1", "overlaps an obstacle"]),
    ("formation: {type: line, start: [1.0, 1.0], end: [1.5, 1.0]}",
     "formation: {type: random, region: [[1.0, 1.0], [1.2, 1.2]]}\n  count: 30",
     ["could not place 30 robots"]),
    ("formation: {type: line, start: [1.0, 1.0], end: [1.5, 1.0]}",
     "formation: {type: grid, center: [1.0, 1.0], spacing: 0.15}", ["overlap"]),
])
def test_formation_that_cannot_fit(tmp_path, old, new, words):
    text = GOOD.replace(old, new, 1)
    if "count: 30" in new:
        text = text.replace("  count: 2\n", "", 1)
    e = error_of(tmp_path, text, build=True)
    assert e.key == "robots.formation"
    for w in words:
        assert w in str(e)


# --- --set -----------------------------------------------------------------------------


def test_overrides_are_applied(tmp_path):
    sc = load_scenario(write(tmp_path, GOOD), [
        "behaviors.move_to_goal.weight=0.5", "obstacles.0.radius=0.3",
        "robots.lidar={rays: 8, range: 0.3}", "name=other", "target.on_arrival=stop"])
    assert sc.weights() == {"avoid_collision": 1.0, "move_to_goal": 0.5}
    assert sc.obstacles[0].radius == 0.3
    assert (sc.robots.lidar.rays, sc.robots.lidar.range) == (8, 0.3)
    assert sc.name == "other" and sc.target.on_arrival == "stop"


def test_seed_argument_overrides_the_file(tmp_path):
    assert load_scenario(write(tmp_path, GOOD), seed=42).seed == 42


@pytest.mark.parametrize("override, key, words", [
    ("robots.count=abc", "robots.count", ["integer", "'abc'"]),
    ("robots.count=0", "robots.count", ["greater than or equal to 1"]),
    ("robots.lidar.rayz=3", "robots.lidar.rayz", ["did you mean 'rays'"]),
    ("behaviors.move_to_goal.weight=-1", "behaviors.move_to_goal.weight", ["greater than"]),
    ("leader={type: robot, id: 9}", "leader.id", ["not a robot id"]),
    ("obstacles.3.radius=1", "obstacles.3", ["list index from 0 to 0"]),
    ("name.first=1", "name", ["cannot set a key inside a str"]),
])
def test_bad_override_values_name_the_override(tmp_path, override, key, words):
    e = error_of(tmp_path, GOOD, [override])
    assert e.key == key, str(e)
    assert e.file.startswith("--set")
    for w in words:
        assert w in str(e)


@pytest.mark.parametrize("override", ["robotscount", "=3", "robots..count=3", "a.=1"])
def test_bad_override_syntax(tmp_path, override):
    e = error_of(tmp_path, GOOD, [override])
    assert "expected KEY=VALUE" in str(e) and override in str(e)


def test_bad_override_yaml_value(tmp_path):
    e = error_of(tmp_path, GOOD, ["name=[1,"])
    assert e.key == "name" and "not valid YAML" in str(e)


def test_override_value_is_parsed_as_yaml():
    assert parse_override("a.b=[1, 2]") == ("a.b", [1, 2])
    assert parse_override("a= 0.5") == ("a", 0.5)
    assert parse_override("a=null") == ("a", None)
    assert parse_override("a=x=y") == ("a", "x=y")
    data = {"a": {"b": 1}, "l": [{"x": 1}]}
    assert apply_override(data, "a.c.d", 2) == {"a": {"b": 1, "c": {"d": 2}},
                                                 "l": [{"x": 1}]}
    assert apply_override(data, "l.0.x", 5)["l"] == [{"x": 5}]
    assert data == {"a": {"b": 1}, "l": [{"x": 1}]}             # the input is not changed


# --- data built in Python -----------------------------------------------------------------


def test_scenario_from_data_errors_have_keys_but_no_file():
    with pytest.raises(ScenarioError) as info:
        scenario_from_data({"robots": {"count": -1}})
    e = info.value
    assert (e.file, e.line, e.key) == (None, None, "robots.count")
    assert str(e).startswith("<scenario>: robots.count: ")


def test_scenario_is_frozen_and_hash_ignores_key_order():
    a = scenario_from_data({"seed": 1, "name": "x"})
    b = scenario_from_data({"name": "x", "seed": 1})
    assert a.digest() == b.digest()
    assert a.digest() != scenario_from_data({"name": "x", "seed": 2}).digest()
    with pytest.raises(Exception):  # noqa: B017 - pydantic's frozen-instance error
        a.seed = 3


def test_substeps_rule():
    # SPEC §1.5: 2 · v · 0.1 s / (0.1 · 0.1 m) substeps, at least physics.substeps
    sc = scenario_from_data({"physics": {"substeps": 4}})
    assert sc.substeps() == 20                      # v = max_speed = 1 m/s
    assert sc.substeps(0.5) == 10
    assert sc.substeps(0.1) == 4 and sc.substeps(0.0) == 4
    assert sc.substeps(0.25) == 5
    assert scenario_from_data({"physics": {"substeps": 50}}).substeps() == 50
    assert scenario_from_data({"robots": {"max_speed": 0.1, "radius": 0.5}}).substeps() == 4
    # physics.max_overlap: 2 · 1 m/s · 0.1 s / (0.5 · 0.1 m); 1.0 is SPEC §1.5's r/2 bound
    assert scenario_from_data({"physics": {"max_overlap": 0.5}}).substeps() == 4
    assert scenario_from_data({"physics": {"max_overlap": 0.2, "substeps": 1}}).substeps() == 10
    assert scenario_from_data({"physics": {"max_overlap": 1.0, "substeps": 1}}).substeps() == 2
    from swarmphys.spec.scenario import MAX_SUBSTEPS

    assert sc.substeps(1e6) == MAX_SUBSTEPS


def test_an_empty_mapping_is_the_default_scenario(tmp_path):
    """``{}`` says "all defaults" on purpose; an empty file is an error
    (tests/test_input_bounds.py)."""
    from swarmphys.spec.scenario import Scenario

    assert load_scenario(write(tmp_path, "# all defaults\n{}\n")).digest() == \
        Scenario().digest()
