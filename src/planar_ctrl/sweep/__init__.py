"""Parameter sweeps of runs on Dask distributed, their results table and reports.

>>> from planar_ctrl.sweep import sweep
>>> df = sweep("wall", ["pd", "pd-gravity"], grid={"env.k_e": [500, 1000]},
...            out="r.parquet")  # doctest: +SKIP
"""

from __future__ import annotations

from ..errors import require_extra

require_extra("sweep", "sweeps")

from .api import SweepConfig, run_sweep, sweep  # noqa: E402
from .axes import GridAxis, RandomAxis, parse_grid, parse_random  # noqa: E402
from .cluster import ClusterConfig, default_workers, local_cluster  # noqa: E402
from .engine import SweepStats  # noqa: E402
from .grid import ParameterSpace, RunPoint  # noqa: E402
from .table import FORMATS, ResultsTable, read_results  # noqa: E402
from .task import STATUSES, flatten_metrics  # noqa: E402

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
