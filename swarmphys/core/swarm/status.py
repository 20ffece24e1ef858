"""A robot's status and why a run ended: small vocabularies shared by the engine,
the reports and the drawing (which therefore need not import the engine).

==============  ====  ==========================================================
Status          code  meaning
==============  ====  ==========================================================
``ACTIVE``      0     in the swarm: senses, actuates, counts for the leader
``ARRIVED``     1     reached the target and left the swarm (``on_arrival``
                      ``remove`` or ``stop``; ``continue`` keeps it ACTIVE)
``CRASHED``     2     a contact above ``collisions.crash_speed``: a static obstacle
``FAILED``      3     a ``fail``, ``vanish`` or ``leader_loss`` fault
==============  ====  ==========================================================

End reasons, Gymnasium's split: a run is *terminated* when the swarm has
nothing left to do, *truncated* when a limit stopped it first.

===============  ==========  ================================================
end reason       kind        when
===============  ==========  ================================================
``all_done``     terminated  no robot is active (arrived, crashed or failed)
``all_arrived``  terminated  every active robot has arrived (``continue``)
``max_steps``    truncated   ``max_steps`` steps have run
``stall``        truncated   no active robot moved more than ``stall.distance``
                             m over the last ``stall.steps`` steps
``non_finite``   failed      a command or a robot's state was not finite
===============  ==========  ================================================
"""

from __future__ import annotations

from enum import IntEnum


class Status(IntEnum):
    """A robot's status: one code per robot in [Simulation.status][swarmphys.Simulation].

    Only ACTIVE robots sense, actuate and count for the leader (eq. 3).

    | code | name | the robot |
    |---|---|---|
    | 0 | `ACTIVE` | is in the swarm |
    | 1 | `ARRIVED` | reached the target and left the swarm (1) |
    | 2 | `CRASHED` | hit something faster than `collisions.crash_speed`; now an obstacle |
    | 3 | `FAILED` | was taken by a `fail`, `vanish` or `leader_loss` fault |

    (1) With `on_arrival: remove` or `stop`. With `continue` an arrived robot
    stays ACTIVE: its arrival is only counted (`arrival_step`).
    """

    ACTIVE = 0
    ARRIVED = 1
    """Reached the target and left the swarm (``on_arrival: remove`` or ``stop``)."""
    CRASHED = 2
    FAILED = 3


ACTIVE = int(Status.ACTIVE)
"""``Status.ACTIVE`` as a plain int: comparing an array with an IntEnum member is slower."""

ALL_DONE = "all_done"
ALL_ARRIVED = "all_arrived"
MAX_STEPS = "max_steps"
STALL = "stall"
NON_FINITE = "non_finite"
"""Not an end the swarm reached: the run failed (``SimulationError``), neither
terminated nor truncated."""

TERMINATED = frozenset({ALL_DONE, ALL_ARRIVED})
"""End reasons after which the swarm had nothing left to do."""
TRUNCATED = frozenset({MAX_STEPS, STALL})
"""End reasons that cut a run short."""
END_REASONS = (ALL_DONE, ALL_ARRIVED, MAX_STEPS, STALL)
"""Every end reason a report can give, in the order the end rules are checked."""
