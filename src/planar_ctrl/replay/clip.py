"""A clip of one or several runs for slides: a 2-D view of the plane of motion, as GIF or MP4.

Drawn with matplotlib (no browser): each arm as its chain of joints to the
tip, the environment (the wall's face ``x = x_e`` with the wall shaded beyond
it, or the bore's circle), the desired path (dashed), the actual path traced
so far and the force the tip exerts (an arrow along ``-force``, one scale for
every run).  Several runs overlay in the colours of the compare scene.  GIFs
are written by matplotlib's ``PillowWriter``; MP4 needs the ``ffmpeg``
program (``FFMpegWriter``).  The file is written atomically and never over an
existing one without ``force``.
"""

from __future__ import annotations

import shutil
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..arm.model import ArmModel
from ..errors import ConfigError, ReplayError
from ..results.recording import Recording
from .arrow import ARROW_COLOR, FORCE_EPS, arrow_scale
from .html import check_target, write_file
from .runs import DIMMED, PALETTE, check_count, check_planes, highlight_index, label
from .scene import check_recording

__all__ = ["CLIP_FORMATS", "DEFAULT_CLIP_FPS", "MAX_CLIP_FRAMES", "ClipInfo", "check_clip_target",
           "write_clip"]

#: File extension -> matplotlib writer.
CLIP_FORMATS = {".gif": "pillow", ".mp4": "ffmpeg"}
#: Default frame rate of a clip [1/s] (GIF delays are whole hundredths of a second).
DEFAULT_CLIP_FPS = 15
#: Most frames in one clip (two minutes at 15 fps): past it, lower --fps or raise --speed.
MAX_CLIP_FRAMES = 1800
_ARROW_LENGTH = 0.3  # the largest force's arrow [m], as in the scene


@dataclass(frozen=True)
class ClipInfo:
    """What was written.

    Attributes:
        path: The file.
        frames: Number of frames.
        fps: Frames per second.
        size: ``(width, height)`` [px].
        duration: Playback duration [s].
    """

    path: Path
    frames: int
    fps: int
    size: tuple[int, int]
    duration: float


def check_clip_target(path: str | Path, force: bool = False) -> Path:
    """``path`` if a clip may be written there: a known extension, a program to write it.

    Raises:
        ConfigError: The extension is not one of :data:`CLIP_FORMATS`.
        ReplayError: ``ffmpeg`` is missing for an MP4, ``path`` exists (without
            ``force``), or its folder is missing or not writable.
    """
    target = Path(path)
    ext = target.suffix.lower()
    if ext not in CLIP_FORMATS:
        raise ConfigError("clip", str(target), f"a file ending in {' or '.join(CLIP_FORMATS)}",
                          detail=f"{ext or 'no extension'} is not a clip format")
    if CLIP_FORMATS[ext] == "ffmpeg" and shutil.which("ffmpeg") is None:
        raise ReplayError(f"{target}: an MP4 needs the program ffmpeg, which is not installed "
                          "(Debian: apt install ffmpeg); a .gif needs nothing more")
    return check_target(target, force)


@dataclass
class _Track:
    """One run sampled at the clip's frames."""

    chain: np.ndarray  # (F, nj + 1, 2) joint origins then the tip [m]
    tip: np.ndarray  # (N, 2) every recorded tip position [m]
    ref: np.ndarray  # (N, 2) desired tip path [m]
    rows: np.ndarray  # (F,) recorded row shown at each frame
    force: np.ndarray  # (F, 2) force on the tip [N]


def _track(rec: Recording, play_times: np.ndarray, speed: float) -> _Track:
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
    return _Track(chain, x[:, :2], rec.data["x_ref"][:, :2], rows, rec.data["force"][rows])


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


def write_clip(recs: Sequence[Recording], path: str | Path, *, fps: int = DEFAULT_CLIP_FPS,
               speed: float = 1.0, highlight: int | None = None, force: bool = False,
               width: int = 640, height: int = 400) -> ClipInfo:
    """Write a GIF or MP4 of ``recs`` (one or several, overlaid) to ``path``.

    Args:
        recs: The recordings (up to :data:`~planar_ctrl.replay.runs.MAX_RUNS`, one plane).
        path: ``*.gif`` or ``*.mp4``.
        fps: Frames per second, 1..60.
        speed: Playback speed (2: twice as fast as recorded).
        highlight: The run drawn opaque, from 0 (default the first).
        force: Replace an existing file.
        width, height: Frame size [px].

    Raises:
        ConfigError: A bad extension, ``fps``, ``speed``, ``highlight``, run count, or
            more than :data:`MAX_CLIP_FRAMES` frames.
        ReplayError: See :func:`check_clip_target`; the write failed.
        PlaneMismatchError: The recordings move in different planes.
    """
    target = check_clip_target(path, force)
    if isinstance(fps, bool) or not isinstance(fps, int) or not 1 <= fps <= 60:
        raise ConfigError("fps", fps, "an integer in 1..60 for a clip")
    if not (isinstance(speed, (int, float)) and np.isfinite(speed) and speed > 0):
        raise ConfigError("speed", speed, "a finite number > 0")
    check_count(len(recs))
    check_planes(recs)
    hi_index = highlight_index(highlight, len(recs))
    duration = max(float(r.data["t"][-1] - r.data["t"][0]) for r in recs) / speed
    frames = int(np.floor(duration * fps + 1e-9)) + 1
    if frames > MAX_CLIP_FRAMES:
        raise ConfigError("fps", fps, f"at most {MAX_CLIP_FRAMES} frames in a clip",
                          detail=f"{duration:.3g} s at {fps} fps is {frames} frames: lower "
                          "--fps or raise --speed")
    play = np.arange(frames) / fps
    tracks = [_track(rec, play, speed) for rec in recs]
    scale = arrow_scale(np.vstack([r.data["force"] for r in recs]), _ARROW_LENGTH)
    labels = [label(rec, i, i == hi_index) for i, rec in enumerate(recs)]

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    dpi = 100
    fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0.02, 0.02, 0.96, 0.96))
    # The view holds the arms, the paths and every arrow's head (an arrow pointing into
    # the wall would otherwise leave the frame).
    heads = [tr.chain[:, -1] - tr.force * scale for tr in tracks]
    pts = np.vstack([np.vstack([tr.chain.reshape(-1, 2), tr.tip, tr.ref, h])
                     for tr, h in zip(tracks, heads, strict=True)])
    pts = pts[np.isfinite(pts).all(1)]
    lo, hi = pts.min(axis=0) - 0.1, pts.max(axis=0) + 0.1
    seen: set[str] = set()
    for rec in recs:
        env = rec.scenario.get("environment", {"kind": "none"})
        if isinstance(env, dict) and str(env) not in seen:
            seen.add(str(env))
            _draw_environment(ax, env, lo, hi)
    if any(isinstance(r.scenario.get("environment"), dict)
           and r.scenario["environment"].get("kind") == "wall" for r in recs):
        hi[0] = max(hi[0], max(float(r.scenario["environment"].get("x_e", lo[0])) + 0.15
                               for r in recs if r.scenario.get("environment", {}).get("kind")
                               == "wall"))
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal", adjustable="box")
    ax.set_xticks([])
    ax.set_yticks([])
    single = len(recs) == 1
    artists = []
    for i, tr in enumerate(tracks):
        colour = f"#{PALETTE[i % len(PALETTE)]:06x}"
        alpha = 1.0 if i == hi_index else DIMMED + 0.15
        arm_c, path_c, ref_c, arrow_c = ((colour,) * 4 if not single else
                                         ("#3a5fcd", "#ff4fd8", "#d4b000",
                                          f"#{ARROW_COLOR:06x}"))
        ax.plot(tr.ref[:, 0], tr.ref[:, 1], "--", color=ref_c, lw=1, alpha=0.6, zorder=2)
        trace, = ax.plot([], [], "-", color=path_c, lw=1.2, alpha=alpha, zorder=3)
        arm, = ax.plot([], [], "-o", color=arm_c, lw=4, ms=5, alpha=alpha, zorder=4,
                       label=labels[i].text if not single else None)
        arrow = ax.quiver([0.0], [0.0], [0.0], [0.0], color=arrow_c, angles="xy",
                          scale_units="xy", scale=1.0, width=0.006, zorder=5, alpha=alpha)
        artists.append((trace, arm, arrow))
    clock = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=10)
    ax.set_title(labels[0].text if single else "", fontsize=9)
    if not single:
        ax.legend(loc="lower left", fontsize=7, frameon=True)

    from matplotlib.animation import FFMpegWriter, PillowWriter

    writer: Any = (PillowWriter(fps=fps) if CLIP_FORMATS[target.suffix.lower()] == "pillow"
                   else FFMpegWriter(fps=fps))

    def render(tmp: Path) -> None:
        with writer.saving(fig, str(tmp), dpi):
            for k in range(frames):
                for tr, (trace, arm, arrow) in zip(tracks, artists, strict=True):
                    row = int(tr.rows[k])
                    trace.set_data(tr.tip[:row + 1, 0], tr.tip[:row + 1, 1])
                    arm.set_data(tr.chain[k, :, 0], tr.chain[k, :, 1])
                    exerted = -tr.force[k] * scale
                    if float(np.linalg.norm(tr.force[k])) <= FORCE_EPS:
                        exerted = np.zeros(2)
                    arrow.set_offsets(tr.chain[k, -1:])
                    arrow.set_UVC([exerted[0]], [exerted[1]])
                clock.set_text(f"t = {play[k] * speed:.2f} s")
                writer.grab_frame()

    try:
        write_file(target, render, force=force, suffix=target.suffix.lower())
    except (RuntimeError, ValueError) as err:  # matplotlib or Pillow failing mid-write
        if isinstance(err, (ReplayError, ConfigError)):
            raise
        raise ReplayError(f"{target}: the clip could not be written: {err}") from err
    return ClipInfo(target, frames, fps, (width, height), duration)
