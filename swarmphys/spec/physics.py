"""The ``physics`` section: substeps, the solver and the contact model (SPEC §1.5)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from ..core.physics.substeps import MAX_SUBSTEPS
from .fields import Float, Int, Spec
from .limits import COLLISION_SLOP_FRACTION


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
    bound; a swarm moving together pays only ``substeps``
    (:mod:`swarmphys.core.physics.closing`)."""
    contacts: Literal["rigid", "kinematic"] = "rigid"
    """``rigid``: robots are force-driven rigid bodies and contacts push back
    (SPEC §1.4–1.5). ``kinematic``: the class of the paper's own simulator,
    each active robot's position advances by exactly its clipped command × dt,
    overlaps are contacts and nothing pushes back (:mod:`swarmphys.core.physics.contacts`);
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
