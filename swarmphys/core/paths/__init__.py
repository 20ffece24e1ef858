"""How a step is taken: the step paths' protocol and state (``step_paths``)
and the fast paths (the small-swarm step, the compiled whole run and the
compiled step), each the general step's numbers bit for bit."""
