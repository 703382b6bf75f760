"""A recording as a list of Meshcat commands: the arm, its environment, paths, force, animation.

Scene layout under ``root`` (default ``/meshcat/planar_ctrl``), which is
shifted by ``-center`` so the task sits at Meshcat's orbit centre (the
viewer's orbit controls always aim at the world origin):

* ``arm/<body>``: one node per Pinocchio joint, named after the joint's child
  link (``base_link``, ``link1`` ...), animated with the joint's world pose;
  under it ``visuals/<link>/<k>`` (static URDF visuals) and, on the tip's
  body, ``tip`` (the tip frame, static in its joint) with ``payload``;
* ``environment/wall`` or ``environment/bore``;
* ``paths/desired`` (``x_ref``) and ``paths/actual`` (``x``);
* ``force`` with ``shaft`` and ``head``: the contact-force arrow.
"""

from __future__ import annotations

import math
import uuid
from dataclasses import asdict, dataclass
from pathlib import Path as FsPath
from typing import Any

import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
from meshcat.commands import Delete, SetObject, SetProperty, SetTransform
from meshcat.path import Path

from ..errors import ReplayError
from ..model import ArmModel
from ..recording import Recording
from .animation import CompactAnimation, Track, continuous_quaternions
from .arrow import ArrowGeometry, arrow_scale, arrow_tracks
from .environment import environment_mesh
from .timing import ReplayOptions, frame_rows
from .visuals import parse_urdf

__all__ = ["CAMERA_FOV", "LINE_Z", "MAX_PATH_POINTS", "ROOT", "Scene", "SceneInfo", "build_scene"]

ROOT: tuple[str, ...] = ("meshcat", "planar_ctrl")
#: Height of the path lines and the force arrow above the plane of motion [m].
LINE_Z = 0.05
#: Most points per path line.
MAX_PATH_POINTS = 4000
_DESIRED_COLOR, _ACTUAL_COLOR, _PAYLOAD_COLOR = 0xFFD700, 0xFF4FD8, 0x6A3D9A
_CAMERA = ("Cameras", "default", "rotated", "<object>")
#: Camera field of view [deg]; narrower than meshcat's 75 so the planar scene looks nearly flat.
CAMERA_FOV = 30.0
_ASPECT = 1.4  # assumed window aspect when framing


@dataclass(frozen=True)
class SceneInfo:
    """Facts about a built scene (also embedded in exported pages).

    Attributes:
        root: Meshcat path of the scene root.
        duration: Playback duration [s] (run duration / speed).
        run_duration: Recorded duration [s].
        frames: Keyframes per animated property.
        fps: Keyframe rate used (below the requested one only past the frame cap).
        speed: Playback speed.
        arrow_scale: Force arrow length per newton [m/N] (0: the run has no contact).
        center: Arm-world point at the orbit centre [m].
        bodies: Animated arm nodes, base to tip.
        tip_body: Arm node holding ``tip``.
        environment: ``"wall"``, ``"bore"`` or ``"none"``.
    """

    root: str
    duration: float
    run_duration: float
    frames: int
    fps: float
    speed: float
    arrow_scale: float
    center: tuple[float, float]
    bodies: tuple[str, ...]
    tip_body: str
    environment: str

    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return asdict(self)


@dataclass
class Scene:
    """Commands to send to a Meshcat window, in order, and what they draw."""

    commands: list[Any]
    info: SceneInfo


def _name(text: str) -> str:
    return text.replace("/", "_") or "_"


def _translation(x: float, y: float, z: float = 0.0) -> np.ndarray:
    out = np.eye(4)
    out[:3, 3] = (x, y, z)
    return out


def _pose(position: np.ndarray, quat: np.ndarray | None = None,
          scale: np.ndarray | None = None) -> np.ndarray:
    out = np.eye(4)
    if quat is not None:
        x, y, z, w = quat
        out[:3, :3] = pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()
    if scale is not None:
        out[:3, :3] = out[:3, :3] @ np.diag(scale)
    out[:3, 3] = position
    return out


def _decimate(points: np.ndarray, limit: int = MAX_PATH_POINTS) -> np.ndarray:
    points = points[np.all(np.isfinite(points), axis=1)]
    if len(points) <= limit:
        return points
    return points[np.unique(np.linspace(0, len(points) - 1, limit).round().astype(int))]


def _line(points_xy: np.ndarray, color: int) -> mg.Line:
    pts = _decimate(points_xy)
    pos = np.column_stack([pts, np.full(len(pts), LINE_Z)]).T.astype(np.float32)
    return mg.Line(mg.PointsGeometry(pos), mg.LineBasicMaterial(color=color))


def _put(obj: mg.Object, path: Path) -> SetObject:
    """``set_object`` with uuids derived from the path.

    meshcat's own uuid1 ids embed the host's MAC address and change on every
    build; path-derived ones keep exported pages private and reproducible.
    """
    for role, item in (("object", obj), ("geometry", obj.geometry), ("material", obj.material)):
        item.uuid = str(uuid.uuid5(uuid.NAMESPACE_URL, f"planar-ctrl:{path.lower()}:{role}"))
    return SetObject(obj, path=path)


def _mesh(geometry: mg.Geometry, material: mg.Material, path: Path) -> SetObject:
    return _put(mg.Mesh(geometry, material), path)


def _check(rec: Recording, arm: ArmModel) -> None:
    q, x = rec.data["q"], rec.data["x"]
    if rec.samples < 1:
        raise ReplayError(f"{rec.path or 'recording'}: has no steps to replay")
    if q.ndim != 2 or q.shape[1] != arm.nq:
        raise ReplayError(f"{rec.path or 'recording'}: q has shape {q.shape}, its URDF has "
                          f"nq={arm.nq}")
    for name, arr in (("t", rec.data["t"]), ("q", q), ("x", x), ("force", rec.data["force"])):
        if not np.all(np.isfinite(arr)):
            raise ReplayError(f"{rec.path or 'recording'}: dataset {name!r} is not finite")
    if np.any(np.diff(rec.data["t"]) <= 0):
        raise ReplayError(f"{rec.path or 'recording'}: dataset 't' is not increasing")


def _bodies(arm: ArmModel, child_of_joint: dict[str, str], root_link: str) -> list[str]:
    """Scene node name of every Pinocchio joint (0 = universe -> the URDF root link)."""
    names = [_name(root_link)]
    for j in range(1, arm.model.njoints):
        names.append(_name(child_of_joint.get(arm.model.names[j], arm.model.names[j])))
    return names


def build_scene(rec: Recording, options: ReplayOptions | None = None, *,
                root: tuple[str, ...] = ROOT) -> Scene:
    """Meshcat commands drawing and animating ``rec``.

    Raises:
        URDFError: The recording's URDF cannot be loaded.
        ReplayError: The datasets do not fit the URDF or are not finite.
    """
    options = options or ReplayOptions()
    arm = ArmModel.from_urdf(urdf_text=rec.urdf, tip_frame=rec.tip_frame,
                             payload=rec.payload_mass, gravity=tuple(rec.gravity))
    _check(rec, arm)
    urdf_path = rec.scenario.get("urdf_path")
    tree = parse_urdf(rec.urdf, base_dir=FsPath(urdf_path).parent if urdf_path else None,
                      source=str(urdf_path or "recorded URDF"))
    model, data = arm.model, arm.data
    bodies = _bodies(arm, tree.child_of_joint, tree.root)
    t, q = rec.data["t"], rec.data["q"]
    rows, fps = frame_rows(t, options)
    times = (t[rows] - t[0]) / options.speed

    poses = np.zeros((len(rows), model.njoints, 7))  # x y z qx qy qz qw
    for k, row in enumerate(rows):
        pin.forwardKinematics(model, data, q[row])
        for j in range(model.njoints):
            placement = data.oMi[j]
            poses[k, j, :3] = placement.translation
            poses[k, j, 3:] = pin.Quaternion(placement.rotation).coeffs()
    x_act, x_ref = rec.data["x"][:, :2], rec.data["x_ref"][:, :2]

    env_spec = rec.scenario.get("environment", {"kind": "none"})
    pts = np.vstack([poses[:, :, :2].reshape(-1, 2), x_act, x_ref[np.isfinite(x_ref).all(1)]])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    env = environment_mesh(env_spec, (float(lo[1]) - 0.3, float(hi[1]) + 0.3))
    if env is not None:
        lo = np.minimum(lo, env.extent[:2])
        hi = np.maximum(hi, env.extent[2:])
    center = (lo + hi) / 2
    half = (hi - lo) / 2 + 0.15
    distance = (max(float(half[1]), float(half[0]) / _ASPECT)
                / math.tan(math.radians(CAMERA_FOV) / 2) + LINE_Z)

    base = Path(root)
    cmds: list[Any] = [Delete(base), SetTransform(_translation(-center[0], -center[1]), base)]
    for helper in ("Grid", "Axes"):  # keep meshcat's grid and axes at the arm's origin
        cmds.append(SetTransform(_translation(-center[0], -center[1]), Path((helper,))))
    # Straight down from +z (tilted 1e-3 rad, since orbit controls cannot sit on their pole):
    # the plane of motion faces the viewer, x to the right and y up.
    cmds.append(SetProperty("fov", CAMERA_FOV, Path(_CAMERA)))
    cmds.append(SetProperty("position", [0.0, distance, 1e-3 * distance], Path(_CAMERA)))

    arm_path = base.append("arm")
    cmds.append(SetTransform(np.eye(4), arm_path.append(bodies[0])))  # joints 1.. are keyed
    counts: dict[str, int] = {}
    for vis in tree.visuals:
        fid = model.getFrameId(vis.link, pin.FrameType.BODY)
        if fid >= len(model.frames):
            continue  # not in Pinocchio's model (e.g. a link outside the kinematic tree)
        frame = model.frames[fid]
        link_path = arm_path.append(bodies[frame.parentJoint]).append("visuals").append(
            _name(vis.link))
        k = counts[vis.link] = counts.get(vis.link, -1) + 1
        cmds.append(SetTransform(frame.placement.homogeneous, link_path))
        cmds.append(_mesh(vis.geometry, vis.material(), link_path.append(str(k))))
        cmds.append(SetTransform(vis.origin, link_path.append(str(k))))
    tip = model.frames[arm.tip_id]
    tip_path = arm_path.append(bodies[tip.parentJoint]).append("tip")
    cmds.append(SetTransform(tip.placement.homogeneous, tip_path))
    if rec.payload_mass > 0:
        radius = float(np.clip(0.035 * (rec.payload_mass / 0.1) ** (1 / 3), 0.015, 0.08))
        cmds.append(_mesh(mg.Sphere(radius), mg.MeshPhongMaterial(color=_PAYLOAD_COLOR),
                          tip_path.append("payload")))

    if env is not None:
        env_path = base.append("environment").append(env.name)
        cmds.append(_mesh(env.geometry, env.material(), env_path))
        cmds.append(SetTransform(env.placement, env_path))
    cmds.append(_put(_line(x_ref, _DESIRED_COLOR), base.append("paths/desired")))
    cmds.append(_put(_line(x_act, _ACTUAL_COLOR), base.append("paths/actual")))

    force_path = base.append("force")
    arrow = ArrowGeometry.make()
    cmds.append(_mesh(arrow.shaft, arrow.material(), force_path.append("shaft")))
    cmds.append(_mesh(arrow.head, arrow.material(), force_path.append("head")))
    scale = arrow_scale(rec.data["force"], options.arrow_length)
    tracks = arrow_tracks(force_path.lower(), times, x_act[rows], rec.data["force"][rows],
                          scale, LINE_Z)
    for j in range(1, model.njoints):
        node = arm_path.append(bodies[j]).lower()
        tracks.append(Track(node, "position", times, poses[:, j, :3]))
        tracks.append(Track(node, "quaternion", times, continuous_quaternions(poses[:, j, 3:])))
    cmds.extend(_first_keys(tracks))
    if len(rows) > 1:
        cmds.append(CompactAnimation(tracks))
    info = SceneInfo(root=base.lower(), duration=float(times[-1]),
                     run_duration=float(t[-1] - t[0]), frames=len(rows), fps=fps,
                     speed=float(options.speed), arrow_scale=scale,
                     center=(float(center[0]), float(center[1])), bodies=tuple(bodies),
                     tip_body=bodies[tip.parentJoint], environment=env.name if env else "none")
    return Scene(commands=cmds, info=info)


def _first_keys(tracks: list[Track]) -> list[SetTransform]:
    """Static transforms of every animated node at t = 0 (what shows before playing)."""
    by_path: dict[str, dict[str, np.ndarray]] = {}
    for tr in tracks:
        by_path.setdefault(tr.path, {})[tr.prop] = np.asarray(tr.values[0])
    return [SetTransform(_pose(props.get("position", np.zeros(3)), props.get("quaternion"),
                               props.get("scale")), Path(tuple(p for p in path.split("/") if p)))
            for path, props in by_path.items()]
