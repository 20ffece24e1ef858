"""The stepping core: the world and its robots, status and end rules, controller,
leaders, faults, contacts and events, metrics, observers (timing, trajectory
recording) and :class:`~swarmphys.core.simulation.Simulation`, which runs the
phases of SPEC §1."""
