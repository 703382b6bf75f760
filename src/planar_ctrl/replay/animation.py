"""A compact Meshcat ``set_animation`` command: keyframes as float32 arrays.

meshcat-python's :class:`meshcat.animation.Animation` lowers every keyframe
to a ``{"time": t, "value": [...]}`` map (about 55 bytes each), which makes a
long replay page several megabytes.  three.js, which the viewer hands the
clip to (``AnimationClip.parse``), also accepts a track as flat ``times`` and
``values`` arrays; sent as msgpack typed-array extensions (the same encoding
meshcat uses for geometry) they cost 4 bytes a number.  Keys inside a run of
equal values are dropped: linear and spherical interpolation between the two
ends of the run gives the same values.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import umsgpack

__all__ = ["CompactAnimation", "Track", "continuous_quaternions", "prune_constant"]

_FLOAT32_EXT = 0x17  # msgpack-lite's Float32Array extension, as in meshcat.geometry
_JSTYPES = {"vector3": 3, "quaternion": 4, "number": 1}


def _f32(array: np.ndarray) -> umsgpack.Ext:
    return umsgpack.Ext(_FLOAT32_EXT, np.ascontiguousarray(array, dtype="<f4").tobytes())


def prune_constant(times: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Drop keys strictly inside runs of identical values (the track is unchanged)."""
    if len(times) <= 2:
        return times, values
    same_prev = np.all(values[1:-1] == values[:-2], axis=1)
    same_next = np.all(values[1:-1] == values[2:], axis=1)
    keep = np.concatenate([[True], ~(same_prev & same_next), [True]])
    return times[keep], values[keep]


def continuous_quaternions(quats: np.ndarray) -> np.ndarray:
    """Flip signs so consecutive quaternions lie in the same hemisphere (no long-way slerp)."""
    out = np.array(quats, dtype=float, copy=True)
    for i in range(1, len(out)):
        if float(np.dot(out[i - 1], out[i])) < 0.0:
            out[i] = -out[i]
    return out


@dataclass(frozen=True)
class Track:
    """One animated property of one scene path.

    Attributes:
        path: Meshcat path, e.g. ``"/meshcat/planar_ctrl/arm/link1"``.
        prop: ``"position"``, ``"quaternion"`` or ``"scale"``.
        times: Playback times [s], increasing, (K,).
        values: One row per key, (K, 3) or (K, 4) for quaternions (x, y, z, w).
    """

    path: str
    prop: str
    times: np.ndarray
    values: np.ndarray

    @property
    def jstype(self) -> str:
        """three.js keyframe track type."""
        return "quaternion" if self.prop == "quaternion" else "vector3"

    def __post_init__(self) -> None:
        width = _JSTYPES[self.jstype]
        if self.values.shape != (len(self.times), width):
            raise ValueError(f"track {self.path}.{self.prop}: values shape {self.values.shape}, "
                             f"expected ({len(self.times)}, {width})")

    def lower(self) -> dict[str, Any]:
        """three.js JSON of this track with typed arrays."""
        times, values = prune_constant(np.asarray(self.times), np.asarray(self.values))
        return {"name": "." + self.prop, "type": self.jstype,
                "times": _f32(times), "values": _f32(values.reshape(-1))}


@dataclass
class CompactAnimation:
    """A ``set_animation`` command object accepted by any Meshcat window's ``send``.

    Attributes:
        tracks: Every track; several tracks of one path form one clip.
        play: Start playing when loaded.
        repetitions: Number of plays.
    """

    tracks: list[Track] = field(default_factory=list)
    play: bool = True
    repetitions: int = 1

    @property
    def duration(self) -> float:
        """Longest track end [s]."""
        return max((float(tr.times[-1]) for tr in self.tracks if len(tr.times)), default=0.0)

    def lower(self) -> dict[str, Any]:
        """The command as meshcat's viewer decodes it."""
        clips: dict[str, list[dict[str, Any]]] = {}
        for track in self.tracks:
            clips.setdefault(track.path, []).append(track.lower())
        # fps = 1: the times are already seconds (three.js divides them by fps).
        animations = [{"path": path, "clip": {"fps": 1.0, "name": "default", "tracks": tracks}}
                      for path, tracks in clips.items()]
        return {"type": "set_animation", "path": "", "animations": animations,
                "options": {"play": self.play, "repetitions": self.repetitions}}
