"""Recordings as a list of Meshcat commands: arms, environment, paths, forces, animation.

Scene layout under ``root`` (default ``/meshcat/planar_ctrl``), which is
shifted by ``-center`` so the task sits at Meshcat's orbit centre (the
viewer's orbit controls always aim at the world origin).  One recording:

* ``arm/<body>``: one node per Pinocchio joint, named after the joint's child
  link (``base_link``, ``link1`` ...), animated with the joint's world pose;
  under it ``visuals/<link>/<k>`` (static URDF visuals) and, on the tip's
  body, ``tip`` (the tip frame, static in its joint) with ``payload``;
* ``environment/wall`` or ``environment/bore``;
* ``paths/desired`` (``x_ref``) and ``paths/actual`` (``x``);
* ``force`` with ``shaft`` and ``head``: the contact-force arrow;
* ``diverged``, only for a run that stopped: a sphere at its last tip position,
  shown from its last recorded time on.

Several recordings (a comparison): ``environment/<name>`` once per distinct
environment (``wall``, ``wall_1`` ...), and each run's ``arm``, ``paths``,
``force`` and ``diverged`` under ``runs/<i>/``, in the run's colour.  All runs
share one timeline from 0; each arm stops at its own last frame.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path as FsPath
from typing import Any

import numpy as np
import pinocchio as pin
from meshcat.commands import Delete, SetProperty, SetTransform
from meshcat.path import Path

from ..arm.model import ArmModel
from ..errors import ReplayError
from ..results.recording import Recording
from .animation import CompactAnimation, Track
from .arrow import arrow_scale
from .environment import EnvironmentMesh, environment_mesh
from .parts import LINE_Z, MAX_PATH_POINTS, first_keys, mesh, name, translation
from .run_nodes import PreparedRun, run_commands
from .runs import (
    DIMMED,
    PALETTE,
    RunLabel,
    check_count,
    check_planes,
    check_values,
    highlight_index,
    label,
)
from .timing import ReplayOptions, frame_rows
from .visuals import parse_urdf

__all__ = ["CAMERA_FOV", "LINE_Z", "MAX_PATH_POINTS", "ROOT", "Scene", "SceneInfo", "build_scene",
           "check_recording"]

ROOT: tuple[str, ...] = ("meshcat", "planar_ctrl")
_DESIRED_COLOR, _ACTUAL_COLOR, _PAYLOAD_COLOR = 0xFFD700, 0xFF4FD8, 0x6A3D9A
_CAMERA = ("Cameras", "default", "rotated", "<object>")
#: Camera field of view [deg]; narrower than meshcat's 75 so the planar scene looks nearly flat.
CAMERA_FOV = 30.0
_ASPECT = 1.4  # assumed window aspect when framing
_MARKER_RADIUS = 0.03  # of the sphere marking where a stopped run ended [m]


@dataclass(frozen=True)
class SceneInfo:
    """Facts about a built scene (also embedded in exported pages).

    Attributes:
        root: Meshcat path of the scene root.
        duration: Playback duration [s] (longest run duration / speed).
        run_duration: Longest recorded duration [s].
        frames: Keyframes per animated property (of the longest run).
        fps: Keyframe rate used (below the requested one only past the frame cap).
        speed: Playback speed.
        arrow_scale: Force arrow length per newton [m/N], shared by all runs (0: no contact).
        center: Arm-world point at the orbit centre [m].
        bodies: Animated arm nodes, base to tip (of the first run).
        tip_body: Arm node holding ``tip`` (of the first run).
        environment: ``"wall"``, ``"bore"`` or ``"none"`` (of the first run).
        runs: The legend: one label per run.
        durations: Recorded duration of each run [s].
        prefixes: Scene path of each run's nodes, relative to ``root`` ("" for one run).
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
    runs: tuple[RunLabel, ...] = ()
    durations: tuple[float, ...] = ()
    prefixes: tuple[str, ...] = ("",)

    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict."""
        out = asdict(self)
        out["runs"] = [run.to_json() for run in self.runs]
        return out


@dataclass
class Scene:
    """Commands to send to a Meshcat window, in order, and what they draw."""

    commands: list[Any]
    info: SceneInfo


def check_recording(rec: Recording, arm: ArmModel) -> None:
    """Refuse a recording that does not fit its URDF, or with non-finite or unordered rows.

    Raises:
        ReplayError: The rows do not fit the URDF.
        ReplayDataError: Values the page cannot show (:func:`~.runs.check_values`).
    """
    q = rec.data["q"]
    if rec.samples < 1:
        raise ReplayError(f"{rec.path or 'recording'}: has no steps to replay")
    if q.ndim != 2 or q.shape[1] != arm.nq:
        raise ReplayError(f"{rec.path or 'recording'}: q has shape {q.shape}, its URDF has "
                          f"nq={arm.nq}")
    check_values(rec)


def _bodies(arm: ArmModel, child_of_joint: dict[str, str], root_link: str) -> list[str]:
    """Scene node name of every Pinocchio joint (0 = universe -> the URDF root link)."""
    names = [name(root_link)]
    for j in range(1, arm.model.njoints):
        names.append(name(child_of_joint.get(arm.model.names[j], arm.model.names[j])))
    return names


def _prepare(rec: Recording, options: ReplayOptions) -> PreparedRun:
    arm = ArmModel.from_urdf(urdf_text=rec.urdf, tip_frame=rec.tip_frame,
                             payload=rec.payload_mass, gravity=tuple(rec.gravity))
    check_recording(rec, arm)
    urdf_path = rec.scenario.get("urdf_path")
    base = FsPath(urdf_path).parent if urdf_path and options.load_meshes else None
    tree = parse_urdf(rec.urdf, base_dir=base, source=str(urdf_path or "recorded URDF"),
                      load_meshes=options.load_meshes)
    model, data = arm.model, arm.data
    t, q = rec.data["t"], rec.data["q"]
    rows, fps = frame_rows(t, options)
    poses = np.zeros((len(rows), model.njoints, 7))
    for k, row in enumerate(rows):
        pin.forwardKinematics(model, data, q[row])
        for j in range(model.njoints):
            placement = data.oMi[j]
            poses[k, j, :3] = placement.translation
            poses[k, j, 3:] = pin.Quaternion(placement.rotation).coeffs()
    return PreparedRun(rec, arm, tree, _bodies(arm, tree.child_of_joint, tree.root), rows, fps,
                (t[rows] - t[0]) / options.speed, poses)


def _environments(runs: list[PreparedRun], lo: np.ndarray, hi: np.ndarray
                  ) -> tuple[list[EnvironmentMesh], list[str]]:
    """One mesh per distinct environment, its scene name, in the order the runs give them."""
    seen: dict[str, int] = {}
    meshes: list[EnvironmentMesh] = []
    for run in runs:
        spec = run.rec.scenario.get("environment", {"kind": "none"})
        key = json.dumps(spec, sort_keys=True, default=str)
        if key in seen:
            continue
        seen[key] = len(meshes)
        env = environment_mesh(spec, (float(lo[1]) - 0.3, float(hi[1]) + 0.3))
        if env is not None:
            meshes.append(env)
    names: list[str] = []
    for env in meshes:
        count = sum(1 for n in names if n == env.name or n.startswith(env.name + "_"))
        names.append(env.name if count == 0 else f"{env.name}_{count}")
    return meshes, names


def build_scene(recordings: Recording | Sequence[Recording], options: ReplayOptions | None = None,
                *, root: tuple[str, ...] = ROOT, highlight: int | None = None) -> Scene:
    """Meshcat commands drawing and animating one recording, or several on one timeline.

    Args:
        recordings: One recording, or up to :data:`~planar_ctrl.replay.runs.MAX_RUNS`.
        options: Frame rate, speed, frame cap, arrow length.
        root: Meshcat path of the scene.
        highlight: The run drawn opaque (from 0; default the first).

    Raises:
        URDFError: A recording's URDF cannot be loaded.
        ReplayError: The datasets do not fit the URDF or are not finite.
        PlaneMismatchError: The recordings move in different planes.
        ConfigError: No recording, too many, or ``highlight`` out of range.
    """
    options = options or ReplayOptions()
    recs = [recordings] if isinstance(recordings, Recording) else list(recordings)
    check_count(len(recs))
    check_planes(recs)
    hi_index = highlight_index(highlight, len(recs))
    runs = [_prepare(rec, options) for rec in recs]
    envs, env_names, center, distance = _framing(runs)
    base = Path(root)
    cmds = _view_commands(base, center, distance)
    cmds.extend(_environment_commands(base, envs, env_names))
    # One scale for every run, so that equal forces are drawn equally long.
    scale = arrow_scale(np.vstack([run.rec.data["force"] for run in runs]), options.arrow_length)
    run_cmds, tracks, prefixes = _runs_commands(runs, base, hi_index, scale)
    cmds.extend(run_cmds)
    cmds.extend(first_keys(tracks))
    if any(len(run.rows) > 1 for run in runs):
        cmds.append(CompactAnimation(tracks))
    info = _scene_info(runs, base, options, scale, center, hi_index, prefixes)
    return Scene(commands=cmds, info=info)


def _framing(runs: list[PreparedRun]
             ) -> tuple[list[EnvironmentMesh], list[str], np.ndarray, float]:
    """The environments to draw, their names, and the view: its centre and camera distance."""
    pts = np.vstack([np.vstack([run.poses[:, :, :2].reshape(-1, 2), run.rec.data["x"][:, :2],
                                run.rec.data["x_ref"][:, :2]]) for run in runs])
    pts = pts[np.isfinite(pts).all(1)]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    envs, env_names = _environments(runs, lo, hi)
    for env in envs:
        lo = np.minimum(lo, env.extent[:2])
        hi = np.maximum(hi, env.extent[2:])
    center = (lo + hi) / 2
    half = (hi - lo) / 2 + 0.15
    distance = (max(float(half[1]), float(half[0]) / _ASPECT)
                / math.tan(math.radians(CAMERA_FOV) / 2) + LINE_Z)
    return envs, env_names, center, distance


def _view_commands(base: Path, center: np.ndarray, distance: float) -> list[Any]:
    """Clear the scene, centre it at the orbit centre and aim the camera down at it."""
    cmds: list[Any] = [Delete(base), SetTransform(translation(-center[0], -center[1]), base)]
    for helper in ("Grid", "Axes"):  # keep meshcat's grid and axes at the arm's origin
        cmds.append(SetTransform(translation(-center[0], -center[1]), Path((helper,))))
    # Straight down from +z (tilted 1e-3 rad, since orbit controls cannot sit on their pole):
    # the plane of motion faces the viewer, x to the right and y up.
    cmds.append(SetProperty("fov", CAMERA_FOV, Path(_CAMERA)))
    cmds.append(SetProperty("position", [0.0, distance, 1e-3 * distance], Path(_CAMERA)))
    return cmds


def _environment_commands(base: Path, envs: list[EnvironmentMesh],
                          env_names: list[str]) -> list[Any]:
    """Each environment's mesh and placement under ``environment/<name>``."""
    cmds: list[Any] = []
    for env, env_name in zip(envs, env_names, strict=True):
        env_path = base.append("environment").append(env_name)
        cmds.append(mesh(env.geometry, env.material(), env_path))
        cmds.append(SetTransform(env.placement, env_path))
    return cmds


def _runs_commands(runs: list[PreparedRun], base: Path, hi_index: int, scale: float
                   ) -> tuple[list[Any], list[Track], list[str]]:
    """Every run's commands, their tracks, and each run's prefix relative to ``base``."""
    single = len(runs) == 1
    cmds: list[Any] = []
    tracks: list[Track] = []
    prefixes: list[str] = []
    for i, run in enumerate(runs):
        prefix = base if single else base.append("runs").append(str(i))
        prefixes.append("" if single else f"runs/{i}")
        colour = None if single else PALETTE[i % len(PALETTE)]
        cmds.extend(run_commands(run, prefix, colour, 1.0 if i == hi_index else DIMMED,
                                  scale, tracks))
    return cmds, tracks, prefixes


def _scene_info(runs: list[PreparedRun], base: Path, options: ReplayOptions, scale: float,
                center: np.ndarray, hi_index: int, prefixes: list[str]) -> SceneInfo:
    """What the scene holds: the longest run's timing, the first run's nodes, the legend."""
    longest = max(runs, key=lambda run: float(run.times[-1]))
    first = runs[0]
    return SceneInfo(
        root=base.lower(), duration=float(longest.times[-1]),
        run_duration=float(longest.times[-1] * options.speed), frames=len(longest.rows),
        fps=min(run.fps for run in runs), speed=float(options.speed), arrow_scale=scale,
        center=(float(center[0]), float(center[1])), bodies=tuple(first.bodies),
        tip_body=first.bodies[first.arm.model.frames[first.arm.tip_id].parentJoint],
        environment=_env_kind(first.rec),
        runs=tuple(label(run.rec, i, i == hi_index) for i, run in enumerate(runs)),
        durations=tuple(float(run.rec.data["t"][-1] - run.rec.data["t"][0]) for run in runs),
        prefixes=tuple(prefixes))


def _env_kind(rec: Recording) -> str:
    kind = rec.scenario.get("environment", {"kind": "none"}).get("kind", "none")
    return {"wall": "wall", "bore": "bore"}.get(str(kind), "none")
