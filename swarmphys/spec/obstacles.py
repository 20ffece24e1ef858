"""The ``obstacles`` list: circles, boxes, polygons, walls and random placements, and
what makes a solid one move (``motion``) or yield (``pushable``)."""

from __future__ import annotations

from typing import Annotated, Any, Literal, Union

from pydantic import Discriminator, Field, Tag, field_validator, model_validator

from .fields import Float, Int, NonNeg, Pos, Spec, Vec2
from .limits import MASS_MAX, MASS_MIN, MAX_ANGULAR_SPEED, MAX_OBSTACLE_SHAPES, MAX_POLYGON_POINTS
from .robots import RandomFormation


class Motion(Spec):
    """A kinematic obstacle's motion (:mod:`swarmphys.core.physics.obstacles`): along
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
    """A dynamic obstacle robots can shove (:mod:`swarmphys.core.physics.obstacles`); the floor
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
    (:mod:`swarmphys.core.physics.placement`): clear of each other, of the other obstacles and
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

