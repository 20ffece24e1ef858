"""What a scenario can say: the format (pydantic models), reading YAML and ``--set``,
the JSON Schema, the built-in scenarios, seeding, and the behavior registry the
``behaviors`` section names (with the built-in behaviors)."""
