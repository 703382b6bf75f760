"""Study: the paper's controller against baselines over wall stiffness and payload.

    python sims/study_stiffness_payload.py           # 7 stiffnesses x 6 payloads, 20 s wall task
    python sims/study_stiffness_payload.py --quick   # 3 x 3 on a 2 s wall task (CI)

The wall task of the paper (section 4) is run for each controller over wall
stiffness k_e from 100 N/m to 10 kN/m (the paper: 1 kN/m) and tip payload
from 0 to 1 kg (the paper: 0.1 kg), as one Dask sweep.  The figure shows the
Table 3 force metric, max |F^d - f| over the last 10 s, against each factor
with the other at the paper's value; runs that diverged are crosses on the
axis and counted in the legend; the printed table covers every point.
Results are resumed from ``--out``, so adding a controller runs only its
points.  Controllers that are not registered are skipped with a
warning, never replaced.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from planar_ctrl import PlanarCtrlError, PlanarCtrlWarning, controller_names
from planar_ctrl.cli._common import positive_int
from planar_ctrl.sweep import sweep
from planar_ctrl.sweep.report import summary_markdown

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_CONTROLLERS = "proposed,pd-gravity,computed-torque,impedance"
METRIC = "table3.max_force_error_last_10s"
FALLBACK_METRIC = "max_abs_force_error"


#: The paper's values: the other factor is held at these in each panel.
NOMINAL = {"env.k_e": 1000.0, "sim.payload": 0.1}


def grid(quick: bool) -> dict[str, list[float]]:
    """The swept values (and, for --quick, the compressed task); both hold the nominals."""
    if quick:
        return {"env.k_e": [100.0, 1000.0, 10000.0], "sim.payload": [0.0, 0.1, 1.0],
                "scenario.t_approach": [1.0], "scenario.t_wall": [1.0]}
    return {"env.k_e": [float(v) for v in np.geomspace(100.0, 10000.0, 7)],
            "sim.payload": [0.0, 0.1, 0.25, 0.5, 0.75, 1.0]}


def available(names: Sequence[str]) -> list[str]:
    """``names`` that are registered; a warning for each one that is not."""
    known = set(controller_names())
    for name in names:
        if name not in known:
            warnings.warn(f"controller {name!r} is not registered; skipped (registered: "
                          f"{', '.join(sorted(known))})", PlanarCtrlWarning, stacklevel=2)
    return [n for n in names if n in known]


def _panel(ax: Axes, df: pd.DataFrame, x: str, held: str, metric: str) -> None:
    at = df[np.isclose(df[held].astype(float), NOMINAL[held])]
    for i, (name, sub) in enumerate(sorted(at.groupby("controller"), key=lambda g: str(g[0]))):
        ok = sub[(sub["status"] == "completed") & sub[metric].notna()].sort_values(x)
        bad = sub[sub["status"] != "completed"]
        n_div = int((df[(df["controller"] == name)]["status"] == "diverged").sum())
        label = f"{name} ({n_div} runs diverged in all)" if n_div else str(name)
        color = f"C{i % 10}"
        ax.plot(ok[x], ok[metric], "-o", ms=3, color=color, label=label)
        # Runs that did not complete have no full-task metric: crosses on the x axis.
        ax.plot(bad[x], np.full(len(bad), 0.02), "x", color=color,
                transform=ax.get_xaxis_transform(), clip_on=False, in_layout=False)
    ax.grid(True, alpha=0.3)


def plot(df: pd.DataFrame, metric: str, path: Path, title: str) -> Path:
    """Metric vs stiffness at the paper's payload (left) and vs payload at its stiffness."""
    fig = Figure(figsize=(10.0, 4.2), layout="constrained")
    FigureCanvasAgg(fig)
    left, right = fig.subplots(1, 2)
    _panel(left, df, "env.k_e", "sim.payload", metric)
    _panel(right, df, "sim.payload", "env.k_e", metric)
    left.set_xscale("log")
    left.set_xlabel(f"wall stiffness k_e [N/m] (payload {NOMINAL['sim.payload']:g} kg)")
    right.set_xlabel(f"payload [kg] (k_e {NOMINAL['env.k_e']:g} N/m)")
    for ax in (left, right):
        ax.set_ylabel(f"{metric} [N]")
    done = df.loc[df["status"] == "completed", metric].dropna()
    if len(done) and (done > 0).all() and done.max() / done.min() >= 100:
        left.set_yscale("log")
    left.legend(fontsize="small")
    fig.suptitle(title)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    return path


def main(argv: Sequence[str] | None = None) -> int:
    """Run the study, save its table and figure, print its summary."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--controllers", default=DEFAULT_CONTROLLERS,
                        help=f"comma-separated registry names (default {DEFAULT_CONTROLLERS})")
    parser.add_argument("--quick", action="store_true", help="3 x 3 points on a 2 s task")
    parser.add_argument("--out", type=Path, help="results table (default under out/)")
    parser.add_argument("--figure", type=Path,
                        help="PNG (default docs/img/study_stiffness_payload.png; with "
                        "--quick out/study_stiffness_payload_quick.png)")
    parser.add_argument("--workers", type=positive_int,
                        help="local workers (default: one per core)")
    parser.add_argument("--scheduler", help="tcp://host:port of a running Dask scheduler")
    parser.add_argument("--fresh", action="store_true", help="overwrite --out, do not resume")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    stem = "study_stiffness_payload" + ("_quick" if args.quick else "")
    out = args.out or ROOT / "out" / f"{stem}.parquet"
    figure = args.figure or (ROOT / "out" / f"{stem}.png" if args.quick
                             else ROOT / "docs" / "img" / "study_stiffness_payload.png")
    names = available([n.strip() for n in args.controllers.split(",") if n.strip()])
    if not names:
        print("study: none of the controllers is registered", file=sys.stderr)
        return 2
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        df = sweep("wall", names, grid=grid(args.quick), out=out, workers=args.workers,
                   scheduler=args.scheduler, resume=out.exists() and not args.fresh,
                   force=args.fresh, quiet=args.quiet)
    except PlanarCtrlError as err:
        print(f"study: {err}", file=sys.stderr)
        return 2
    metric = METRIC if METRIC in df.columns and df[METRIC].notna().any() else FALLBACK_METRIC
    task = "2 s wall task (--quick)" if args.quick else "20 s wall task"
    plot(df, metric, figure, f"Wall force error vs stiffness and payload, {task}")
    print(summary_markdown(df, "env.k_e", [metric], "controller"))
    print(f"\n{len(df)} runs -> {out}\nfigure {figure}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
