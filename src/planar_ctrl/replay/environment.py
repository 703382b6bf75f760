"""Meshcat meshes of a recording's environment: the wall slab and the circle task's bore.

Both are translucent so the arm stays visible where it presses into them, and
both span the plane of motion symmetrically in z.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import meshcat.geometry as mg
import numpy as np

from ..errors import PlanarCtrlWarning, ReplayError

__all__ = ["ENVIRONMENT_KINDS", "EnvironmentMesh", "environment_mesh", "ring_mesh"]

ENVIRONMENT_KINDS = ("wall", "bore", "none")
_COLOR = 0x9A9A9A
_OPACITY = 0.45
_THICKNESS = 0.12  # of the wall slab and of the bore's ring [m]
_HALF_DEPTH = 0.1  # half extent along z [m]
_SEGMENTS = 128


@dataclass(frozen=True)
class EnvironmentMesh:
    """One environment object.

    Attributes:
        name: Scene node name (``"wall"`` or ``"bore"``).
        geometry: The mesh geometry.
        placement: Its transform in the arm's world frame (4x4).
        extent: ``(xmin, ymin, xmax, ymax)`` it covers [m], for framing the camera.
    """

    name: str
    geometry: mg.Geometry
    placement: np.ndarray
    extent: tuple[float, float, float, float]

    def material(self) -> mg.MeshPhongMaterial:
        """Translucent grey."""
        return mg.MeshPhongMaterial(color=_COLOR, opacity=_OPACITY)


def ring_mesh(radius: float, thickness: float = _THICKNESS, half_depth: float = _HALF_DEPTH,
              segments: int = _SEGMENTS) -> mg.TriangularMeshGeometry:
    """A thick ring about the origin: inner surface of ``radius``, in the x-y plane.

    Each of its four sides gets its own vertices so that the viewer's computed
    normals stay flat across the sharp edges.
    """
    angles = np.linspace(0.0, 2.0 * math.pi, segments, endpoint=False)
    c, s = np.cos(angles), np.sin(angles)
    r_in, r_out = radius, radius + thickness
    # (radius, z) of the two edges of each side: inner wall, top, outer wall, bottom.
    sides = [((r_in, -half_depth), (r_in, half_depth)), ((r_in, half_depth), (r_out, half_depth)),
             ((r_out, half_depth), (r_out, -half_depth)),
             ((r_out, -half_depth), (r_in, -half_depth))]
    vertices: list[np.ndarray] = []
    faces: list[np.ndarray] = []
    k = np.arange(segments)
    k1 = (k + 1) % segments
    for (ra, za), (rb, zb) in sides:
        base = sum(len(v) for v in vertices)
        a = np.column_stack([ra * c, ra * s, np.full(segments, za)])
        b = np.column_stack([rb * c, rb * s, np.full(segments, zb)])
        vertices.extend([a, b])
        ia, ib = base + k, base + segments + k
        ja, jb = base + k1, base + segments + k1
        faces.extend([np.column_stack([ia, ja, jb]), np.column_stack([ia, jb, ib])])
    return mg.TriangularMeshGeometry(np.vstack(vertices), np.vstack(faces))


def _number(env: Mapping[str, Any], key: str) -> float:
    try:
        value = float(env[key])
    except (KeyError, TypeError, ValueError) as err:
        raise ReplayError(f"the recording's environment {dict(env)} has no usable {key!r}") from err
    if not math.isfinite(value):
        raise ReplayError(f"the recording's environment has a non-finite {key!r}: {value}")
    return value


def environment_mesh(env: Mapping[str, Any], y_range: tuple[float, float]
                     ) -> EnvironmentMesh | None:
    """The mesh of ``scenario["environment"]``, or None for free space.

    Args:
        env: ``{"kind": "wall", "x_e": ...}``, ``{"kind": "bore", "center_x": ...,
            "center_y": ..., "radius": ...}`` or ``{"kind": "none"}``.
        y_range: ``(ymin, ymax)`` the wall has to cover [m].

    Raises:
        ReplayError: A wall or bore lacks a finite parameter.
    """
    kind = env.get("kind", "none")
    if kind == "wall":
        x_e = _number(env, "x_e")
        y0, y1 = y_range
        height = max(y1 - y0, 0.5)
        placement = np.eye(4)
        placement[:3, 3] = (x_e + _THICKNESS / 2, (y0 + y1) / 2, 0.0)
        return EnvironmentMesh("wall", mg.Box([_THICKNESS, height, 2 * _HALF_DEPTH]), placement,
                               (x_e, (y0 + y1 - height) / 2, x_e + _THICKNESS,
                                (y0 + y1 + height) / 2))
    if kind == "bore":
        cx, cy, radius = (_number(env, k) for k in ("center_x", "center_y", "radius"))
        if radius <= 0:
            raise ReplayError(f"the recording's bore has radius {radius} <= 0")
        placement = np.eye(4)
        placement[:3, 3] = (cx, cy, 0.0)
        r = radius + _THICKNESS
        return EnvironmentMesh("bore", ring_mesh(radius), placement,
                               (cx - r, cy - r, cx + r, cy + r))
    if kind != "none":
        warnings.warn(f"replay: environment kind {kind!r} is not drawn", PlanarCtrlWarning,
                      stacklevel=3)
    return None
