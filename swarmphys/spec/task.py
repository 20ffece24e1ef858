"""The run's rules besides the robots: the ``leader``, ``collisions`` (when a contact
crashes), the ``stall`` rule and ``communication``."""

from __future__ import annotations

from typing import Annotated, Any, Literal, Union

from pydantic import Discriminator, Field, Tag

from .fields import Int, NonNeg, Pos, Prob, Spec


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
