"""``sweep()``: the whole sweep from Python (notebooks, scripts), returning a DataFrame."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from ..errors import SweepError
from .engine import ClusterConfig, RowCallback, execute
from .grid import ParameterSpace, RunPoint, space_from_mappings
from .table import ResultsTable

__all__ = ["run_sweep", "sweep"]


def run_sweep(space: ParameterSpace, *, out: str | Path | None = None,
              cluster: ClusterConfig | None = None, resume: bool = False, force: bool = False,
              save_runs: str | Path | None = None, quiet: bool = True,
              on_row: RowCallback | None = None) -> pd.DataFrame:
    """Validate every point of ``space``, run the missing ones, return their rows.

    Everything that can be checked (keys, values, output file, recording
    folder) is checked before a cluster starts.

    Returns:
        One row per point of ``space``, in the order of its points.
    """
    cluster = cluster or ClusterConfig()
    points: list[RunPoint] = space.points()
    if resume and force:
        raise SweepError("resume and force exclude each other")
    if resume and out is None:
        raise SweepError("resume needs an output file (out=...)")
    table = ResultsTable(out, resume=resume, force=force)
    runs_dir: str | None = None
    if save_runs is not None:
        folder = Path(save_runs).resolve()
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise SweepError(f"cannot create the recordings folder {folder}: {err}") from err
        runs_dir = str(folder)
    execute(points, table, cluster, save_runs=runs_dir, quiet=quiet, on_row=on_row)
    return table.frame(p.run_id for p in points)


def sweep(scenario: str, controllers: str | Sequence[str] = "pd", *,
          grid: Mapping[str, Any] | None = None, random: Mapping[str, Any] | None = None,
          samples: int | None = None, seed: int = 0, out: str | Path | None = None,
          workers: int | None = None, scheduler: str | None = None, resume: bool = False,
          force: bool = False, retries: int = 3, save_runs: str | Path | None = None,
          urdf: str | None = None, tip_frame: str = "tip", quiet: bool = True,
          on_row: RowCallback | None = None) -> pd.DataFrame:
    """Run a parameter sweep on Dask and return one row per run.

    Args:
        scenario: ``wall``, ``circle`` or ``free``.
        controllers: One registry name or several (crossed with everything else).
        grid: ``{key: [values]}``, e.g. ``{"env.k_e": [500, 1000], "kp": [(31, 45, 15)]}``;
            a string value is parsed like ``--grid`` (``"500,1000"``).
        random: ``{key: (lo, hi)}`` or ``(lo, hi, "log")``, or ``"LO:HI[:log]"``.
        samples: Random draws (needed with ``random``), seeded by ``seed``.
        out: ``.parquet``/``.pq``/``.csv`` results file; ``None`` keeps rows in memory.
        workers: Local worker processes (default: one per core).
        scheduler: ``tcp://host:port`` of an existing cluster instead of a local one.
        resume: Skip runs whose id is in ``out`` as completed or diverged.
        force: Overwrite an existing ``out``.
        retries: Extra attempts of a run whose worker died.
        save_runs: Folder for each run's recording ``<run_id>.h5``.
        urdf: URDF of the arm (default: the bundled one).
        tip_frame: Tip frame of the arm.
        quiet: No progress bar.
        on_row: Called in the driver with each row as it is added.

    Raises:
        ConfigError: An unknown key (the message lists the valid ones) or a bad
            value, before anything runs.
        SweepError: A malformed sweep, an existing ``out``, or an unusable cluster.
    """
    space = space_from_mappings(scenario, controllers, grid, random, samples=samples,
                                seed=seed, urdf=urdf, tip_frame=tip_frame)
    return run_sweep(space, out=out, cluster=ClusterConfig(workers, scheduler, retries),
                     resume=resume, force=force, save_runs=save_runs, quiet=quiet,
                     on_row=on_row)
