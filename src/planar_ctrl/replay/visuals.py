"""The visual geometry of a URDF as Meshcat objects, placed in each link's frame.

Only the URDF text is available at replay time (a recording stores the text,
not the folder it came from).  A recording is data, so the mesh files its URDF
names are never read unless the user asks (``load_meshes``, ``replay
--load-meshes``): a link drawn with meshes gets a simple stand-in (a rod to its
child joint, or a ball), and one warning says the meshes were skipped.  When
asked, each file read is named in a warning, and a missing mesh is skipped with
a warning rather than failing the whole replay.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import meshcat.geometry as mg
import numpy as np
from lxml import etree

from ..errors import PlanarCtrlWarning, URDFError

__all__ = ["UrdfTree", "Visual", "parse_urdf", "rpy_matrix"]

_DEFAULT_RGBA = (0.6, 0.6, 0.6, 1.0)
_STAND_IN_RADIUS = 0.02  # of the rod drawn for a link whose meshes are not read [m]
# three.js cylinders run along y, URDF cylinders along z.
_CYLINDER_FIX = np.array([[1.0, 0, 0, 0], [0, 0, -1.0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1.0]])


@dataclass(frozen=True)
class Visual:
    """One ``<visual>`` of a link.

    Attributes:
        link: Name of the link it belongs to.
        origin: Placement in the link frame (4x4), shape fix-ups included.
        geometry: The Meshcat geometry.
        rgba: Colour and opacity in [0, 1].
    """

    link: str
    origin: np.ndarray
    geometry: mg.Geometry
    rgba: tuple[float, float, float, float]

    def material(self) -> mg.MeshPhongMaterial:
        """A Phong material of this visual's colour."""
        r, g, b, a = (min(max(c, 0.0), 1.0) for c in self.rgba)
        color = (round(r * 255) << 16) | (round(g * 255) << 8) | round(b * 255)
        return mg.MeshPhongMaterial(color=color, opacity=a)


@dataclass(frozen=True)
class UrdfTree:
    """Links, their parent joints and their visuals.

    Attributes:
        root: The link no joint has as child.
        child_of_joint: URDF joint name -> its child link.
        visuals: Every drawable visual, in document order.
    """

    root: str
    child_of_joint: dict[str, str]
    visuals: tuple[Visual, ...]


def rpy_matrix(xyz: tuple[float, float, float], rpy: tuple[float, float, float]) -> np.ndarray:
    """Homogeneous transform of a URDF ``<origin xyz rpy>`` (fixed-axis roll, pitch, yaw)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = (math.cos(r), math.sin(r), math.cos(p), math.sin(p),
                              math.cos(y), math.sin(y))
    out = np.eye(4)
    out[:3, :3] = [[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                   [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                   [-sp, cp * sr, cp * cr]]
    out[:3, 3] = xyz
    return out


def _floats(text: str | None, n: int, default: float = 0.0) -> tuple[float, ...]:
    if text is None:
        return (default,) * n
    values = tuple(float(v) for v in text.split())
    if len(values) != n:
        raise ValueError(f"expected {n} numbers, got {text!r}")
    return values


def _child_attr(elem: etree._Element, tag: str, attr: str) -> str | None:
    child = elem.find(tag)
    return None if child is None else child.get(attr)


def _origin(elem: etree._Element | None) -> np.ndarray:
    if elem is None:
        return np.eye(4)
    xyz = _floats(elem.get("xyz"), 3)
    rpy = _floats(elem.get("rpy"), 3)
    return rpy_matrix((xyz[0], xyz[1], xyz[2]), (rpy[0], rpy[1], rpy[2]))


def _rgba(material: etree._Element | None, named: dict[str, tuple[float, ...]]
          ) -> tuple[float, float, float, float]:
    if material is None:
        return _DEFAULT_RGBA
    color = material.find("color")
    if color is not None and color.get("rgba"):
        values = _floats(color.get("rgba"), 4)
    else:
        values = named.get(material.get("name", ""), _DEFAULT_RGBA)
    return (values[0], values[1], values[2], values[3])


def _package_path(name: str, base_dir: Path | None) -> Path | None:
    """``package://PKG/rest`` resolved against the URDF's own folders: the nearest
    ancestor named PKG (as ROS packages install their URDFs beside their meshes)."""
    pkg, _, rest = name.removeprefix("package://").partition("/")
    for folder in ([base_dir, *base_dir.parents] if base_dir is not None else []):
        if folder.name == pkg and (folder / rest).is_file():
            return folder / rest
    return None


@dataclass
class _Meshes:
    """Whether mesh files may be read, where relative names start, and those skipped."""

    load: bool
    base_dir: Path | None
    skipped: list[str] = field(default_factory=list)


def _mesh(elem: etree._Element, meshes: _Meshes) -> tuple[mg.Geometry, np.ndarray] | None:
    name = elem.get("filename", "")
    if not meshes.load:
        meshes.skipped.append(name)
        return None
    base_dir = meshes.base_dir
    path = Path(name.removeprefix("file://"))
    if name.startswith("package://"):
        found = _package_path(name, base_dir)
        if found is not None:
            name, path = str(found), found
    if not path.is_absolute() and base_dir is not None and "://" not in name:
        path = base_dir / path
    loaders = {".stl": mg.StlMeshGeometry, ".obj": mg.ObjMeshGeometry, ".dae": mg.DaeMeshGeometry}
    loader = loaders.get(path.suffix.lower())
    if "://" in name.removeprefix("file://") or loader is None or not path.is_file():
        warnings.warn(f"replay: mesh {name!r} cannot be loaded here; it is not drawn",
                      PlanarCtrlWarning, stacklevel=4)
        return None
    scale = _floats(elem.get("scale"), 3, 1.0)
    warnings.warn(f"replay: reading mesh file {str(path)!r}, named by the recording's URDF "
                  "(load_meshes)", PlanarCtrlWarning, stacklevel=4)
    return loader.from_file(str(path)), np.diag([*scale, 1.0])


def _geometry(elem: etree._Element, meshes: _Meshes) -> tuple[mg.Geometry, np.ndarray] | None:
    """Meshcat geometry and its intrinsic fix-up transform, or None if not drawable."""
    shape = next((c for c in elem if isinstance(c.tag, str)), None)
    if shape is None:
        return None
    if shape.tag == "box":
        return mg.Box(list(_floats(shape.get("size"), 3))), np.eye(4)
    if shape.tag == "sphere":
        return mg.Sphere(float(shape.get("radius", "0"))), np.eye(4)
    if shape.tag in ("cylinder", "capsule"):  # a capsule is drawn without its caps
        return (mg.Cylinder(float(shape.get("length", "0")), float(shape.get("radius", "0"))),
                _CYLINDER_FIX)
    if shape.tag == "mesh":
        return _mesh(shape, meshes)
    warnings.warn(f"replay: URDF geometry <{shape.tag}> is not drawn", PlanarCtrlWarning,
                  stacklevel=3)
    return None


def parse_urdf(text: str, *, base_dir: Path | None = None, source: str = "<urdf>",
               load_meshes: bool = False) -> UrdfTree:
    """Read links, joints and visuals of ``text``.

    Args:
        text: URDF XML.
        base_dir: Folder relative mesh file names are resolved against.
        source: Name of the URDF in error messages.
        load_meshes: Read the mesh files the URDF names (each named in a warning); by
            default none is read, and a link drawn with meshes gets a stand-in.

    Raises:
        URDFError: Not XML, or a number in an origin, size or colour is malformed.
    """
    parser = etree.XMLParser(resolve_entities=False, no_network=True)
    try:
        robot = etree.fromstring(text.encode(), parser)
    except etree.XMLSyntaxError as err:
        raise URDFError(source, f"not well-formed XML: {err}") from err
    meshes = _Meshes(load_meshes, base_dir)
    try:
        child_of_joint = {j.get("name", ""): child for j in robot.findall("joint")
                          if (child := _child_attr(j, "child", "link"))}
        visuals = _visuals(robot, meshes)
    except ValueError as err:
        raise URDFError(source, f"malformed visual data: {err}") from err
    if meshes.skipped:
        shown = ", ".join(repr(n) for n in meshes.skipped[:3])
        more = f" and {len(meshes.skipped) - 3} more" if len(meshes.skipped) > 3 else ""
        warnings.warn(f"replay: meshes skipped: the recording's URDF names {shown}{more}; a "
                      "recording is data, so no file it names is read (--load-meshes, "
                      "load_meshes=True, reads them): those links are drawn as rods",
                      PlanarCtrlWarning, stacklevel=2)
    links = [link.get("name", "") for link in robot.findall("link")]
    children = set(child_of_joint.values())
    roots = [name for name in links if name not in children]
    if len(roots) != 1:
        raise URDFError(source, f"expected one root link, found {roots}")
    return UrdfTree(root=roots[0], child_of_joint=child_of_joint, visuals=tuple(visuals))


def _visuals(robot: etree._Element, meshes: _Meshes) -> list[Visual]:
    """Every drawable visual; a stand-in for each link whose meshes were not read."""
    named = {m.get("name", ""): _floats(rgba, 4) for m in robot.findall("material")
             if (rgba := _child_attr(m, "color", "rgba"))}
    visuals: list[Visual] = []
    for link in robot.findall("link"):
        name, skipped, colour = link.get("name", ""), len(meshes.skipped), _DEFAULT_RGBA
        drawn = False
        for vis in link.findall("visual"):
            geom_elem = vis.find("geometry")
            made = _geometry(geom_elem, meshes) if geom_elem is not None else None
            if made is None:
                if len(meshes.skipped) > skipped and colour is _DEFAULT_RGBA:
                    colour = _rgba(vis.find("material"), named)
                continue
            geometry, fix = made
            drawn = True
            visuals.append(Visual(link=name, origin=_origin(vis.find("origin")) @ fix,
                                  geometry=geometry, rgba=_rgba(vis.find("material"), named)))
        if len(meshes.skipped) > skipped and not drawn:
            visuals.append(_stand_in(robot, name, colour))
    return visuals


def _stand_in(robot: etree._Element, link: str, rgba: tuple[float, float, float, float]
              ) -> Visual:
    """A rod from ``link``'s frame to its first child joint (a ball if it has none)."""
    offsets = [_floats(origin.get("xyz"), 3) for j in robot.findall("joint")
               if _child_attr(j, "parent", "link") == link
               and (origin := j.find("origin")) is not None]
    d = np.array(offsets[0] if offsets else (0.0, 0.0, 0.0), dtype=float)
    length = float(np.linalg.norm(d))
    if not (math.isfinite(length) and length > 1e-6):
        return Visual(link, np.eye(4), mg.Sphere(1.5 * _STAND_IN_RADIUS), rgba)
    z = d / length
    helper = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    placement = np.eye(4)
    placement[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    placement[:3, 3] = d / 2
    return Visual(link, placement @ _CYLINDER_FIX, mg.Cylinder(length, _STAND_IN_RADIUS), rgba)
