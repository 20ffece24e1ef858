"""The scenario: validated, immutable, pure data (SPEC §2).

Every key of the YAML format is a field here; unknown keys are errors.
Units are SI (m, s, kg, N); the world frame has its origin at the arena's
lower-left corner, y up, angles counter-clockwise in radians.

Reading files and ``--set`` overrides lives in :mod:`swarmphys.spec.loading`;
this module only says what a valid scenario is.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    SerializeAsAny,
    Strict,
    Tag,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

from ..core.substeps import MAX_SUBSTEPS, speed_rule
from .drives import BUILTIN_TYPES, registered_drives
from .registry import prefixed_errors
from .sensors import reserve, validate_sections

# --- bounds (docs/reference/scenario-format.md, "Bounds") -------------------------------
# Each keeps the physics and the controller finite; none is near a real swarm.

MAX_LENGTH = 1e9
"""Largest coordinate magnitude or length, m (1000 × the largest arena): squares of
distances, which pymunk and the lidar form, stay below 1e18."""
ARENA_MIN, ARENA_MAX = 1e-3, 1e6
"""Arena sides, m: from the 1 mm floor of lidar readings (SPEC §1.3) to 1000 km."""
RESOLUTION = 1e-9
"""Smallest size of a shape (robot radius, obstacle sizes, wall segments and
thickness) relative to the arena's larger side L. Doubles round a coordinate of
size L to 1.1e-16·L, so a size ≥ 1e-9·L keeps seven significant digits in every
difference of coordinates, and the contact slop (1 % of the radius) five."""
MASS_MIN, MASS_MAX = 1e-150, 1e150
"""Robot mass, kg. Chipmunk's pivot joint (the actuator) inverts a 2×2 effective
mass whose determinant is 1/m²; outside about [1.3e-154, 6.7e153] kg that overflows
(the joint then applies no force: the robot never moves) or underflows (NaN)."""
DT_MIN = 1e-6
"""Shortest control period, s: pymunk divides overlaps by the substep (≥ dt / 1000)."""
STEP_REACH = 1e3
"""A robot at ``max_speed`` moves at most this many arena sides in one step."""
COLLISION_SLOP_FRACTION = 0.01
"""Allowed contact penetration, as a fraction of the robot radius (pymunk's slop);
``physics.max_overlap`` below it would ask for more than the solver resolves."""
MAX_ROBOTS = 100_000
"""Most robots a scenario may have (``crowd10000.yaml`` has 10,000)."""
MAX_OBSTACLE_SHAPES = 10_000
"""Most obstacle shapes: a circle, box or polygon is one, a wall of k points k − 1.
pymunk's static bounding-box tree inserts coincident or nested shapes in time
proportional to those already there (docs/reference/scenario-format.md)."""
MAX_POLYGON_POINTS = 100
MAX_GROUPS = 1000
"""Most groups in a ``robots`` list."""
MAX_WAYPOINTS = 10_000
"""Most waypoints of one group."""
MAX_STALL_BYTES = 2**30
"""Memory of the stall window: (stall.steps + 1) × robots × 16 bytes at most."""
MAX_WEIGHT = 1e6
"""Largest behavior weight; with the parameter bounds below a weighted velocity is at
most 1e18 m/s before the clip to ``max_speed``, so the sum stays finite."""
MAX_GAIN = 1e9
"""Largest behavior speed (m/s) or gain (m²/s, 1/s)."""

Float = Annotated[float, Strict()]
"""A number where a float is expected: an int or a float (``dt: 1``), never a bool
(``crash_speed: true`` is not 1 m/s) nor a string (``dt: "0.1"``): pydantic's strict
float."""
Int = Annotated[int, Strict()]
"""A whole number: an int (or a numpy integer, from Python: :class:`Spec` turns it
into one), never a bool (``robots.count: true`` is not one robot), a string or a
float: pydantic's strict int."""

Vec2 = tuple[Annotated[Float, Field(ge=-MAX_LENGTH, le=MAX_LENGTH)],
             Annotated[Float, Field(ge=-MAX_LENGTH, le=MAX_LENGTH)]]
Pos = Annotated[Float, Field(gt=0, le=MAX_LENGTH)]
NonNeg = Annotated[Float, Field(ge=0, le=MAX_LENGTH)]
Prob = Annotated[Float, Field(ge=0, le=1)]
Weight = Annotated[Float, Field(ge=0, le=MAX_WEIGHT)]
Gain = Annotated[Float, Field(ge=0, le=MAX_GAIN)]


def _printable(name: str) -> str:
    """Refuse control characters (NUL, newline, tab, DEL, …: Unicode category Cc) in a
    name: names become window titles, drawn labels and file names (the viewer's
    screenshots, through :func:`swarmphys.output.names.file_stem`)."""
    import unicodedata

    for k, c in enumerate(name):
        if unicodedata.category(c) == "Cc":
            raise PydanticCustomError(
                "control_character", "{found} at position {k} is a control character; a "
                "name is shown and becomes part of file names: use printable characters",
                {"found": f"U+{ord(c):04X}", "k": k})
    return name


Name = Annotated[str, AfterValidator(_printable)]
"""A name a user sees and files are named after: any text but control characters."""

class Spec(BaseModel):
    """Base of every scenario section: frozen, no unknown keys, finite floats."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False,
                              use_attribute_docstrings=True)

    @model_validator(mode="before")
    @classmethod
    def _numpy_integers(cls, data: Any) -> Any:
        """numpy integers (a Python caller's ``np.int64`` count) as ints, which the
        strict :data:`Int` takes; numpy floats are floats already."""
        if isinstance(data, dict) and any(isinstance(v, np.integer) for v in data.values()):
            return {k: int(v) if isinstance(v, np.integer) else v for k, v in data.items()}
        return data


# --- physics and arena -----------------------------------------------------


class Physics(Spec):
    substeps: Annotated[Int, Field(ge=1, le=MAX_SUBSTEPS)] = 4
    """Minimum physics substeps per control step; raised automatically so two
    robots at the step's top speed close by at most ``max_overlap`` radii per substep."""
    max_overlap: Annotated[Float, Field(ge=COLLISION_SLOP_FRACTION, le=1)] = 0.1
    """Largest overlap two robots driven head-on may reach, as a fraction of the
    radius: the substeps are raised to ceil(2 v dt / (max_overlap r)). 1.0 is
    SPEC §1.5's own bound (no body moves more than half a radius per substep);
    the default 0.1 keeps contacts within a tenth of a radius. Physics time is
    proportional to the substeps, so 0.2 halves it for a fast crowd."""
    damping: Annotated[Float, Field(gt=0, le=1)] = 0.9
    """pymunk linear damping: fraction of velocity kept after 1 s of free motion."""
    iterations: Annotated[Int, Field(ge=1, le=1000)] = 10
    """pymunk solver iterations per substep."""
    substep_rule: Literal["speed", "closing"] = "speed"
    """How each step's substeps are raised above ``substeps``. ``speed``: from the
    fastest speed of the step, as if any two robots could meet head-on.
    ``closing``: from the fastest approach that can become a contact within the
    step (robot pairs within reach, shapes within reach), same ``max_overlap``
    bound; a swarm moving together pays only ``substeps`` (:mod:`swarmphys.core.closing`)."""
    contacts: Literal["rigid", "kinematic"] = "rigid"
    """``rigid``: robots are force-driven rigid bodies and contacts push back
    (SPEC §1.4–1.5). ``kinematic``: the class of the paper's own simulator,
    each active robot's position advances by exactly its clipped command × dt,
    overlaps are contacts and nothing pushes back (:mod:`swarmphys.core.contacts`);
    ``substeps``, ``max_overlap``, ``substep_rule``, ``damping`` and ``iterations``
    are then unused."""
    detection: Literal["substeps", "step"] = "substeps"
    """Kinematic contacts only. ``substeps``: contacts are looked for as often as
    no robot moves more than half a radius in between (one substep below 0.5 m/s in
    the paper's scenario). ``step``: once per control step, at the step's end
    positions, whatever the speeds: the Pygame loop that moves every robot, then
    tests overlaps (docs/reference/model.md, "Readings of the paper")."""

    @model_validator(mode="after")
    def _detection_needs_kinematic(self) -> Physics:
        if self.detection != "substeps" and self.contacts != "kinematic":
            raise ValueError(f"physics.detection: {self.detection} needs physics.contacts: "
                             f"kinematic (rigid bodies need their substeps to push back)")
        return self


ArenaSide = Annotated[Float, Field(ge=ARENA_MIN, le=ARENA_MAX)]


class Arena(Spec):
    size: tuple[ArenaSide, ArenaSide] = (8.0, 6.0)
    """Width and height in m; the origin is the lower-left corner. With a ``map`` and
    no ``size``, the size of the image (pixels × ``resolution``)."""
    walls: bool = True
    """Solid border walls around the arena."""
    map: str | None = None
    """A PNG (any image Pillow reads) whose dark pixels are static walls, its
    lower-left corner at the origin (:mod:`swarmphys.spec.maps`). A relative path is
    relative to the scenario file's folder; the resolved scenario holds it absolute."""
    resolution: Annotated[Float, Field(gt=0, le=MAX_LENGTH)] | None = None
    """Side of one map pixel, m; required with ``map``."""

    @field_validator("map")
    @classmethod
    def _absolute(cls, v: str | None, info: ValidationInfo) -> str | None:
        if v is None or os.path.isabs(v):
            return v
        base = (info.context or {}).get("base") or os.getcwd()
        return os.path.normpath(os.path.join(base, v))

    @model_validator(mode="after")
    def _read_map(self) -> Arena:
        if self.map is None:
            if self.resolution is not None:
                raise ValueError("arena.resolution: a resolution needs arena.map")
            return self
        if self.resolution is None:
            raise ValueError("arena.resolution: arena.map needs a resolution (m per pixel)")
        from .maps import MapError, load_map

        try:
            walls = load_map(self.map, self.resolution)
        except MapError as e:
            raise ValueError(f"arena.map: {e}") from None
        w, h = walls.extent
        if not (ARENA_MIN <= w <= ARENA_MAX and ARENA_MIN <= h <= ARENA_MAX):
            raise ValueError(f"arena.resolution: arena.map's {walls.pixels[0]} × "
                             f"{walls.pixels[1]} px at "
                             f"{self.resolution:g} m per pixel cover {w:.4g} × {h:.4g} m; each "
                             f"side must be from {ARENA_MIN:g} to {ARENA_MAX:g} m")
        if "size" not in self.model_fields_set:
            return self.model_copy(update={"size": (w, h)})
        return self

    def map_walls(self):
        """The map's :class:`~swarmphys.spec.maps.MapWalls` (None without a map)."""
        if self.map is None:
            return None
        from .maps import load_map

        return load_map(self.map, self.resolution)


# --- robots ------------------------------------------------------------------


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


FULL_CIRCLE = 2 * math.pi
FULL_CIRCLE_TOLERANCE = 1e-4
"""A field of view within this many radians of 2π is a full circle (so that
``angle_start: -3.1416, angle_end: 3.1416`` means all around, without a duplicate ray)."""
MIN_FIELD_OF_VIEW = FULL_CIRCLE_TOLERANCE
"""Narrowest field of view, rad: 1,440 rays over it are still 7e-8 rad apart, far above
``behaviors.SIDE_EPS`` (1e-9), so the avoid rule tells every ray's side apart."""
MAX_RAYS = 1440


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


def _validated_behaviors(v: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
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
        return None if v is None else _validated_behaviors(v)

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


# --- obstacles -----------------------------------------------------------------


MAX_ANGULAR_SPEED = 1e6
"""Largest ``motion.angular_velocity`` magnitude, rad/s."""


class Motion(Spec):
    """A kinematic obstacle's motion (:mod:`swarmphys.core.obstacles`): along
    ``waypoints`` at ``speed``, turning at ``angular_velocity``, or both. The path
    starts at the obstacle's own place (a circle's or box's centre, a polygon's
    centroid) and visits the waypoints in order; ``loop`` then comes straight back
    to the start and goes round again, ``bounce`` retraces the path backwards."""

    waypoints: Annotated[list[Vec2], Field(min_length=1, max_length=MAX_POLYGON_POINTS)] | \
        None = None
    """Points the obstacle's centre visits in order, m."""
    speed: Pos | None = None
    """Speed along the path, m/s; required with ``waypoints``."""
    mode: Literal["loop", "bounce"] = "loop"
    angular_velocity: Annotated[Float, Field(ge=-MAX_ANGULAR_SPEED, le=MAX_ANGULAR_SPEED)] = 0.0
    """Turning rate about the centre, rad/s counter-clockwise."""

    @model_validator(mode="after")
    def _moves(self) -> Motion:
        if self.waypoints is None and self.angular_velocity == 0.0:
            raise ValueError("a motion needs waypoints (with a speed) or an angular_velocity")
        if (self.waypoints is None) != (self.speed is None):
            raise ValueError("waypoints and speed go together: give both or neither")
        return self


class Pushable(Spec):
    """A dynamic obstacle robots can shove (:mod:`swarmphys.core.obstacles`); the floor
    holds it back with Coulomb friction."""

    mass: Annotated[Float, Field(gt=0)]
    """kg."""
    friction: NonNeg = 0.5
    """Floor friction coefficient μ: pushing it needs more than μ·mass·g (g = 9.81 m/s²)."""

    @field_validator("mass")
    @classmethod
    def _mass_in_range(cls, v: float) -> float:
        if not MASS_MIN <= v <= MASS_MAX:
            raise ValueError(f"expected a mass from {MASS_MIN:g} to {MASS_MAX:g} kg")
        return v


class _Solid(Spec):
    """What a circle, box or polygon obstacle may have besides its shape."""

    motion: Motion | None = None
    """Makes the obstacle kinematic: it follows its path exactly, whatever it meets."""
    pushable: Pushable | None = None
    """Makes the obstacle a dynamic body robots can push."""

    @model_validator(mode="after")
    def _one_kind(self):
        if self.motion is not None and self.pushable is not None:
            raise ValueError("an obstacle is either moving (motion) or pushable, not both")
        return self

    @property
    def fixed(self) -> bool:
        """Neither moving nor pushable: on pymunk's static body."""
        return self.motion is None and self.pushable is None


class CircleObstacle(_Solid):
    type: Literal["circle"]
    center: Vec2
    radius: Pos


class BoxObstacle(_Solid):
    type: Literal["box"]
    center: Vec2
    size: tuple[Pos, Pos]
    angle: Float = 0.0
    """Rotation about the centre, radians counter-clockwise."""


class PolygonObstacle(_Solid):
    type: Literal["polygon"]
    points: Annotated[list[Vec2], Field(min_length=3, max_length=MAX_POLYGON_POINTS)]
    """Vertices; pymunk uses their convex hull."""


class WallObstacle(Spec):
    type: Literal["wall"]
    points: Annotated[list[Vec2], Field(min_length=2)]
    """Polyline vertices, m."""
    thickness: Pos = 0.05


class RandomPlacement(Spec):
    """``count`` obstacles placed at random from the run's seeded ``obstacles`` generator
    (:mod:`swarmphys.core.placement`): clear of each other, of the other obstacles and
    walls, of every robot's start by ``keep_out`` and of the target by ``keep_out``."""

    count: Annotated[Int, Field(ge=1, le=MAX_OBSTACLE_SHAPES)]
    type: Literal["circle", "box"] = "circle"
    """``circle``, or ``box``: a square, axis-aligned."""
    size: Pos | tuple[Pos, Pos]
    """The circle's diameter or the box's side, m; ``[min, max]``: drawn uniformly
    from that range for each obstacle."""
    keep_out: NonNeg = 0.0
    """Smallest gap between an obstacle and a robot's start, or the target's circle, m."""
    region: tuple[Vec2, Vec2] | None = None
    """Lower-left and upper-right corners of the box the obstacles lie in; default
    the arena."""

    @field_validator("size")
    @classmethod
    def _ordered_size(cls, v):
        if isinstance(v, tuple) and v[1] < v[0]:
            raise ValueError(f"a range [min, max] needs min ≤ max, found {list(v)}")
        return v

    @field_validator("region")
    @classmethod
    def _ordered(cls, v):
        return v if v is None else RandomFormation._ordered(v)

    @property
    def size_range(self) -> tuple[float, float]:
        """(smallest, largest) size, m."""
        return self.size if isinstance(self.size, tuple) else (self.size, self.size)


class RandomObstacles(Spec):
    """An obstacles list entry ``{random: {count, type, size, keep_out, region}}``."""

    random: RandomPlacement


def _obstacle_form(value: Any) -> str | None:
    if isinstance(value, dict):
        return "random[placement]" if "random" in value else value.get("type")
    if isinstance(value, RandomObstacles):
        return "random[placement]"
    return getattr(value, "type", None)


Obstacle = Annotated[
    Union[Annotated[CircleObstacle, Tag("circle")], Annotated[BoxObstacle, Tag("box")],
          Annotated[PolygonObstacle, Tag("polygon")], Annotated[WallObstacle, Tag("wall")],
          Annotated[RandomObstacles, Tag("random[placement]")]],
    Discriminator(_obstacle_form, custom_error_type="obstacle_type",
                  custom_error_message="expected an obstacle with type circle, box, polygon "
                                       "or wall, or a {random: {...}} entry"),
]
"""One entry of ``obstacles``: a shape by its ``type``, or a random placement (the tag
``random[placement]`` is stripped from error messages like every union-member name)."""


# --- task --------------------------------------------------------------------


class VirtualLeader(Spec):
    type: Literal["virtual"]
    scope: Literal["group", "swarm"] = "group"
    """Whose mean a robot's leader is (eq. 3): the active robots of its own group
    (``group``) or of every group (``swarm``). With one group the two are the same."""
    over: Literal["active", "unarrived", "all"] = "active"
    """Which robots the mean of eq. (3) is over: the active ones (``active``), all but
    the arrived ones (``unarrived``: crashed and failed robots count where they
    stand), or every robot (``all``: an arrival removed from the world counts at its
    arrival position). A robot that vanished (fault) never counts
    (docs/reference/model.md, "Readings of the paper")."""


class RobotLeader(Spec):
    """Robot ``id`` leads every robot, of whatever group."""

    type: Literal["robot"]
    id: Annotated[Int, Field(ge=0)]


Leader = Annotated[Union[VirtualLeader, RobotLeader], Field(discriminator="type")]


class CrashSpeeds(Spec):
    """A crash threshold per collision category, m/s; null (the default): never."""

    robot_robot: Pos | None = None
    robot_obstacle: Pos | None = None
    robot_wall: Pos | None = None


def _crash_speed_form(value: Any) -> str:
    return "per_category[mapping]" if isinstance(value, (dict, CrashSpeeds)) else "all[number]"


CrashSpeed = Annotated[
    Union[Annotated[Pos | None, Tag("all[number]")],
          Annotated[CrashSpeeds, Tag("per_category[mapping]")]],
    Discriminator(_crash_speed_form),
]
"""One threshold for every category, or a mapping; the tags (stripped from error
messages like every union-member name) keep a mapping's errors apart from a number's."""


class Collisions(Spec):
    crash_speed: CrashSpeed = None
    """Relative normal speed, m/s, above which a contact crashes its robot(s):
    one number (or null, never) for every category, or one per category."""
    debounce_steps: Annotated[Int, Field(ge=0)] = 5
    """Begins of a pair within this many steps of its last separation are one episode."""
    on_crash: Literal["stop", "continue"] = "stop"
    """What a crash does to its robot: ``stop`` (it stops actuating, stays as an
    obstacle and leaves the swarm, SPEC §1.6) or ``continue`` (the crash is counted
    in the report's ``crashes`` and the robot goes on)."""

    def crash_threshold(self, category: str) -> float | None:
        """The crash speed of ``category`` (``robot_robot``, ``robot_obstacle``,
        ``robot_wall``), m/s; None: contacts of that category never crash."""
        c = self.crash_speed
        return getattr(c, category) if isinstance(c, CrashSpeeds) else c


class Stall(Spec):
    steps: Annotated[Int, Field(ge=1, le=2**62)] = 500
    distance: NonNeg = 0.01
    """The run stalls when no active robot's net displacement over the last
    ``steps`` steps exceeds this, m."""


class Communication(Spec):
    range: Pos | None = None
    """Radius within which a robot hears another's position, m; none = everyone."""
    loss: Prob = 0.0
    """Probability that one position message is lost."""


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


def box_corners(ob: BoxObstacle) -> list[tuple[float, float]]:
    """The box's four corners, m, counter-clockwise (the vertices pymunk is given)."""
    hw, hh = ob.size[0] / 2, ob.size[1] / 2
    c, s = math.cos(ob.angle), math.sin(ob.angle)
    return [(ob.center[0] + c * x - s * y, ob.center[1] + s * x + c * y)
            for x, y in ((-hw, -hh), (hw, -hh), (hw, hh), (-hw, hh))]


def polygon_hull(ob: PolygonObstacle) -> list[tuple[float, float]]:
    """The convex hull pymunk makes of the points (its own ``cpConvexHull``)."""
    import pymunk

    return [tuple(v) for v in pymunk.Poly(None, [tuple(p) for p in ob.points]).get_vertices()]


def obstacle_center(ob) -> tuple[float, float]:
    """The point a moving or pushable obstacle turns about and its ``motion`` path
    starts at: a circle's or box's centre, a polygon's (convex hull's) centroid, m."""
    if isinstance(ob, PolygonObstacle):
        import pymunk

        c = pymunk.Poly(None, [tuple(p) for p in ob.points]).center_of_gravity
        return (float(c[0]), float(c[1]))
    return (float(ob.center[0]), float(ob.center[1]))


def _check_outline(key: str, pts: list[tuple[float, float]], smallest: float, rel: str) -> None:
    """A convex outline whose every edge and whose width (2 × area / longest edge)
    are at least ``smallest``: else the lidar's and pymunk's edge normals and
    closest points divide by (nearly) zero."""
    edges = [math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(pts, pts[1:] + pts[:1])]
    loc = [(x - pts[0][0], y - pts[0][1]) for x, y in pts]  # no cancellation far from 0
    area2 = abs(sum(a[0] * b[1] - b[0] * a[1] for a, b in zip(loc, loc[1:] + loc[:1])))
    width = area2 / max(edges) if len(pts) >= 3 and max(edges) > 0 else 0.0
    if len(pts) < 3 or not min(edges) >= smallest or not width >= smallest:
        raise ValueError(f"{key}: the outline is degenerate (shortest edge {min(edges):.4g} m, "
                         f"width {width:.4g} m); both must be at least {smallest:.4g} m "
                         f"({rel})")


class Learning(Spec):
    """Settings of the learning environments (``swarmphys.envs``, docs/guide/learning.md);
    ``swarmphys run`` ignores them. Term names are checked by the environment, whose
    registries they name (the core does not import it)."""

    observation: tuple[str, ...] = ("lidar", "target", "leader", "velocity")
    """Observation terms, in the order they are concatenated."""
    reward: dict[str, dict[str, Any]] = {}
    """Reward term name → its parameters (always including ``weight``); empty: the
    default reward."""
    residual: bool = False
    """Add the action to the behaviors' sum instead of replacing it."""
    keep_finished: bool = False
    """Finished robots stay agents with zero observations."""


NEUTRAL_DEFAULTS: dict[tuple[str, ...], Any] = {
    ("physics", "substep_rule"): "speed",
    ("physics", "contacts"): "rigid",
    ("robots", "lidar", "frame"): "world",
    ("robots", "lidar", "angle_start"): 0.0,
    ("robots", "lidar", "angle_end"): FULL_CIRCLE,
    ("robots", "name"): None,
    ("robots", "target"): None,
    ("robots", "waypoints"): None,
    ("robots", "behaviors"): None,
    ("leader", "scope"): "group",
    ("robots", "drive"): {"type": "holonomic"},
    ("robots", "formation", "heading"): 0.0,
    ("arena", "map"): None,
    ("arena", "resolution"): None,
    # the readings of the paper (docs/reference/model.md, "Readings of the paper")
    ("physics", "detection"): "substeps",
    ("robots", "clip"): "sum",
    ("leader", "over"): "active",
    ("collisions", "on_crash"): "stop",
    ("behaviors", "avoid_collision", "falloff"): "inverse",
    ("behaviors", "avoid_collision", "rays"): "closest",
    ("behaviors", "avoid_collision", "side"): "rays",
    ("robots", "behaviors", "avoid_collision", "falloff"): "inverse",
    ("robots", "behaviors", "avoid_collision", "rays"): "closest",
    ("robots", "behaviors", "avoid_collision", "side"): "rays",
}
"""Key path → default of keys added after scenario hashes were first written."""


def _drop_neutral(node: Any, path: tuple[str, ...], default: Any) -> None:
    """Delete ``path`` below ``node`` where it holds ``default``; a list on the way
    (groups of robots) is followed into each of its entries."""
    if isinstance(node, list):
        for item in node:
            _drop_neutral(item, path, default)
    elif isinstance(node, dict) and path[0] in node:
        if len(path) > 1:
            _drop_neutral(node[path[0]], path[1:], default)
        elif node[path[0]] == default:
            del node[path[0]]


def _robots_form(value: Any) -> str:
    return "groups[list]" if isinstance(value, (list, tuple)) else "group[mapping]"


RobotsSpec = Annotated[
    Union[Annotated[Robots, Tag("group[mapping]")],
          Annotated[Annotated[list[Robots], Field(min_length=1, max_length=MAX_GROUPS)],
                    Tag("groups[list]")]],
    Discriminator(_robots_form),
]
"""``robots``: one mapping (one group, as before groups existed) or a list of groups."""


class Scenario(Spec):
    """A complete, validated, immutable scenario: every key of a scenario file.

    Build one with [load_scenario][swarmphys.load_scenario] (a file) or
    [scenario_from_data][swarmphys.scenario_from_data] (a dict); every key,
    its default and its unit are in the [scenario format](scenario-format.md).
    A pydantic model: ``sc.robots.count``, ``sc.model_copy(update=...)`` for a
    changed copy (not validated again), ``Scenario.model_json_schema()`` for
    what ``swarmphys schema`` prints.
    """

    name: Name = "scenario"   # no control characters; file names: output.names.file_stem
    description: str = ""
    seed: Annotated[Int, Field(ge=0)] = 0
    dt: Annotated[Float, Field(ge=DT_MIN, le=10)] = 0.1
    """Control period, s (the paper's "step")."""
    max_steps: Annotated[Int, Field(ge=1)] = 10_000
    physics: Physics = Physics()
    arena: Arena = Arena()
    robots: RobotsSpec = Robots()
    """One group (a mapping) or a list of groups; robot ids run over the groups in order."""
    obstacles: Annotated[list[Obstacle], Field(max_length=MAX_OBSTACLE_SHAPES)] = []
    target: Target = Target()
    leader: Leader = VirtualLeader(type="virtual")
    behaviors: dict[str, dict[str, Any]] = Field(
        default={"avoid_collision": {"weight": 1.0}, "move_to_goal": {"weight": 0.2}},
        validate_default=True,
    )
    """Behavior name → its parameters (always including ``weight``); names
    come from the behavior registry, so the check happens in
    :meth:`_known_behaviors`."""
    collisions: Collisions = Collisions()
    stall: Stall = Stall()
    communication: Communication = Communication()
    faults: list[Fault] = []
    learning: Learning | None = None
    """Left out of the resolved data (and the hash) when absent."""

    @model_validator(mode="after")
    def _cross_checks(self) -> Scenario:
        n = self.robot_count
        if n > MAX_ROBOTS:
            raise ValueError(f"robots: {n:,} robots over the groups; at most {MAX_ROBOTS:,}")
        names: dict[str, int] = {}
        for k, name in enumerate(self.group_names()):
            if name in names:
                raise ValueError(f"robots.{k}.name: {name!r} is already the name of group "
                                 f"{names[name]}; group names must differ")
            names[name] = k
        over = getattr(self.leader, "over", "active")
        if over != "active" and (self.communication.range is not None
                                 or self.communication.loss > 0):
            raise ValueError(f"leader.over: {over} is a mean every robot knows; it needs "
                             f"communication: {{range: null, loss: 0}} (everyone hears everyone)")
        if isinstance(self.leader, RobotLeader) and self.leader.id >= n:
            raise ValueError(f"leader.id: {self.leader.id} is not a robot id (0..{n - 1})")
        for k, f in enumerate(self.faults):
            if getattr(f, "robot", None) is not None and f.robot >= n:
                raise ValueError(f"faults.{k}.robot: {f.robot} is not a robot id (0..{n - 1})")
        if self.physics.substep_rule == "closing" and self.physics.contacts == "rigid" and \
                len({(g.radius, g.mass) for g in self.groups}) > 1:   # kinematic: unused
            raise ValueError("physics.substep_rule: the closing rule's bound holds for robots "
                             "of one radius and one mass; these groups differ (use 'speed')")
        p = self.physics
        steered = [g.drive.type for g in self.groups if g.drive.type != "holonomic"]
        if p.substep_rule == "closing" and p.contacts == "rigid" and steered:
            raise ValueError(f"physics.substep_rule: closing bounds approaches of commands held "
                             f"in one direction for a step, and a {steered[0]} "
                             f"drive turns its command within the step; use speed")
        self._check_bounds()
        return self

    def _check_bounds(self) -> None:
        """The bounds that involve several keys (docs/reference/scenario-format.md, "Bounds")."""
        side = max(self.arena.size)
        smallest = RESOLUTION * side
        rel = f"{RESOLUTION:g} × the arena's larger side {side:g} m"

        def small(key: str, what: str, value: float) -> None:
            if not value >= smallest:
                raise ValueError(f"{key}: {what} {value:.4g} m is below {smallest:.4g} m "
                                 f"({rel}); doubles could not resolve it")

        for k, g in enumerate(self.groups):
            key = self.group_key(k)
            small(f"{key}.radius", "radius", g.radius)
            step = g.max_speed * self.dt
            if step > STEP_REACH * side:
                raise ValueError(
                    f"{key}.max_speed: {g.max_speed:g} m/s × dt {self.dt:g} s = "
                    f"{step:.4g} m per step, more than {STEP_REACH:g} × the arena's larger "
                    f"side ({STEP_REACH * side:.4g} m)")
        window = self.stall.steps
        if window < self.max_steps:
            need = (window + 1) * self.robot_count * 16
            if need > MAX_STALL_BYTES:
                most = MAX_STALL_BYTES // (16 * self.robot_count) - 1
                raise ValueError(
                    f"stall.steps: {window} steps of {self.robot_count} robots' positions "
                    f"need {need / 2**30:.3g} GiB; at most 1 GiB, so stall.steps ≤ {most} "
                    f"(or ≥ max_steps, which needs none)")
        shapes = 0
        for k, ob in enumerate(self.obstacles):
            key = f"obstacles.{k}"
            if isinstance(ob, CircleObstacle):
                small(f"{key}.radius", "radius", ob.radius)
            elif isinstance(ob, BoxObstacle):
                small(f"{key}.size", "side", min(ob.size))
                _check_outline(f"{key}.size", box_corners(ob), smallest, rel)
            elif isinstance(ob, PolygonObstacle):
                _check_outline(f"{key}.points", polygon_hull(ob), smallest, rel)
            elif isinstance(ob, WallObstacle):
                small(f"{key}.thickness", "thickness", ob.thickness)
                for i, (a, b) in enumerate(zip(ob.points, ob.points[1:])):
                    length = math.hypot(b[0] - a[0], b[1] - a[1])
                    if not length >= smallest:
                        raise ValueError(
                            f"{key}.points: points {i + 1} and {i + 2} are {length:.4g} m "
                            f"apart; a wall segment must be at least {smallest:.4g} m long "
                            f"({rel})")
            elif isinstance(ob, RandomObstacles):
                small(f"{key}.random.size", "size", ob.random.size_range[0])
                self._check_region(f"{key}.random.region", ob.random.region)
            if isinstance(ob, (CircleObstacle, BoxObstacle, PolygonObstacle)):
                self._check_solid(key, ob, smallest, rel)
            if isinstance(ob, WallObstacle):
                shapes += len(ob.points) - 1
            elif isinstance(ob, RandomObstacles):
                shapes += ob.random.count
            else:
                shapes += 1
        if shapes > MAX_OBSTACLE_SHAPES:
            raise ValueError(f"obstacles: {shapes:,} shapes (a wall of k points is k − 1); "
                             f"at most {MAX_OBSTACLE_SHAPES:,}")

    def _check_region(self, key: str, region) -> None:
        """A random entry's region lies inside the arena: obstacles placed beyond it
        would stand outside the border, where no robot goes (no clipping: a region
        that leaves the arena is a mistake to say, not to guess at)."""
        if region is None:
            return
        w, h = self.arena.size
        (x0, y0), (x1, y1) = region
        if not (0 <= x0 and 0 <= y0 and x1 <= w and y1 <= h):
            raise ValueError(f"{key}: [[{x0:g}, {y0:g}], [{x1:g}, {y1:g}]] is not inside the "
                             f"{w:g} × {h:g} m arena [[0, 0], [{w:g}, {h:g}]]; the obstacles "
                             f"would lie outside it")

    def _check_solid(self, key: str, ob, smallest: float, rel: str) -> None:
        if ob.pushable is not None and self.physics.contacts == "kinematic":
            raise ValueError(f"{key}.pushable: with physics.contacts: kinematic nothing pushes "
                             f"back, so no robot could push it; use contacts: rigid")
        m = ob.motion
        if m is not None and m.waypoints is not None:
            pts = [obstacle_center(ob), *m.waypoints]
            length = sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(pts, pts[1:]))
            if not length >= smallest:
                raise ValueError(f"{key}.motion.waypoints: the path from the obstacle's "
                                 f"centre through the waypoints is {length:.4g} m long; at "
                                 f"least {smallest:.4g} m ({rel})")

    @field_validator("behaviors", mode="after")
    @classmethod
    def _known_behaviors(cls, v: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
        """Names come from the behavior registry, so the check happens here."""
        return _validated_behaviors(v)

    # -- derived -----------------------------------------------------------

    @property
    def groups(self) -> tuple[Robots, ...]:
        """The robot groups in id order: the ``robots`` list, or the one mapping."""
        r = self.robots
        return tuple(r) if isinstance(r, list) else (r,)

    @property
    def grouped(self) -> bool:
        """``robots`` is a list of groups (then the report and the events CSV name each
        robot's group); a mapping is one group, as before groups existed."""
        return isinstance(self.robots, list)

    @property
    def robot_count(self) -> int:
        """Robots over every group."""
        return sum(g.count for g in self.groups)

    def group_key(self, k: int) -> str:
        """Dotted key of group ``k`` (``robots`` for a mapping, ``robots.k`` in a list)."""
        return f"robots.{k}" if self.grouped else "robots"

    def group_names(self) -> list[str]:
        """Each group's name: its ``name``, else ``group<k>``."""
        return [g.name if g.name is not None else f"group{k}"
                for k, g in enumerate(self.groups)]

    def group_view(self, k: int) -> Scenario:
        """Group ``k`` as a one-group scenario: its robots, its target (else the
        scenario's) and its behaviors (else the scenario's); the rest shared. The
        scenario itself when it is one mapping."""
        if not self.grouped:
            return self
        g = self.groups[k]
        return self.model_copy(update={
            "robots": g, "target": g.target if g.target is not None else self.target,
            "behaviors": g.behaviors if g.behaviors is not None else self.behaviors})

    def group_target(self, k: int) -> Target:
        """Group ``k``'s target: its own, else the scenario's."""
        g = self.groups[k]
        return g.target if g.target is not None else self.target

    @property
    def max_rays(self) -> int:
        """The most lidar rays of any group (readings arrays have this many columns)."""
        return max(g.lidar.rays for g in self.groups)

    def weights(self) -> dict[str, float]:
        """Behavior name → weight, as resolved."""
        return {name: float(p["weight"]) for name, p in self.behaviors.items()}

    def to_data(self) -> dict[str, Any]:
        """Plain JSON-able data of the resolved scenario (defaults filled in).

        Keys in :data:`NEUTRAL_DEFAULTS` are left out while at their default, so
        a scenario that does not use a newer key has the data, and so the hash
        and the trajectory file, it had before the key existed (``sweep
        --resume`` compares hashes); loading the data gives the same scenario.
        So are an obstacle's ``motion`` and ``pushable`` while unset.
        """
        data = self.model_dump(mode="json")
        for path, default in NEUTRAL_DEFAULTS.items():
            _drop_neutral(data, path, default)
        if data["learning"] is None:
            del data["learning"]
        for ob in data["obstacles"]:
            for key in ("motion", "pushable"):
                if key in ob and ob[key] is None:
                    del ob[key]
        return data

    def digest(self) -> str:
        """SHA-256 of the resolved scenario, independent of key order and formatting;
        with ``arena.map``, of the map file's bytes too (not only its path)."""
        data = self.to_data()
        walls = self.arena.map_walls()
        if walls is not None:  # the map's pixels, not only its path
            data["arena"]["map_sha256"] = walls.sha256
        blob = json.dumps(data, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(blob.encode()).hexdigest()

    def substeps(self, speed: float | None = None) -> int:
        """Physics substeps for a control step in which no body is faster than
        ``speed`` m/s (default ``max_speed``, the bound for the whole run) (SPEC §1.5):
        the ``speed`` rule, ``ceil(2 v dt / (max_overlap r))`` at least
        ``physics.substeps`` (:func:`swarmphys.core.substeps.speed_rule`, where every
        substep rule is, says why).
        """
        return speed_rule(self, speed)
