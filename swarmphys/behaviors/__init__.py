"""The behaviors (eq. 1): what each robot computes from what it observes
(:class:`~swarmphys.sensing.observations.Observations`). ``builtin`` holds
the paper's three, registered in :mod:`swarmphys.spec.behaviors`."""
