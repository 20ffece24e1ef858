"""A drive registered from Python (``register_drive``): a car-like (Ackermann) drive written
as one class and its model, validated, hashed, listed in the schema, and followed by the
world on both contact models."""

import math

import numpy as np
import pytest
from pydantic import Field
from scenario_helpers import BASE, merge

from swarmphys import (
    DriveSpec,
    ScenarioError,
    Simulation,
    SteeredDrive,
    SwarmphysError,
    register_drive,
    scenario_from_data,
)
from swarmphys.spec.drives import unregister_drive
from swarmphys.spec.schema import scenario_json_schema


class AckermannSpec(DriveSpec):
    wheel_base: float = Field(0.2, gt=0)
    """Front to rear axle, m."""
    max_steer: float = Field(0.5, gt=0, lt=math.pi / 2)
    """Largest steering angle |δ|, rad."""


class Ackermann(SteeredDrive):
    """v = clip(|V| cos Δθ, 0, max_speed), δ = clip(Δθ, ±max_steer), ω = v tan δ / L."""

    @property
    def max_angular_speed(self) -> float:
        return self.robots.max_speed * math.tan(self.params.max_steer) / self.params.wheel_base

    def commands(self, velocity, heading):
        p = self.params
        d = np.arctan2(velocity[:, 1], velocity[:, 0]) - heading
        d = math.pi - (math.pi - d) % (2 * math.pi)
        v = np.clip(np.hypot(velocity[:, 0], velocity[:, 1]) * np.cos(d), 0,
                    self.robots.max_speed)
        delta = np.clip(d, -p.max_steer, p.max_steer)
        return v, v * np.tan(delta) / p.wheel_base


@pytest.fixture
def ackermann():
    register_drive("ackermann", AckermannSpec)(Ackermann)
    yield
    unregister_drive("ackermann")


def _data(contacts="rigid", **drive):
    return merge(BASE, {"physics": {"contacts": contacts},
                        "robots": {"drive": {"type": "ackermann", **drive},
                                   "max_speed": 0.5},
                        "behaviors": {"move_to_goal": {"weight": 1.0, "speed": 0.5}},
                        "target": {"center": [1.9, 1.9], "radius": 0.05}})


@pytest.mark.parametrize("contacts", ["rigid", "kinematic"])
def test_the_world_follows_its_commands(ackermann, contacts):
    """The robot starts at (1, 1) heading +x, the goal is up and right: Δθ = π/4, so it
    steers at max_steer, drives at |V| cos(π/4) and turns toward the goal at
    ω = v tan(δ)/L; a kinematic robot's heading moves by exactly ω dt in a step."""
    sc = scenario_from_data(_data(contacts, max_steer=0.4))
    sim = Simulation(sc)
    assert sim.world.steered
    headings = [sim.world.headings()[0]]
    for _ in range(12):
        sim.step()
        headings.append(sim.world.headings()[0])
    turned = headings[-1] - headings[0]
    assert 0.5 < turned < math.pi / 2                # it turned left, toward the goal
    pos = sim.world.positions()[0]
    assert pos[0] > 1.2 and pos[1] > 1.1              # and drove up and right
    if contacts == "kinematic":
        # a steered robot's heading advances by exactly ω·dt: ω from the drive's rule
        v, w = Ackermann(sc.robots.drive, sc.robots).commands(
            np.array([[0.5, 0.5]]) / math.sqrt(2), np.array([0.0]))
        assert v[0] == pytest.approx(0.5 * math.cos(math.pi / 4), abs=1e-12)
        assert w[0] == pytest.approx(v[0] * math.tan(0.4) / 0.2, abs=1e-12)
        assert headings[1] - headings[0] == pytest.approx(w[0] * sc.dt, abs=1e-9)


def test_validation_schema_and_hash(ackermann):
    a = scenario_from_data(_data(wheel_base=0.2))
    b = scenario_from_data(_data(wheel_base=0.3))
    assert a.robots.drive == AckermannSpec(type="ackermann", wheel_base=0.2)
    assert a.digest() != b.digest()
    assert a.to_data()["robots"]["drive"] == {"type": "ackermann", "wheel_base": 0.2,
                                              "max_steer": 0.5}
    with pytest.raises(ScenarioError, match=r"robots.drive.wheel_bse: unknown key; did you "
                                            r"mean 'wheel_base'\?"):
        scenario_from_data(_data(wheel_bse=0.2))
    with pytest.raises(ScenarioError, match=r"robots.drive.max_steer: expected a number "
                                            r"less than"):
        scenario_from_data(_data(max_steer=2.0))
    data = _data()
    data["robots"]["drive"]["type"] = "ackerman"
    with pytest.raises(ScenarioError, match=r"unknown type 'ackerman'; did you mean "
                                            r"'ackermann'\? expected one of: 'holonomic', "
                                            r"'unicycle', 'differential', 'ackermann'"):
        scenario_from_data(data)
    drive = scenario_json_schema()["$defs"]["Robots"]["properties"]["drive"]
    assert drive["discriminator"]["mapping"]["ackermann"] == "#/$defs/AckermannSpec"
    with pytest.raises(SwarmphysError, match="already registered"):
        register_drive("unicycle")(Ackermann)


def test_unregistered_it_is_an_unknown_type():
    with pytest.raises(ScenarioError, match=r"unknown type 'ackermann'"):
        scenario_from_data(_data())


def test_groups_of_registered_and_built_in_drives(ackermann):
    """Each group's drive rows go to its own rule: a unicycle group and two Ackermann
    groups with different wheel bases in one world."""
    groups = [
        {"count": 1, "formation": {"type": "explicit", "positions": [[1.0, 1.0]]},
         "drive": {"type": "unicycle", "max_angular_speed": 2.0}},
        {"count": 1, "formation": {"type": "explicit", "positions": [[2.0, 1.0]]},
         "drive": {"type": "ackermann", "wheel_base": 0.2}},
        {"count": 1, "formation": {"type": "explicit", "positions": [[3.0, 1.0]]},
         "drive": {"type": "ackermann", "wheel_base": 0.4}},
    ]
    sc = scenario_from_data(merge(BASE, {"robots": groups}))
    sim = Simulation(sc)
    d = sim.world.drive
    assert d.kind.tolist() == [1, 3, 4] and len(d.models) == 2
    v, w = d.commands(np.arange(3), np.array([[0.0, 1.0]] * 3), np.zeros(3))
    assert w[0] == pytest.approx(2.0)                       # the unicycle's limit
    assert w[1] == pytest.approx(2 * w[2])                  # half the wheel base, twice ω
