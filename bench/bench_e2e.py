"""What a user waits for, end to end, side by side with what it is made of.

Usage::

    python bench/bench_e2e.py              # every row, each fresh-process row 5 times
    python bench/bench_e2e.py --repeat 3   # fewer repeats
    python bench/bench_e2e.py --skip-envelope --skip-sweep

Every row is timed in this one run, so the ratios compare one machine at one moment
(these machines are shared and noisy; the medians are what is compared):

* **floor**: ``python -c "import pinocchio, numpy, h5py"`` in a fresh process, the
  least any run of a Pinocchio model that writes HDF5 can cost; ``import argparse``
  is the floor of a bare command-line program;
* ``planar-ctrl --help`` and ``planar-ctrl run --help``, fresh processes;
* ``planar-ctrl run wall --json --out ...``, a fresh process, broken down by phase from
  the run's own ``timings`` (``run --json``): the rest of the wall time is the
  interpreter, the imports, the parsing and the summary;
* ``run(RunSpec(...))`` warm in this process: the same spec again, and with a gain
  changed (what a tuning loop does), against that run's loop time;
* a 16-point sweep (``proposed``, wall, 4 stiffnesses x 4 fuzzy gains) on 2 local
  workers: the median in-worker seconds per run against the median loop time;
* ``python sims/envelope.py --quick``, a fresh process.

The issue-18 targets are checked at the end, each as a ratio measured here.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

try:  # the installed package (with its compiled plant); else this checkout's source
    import planar_ctrl  # noqa: F401
except ImportError:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

ROOT = Path(__file__).resolve().parents[1]
PHASES = ("resolve", "arm", "task", "controller", "loop", "record", "write")


def _cli() -> list[str]:
    exe = shutil.which("planar-ctrl")
    return [exe] if exe else [sys.executable, "-m", "planar_ctrl"]


def _fresh(cmd: Sequence[str], repeat: int, cwd: Path | None = None) -> tuple[float, list[str]]:
    """Median wall seconds of ``cmd`` in fresh processes, and each run's stdout."""
    times, outs = [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        done = subprocess.run(list(cmd), capture_output=True, text=True, cwd=cwd, check=False)
        times.append(time.perf_counter() - t0)
        if done.returncode != 0:
            raise SystemExit(f"{' '.join(cmd)} exited {done.returncode}: {done.stderr[-800:]}")
        outs.append(done.stdout)
    return statistics.median(times), outs


def _row(label: str, seconds: float, note: str = "") -> None:
    print(f"  {label:<52} {seconds:>9.3f} s  {note}")


def _cli_run(repeat: int, tmp: Path) -> dict[str, float]:
    """``planar-ctrl run wall`` in fresh processes: medians of the total and each phase."""
    totals: list[float] = []
    phases: dict[str, list[float]] = {p: [] for p in (*PHASES, "rest", "loop_steps")}
    for i in range(repeat):
        out = tmp / f"wall-{i}.h5"
        total, (stdout,) = _fresh([*_cli(), "run", "wall", "--json", "--out", str(out)], 1)
        summary = json.loads(stdout)
        timings = summary.get("timings", {})
        totals.append(total)
        for p in PHASES:
            phases[p].append(float(timings.get(p, float("nan"))))
        phases["rest"].append(total - sum(float(timings.get(p, 0.0)) for p in PHASES))
        phases["loop_steps"].append(float(summary["wall_seconds"]))
    med = {p: statistics.median(v) for p, v in phases.items()}
    med["total"] = statistics.median(totals)
    return med


def _warm(repeat: int) -> dict[str, float]:
    from planar_ctrl import RunSpec, run

    spec = RunSpec("wall", "proposed")
    run(spec)  # the first call builds the arm, the reference and the kernels' tables
    same, other, loops = [], [], []
    for i in range(repeat):
        t0 = time.perf_counter()
        out = run(spec)
        same.append(time.perf_counter() - t0)
        loops.append(out.result.wall_seconds)
        t0 = time.perf_counter()
        run(RunSpec("wall", "proposed", overrides={"fuzzy-pid.gain": f"{40 + i},30,20"}))
        other.append(time.perf_counter() - t0)
    return {"same": statistics.median(same), "gain": statistics.median(other),
            "loop": statistics.median(loops)}


def _sweep(workers: int) -> dict[str, float]:
    from planar_ctrl.sweep import sweep

    t0 = time.perf_counter()
    df = sweep("wall", "proposed", grid={"env.k_e": [500, 1000, 1500, 2000],
                                          "fuzzy-pid.gain": ["45,35,20", "40,30,20",
                                                             "50,40,25", "35,30,15"]},
               workers=workers, quiet=True)
    span = time.perf_counter() - t0
    done = df[df["status"] == "completed"]
    return {"runs": float(len(df)), "completed": float(len(done)), "span": span,
            "worker": float(statistics.median(done["worker_seconds"])),
            "loop": float(statistics.median(done["wall_seconds"]))}


def _envelope_full(workers: int) -> float:
    import pandas as pd

    with tempfile.TemporaryDirectory() as tmp:
        tables = Path(tmp) / "tables"
        seconds, _ = _fresh([sys.executable, str(ROOT / "sims" / "envelope.py"), "--fresh",
                             "--quiet", "--workers", str(workers), "--out", str(tables),
                             "--docs", str(Path(tmp) / "docs"),
                             "--doc", str(_doc_copy(Path(tmp)))], 1)
        df = pd.concat([pd.read_parquet(p) for p in sorted(tables.glob("*.parquet"))])
    loop = float(df["wall_seconds"].sum())
    _row(f"python sims/envelope.py --fresh ({len(df)} runs, {workers} workers)", seconds)
    _row("  its floor: the runs' loop time / workers", loop / workers,
         f"(median in-worker {df['worker_seconds'].median():.3f} s per run against "
         f"{df['wall_seconds'].median():.3f} s of loop)")
    return seconds


def _doc_copy(folder: Path) -> Path:
    doc = folder / "reproduction.md"  # the envelope rewrites its block here, not in docs/
    doc.write_text((ROOT / "docs" / "reproduction.md").read_text())
    return doc


def main(argv: list[str] | None = None) -> int:
    """Print every row and the targets."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=5, help="fresh processes per row")
    parser.add_argument("--workers", type=int, default=2, help="sweep workers (default 2)")
    parser.add_argument("--skip-sweep", action="store_true")
    parser.add_argument("--skip-envelope", action="store_true")
    parser.add_argument("--envelope-full", action="store_true",
                        help="also time the full envelope (1424 runs; minutes) and its floor: "
                        "the runs' own loop time over the workers")
    args = parser.parse_args(argv)
    r = args.repeat
    print(f"python {sys.version.split()[0]}, {os.cpu_count()} cores, load "
          f"{os.getloadavg()[0]:.2f}; medians of {r} fresh processes")
    floor, _ = _fresh([sys.executable, "-c", "import pinocchio, numpy, h5py"], r)
    bare, _ = _fresh([sys.executable, "-c", "import argparse"], r)
    help_top, _ = _fresh([*_cli(), "--help"], r)
    help_run, _ = _fresh([*_cli(), "run", "--help"], r)
    print("start-up")
    _row('python -c "import pinocchio, numpy, h5py" (floor)', floor)
    _row('python -c "import argparse"', bare)
    _row("planar-ctrl --help", help_top, f"{help_top / bare:.1f}x argparse")
    _row("planar-ctrl run --help", help_run, f"{help_run / bare:.1f}x argparse")

    with tempfile.TemporaryDirectory() as tmp:
        cli = _cli_run(r, Path(tmp))
    print("planar-ctrl run wall --json --out RUN.h5 (fresh process), by phase")
    _row("interpreter, imports, parsing, summary", cli["rest"])
    for p in PHASES:
        _row(f"  {p}", cli[p], "(of which stepping: "
             f"{cli['loop_steps']:.3f} s)" if p == "loop" else "")
    _row("total", cli["total"], f"{cli['total'] / (floor + cli['loop_steps']):.2f}x "
         "(floor + loop)")

    warm = _warm(r)
    print("run(RunSpec('wall', 'proposed')) warm, in-process")
    _row("loop (stepping)", warm["loop"])
    _row("the same spec again", warm["same"], f"{warm['same'] / warm['loop']:.2f}x loop")
    _row("a gain changed", warm["gain"], f"{warm['gain'] / warm['loop']:.2f}x loop")

    sw: dict[str, float] | None = None
    if not args.skip_sweep:
        sw = _sweep(args.workers)
        print(f"sweep: 16 wall runs of proposed on {args.workers} local workers")
        _row("whole sweep (cluster start included)", sw["span"],
             f"{sw['completed']:.0f}/{sw['runs']:.0f} completed")
        _row("median in-worker seconds per run", sw["worker"],
             f"{sw['worker'] / sw['loop']:.2f}x its loop ({sw['loop']:.3f} s)")

    env_s: float | None = None
    if not args.skip_envelope:
        with tempfile.TemporaryDirectory() as tmp:
            env_s, _ = _fresh([sys.executable, str(ROOT / "sims" / "envelope.py"), "--quick",
                               "--quiet", "--fresh", "--out", str(Path(tmp) / "tables"),
                               "--docs", str(Path(tmp) / "docs")], 1)
        print("envelope")
        _row("python sims/envelope.py --quick (fresh process)", env_s)
    env_full = _envelope_full(args.workers) if args.envelope_full else None

    targets: list[tuple[str, float, float]] = [
        ("run wall / (floor + loop)", cli["total"] / (floor + cli["loop_steps"]), 2.0),
        ("--help / import argparse", help_top / bare, 10.0),
        ("run --help / import argparse", help_run / bare, 10.0),
        ("run() warm / loop", warm["same"] / warm["loop"], 1.5),
        ("run() warm, gain changed / loop", warm["gain"] / warm["loop"], 1.5),
    ]
    if sw is not None:
        targets.append(("sweep point in-worker / loop", sw["worker"] / sw["loop"], 1.5))
    if env_full is not None:
        targets.append(("full envelope [s]", env_full, 90.0))
    print("targets (issue 18)")
    for label, value, limit in targets:
        print(f"  {label:<40} {value:>7.2f}  (at most {limit:g})  "
              f"{'met' if value <= limit else 'NOT MET'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
