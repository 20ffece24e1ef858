"""Random sequences of public World and Simulation calls (issue 23): whatever the
values (NaN, inf, negative, huge, wrong shapes and types, indices out of range), the
process never aborts in Chipmunk or writes past an array, and every error is a
SwarmphysError. Runs in this process: an abort would kill the test run itself."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmphys import Simulation, load_scenario
from swarmphys.core.physics.world import build_world
from swarmphys.errors import SwarmphysError
from swarmphys.spec.seeding import generator

SCENARIOS = {
    "open": load_scenario("square9", ["max_steps=25", "stall.steps=10"]),
    "walled": load_scenario("square9", ["max_steps=25", "arena.walls=true"]),
    "kinematic": load_scenario("paper/square9_kinematic", ["max_steps=25"]),
    "unicycle": load_scenario("paper/square9_unicycle", ["max_steps=25"]),
}

numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1.0, 3.5, -1.0, 1e9, 2e9, -1e300, math.nan, math.inf]),
    st.integers(-20, 20), st.booleans(), st.none(), st.text(max_size=3),
    st.just(1 + 2j))
indices = st.one_of(st.integers(-12, 12), st.sampled_from([99, -99, 2**70]),
                    st.floats(allow_nan=True), st.booleans(), st.none(),
                    st.just(np.int64(3)), st.just(np.array([0, 1])), st.text(max_size=2))
points = st.one_of(
    st.tuples(st.floats(0.2, 7.8), st.floats(0.2, 5.8)),          # inside the arena
    st.tuples(numbers, numbers),
    st.lists(numbers, max_size=4), numbers,
    st.builds(lambda a: np.full(a, 1.0), st.sampled_from([(2,), (3,), (1, 2), (2, 2)])))
arrays = st.one_of(
    st.builds(lambda x, y: np.column_stack([np.full(9, x), np.linspace(0.3, 5.7, 9)]),
              st.floats(allow_nan=True, allow_infinity=True), st.just(0)),
    st.builds(np.zeros, st.sampled_from([(9, 2), (8, 2), (10, 2), (9, 3), (18,), (0, 2)])),
    points)

calls = st.one_of(
    st.tuples(st.just("add"), points),
    st.tuples(st.just("remove"), indices),
    st.tuples(st.just("stop_actuating"), indices),
    st.tuples(st.just("teleport"), indices, points),
    st.tuples(st.just("respawn"), indices, points),
    st.tuples(st.just("revive"), indices, points),
    st.tuples(st.just("set_max_force"), indices, numbers),
    st.tuples(st.just("reset_world"), arrays),
    st.tuples(st.just("set_targets"), st.one_of(indices, st.just(np.arange(9))), arrays),
    st.tuples(st.just("world_step"), numbers, numbers),
    st.tuples(st.just("step")), st.tuples(st.just("begin_step")),
    st.tuples(st.just("run")),
    st.tuples(st.just("reset"), st.one_of(st.none(), st.integers(0, 5), numbers)),
)


def apply(sim: Simulation, own, call) -> None:
    """One call; ``own`` is a world of its own (add and remove allowed)."""
    name, *args = call
    w = sim.world
    if name in ("add", "remove"):
        getattr(w, name)(*args)          # refused: the Simulation's world
        getattr(own, name)(*args)
    elif name in ("stop_actuating", "teleport", "respawn", "set_max_force"):
        target = own if len(args) and isinstance(args[0], int) and args[0] % 2 else w
        getattr(target, name)(*args)
    elif name == "reset_world":
        w.reset(*args)
    elif name == "set_targets":
        w.set_targets(*args)
    elif name == "world_step":
        own.step(*args)
    elif name == "revive":
        sim.revive(*args)
    elif name == "reset":
        sim.reset(*args)
    else:
        getattr(sim, name)()


@pytest.mark.slow
@settings(max_examples=60)
@given(which=st.sampled_from(sorted(SCENARIOS)), sequence=st.lists(calls, max_size=14))
def test_random_api_calls_never_abort_and_raise_only_swarmphys_errors(which, sequence):
    sc = SCENARIOS[which]
    sim = Simulation(sc)
    own = build_world(sc, generator(sc.seed, "formation"))
    for call in sequence:
        try:
            apply(sim, own, call)
        except SwarmphysError:
            pass
        # the simulation's arrays and its world agree after every call
        assert sim.world.count == len(sim.status) == len(sim.arrival_step)
        assert own.count == len(own.in_world) == len(own.joints)
    try:                                 # what is left still runs, or says why not
        sim.run()
        own.step(sc.dt, 2)
    except SwarmphysError:
        pass
    assert sim.world.count == len(sim.status)


@pytest.mark.parametrize("call", [("set_max_force", 0, math.nan), ("set_max_force", 0, -1.0),
                                  ("add", (math.nan, 0.0)), ("remove", -1),
                                  ("world_step", math.nan, 2),
                                  ("set_targets", np.arange(9), np.zeros((2, 2)))],
                         ids=repr)
def test_the_calls_that_aborted_or_misbehaved_are_swarmphys_errors(call):
    """Each of these aborted the process (``maxForce must be positive``), read past an
    array (set_targets with fewer velocities than robots) or did something silently
    (``remove(-1)`` took out robot 8)."""
    sc = SCENARIOS["open"]
    sim = Simulation(sc)
    own = build_world(sc, generator(sc.seed, "formation"))
    with pytest.raises(SwarmphysError):
        apply(sim, own, call)
    assert own.in_world.all() and own.count == 9


def test_a_kinematic_world_checks_its_step_arguments_too():
    """Found by the property test: ``KinematicWorld.step(None, 0.0)`` was a TypeError."""
    from swarmphys.errors import ArgumentError

    sim = Simulation(load_scenario("paper/square9_kinematic"))
    with pytest.raises(ArgumentError, match="expected a finite substep"):
        sim.world.step(None, 0.0)
