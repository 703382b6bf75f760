"""The results store of a sweep: one row per run id, saved by atomic rewrite.

Parquet cannot be appended to in place, so the whole table is written to a
temporary file next to the target and renamed over it (``os.replace`` is
atomic on POSIX and Windows).  Readers therefore see the previous complete
table or the new one, never a half-written file.  Rows are buffered and the
table rewritten at most every ``flush_seconds`` (or ``flush_rows`` new rows),
so the cost stays bounded for large sweeps; a timer writes a buffered row
within ``flush_seconds`` even when no other row follows, and the buffer is
flushed on every exit path, so a Ctrl-C loses only the runs still in flight.

One writer per table: a :class:`~planar_ctrl.files.WriterLock` (``.NAME.lock`` beside
it, holding the pid) is taken before the table is read for ``resume`` and held until
:meth:`ResultsTable.close`; a second sweep into the same file is refused.  The resume
reads complete rows only: a CSV cut inside its last line loses that row (it runs again),
and a Parquet file that does not read is refused, never taken for an empty table.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import threading
import time
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import pandas as pd

from ..errors import RecordingError, SweepError
from ..files import WriterLock, kept_path, twin_stem
from ..runs.output import make_folder

__all__ = ["FINAL_STATUSES", "FORMATS", "ResultsTable", "read_results"]

#: File suffixes accepted for results.
FORMATS: tuple[str, ...] = (".parquet", ".pq", ".csv")
#: Statuses that ``resume`` does not run again (``failed`` rows are retried).
FINAL_STATUSES: frozenset[str] = frozenset({"completed", "diverged"})


def _format(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise SweepError(f"{path}: results must end in one of {', '.join(FORMATS)}")
    return "csv" if suffix == ".csv" else "parquet"


def read_results(path: str | Path) -> pd.DataFrame:
    """A results table written by a sweep (Parquet or CSV).

    Raises:
        SweepError: Missing file, unknown suffix or unreadable content.
    """
    path = Path(path)
    fmt = _format(path)
    if not path.is_file():
        raise SweepError(f"{path}: no such results file")
    try:
        if fmt == "csv":
            # Run ids are hex; one made only of digits must not become a number.
            return pd.read_csv(io.BytesIO(_complete_lines(path.read_bytes())),
                               dtype={"run_id": str})
        return pd.read_parquet(path)
    except Exception as err:  # pyarrow/pandas raise many unrelated types
        hint = ("; it is damaged (cut short?): restore it or start over with --force"
                if fmt == "parquet" else "")
        raise SweepError(f"{path}: cannot read results: {err}{hint}") from err


def _complete_lines(data: bytes) -> bytes:
    """``data`` without a last line cut short (no newline at its end): every row the
    writer wrote ends in one, so that row is partial (its run is done again)."""
    if not data or data.endswith(b"\n"):
        return data
    return data[:data.rfind(b"\n") + 1]


def _clean(value: Any) -> Any:
    # NaN read back from a file means "no value"; keep None so dtypes re-infer.
    return None if isinstance(value, float) and math.isnan(value) else value


class ResultsTable:
    """Rows keyed on run id; a later row with the same id replaces the earlier one.

    Args:
        path: Output file (``.parquet``/``.pq``/``.csv``), or ``None`` to keep rows in memory.
        resume: Load an existing ``path`` and keep its rows.
        force: Overwrite an existing ``path`` (ignored with ``resume``).
        flush_seconds: Longest time a finished row waits in memory.
        flush_rows: Most finished rows waiting in memory.

    Raises:
        SweepError: ``path`` exists without ``resume``/``force``, or has a bad suffix.
    """

    def __init__(self, path: str | Path | None, *, resume: bool = False, force: bool = False,
                 flush_seconds: float = 1.0, flush_rows: int = 256) -> None:
        self.path = Path(path) if path is not None else None
        self.flush_seconds = flush_seconds
        self.flush_rows = flush_rows
        self._rows: dict[str, dict[str, Any]] = {}
        self._pending = 0
        self._last_flush = time.monotonic()
        # The timer thread and the caller both write: one lock guards rows and file.
        self._lock = threading.RLock()
        self._timer: threading.Timer | None = None
        if self.path is None:
            return
        self._fmt = _format(self.path)
        self._writer: WriterLock | None = None
        try:
            self._open(resume, force)
        except BaseException:
            self.close()
            raise

    def _open(self, resume: bool, force: bool) -> None:
        """Take the table's lock, then read it (``resume``) or check it may be replaced."""
        assert self.path is not None  # only called with a path
        try:  # before the first point runs; a missing folder is made, as for a run's --out
            make_folder(self.path.parent)
        except RecordingError as err:
            raise SweepError(f"{self.path}: {err}") from err
        try:
            self._writer = WriterLock(self.path)
        except BlockingIOError as err:
            pid = getattr(err, "pid", 0)
            raise SweepError(f"{self.path}: another sweep (process {pid or '?'}) is writing "
                             "it; wait for it to end or choose another --out") from err
        except OSError as err:
            raise SweepError(f"{self.path}: cannot lock it: {err.strerror or err}") from err
        if self.path.exists():
            if resume:
                old = read_results(self.path)
                if "run_id" not in old.columns:
                    raise SweepError(f"{self.path}: not a sweep results table (no run_id)")
                for rec in old.to_dict("records"):
                    row = {str(k): _clean(v) for k, v in rec.items()}
                    self._rows[str(row["run_id"])] = row
            elif not force:
                raise SweepError(f"{self.path}: exists; pass --resume (resume=True) to continue "
                                 "it or --force (force=True) to overwrite it")

    def close(self) -> None:
        """Write what is pending and let another writer have the table (idempotent)."""
        try:
            if self.path is not None and self._pending:
                self.flush()
        finally:
            writer, self._writer = getattr(self, "_writer", None), None
            if writer is not None:
                writer.release()

    def __enter__(self) -> ResultsTable:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __len__(self) -> int:
        return len(self._rows)

    def done(self) -> set[str]:
        """Run ids with a final status (``resume`` skips them)."""
        return {rid for rid, row in self._rows.items() if row.get("status") in FINAL_STATUSES}

    def rows(self, run_ids: Iterable[str] | None = None) -> list[dict[str, Any]]:
        """Rows in table order, or those of ``run_ids`` (in that order, missing ones left out)."""
        if run_ids is None:
            return list(self._rows.values())
        return [self._rows[r] for r in run_ids if r in self._rows]

    def add(self, row: Mapping[str, Any]) -> None:
        """Add (or replace, same run id) a row; write it now or within ``flush_seconds``."""
        with self._lock:
            self._rows[str(row["run_id"])] = dict(row)
            self._pending += 1
            if (self._pending >= self.flush_rows
                    or time.monotonic() - self._last_flush >= self.flush_seconds):
                self.flush()
            elif self._timer is None and self.path is not None:
                self._timer = threading.Timer(self.flush_seconds, self._flush_in_background)
                self._timer.daemon = True
                self._timer.start()

    def _flush_in_background(self) -> None:
        # A failed write keeps the rows pending: the caller's next flush raises it.
        with contextlib.suppress(SweepError):
            self.flush()

    def frame(self, run_ids: Iterable[str] | None = None) -> pd.DataFrame:
        """The rows as a DataFrame; columns in first-seen order (rows are built in one order)."""
        with self._lock:
            rows = self.rows(run_ids)
        columns = list(dict.fromkeys(k for row in rows for k in row))
        return pd.DataFrame.from_records(rows, columns=columns)

    def flush(self) -> None:
        """Write the table now if anything changed since the last write."""
        with self._lock:
            if self._timer is not None:
                self._timer.cancel()
                self._timer = None
            self._last_flush = time.monotonic()
            if self.path is None or self._pending == 0:
                self._pending = 0
                return
            tmp = self.path.with_name(f".{twin_stem(self.path.name)}.{os.getpid()}.tmp")
            df = self.frame()
            try:
                self._write(df, tmp)
                os.replace(tmp, self.path)
            except Exception as err:  # OSError, or pyarrow's conversion errors
                tmp.unlink(missing_ok=True)
                kept = self._keep(df)
                raise SweepError(f"{self.path}: cannot write results: {err}; "
                                 + (f"the {len(df)} rows so far are kept in {kept}" if kept
                                    else "no copy could be kept either")) from err
            self._pending = 0

    def _write(self, df: pd.DataFrame, path: Path) -> None:
        if self._fmt == "csv":
            df.to_csv(path, index=False)
        else:
            df.to_parquet(path, index=False, engine="pyarrow")

    def _keep(self, df: pd.DataFrame) -> Path | None:
        """The rows in the temporary folder, where a failed write leaves them; or None."""
        assert self.path is not None  # only called by flush() with a path
        keep = kept_path(self.path)
        try:
            self._write(df, keep)
        except Exception:  # the disk is full, or the rows do not convert: nothing to keep
            keep.unlink(missing_ok=True)
            return None
        return keep
