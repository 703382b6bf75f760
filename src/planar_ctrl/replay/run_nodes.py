"""One run's nodes in a scene: its arm, paths, force arrow and stop marker, and their tracks."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
from meshcat.commands import SetTransform
from meshcat.path import Path

from ..arm.model import ArmModel
from ..results.recording import Recording
from .animation import Track, continuous_quaternions
from .arrow import ARROW_COLOR, TINY, ArrowGeometry, arrow_tracks
from .parts import LINE_Z, line, mesh, name, put, translation
from .visuals import UrdfTree

__all__ = ["PreparedRun", "run_commands", "tinted"]

_DESIRED_COLOR, _ACTUAL_COLOR, _PAYLOAD_COLOR = 0xFFD700, 0xFF4FD8, 0x6A3D9A
_MARKER_RADIUS = 0.03  # of the sphere marking where a stopped run ended [m]


@dataclass
class PreparedRun:
    """One recording made ready to draw."""

    rec: Recording
    arm: ArmModel
    tree: UrdfTree
    bodies: list[str]
    rows: np.ndarray
    fps: float
    times: np.ndarray  # playback times of the keyframes [s], (K,)
    poses: np.ndarray  # (K, njoints, 7): x y z qx qy qz qw



def tinted(vis_material: mg.MeshPhongMaterial, colour: int | None,
              opacity: float) -> mg.MeshPhongMaterial:
    if colour is None:
        return vis_material
    return mg.MeshPhongMaterial(color=colour, opacity=min(opacity, vis_material.opacity))


def run_commands(run: PreparedRun, prefix: Path, colour: int | None, opacity: float, scale: float,
                  tracks: list[Track]) -> list[Any]:
    """One run's arm, paths, arrow and stop marker under ``prefix``; its tracks appended."""
    arm_path = prefix.append("arm")
    cmds: list[Any] = [SetTransform(np.eye(4), arm_path.append(run.bodies[0]))]  # 1.. keyed
    cmds.extend(_visual_commands(run, arm_path, colour, opacity))
    cmds.extend(_tip_commands(run, arm_path, colour, opacity))
    cmds.extend(_path_commands(run.rec, prefix, colour, opacity))
    force_path = prefix.append("force")
    cmds.extend(_arrow_commands(force_path, colour, opacity))
    x_act = run.rec.data["x"][:, :2]
    tracks.extend(arrow_tracks(force_path.lower(), run.times, x_act[run.rows],
                               run.rec.data["force"][run.rows], scale, LINE_Z))
    tracks.extend(_joint_tracks(run, arm_path))
    if run.rec.status != "completed":
        cmds.extend(_stop_marker(run, prefix, colour, tracks))
    return cmds


def _visual_commands(run: PreparedRun, arm_path: Path, colour: int | None,
                     opacity: float) -> list[Any]:
    """Each URDF visual under its body's ``visuals/<link>/<k>``, tinted in ``colour``."""
    model = run.arm.model
    cmds: list[Any] = []
    counts: dict[str, int] = {}
    for vis in run.tree.visuals:
        fid = model.getFrameId(vis.link, pin.FrameType.BODY)
        if fid >= len(model.frames):
            continue  # not in Pinocchio's model (e.g. a link outside the kinematic tree)
        frame = model.frames[fid]
        link_path = arm_path.append(run.bodies[frame.parentJoint]).append("visuals").append(
            name(vis.link))
        k = counts[vis.link] = counts.get(vis.link, -1) + 1
        cmds.append(SetTransform(frame.placement.homogeneous, link_path))
        cmds.append(mesh(vis.geometry, tinted(vis.material(), colour, opacity),
                         link_path.append(str(k))))
        cmds.append(SetTransform(vis.origin, link_path.append(str(k))))
    return cmds


def _tip_commands(run: PreparedRun, arm_path: Path, colour: int | None,
                  opacity: float) -> list[Any]:
    """The tip frame on its body and, with a payload, a sphere sized by its mass."""
    rec = run.rec
    tip = run.arm.model.frames[run.arm.tip_id]
    tip_path = arm_path.append(run.bodies[tip.parentJoint]).append("tip")
    cmds: list[Any] = [SetTransform(tip.placement.homogeneous, tip_path)]
    if rec.payload_mass > 0:
        radius = float(np.clip(0.035 * (rec.payload_mass / 0.1) ** (1 / 3), 0.015, 0.08))
        cmds.append(mesh(mg.Sphere(radius),
                         mg.MeshPhongMaterial(color=colour if colour is not None
                                              else _PAYLOAD_COLOR, opacity=opacity),
                         tip_path.append("payload")))
    return cmds


def _path_commands(rec: Recording, prefix: Path, colour: int | None,
                   opacity: float) -> list[Any]:
    """The desired and actual tip paths (a compared run's desired path faint)."""
    x_act, x_ref = rec.data["x"][:, :2], rec.data["x_ref"][:, :2]
    faint = 1.0 if colour is None else 0.35
    return [put(line(x_ref, _DESIRED_COLOR if colour is None else colour, faint),
                prefix.append("paths/desired")),
            put(line(x_act, _ACTUAL_COLOR if colour is None else colour,
                     1.0 if colour is None else max(opacity, 0.7)),
                prefix.append("paths/actual"))]


def _arrow_commands(force_path: Path, colour: int | None, opacity: float) -> list[Any]:
    """The force arrow's shaft and head meshes (posed by its tracks)."""
    arrow = ArrowGeometry.make()
    material = (arrow.material() if colour is None
                else mg.MeshPhongMaterial(color=colour, opacity=max(opacity, 0.7)))
    return [mesh(arrow.shaft, material, force_path.append("shaft")),
            mesh(arrow.head, (arrow.material() if colour is None else
                              mg.MeshPhongMaterial(color=colour, opacity=max(opacity, 0.7))),
                 force_path.append("head"))]


def _joint_tracks(run: PreparedRun, arm_path: Path) -> list[Track]:
    """Position and (sign-continuous) quaternion keyframes of every moving body."""
    tracks: list[Track] = []
    for j in range(1, run.arm.model.njoints):
        node = arm_path.append(run.bodies[j]).lower()
        tracks.append(Track(node, "position", run.times, run.poses[:, j, :3]))
        tracks.append(Track(node, "quaternion", run.times,
                            continuous_quaternions(run.poses[:, j, 3:])))
    return tracks


def _stop_marker(run: PreparedRun, prefix: Path, colour: int | None,
                 tracks: list[Track]) -> list[Any]:
    """A sphere where a stopped run ended; its tracks (shown from its end on) appended."""
    x_act = run.rec.data["x"][:, :2]
    marker = prefix.append("diverged")
    cmds: list[Any] = [
        mesh(mg.Sphere(_MARKER_RADIUS),
             mg.MeshPhongMaterial(color=colour if colour is not None else ARROW_COLOR), marker),
        SetTransform(translation(float(x_act[-1, 0]), float(x_act[-1, 1]), LINE_Z), marker)]
    end = float(run.times[-1])
    if end > 0:  # hidden until the run's last recorded instant
        key_times = np.array([0.0, max(end - 1e-3, end / 2), end])
        tracks.append(Track(marker.lower(), "scale", key_times,
                            np.array([[TINY] * 3, [TINY] * 3, [1.0] * 3])))
        tracks.append(Track(marker.lower(), "position", key_times,
                            np.tile([*x_act[-1], LINE_Z], (3, 1))))
    return cmds
