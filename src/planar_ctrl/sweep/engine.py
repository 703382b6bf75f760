"""Running the points of a sweep on Dask distributed.

By default a :class:`distributed.LocalCluster` is started for the sweep: one
single-threaded worker process per core (the simulator is single-threaded
Python; threads would fight over the GIL), each under a nanny that restarts
it if it dies, all bound to 127.0.0.1 and without a dashboard.  With
``scheduler=`` the sweep connects to an existing cluster instead.  Either way
the client (and the local cluster) are closed when the sweep returns.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time
import uuid
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from ..errors import SweepError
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


def default_workers() -> int:
    """Cores this process may use (the affinity mask, where the OS has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # macOS, Windows
        return max(1, os.cpu_count() or 1)


@dataclass(frozen=True)
class ClusterConfig:
    """Where the runs go.

    Attributes:
        workers: Local worker processes (default: one per core, at most one per run).
        scheduler: Address of an existing scheduler (``tcp://host:port``); ``None``
            starts a local cluster.
        retries: Times a run is tried again after its worker died (and after an
            exception escaping the run).  On a local cluster this is the
            scheduler's ``allowed-failures``; an external scheduler uses its own
            ``distributed.scheduler.allowed-failures`` setting for dead workers.
        connect_timeout: Seconds to wait for the scheduler and for a first worker.
    """

    workers: int | None = None
    scheduler: str | None = None
    retries: int = 3
    connect_timeout: float = 10.0

    def __post_init__(self) -> None:
        if self.workers is not None and (not isinstance(self.workers, int) or self.workers < 1):
            raise SweepError(f"workers must be an integer >= 1, got {self.workers!r}")
        if not isinstance(self.retries, int) or self.retries < 0:
            raise SweepError(f"retries must be an integer >= 0, got {self.retries!r}")
        if self.scheduler is not None and "://" not in self.scheduler:
            raise SweepError(f"scheduler must be an address like tcp://127.0.0.1:8786, "
                             f"got {self.scheduler!r}")
        if self.scheduler is not None and self.workers is not None:
            raise SweepError("workers applies to the local cluster; an external scheduler "
                             "uses the workers started for it")
        if not self.connect_timeout > 0:
            raise SweepError(f"connect_timeout must be > 0, got {self.connect_timeout!r}")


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


@contextmanager
def _children_ignore_sigint() -> Iterator[None]:
    # Ctrl-C in a terminal reaches the whole process group.  Only the driver should
    # act on it (save the rows, close the cluster): worker processes started in here
    # inherit SIGINT ignored, which Python keeps.  Ctrl-C during start-up is lost.
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


@contextmanager
def open_client(cfg: ClusterConfig, n_runs: int) -> Iterator[Any]:
    """A connected :class:`distributed.Client`; everything it started is closed after."""
    from distributed import Client

    from . import quiet

    if cfg.scheduler is not None:
        try:
            client = Client(cfg.scheduler, timeout=cfg.connect_timeout)
        except (OSError, TimeoutError) as err:
            raise SweepError(f"cannot connect to the scheduler {cfg.scheduler}: {err}") from err
        try:
            yield client
        finally:
            client.close()
        return
    n = min(cfg.workers or default_workers(), max(n_runs, 1))
    with local_cluster(n, cfg.retries) as cluster:
        client = Client(cluster)
        try:
            quiet.install()  # threads of the scheduler's process log on the same loggers
            client.register_plugin(quiet.QuietShutdownPlugin())
            yield client
        finally:
            client.close()


@contextmanager
def local_cluster(workers: int | None = None, retries: int = 3) -> Iterator[Any]:
    """A :class:`distributed.LocalCluster` on 127.0.0.1, closed on exit.

    One single-threaded worker process per core by default, no dashboard.  A script
    that runs several sweeps passes its ``scheduler_address`` to each (``scheduler=``)
    so the cluster starts, and its workers import planar-ctrl and load the arm, once.

    Raises:
        SweepError: The cluster could not start.
    """
    import dask
    from distributed import LocalCluster

    n = workers or default_workers()
    if not isinstance(n, int) or n < 1:
        raise SweepError(f"workers must be an integer >= 1, got {workers!r}")
    # The scheduler reads allowed-failures when it starts, inside LocalCluster(); the
    # nannies pass the config on to their workers, whose statistical profiler would
    # interrupt every run 100 times a second for a dashboard that is off.  The HTTP
    # routes (no dashboard) move off 8787 when another cluster holds it: not news.
    settings = {"distributed.scheduler.allowed-failures": retries,
                "distributed.worker.profile.enabled": False}
    with dask.config.set(settings), warnings.catch_warnings(), _children_ignore_sigint():
        warnings.filterwarnings("ignore", message="Port .* is already in use")
        try:
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                   dashboard_address=None, host="127.0.0.1")
        except (RuntimeError, OSError, TimeoutError) as err:
            raise SweepError(f"cannot start a local Dask cluster of {n} workers: {err} (a "
                             "script calling sweep() needs `if __name__ == \"__main__\":`)"
                             ) from err
    try:
        yield cluster
    finally:
        cluster.close()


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
    done = table.done()
    todo = [p for p in points if p.run_id not in done]
    counts = {"completed": 0, "diverged": 0, "failed": 0}
    if not quiet and len(todo) < len(points):
        print(f"sweep: {len(points) - len(todo)} of {len(points)} runs already in "
              f"{table.path}", file=sys.stderr)
    if not todo:
        return SweepStats(len(points), len(points), 0, 0, 0, time.perf_counter() - start, 0)
    from distributed import as_completed

    lost = 0
    with open_client(cfg, len(todo)) as client:
        n_workers = _prepare_workers(client, todo, cfg.connect_timeout)
        token = uuid.uuid4().hex[:8]  # keys unique to this sweep on a shared scheduler
        keys = [f"planar-ctrl-run-{p.run_id}-{token}" for p in todo]
        by_key = dict(zip(keys, todo, strict=True))
        futures = client.map(run_point, todo, key=keys, retries=cfg.retries,
                             save_runs=save_runs)
        bar = _progress(len(todo), quiet)
        finished: set[str] = set()
        try:
            for fut in as_completed(futures):
                point = by_key[fut.key]
                if fut.status == "finished":
                    row = fut.result()
                elif fut.status == "error":
                    exc = fut.exception()
                    row = make_row(point, "failed", error=f"{type(exc).__name__}: {exc}")
                else:  # cancelled: the scheduler or our connection to it is gone
                    lost += 1
                    continue
                finished.add(fut.key)
                fut.release()
                table.add(row)
                counts[row["status"]] += 1
                bar.update(1)
                bar.set_postfix(diverged=counts["diverged"], failed=counts["failed"],
                                refresh=False)
                if on_row is not None:
                    on_row(row)
        finally:
            bar.close()
            table.flush()
            pending = [f for f in futures if f.key not in finished]
            if pending:
                # Stop queued runs at once, even on a shared cluster; the
                # connection may already be gone, which is fine.
                with contextlib.suppress(Exception):
                    client.cancel(pending)
    if lost:
        raise SweepError(f"lost {lost} runs (scheduler connection closed); {len(finished)} "
                         f"rows saved; rerun with --resume to finish")
    return SweepStats(len(points), len(points) - len(todo), counts["completed"],
                      counts["diverged"], counts["failed"], time.perf_counter() - start,
                      n_workers)
