"""What a run writes: the safe writers every layer uses (:mod:`.files`), the
report (:mod:`.report`, SPEC §4) and the events CSV (:mod:`.events`)."""
