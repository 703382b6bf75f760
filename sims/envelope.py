"""Study: the reproducibility envelope of the paper's section 4 over its unstated parameters.

    python sims/envelope.py           # 600 Latin-hypercube points, full-length tasks (~7 min)
    python sims/envelope.py --quick   # 12 points on 2 s tasks (CI), written under out/

Every point of a Latin hypercube over the parameters the paper does not give
(planar_ctrl.paper.envelope.PARAMETERS: beta, alpha, the fuzzy input scalings, the fuzzy
structure, the K_I reading, o_max, the ADALINE's training signal, the home pose, the
wall segment's duration) runs the wall task with ``proposed`` and with ``nn-pid``
alone (the Fig. 5 ablation), on the compiled plant, as Dask sweeps.  The first
``--circle`` points also run the circle with ``proposed``, and the first ``--rods``
points the wall on the slender-rods inertia reading.  Each run is scored against the
paper's entries (Table 3's six joint errors, its 5.795 mN force bound, Fig. 5's three
ratios); each parameter's first-order index on every Table 3/4 entry ranks them.

Writes the figures and ``summary.json`` to ``docs/reproduction/envelope/`` and the
``envelope`` block of ``docs/reproduction.md``; the raw tables (Parquet) stay under
``out/envelope/`` and are resumed from there.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib as mpl
import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from planar_ctrl import PlanarCtrlError
from planar_ctrl.cli._common import nonneg_int, positive_int
from planar_ctrl.paper.envelope import (
    ENTRIES3,
    ENTRIES4,
    PAPER_RATIO,
    PARAMETERS,
    design,
    overrides,
    paper_checks,
    paper_value,
    sensitivity,
)
from planar_ctrl.paper.reproduce import check_doc, update_doc
from planar_ctrl.results.tables import fmt, md_table
from planar_ctrl.sweep import local_cluster, sweep

ROOT = Path(__file__).resolve().parents[1]
RODS = ROOT / "urdf" / "planar_3dof_rods.urdf"
QUICK_TASK = {"scenario.t_approach": 1.0}
RATIO_NAMES = tuple(f"ratio_{j}" for j in range(3))


def _design_keys(points: Sequence[Mapping[str, Any]], controller: str, scenario: str,
                 quick: bool) -> list[dict[str, str]]:
    out = []
    for p in points:
        keys = overrides(p, controller)
        if scenario == "circle":
            keys.pop("scenario.t_wall")
            if quick:
                keys["scenario.t_circle"] = "2"
        elif quick:
            keys["scenario.t_wall"] = "1"
        out.append(keys)
    return out


def _run(scenario: str, controller: str, points: Sequence[Mapping[str, Any]], out: Path,
         args: argparse.Namespace, scheduler: str, urdf: Path | None = None) -> pd.DataFrame:
    keys = _design_keys(points, controller, scenario, args.quick)
    df = sweep(scenario, controller, design=keys, grid=QUICK_TASK if args.quick else None,
               out=out, scheduler=scheduler, resume=out.exists() and not args.fresh,
               force=args.fresh, quiet=args.quiet, urdf=str(urdf) if urdf else None)
    if len(df) != len(points):
        raise PlanarCtrlError(f"{out}: {len(df)} rows for {len(points)} points")
    return df.reset_index(drop=True)


def _col(df: pd.DataFrame, key: str) -> np.ndarray:
    done = (df["status"] == "completed").to_numpy()
    vals = df[key].to_numpy(dtype=float) if key in df else np.full(len(df), np.nan)
    return np.where(done, vals, np.nan)


def _log_abs(v: np.ndarray) -> np.ndarray:
    return np.log10(np.maximum(np.abs(v), 1e-15))


def analyse(points: list[dict[str, Any]], wall: pd.DataFrame, nn: pd.DataFrame,
            circle: pd.DataFrame, rods: pd.DataFrame) -> dict[str, Any]:
    """Scores, envelope answer, sensitivity: the JSON summary."""
    rows_p, rows_n = wall.to_dict("records"), nn.to_dict("records")
    checks = [paper_checks(p, n) for p, n in zip(rows_p, rows_n, strict=True)]
    count = np.array([c["count"] for c in checks])
    joints = np.array([all(c["joints"]) for c in checks])
    force = np.array([c["force"] for c in checks])
    ratio = np.array([all(c["ratio"]) for c in checks])
    # How far each run is from meeting everything: the worst factor over the 10 entries.
    short, factors = [], []
    names = [k.replace("table3.", "") for k in ENTRIES3[:6]] + ["force bound", *RATIO_NAMES]
    for p, c in zip(rows_p, checks, strict=True):
        if p["status"] != "completed":
            short.append(math.inf)
            factors.append([math.inf] * len(names))
            continue
        f = [abs(float(p[k])) / abs(paper_value(k)) for k in ENTRIES3[:6]]
        f.append(float(p[ENTRIES3[-1]]) / paper_value(ENTRIES3[-1]))
        f += [PAPER_RATIO[j] / r if r > 0 else math.inf for j, r in enumerate(c["ratios"])]
        short.append(max(f) if all(math.isfinite(v) for v in f) else math.inf)
        factors.append(f)
    short_arr = np.array(short)
    best = int(np.argmin(short_arr))
    fac = np.array(factors)  # (n, 10): factor off each entry, <= 1 meets it
    group = {"joints": fac[:, :6].max(axis=1), "force": fac[:, 6], "ratios": fac[:, 7:].max(axis=1)}
    closest = {f"{a}+{b}": float(np.min(np.maximum(group[a], group[b])))
               for a, b in (("joints", "force"), ("joints", "ratios"), ("force", "ratios"))}
    closest["all three"] = float(short_arr[best])
    outputs: dict[str, np.ndarray] = {k: _log_abs(_col(wall, k)) for k in ENTRIES3}
    for j, name in enumerate(RATIO_NAMES):
        outputs[name] = np.log10(np.array([c["ratios"][j] for c in checks]))
    outputs["paper_entries_met"] = count.astype(float)
    sens = sensitivity(points, outputs)
    sens4 = sensitivity(points[:len(circle)], {k: _log_abs(_col(circle, k)) for k in ENTRIES4})
    met4 = [sum(bool(r["status"] == "completed") and abs(float(r[k])) <= abs(paper_value(k))
                for k in ENTRIES4) for r in circle.to_dict("records")]
    rank = sorted(PARAMETERS, key=lambda p: -np.nanmean(
        [sens[o][p.name]["S1"] for o in outputs] + [sens4[o][p.name]["S1"] for o in sens4]))
    return {
        "n": len(points), "completed": int((wall["status"] == "completed").sum()),
        "nn_completed": int((nn["status"] == "completed").sum()),
        "count_hist": np.bincount(count, minlength=11).tolist(),
        "met": {"joints": int(joints.sum()), "force": int(force.sum()), "ratio": int(ratio.sum()),
                "joints_force": int((joints & force).sum()),
                "joints_ratio": int((joints & ratio).sum()),
                "force_ratio": int((force & ratio).sum()),
                "all": int((joints & force & ratio).sum())},
        "per_entry_met": {**{k: int(sum(c["joints"][i] for c in checks))
                             for i, k in enumerate(ENTRIES3[:6])},
                          ENTRIES3[-1]: int(force.sum()),
                          **{n: int(sum(c["ratio"][j] for c in checks))
                             for j, n in enumerate(RATIO_NAMES)}},
        "closest": closest,
        "best": {"index": best, "worst_factor": float(short_arr[best]),
                 "factors": dict(zip(names, factors[best], strict=True)),
                 "point": points[best], "count": int(count[best]),
                 "values": {k: float(rows_p[best][k]) for k in ENTRIES3},
                 "ratios": checks[best]["ratios"]},
        "max_ratio": [float(np.nanmax([c["ratios"][j] for c in checks])) for j in range(3)],
        "min_force": float(np.nanmin(_col(wall, ENTRIES3[-1]))),
        "count": count.tolist(), "worst_factor": [float(v) for v in short_arr],
        "sensitivity": sens, "sensitivity_table4": sens4, "ranking": [p.name for p in rank],
        "circle": {"n": len(circle), "completed": int((circle["status"] == "completed").sum()),
                   "met_hist": np.bincount(np.array(met4, dtype=int), minlength=9).tolist()},
        "rods": {"n": len(rods), "completed": int((rods["status"] == "completed").sum()),
                 "diverged_at_max": float(np.nanmax(rods["diverged_at"].to_numpy(dtype=float)))
                 if rods["diverged_at"].notna().any() else None},
    }


def _axis_values(points: Sequence[Mapping[str, Any]]) -> np.ndarray:
    """Every parameter on [0, 1] (log ranges on a log axis, readings at their levels)."""
    cols = []
    for p in PARAMETERS:
        if p.levels:
            cols.append([(p.levels.index(pt[p.name]) + 0.5) / len(p.levels) for pt in points])
        elif p.log:
            cols.append([(math.log(pt[p.name]) - math.log(p.lo)) / (math.log(p.hi)
                                                                     - math.log(p.lo))
                         for pt in points])
        else:
            cols.append([(pt[p.name] - p.lo) / (p.hi - p.lo) for pt in points])
    return np.array(cols).T  # (n, d)


def plot_parallel(points: list[dict[str, Any]], count: np.ndarray, path: Path) -> Path:
    """Parallel coordinates of the runs, coloured by how many paper entries each meets."""
    fig = Figure(figsize=(12.0, 5.0), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    x = np.arange(len(PARAMETERS))
    vals = _axis_values(points)
    norm = mpl.colors.Normalize(0, 10)
    colors = mpl.colormaps["viridis"]
    for i in np.argsort(count, kind="stable"):  # the best on top
        ax.plot(x, vals[i], color=colors(norm(count[i])), lw=0.6 if count[i] < 7 else 1.4,
                alpha=0.35 if count[i] < 7 else 0.9)
    labels = []
    for k, p in enumerate(PARAMETERS):
        if p.levels:  # each reading named where its lines cross the axis
            for i, level in enumerate(p.levels):
                ax.text(k + 0.05, (i + 0.5) / len(p.levels), level, fontsize=7, va="center",
                        bbox={"facecolor": "white", "alpha": 0.8, "lw": 0})
            labels.append(f"{p.name}\n(readings)")
        else:
            labels.append(f"{p.name}\n{p.lo:g}..{p.hi:g}{' (log)' if p.log else ''}")
    ax.set_xticks(x, labels, fontsize=7)
    ax.set_yticks([0, 1], ["low", "high"])
    ax.set_xlim(-0.3, len(PARAMETERS) - 0.7)
    fig.colorbar(mpl.cm.ScalarMappable(norm=norm, cmap=colors), ax=ax,
         label="paper entries met (of 10: 6 joint errors, force bound, 3 ablation ratios)")
    ax.set_title(f"Reproducibility envelope: {len(points)} wall runs (proposed + nn-pid alone)")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=80)
    return path


def plot_scatter(points: list[dict[str, Any]], summary: Mapping[str, Any], path: Path) -> Path:
    """Pairwise scatter of the four highest-ranked parameters, coloured by entries met."""
    top = summary["ranking"][:4]
    count = np.array(summary["count"])
    params = {p.name: p for p in PARAMETERS}
    vals = _axis_values(points)
    idx = {p.name: k for k, p in enumerate(PARAMETERS)}
    fig = Figure(figsize=(9.0, 8.0), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(top), len(top), squeeze=False)
    order = np.argsort(count, kind="stable")
    for r, a in enumerate(top):
        for c, b in enumerate(top):
            ax = axes[r][c]
            if r == c:
                ks = [k for k in range(11) if (count == k).any()]
                ax.hist([vals[count == k, idx[a]] for k in ks], bins=10, stacked=True,
                        color=[mpl.colormaps["viridis"](k / 10) for k in ks])
            else:
                sc = ax.scatter(vals[order, idx[b]], vals[order, idx[a]], c=count[order], s=6,
                                cmap="viridis", vmin=0, vmax=10)
            for p, axis in ((params[b], ax.xaxis), (params[a], ax.yaxis)):
                if p.levels and not (r == c and axis is ax.yaxis):
                    axis.set_ticks([(i + 0.5) / len(p.levels) for i in range(len(p.levels))],
                                   list(p.levels))
            if r == len(top) - 1:
                ax.set_xlabel(b + (" (log)" if params[b].log else ""), fontsize=8)
            if c == 0:
                ax.set_ylabel(a + (" (log)" if params[a].log else ""), fontsize=8)
            ax.tick_params(labelsize=6)
    fig.colorbar(sc, ax=axes, label="paper entries met (of 10)")
    fig.suptitle("The four parameters with the largest first-order effect (axes on [0, 1])")
    fig.savefig(path, dpi=110)
    return path


def plot_sensitivity(summary: Mapping[str, Any], path: Path) -> Path:
    """Heat map of first-order indices: parameters x Table 3/4 entries."""
    sens = {**summary["sensitivity"], **summary["sensitivity_table4"]}
    outs = list(sens)
    names = summary["ranking"]
    S = np.array([[sens[o][n]["S1"] for o in outs] for n in names])
    fig = Figure(figsize=(13.0, 4.8), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    im = ax.imshow(S, vmin=0, vmax=1, cmap="magma_r", aspect="auto")
    ax.set_yticks(range(len(names)), names, fontsize=8)
    ax.set_xticks(range(len(outs)), [o.replace("table3.", "T3 ").replace("table4.", "T4 ")
                                     .replace("_error", "").replace("max_force_last_10s",
                                                                    "force bound")
                                     for o in outs], rotation=70, ha="right", fontsize=7)
    fig.colorbar(im, ax=ax, label="first-order index S1 (of log10 |entry|)")
    ax.set_title("Which unstated parameter moves which entry (wall: proposed and nn-pid; "
                 "circle: proposed)")
    fig.savefig(path, dpi=110)
    return path


def markdown(summary: Mapping[str, Any], meta: Mapping[str, Any], fig_rel: str) -> str:
    """The generated block of docs/reproduction.md."""
    n, m = summary["n"], summary["met"]
    best = summary["best"]
    rows = [[p.name, "/".join(p.levels) if p.levels else
             f"{p.lo:g} – {p.hi:g}{' (log-uniform)' if p.log else ''}", p.why]
            for p in PARAMETERS]
    parts = [f"Generated by `python sims/envelope.py` on {meta['generated']}: {n} Latin-hypercube "
             f"points (seed {meta['seed']}), {meta['task']}; {meta['runs']} runs, "
             f"{meta['worker_seconds']:.0f} s of worker time ({meta['worker_seconds_mean']:.2f} s "
             f"per run, build and metrics included; about "
             f"{meta['worker_seconds'] / 120:.0f} min on 2 workers).", "",
             md_table(["Parameter", "Range", "Why this range"], rows), "",
             "**Can Table 3's joint errors, its force bound and Fig. 5's ratio hold at once?**", "",
             md_table(["Paper entries met", f"Runs (of {n})"],
                      [["all 6 joint errors of Table 3", str(m["joints"])],
                       ["the 5.795 mN force bound", str(m["force"])],
                       ["all 3 Fig. 5 ratios (710 / 47.7 / 18.4)", str(m["ratio"])],
                       ["joints and force", str(m["joints_force"])],
                       ["joints and ratios", str(m["joints_ratio"])],
                       ["force and ratios", str(m["force_ratio"])],
                       ["**all three at once**", f"**{m['all']}**"]]), "",
             md_table(["Entry", "Runs meeting it"],
                      [[k.replace("table3.", ""), str(v)]
                       for k, v in summary["per_entry_met"].items()]), "",
             f"Runs by number of the 10 entries met (0 … 10): {summary['count_hist']}. "
             f"Largest ablation ratios seen: {fmt(summary['max_ratio'])} (paper 710 / 47.7 / "
             f"18.4); smallest force error over the last 10 s: {fmt(summary['min_force'])} N "
             "(paper 0.005795).", "",
             f"Closest run (smallest worst factor over the 10 entries, "
             f"{fmt(best['worst_factor'])}× off): {best['count']} entries met, at "
             + ", ".join(f"{k} = {fmt(v) if isinstance(v, float) else v}"
                         for k, v in best["point"].items())
             + f"; ratios {fmt(best['ratios'])}, force {fmt(best['values'][ENTRIES3[-1]])} N. "
             "Its factor off each entry (≤ 1 meets it): "
             + ", ".join(f"{k} {fmt(v, 2)}" for k, v in best["factors"].items()) + ".", "",
             "How close any run comes to meeting each pair of claims, and all three: the "
             "smallest, over the runs, of the larger factor off (≤ 1 meets; the factor of a "
             "group is its worst entry's): "
             + ", ".join(f"{k} {fmt(v, 3)}×" for k, v in summary["closest"].items()) + ".", "",
             f"Rods inertia reading: {summary['rods']['completed']} of {summary['rods']['n']} "
             f"wall runs complete. Circle: {summary['circle']['completed']} of "
             f"{summary['circle']['n']} complete; runs by Table 4 entries met (0 … 8): "
             f"{summary['circle']['met_hist']}.", "",
             "**Sensitivity ranking** (mean first-order index over every Table 3/4 entry, "
             "the ablation ratios and the count met):", ""]
    sens = {**summary["sensitivity"], **summary["sensitivity_table4"]}
    outs = list(sens)
    head = ["Entry", *summary["ranking"]]
    body = []
    for o in outs:
        cells = []
        for name in summary["ranking"]:
            e = sens[o][name]
            s1 = e["S1"]
            rho = e.get("rho")
            cells.append(fmt(s1, 2) + (f" ({rho:+.2f})" if rho is not None and math.isfinite(rho)
                                       else ""))
        body.append([o.replace("table3.", "T3 ").replace("table4.", "T4 "), *cells])
    mean = [fmt(np.nanmean([sens[o][name]["S1"] for o in outs]), 2)
            for name in summary["ranking"]]
    body.append(["**mean S1**", *mean])
    parts += [md_table(head, body), "",
              "Each cell: the first-order index S1 of log10 |entry| (share of its variance "
              "explained by that parameter alone, from the given runs by equal-count binning), "
              "and Spearman's ρ for a continuous parameter (its sign: which way it moves the "
              "entry). Runs that did not complete are left out of the entries.", "",
              f"![Parallel coordinates of the runs]({fig_rel}/parallel.png)", "",
              f"![Pairwise scatter of the top four parameters]({fig_rel}/scatter.png)", "",
              f"![First-order indices]({fig_rel}/sensitivity.png)"]
    return "\n".join(parts) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """Run the study (resuming its tables), write its figures, summary and doc block."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="12 points on 2 s tasks (CI)")
    parser.add_argument("--samples", type=positive_int,
                        help="design points (default 600; quick 12)")
    parser.add_argument("--circle", type=positive_int,
                        help="of them on the circle (default 200; quick 3)")
    parser.add_argument("--rods", type=positive_int,
                        help="of them on the rods URDF (default 24; quick 2)")
    parser.add_argument("--seed", type=nonneg_int, default=0,
                        help="Latin hypercube seed (default 0)")
    parser.add_argument("--out", type=Path, help="raw tables folder (default out/envelope)")
    parser.add_argument("--docs", type=Path, help="figures and summary.json folder (default "
                        "docs/reproduction/envelope; quick: under --out)")
    parser.add_argument("--doc", type=Path, help="Markdown file with the envelope markers "
                        "(default docs/reproduction.md; quick: none)")
    parser.add_argument("--workers", type=positive_int,
                        help="local workers (default: one per core)")
    parser.add_argument("--fresh", action="store_true", help="overwrite the tables, no resume")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    n = args.samples or (12 if args.quick else 600)
    n_c = min(n, args.circle if args.circle is not None else (3 if args.quick else 200))
    n_r = min(n, args.rods if args.rods is not None else (2 if args.quick else 24))
    out = args.out or ROOT / "out" / ("envelope_quick" if args.quick else "envelope")
    docs = args.docs or (out / "docs" if args.quick else ROOT / "docs" / "reproduction"
                         / "envelope")
    doc = args.doc or (None if args.quick else ROOT / "docs" / "reproduction.md")
    start = time.perf_counter()
    try:
        if doc is not None:
            check_doc(doc, ("envelope",))  # before the study, not after it
        points = design(n, args.seed)
        out.mkdir(parents=True, exist_ok=True)
        # One cluster for the four sweeps: its workers start and warm up once.
        with local_cluster(args.workers) as cluster:
            at = cluster.scheduler_address
            wall = _run("wall", "proposed", points, out / "wall_proposed.parquet", args, at)
            nn = _run("wall", "nn-pid", points, out / "wall_nn_pid.parquet", args, at)
            circle = _run("circle", "proposed", points[:n_c], out / "circle_proposed.parquet",
                          args, at)
            rods = _run("wall", "proposed", points[:n_r], out / "wall_rods.parquet", args, at,
                        RODS)
        summary = analyse(points, wall, nn, circle, rods)
    except PlanarCtrlError as err:
        print(f"envelope: {err}", file=sys.stderr)
        return 2
    seconds = time.perf_counter() - start
    workers = wall["worker"].nunique() if "worker" in wall else 0
    # Worker time of every run, whether it ran now or in an earlier (resumed) invocation.
    per_run = pd.concat([df["worker_seconds"] for df in (wall, nn, circle, rods)]).astype(float)
    meta = {"generated": time.strftime("%Y-%m-%d"), "seed": args.seed, "quick": args.quick,
            "task": "2 s tasks (--quick)" if args.quick else
            "full-length wall (10 s approach + t_wall) and circle (30 s)",
            "runs": 2 * n + n_c + n_r, "seconds": seconds, "workers": int(workers),
            "worker_seconds": float(per_run.sum()), "worker_seconds_mean": float(per_run.mean())}
    docs.mkdir(parents=True, exist_ok=True)
    count = np.array(summary["count"])
    figs = [plot_parallel(points, count, docs / "parallel.png"),
            plot_scatter(points, summary, docs / "scatter.png"),
            plot_sensitivity(summary, docs / "sensitivity.png")]
    (docs / "summary.json").write_text(json.dumps({"meta": meta, "points": points, **summary},
                                                  indent=1, default=str) + "\n")
    text = markdown(summary, meta, "reproduction/envelope")
    if doc is not None:
        try:
            update_doc(doc, {"envelope": text})
        except PlanarCtrlError as err:  # the tables and figures are written: say where
            print(f"envelope: {err}; the tables are in {out}, the figures in {docs}",
                  file=sys.stderr)
            return 2
    else:
        (docs / "envelope.md").write_text(text)
    print(text)
    print(f"{meta['runs']} runs in {seconds:.0f} s; figures {', '.join(str(f) for f in figs)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
