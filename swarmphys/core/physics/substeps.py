"""How many physics substeps a control step takes (SPEC §1.5): every substep rule.

pymunk moves bodies before it detects contacts, so a contact that begins in a
substep of length h shows an overlap as large as the approach in that substep:
approach speed × h. Each rule bounds that approach, for its contact model:

- ``speed`` (rigid contacts, ``physics.substep_rule: speed``): any two robots could
  meet head-on at twice the fastest speed V of the step (:func:`speed_bound`), so
  ``n = max(physics.substeps, ceil(2 V dt / (max_overlap r)))`` (:func:`speed_rule`);
- ``closing`` (``physics.substep_rule: closing``): only approaches that can become a
  contact within the step count; A, the fastest of them, comes from
  :class:`swarmphys.core.physics.closing.ClosingRule`, and
  ``n = max(physics.substeps, ceil(A dt / (max_overlap r)), ceil(2 V dt / r))``
  (:func:`closing_rule`);
- kinematic contacts (``physics.contacts: kinematic``): substeps only serve detection,
  so no robot moves more than half a radius in one, ``n = max(1, ceil(2 v dt / r))``
  with v the fastest applied speed, and 1 with ``physics.detection: step``
  (:func:`detection_rule`).

Every rule stops at :data:`MAX_SUBSTEPS`. r is the smallest radius, dt the control
period. The rules are arithmetic on numbers the callers measure (the simulation, the
closing rule, the kinematic world), so this module imports no other of the project
but the kernels' declaration: the scenario's whole-run bound
(:meth:`swarmphys.Scenario.substeps`) uses it too.
"""

from __future__ import annotations

import math

import numpy as np

from ...jit import kernel

MAX_SUBSTEPS = 1000
"""Upper limit of substeps per step, whatever the speeds."""


def speed_rule(scenario, speed: float | None = None) -> int:
    """Physics substeps for a control step in which no body is faster than
    ``speed`` m/s (default ``max_speed``, the bound for the whole run) (SPEC §1.5);
    with groups, the fastest group's ``max_speed`` and the smallest radius.

    pymunk moves bodies before it detects contacts, so a contact that
    begins in a substep stays unresolved until the next one: the overlap
    two robots show is as large as their relative motion in one substep.
    Two robots at speed ``v`` head-on close at ``2 v``; the bound keeps
    that below ``physics.max_overlap`` radii per substep,
    ``ceil(2 v dt / (max_overlap r))``, which also keeps a body from moving
    more than half a radius (no tunnelling, SPEC §1.5) even when contacts
    double its speed.
    """
    v = max(g.max_speed for g in scenario.groups) if speed is None else speed
    r = min(g.radius for g in scenario.groups)
    x = 2.0 * v * scenario.dt / (scenario.physics.max_overlap * r) - 1e-12
    needed = math.ceil(x) if x < MAX_SUBSTEPS else MAX_SUBSTEPS  # also for inf, NaN
    return min(max(scenario.physics.substeps, needed), MAX_SUBSTEPS)


@kernel
def speed_bound(velocities, command):
    """Fastest speed any body has or is commanded this step, m/s.

    The actuator only brings a robot toward its command, so within the step
    no robot outruns the larger of the two, and contacts only exchange it.
    """
    fastest = 0.0
    for i in range(velocities.shape[0]):
        fastest = max(fastest, np.hypot(velocities[i, 0], velocities[i, 1]))
    for i in range(command.shape[0]):
        fastest = max(fastest, np.hypot(command[i, 0], command[i, 1]))
    return fastest


def closing_rule(approach: float, speed: float, dt: float, radius: float,
                 max_overlap: float, minimum: int) -> int:
    """n = max(minimum, ceil(approach dt / (max_overlap r)), ceil(2 speed dt / r)), at most
    :data:`MAX_SUBSTEPS`: an impact at ``approach`` m/s overlaps by at
    most ``max_overlap`` r, and no body at ``speed`` moves more than r / 2 per substep."""
    return _closing_rule(approach, speed, dt, radius, max_overlap, minimum)


@kernel
def _closing_rule(approach, speed, dt, radius, max_overlap, minimum):
    needed = max(math.ceil(approach * dt / (max_overlap * radius) - 1e-12),
                 math.ceil(2.0 * speed * dt / radius - 1e-12))
    return min(max(minimum, needed), MAX_SUBSTEPS)


def detection_rule(fastest: float, dt: float, radius: float, once: bool) -> int:
    """Substeps a kinematic step needs so that no robot moves more than half a radius
    in one: ``max(1, ceil(2 v dt / r))``, v = ``fastest`` the fastest applied speed, m/s;
    1 when ``once`` (``physics.detection: step``, the Pygame loop: move, then test
    overlaps), whatever ``fastest``."""
    if once:
        return 1
    needed = math.ceil(2.0 * fastest * dt / radius - 1e-12)
    return min(max(1, needed), MAX_SUBSTEPS)
