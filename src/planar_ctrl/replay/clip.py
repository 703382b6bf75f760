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
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError, ReplayError, require_extra
from ..results.recording import Recording
from .arrow import arrow_scale
from .clip_figure import ClipFigure, ClipTrack, build_figure, clip_track, draw_frame
from .html import check_target, write_file
from .runs import check_count, check_planes, check_values, highlight_index, label
from .timing import check_speed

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
        MissingDependencyError: matplotlib (the ``figures`` extra) is not installed.
    """
    require_extra("figures", "a GIF or MP4 clip")
    target = check_clip_target(path, force)
    _check_rate(fps, speed)
    check_count(len(recs))
    for rec in recs:
        check_values(rec)
    check_planes(recs)
    hi_index = highlight_index(highlight, len(recs))
    duration, frames = _frame_count(recs, fps, speed)
    play = np.arange(frames) / fps
    tracks = [clip_track(rec, play, speed) for rec in recs]
    scale = arrow_scale(np.vstack([r.data["force"] for r in recs]), _ARROW_LENGTH)
    labels = [label(rec, i, i == hi_index) for i, rec in enumerate(recs)]
    figure = build_figure(recs, tracks, labels, hi_index, scale, (width, height))
    render = _renderer(figure, tracks, play * speed, scale, _writer(target, fps))
    _write(target, render, force)
    return ClipInfo(target, frames, fps, (width, height), duration)


def _check_rate(fps: int, speed: float) -> None:
    """Refuse a frame rate outside 1..60 or a speed that is not a finite positive number."""
    if isinstance(fps, bool) or not isinstance(fps, int) or not 1 <= fps <= 60:
        raise ConfigError("fps", fps, "an integer in 1..60 for a clip")
    check_speed(speed)


def _frame_count(recs: Sequence[Recording], fps: int, speed: float) -> tuple[float, int]:
    """Playback duration [s] of the longest run and the clip's frame count (capped)."""
    duration = max(float(r.data["t"][-1] - r.data["t"][0]) for r in recs) / speed
    frames = int(np.floor(duration * fps + 1e-9)) + 1
    if frames > MAX_CLIP_FRAMES:
        raise ConfigError("fps", fps, f"at most {MAX_CLIP_FRAMES} frames in a clip",
                          detail=f"{duration:.3g} s at {fps} fps is {frames} frames: lower "
                          "--fps or raise --speed")
    return duration, frames


def _writer(target: Path, fps: int) -> Any:
    """matplotlib's writer for ``target``'s extension."""
    from matplotlib.animation import FFMpegWriter, PillowWriter

    return (PillowWriter(fps=fps) if CLIP_FORMATS[target.suffix.lower()] == "pillow"
            else FFMpegWriter(fps=fps))


def _renderer(figure: ClipFigure, tracks: Sequence[ClipTrack], times: np.ndarray, scale: float,
              writer: Any) -> Callable[[Path], None]:
    """What writes every frame to a file; ``times`` are the recorded times [s] of the frames."""
    def render(tmp: Path) -> None:
        with writer.saving(figure.fig, str(tmp), figure.dpi):
            for k in range(len(times)):
                draw_frame(figure, tracks, k, scale, times[k])
                writer.grab_frame()

    return render


def _write(target: Path, render: Callable[[Path], None], force: bool) -> None:
    """Render into ``target`` atomically; a matplotlib or Pillow failure is a ReplayError."""
    try:
        write_file(target, render, force=force, suffix=target.suffix.lower())
    except (RuntimeError, ValueError) as err:  # matplotlib or Pillow failing mid-write
        if isinstance(err, (ReplayError, ConfigError)):
            raise
        raise ReplayError(f"{target}: the clip could not be written: {err}") from err
