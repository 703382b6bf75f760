"""Where a sweep's runs go: a local Dask cluster started for it, or an existing scheduler.

By default a :class:`distributed.LocalCluster` is started for the sweep: one
single-threaded worker process per core (the simulator is single-threaded
Python; threads would fight over the GIL), each under a nanny that restarts
it if it dies, all bound to 127.0.0.1 and without a dashboard.  With
``scheduler=`` the sweep connects to an existing cluster instead.  Either way
the client (and the local cluster) are closed when the sweep returns.
"""

from __future__ import annotations

import os
import re
import signal
import threading
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from ..errors import SweepError

__all__ = ["ClusterConfig", "check_address", "default_workers", "local_cluster", "open_client"]

#: A scheduler's address: ``tcp://HOST:PORT`` or ``HOST:PORT`` (an IPv6 host in brackets).
_ADDRESS = re.compile(r"(?:tcp://)?(?:\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):(\d{1,5})")


def check_address(address: str) -> str:
    """``address`` if it is ``tcp://HOST:PORT`` or ``HOST:PORT`` with a port in 1..65535.

    Raises:
        SweepError: Anything else (``http://...``, no port, a path), in one line.
    """
    match = _ADDRESS.fullmatch(address) if isinstance(address, str) else None
    if match is None or not 1 <= int(match.group(1)) <= 65535:
        raise SweepError(f"scheduler must be an address tcp://HOST:PORT or HOST:PORT (e.g. "
                         f"tcp://127.0.0.1:8786), got {address!r}")
    return address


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
        if self.scheduler is not None:
            check_address(self.scheduler)
        if self.scheduler is not None and self.workers is not None:
            raise SweepError("workers applies to the local cluster; an external scheduler "
                             "uses the workers started for it")
        if not self.connect_timeout > 0:
            raise SweepError(f"connect_timeout must be > 0, got {self.connect_timeout!r}")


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
