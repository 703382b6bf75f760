"""``run --live``: stream a running simulation's arm to the viewer, then leave its replay there.

Before the run, the scene is drawn from the task (the arm at its first
reference pose, the environment, the desired path); a connected page is given
up to :data:`PREVIEW_WAIT` seconds to draw it, so that it does not build the
scene while the simulation runs.  During the run the
driver's ``on_chunk`` hook (every 1000 steps, between the compiled plant's
chunks) hands over the rows done so far; at most ``fps`` times a second of
wall-clock time, and only when the page has drawn the previous frame (so the
stream follows the browser's frame rate), the arm's joint poses and the force
arrow are posted to the server's thread without waiting for it, as one JSON text
message the page applies at once; at most twice
a second the actual path so far and the panel's plots too.  A run faster than that
(a compiled kernel does the 20 s wall task in about 0.1 s) shows a handful of
poses, then its replay.  When the run ends :meth:`LiveView.finish` replaces
the live scene by the recording's full replay in the same tab.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin
from meshcat.commands import SetObject
from meshcat.path import Path

from ..arm.model import ArmModel
from ..results.recording import DATASETS, Recording
from ..sim.loop import ChunkHook
from ..task.scenarios import Task
from .animation import CompactAnimation
from .api import show
from .arrow import FORCE_EPS, HEAD_LENGTH, TINY, arrow_scale
from .log import pack
from .parts import LINE_Z, line, put
from .runs import RunLabel
from .scene import SceneInfo, build_scene
from .timing import ReplayOptions

__all__ = ["PATH_HZ", "PREVIEW_WAIT", "LiveStats", "LiveView"]

#: Most updates of the traced path and the plots per second of wall-clock time.
PATH_HZ = 2.0
#: Points per plotted line while live (the replay's panel has more).
LIVE_POINTS = 300
#: Longest wait [s] for a connected page to draw the task's scene before the run starts.
PREVIEW_WAIT = 5.0
_ACTUAL_COLOR = 0xFF4FD8


@dataclass
class LiveStats:
    """What was streamed.

    Attributes:
        poses: Pose updates posted.
        paths: Path and plot updates posted.
        seconds: Wall-clock time spent in the hook [s].
    """

    poses: int = 0
    paths: int = 0
    seconds: float = 0.0
    times: list[float] = field(default_factory=list)  # simulated time of each pose [s]


class LiveView:
    """Streams one run to ``viewer`` (a :class:`~planar_ctrl.replay.viewer.ReplayViewer`).

    Args:
        viewer: The viewer whose server receives the stream.
        fps: Most pose updates per second of wall-clock time, 1..240.
        label: Legend text prefix (e.g. ``"proposed on wall"``).

    ``watch`` is what :func:`planar_ctrl.runs.run.run` takes as ``watch``.
    """

    def __init__(self, viewer: Any, fps: int = 30, label: str = "run") -> None:
        ReplayOptions(fps=fps)  # validates
        self.viewer, self.server = viewer, viewer.window.server
        self.period = 1.0 / fps
        self.label = label
        self.stats = LiveStats()
        self._info: SceneInfo | None = None
        self._arm: ArmModel | None = None
        self._task: Task | None = None
        self._last = -np.inf
        self._last_path = -np.inf
        self._scale = 0.0
        self._body_paths: list[str] = []
        self._arrow_paths: list[str] = []

    # ------------------------------------------------------------ before the run
    def watch(self, arm: ArmModel, task: Task) -> ChunkHook:
        """Draw the task's scene and return the hook that streams the run."""
        self._arm, self._task = arm, task
        preview = _preview(arm, task)
        scene = build_scene(preview, ReplayOptions(fps=1))
        for command in scene.commands:
            if not isinstance(command, CompactAnimation):  # the stream moves the arm, not a clip
                self.viewer.window.send(command)
        self._info = scene.info
        root = scene.info.root
        self._body_paths = [f"{root}/arm/{body}" for body in scene.info.bodies[1:]]
        self._arrow_paths = [f"{root}/force", f"{root}/force/shaft", f"{root}/force/head"]
        ref = task.reference
        self._scale = arrow_scale(np.array([[float(np.max(ref.f_n, initial=0.0)) * 1.5, 0.0]]),
                                  ReplayOptions().arrow_length)
        self._panel(0, {})
        self._last, self._last_path = -np.inf, time.perf_counter()  # paths from 1 / PATH_HZ on
        if self.server.viewers:  # the page builds the scene before the run, not during it
            self.server.frame_shown.set()
            if self.server.post_frame([]):
                self.server.frame_shown.wait(PREVIEW_WAIT)
        return self.chunk

    # ------------------------------------------------------------ during the run
    def chunk(self, done: int, logs: Mapping[str, np.ndarray]) -> None:
        """The ``on_chunk`` hook: post the latest pose when the page is ready for one.

        At most ``fps`` frames a second, and only once a viewer has drawn the previous
        frame (:meth:`~planar_ctrl.replay.server.ReplayServer.post_frame`): a slow page
        or none costs the simulation one clock read and one flag test per chunk.
        """
        now = time.perf_counter()
        if now - self._last < self.period or done < 1 or not self.server.frame_shown.is_set():
            return
        self._last = now
        assert self._arm is not None and self._info is not None and self._task is not None
        k = done - 1
        model, data = self._arm.model, self._arm.data
        pin.forwardKinematics(model, data, logs["q"][k])
        matrices = [data.oMi[j].homogeneous for j in range(1, model.njoints)]
        matrices.extend(_arrow(logs["x"][k, :2], logs["f"][k], self._scale))
        text = json.dumps({"frame": [
            {"path": path, "matrix": np.round(m.T.reshape(-1), 6).tolist()}
            for path, m in zip(self._body_paths + self._arrow_paths, matrices, strict=True)]},
            separators=(",", ":"))
        frame: list[tuple[str, str, bytes]] = []
        if now - self._last_path >= 1.0 / PATH_HZ and done > 1:
            self._last_path = now
            root = Path(tuple(p for p in self._info.root.split("/") if p))
            frame.append(pack(_actual_path(root, logs["x"][:done, :2])))
            self._panel(done, logs)
            self.stats.paths += 1
        if self.server.post_frame(frame, text):
            self.stats.poses += 1
            self.stats.times.append(float(self._task.reference.t[k]))
        self.stats.seconds += time.perf_counter() - now

    def _panel(self, done: int, logs: Mapping[str, np.ndarray]) -> None:
        assert self._task is not None
        ref = self._task.reference
        rows = np.unique(np.linspace(0, max(done - 1, 0), min(LIVE_POINTS, max(done, 1)))
                         .round().astype(int)) if done else np.zeros(0, dtype=int)
        if done:
            t = ref.t[rows] - ref.t[0]
            force = np.linalg.norm(logs["f"][rows], axis=1)
            err = np.linalg.norm(logs["x"][rows, :2] - ref.x[rows, :2], axis=1)
            err = np.where(np.isfinite(err), err, 0.0)
        else:
            t = force = err = np.zeros(0)
        text = (f"{self.label}: live, t = {float(ref.t[done - 1] - ref.t[0]):.3g} s"
                if done else f"{self.label}: starting")
        entry = RunLabel(0, "live", "", "", (), "running", None, "#0072b2", True)
        self.server.set_panel({"live": True, "panel": {
            "speed": 1.0, "runs": [{**entry.to_json(), "text": text}],
            "series": [{"t": np.round(t, 6).tolist(), "force": np.round(force, 6).tolist(),
                        "tip_error": np.round(err, 8).tolist()}]}}, wait=False)

    # ------------------------------------------------------------ after the run
    def finish(self, rec: Recording, fps: int = 30, speed: float = 1.0) -> SceneInfo:
        """Replace the live scene by ``rec``'s full replay (same tab, same server)."""
        options = ReplayOptions(fps=fps, speed=speed)
        scene = build_scene(rec, options)
        show(self.viewer, [rec], scene)
        return scene.info


def _arrow(tip: np.ndarray, force: np.ndarray, scale: float) -> list[np.ndarray]:
    """Transforms of the arrow group, its shaft and its head (as :func:`arrow_tracks`)."""
    exerted = -np.asarray(force, dtype=float)
    magnitude = float(np.hypot(*exerted))
    length = magnitude * scale if magnitude > FORCE_EPS else 0.0
    angle = math.atan2(-exerted[0], exerted[1]) if magnitude > FORCE_EPS else 0.0
    head = min(max(length / HEAD_LENGTH, TINY), 1.0)
    shaft = max(length - head * HEAD_LENGTH, TINY)
    group = np.eye(4)
    c, s = math.cos(angle), math.sin(angle)
    group[:2, :2] = [[c, -s], [s, c]]
    group[:3, 3] = (tip[0], tip[1], LINE_Z)
    shaft_m = np.diag([1.0, shaft, 1.0, 1.0])
    shaft_m[1, 3] = shaft / 2
    head_m = np.diag([head, head, head, 1.0])
    head_m[1, 3] = shaft + head * HEAD_LENGTH / 2
    return [group, shaft_m, head_m]


def _actual_path(root: Path, xy: np.ndarray) -> SetObject:
    return put(line(xy, _ACTUAL_COLOR), root.append("paths/actual"))


def _preview(arm: ArmModel, task: Task) -> Recording:
    """A stand-in recording of the task's references, to draw the scene before the run."""
    ref = task.reference
    n = len(ref.t)
    rows = np.unique(np.linspace(0, n - 1, min(n, 200)).round().astype(int))
    x_ref = ref.x[rows]
    start = x_ref[0] if np.all(np.isfinite(x_ref[0])) else np.zeros(3)
    x = np.repeat(start[None, :], len(rows), axis=0)  # the path grows from the start
    zeros2 = np.zeros((len(rows), 2))
    data: dict[str, np.ndarray] = {key: np.zeros((len(rows), arm.nv)) for key in DATASETS}
    data.update(t=ref.t[rows], q=ref.q[rows], x=x, x_ref=x_ref, force=zeros2, force_ref=zeros2,
                f_n=np.zeros(len(rows)), f_n_ref=ref.f_n[rows], xd=np.zeros((len(rows), 3)),
                xd_ref=np.zeros((len(rows), 3)))
    # Hold the first reference pose: the arm starts there.
    data["q"] = np.repeat(ref.q[:1], len(rows), axis=0)
    scenario = {"name": task.name, "environment": task.env.contact_surface(),
                "plane": {k: v for k, v in zip(("x", "y", "normal"),
                                               arm.plane.rotation.T.tolist(), strict=True)},
                "urdf_path": arm.source}
    return Recording(data=data, signals={}, scenario=scenario, urdf=arm.urdf_text,
                     tip_frame=arm.tip_frame, payload_mass=arm.payload,
                     gravity=np.asarray(arm.gravity, dtype=float), dt=0.0, integrator="",
                     status="completed")
