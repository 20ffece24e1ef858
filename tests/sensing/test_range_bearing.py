"""The range-and-bearing sensor (``robots.range_bearing``) and the sensor protocol it shows:
its numbers against hand-worked layouts, its section in validation, the schema and the hash,
its fields in a behavior's observations, and its drawing."""

import math

import numpy as np
import pytest
from scenario_helpers import BASE, merge

from swarmphys import (
    ScenarioError,
    Sensor,
    SensorParams,
    Simulation,
    SimulationError,
    SwarmphysError,
    load_scenario,
    register_sensor,
    scenario_from_data,
)
from swarmphys.sensing.range_bearing import neighbours
from swarmphys.spec.behaviors import register_behavior, unregister_behavior
from swarmphys.spec.schema import scenario_json_schema
from swarmphys.spec.sensors import unregister_sensor

# four robots: 0 at the origin, 1 0.3 m east of it, 2 0.4 m north, 3 far away
POS = np.array([[1.0, 1.0], [1.3, 1.0], [1.0, 1.4], [3.0, 1.8]])


def test_hand_worked_neighbours():
    rng, bearing, ids, count = neighbours(POS, np.arange(4), np.arange(4), 0.45, 2)
    # robot 0 hears 1 (0.3 m, east: 0 rad) then 2 (0.4 m, north: π/2); 1 and 2 are
    # hypot(0.3, 0.4) = 0.5 m apart, beyond 0.45; 3 hears nobody
    assert ids.tolist() == [[1, 2], [0, -1], [0, -1], [-1, -1]]
    assert count.tolist() == [2, 1, 1, 0]
    np.testing.assert_allclose(rng[0], [0.3, 0.4], rtol=1e-12)
    np.testing.assert_allclose(bearing[0], [0.0, math.pi / 2], atol=1e-12)
    np.testing.assert_allclose(bearing[1, 0], math.pi, atol=1e-12)     # 1 → 0: west
    np.testing.assert_allclose(bearing[2, 0], -math.pi / 2, atol=1e-12)  # 2 → 0: south
    assert rng[3].tolist() == [math.inf, math.inf] and bearing[3].tolist() == [0.0, 0.0]


def test_nearest_first_capped_and_ties_by_id():
    # robot 0 at the centre of four robots exactly 1 m away (ids 1–4), robot 5 nearer
    pos = np.array([[5.0, 5.0], [6.0, 5.0], [5.0, 6.0], [4.0, 5.0], [5.0, 4.0], [5.5, 5.0]])
    _, _, ids, count = neighbours(pos, np.arange(6), np.array([0]), 1.0, 4)
    assert ids[0].tolist() == [5, 1, 2, 3] and count[0] == 4
    # only active robots emit: leave 1 and 5 out of the members
    _, _, ids, count = neighbours(pos, np.array([0, 2, 3, 4]), np.array([0]), 1.0, 4)
    assert ids[0].tolist() == [2, 3, 4, -1] and count[0] == 3


def test_blocks_give_the_same_answer(monkeypatch):
    """The scan's memory bound (rows in blocks) changes nothing."""
    from swarmphys.sensing import range_bearing

    pos = np.random.default_rng(3).uniform(0, 3, (60, 2))
    whole = neighbours(pos, np.arange(60), np.arange(60), 0.7, 5)
    monkeypatch.setattr(range_bearing, "BLOCK", 7 * 60)
    for a, b in zip(whole, neighbours(pos, np.arange(60), np.arange(60), 0.7, 5)):
        np.testing.assert_array_equal(a, b)


def _scenario(section, count=3, heading=0.0, **extra):
    positions = POS[:count].tolist()
    robots = {"count": count, "formation": {"type": "explicit", "positions": positions,
                                            "heading": heading},
              "range_bearing": section}
    return scenario_from_data(merge(BASE, {"robots": robots, **extra}))


def test_in_the_step_and_in_the_robot_frame():
    sim = Simulation(_scenario({"range": 0.45, "max_neighbours": 2},
                               heading=math.pi / 2), step="general")
    sim.begin_step()
    obs = sim.sensed
    assert obs.neighbour_id.tolist() == [[1, 2], [0, -1], [0, -1]]
    # heading +y: east is −π/2 from it, north 0, west (robot 1 → 0) −π/2 … +π/2
    np.testing.assert_allclose(obs.neighbour_bearing[0], [-math.pi / 2, 0.0], atol=1e-12)
    np.testing.assert_allclose(obs.neighbour_bearing[1, 0], math.pi / 2, atol=1e-12)
    np.testing.assert_allclose(obs.neighbour_bearing[2, 0], math.pi, atol=1e-12)
    world = Simulation(_scenario({"range": 0.45, "frame": "world"}), step="general")
    world.begin_step()
    np.testing.assert_allclose(world.sensed.neighbour_bearing[0, :2], [0.0, math.pi / 2],
                               atol=1e-12)


def test_a_behavior_reads_it_read_only():
    seen = []

    @register_behavior("toward_nearest_neighbour")
    def toward(obs, p):
        seen.append(obs.neighbour_count.copy())
        with pytest.raises(ValueError, match="read-only"):
            obs.neighbour_range[:] = 0
        b = obs.neighbour_bearing[:, 0]
        return 0.1 * np.stack([np.cos(b), np.sin(b)], 1) * (obs.neighbour_count > 0)[:, None]

    try:
        sc = _scenario({"range": 0.45, "frame": "world"}, max_steps=3,
                       behaviors={"toward_nearest_neighbour": {"weight": 1.0}})
        sim = Simulation(sc)
        sim.step()
        assert seen[0].tolist() == [2, 1, 1]
        # robot 0 moved toward robot 1 (east), robot 1 toward 0 (west)
        assert sim.world.velocities()[0, 0] > 0 > sim.world.velocities()[1, 0]
    finally:
        unregister_behavior("toward_nearest_neighbour")


def test_the_section_leaves_the_results_alone():
    """A sensor nobody reads changes no number: the report equals the run without it."""
    plain = load_scenario("square9", ["max_steps=60"])
    sensed = load_scenario("square9", ["max_steps=60", "robots.range_bearing.range=0.6"])
    a, b = Simulation(plain), Simulation(sensed)
    a.run()
    b.run()
    ra, rb = a.report(), b.report()
    for r in (ra, rb):
        for k in ("scenario_hash", "wall_time_s", "steps_per_second"):
            r.pop(k, None)
    assert ra == rb
    assert plain.digest() != sensed.digest()


def test_validation_did_you_mean_schema_and_hash():
    # the section's absence leaves every hash as it was: square9's digest before sensors
    assert load_scenario("square9").digest() == \
        "7a2d3a95e6305da8e991445cc43965ce1f38e3d0e78ca005f7545b3e78df6b85"
    with pytest.raises(ScenarioError, match=r"robots.range_bearin: unknown key; did you "
                                            r"mean 'range_bearing'\?"):
        load_scenario("square9", ["robots.range_bearin.range=0.5"])
    with pytest.raises(ScenarioError, match=r"range_bearing.rnge: unknown key; did you "
                                            r"mean 'range'\?"):
        load_scenario("square9", ["robots.range_bearing.rnge=0.5"])
    with pytest.raises(ScenarioError, match=r"range_bearing.range: expected a number "
                                            r"greater than 0"):
        load_scenario("square9", ["robots.range_bearing.range=0"])
    with pytest.raises(ScenarioError, match=r"robots.1.range_bearing.max_neighbours: "
                                            r"expected an integer"):
        load_scenario("square9", ["robots=[{count: 1}, {count: 1, formation: {type: "
                                  "circle, center: [3, 3], radius: 0.5}, range_bearing: "
                                  "{max_neighbours: 1.5}}]"])
    robots = scenario_json_schema()["$defs"]["Robots"]
    assert robots["additionalProperties"] is False
    assert set(robots["properties"]["range_bearing"]["properties"]) == \
        {"range", "max_neighbours", "frame"}


def test_a_sensor_registered_from_python():
    """One class and its model: validated, hashed, scanned, its output checked."""

    class PingParams(SensorParams):
        gain: float = 2.0

    @register_sensor("ping", PingParams)
    class Ping(Sensor):
        fields = ("ping",)

        def scan(self, swarm, idx):
            return {"ping": self.params.gain * swarm.positions[idx, 0]}

    try:
        sc = _scenario(None, count=2)
        sc = scenario_from_data(merge(sc.to_data(), {"robots": {"ping": {"gain": 3.0}}}))
        assert "ping" in scenario_json_schema()["$defs"]["Robots"]["properties"]
        sim = Simulation(sc, step="general")
        sim.begin_step()
        np.testing.assert_array_equal(sim.sensed.ping, 3.0 * POS[:2, 0])
        with pytest.raises(SwarmphysError, match="already registered"):
            register_sensor("ping")(Ping)
        Ping.scan = lambda self, swarm, idx: {"ping": np.zeros(1)}
        with pytest.raises(SimulationError, match=r"sensor 'ping': field 'ping' has shape "
                                                  r"\(1,\); expected 2 rows"):
            Simulation(sc, step="general").begin_step()
    finally:
        unregister_sensor("ping")
    with pytest.raises(ScenarioError, match="robots.ping: unknown key"):
        scenario_from_data(sc.to_data())


def test_a_sensor_scans_every_step_on_the_small_step_too():
    """The small step makes its observations lazily, but a registered sensor scans every
    step there as in the general step (its scan may keep state), even when nothing reads
    ``sim.sensed`` and the built-in behaviors never look at its fields."""

    @register_sensor("tally")
    class Tally(Sensor):
        fields = ("tally",)

        def __init__(self, params, robots, scenario) -> None:
            super().__init__(params, robots, scenario)
            self.calls = 0

        def scan(self, swarm, idx):
            self.calls += 1
            return {"tally": np.full(len(idx), self.calls)}

    try:
        sc = _scenario(None, count=2, max_steps=5)
        sc = scenario_from_data(merge(sc.to_data(), {"robots": {"tally": {}}}))
        calls = {}
        for step in ("general", "small"):
            sim = Simulation(sc, step=step)
            sim.run()
            assert sim.step_path == step and sim.steps == 5
            (tally,) = [s for s in sim.sensors[0] if isinstance(s, Tally)]
            calls[step] = tally.calls
        assert calls == {"general": 5, "small": 5}
        kinematic = scenario_from_data(merge(sc.to_data(), {"physics": {"contacts": "kinematic"}}))
        sim = Simulation(kinematic)
        assert sim.refusal("compiled") == "registered sensors (the compiled run scans none)"
        sim.run()
        assert sim.step_path == "general"
        (tally,) = [s for s in sim.sensors[0] if isinstance(s, Tally)]
        assert tally.calls == 5
    finally:
        unregister_sensor("tally")


def test_it_is_drawn():
    pytest.importorskip("pygame")
    import os

    from swarmphys.sensing.range_bearing import LINK

    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    frames = []
    for section in ({"range": 0.45}, {"range": 0.1}):
        sim = Simulation(_scenario(section))
        frames.append(sim.render("rgb_array"))
    linked = (frames[0] == np.array(LINK)).all(axis=2).sum()
    assert linked > 20     # two links, 0.3 and 0.4 m long, at 100+ px per metre
    assert (frames[1] == np.array(LINK)).all(axis=2).sum() == 0


def test_an_environment_policy_reads_it():
    """A learning policy gets the step's Observations beside its env observation
    (``envs.evaluate``'s ``policy(obs, sensed)``): the sensor's fields are in them."""
    pytest.importorskip("gymnasium")
    from swarmphys.envs.evaluate import episode

    counts = []

    def policy(obs, sensed):
        counts.append(sensed.neighbour_count.tolist())
        return np.zeros((len(obs), 2))

    episode(policy, _scenario({"range": 0.45}, max_steps=2), seed=0)
    assert counts[0] == [2, 1, 1]
