"""Loading scenarios: every kind of bad input is a ScenarioError naming the file, the line
and the dotted key; ``--set`` overrides are applied and validated like the file.

Fuzzing the scenario loader and the ``--set`` parser.

The only acceptable outcomes are a valid :class:`Scenario` or a
:class:`ScenarioError` that names its source (file or ``--set``); never another
exception, never a blow-up: :func:`test_nasty_documents` counts the loader's work
(function calls, deterministic) on the worst documents known. Example counts
follow the hypothesis profile (``tests/conftest.py``); ``fuzz/`` holds an
atheris harness for longer campaigns."""

import gc
import sys
import textwrap
from pathlib import Path

import pydantic
import pytest
import yaml
from bad_scenarios import BAD, GOOD
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmphys import Simulation, load_scenario, scenario_from_data
from swarmphys.errors import ScenarioError
from swarmphys.spec.loading import OVERRIDE, apply_override, parse_override
from swarmphys.spec.scenario import Scenario

ROOT = Path(__file__).resolve().parents[2]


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


@pytest.mark.slow
@pytest.mark.parametrize("path", sorted((ROOT / "scenarios").glob("*.yaml")), ids=str)
def test_shipped_scenarios_load_and_build(path):
    Simulation(load_scenario(path))


# --- each kind of bad input: (edit of GOOD, key, line, words of the message) -------------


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


def test_override_copies_only_its_path_and_changes_nothing_it_was_given():
    inner = {"x": 1, "y": [1, 2]}
    data = {"a": {"b": {"c": 1}, "keep": {"k": [3]}}, "l": [inner, {"z": 0}]}
    out = apply_override(data, "l.0.y", [9])
    out = apply_override(out, "a.b.c", 2)
    assert out == {"a": {"b": {"c": 2}, "keep": {"k": [3]}},
                   "l": [{"x": 1, "y": [9]}, {"z": 0}]}
    assert data == {"a": {"b": {"c": 1}, "keep": {"k": [3]}}, "l": [inner, {"z": 0}]}
    assert inner == {"x": 1, "y": [1, 2]} and data["l"][0] is inner
    assert out["l"] is not data["l"] and out["l"][0] is not inner   # the path is new
    assert out["a"]["keep"] is data["a"]["keep"]                     # the rest is shared
    with pytest.raises(ScenarioError, match="cannot set a key inside a int"):
        apply_override(data, "a.b.c.d", 1)
    assert data["a"]["b"] == {"c": 1}


def test_override_read_once_gives_a_fresh_value_and_the_same_error_each_time():
    key, first = parse_override("behaviors.x.list=[1, {a: 2}]")
    first[1]["a"] = 99
    first.append(3)
    assert parse_override("behaviors.x.list=[1, {a: 2}]") == ("behaviors.x.list", [1, {"a": 2}])
    messages = []
    for _ in range(2):
        with pytest.raises(ScenarioError) as info:
            parse_override("name=[1,")
        messages.append((str(info.value), info.value.key))
    assert messages[0] == messages[1] and messages[0][1] == "name"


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
    with pytest.raises(pydantic.ValidationError, match="frozen_instance|frozen"):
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
    (tests/spec/test_scenario.py)."""
    from swarmphys.spec.scenario import Scenario

    assert load_scenario(write(tmp_path, "# all defaults\n{}\n")).digest() == \
        Scenario().digest()


SHIPPED = sorted((ROOT / "scenarios").rglob("*.yaml"))
TEXTS = [p.read_text() for p in SHIPPED]
EXAMPLES = settings.default.max_examples

NASTY = ["", "~", "null", "-1", "0", "1e400", "-.inf", ".nan", "99999999999999999999999",
         "[]", "{}", "[[[[[]]]]]", "{a: 1}", "'x'", "!!binary aGVsbG8=", "2001-12-14",
         "!!python/object:os.system ls", "&a [1, *a]", "*nope", "yes", "0x1F", "0o17",
         "1_000", "[1, 2, 3]", "[1.0, 2.0]", "{type: circle}", "'\\x00'", "\t", "- - -",
         "? a", "'", '"', "{", "[", "%YAML 1.1", "---\n---", "...", "a: b: c", "\ufeff",
         "!!set {a, b}", "!!omap [a: 1]", "<<: {a: 1}", "&x 1", "1.5e-320", "-0.0"]


def outcome(path, overrides=(), seed=None):
    """Load; the result is a Scenario or a ScenarioError that says where."""
    try:
        sc = load_scenario(path, list(overrides), seed)
    except ScenarioError as e:
        assert e.file is not None, e
        assert e.message
        assert str(e).startswith(e.file)
        if e.file == str(path):
            assert e.line is None or 1 <= e.line
        return e
    assert isinstance(sc, Scenario)
    return sc


def write_bytes(tmp_path_factory, data: bytes) -> Path:
    p = tmp_path_factory.mktemp("fuzz") / "s.yaml"
    p.write_bytes(data)
    return p


@pytest.mark.slow
@settings(max_examples=3 * EXAMPLES)
@given(st.binary(max_size=2000))
def test_arbitrary_bytes(tmp_path_factory, data):
    outcome(write_bytes(tmp_path_factory, data))


@pytest.mark.slow
@settings(max_examples=3 * EXAMPLES)
@given(st.text(max_size=2000))
def test_arbitrary_text(tmp_path_factory, text):
    outcome(write_bytes(tmp_path_factory, text.encode("utf-8", "surrogatepass")))


@st.composite
def mutated(draw):
    text = draw(st.sampled_from(TEXTS))
    lines = text.splitlines(keepends=True)
    for _ in range(draw(st.integers(1, 6))):
        op = draw(st.sampled_from(["delete", "insert", "replace", "dup", "swap", "indent",
                                   "value"]))
        if not lines:
            lines = ["\n"]
        i = draw(st.integers(0, len(lines) - 1))
        if op == "delete":
            del lines[i]
        elif op == "insert":
            lines.insert(i, draw(st.sampled_from(NASTY + [draw(st.text(max_size=40))])) + "\n")
        elif op == "replace":
            line = lines[i]
            a = draw(st.integers(0, len(line)))
            b = draw(st.integers(a, len(line)))
            lines[i] = line[:a] + draw(st.sampled_from(NASTY)) + line[b:]
        elif op == "dup":
            lines.insert(i, lines[i])
        elif op == "swap":
            j = draw(st.integers(0, len(lines) - 1))
            lines[i], lines[j] = lines[j], lines[i]
        elif op == "indent":
            lines[i] = " " * draw(st.integers(1, 4)) + lines[i]
        else:  # the value after a key's colon
            key, sep, _ = lines[i].partition(":")
            if sep:
                lines[i] = f"{key}: {draw(st.sampled_from(NASTY))}\n"
    return "".join(lines)


@pytest.mark.slow
@settings(max_examples=10 * EXAMPLES)
@given(mutated())
def test_mutated_shipped_scenarios(tmp_path_factory, text):
    outcome(write_bytes(tmp_path_factory, text.encode("utf-8", "surrogatepass")))


KEYS = ["seed", "dt", "max_steps", "robots.count", "robots.radius", "robots.formation",
        "robots.formation.type", "robots.formation.spacing", "robots.lidar.rays",
        "obstacles", "obstacles.0", "obstacles.0.radius", "obstacles.5.radius", "obstacles.-1",
        "target", "target.on_arrival", "leader", "leader.id", "behaviors",
        "behaviors.move_to_goal.weight", "behaviors.nope.weight", "faults", "faults.0",
        "faults.0.kind", "communication.range", "arena.size.0", "arena.size.x", "name.x",
        "physics.substeps.deeper"]


@st.composite
def overrides(draw):
    if draw(st.booleans()):
        return draw(st.text(max_size=80))
    key = draw(st.sampled_from(KEYS + [draw(st.text(max_size=20))]))
    value = draw(st.sampled_from(NASTY + [draw(st.text(max_size=30))]))
    return f"{key}={value}"


@pytest.mark.slow
@settings(max_examples=5 * EXAMPLES)
@given(st.lists(overrides(), min_size=1, max_size=3),
       st.none() | st.integers(-5, 2**70))
def test_set_overrides_and_seeds(sets, seed):
    out = outcome(ROOT / "scenarios" / "square9.yaml", sets, seed)
    if isinstance(out, ScenarioError) and out.file.startswith(OVERRIDE):
        assert out.line is None


def work(load, *args) -> tuple[object, int]:
    """What ``load(*args)`` returns (a Scenario or a ScenarioError) and the function calls,
    Python and C, it made: a measure of its work that no load on the machine changes.
    The garbage collector is off meanwhile: a collection would run the finalizers of
    earlier tests' objects (simulations, spaces) inside the count."""
    calls = 0

    def count(frame, event, arg):
        nonlocal calls
        if event in ("call", "c_call"):
            calls += 1

    was = gc.isenabled()
    gc.collect()
    gc.disable()
    sys.setprofile(count)
    try:
        out = load(*args)
    finally:
        sys.setprofile(None)
        if was:
            gc.enable()
    return out, calls


def laughs(levels: int) -> str:
    """A 'billion laughs': each level a list of ten aliases of the one before, so
    ``levels`` lines expand to 10^(levels + 1) values."""
    return "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"k{i}: &k{i} [{', '.join(['*' + ('a' if i == 0 else f'k{i - 1}')] * 10)}]\n"
        for i in range(levels))


# name → (document of size n, n, words of the refusal): each refused at n and at 2n
NASTY_FILES = {
    "laughs": (laughs, 8, "expands to more than 2,000,000 values"),
    "laughs_as_obstacles": (lambda n: laughs(n) + f"obstacles: *k{n - 1}\n", 8,
                            "expands to more than 2,000,000 values"),
    "deep_list": (lambda n: "robots: " + "[" * n + "]" * n + "\n", 500, "nest"),
    "deep_map": (lambda n: "behaviors: " + "{a: " * n + "1" + "}" * n + "\n", 500,
                 "nest"),
    "deep_block": (lambda n: "".join("  " * i + f"k{i}:\n" for i in range(n))
                   + "  " * n + "1\n", 300, "nested deeper than 32 levels"),
    "big_int": (lambda n: "seed: " + "9" * n + "\n", 5000, "digits"),
    "long_key": (lambda n: "x" * n + ": 1\n", 50_000, "YAML error"),
    "many_errors": (lambda n: "obstacles: [" + ", ".join(["1"] * n) + "]\n", 1000,
                    "more problems"),
    "many_obstacles": (lambda n: "obstacles: [" + ", ".join(["1"] * n) + "]\n", 10_001,
                       "items; at most 10,000"),
    "many_positions": (lambda n: "robots: {count: 3, formation: {type: explicit, positions: ["
                       + ", ".join(["[1, 1]"] * n) + "]}}\n", 1000,
                       "positions but count is 3"),
}
NASTY_SETS = {
    "set_deep": (lambda n: "robots.formation=" + "[" * n, 2500, "not valid YAML"),
    "set_long_key": (lambda n: "a" * n + "=1", 5000, "unknown key"),
    "set_obstacles": (lambda n: "obstacles=[" + ", ".join(["{}"] * n) + "]", 1000,
                      "expected an obstacle"),
}
CALLS_PER_BYTE = 32
"""The loader's budget: at most this many function calls per byte of the document (or
of the ``--set``), plus :data:`CALLS_FIXED`; today's worst is ~18 (a long list of
items, each validated)."""
CALLS_FIXED = 30_000


@pytest.mark.slow
@pytest.mark.parametrize("name", [*NASTY_FILES, *NASTY_SETS])
def test_nasty_documents(tmp_path, name):
    """No blow-up, counted instead of timed: each document is refused, and doubling it
    at most doubles the work (linear, not quadratic or exponential), within a fixed
    budget per byte. The aliases, depth and lengths are refused by their limits
    (MAX_VALUES, MAX_DEPTH, the list lengths) before anything expands."""
    make, n, words = {**NASTY_FILES, **NASTY_SETS}[name]
    square9 = ROOT / "scenarios" / "square9.yaml"
    outcome(square9)                              # imports and caches: not counted
    calls = []
    for size in (n, 2 * n):
        if name in NASTY_SETS:
            text = make(size)
            out, c = work(outcome, square9, [text])
            length = len(text.encode())
        else:
            p = tmp_path / f"{name}{size}.yaml"
            p.write_text(make(size), encoding="utf-8")
            out, c = work(outcome, p)
            length = p.stat().st_size
        assert isinstance(out, ScenarioError) and words in str(out), (size, out)
        assert c <= CALLS_FIXED + CALLS_PER_BYTE * length, (size, c, length)
        calls.append(c)
    assert calls[1] <= 2.1 * calls[0] + 1000, calls


@pytest.mark.parametrize("text, words", [
    ("name: !!python/object/apply:os.system ['true']\n", "object tags are refused"),
    ("name: a\x00b\n", "unacceptable character"),
])
def test_tags_and_nul_are_refused(tmp_path, text, words):
    p = tmp_path / "s.yaml"
    p.write_text(text, encoding="utf-8")
    out = outcome(p)
    assert isinstance(out, ScenarioError) and words in out.message, out


def test_a_byte_order_mark_is_read_past(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text("\ufeffname: x\n", encoding="utf-8")
    assert outcome(p).name == "x"


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_every_shipped_scenario_loads(path):
    assert isinstance(outcome(path), Scenario)


# --- merge keys, non-string keys, errors a --set causes -------------------------------

MERGED = """\
name: merged
arena: {size: [8.0, 6.0], walls: false}
robots: {count: 2, formation: {type: line, start: [1.0, 1.0], end: [1.0, 2.0]}}
target: {center: [7.0, 3.0], radius: 0.3}
obstacles:
  - &wall {type: box, center: [4.0, 1.0], size: [0.2, 1.0]}
  - <<: *wall
    center: [4.0, 4.0]
  - <<: [*wall, {size: [0.5, 0.5], angle: 0.3}]
    center: [5.0, 3.0]
"""


def test_merge_keys_merge_as_yaml_says(tmp_path):
    """An explicit key wins over a merged one; of merged mappings, the first wins."""
    sc = outcome(write(tmp_path, MERGED))
    assert isinstance(sc, Scenario), sc
    assert [(o.center, o.size, o.angle) for o in sc.obstacles] == [
        ((4.0, 1.0), (0.2, 1.0), 0.0), ((4.0, 4.0), (0.2, 1.0), 0.0),
        ((5.0, 3.0), (0.2, 1.0), 0.3)]
    assert yaml.safe_load(MERGED)["obstacles"][2] == {
        "type": "box", "center": [5.0, 3.0], "size": [0.2, 1.0], "angle": 0.3}
    spelled = MERGED.replace("  - <<: *wall\n    center: [4.0, 4.0]",
                             "  - {type: box, center: [4.0, 4.0], size: [0.2, 1.0]}")
    spelled = spelled.replace("  - <<: [*wall, {size: [0.5, 0.5], angle: 0.3}]\n    "
                              "center: [5.0, 3.0]",
                              "  - {type: box, center: [5.0, 3.0], size: [0.2, 1.0], "
                              "angle: 0.3}")
    assert "<<" not in spelled
    assert load_scenario(write(tmp_path, spelled)).digest() == sc.digest()


def test_a_key_given_twice_beside_a_merge_is_still_a_duplicate(tmp_path):
    text = MERGED.replace("    center: [4.0, 4.0]",
                          "    center: [4.0, 4.0]\n    center: [3.0, 4.0]")
    out = outcome(write(tmp_path, text))
    assert isinstance(out, ScenarioError) and out.line == 9, out
    assert "duplicate key 'center'" in out.message


def test_a_bad_merged_value_is_blamed_on_its_line(tmp_path):
    out = outcome(write(tmp_path, MERGED.replace("size: [0.2, 1.0]", "size: [0.2, -1.0]")))
    assert isinstance(out, ScenarioError) and out.key == "obstacles.0.size.1", out
    assert out.line == 6


@pytest.mark.parametrize("key, kind", [("~", "null (~)"), ("1", "the integer 1"),
                                       ("1.5", "the number 1.5"), ("yes", "the boolean True")])
def test_a_key_that_is_not_a_string_names_its_line(tmp_path, key, kind):
    out = outcome(write(tmp_path, f"name: t\nrobots:\n  count: 2\n  {key}: 2\n"))
    assert isinstance(out, ScenarioError) and out.line == 4, out
    assert f"a key must be a string (a name), found {kind}" in out.message
    assert str(out).startswith(f"{tmp_path / 's.yaml'}:4: ")


def test_a_non_string_key_from_python_names_its_section():
    with pytest.raises(ScenarioError) as info:
        scenario_from_data({"name": "t", "robots": {None: 2}})
    assert str(info.value) == "<scenario>: robots: a key must be a string (a name), found null (~)"
    with pytest.raises(ScenarioError) as info:
        scenario_from_data({"name": "t", 1: 2})
    assert str(info.value) == "<scenario>: a key must be a string (a name), found the integer 1"


SPACING = "robots.formation.spacing=0.01"


def test_a_world_error_a_set_causes_names_the_set(cli, tmp_path):
    for argv in (["validate", "square9"], ["run", "square9", "--headless", "--quiet"]):
        code, _, err = cli(*argv, "--set", SPACING)
        assert code == 2 and "Traceback" not in err
        assert err.startswith(f"error: --set {SPACING}: robots.formation: robots 0 and 1 "
                              "overlap"), err
    code, _, err = cli("validate", "square9", "--set", "robots.formation.spacing=0.4")
    assert code == 0, err


def test_a_world_error_a_set_or_param_causes_names_it_in_sweep(cli, tmp_path):
    code, _, err = cli("sweep", "square9", "--set", SPACING, "--param",
                       "behaviors.move_to_goal.weight=0.1,0.2", "--out", tmp_path / "a")
    assert code == 2 and err.startswith(f"error: --set {SPACING}: robots.formation: "), err
    code, _, err = cli("sweep", "square9", "--param", "robots.formation.spacing=0.01,0.5",
                       "--out", tmp_path / "b")
    assert code == 2, err
    assert err.startswith("error: --param robots.formation.spacing (value 0.01): "
                          "robots.formation: "), err
    path = tmp_path / "s.yaml"
    path.write_text(GOOD.replace("end: [1.5, 1.0]", "end: [1.1, 1.0]"))
    code, _, err = cli("sweep", path, "--param", "behaviors.move_to_goal.weight=0.1,0.2",
                       "--out", tmp_path / "c")
    assert code == 2 and err.startswith(f"error: {path}:"), err   # the file's own fault


def test_portable_makes_each_relative_map_absolute_against_the_folder(tmp_path):
    """What a worker with no file needs: the data's and the ``--set`` texts' relative
    ``arena.map`` joined to the scenario's folder as validation with ``base`` joins it;
    absolute maps, other keys, malformed texts and data from no file unchanged."""
    from swarmphys.spec.loading import parse_override, portable

    folder = str(tmp_path / "scen")
    data = {"arena": {"map": "maps/a.png", "resolution": 0.05}, "seed": 1}
    texts = ["arena.map=../b.png", "arena={map: c.png, resolution: 0.1}",
             "arena.map=/abs/d.png", "seed=3", "not an override"]
    got, out = portable(data, texts, folder)
    assert got == {"arena": {"map": f"{folder}/maps/a.png", "resolution": 0.05}, "seed": 1}
    assert data["arena"]["map"] == "maps/a.png"   # the caller's data is not changed
    assert parse_override(out[0]) == ("arena.map", str(tmp_path / "b.png"))
    assert parse_override(out[1]) == ("arena", {"map": f"{folder}/c.png", "resolution": 0.1})
    assert out[2:] == tuple(texts[2:])
    assert portable(data, texts, None) == (data, tuple(texts))
