"""The events CSV of a run (``swarmphys run --events``), written as the run goes.

The rows come from the core's :class:`~swarmphys.core.records.events.EventFeed` (fault rows
and collision events, keyed by :data:`~swarmphys.core.records.events.EVENT_COLUMNS`); this
module only writes them, through the safe writers of :mod:`swarmphys.output.files`.
"""

from __future__ import annotations

import csv

from ..core.records.events import EVENT_COLUMNS, EventFeed
from . import files as output


class EventStream(EventFeed):
    """Writes event rows to a CSV as they happen, so a long run's output survives
    a kill: at most ``flush_seconds`` of rows are lost.

    Attach it to a simulation (``sim.attach(stream)``) or pass ``stream.write``
    as ``event_sink``; when the simulation is reset the file starts again.
    Close (or use as a context manager) at the end. ``rows`` counts the rows written.
    The file is a journal, written in place (:func:`swarmphys.output.files.open_stream`);
    a write that fails (a full disk) raises :class:`~swarmphys.output.files.OutputError`
    naming ``what`` (default: the path).
    """

    def __init__(self, path: str, flush_seconds: float = 1.0, what: str | None = None,
                 columns: tuple[str, ...] = EVENT_COLUMNS) -> None:
        """columns: the CSV's columns (:func:`event_columns` of the scenario)."""
        import time

        self._clock = time.monotonic
        self.what = what or path
        self._fh = output.open_stream(path, "w", self.what)
        self._w = csv.DictWriter(self._fh, fieldnames=columns)
        try:
            self._header()
        except BaseException:
            try:
                self._fh.close()
            except OSError:  # the header that could not be written is still buffered
                pass
            raise
        self.flush_seconds = flush_seconds
        self._last = self._clock()
        self.rows = 0
        super().__init__(self.write)

    def on_phase(self, sim, phase: str) -> None:
        if phase == "reset" and self.rows:
            self.reset()  # the file describes the run from step 0, not one abandoned
        super().on_phase(sim, phase)

    def _header(self) -> None:
        with output.converted(self.what):
            self._w.writeheader()
            self._fh.flush()

    def write(self, rows: list[dict]) -> None:
        """Append rows (dicts keyed by :data:`EVENT_COLUMNS`)."""
        with output.converted(self.what):
            if rows:
                self._w.writerows(rows)
                self.rows += len(rows)
            if self._clock() - self._last >= self.flush_seconds:
                self._fh.flush()
                self._last = self._clock()

    def reset(self) -> None:
        """Start the file again (header only), for a run restarted from step 0."""
        with output.converted(self.what):
            if self._fh.seekable():
                self._fh.seek(0)
                self._fh.truncate()
        self._header()
        self.rows = 0

    def close(self) -> None:
        if not self._fh.closed:
            with output.converted(self.what):  # a failed flush still releases the file
                self._fh.close()

    def __enter__(self) -> EventStream:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
