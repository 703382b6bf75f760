"""The contact-force arrow: a cylinder shaft and a cone head, animated per frame.

meshcat-python has no arrow primitive.  The arrow's group sits at the tip and
is turned so that its local +y axis (three.js' cylinder axis) points along
the force the tip exerts on the environment, i.e. ``-force``.  Its length is
``|f| * scale``.  The shaft is a unit cylinder stretched along y; the head
keeps its size and only shrinks, uniformly, when the arrow is shorter than the
head, so a vanishing force fades the arrow to (almost) nothing instead of
leaving a cone behind.
"""

from __future__ import annotations

from dataclasses import dataclass

import meshcat.geometry as mg
import numpy as np

from .animation import Track, continuous_quaternions

__all__ = [
    "ARROW_COLOR",
    "FORCE_EPS",
    "HEAD_LENGTH",
    "TINY",
    "ArrowGeometry",
    "arrow_scale",
    "arrow_tracks",
]

ARROW_COLOR = 0xD62728
#: Length of the cone head at full size [m].
HEAD_LENGTH = 0.06
SHAFT_RADIUS = 0.008
HEAD_RADIUS = 0.022
#: Forces below this are drawn as no arrow [N].
FORCE_EPS = 1e-3
#: Scale standing in for zero (an exactly singular matrix upsets three.js' normal matrix).
TINY = 1e-6


@dataclass(frozen=True)
class ArrowGeometry:
    """The two meshes of the arrow, in the arrow group's frame (+y is the force direction)."""

    shaft: mg.Cylinder
    head: mg.Cylinder

    @classmethod
    def make(cls) -> ArrowGeometry:
        """Unit-length shaft, full-size head."""
        return cls(shaft=mg.Cylinder(1.0, SHAFT_RADIUS),
                   head=mg.Cylinder(HEAD_LENGTH, radiusTop=0.0, radiusBottom=HEAD_RADIUS))

    @staticmethod
    def material() -> mg.MeshPhongMaterial:
        """A fresh material (each mesh gets its own, with its own id)."""
        return mg.MeshPhongMaterial(color=ARROW_COLOR)


def arrow_scale(force: np.ndarray, length: float) -> float:
    """Metres per newton so that the run's largest force is drawn ``length`` long (0 if none)."""
    peak = float(np.max(np.linalg.norm(force, axis=1))) if len(force) else 0.0
    return length / peak if peak > FORCE_EPS else 0.0


def arrow_tracks(path: str, times: np.ndarray, tip_xy: np.ndarray, force: np.ndarray,
                 scale: float, z: float) -> list[Track]:
    """Keyframe tracks of the arrow group ``path`` and its ``shaft`` and ``head`` children.

    Args:
        path: Meshcat path of the arrow group.
        times: Playback times [s], (K,).
        tip_xy: Tip position in the arm's world frame [m], (K, 2).
        force: Contact force ON the tip, world frame [N], (K, 2).
        scale: Arrow length per newton [m/N].
        z: Height of the arrow above the plane of motion [m].
    """
    exerted = -np.asarray(force, dtype=float)
    magnitude = np.linalg.norm(exerted, axis=1)
    shown = magnitude > FORCE_EPS
    # Hold the last direction while there is no force, so the arrow does not spin.
    angle = np.zeros(len(times))
    last = 0.0
    for i in range(len(times)):
        if shown[i]:
            last = float(np.arctan2(-exerted[i, 0], exerted[i, 1]))  # R_z(angle) @ e_y = f/|f|
        angle[i] = last
    quat = np.zeros((len(times), 4))
    quat[:, 2] = np.sin(angle / 2.0)
    quat[:, 3] = np.cos(angle / 2.0)
    length = np.where(shown, magnitude * scale, 0.0)
    head = np.clip(length / HEAD_LENGTH, TINY, 1.0)
    shaft = np.maximum(length - head * HEAD_LENGTH, TINY)
    position = np.column_stack([tip_xy, np.full(len(times), z)])
    zeros, ones = np.zeros(len(times)), np.ones(len(times))
    return [
        Track(path, "position", times, position),
        Track(path, "quaternion", times, continuous_quaternions(quat)),
        Track(f"{path}/shaft", "position", times, np.column_stack([zeros, shaft / 2, zeros])),
        Track(f"{path}/shaft", "scale", times, np.column_stack([ones, shaft, ones])),
        Track(f"{path}/head", "position", times,
              np.column_stack([zeros, shaft + head * HEAD_LENGTH / 2, zeros])),
        Track(f"{path}/head", "scale", times, np.column_stack([head, head, head])),
    ]
