"""``sweep()``: the whole sweep from Python (notebooks, scripts), returning a DataFrame."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..errors import SweepError
from ..files import folder_refusal
from ..runs.run import DEFAULT_CONTROLLER
from .axes import GridAxis, RandomAxis, parse_random, split_values
from .engine import ClusterConfig, RowCallback, execute
from .grid import ParameterSpace, RunPoint
from .table import ResultsTable

__all__ = ["run_sweep", "sweep"]


def space_from_mappings(scenario: str, controllers: str | Sequence[str],
                        grid: Mapping[str, Any] | None, random: Mapping[str, Any] | None,
                        **kwargs: Any) -> ParameterSpace:
    """A :class:`ParameterSpace` from Python mappings (the :func:`sweep` API)."""
    names = (controllers,) if isinstance(controllers, str) else tuple(controllers)
    axes = []
    for key, values in (grid or {}).items():
        if isinstance(values, str):
            axes.append(GridAxis(key, tuple(split_values(values))))
        elif isinstance(values, (tuple, list, np.ndarray)):
            axes.append(GridAxis(key, tuple(values)))
        else:
            axes.append(GridAxis(key, (values,)))
    rand = []
    for key, rng in (random or {}).items():
        if isinstance(rng, str):
            rand.append(parse_random(f"{key}={rng}"))
        elif isinstance(rng, (tuple, list)) and (len(rng) == 2 or (len(rng) == 3
                                                                  and rng[2] == "log")):
            rand.append(RandomAxis(key, float(rng[0]), float(rng[1]),
                                   log=len(rng) == 3 and rng[2] == "log"))
        else:
            raise SweepError(f"random {key!r}: expected (lo, hi) or (lo, hi, 'log'), got {rng!r}")
    return ParameterSpace(scenario, names, tuple(axes), tuple(rand), **kwargs)


def prepare(space: ParameterSpace, *, out: str | Path | None = None, resume: bool = False,
            force: bool = False, save_runs: str | Path | None = None,
            ) -> tuple[list[RunPoint], ResultsTable, str | None]:
    """Validate every point, open the table and make the recordings folder.

    Everything that can be checked (keys, values, output file, recording
    folder) is checked here, before a cluster starts.

    Returns:
        The points, the results table and the absolute recordings folder (or ``None``).
    """
    points = space.points()
    if resume and force:
        raise SweepError("resume and force exclude each other")
    if resume and out is None:
        raise SweepError("resume needs an output file (out=...)")
    table = ResultsTable(out, resume=resume, force=force)
    if save_runs is None:
        return points, table, None
    folder = Path(save_runs).resolve()
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise SweepError(f"cannot create the recordings folder {folder}: {err}") from err
    refusal = folder_refusal(folder)
    if refusal is not None:
        raise SweepError(f"the recordings folder: {refusal}")
    if not (resume or force):  # a recording already there is a run of an earlier sweep
        taken = sorted(p.run_id for p in points if (folder / f"{p.run_id}.h5").exists())
        if taken:
            raise SweepError(f"{folder} already holds the recordings of {len(taken)} of these "
                             f"runs (e.g. {taken[0]}.h5); pass --resume or --force")
    return points, table, str(folder)


def run_sweep(space: ParameterSpace, *, out: str | Path | None = None,
              cluster: ClusterConfig | None = None, resume: bool = False, force: bool = False,
              save_runs: str | Path | None = None, quiet: bool = True,
              on_row: RowCallback | None = None) -> pd.DataFrame:
    """Run the points of ``space`` not yet in ``out``; one row per point, in point order."""
    points, table, runs_dir = prepare(space, out=out, resume=resume, force=force,
                                      save_runs=save_runs)
    execute(points, table, cluster or ClusterConfig(), save_runs=runs_dir, quiet=quiet,
            on_row=on_row)
    return table.frame(p.run_id for p in points)


def sweep(scenario: str, controllers: str | Sequence[str] = DEFAULT_CONTROLLER, *,
          grid: Mapping[str, Any] | None = None, random: Mapping[str, Any] | None = None,
          samples: int | None = None, seed: int = 0, out: str | Path | None = None,
          workers: int | None = None, scheduler: str | None = None, resume: bool = False,
          force: bool = False, retries: int = 3, save_runs: str | Path | None = None,
          urdf: str | None = None, tip_frame: str = "tip", quiet: bool = True,
          on_row: RowCallback | None = None,
          design: Sequence[Mapping[str, Any]] | None = None) -> pd.DataFrame:
    """Run a parameter sweep on Dask and return one row per run.

    Args:
        scenario: ``wall``, ``circle`` or ``free``.
        controllers: One registry name or several (crossed with everything else).
        grid: ``{key: [values]}``, e.g. ``{"env.k_e": [500, 1000], "pd.kp": [(31, 45, 15)]}``;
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
        design: Explicit sample points instead of ``random`` (e.g. a Latin hypercube),
            each ``{key: value}`` with the same keys; crossed with ``grid`` and
            ``controllers`` like random samples.

    Raises:
        ConfigError: An unknown key (the message lists the valid ones) or a bad
            value, before anything runs.
        SweepError: A malformed sweep, an existing ``out``, or an unusable cluster.
    """
    space = space_from_mappings(scenario, controllers, grid, random, samples=samples,
                                seed=seed, urdf=urdf, tip_frame=tip_frame,
                                design=tuple(tuple(p.items()) for p in design or ()))
    return run_sweep(space, out=out, cluster=ClusterConfig(workers, scheduler, retries),
                     resume=resume, force=force, save_runs=save_runs, quiet=quiet,
                     on_row=on_row)
