"""The matplotlib figure of a clip: each run sampled at the clip's frames, the view, one frame.

:mod:`planar_ctrl.replay.clip` checks the request and writes the file; this module
draws.  The figure is built once (environment, desired paths, empty artists) and
each frame only moves the artists, so a long clip costs one draw per frame.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ..arm.model import ArmModel
from ..errors import mathtext_safe
from ..results.recording import Recording
from .arrow import ARROW_COLOR, FORCE_EPS
from .runs import DIMMED, PALETTE, RunLabel
from .scene import check_recording

__all__ = ["ClipFigure", "ClipTrack", "build_figure", "clip_track", "draw_frame"]

_DPI = 100
# One run alone keeps the scene's own colours; several take one palette colour each.
_SINGLE_COLOURS = ("#3a5fcd", "#ff4fd8", "#d4b000", f"#{ARROW_COLOR:06x}")


@dataclass
class ClipTrack:
    """One run sampled at the clip's frames."""

    chain: np.ndarray  # (F, nj + 1, 2) joint origins then the tip [m]
    tip: np.ndarray  # (N, 2) every recorded tip position [m]
    ref: np.ndarray  # (N, 2) desired tip path [m]
    rows: np.ndarray  # (F,) recorded row shown at each frame
    force: np.ndarray  # (F, 2) force on the tip [N]


@dataclass
class ClipFigure:
    """The figure and what each frame moves: per run (trace, arm, arrow), and the clock."""

    fig: Any
    dpi: int
    artists: list[tuple[Any, Any, Any]]
    clock: Any


def clip_track(rec: Recording, play_times: np.ndarray, speed: float) -> ClipTrack:
    """``rec`` at the playback instants ``play_times`` [s] (played ``speed`` times as fast).

    Raises:
        URDFError: The recording's URDF cannot be loaded.
        ReplayError: The datasets do not fit the URDF or are not finite.
    """
    arm = ArmModel.from_urdf(urdf_text=rec.urdf, tip_frame=rec.tip_frame,
                             payload=rec.payload_mass, gravity=tuple(rec.gravity))
    check_recording(rec, arm)  # the scene's checks: shapes, finite, increasing t
    t, q, x = rec.data["t"], rec.data["q"], rec.data["x"]
    rows = np.clip(np.searchsorted(t - t[0], play_times * speed - 1e-9), 0, len(t) - 1)
    model, data = arm.model, arm.data
    chain = np.zeros((len(rows), model.njoints, 2))
    for k, row in enumerate(rows):
        pin.forwardKinematics(model, data, q[row])
        for j in range(1, model.njoints):
            chain[k, j - 1] = data.oMi[j].translation[:2]
        chain[k, -1] = x[row, :2]
    return ClipTrack(chain, x[:, :2], rec.data["x_ref"][:, :2], rows, rec.data["force"][rows])


def build_figure(recs: Sequence[Recording], tracks: Sequence[ClipTrack],
                 labels: Sequence[RunLabel], hi_index: int, scale: float,
                 size: tuple[int, int]) -> ClipFigure:
    """The figure of ``size`` [px] with everything static drawn and the moving artists empty."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    width, height = size
    fig = Figure(figsize=(width / _DPI, height / _DPI), dpi=_DPI)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0.02, 0.02, 0.96, 0.96))
    lo, hi = _view(tracks, scale)
    _draw_environments(ax, recs, lo, hi)
    _widen_for_wall(recs, lo, hi)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal", adjustable="box")
    ax.set_xticks([])
    ax.set_yticks([])
    artists = _draw_runs(ax, tracks, labels, hi_index)
    clock = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=10)
    single = len(recs) == 1
    ax.set_title(mathtext_safe(labels[0].text) if single else "", fontsize=9)
    if not single:
        ax.legend(loc="lower left", fontsize=7, frameon=True)
    return ClipFigure(fig, _DPI, artists, clock)


def draw_frame(figure: ClipFigure, tracks: Sequence[ClipTrack], k: int, scale: float,
               time: float) -> None:
    """Move every artist to frame ``k``, recorded time ``time`` [s]."""
    for tr, (trace, arm, arrow) in zip(tracks, figure.artists, strict=True):
        row = int(tr.rows[k])
        trace.set_data(tr.tip[:row + 1, 0], tr.tip[:row + 1, 1])
        arm.set_data(tr.chain[k, :, 0], tr.chain[k, :, 1])
        exerted = -tr.force[k] * scale
        if float(np.linalg.norm(tr.force[k])) <= FORCE_EPS:
            exerted = np.zeros(2)
        arrow.set_offsets(tr.chain[k, -1:])
        arrow.set_UVC([exerted[0]], [exerted[1]])
    figure.clock.set_text(f"t = {time:.2f} s")


def _view(tracks: Sequence[ClipTrack], scale: float) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper corner of the view."""
    # The view holds the arms, the paths and every arrow's head (an arrow pointing into
    # the wall would otherwise leave the frame).
    heads = [tr.chain[:, -1] - tr.force * scale for tr in tracks]
    pts = np.vstack([np.vstack([tr.chain.reshape(-1, 2), tr.tip, tr.ref, h])
                     for tr, h in zip(tracks, heads, strict=True)])
    pts = pts[np.isfinite(pts).all(1)]
    return pts.min(axis=0) - 0.1, pts.max(axis=0) + 0.1


def _draw_environments(ax: Any, recs: Sequence[Recording], lo: np.ndarray,
                       hi: np.ndarray) -> None:
    """Each distinct environment once (runs of one task share it)."""
    seen: set[str] = set()
    for rec in recs:
        env = rec.scenario.get("environment", {"kind": "none"})
        if isinstance(env, dict) and str(env) not in seen:
            seen.add(str(env))
            _draw_environment(ax, env, lo, hi)


def _draw_environment(ax: Any, env: dict[str, Any], lo: np.ndarray, hi: np.ndarray) -> None:
    from matplotlib.patches import Circle, Rectangle

    kind = env.get("kind")
    if kind == "wall" and np.isfinite(float(env.get("x_e", np.nan))):
        x_e = float(env["x_e"])
        ax.add_patch(Rectangle((x_e, lo[1] - 1), 0.12, hi[1] - lo[1] + 2, color="0.6",
                               alpha=0.45, lw=0, zorder=0))
        ax.axvline(x_e, color="0.35", lw=1.5, zorder=1)
    elif kind == "bore":
        cx, cy, r = (float(env.get(k, np.nan)) for k in ("center_x", "center_y", "radius"))
        if np.isfinite([cx, cy, r]).all() and r > 0:
            ax.add_patch(Circle((cx, cy), r, fill=False, color="0.35", lw=1.5, zorder=1))


def _widen_for_wall(recs: Sequence[Recording], lo: np.ndarray, hi: np.ndarray) -> None:
    """Move ``hi[0]`` past every wall's face, so the shaded wall shows."""
    if any(isinstance(r.scenario.get("environment"), dict)
           and r.scenario["environment"].get("kind") == "wall" for r in recs):
        hi[0] = max(hi[0], max(float(r.scenario["environment"].get("x_e", lo[0])) + 0.15
                               for r in recs if r.scenario.get("environment", {}).get("kind")
                               == "wall"))


def _draw_runs(ax: Any, tracks: Sequence[ClipTrack], labels: Sequence[RunLabel],
               hi_index: int) -> list[tuple[Any, Any, Any]]:
    """Each run's desired path, and its (empty) trace, arm and arrow."""
    single = len(tracks) == 1
    artists = []
    for i, tr in enumerate(tracks):
        colour = f"#{PALETTE[i % len(PALETTE)]:06x}"
        alpha = 1.0 if i == hi_index else DIMMED + 0.15
        arm_c, path_c, ref_c, arrow_c = (colour,) * 4 if not single else _SINGLE_COLOURS
        ax.plot(tr.ref[:, 0], tr.ref[:, 1], "--", color=ref_c, lw=1, alpha=0.6, zorder=2)
        trace, = ax.plot([], [], "-", color=path_c, lw=1.2, alpha=alpha, zorder=3)
        arm, = ax.plot([], [], "-o", color=arm_c, lw=4, ms=5, alpha=alpha, zorder=4,
                       label=mathtext_safe(labels[i].text) if not single else None)
        arrow = ax.quiver([0.0], [0.0], [0.0], [0.0], color=arrow_c, angles="xy",
                          scale_units="xy", scale=1.0, width=0.006, zorder=5, alpha=alpha)
        artists.append((trace, arm, arrow))
    return artists
