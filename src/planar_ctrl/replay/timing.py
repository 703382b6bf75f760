"""Replay options and the choice of recorded rows that become animation keyframes.

A run is recorded at the simulation step (1 kHz by default); a browser only
shows ~60 images a second, so the animation keeps about ``fps`` rows per
second of playback.  The cap :data:`MAX_FRAMES` bounds the size of an exported
page for arbitrarily long runs: past it the frame rate is lowered instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..choices import REPLAY_SPEEDS
from ..errors import ConfigError

__all__ = ["MAX_FPS", "MAX_FRAMES", "ReplayOptions", "check_speed", "frame_rows"]

#: Most keyframes an animation holds (10 minutes of playback at 30 fps).
MAX_FRAMES = 18_000
#: Highest accepted ``fps``; more is invisible on a display and only grows the page.
MAX_FPS = 240


@dataclass(frozen=True)
class ReplayOptions:
    """How a recording is turned into a Meshcat animation.

    Attributes:
        fps: Keyframes per second of playback, 1..MAX_FPS.
        speed: Playback speed; 2 plays twice as fast as the run, 0.5 in slow motion
            (within :data:`~planar_ctrl.choices.REPLAY_SPEEDS`).
        max_frames: Cap on the keyframe count (the frame rate is lowered past it).
        arrow_length: Length of the force arrow at the run's largest force [m].
        load_meshes: Read the mesh files a recording's URDF names (each named in a
            warning); by default none is read, a recording being data.
    """

    fps: int = 30
    speed: float = 1.0
    max_frames: int = MAX_FRAMES
    arrow_length: float = 0.3
    load_meshes: bool = False

    def __post_init__(self) -> None:
        if isinstance(self.fps, bool) or not isinstance(self.fps, int) or not (
                1 <= self.fps <= MAX_FPS):
            raise ConfigError("fps", self.fps, f"an integer in 1..{MAX_FPS}")
        check_speed(self.speed)
        if isinstance(self.max_frames, bool) or not isinstance(self.max_frames, int) or (
                self.max_frames < 2):
            raise ConfigError("max_frames", self.max_frames, "an integer >= 2")
        if not (math.isfinite(self.arrow_length) and self.arrow_length > 0):
            raise ConfigError("arrow_length", self.arrow_length, "a finite length > 0 [m]")


def check_speed(speed: float) -> None:
    """Refuse a replay speed that is not a number within :data:`REPLAY_SPEEDS`."""
    lo, hi = REPLAY_SPEEDS
    if isinstance(speed, bool) or not (isinstance(speed, (int, float)) and lo <= speed <= hi):
        raise ConfigError("speed", speed, f"a number in {lo:g}..{hi:g}")


def frame_rows(t: np.ndarray, options: ReplayOptions) -> tuple[np.ndarray, float]:
    """Rows of a recording to key the animation on, and the keyframe rate used.

    The rows are the recorded samples nearest a regular grid of playback
    instants ``k / fps``; the first and last rows are always kept, so the
    animation starts and ends exactly on the recorded states.

    Args:
        t: Recorded times [s], increasing, shape (N,).
        options: Frame rate, speed and cap.

    Returns:
        ``(rows, fps)``: increasing unique row indices (at most
        ``options.max_frames`` of them) and the keyframe rate actually used,
        below ``options.fps`` only when the cap applies.
    """
    t = np.asarray(t, dtype=float)
    n = t.shape[0]
    if n == 0:
        return np.zeros(0, dtype=int), float(options.fps)
    span = float(t[-1] - t[0]) / options.speed  # playback duration [s]
    if n == 1 or span <= 0:
        return np.zeros(1, dtype=int), float(options.fps)
    fps = float(options.fps)
    # -1: the final row is appended separately and may fall between grid instants.
    count = math.floor(span * fps + 1e-9) + 1
    if count + 1 > options.max_frames:
        count = options.max_frames - 1
        fps = (count - 1) / span if count > 1 else 1.0 / span
    grid = t[0] + np.arange(count) * (options.speed / fps)
    right = np.clip(np.searchsorted(t, grid), 1, n - 1)
    left = right - 1
    nearest = np.where(np.abs(t[right] - grid) < np.abs(grid - t[left]), right, left)
    rows = np.unique(np.concatenate([[0], nearest, [n - 1]]))
    return rows.astype(int), fps
