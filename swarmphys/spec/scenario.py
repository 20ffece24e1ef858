"""The scenario: validated, immutable, pure data (SPEC §2).

Every key of the YAML format is a field here; unknown keys are errors.
Units are SI (m, s, kg, N); the world frame has its origin at the arena's
lower-left corner, y up, angles counter-clockwise in radians.

This module holds the top-level :class:`Scenario` and its checks that span sections;
each section's models live in a sibling module (``spec/robots.py``, ``spec/obstacles.py``,
…, docs/reference/layout.md), the bounds in :mod:`swarmphys.spec.limits`. Every one of
their names is importable from here too. Reading files and ``--set`` overrides lives
in :mod:`swarmphys.spec.loading`; this module only says what a valid scenario is.
"""

from __future__ import annotations

import hashlib
import json
import math
from typing import Annotated, Any, Union

from pydantic import Discriminator, Field, Tag, field_validator, model_validator

from ..core.physics.substeps import MAX_SUBSTEPS, speed_rule
from .arena import Arena, ArenaSide
from .faults import (
    FailFault,
    Fault,
    LeaderLossFault,
    LidarDegradeFault,
    LidarOffFault,
    MotorWeakFault,
    VanishFault,
)
from .fields import Float, Gain, Int, Name, NonNeg, Pos, Prob, Spec, Vec2, Weight
from .geometry import box_corners, check_outline, obstacle_center, polygon_hull
from .learning import Learning
from .limits import (
    ARENA_MAX,
    ARENA_MIN,
    COLLISION_SLOP_FRACTION,
    DT_MIN,
    FULL_CIRCLE,
    FULL_CIRCLE_TOLERANCE,
    MASS_MAX,
    MASS_MIN,
    MAX_ANGULAR_SPEED,
    MAX_GAIN,
    MAX_GROUPS,
    MAX_LENGTH,
    MAX_OBSTACLE_SHAPES,
    MAX_POLYGON_POINTS,
    MAX_RAYS,
    MAX_ROBOTS,
    MAX_STALL_BYTES,
    MAX_WAYPOINTS,
    MAX_WEIGHT,
    MIN_FIELD_OF_VIEW,
    RESOLUTION,
    STEP_REACH,
)
from .migration import NEUTRAL_DEFAULTS, drop_neutral
from .obstacles import (
    BoxObstacle,
    CircleObstacle,
    Motion,
    Obstacle,
    PolygonObstacle,
    Pushable,
    RandomObstacles,
    RandomPlacement,
    WallObstacle,
)
from .physics import Physics
from .robots import (
    AngularSpeed,
    CircleFormation,
    DifferentialDrive,
    Drive,
    ExplicitFormation,
    Formation,
    GridFormation,
    HolonomicDrive,
    Lidar,
    LineFormation,
    RandomFormation,
    Robots,
    Target,
    UnicycleDrive,
    validated_behaviors,
)
from .task import (
    Collisions,
    Communication,
    CrashSpeed,
    CrashSpeeds,
    Leader,
    RobotLeader,
    Stall,
    VirtualLeader,
)

__all__ = [
    "MAX_SUBSTEPS",
    "Arena",
    "ArenaSide",
    "FailFault",
    "Fault",
    "LeaderLossFault",
    "LidarDegradeFault",
    "LidarOffFault",
    "MotorWeakFault",
    "VanishFault",
    "Float",
    "Gain",
    "Int",
    "Name",
    "NonNeg",
    "Pos",
    "Prob",
    "Spec",
    "Vec2",
    "Weight",
    "box_corners",
    "check_outline",
    "obstacle_center",
    "polygon_hull",
    "Learning",
    "ARENA_MAX",
    "ARENA_MIN",
    "COLLISION_SLOP_FRACTION",
    "DT_MIN",
    "FULL_CIRCLE",
    "FULL_CIRCLE_TOLERANCE",
    "MASS_MAX",
    "MASS_MIN",
    "MAX_ANGULAR_SPEED",
    "MAX_GAIN",
    "MAX_GROUPS",
    "MAX_LENGTH",
    "MAX_OBSTACLE_SHAPES",
    "MAX_POLYGON_POINTS",
    "MAX_RAYS",
    "MAX_ROBOTS",
    "MAX_STALL_BYTES",
    "MAX_WAYPOINTS",
    "MAX_WEIGHT",
    "MIN_FIELD_OF_VIEW",
    "RESOLUTION",
    "STEP_REACH",
    "NEUTRAL_DEFAULTS",
    "drop_neutral",
    "BoxObstacle",
    "CircleObstacle",
    "Motion",
    "Obstacle",
    "PolygonObstacle",
    "Pushable",
    "RandomObstacles",
    "RandomPlacement",
    "WallObstacle",
    "Physics",
    "AngularSpeed",
    "CircleFormation",
    "DifferentialDrive",
    "Drive",
    "ExplicitFormation",
    "Formation",
    "GridFormation",
    "HolonomicDrive",
    "Lidar",
    "LineFormation",
    "RandomFormation",
    "Robots",
    "Target",
    "UnicycleDrive",
    "Collisions",
    "Communication",
    "CrashSpeed",
    "CrashSpeeds",
    "Leader",
    "RobotLeader",
    "Stall",
    "VirtualLeader",
    "RobotsSpec",
    "Scenario",
]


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
                check_outline(f"{key}.size", box_corners(ob), smallest, rel)
            elif isinstance(ob, PolygonObstacle):
                check_outline(f"{key}.points", polygon_hull(ob), smallest, rel)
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
        return validated_behaviors(v)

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
            drop_neutral(data, path, default)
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
        ``physics.substeps`` (:func:`swarmphys.core.physics.substeps.speed_rule`, where every
        substep rule is, says why).
        """
        return speed_rule(self, speed)
