"""What a run records: collision events, metrics, observers, the
trajectory and its snapshots."""
