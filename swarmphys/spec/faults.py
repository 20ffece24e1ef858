"""The ``faults`` list: what fails, when (SPEC §1.6)."""

from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import Field, model_validator

from .fields import Float, Int, NonNeg, Prob, Spec


class _FaultBase(Spec):
    """When a fault fires: at a fixed ``step`` or, each step, with ``probability``.

    ``step: s`` fires at the start of control step s + 1, i.e. after s steps
    (``step: 0`` before the first). ``probability: p`` draws once per step
    from the run's seeded fault generator while the fault is pending and
    fires the first time the draw is below p. Exactly one of the two.
    A fault whose robot is no longer active when it comes due never fires.
    """

    step: Annotated[Int, Field(ge=0)] | None = None
    probability: Prob | None = None

    @model_validator(mode="after")
    def _one_trigger(self):
        if (self.step is None) == (self.probability is None):
            raise ValueError("a fault needs exactly one of 'step' or 'probability'")
        return self


class _RobotFault(_FaultBase):
    robot: Annotated[Int, Field(ge=0)]
    """Id of the robot the fault hits."""


class FailFault(_RobotFault):
    """The robot stops and stays in the world as a static obstacle."""

    kind: Literal["fail"]


class VanishFault(_RobotFault):
    """The robot leaves the world (as if it had never been there)."""

    kind: Literal["vanish"]


class LidarOffFault(_RobotFault):
    """From then on every reading of the robot's lidar is none."""

    kind: Literal["lidar_off"]


class LidarDegradeFault(_RobotFault):
    """From then on the robot's readings get extra noise and dropout, on top of
    ``robots.lidar``'s own."""

    kind: Literal["lidar_degrade"]
    noise: NonNeg = 0.05
    """Extra Gaussian noise σ, m."""
    dropout: Prob = 0.0
    """Extra probability that a reading is lost."""


class MotorWeakFault(_RobotFault):
    """The robot's actuator force limit becomes ``factor × robots.max_force``."""

    kind: Literal["motor_weak"]
    factor: Annotated[Float, Field(gt=0, le=1)] = 0.5


class LeaderLossFault(_FaultBase):
    """The leader robot fails (as ``fail``). With ``leader: {type: robot, id: K}``
    that is robot K. A virtual leader is no robot; the fault then fails the
    active robot closest to the virtual leader (lowest id on a tie), so the
    same fault can be compared across both kinds of leader."""

    kind: Literal["leader_loss"]


Fault = Annotated[
    Union[FailFault, VanishFault, LidarOffFault, LidarDegradeFault, MotorWeakFault,
          LeaderLossFault],
    Field(discriminator="kind"),
]

