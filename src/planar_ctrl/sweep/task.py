"""What a worker does for one run, and how a run becomes a table row.

These functions are pickled by reference, so every worker needs planar-ctrl
installed (the same version: :func:`worker_info` lets the driver check it).
"""

from __future__ import annotations

import contextlib
import math
import os
import socket
import time
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .._version import __version__
from .grid import RunPoint

__all__ = ["STATUSES", "flatten_metrics", "make_row", "run_point", "worker_info"]

#: Values of the ``status`` column.
STATUSES: tuple[str, ...] = ("completed", "diverged", "failed")


def flatten_metrics(metrics: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"a": [1, 2], "t": {"b": 3}}`` -> ``{"a_0": 1, "a_1": 2, "t.b": 3}``."""
    out: dict[str, Any] = {}
    for key, value in metrics.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten_metrics(value, name + "."))
        elif isinstance(value, (list, tuple, np.ndarray)):
            for i, item in enumerate(value):
                out.update(flatten_metrics({f"{key}_{i}": item}, prefix))
        elif isinstance(value, np.generic):
            out[name] = value.item()
        else:
            out[name] = value
    return out


def make_row(point: RunPoint, status: str, *, diverged_at: float | None = None,
             error: str | None = None, recording: str | None = None,
             worker_seconds: float | None = None, worker_cpu_seconds: float | None = None,
             worker: str | None = None,
             metrics: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """One table row; every row lists its columns in the same order."""
    base = point.base_row()
    overrides = base.pop("overrides")
    version = base.pop("version")
    row: dict[str, Any] = {**base, "status": status, "diverged_at": diverged_at, "error": error,
                           "recording": recording, "overrides": overrides, "version": version,
                           "worker_seconds": worker_seconds,
                           "worker_cpu_seconds": worker_cpu_seconds, "worker": worker}
    metrics = dict(metrics or {})
    if "task_failures" in metrics:  # one text column, whatever the number of reasons
        metrics["task_failures"] = "; ".join(metrics["task_failures"])
    for key, value in flatten_metrics(metrics).items():
        # A metric never shadows an identifying column (a parameter could share its name).
        row[key if key not in row else f"metric.{key}"] = value
    return row


def run_point(point: RunPoint, save_runs: str | None = None) -> dict[str, Any]:
    """Run ``point`` and return its row (runs on a worker).

    A divergence is a ``diverged`` row; any other exception from the run is a
    ``failed`` row, because it would fail the same way on every retry.
    """
    from ..runs.run import run  # imported here so that unpickling the task stays cheap

    start, cpu = time.perf_counter(), time.process_time()
    out = str(Path(save_runs) / f"{point.run_id}.h5") if save_runs else None
    worker = f"{socket.gethostname()}:{os.getpid()}"
    try:
        # A diverging run's numpy RuntimeWarnings (overflow, invalid value) are its
        # symptoms, and its row says it diverged: on a worker they would only reach the
        # user's terminal as raw lines, unattributed to any run.
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            outcome = run(point.spec(), out=out, force=True)
    except Exception as err:
        return make_row(point, "failed", error=f"{type(err).__name__}: {err}",
                        worker_seconds=time.perf_counter() - start,
                        worker_cpu_seconds=time.process_time() - cpu, worker=worker)
    error = outcome.error
    status = "completed" if error is None else "diverged"
    t = float(error.t) if error is not None else math.nan
    # CPU time next to wall time shows when a worker shared its core with others.
    return make_row(point, status, diverged_at=t if math.isfinite(t) else None,
                    error=str(error) if error is not None else None, recording=out,
                    worker_seconds=time.perf_counter() - start,
                    worker_cpu_seconds=time.process_time() - cpu, worker=worker,
                    metrics={k: v for k, v in outcome.metrics.items() if k != "status"})


def worker_info(scenario: str, controllers: list[str], urdf: str | None,
                tip_frame: str) -> dict[str, Any]:
    """Warm a worker up and report its version, host and pid.

    Called once on every worker before the runs: a few steps of each
    controller import every module a run needs and load the arm (cached per
    process), so that none of this is charged to the worker's first run.
    """
    from ..runs.run import RunSpec, run

    for name in controllers:
        spec = RunSpec(scenario=scenario, controller=name, urdf=urdf, tip_frame=tip_frame,
                       duration=0.005)
        # A warm-up that fails is not a result: the real run reports its own failure.
        with contextlib.suppress(Exception):
            run(spec)
    return {"version": __version__, "host": socket.gethostname(), "pid": os.getpid(),
            "scenario": scenario}
