"""The compiled run's inputs built from a scenario alone (swarmphys.core.paths.run_inputs,
``whole_run.inputs_of``) are ``whole_run.Inputs(Simulation(sc))``, argument by argument
and bit for bit, and a batch builds no Simulation for its runs inside the model."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from test_whole_run import BOX_WORLDS, CELLS, R, base, box_world, scenarios

from swarmphys import Simulation, load_scenario, run_batch
from swarmphys.core import simulation
from swarmphys.core.paths import whole_run
from swarmphys.errors import ScenarioError
from swarmphys.output.report import TIMING_FIELDS, build_report
from swarmphys.spec.loading import scenario_from_data

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("golden", ROOT / "scripts" / "golden.py")
golden = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(golden)


def same_bits(a, b) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()
    return type(a) is type(b) and (a == b or (a != a and b != b))


def _same_as_built(sim, inputs) -> bool:
    """``inputs``' arguments are ``Inputs(sim, inside=True)``'s, bit for bit."""
    built = whole_run.Inputs(sim, inside=True).args
    return len(inputs.args) == len(built) and all(
        same_bits(a, b) for a, b in zip(inputs.args, built))


def assert_same_inputs(sc) -> bool:
    """inputs_of(sc) is the Simulation's Inputs, or None; True when it was built."""
    try:
        sim = Simulation(sc)
    except ScenarioError as e:
        with pytest.raises(ScenarioError) as got:
            if whole_run.inputs_of(sc) is None:
                raise e   # left to the Simulation, which raises it
        assert str(got.value) == str(e)
        return False
    mine = whole_run.inputs_of(sc)
    if sim._whole_refusal is not None:
        assert mine is None
        return False
    if mine is None:
        return False
    theirs = whole_run.Inputs(sim)
    assert len(mine.args) == len(theirs.args)
    for k, (a, b) in enumerate(zip(mine.args, theirs.args)):
        assert same_bits(a, b), f"argument {k}: {a!r} != {b!r}"
    assert [str(e) for e in mine.entities] == [str(e) for e in theirs.entities]
    return True


COMPILED = sorted(c for c, (path, sets) in golden.KINEMATIC_CASES.items()
                  if Simulation(load_scenario(ROOT / path, sets))._whole_refusal is None)


@pytest.mark.parametrize("case", sorted(golden.KINEMATIC_CASES))
def test_the_kinematic_goldens(case):
    path, sets = golden.KINEMATIC_CASES[case]
    built = assert_same_inputs(load_scenario(ROOT / path, sets))
    assert built == (case in COMPILED)   # every in-model golden takes the scenario's way


@pytest.mark.parametrize("name", ["paper/calibrated_kinematic", "paper/square9_kinematic"])
@pytest.mark.parametrize(("w1", "w2"), CELLS)
def test_the_paper_cells(name, w1, w2):
    for seed in (1, 2, 3):
        sc = load_scenario(name, [f"behaviors.avoid_collision.weight={w1}",
                                  f"behaviors.move_to_goal.weight={w2}"], seed=seed)
        assert assert_same_inputs(sc)


@pytest.mark.slow
@settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck))
@given(scenarios())
def test_random_scenarios(data):
    """Inside the model or not, started nearly touching, grazing, at corners: the same
    inputs, the same refusal and the same start errors."""
    sc = scenario_from_data(data)
    event("built from the scenario" if assert_same_inputs(sc) else "left to the Simulation")


def test_a_start_only_pymunk_can_judge_is_left_to_the_simulation():
    """A robot 1e-8 m clear of an obstacle passes the world's check (1e-9), one 1e-8 m
    into it does not: both within CLEARANCE, so the Simulation decides."""
    clear = scenario_from_data(base(obstacles=[
        {"type": "circle", "center": [0.5, 1.0], "radius": 0.4 - 1e-8}]))
    assert whole_run.inputs_of(clear) is None
    assert Simulation(clear)._whole_refusal is None
    into = scenario_from_data(base(obstacles=[
        {"type": "circle", "center": [0.5, 1.0], "radius": 0.4 + 1e-8}]))
    assert whole_run.inputs_of(into) is None
    with pytest.raises(ScenarioError, match="overlaps an obstacle"):
        Simulation(into)
    with pytest.raises(ScenarioError, match="overlaps an obstacle"):
        run_batch([clear, into])


@pytest.mark.parametrize("case", sorted(BOX_WORLDS))
def test_box_and_polygon_worlds(case):
    """A box (faces, grazes, corners, rotated) or a polygon: the polygon rows of the
    contacts and of the lidar made without a world, as the world's pymunk shapes give
    them; with the robots spread so that several see and touch it."""
    data = box_world(BOX_WORLDS[case])
    assert assert_same_inputs(scenario_from_data(data))
    crowd = base(obstacles=[BOX_WORLDS[case], {"type": "circle", "center": [3.0, 0.6],
                                               "radius": 0.2}])
    assert assert_same_inputs(scenario_from_data(crowd))


def test_a_start_touching_or_inside_a_box_is_left_to_the_simulation():
    """Within CLEARANCE of a box's face, or a centre inside a polygon: the Simulation
    decides (and its world refuses the overlap); clear of it, the scenario's way."""
    def at(y: float, obstacle: dict):
        data = box_world(obstacle)
        data["robots"]["formation"]["positions"] = [[2.0, y]]
        return scenario_from_data(data)

    box = {"type": "box", "center": [2.0, 1.0], "size": [0.4, 0.6]}   # top face at y = 1.3
    assert whole_run.inputs_of(at(1.3 + R + 1e-8, box)) is None
    assert Simulation(at(1.3 + R + 1e-8, box))._whole_refusal is None
    assert assert_same_inputs(at(1.3 + R + 1e-3, box))
    inside = at(1.6, BOX_WORLDS["polygon"])
    assert whole_run.inputs_of(inside) is None
    with pytest.raises(ScenarioError, match="overlaps an obstacle"):
        Simulation(inside)


def test_a_wall_at_minus_zero_gets_pymunks_own_normal_after_one_at_zero():
    """The segment normals are made once per segment; 0.0 and -0.0 are one key of a
    float tuple, but pymunk gives the wall (0, 0) → (0, 1) the normal (1, -0) and the
    wall (0, 0) → (-0, 1) the normal (1, 0): the second, built after the first, must not
    get the first's."""
    import pymunk

    def wall(x: float):
        return scenario_from_data(base(arena={"size": [4.0, 3.0], "walls": False}, obstacles=[
            {"type": "wall", "points": [[0.0, 0.0], [x, 1.0]], "thickness": 0.02}]))

    ends = [tuple(pymunk.Segment(None, (0.0, 0.0), (x, 1.0), 0.01).normal) for x in (0.0, -0.0)]
    assert [bool(np.signbit(n[1])) for n in ends] == [True, False]
    for x, end in zip((0.0, -0.0), ends):   # a dict would make them one key, too
        sc = wall(x)
        assert np.signbit(sc.obstacles[0].points[1][0]) == np.signbit(x)
        assert assert_same_inputs(sc)
        normal = whole_run.inputs_of(sc).contact_segments[0, 4:6]
        assert same_bits(normal, np.array(end))


def test_overlapping_robots_are_the_simulations_error():
    data = base()
    data["robots"]["formation"]["positions"][1] = [0.6, 0.5]
    sc = scenario_from_data(data)
    with pytest.raises(ScenarioError) as theirs:
        Simulation(sc)
    with pytest.raises(ScenarioError) as mine:
        whole_run.inputs_of(sc)
    assert str(mine.value) == str(theirs.value)


def batches():
    paper = [load_scenario("paper/calibrated_kinematic",
                           ["behaviors.avoid_collision.weight=1.0", "max_steps=200"], seed=s)
             for s in (1, 2)] + [load_scenario("square9", ["max_steps=20"])]
    boxes = [scenario_from_data(box_world(BOX_WORLDS[c])) for c in ("rotated", "polygon")]
    return {"paper": (paper, ["square9"], ["compiled", "compiled", "small"]),
            "boxes": (boxes, [], ["compiled", "compiled"])}


@pytest.mark.parametrize("batch", ["paper", "boxes"])
def test_a_batch_builds_no_simulation_for_its_runs_in_the_model(monkeypatch, batch):
    """Only the rigid run outside the model builds its Simulation; a box world too
    goes the scenario's way."""
    runs, simulated, paths = batches()[batch]
    want = [build_report(Simulation(sc).run()) for sc in runs]
    built = []
    start = simulation.Simulation._start
    monkeypatch.setattr(simulation.Simulation, "_start",
                        lambda self: (built.append(self.scenario.name), start(self))[1])
    got = run_batch(runs)
    assert built == simulated
    assert [{k: v for k, v in r.items() if k not in TIMING_FIELDS} for r in got] == \
        [{k: v for k, v in r.items() if k not in TIMING_FIELDS} for r in want]
    assert [r["step_path"] for r in got] == paths


def test_the_static_rows_are_built_once_per_world_and_again_when_its_shapes_change():
    """``StaticRows.of`` keeps a world's rows (the Simulation builds them with the world),
    and builds them again when a shape is taken from or added to the world's lists."""
    sim = Simulation(load_scenario("paper/square9_kinematic", ["max_steps=20"]))
    world = sim.world
    rows = whole_run.StaticRows.of(world)
    assert whole_run.StaticRows.of(world) is rows
    assert whole_run.Inputs(sim).contact_circles is rows.contact_circles
    (circle,) = [s for g in world.obstacle_shapes for s in g]
    assert rows.contact_circles.tolist() == [[*circle.offset, circle.radius, 0.0, 1.0]]
    assert rows.circles.tolist() == [[*circle.offset, circle.radius]]
    group = world.obstacle_shapes[0]
    world.obstacle_shapes[0] = []   # the obstacle gone: no circle to touch or to see
    bare = whole_run.Inputs(sim)
    assert bare.contact_circles.shape == (0, 5) and bare.circles.shape == (0, 3)
    assert bare.entities == []
    world.obstacle_shapes[0] = group   # back: the rows of the world as built
    again = whole_run.Inputs(sim)
    assert again.contact_circles.tolist() == rows.contact_circles.tolist()
    assert [str(e) for e in again.entities] == [str(e) for e in rows.entities]


def test_the_inputs_kept_with_the_simulation_are_its_inputs_until_a_source_changes():
    """``Inputs.at_start`` (what ``run()`` reads) gives ``Inputs(sim, inside=True)``'s
    arguments bit for bit from the inputs made with the Simulation, and builds them again
    when a source is replaced or a crash threshold changes."""
    sim = Simulation(load_scenario("paper/square9_kinematic", ["max_steps=20"]))
    kept = whole_run.Inputs.at_start(sim)
    assert whole_run.Inputs.at_start(sim) is kept   # made by the constructor, reused

    assert _same_as_built(sim, kept)
    sim.collisions.crash_speed["robot_obstacle"] = 0.125
    harder = whole_run.Inputs.at_start(sim)
    assert harder is not kept and harder.crash[1] == 0.125 and _same_as_built(sim, harder)
    assert whole_run.Inputs.at_start(sim) is harder
    sim.ref_distance = sim.ref_distance * 2.0   # a part replaced: read again
    farther = whole_run.Inputs.at_start(sim)
    assert farther is not harder and _same_as_built(sim, farther)
    assert farther.ref.tolist() == sim.ref_distance.tolist()
    sim.reset(seed=7)   # a new world, and the kept inputs made with it
    assert _same_as_built(sim, whole_run.Inputs.at_start(sim))
    got, want = build_report(sim.run()), build_report(Simulation(sim.scenario).run())
    assert got["step_path"] == "compiled"
    assert {k: v for k, v in got.items() if k not in TIMING_FIELDS} == \
        {k: v for k, v in want.items() if k not in TIMING_FIELDS}


def test_the_kept_inputs_see_a_controller_term_replaced_its_clip_and_a_stall_distance():
    """What a user can change between building a Simulation and its ``run()`` besides
    whole parts: a behavior's term (its parameters are frozen, so it is replaced in
    ``controller.terms``), the controller's clip and a stall rule's distance. Each is
    read again, as ``Inputs(sim, inside=True)`` reads it."""
    import dataclasses

    from swarmphys.core.swarm.end_rules import Stall

    sim = Simulation(load_scenario("paper/square9_kinematic", ["max_steps=400"]))
    kept = whole_run.Inputs.at_start(sim)

    terms = sim.controller.terms
    k = next(i for i, t in enumerate(terms) if t[0] == "move_to_goal")
    name, fn, p, trusted = terms[k]
    faster = p.model_copy(update={"speed": p.speed * 2}) if hasattr(p, "model_copy") \
        else dataclasses.replace(p, speed=p.speed * 2)
    terms[k] = (name, fn, faster, trusted)
    got = whole_run.Inputs.at_start(sim)
    assert got is not kept and got.params[1] == p.speed * 2 and _same_as_built(sim, got)
    sim.controller.clip = "move_to_goal"
    clipped = whole_run.Inputs.at_start(sim)
    assert clipped is not got and clipped.params[-1] == k and _same_as_built(sim, clipped)
    stall = next(r for r in sim.end_rules.rules if isinstance(r, Stall))
    stall.distance *= 3
    slower = whole_run.Inputs.at_start(sim)
    assert slower is not clipped and slower.stall_distance == stall.distance
    assert _same_as_built(sim, slower) and whole_run.Inputs.at_start(sim) is slower
