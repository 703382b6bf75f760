"""Small builders shared by the scene: transforms, lines, objects with stable ids, first keys."""

from __future__ import annotations

import uuid
from typing import Any

import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
from meshcat.commands import SetObject, SetTransform
from meshcat.path import Path

from .animation import Track

__all__ = ["LINE_Z", "MAX_PATH_POINTS", "decimate", "first_keys", "line", "mesh", "name",
           "pose", "put", "translation"]

#: Height of the path lines and the force arrow above the plane of motion [m].
LINE_Z = 0.05
#: Most points per path line.
MAX_PATH_POINTS = 4000


def name(text: str) -> str:
    """``text`` usable as one Meshcat path element."""
    return text.replace("/", "_") or "_"


def translation(x: float, y: float, z: float = 0.0) -> np.ndarray:
    """Homogeneous translation (4, 4)."""
    out = np.eye(4)
    out[:3, 3] = (x, y, z)
    return out


def pose(position: np.ndarray, quat: np.ndarray | None = None,
         scale: np.ndarray | None = None) -> np.ndarray:
    """Homogeneous transform of a position, an (x, y, z, w) quaternion and a scale."""
    out = np.eye(4)
    if quat is not None:
        x, y, z, w = quat
        out[:3, :3] = pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()
    if scale is not None:
        out[:3, :3] = out[:3, :3] @ np.diag(scale)
    out[:3, 3] = position
    return out


def decimate(points: np.ndarray, limit: int = MAX_PATH_POINTS) -> np.ndarray:
    """The finite rows of ``points``, at most ``limit`` of them, evenly picked (ends kept)."""
    points = points[np.all(np.isfinite(points), axis=1)]
    if len(points) <= limit:
        return points
    return points[np.unique(np.linspace(0, len(points) - 1, limit).round().astype(int))]


def line(points_xy: np.ndarray, color: int, opacity: float = 1.0) -> mg.Line:
    """A polyline at height LINE_Z through ``points_xy`` (N, 2) [m]."""
    pts = decimate(points_xy)
    pos = np.column_stack([pts, np.full(len(pts), LINE_Z)]).T.astype(np.float32)
    return mg.Line(mg.PointsGeometry(pos), mg.LineBasicMaterial(color=color, opacity=opacity))


def put(obj: mg.Object, path: Path) -> SetObject:
    """``set_object`` with uuids derived from the path.

    meshcat's own uuid1 ids embed the host's MAC address and change on every
    build; path-derived ones keep exported pages private and reproducible.
    """
    for role, item in (("object", obj), ("geometry", obj.geometry), ("material", obj.material)):
        item.uuid = str(uuid.uuid5(uuid.NAMESPACE_URL, f"planar-ctrl:{path.lower()}:{role}"))
    return SetObject(obj, path=path)


def mesh(geometry: mg.Geometry, material: mg.Material, path: Path) -> SetObject:
    """``set_object`` of a mesh (see :func:`put`)."""
    return put(mg.Mesh(geometry, material), path)


def first_keys(tracks: list[Track]) -> list[Any]:
    """Static transforms of every animated node at t = 0 (what shows before playing)."""
    by_path: dict[str, dict[str, np.ndarray]] = {}
    for tr in tracks:
        by_path.setdefault(tr.path, {})[tr.prop] = np.asarray(tr.values[0])
    return [SetTransform(pose(props.get("position", np.zeros(3)), props.get("quaternion"),
                              props.get("scale")), Path(tuple(p for p in path.split("/") if p)))
            for path, props in by_path.items()]
