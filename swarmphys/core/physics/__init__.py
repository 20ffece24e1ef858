"""The physical world: the pymunk space and the robots' bodies (``bodies``),
built from a scenario (``world``), their drives, the obstacles, the
kinematic contact model and the substep rules."""
