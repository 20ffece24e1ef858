"""The results file of a sweep: a CSV journal, one tidy row per run, that survives ``kill -9``.

Layout: the swept parameters (one column each, named by the exact dotted key,
cells written as the YAML text ``--set`` takes), then ``seed``, then every
column of :func:`swarmphys.report.flat_metrics`. Each finished row is written
with one ``write`` and flushed to the operating system at once, so killing the
sweep (``kill -9``) can only leave a truncated *last* line;
:func:`open_for_resume` cuts it off and :func:`read_results` ignores it. The
file is fsync'ed at most once a second and on close: a power cut or an OS
crash loses at most the last second of rows, which ``--resume`` runs again
(an fsync per row cost a 10,000-run sweep 8 s of its parent's time).
"""

from __future__ import annotations

import csv
import io
import os
import stat
import time
from typing import Any

from . import output
from .errors import UsageError


def cell(value: Any) -> str:
    """A metric as CSV text: ``None`` → empty, floats in their shortest exact form."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


def _line(cells: list[str]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(cells)
    return buf.getvalue()


class ResultsWriter:
    """Appends rows to a results file; each row is in the operating system's hands (safe
    from a killed process) before :meth:`append` returns, and on disk within
    ``sync_seconds``."""

    def __init__(self, path: str, columns: list[str], *, sync_seconds: float = 1.0) -> None:
        self.path = path
        self.columns = list(columns)
        self.sync_seconds = sync_seconds
        self.what = f"--out {path}"
        self._fh = output.open_stream(path, "a", self.what)
        self._regular = stat.S_ISREG(os.fstat(self._fh.fileno()).st_mode)  # a FIFO has no fsync
        self._synced = time.monotonic()
        self._dirty = False

    def _write(self, text: str) -> None:
        with output.converted(self.what):
            self._fh.write(text)
            self._fh.flush()
        self._dirty = True
        if time.monotonic() - self._synced >= self.sync_seconds:
            self.sync()

    def sync(self) -> None:
        """Put every row written so far on disk."""
        if self._dirty and self._regular:
            with output.converted(self.what):
                os.fsync(self._fh.fileno())
        self._dirty = False
        self._synced = time.monotonic()

    def write_header(self) -> None:
        self._write(_line(self.columns))

    def append(self, cells: dict[str, str]) -> None:
        """Write one row of already formatted cells (missing columns are empty)."""
        self._write(_line([cells.get(c, "") for c in self.columns]))

    def close(self) -> None:
        if not self._fh.closed:
            try:
                self.sync()
            finally:
                self._fh.close()

    def __enter__(self) -> ResultsWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _complete_text(path: str) -> tuple[str, int]:
    """The file's text up to its last newline, and the byte length of that part."""
    with open(path, "rb") as fh:
        blob = fh.read()
    end = blob.rfind(b"\n") + 1
    return blob[:end].decode("utf-8"), end


def create(path: str, columns: list[str]) -> ResultsWriter:
    """Start a new results file with its header."""
    writer = ResultsWriter(path, columns)
    writer.write_header()
    return writer


def header_only(path: str, columns: list[str]) -> bool:
    """Whether ``path`` holds exactly the header of a results file with these columns."""
    with open(path, "rb") as fh:
        return fh.read() == _line(columns).encode()


def open_for_resume(path: str, columns: list[str]) -> tuple[ResultsWriter, list[dict[str, str]]]:
    """Open an existing results file to append to, after checking its header.

    Returns the writer and the complete rows already in the file (cells as
    text). A truncated last line (a run cut off by ``kill -9`` mid-write) is
    removed from the file first. Raises :class:`UsageError` if the file was
    written with other columns (another grid, or another swarmphys).
    """
    try:
        text, end = _complete_text(path)
    except UnicodeDecodeError:
        raise UsageError(f"--resume {path}: not a UTF-8 CSV file") from None
    header_line = _line(columns)
    if not text:  # killed while writing the header, or not a journal at all
        with open(path, "rb") as fh:
            if not header_line.encode().startswith(fh.read()):
                raise UsageError(f"--resume {path}: not a sweep results file")
        _truncate(path, 0)
        return create(path, columns), []
    reader = csv.reader(io.StringIO(text))
    header = next(reader)
    if header != list(columns):
        raise UsageError(
            f"--resume {path}: the file has the columns {_brief(header)}, but this sweep "
            f"writes {_brief(columns)}: it comes from a different grid (or swarmphys version). "
            "Use another --out, or rerun the original command.")
    if os.path.getsize(path) != end:
        _truncate(path, end)
    rows = []
    for lineno, fields in enumerate(reader, start=2):
        if len(fields) != len(header):
            raise UsageError(f"--resume {path}: line {lineno} has {len(fields)} fields, "
                             f"expected {len(header)}: the file is not a sweep journal")
        rows.append(dict(zip(header, fields)))
    return ResultsWriter(path, columns), rows


def _truncate(path: str, size: int) -> None:
    with open(path, "r+b") as fh:
        fh.truncate(size)
        fh.flush()
        os.fsync(fh.fileno())


def _brief(columns: list[str]) -> str:
    if "seed" in columns:
        params = columns[: columns.index("seed")]
        return "[" + ", ".join(params) + ", seed, ...]"
    return "[" + ", ".join(columns[:6]) + (", ...]" if len(columns) > 6 else "]")


def param_columns(df) -> list[str]:
    """The swept parameters of a results table: the columns before ``seed``."""
    cols = list(df.columns)
    if "seed" not in cols:
        raise UsageError("not a sweep results table: it has no 'seed' column")
    return cols[: cols.index("seed")]


def read_results(path: str | os.PathLike):
    """A results file as a :class:`pandas.DataFrame`, rows sorted by (parameters, seed).

    Sorting makes the table independent of the order in which runs finished,
    so serial, ``--jobs`` and Dask sweeps read back identical (but for
    ``wall_time_s``). A truncated last line is ignored. Empty metric cells
    (no arrival) are NaN.
    """
    import pandas as pd

    path = os.fspath(path)
    try:
        text, _ = _complete_text(path)
    except FileNotFoundError:
        raise UsageError(f"{path}: file not found") from None
    except IsADirectoryError:
        raise UsageError(f"{path}: is a directory, expected a results CSV") from None
    except UnicodeDecodeError:
        raise UsageError(f"{path}: not a UTF-8 CSV file") from None
    if not text.strip():
        raise UsageError(f"{path}: empty file, expected a sweep results CSV")
    try:
        df = pd.read_csv(io.StringIO(text))
    except (pd.errors.ParserError, ValueError) as e:
        raise UsageError(f"{path}: not a readable CSV: {e}") from None
    keys = param_columns(df) + ["seed"]
    try:
        df = df.sort_values(keys, kind="stable")
    except TypeError:  # a column mixing numbers and text: keep the file's order
        pass
    return df.reset_index(drop=True)


PAPER_NAMES = {
    "behaviors.avoid_collision.weight": "w1",
    "behaviors.move_to_goal.weight": "w2",
    "behaviors.keep_distance.weight": "w3",
}
"""The paper's names of the behavior weights (eq. 4; w3 of eq. 2)."""

METRIC_LABELS = {
    "arrived": "robots arrived",
    "crashed": "robots crashed",
    "failed": "robots failed",
    "first_arrival_step": "first arrival step",
    "last_arrival_step": "last arrival step (steps to the goal)",
    "collision_events": "collision events",
    "collision_episodes": "collision episodes",
    "min_robot_separation": "min robot gap (m)",
    "mean_speed": "mean speed (m/s)",
    "wall_time_s": "wall time (s)",
}

SUMMARY_METRICS = ("arrived", "last_arrival_step", "collision_events", "collision_episodes",
                   "crashed", "steps")


def label(column: str) -> str:
    """A readable axis or table label: ``w1 (avoid_collision.weight)``, the last two parts
    of other dotted keys, plain words for metrics."""
    short = ".".join(column.split(".")[-2:])
    if column in PAPER_NAMES:
        return f"{PAPER_NAMES[column]} ({short})"
    if "." in column:
        return short
    return METRIC_LABELS.get(column, column.replace("_", " "))


def resolve_column(df, name: str) -> str:
    """A column of ``df`` named exactly, by the paper's w1/w2/w3, or by a unique dotted suffix
    (``move_to_goal.weight``)."""
    columns = [str(c) for c in df.columns]
    if name in columns:
        return name
    alias = {v: k for k, v in PAPER_NAMES.items()}.get(name)
    if alias in columns:
        return alias
    matches = [c for c in columns if c.endswith("." + name)]
    if len(matches) == 1:
        return matches[0]
    hint = f" (it matches {', '.join(matches)})" if matches else ""
    raise UsageError(f"no column {name!r}{hint}; parameters: "
                     f"{', '.join(param_columns(df)) or '-'}; metrics: "
                     f"{', '.join(columns[len(param_columns(df)) + 1:])}")


def summary(df, metrics: list[str] | tuple[str, ...] = SUMMARY_METRICS,
            by: list[str] | None = None):
    """Per parameter combination (or per ``by`` columns): the number of runs and the mean
    and standard deviation (over seeds) of each metric. NaN (no arrival) is left out of
    the mean; ``arrived`` counts robots, so its mean is over every run."""
    by = param_columns(df) if by is None else [resolve_column(df, b) for b in by]
    metrics = [resolve_column(df, m) for m in metrics]
    for m in metrics:
        if not _numeric(df[m]):
            raise UsageError(f"metric {m!r} is not numeric")
    groups = df.groupby(by, sort=True, dropna=False) if by else df.groupby(lambda _: 0)
    table = groups.size().rename("runs").to_frame()
    for m in metrics:
        table[f"{m} mean"] = groups[m].mean()
        table[f"{m} std"] = groups[m].std()
    return table.reset_index(drop=not by)


def _numeric(series) -> bool:
    import pandas as pd

    return pd.api.types.is_numeric_dtype(series)
