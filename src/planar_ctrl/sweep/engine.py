"""Running the points of a sweep on Dask distributed (the cluster: :mod:`.cluster`).

The points not yet final in the results table are submitted at once; each row
is added to the table as its run finishes, and the table is flushed however the
sweep ends (Ctrl-C included), so only runs in flight are lost.
"""

from __future__ import annotations

import contextlib
import sys
import time
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from ..errors import SweepError
from .cluster import ClusterConfig, default_workers, local_cluster, open_client
from .grid import RunPoint
from .table import ResultsTable
from .task import make_row, run_point, worker_info

__all__ = [
    "ClusterConfig",
    "RowCallback",
    "SweepStats",
    "default_workers",
    "execute",
    "local_cluster",
    "open_client",
]

RowCallback = Callable[[dict[str, Any]], None]


@dataclass(frozen=True)
class SweepStats:
    """Counts of a finished (or interrupted) :func:`execute`."""

    total: int
    skipped: int
    completed: int
    diverged: int
    failed: int
    seconds: float
    workers: int


def _prepare_workers(client: Any, points: Sequence[RunPoint], timeout: float) -> int:
    from .._version import __version__

    try:
        client.wait_for_workers(1, timeout=timeout)
    except TimeoutError as err:
        raise SweepError(f"no worker joined the scheduler within {timeout:g} s") from err
    names = sorted({p.controller for p in points})
    infos = client.run(worker_info, points[0].scenario, names, points[0].urdf,
                       points[0].tip_frame, on_error="return")
    ok: dict[str, dict[str, Any]] = {}
    for address, info in infos.items():
        # OSError (CommClosedError) is a worker that went away meanwhile: its nanny
        # restarts it and it takes runs without the warm-up.  Anything else is the
        # worker's environment, and would fail every run.
        if isinstance(info, OSError):
            continue
        if isinstance(info, BaseException):
            raise SweepError(f"worker {address} cannot run planar-ctrl "
                             f"({type(info).__name__}: {info}); install the same planar-ctrl "
                             "on every worker") from info
        ok[address] = info
    stale = sorted(a for a, info in ok.items() if info["version"] != __version__)
    if stale:
        raise SweepError(f"workers {', '.join(stale)} run another planar-ctrl version than "
                         f"{__version__}; install the same version everywhere")
    return len(infos)


def _progress(total: int, quiet: bool) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, unit="run", file=sys.stderr, disable=quiet, dynamic_ncols=True,
                desc="sweep", smoothing=0.1)


def execute(points: Sequence[RunPoint], table: ResultsTable, cfg: ClusterConfig, *,
            save_runs: str | None = None, quiet: bool = False,
            on_row: RowCallback | None = None) -> SweepStats:
    """Run every point not final in ``table`` and add its row as it finishes.

    Rows reach ``table`` in completion order; it is flushed on every exit
    path (Ctrl-C included), so only runs in flight are lost.

    Raises:
        SweepError: No cluster, workers unusable, or the scheduler went away
            (the rows finished so far are kept; rerun with resume).
    """
    start = time.perf_counter()
    todo = _todo(points, table, quiet)
    if not todo:
        return SweepStats(len(points), len(points), 0, 0, 0, time.perf_counter() - start, 0)
    tally = _Tally()
    with open_client(cfg, len(todo)) as client:
        n_workers = _prepare_workers(client, todo, cfg.connect_timeout)
        _run_all(client, todo, cfg.retries, table, tally, save_runs=save_runs, quiet=quiet,
                 on_row=on_row)
    if tally.lost:
        raise SweepError(f"lost {tally.lost} runs (scheduler connection closed); "
                         f"{len(tally.finished)} rows saved; rerun with --resume to finish")
    counts = tally.counts
    return SweepStats(len(points), len(points) - len(todo), counts["completed"],
                      counts["diverged"], counts["failed"], time.perf_counter() - start,
                      n_workers)


@dataclass
class _Tally:
    """What came back so far: rows per status, the finished keys, runs lost with the scheduler."""

    counts: dict[str, int] = field(
        default_factory=lambda: {"completed": 0, "diverged": 0, "failed": 0})
    finished: set[str] = field(default_factory=set)
    lost: int = 0


def _todo(points: Sequence[RunPoint], table: ResultsTable, quiet: bool) -> list[RunPoint]:
    """The points without a final row in ``table`` (saying how many are already there)."""
    done = table.done()
    todo = [p for p in points if p.run_id not in done]
    if not quiet and len(todo) < len(points):
        print(f"sweep: {len(points) - len(todo)} of {len(points)} runs already in "
              f"{table.path}", file=sys.stderr)
    return todo


def _run_all(client: Any, todo: list[RunPoint], retries: int, table: ResultsTable,
             tally: _Tally, *, save_runs: str | None, quiet: bool,
             on_row: RowCallback | None) -> None:
    """Submit ``todo`` and take each result as it completes; cancel what is left on exit."""
    from distributed import as_completed

    token = uuid.uuid4().hex[:8]  # keys unique to this sweep on a shared scheduler
    keys = [f"planar-ctrl-run-{p.run_id}-{token}" for p in todo]
    by_key = dict(zip(keys, todo, strict=True))
    futures = client.map(run_point, todo, key=keys, retries=retries, save_runs=save_runs)
    bar = _progress(len(todo), quiet)
    try:
        for fut in as_completed(futures):
            _take(fut, by_key[fut.key], table, tally, bar, on_row)
    finally:
        bar.close()
        table.flush()
        pending = [f for f in futures if f.key not in tally.finished]
        if pending:
            # Stop queued runs at once, even on a shared cluster; the
            # connection may already be gone, which is fine.
            with contextlib.suppress(Exception):
                client.cancel(pending)


def _take(fut: Any, point: RunPoint, table: ResultsTable, tally: _Tally, bar: Any,
          on_row: RowCallback | None) -> None:
    """One completed future's row into ``table`` (a failed run's too); a cancelled one is lost."""
    if fut.status == "finished":
        row = fut.result()
    elif fut.status == "error":
        exc = fut.exception()
        row = make_row(point, "failed", error=f"{type(exc).__name__}: {exc}")
    else:  # cancelled: the scheduler or our connection to it is gone
        tally.lost += 1
        return
    tally.finished.add(fut.key)
    fut.release()
    table.add(row)
    tally.counts[row["status"]] += 1
    bar.update(1)
    bar.set_postfix(diverged=tally.counts["diverged"], failed=tally.counts["failed"],
                    refresh=False)
    if on_row is not None:
        on_row(row)
