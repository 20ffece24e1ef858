"""Drawing a run: frames (:mod:`.draw`), the live viewer and the video recorder; the
only place pygame is imported."""
