"""What a run writes: the safe writers every layer uses (:mod:`.files`) and the
report (:mod:`.report`, SPEC §4)."""
