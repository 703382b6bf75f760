"""Parameter sweeps of runs on Dask distributed, their results table and reports.

>>> from planar_ctrl.sweep import sweep
>>> df = sweep("wall", ["pd", "pd-gravity"], grid={"env.k_e": [500, 1000]},
...            out="r.parquet")  # doctest: +SKIP
"""

from __future__ import annotations

from .api import SweepConfig, run_sweep, sweep
from .axes import GridAxis, RandomAxis, parse_grid, parse_random
from .engine import ClusterConfig, SweepStats, default_workers, local_cluster
from .grid import ParameterSpace, RunPoint
from .table import FORMATS, ResultsTable, read_results
from .task import STATUSES, flatten_metrics

__all__ = [
    "FORMATS",
    "STATUSES",
    "ClusterConfig",
    "GridAxis",
    "ParameterSpace",
    "RandomAxis",
    "ResultsTable",
    "RunPoint",
    "SweepConfig",
    "SweepStats",
    "default_workers",
    "flatten_metrics",
    "local_cluster",
    "parse_grid",
    "parse_random",
    "read_results",
    "run_sweep",
    "sweep",
]
