"""Drawing helpers shared by the per-run and the cross-run figures."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..errors import RecordingError
from ..files import write_new

__all__ = ["ACTUAL", "DESIRED", "DPI", "ERROR", "find_signal", "mark_events", "save_figure",
           "thin"]

DPI = 110
DESIRED: dict[str, Any] = {"color": "black", "linestyle": "--", "linewidth": 1.3}
ACTUAL: dict[str, Any] = {"color": "tab:blue", "linewidth": 1.1}
ERROR: dict[str, Any] = {"color": "tab:red", "linewidth": 1.0}


def find_signal(signals: Mapping[str, np.ndarray], name: str) -> str | None:
    """Key of the controller signal ``name`` (bare or as ``part/name``), or ``None``."""
    if name in signals:
        return name
    hits = sorted(k for k in signals if k.endswith("/" + name))
    return hits[0] if hits else None


def save_figure(fig: Figure, path: Path) -> Path:
    """Render ``fig`` on the Agg canvas to ``path`` (PNG), atomically: a figure is
    regenerated over its previous version, never left half-written."""
    FigureCanvasAgg(fig)
    try:
        write_new(path, lambda tmp: fig.savefig(tmp, dpi=DPI, format="png"), force=True,
                  suffix=".png")
    except OSError as err:
        raise RecordingError(str(path), f"cannot write figure: {err}") from err
    return path


def thin(t: np.ndarray, y: np.ndarray, bins: int = 1500) -> tuple[np.ndarray, np.ndarray]:
    """Every sample's min and max per bin of ``bins``: the same picture, far fewer points.

    A 20 001-row line costs Agg more than it shows at ~700 px; keeping each
    bin's extremes (in time order) preserves spikes that plain striding drops.
    """
    n = t.shape[0]
    if n <= 3 * bins:
        return t, y
    m = n // bins
    block = y[: bins * m].reshape(bins, m)
    base = np.arange(bins) * m
    keep = np.concatenate((base + block.argmin(axis=1), base + block.argmax(axis=1),
                           np.arange(bins * m, n), [0, n - 1]))
    idx = np.unique(keep)
    return t[idx], y[idx]


def mark_events(ax: Axes, events: Mapping[str, float], t: np.ndarray) -> None:
    """Dotted verticals at the task's named instants inside the plotted span."""
    if t.size == 0:
        return
    lo, hi = float(t[0]), float(t[-1])
    for label, instant in events.items():
        if lo <= instant <= hi:
            ax.axvline(instant, color="grey", linestyle=":", linewidth=0.9)
            ax.text(instant, 1.0, f" {label}", transform=ax.get_xaxis_transform(),
                    fontsize=7, color="grey", va="top", ha="left")
