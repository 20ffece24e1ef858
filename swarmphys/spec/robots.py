"""A group of robots (the ``robots`` section): target, formation, lidar, drive and
the group's own keys; registered sensors' and drives' sections are validated through
their registries."""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import (
    ConfigDict,
    Field,
    SerializeAsAny,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

from .drives import BUILTIN_TYPES, registered_drives
from .fields import Float, Int, Name, NonNeg, Pos, Prob, Spec, Vec2
from .limits import (
    FULL_CIRCLE,
    FULL_CIRCLE_TOLERANCE,
    MASS_MAX,
    MASS_MIN,
    MAX_GAIN,
    MAX_RAYS,
    MAX_ROBOTS,
    MAX_WAYPOINTS,
    MIN_FIELD_OF_VIEW,
)
from .registry import prefixed_errors
from .sensors import reserve, validate_sections


class Target(Spec):
    """Where robots go; a robot arrives when its centre is within ``radius`` of
    ``center`` (or of its group's last waypoint) (SPEC §1.7)."""

    center: Vec2 = (6.5, 3.0)
    radius: Pos = 0.4
    on_arrival: Literal["remove", "stop", "continue"] = "remove"




class _Headed(Spec):
    heading: Annotated[Float, Field(ge=-4 * math.pi, le=4 * math.pi)] = 0.0
    """Every robot's start heading, rad counter-clockwise from world +x (its body's
    angle): where a steered drive first points, and a robot-frame lidar's ray 0."""


class _Placed(_Headed):
    jitter: NonNeg = 0.0
    """Each start is displaced by a uniform offset in [−jitter, jitter]² m, drawn
    from the run's seeded formation generator, so seeds give distinct starts."""


class GridFormation(_Placed):
    type: Literal["grid"]
    center: Vec2
    spacing: Pos
    """Centre-to-centre distance between neighbours, m. Ids are row-major,
    top row first, left to right."""


class LineFormation(_Placed):
    type: Literal["line"]
    start: Vec2
    end: Vec2


class CircleFormation(_Placed):
    type: Literal["circle"]
    center: Vec2
    radius: Pos


class RandomFormation(_Headed):
    type: Literal["random"]
    region: tuple[Vec2, Vec2]
    """Lower-left and upper-right corners of the box the centres are drawn in."""
    min_separation: NonNeg = 0.0
    """Minimum surface-to-surface gap between robots, m."""

    @field_validator("region")
    @classmethod
    def _ordered(cls, v: tuple[Vec2, Vec2]) -> tuple[Vec2, Vec2]:
        (x0, y0), (x1, y1) = v
        if not (x1 > x0 and y1 > y0):
            raise ValueError("region must be [[x0, y0], [x1, y1]] with x1 > x0 and y1 > y0")
        return v


class ExplicitFormation(_Placed):
    type: Literal["explicit"]
    positions: Annotated[list[Vec2], Field(min_length=1, max_length=MAX_ROBOTS)]


Formation = Annotated[
    Union[GridFormation, LineFormation, CircleFormation, RandomFormation, ExplicitFormation],
    Field(discriminator="type"),
]


class Lidar(Spec):
    rays: Annotated[Int, Field(ge=1, le=MAX_RAYS)] = 12
    """Rays over the field of view [``angle_start``, ``angle_end``]: a full circle
    spaces them 2π / rays apart from ``angle_start`` (ray 0 along world +x by
    default); a partial one puts the first and last ray on its two edges (a single
    ray: its middle)."""
    range: Pos = 0.5
    """Detection range measured from the robot's surface, m."""
    noise: NonNeg = 0.0
    """Standard deviation of additive Gaussian noise on each reading, m."""
    dropout: Prob = 0.0
    """Probability that a reading is lost (reads as none)."""
    frame: Literal["world", "robot"] = "world"
    """``world``: ray angles from world +x; ``robot``: from the robot's heading (its
    body's angle), so the rays turn with the robot."""
    angle_start: Annotated[Float, Field(ge=-2 * FULL_CIRCLE, le=2 * FULL_CIRCLE)] = 0.0
    """First edge of the field of view, rad counter-clockwise in the lidar's frame."""
    angle_end: Annotated[Float, Field(ge=-2 * FULL_CIRCLE, le=2 * FULL_CIRCLE)] = FULL_CIRCLE
    """Second edge, rad; ``angle_end − angle_start`` is the field of view's width,
    in [:data:`MIN_FIELD_OF_VIEW`, 2π]."""

    @field_validator("angle_end")
    @classmethod
    def _field_of_view(cls, v: float, info: ValidationInfo) -> float:
        start = info.data.get("angle_start")
        if start is None:
            return v
        if not v > start:
            raise ValueError(f"the field of view [angle_start, angle_end] = [{start:g}, {v:g}] "
                             f"rad has no width; angle_end must exceed angle_start")
        if v - start < MIN_FIELD_OF_VIEW:
            raise ValueError(f"the field of view angle_end − angle_start = {v - start:.6g} rad "
                             f"is narrower than {MIN_FIELD_OF_VIEW:g} rad, the narrowest a "
                             f"lidar may have")
        if v - start > FULL_CIRCLE + FULL_CIRCLE_TOLERANCE:
            raise ValueError(f"the field of view angle_end − angle_start = {v - start:.6g} rad "
                             f"is wider than a full circle (2π = {FULL_CIRCLE:.6g})")
        return v

    @property
    def full_circle(self) -> bool:
        """The field of view is all around (within :data:`FULL_CIRCLE_TOLERANCE`)."""
        return self.angle_end - self.angle_start >= FULL_CIRCLE - FULL_CIRCLE_TOLERANCE

    def ray_angles(self) -> np.ndarray:
        """(rays,) ray directions in the lidar's frame, rad counter-clockwise.

        Full circle: ``angle_start + 2πj / rays`` (no ray repeats at 2π); partial:
        ``angle_start + j · width / (rays − 1)``, both edges included, like a
        ROS ``LaserScan``'s angle_min/angle_max; one ray: the middle of the field.
        The default (0, 2π) gives today's angles bit for bit.
        """
        n = self.rays
        if self.full_circle:
            return self.angle_start + 2 * np.pi * np.arange(n) / n
        if n == 1:
            return np.array([0.5 * (self.angle_start + self.angle_end)])
        width = self.angle_end - self.angle_start
        return self.angle_start + width * np.arange(n) / (n - 1)


def validated_behaviors(v: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """A ``behaviors`` block with each behavior's parameters validated, defaults filled
    in; every problem is reported with its behavior's name in the key."""
    from .behaviors import validate_behavior_params

    out, problems = {}, []
    for name, params in v.items():
        try:
            out[name] = validate_behavior_params(name, params)
        except ValidationError as e:
            problems += prefixed_errors(e, name)
        except ValueError as e:
            problems.append({"type": PydanticCustomError("unknown_behavior", str(e)),
                             "loc": (name,), "input": params})
    if problems:
        raise ValidationError.from_exception_data("behaviors", problems)
    return out


class HolonomicDrive(Spec):
    """Today's robots: the behaviors' velocity is the target velocity itself."""

    type: Literal["holonomic"]


AngularSpeed = Annotated[Float, Field(gt=0, le=MAX_GAIN)]


class UnicycleDrive(Spec):
    """Drives along its heading at v ∈ [0, ``max_speed``] and turns at ω
    (docs/reference/model.md, "Drives")."""

    type: Literal["unicycle"]
    max_angular_speed: AngularSpeed
    """Largest turning rate |ω|, rad/s."""
    heading_gain: AngularSpeed = 4.0
    """ω = heading_gain · Δθ before the limit, 1/s; keep it ≤ 1/dt, or the heading
    overshoots within a step."""


class DifferentialDrive(Spec):
    """Two wheels ``wheel_base`` apart, each no faster than ``max_speed``: turning
    while driving is bounded by the wheels (docs/reference/model.md, "Drives")."""

    type: Literal["differential"]
    wheel_base: Pos
    """Distance between the wheels, m."""
    max_angular_speed: AngularSpeed | None = None
    """Largest turning rate |ω|, rad/s; null: the wheels' own bound,
    2 · ``max_speed`` / ``wheel_base`` (both wheels at full speed, opposite ways)."""
    heading_gain: AngularSpeed = 4.0
    """ω = heading_gain · Δθ before the limits, 1/s."""


Drive = Annotated[Union[HolonomicDrive, UnicycleDrive, DifferentialDrive],
                  Field(discriminator="type")]


class Robots(Spec):
    """One group of robots. Keys beyond these fields are the sections of registered
    sensors (:mod:`swarmphys.spec.sensors`), each validated by its own model; any other
    key is an unknown key."""

    model_config = ConfigDict(extra="allow")
    count: Annotated[Int, Field(ge=1, le=MAX_ROBOTS)] = 9
    formation: Formation = GridFormation(type="grid", center=(1.5, 3.0), spacing=0.4)
    radius: Pos = 0.1
    mass: Annotated[Float, Field(gt=0)] = 1.0
    max_speed: Pos = 1.0
    """Upper bound of the commanded speed, m/s."""
    max_force: Pos = 10.0
    """Actuator force limit, N."""
    friction: NonNeg = 0.5
    elasticity: Annotated[Float, Field(ge=0, le=1)] = 0.2
    lidar: Lidar = Lidar()
    clip: Literal["sum", "avoid_collision", "move_to_goal"] = "sum"
    """What ``max_speed`` clips: the weighted sum of the behaviors (``sum``, SPEC
    §1.4), or only the one weighted term named, the others added unclipped (then the
    command may exceed ``max_speed``) (docs/reference/model.md, "Readings of the paper")."""
    drive: SerializeAsAny[Drive] = HolonomicDrive(type="holonomic")
    """How the behaviors' velocity moves the robot: ``holonomic`` (any direction),
    ``unicycle`` or ``differential`` (along the heading, turning at a bounded rate), or
    a registered drive's ``type`` (:mod:`swarmphys.spec.drives`)."""
    name: Annotated[Name, Field(min_length=1, max_length=100)] | None = None
    """The group's name in the report and the events CSV; default ``group<k>``, k its
    place in the ``robots`` list (0-based)."""
    target: Target | None = None
    """The group's own target; none: the scenario's ``target``."""
    waypoints: Annotated[list[Vec2], Field(min_length=1, max_length=MAX_WAYPOINTS)] | None = None
    """Points each robot of the group visits in order, m: a robot's goal is its next
    waypoint; it moves on once its centre is within the target radius of it, and
    arrives within the target radius of the last one (the target's centre is then
    unused). None: the target's centre is the only goal."""
    behaviors: dict[str, dict[str, Any]] | None = None
    """The group's own behaviors, replacing the scenario's ``behaviors`` for its
    robots (every behavior it uses, with its weight); none: the scenario's."""

    @field_validator("behaviors", mode="after")
    @classmethod
    def _known_group_behaviors(cls, v):
        return None if v is None else validated_behaviors(v)

    @field_validator("mass")
    @classmethod
    def _mass_in_range(cls, v: float) -> float:
        if not MASS_MIN <= v <= MASS_MAX:
            raise ValueError(f"expected a mass from {MASS_MIN:g} to {MASS_MAX:g} kg: outside "
                             f"it the actuator's joint cannot invert 1/mass²")
        return v

    @field_validator("drive", mode="wrap")
    @classmethod
    def _registered_drive(cls, v: Any, handler):
        """A registered drive's ``type`` is validated by its own model; an unknown
        ``type`` lists the registered ones with the built-ins."""
        kind = v.get("type") if isinstance(v, dict) else None
        if not isinstance(kind, str) or kind in BUILTIN_TYPES:
            return handler(v)
        entry = registered_drives().get(kind)
        if entry is not None:
            return entry.params.model_validate(v)
        tags = ", ".join(repr(t) for t in (*BUILTIN_TYPES, *registered_drives()))
        raise PydanticCustomError("union_tag_invalid", "unknown type {tag!r}",
                                  {"discriminator": "'type'", "tag": kind,
                                   "expected_tags": tags})

    @model_validator(mode="after")
    def _sensor_sections(self) -> Robots:
        problems = validate_sections(self.__pydantic_extra__ or {})
        if problems:
            raise ValidationError.from_exception_data("robots", problems)
        return self

    @property
    def sensors(self) -> dict[str, Any]:
        """Section name → validated parameters of each registered sensor this group has
        (the lidar, a field, apart), in the order the scenario gives them."""
        return dict(self.__pydantic_extra__ or {})

    @model_validator(mode="after")
    def _explicit_count(self) -> Robots:
        f = self.formation
        if isinstance(f, ExplicitFormation) and len(f.positions) != self.count:
            raise ValueError(
                f"formation has {len(f.positions)} positions but count is {self.count}"
            )
        return self


reserve(Robots)   # a sensor's section name cannot be one of its keys
