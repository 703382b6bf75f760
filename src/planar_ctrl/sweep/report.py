"""Figures (PNG, Agg) and a markdown summary of a sweep's results table.

Plots use :class:`matplotlib.figure.Figure` directly, not ``pyplot``, so
nothing here touches the process-wide backend or figure registry.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..errors import SweepError, mathtext_safe, terminal_safe
from ..files import write_new
from .table import read_results

__all__ = [
    "DEFAULT_METRICS",
    "Report",
    "param_columns",
    "plot_metric",
    "report",
    "summary_markdown",
]

#: Metrics plotted when none is asked for (those present in the table).
DEFAULT_METRICS: tuple[str, ...] = ("max_abs_force_error", "table3.max_force_error_last_10s",
                                    "rms_force_error_contact", "max_tip_error", "tau_energy")
_MAX_X_GROUPS = 12


@dataclass(frozen=True)
class Report:
    """What :func:`report` produced."""

    x: str
    metrics: tuple[str, ...]
    hue: str | None
    figures: tuple[Path, ...]
    summary: str


def param_columns(df: pd.DataFrame) -> list[str]:
    """The swept keys of a table (from its ``overrides`` column), in first-seen order."""
    keys: dict[str, None] = {}
    for text in df.get("overrides", pd.Series(dtype=object)).dropna().unique():
        keys.update(dict.fromkeys(json.loads(text)))
    return [k for k in keys if k in df.columns]


def _numeric(s: pd.Series) -> bool:
    return bool(pd.api.types.is_numeric_dtype(s)) and not pd.api.types.is_bool_dtype(s)


def _choose(df: pd.DataFrame, x: str | None, metrics: Sequence[str] | None,
            hue: str | None) -> tuple[str, list[str], str | None]:
    params = param_columns(df)
    if x is None:
        varying = [p for p in params if df[p].nunique() > 1]
        numeric = [p for p in varying if _numeric(df[p])]
        if not (numeric or varying):
            raise SweepError("no swept parameter takes two values; pass --x KEY")
        x = (numeric or varying)[0]
    if x not in df.columns:
        raise SweepError(f"--x {x!r} is not a column; swept keys: {', '.join(params) or 'none'}")
    if metrics:
        bad = [m for m in metrics if m not in df.columns or not _numeric(df[m])]
        if bad:
            numeric_cols = [c for c in df.columns if _numeric(df[c]) and c not in params]
            raise SweepError(f"--y {bad[0]!r} is not a numeric column; metrics: "
                             + ", ".join(numeric_cols))
        ys = list(metrics)
    else:
        ys = [m for m in DEFAULT_METRICS if m in df.columns and df[m].notna().any()]
        if not ys:
            raise SweepError("none of the default metrics has a value; pass --y METRIC")
    if hue is None:
        if df["controller"].nunique() > 1:
            hue = "controller"
        else:
            hue = next((p for p in params if p != x and 1 < df[p].nunique() <= 8), None)
    elif hue not in df.columns:
        raise SweepError(f"--hue {hue!r} is not a column; swept keys: {', '.join(params)}")
    return x, ys, hue


def _log_scale(values: pd.Series) -> bool:
    v = pd.to_numeric(values, errors="coerce").dropna()
    return bool(len(v) > 1 and (v > 0).all() and v.max() / v.min() >= 100)


def plot_metric(df: pd.DataFrame, x: str, y: str, hue: str | None, path: Path) -> Path:
    """``y`` against ``x``, one colour per ``hue`` value: completed runs as points and
    their median per ``x``; diverged runs as crosses along the bottom."""
    fig = Figure(figsize=(6.4, 4.2), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    groups = [(None, df)] if hue is None else sorted(df.groupby(hue, dropna=False),
                                                      key=lambda g: str(g[0]))
    for i, (value, sub) in enumerate(groups):
        color = f"C{i % 10}"
        ok = sub[(sub["status"] == "completed") & sub[y].notna()].sort_values(x)
        bad = sub[sub["status"] == "diverged"]
        label = "all runs" if hue is None else mathtext_safe(
            str(value) if hue == "controller" else f"{hue}={value}")
        if len(bad):
            label += f" ({len(bad)} diverged)"
        ax.scatter(ok[x], ok[y], s=12, alpha=0.35, color=color)
        med = ok.groupby(x, sort=True)[y].median()
        ax.plot(med.index, med.to_numpy(), "-o", ms=3, color=color, label=label)
        if len(bad):
            ax.plot(bad[x], np.full(len(bad), 0.02), "x", color=color,
                    transform=ax.get_xaxis_transform(), clip_on=False, in_layout=False)
    if _numeric(df[x]) and _log_scale(df[x]):
        ax.set_xscale("log")
    done = df.loc[df["status"] == "completed", y]
    if _log_scale(done):
        ax.set_yscale("log")
    ax.set_xlabel(mathtext_safe(x))
    ax.set_ylabel(mathtext_safe(y))
    ax.set_title(mathtext_safe(f"{y} vs {x} "
                               f"({', '.join(sorted(map(str, df['scenario'].unique())))})"))
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_new(path, lambda tmp: fig.savefig(tmp, dpi=120, format="png"), force=True,
                  suffix=".png")
    except OSError as err:
        raise SweepError(f"{path}: cannot write the figure: {err}") from err
    return path


def _fmt(v: object) -> str:
    if isinstance(v, (float, np.floating)):
        return "" if math.isnan(v) else f"{v:.4g}"
    return str(v)


def summary_markdown(df: pd.DataFrame, x: str, metrics: Sequence[str], hue: str | None) -> str:
    """A markdown table: runs, statuses and runs that did their task (``task achieved``,
    the verdict), and the median and max of each metric, per ``hue`` (and per ``x`` when it
    takes at most 12 values)."""
    by = [c for c in (hue, x) if c is not None]
    if df[x].nunique() > _MAX_X_GROUPS:
        by = [c for c in by if c != x]
    head = [*by, "runs", "completed", "diverged", "failed"]
    verdict = "task_achieved" in df.columns  # tables from before the verdict have none
    if verdict:
        head.append("task achieved")
    for m in metrics:
        head += [f"median {m}", f"max {m}"]
    lines = ["| " + " | ".join(map(terminal_safe, head)) + " |", "|" + "---|" * len(head)]
    grouped = df.groupby(by, dropna=False, sort=True) if by else [((), df)]
    for key, sub in grouped:
        keys = key if isinstance(key, tuple) else (key,)
        ok = sub[sub["status"] == "completed"]
        cells = [f"{k:.6g}" if isinstance(k, float) else terminal_safe(k) for k in keys] + [
            str(len(sub))] + [str(int((sub["status"] == s).sum()))
                              for s in ("completed", "diverged", "failed")]
        if verdict:
            cells.append(str(int((sub["task_achieved"] == True).sum())))  # noqa: E712 (NaN rows)
        for m in metrics:
            cells += [_fmt(ok[m].median()), _fmt(ok[m].max())]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


def report(results: str | Path, *, x: str | None = None, y: str | Sequence[str] | None = None,
           hue: str | None = None, figures: str | Path | None = None) -> Report:
    """Plot metrics of ``results`` against a parameter and summarise them.

    Defaults: ``x`` is the first swept numeric key that varies, ``y`` the
    force/tip-error metrics present, ``hue`` the controller when there are
    several; figures go to ``<results stem>_figures/`` next to the table.
    """
    path = Path(results)
    df = read_results(path)
    if df.empty:
        raise SweepError(f"{path}: no rows")
    ys = [y] if isinstance(y, str) else (list(y) if y else None)
    x, metrics, hue = _choose(df, x, ys, hue)
    folder = Path(figures) if figures is not None else path.with_name(f"{path.stem}_figures")
    files = tuple(plot_metric(df, x, m, hue, folder / f"{_safe(m)}_vs_{_safe(x)}.png")
                  for m in metrics)
    return Report(x, tuple(metrics), hue, files, summary_markdown(df, x, metrics, hue))
