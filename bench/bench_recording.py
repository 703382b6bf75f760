"""HDF5 layout of a recording: write time, read time and size, side by side.

Usage::

    python bench/bench_recording.py            # the paper's 20 s wall task
    python bench/bench_recording.py --repeat 7

One recording (the ``proposed`` wall run) is written with each candidate layout
(contiguous; chunked with gzip at levels 1 and 4, with and without the shuffle
filter; LZF), every write through the same atomic path as a real one (temporary
twin, fsync, link), then read back with h5py.  Each row is the median of
``--repeat`` writes and reads, so the columns compare one machine at one moment.
What ``planar_ctrl.results.recording`` uses is the row marked ``<- used``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

try:  # the installed package (with its compiled plant); else this checkout's source
    import planar_ctrl  # noqa: F401
except ImportError:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

import h5py

from planar_ctrl import RunSpec, run
from planar_ctrl.files import write_new
from planar_ctrl.results import recording

LAYOUTS: dict[str, dict[str, Any]] = {
    "contiguous": {},
    "chunked gzip 1": {"chunks": True, "compression": "gzip", "compression_opts": 1},
    "chunked gzip 4": {"chunks": True, "compression": "gzip", "compression_opts": 4},
    "shuffle + gzip 1": {"chunks": True, "compression": "gzip", "compression_opts": 1,
                         "shuffle": True},
    "shuffle + gzip 4": {"chunks": True, "compression": "gzip", "compression_opts": 4,
                         "shuffle": True},
    "lzf": {"chunks": True, "compression": "lzf"},
    "shuffle + lzf": {"chunks": True, "compression": "lzf", "shuffle": True},
    # h5py's automatic chunks are small (tens of KB); whole 8192-row blocks are its best case.
    "8192-row shuffle+lzf": {"chunks": "rows", "compression": "lzf", "shuffle": True},
    "8192-row shuffle+gz1": {"chunks": "rows", "compression": "gzip", "compression_opts": 1,
                             "shuffle": True},
}
_BLOCK = 8192


def _write(arrays: dict[str, np.ndarray], path: Path, opts: dict[str, Any]) -> None:
    def body(tmp: Path) -> None:
        with h5py.File(tmp, "w") as h5:
            for name, arr in arrays.items():
                o = dict(opts)
                if o.get("chunks") == "rows":
                    o["chunks"] = (min(_BLOCK, arr.shape[0]), *arr.shape[1:])
                h5.create_dataset(name, data=arr, **o)
    write_new(path, body, force=True)


def _read(path: Path) -> None:
    with h5py.File(path, "r") as h5:
        for name in h5:
            h5[name][()]


def main(argv: list[str] | None = None) -> int:
    """Print one row per layout: size, write and read times."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--duration", type=float, default=None,
                        help="simulated seconds (default: the whole 20 s task)")
    args = parser.parse_args(argv)
    out = run(RunSpec("wall", "proposed", duration=args.duration))
    rec = out.recording
    arrays = {n: np.asarray(rec.data[n], dtype=np.float64) for n in recording.DATASETS}
    arrays.update({f"controller_{k.replace('/', '_')}": np.asarray(v, dtype=np.float64)
                   for k, v in rec.signals.items()})
    raw = sum(a.nbytes for a in arrays.values())
    used = recording.DATASET_OPTIONS
    print(f"{len(arrays)} datasets, {rec.data['t'].size} rows, {raw / 1e6:.2f} MB of float64; "
          f"median of {args.repeat}")
    print(f"{'layout':<21} {'size [MB]':>10} {'ratio':>6} {'write [ms]':>11} {'read [ms]':>10}")
    with tempfile.TemporaryDirectory() as tmp:
        for label, opts in LAYOUTS.items():
            path = Path(tmp) / "rec.h5"
            w, r = [], []
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                _write(arrays, path, opts)
                w.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                _read(path)
                r.append(time.perf_counter() - t0)
            size = path.stat().st_size
            mark = "  <- used" if opts == used else ""
            print(f"{label:<21} {size / 1e6:>10.2f} {raw / size:>6.2f} "
                  f"{1e3 * statistics.median(w):>11.1f} {1e3 * statistics.median(r):>10.1f}{mark}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
