"""The results file of a sweep: a CSV journal, one tidy row per run, that survives ``kill -9``.

Layout: the swept parameters (one column each, named by the exact dotted key,
cells written as the YAML text ``--set`` takes), then ``seed``, then every
column of :func:`swarmphys.output.report.flat_metrics`, then ``status`` (``ok``, or
``error`` for a run that raised, whose metrics are empty) and ``error`` (its
message). A run retried by ``--resume`` gets a new row: the last row of a run
is the one that counts (:func:`read_results`). Each finished row is written
with one ``write`` and flushed to the operating system at once, so killing the
sweep (``kill -9``) can only leave a truncated *last* line;
:func:`open_for_resume` cuts it off and :func:`read_results` ignores it. The
file is fsync'ed at most once a second and on close: a power cut or an OS
crash loses at most the last second of rows, which ``--resume`` runs again
(docs/notes/performance.md says why not an fsync per row).
"""

from __future__ import annotations

import csv
import io
import math
import os
import stat
import time
from typing import Any

from ..core.records.events import CATEGORIES
from ..errors import UsageError
from ..output import files as output

OK, ERROR = "ok", "error"
STATUS_COLUMNS = ("status", "error")
"""The last columns: a run's status (:data:`OK` or :data:`ERROR`) and error message.
Files written before them are read as all ``ok``."""


_COUNTS = ("steps", "count", "arrived", "crashed", "failed", "active",
           *(f"{c}_{k}" for c in CATEGORIES
             for k in ("events", "episodes")),
           "collision_events", "collision_episodes", "crash_count", "fault_count")
METRIC_RANGES: dict[str, tuple[str, bool]] = {
    **{c: ("count", False) for c in _COUNTS},
    "first_arrival_step": ("count", True), "last_arrival_step": ("count", True),
    "leader_spread_mean": ("positive", True), "leader_spread_max": ("positive", True),
    "mean_speed": ("positive", True), "wall_time_s": ("positive", True),
    "min_robot_separation": ("real", True),
}
"""Metric column → (kind, may be empty) for the rows of finished runs: ``count`` a whole
number ≥ 0, ``positive`` a finite number ≥ 0, ``real`` a finite number; empty means
"none" (no arrival, no leader). Robot counts are at most ``count``, and ``count`` at
most the scenario limit. :func:`check_row` refuses anything else."""
_ROBOTS = ("arrived", "crashed", "failed", "active")
_NONE = frozenset({"", "nan", "NaN", "-nan", "-NaN", "NA", "N/A", "n/a", "NULL", "null",
                   "None", "<NA>", "#N/A", "#NA", "1.#IND", "-1.#IND", "1.#QNAN", "-1.#QNAN"})
"""Texts pandas reads as a missing value: "none" where a metric may be empty."""
_EXPECTED = {"count": "a whole number ≥ 0", "positive": "a finite number ≥ 0",
             "real": "a finite number"}


def check_row(row: dict[str, str], where: str) -> None:
    """Refuse (:class:`UsageError` naming ``where``, the file and line) a finished run's
    row whose metrics no run can have (:data:`METRIC_RANGES`): text, NaN, a negative
    count, more robots arrived than the swarm has. Rows of failed runs are not checked."""
    if row.get("status", OK) != OK:
        return
    values: dict[str, float] = {}
    for column, text in row.items():
        rule = METRIC_RANGES.get(column)
        if rule is None:
            continue
        kind, optional = rule
        text = (text or "").strip()
        if text in _NONE:
            if optional:
                continue
            raise UsageError(f"{where}: {column} is {repr(text) if text else 'empty'}, "
                             f"expected {_EXPECTED[kind]} (the run finished)")
        try:
            v = float(text)
        except ValueError:
            v = math.nan
        if not (math.isfinite(v) and (kind == "real" or v >= 0)
                and (kind != "count" or v == int(v))):
            raise UsageError(f"{where}: {column} is {text!r}, expected {_EXPECTED[kind]}")
        values[column] = v
    from ..spec.limits import MAX_ROBOTS

    count = values.get("count")
    if count is not None and count > MAX_ROBOTS:
        raise UsageError(f"{where}: count is {row['count']!r}, more robots than a scenario "
                         f"can have ({MAX_ROBOTS:,})")
    for column in _ROBOTS:
        if count is not None and values.get(column, 0) > count:
            raise UsageError(f"{where}: {column} is {row[column]!r}, more than the count of "
                             f"robots ({row['count']})")
    first, last = values.get("first_arrival_step"), values.get("last_arrival_step")
    steps = values.get("steps")
    for column, v in (("first_arrival_step", first), ("last_arrival_step", last)):
        if v is not None and steps is not None and v > steps:
            raise UsageError(f"{where}: {column} is {row[column]!r}, after the run's last "
                             f"step ({row['steps']})")
    if first is not None and last is not None and first > last:
        raise UsageError(f"{where}: first_arrival_step {row['first_arrival_step']!r} is "
                         f"after last_arrival_step {row['last_arrival_step']!r}")


def _maybe_impossible(df) -> bool:
    """Whether a results table as pandas read it may break :func:`check_row` (never a
    false "no"): a quick array-at-a-time look, so that only a suspect file pays for the
    row-by-row check that finds and names the line."""
    import numpy as np
    import pandas as pd

    from ..spec.limits import MAX_ROBOTS

    ok = df if "status" not in df.columns else df[df["status"].astype(str) == OK]
    cols = {}
    for column, (kind, optional) in METRIC_RANGES.items():
        if column not in ok.columns:
            continue
        series = ok[column]
        if not pd.api.types.is_numeric_dtype(series) or pd.api.types.is_bool_dtype(series):
            return True
        v = series.to_numpy(dtype=float)
        given = ~np.isnan(v)
        if not optional and not given.all():
            return True
        w = v[given]
        if not np.isfinite(w).all() or (kind != "real" and (w < 0).any()) or (
                kind == "count" and (w != np.floor(w)).any()):
            return True
        cols[column] = v
    count = cols.get("count")
    if count is not None and (count > MAX_ROBOTS).any():
        return True
    with np.errstate(invalid="ignore"):
        for column in _ROBOTS:
            if count is not None and column in cols and (cols[column] > count).any():
                return True
        steps = cols.get("steps")
        first, last = cols.get("first_arrival_step"), cols.get("last_arrival_step")
        for v in (first, last):
            if v is not None and steps is not None and (v > steps).any():
                return True
        return bool(first is not None and last is not None and (first > last).any())


def _records(text: str) -> tuple[list[str], list[tuple[int, list[str]]]]:
    """The header and (file line, fields) of each non-blank record of CSV ``text``."""
    reader = csv.reader(io.StringIO(text))
    header = next(reader, [])
    records, line = [], reader.line_num + 1
    for fields in reader:
        if fields:
            records.append((line, fields))
        line = reader.line_num + 1
    return header, records


def check_rows(text: str, path: str) -> None:
    """:func:`check_row` on every record of a results file's complete ``text``."""
    header, records = _records(text)
    if not any(c in METRIC_RANGES for c in header):
        return
    for line, fields in records:
        check_row(dict(zip(header, fields)), f"{path}, line {line}")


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
    legacy = [c for c in columns if c not in STATUS_COLUMNS]
    if header == legacy:  # written before the status column: continued in its own layout
        columns = legacy
    elif header != list(columns):
        raise UsageError(f"--resume {path}: {column_difference(header, list(columns))}. "
                         "Use another --out, or rerun the original command.")
    rows = []
    for lineno, fields in enumerate(reader, start=2):
        if len(fields) != len(header):
            raise UsageError(f"--resume {path}: line {lineno} has {len(fields)} fields, "
                             f"expected {len(header)}: the file is not a sweep journal")
        row = dict(zip(header, fields))
        check_row(row, f"--resume {path}, line {lineno}")  # refused: the file as it was
        rows.append(row)
    if os.path.getsize(path) != end:
        _truncate(path, end)
    return ResultsWriter(path, columns), rows


def _truncate(path: str, size: int) -> None:
    with open(path, "r+b") as fh:
        fh.truncate(size)
        fh.flush()
        os.fsync(fh.fileno())


def column_difference(header: list[str], columns: list[str]) -> str:
    """What differs between a file's columns and a sweep's, and what that means."""

    def names(cs: list[str]) -> str:
        return ", ".join(cs) or "none"

    def params(cs: list[str]) -> list[str]:
        return cs[: cs.index("seed")] if "seed" in cs else cs

    if "seed" not in header:
        more = ", ..." if len(header) > 6 else ""
        return f"not a sweep results file: it has no 'seed' column ({names(header[:6])}{more})"
    if params(header) != params(columns):
        return (f"the file sweeps {names(params(header))}, this sweep sweeps "
                f"{names(params(columns))}: it comes from a different grid")
    missing = [c for c in columns if c not in header]
    extra = [c for c in header if c not in columns]
    if missing or extra:
        diff = "; ".join(part for part in (
            missing and f"this sweep writes {names(missing)}, which the file lacks",
            extra and f"the file has {names(extra)}, which this sweep does not write") if part)
    else:
        k = next(i for i, (a, b) in enumerate(zip(header, columns)) if a != b)
        diff = (f"the same columns in another order: column {k + 1} is {header[k]!r} in "
                f"the file, {columns[k]!r} here")
    return (f"the file's metric columns differ from this sweep's ({diff}): it was written "
            "by another swarmphys version")


def param_columns(df) -> list[str]:
    """The swept parameters of a results table: the columns before ``seed``."""
    cols = list(df.columns)
    if "seed" not in cols:
        raise UsageError("not a sweep results table: it has no 'seed' column")
    return cols[: cols.index("seed")]


def read_results(path: str | os.PathLike):
    """A results file as a :class:`pandas.DataFrame`: one row per run, sorted by
    (parameters, seed).

    A run with several rows (failed, then run again by ``--resume``) is its last
    row. Sorting makes the table independent of the order in which runs
    finished, so serial, ``--jobs`` and Dask sweeps read back identical (but for
    ``wall_time_s``). A truncated last line is ignored. Empty metric cells (no
    arrival, or a failed run) are NaN. A file from before the ``status`` column
    gets one, all ``ok``. :func:`ok_rows` leaves out the failed runs.
    """
    import pandas as pd

    path = os.fspath(path)
    try:
        with open(path, "rb") as fh:
            blob = fh.read()
    except FileNotFoundError:
        raise UsageError(f"{path}: file not found") from None
    except IsADirectoryError:
        raise UsageError(f"{path}: is a directory, expected a results CSV") from None
    kind = _binary_kind(blob)
    if kind:
        raise UsageError(f"{path}: {kind}, not a sweep results CSV")
    text = blob[: blob.rfind(b"\n") + 1].decode("utf-8")
    if not text.strip():
        raise UsageError(f"{path}: " + ("a line of text with no end (no newline), expected "
                                        "a sweep results CSV" if blob.strip() else
                                        "empty file, expected a sweep results CSV"))
    try:
        df = pd.read_csv(io.StringIO(_last_rows(text)))
    except (pd.errors.ParserError, ValueError) as e:
        why = " ".join(str(e).split())  # pandas ends its parser errors with a newline
        raise UsageError(f"{path}: not a readable CSV: {why}") from None
    if _maybe_impossible(df):
        check_rows(text, path)
    if "seed" not in df.columns:
        raise UsageError(f"{path}: not a sweep results CSV: it has no 'seed' column")
    keys = param_columns(df) + ["seed"]
    if "status" not in df.columns:
        df["status"], df["error"] = OK, math.nan
    try:
        df = df.sort_values(keys, kind="stable")
    except TypeError:  # a column mixing numbers and text: keep the file's order
        pass
    return df.reset_index(drop=True)


def _last_rows(text: str) -> str:
    """The CSV text with only the last row of each run (parameter and seed cells), so that
    a run retried after an error reads back exactly as if it had never failed: the
    column types are inferred from the rows that count."""
    rows = list(csv.reader(io.StringIO(text)))
    header, body = rows[0], rows[1:]
    if "seed" not in header:
        return text
    k = header.index("seed") + 1
    last = {tuple(r[:k]): i for i, r in enumerate(body)}
    if len(last) == len(body):
        return text
    return "".join(_line(r) for r in [header, *(body[i] for i in sorted(last.values()))])


_MAGIC = ((b"PK\x03\x04", "a zip archive (a trajectory .npz?)"),
          (b"\x89PNG", "a PNG image"), (b"GIF8", "a GIF image"), (b"%PDF", "a PDF document"),
          (b"PAR1", "a Parquet file"), (b"\x1f\x8b", "a gzip-compressed file"),
          (b"\x93NUMPY", "a NumPy .npy array"))
"""Leading bytes of the binary files a user may hand a results reader by mistake:
swarmphys' own outputs (trajectories, figures, recordings) and converted results."""


def _binary_kind(blob: bytes) -> str | None:
    """What a file that is not UTF-8 text is, in words; None for text."""
    for magic, kind in _MAGIC:
        if blob.startswith(magic):
            return kind
    if len(blob) >= 8 and blob[4:8] == b"ftyp":
        return "an MP4 video"
    if b"\0" in blob:
        return "a binary file (it holds NUL bytes)"
    try:
        blob.decode("utf-8")
    except UnicodeDecodeError as e:
        return f"a binary or non-UTF-8 file (byte {e.start} is not UTF-8)"
    return None


def ok_rows(df):
    """The runs of a results table that finished (``status`` ``ok``)."""
    if "status" not in df.columns:
        return df
    return df[df["status"] == OK]


def failed_count(df) -> int:
    """Runs of a results table whose (last) row is an error."""
    return 0 if "status" not in df.columns else int((df["status"] != OK).sum())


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
    and standard deviation (over seeds) of each metric, over the runs that finished
    (:func:`ok_rows`). NaN (no arrival) is left out of the mean; ``arrived`` counts
    robots, so its mean is over every run."""
    df = ok_rows(df)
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
