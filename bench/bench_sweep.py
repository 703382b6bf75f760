"""Sweep throughput and scaling on local Dask workers.

    python bench/bench_sweep.py                      # 100 wall runs of 2 s, 1 and 2 workers
    python bench/bench_sweep.py --duration 20 --runs 40 --workers 1,2,4

Each row is ``--runs`` distinct wall runs with ``pd`` (env.k_e 100 N/m-10 kN/m
x payload 0.1-1 kg; 0 kg diverges under pd, which would shorten those runs).
A cluster row starts one LocalCluster (its start-up, workers' imports and
model loading included, is its own column: paid once per sweep, not per run)
and times whole sweeps on it, each from calling the engine (connect, worker
check, submit) to the last row.  Every configuration is timed ``--repeat``
times, round-robin (so that a slow spell of a shared machine hits all of
them), and its fastest sweep is kept: noise only ever adds time.  ``serial`` is the same
runs in this process without Dask; ``pool N`` the same on a plain
``multiprocessing`` pool of N processes (no Dask): how far the machine
itself scales, the yardstick for the Dask rows.

* runs/s and steps/s are over the timed span;
* speedup is runs/s relative to 1 worker (Dask rows) or 1 process (pool rows);
* overhead % is ``(workers x seconds - sum of in-worker run time) / sum of
  in-worker run time``: scheduling, serialisation, result handling and idle
  workers, as a fraction of the runs themselves;
* ms per run in worker is the mean wall time of ``run()`` inside a worker,
  and CPU share its CPU time over that wall time: below ~100 % the workers
  were waiting for a core (other processes on the machine, the driver), and
  a run's time grows with the worker count, which no scheduler can fix;
* driver CPU % is this process (client, scheduler, results) over the span,
  for serial the runs themselves; other processes is the machine's busy CPU
  time (psutil) minus ours, in cores: what the sweep could not have.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import platform
import time
from collections.abc import Callable, Sequence
from contextlib import ExitStack
from dataclasses import dataclass

import numpy as np
import psutil

from planar_ctrl import run
from planar_ctrl.sweep.axes import GridAxis
from planar_ctrl.sweep.engine import ClusterConfig, execute, open_client
from planar_ctrl.sweep.grid import ParameterSpace, RunPoint
from planar_ctrl.sweep.table import ResultsTable
from planar_ctrl.sweep.task import worker_info


@dataclass(frozen=True)
class Row:
    """One line of the table."""

    workers: str
    runs: int
    startup: float
    seconds: float
    steps: int
    run_seconds: float
    cpu_seconds: float
    n_workers: int
    driver_cpu: float = 0.0
    busy: float = 0.0  # CPU seconds of the whole machine over the span

    @property
    def others(self) -> float:
        """Cores used by other processes over the span (machine busy - ours)."""
        return max(0.0, self.busy - self.cpu_seconds - self.driver_cpu) / self.seconds

    @property
    def rate(self) -> float:
        return self.runs / self.seconds

    @property
    def overhead(self) -> float:
        return (self.n_workers * self.seconds - self.run_seconds) / self.run_seconds


def points(n: int, duration: float) -> list[RunPoint]:
    """``n`` distinct wall runs: a k_e x payload grid (n must factor as a x b, a <= 10)."""
    a = min(10, n)
    while n % a:
        a -= 1
    k_e = tuple(float(v) for v in np.geomspace(100.0, 10_000.0, a))
    payload = tuple(round(float(v), 6) for v in np.linspace(0.1, 1.0, n // a))
    space = ParameterSpace("wall", ("pd",), (GridAxis("env.k_e", k_e),
                                            GridAxis("sim.payload", payload),
                                            GridAxis("sim.duration", (duration,))))
    return space.points()


def _busy() -> float:
    t = psutil.cpu_times()
    return sum(t) - t.idle - getattr(t, "iowait", 0.0)


Timed = Callable[[], Row]


def serial_runner(pts: Sequence[RunPoint]) -> Timed:
    """The runs one after the other in this process."""
    run(pts[0].spec())  # imports and model loading, as a worker's warm-up

    def timed() -> Row:
        start, cpu0, busy0 = time.perf_counter(), time.process_time(), _busy()
        steps = sum(run(p.spec()).metrics["steps"] for p in pts)
        seconds, cpu = time.perf_counter() - start, time.process_time() - cpu0
        return Row("serial", len(pts), 0.0, seconds, steps, seconds, cpu, 1,
                   busy=_busy() - busy0)

    return timed


def cluster_runner(stack: ExitStack, pts: Sequence[RunPoint], workers: int) -> Timed:
    """The runs on a LocalCluster of ``workers`` processes, started now."""
    start = time.perf_counter()
    client = stack.enter_context(open_client(ClusterConfig(workers=workers), len(pts)))
    address = client.scheduler.address
    # The engine warms workers up on connecting; doing it here charges it to start-up.
    client.run(worker_info, "wall", ["pd"], None, "tip")
    startup = time.perf_counter() - start

    def timed() -> Row:
        table = ResultsTable(None)
        t0, cpu0, busy0 = time.perf_counter(), time.process_time(), _busy()
        execute(pts, table, ClusterConfig(scheduler=address), quiet=True)
        seconds = time.perf_counter() - t0
        driver, busy = time.process_time() - cpu0, _busy() - busy0
        rows = table.rows()
        assert len(rows) == len(pts) and all(r["status"] == "completed" for r in rows)
        return Row(str(workers), len(rows), startup, seconds,
                   sum(int(r["steps"]) for r in rows),
                   sum(float(r["worker_seconds"]) for r in rows),
                   sum(float(r["worker_cpu_seconds"]) for r in rows), workers,
                   driver_cpu=driver, busy=busy)

    return timed


def _pool_warm() -> None:
    worker_info("wall", ["pd"], None, "tip")


def _pool_run(point: RunPoint) -> tuple[int, float, float]:
    start, cpu = time.perf_counter(), time.process_time()
    steps = int(run(point.spec()).metrics["steps"])
    return steps, time.perf_counter() - start, time.process_time() - cpu


def pool_runner(stack: ExitStack, pts: Sequence[RunPoint], workers: int) -> Timed:
    """The runs on a plain ``multiprocessing`` pool: the machine's own scaling, no Dask."""
    start = time.perf_counter()
    ctx = multiprocessing.get_context("spawn")
    pool = stack.enter_context(ctx.Pool(workers, initializer=_pool_warm))
    pool.map(time.sleep, [0.0] * workers)  # returns once the processes are up and warm
    startup = time.perf_counter() - start

    def timed() -> Row:
        t0, cpu0, busy0 = time.perf_counter(), time.process_time(), _busy()
        out = list(pool.imap_unordered(_pool_run, pts))
        seconds = time.perf_counter() - t0
        return Row(f"pool {workers}", len(out), startup, seconds, sum(o[0] for o in out),
                   sum(o[1] for o in out), sum(o[2] for o in out), workers,
                   driver_cpu=time.process_time() - cpu0, busy=_busy() - busy0)

    return timed


def table(rows: Sequence[Row]) -> str:
    """The results as a markdown table."""
    base = {r.workers: r.rate for r in rows if r.workers in ("1", "pool 1")}
    out = ["| workers | runs | start-up s | seconds | runs/s | steps/s | speedup | overhead % "
           "| ms per run in worker | CPU share % | driver CPU % | other processes, cores |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        ref = base.get("pool 1" if r.workers.startswith("pool") else "1")
        speedup = f"{r.rate / ref:.2f}x" if ref and r.workers != "serial" else ""
        out.append(f"| {r.workers} | {r.runs} | {r.startup:.1f} | {r.seconds:.2f} | "
                   f"{r.rate:.2f} | {r.steps / r.seconds:,.0f} | {speedup} | "
                   f"{100 * r.overhead:.1f} | {1000 * r.run_seconds / r.runs:.0f} | "
                   f"{100 * r.cpu_seconds / r.run_seconds:.0f} | "
                   f"{100 * r.driver_cpu / r.seconds:.0f} | {r.others:.2f} |")
    return "\n".join(out)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark and print its table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=100)
    parser.add_argument("--repeat", type=int, default=3, help="keep the fastest of N sweeps")
    parser.add_argument("--duration", type=float, default=2.0,
                        help="simulated seconds per run (the full wall task is 20)")
    parser.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    parser.add_argument("--no-serial", action="store_true", help="skip the in-process baseline")
    parser.add_argument("--no-pool", action="store_true",
                        help="skip the multiprocessing-pool baseline")
    args = parser.parse_args(argv)
    pts = points(args.runs, args.duration)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"# {len(pts)} wall runs of {args.duration:g} s simulated (dt 1 ms, rk4, pd), "
          f"fastest of {args.repeat}; "
          f"{os.cpu_count()} cores, {platform.python_implementation()} "
          f"{platform.python_version()}, load average {load:.2f} at start")
    counts = [int(w) for w in args.workers.split(",")]
    with ExitStack() as stack:
        runners: dict[str, Timed] = {} if args.no_serial else {"serial": serial_runner(pts)}
        runners.update({str(w): cluster_runner(stack, pts, w) for w in counts})
        if not args.no_pool:
            runners.update({f"pool {w}": pool_runner(stack, pts, w) for w in counts})
        best: dict[str, Row] = {}
        # Round-robin, so that a slow spell of the machine hits every configuration.
        for _ in range(args.repeat):
            for label, timed in runners.items():
                row = timed()
                if label not in best or row.seconds < best[label].seconds:
                    best[label] = row
    rows = [best[label] for label in runners]
    print(table(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
