"""The swarm: who the robots are (groups, status, starting formation), what
each steers by (goals, leader, the controller), what fails (faults) and
when a run ends (end rules)."""
