"""Figures across recordings: the Fig. 5 ablation and every controller on one task."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ..errors import ConfigError, mathtext_safe
from ..results.recording import Recording
from ._common import DESIRED, mark_events, save_figure, thin

__all__ = ["COMPARE_QUANTITIES", "ablation_figure", "controllers_figure"]

#: What :func:`controllers_figure` can draw.
COMPARE_QUANTITIES: tuple[str, ...] = ("force", "tip_error")


def _events(rec: Recording) -> dict[str, float]:
    return {str(k): float(v) for k, v in (rec.scenario.get("events") or {}).items()}


def ablation_figure(recs: Mapping[str, Recording], path: str | Path) -> Path:
    """|q_ref - q| per joint of each labelled wall run (nn-pid alone: Fig. 5), log scale."""
    first = next(iter(recs.values()))
    nv = first.data["q"].shape[1]
    fig = Figure(figsize=(7.0, 2.2 * nv + 0.8), layout="constrained")
    axes: list[Axes] = list(fig.subplots(nv, 1, sharex=True, squeeze=False)[:, 0])
    for j, ax in enumerate(axes):
        for i, (label, rec) in enumerate(recs.items()):
            t = rec.data["t"]
            err = np.abs(rec.data["q_ref"][:, j] - rec.data["q"][:, j])
            # Variants (K_I = 0) dashed, in the colour of their default.
            style = "-" if i < 2 else "--"
            ax.semilogy(*thin(t, np.maximum(err, 1e-9)), color=f"C{i % 2 + 1}",
                        linestyle=style, linewidth=1.0, label=mathtext_safe(label))
        ax.set_ylabel(f"joint {j + 1} |error| [rad]")
        mark_events(ax, _events(first), first.data["t"])
    axes[0].legend(loc="lower left", fontsize=8, ncol=2)
    axes[-1].set_xlabel("time t [s]")
    fig.suptitle("Fig. 5 vs Figs. 6-8 analogue: joint errors on the wall, the PID tuned by "
                 "NN alone vs proposed", fontsize=10)
    return save_figure(fig, Path(path))


def controllers_figure(recs: Mapping[str, Recording], task: str, quantity: str,
                       path: str | Path) -> Path:
    """Every controller's normal force (``"force"``) or |tip error| (``"tip_error"``) on a task.

    Raises:
        ConfigError: ``quantity`` is not one of :data:`COMPARE_QUANTITIES`.
    """
    if quantity not in COMPARE_QUANTITIES:
        raise ConfigError("quantity", quantity, f"one of {list(COMPARE_QUANTITIES)}")
    fig = Figure(figsize=(7.5, 5.0), layout="constrained")
    ax = fig.subplots()
    first: Recording | None = None
    for i, (name, rec) in enumerate(recs.items()):
        d, t = rec.data, rec.data["t"]
        first = first or rec
        style: dict[str, Any] = {"color": f"C{i % 10}", "linewidth": 1.0,
                 "linestyle": "-" if i < 10 else ":"}
        if quantity == "force":
            ax.plot(*thin(t, d["f_n"]), label=mathtext_safe(name), **style)
        else:
            err = np.hypot(*(d["x_ref"][:, :2] - d["x"][:, :2]).T) * 1e3
            ax.semilogy(*thin(t, np.maximum(err, 1e-6)), label=mathtext_safe(name), **style)
    if first is not None:
        t = first.data["t"]
        if quantity == "force":
            ax.plot(*thin(t, first.data["f_n_ref"]), label="desired $F^d$", **DESIRED)
            # A flailing arm (fuzzy-pid alone) hits the wall at ~200 N and hides the rest.
            top = 2.0 * max(float(first.data["f_n_ref"].max()), 1.0)
            peak = max(float(rec.data["f_n"].max()) for rec in recs.values())
            if peak > top:
                ax.set_ylim(-0.05 * top, top)
                ax.text(0.99, 0.02, f"y axis clipped at {top:g} N (peak {peak:.3g} N)",
                        transform=ax.transAxes, ha="right", va="bottom", fontsize=8)
        mark_events(ax, _events(first), t)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("normal force f [N]" if quantity == "force" else "|tip error| [mm]")
    ax.legend(loc="best", fontsize=8, ncol=2)
    ref = {"wall": "Figs. 9, 14", "circle": "Figs. 15-17"}.get(task, "")
    what = "normal contact force" if quantity == "force" else "tip position error"
    cf = f" (cf. the paper's {ref})" if ref else ""
    fig.suptitle(f"All controllers, {mathtext_safe(task)} task: {what}{cf}", fontsize=10)
    return save_figure(fig, Path(path))
