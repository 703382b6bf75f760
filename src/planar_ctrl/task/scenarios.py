"""The paper's tasks: the wall (section 4), the circle (section 4), and free space.

A scenario turns its frozen config into an environment and a sampled
:class:`~planar_ctrl.sim.simulator.Reference` for a given arm and step.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..arm.ik_path import ik_point
from ..arm.kinematics import ELBOWS
from ..arm.model import ArmModel
from ..errors import ConfigError, UnreachableError
from .environments import Bore, BoreConfig, Environment, FreeConfig, FreeSpace, Wall, WallConfig
from .reference import Reference
from .trajectory import DIFF_METHODS, CartesianPath, CircleSegment, Segment, joint_reference

__all__ = [
    "SCENARIOS",
    "CircleTaskConfig",
    "ScenarioSpec",
    "Task",
    "WallTaskConfig",
    "build_task",
    "check_run_size",
    "run_samples",
]

Pose = tuple[float, float, float]

#: Longest duration of a task's segment [s] (11.6 days; the quintic time law's T^5 stays
#: finite, and a run that long at any step is refused by :func:`check_run_size`).
MAX_SEGMENT_SECONDS = 1e6
#: Fewest samples of a run: the reference's derivatives (second-order differences) need 3.
MIN_SAMPLES = 3


def _check_duration(key: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value)
            and 0 < value <= MAX_SEGMENT_SECONDS):
        raise ConfigError(f"scenario.{key}", value,
                          f"a finite duration > 0 and <= {MAX_SEGMENT_SECONDS:g} [s]")


def _check_common(cfg: Any) -> None:
    if cfg.elbow not in ELBOWS:
        raise ConfigError("scenario.elbow", cfg.elbow, f"one of {list(ELBOWS)}")
    if cfg.diff not in DIFF_METHODS:
        raise ConfigError("scenario.diff", cfg.diff, f"one of {list(DIFF_METHODS)}")
    if len(cfg.home) != 3:
        raise ConfigError("scenario.home", cfg.home, "(x, y, phi) [m, m, rad]")


@dataclass(frozen=True)
class WallTaskConfig:
    """The paper's wall task: home -> start in ``t_approach``, then up the wall.

    The paper does not give the home pose; (1.5, 0.3, 0) is clear of the wall
    (x_e = 1.94 m) and inside the circle task's bore, so both tasks share it.

    Attributes:
        home: Tip pose at rest at t = 0 (x [m], y [m], phi [rad]).
        start: The paper's start point (1.95, 0.05), phi = 0.
        stop: The paper's stop point (1.95, 0.40), phi = 0.
        t_approach: Duration home -> start [s] (the paper: 10 s).
        t_wall: Duration start -> stop [s] (the paper: 10 s).
        elbow: IK branch, ``"up"`` (theta2 < 0) or ``"down"``.
        diff: Joint reference derivatives: ``"numerical"`` (the paper) or ``"jacobian"``.
    """

    home: Pose = (1.5, 0.3, 0.0)
    start: Pose = (1.95, 0.05, 0.0)
    stop: Pose = (1.95, 0.40, 0.0)
    t_approach: float = 10.0
    t_wall: float = 10.0
    elbow: str = "up"
    diff: str = "numerical"

    def __post_init__(self) -> None:
        _check_common(self)
        for key in ("t_approach", "t_wall"):
            _check_duration(key, getattr(self, key))

    def path(self) -> CartesianPath:
        """Home -> start -> stop."""
        return CartesianPath([Segment(self.home, self.start, self.t_approach),
                              Segment(self.start, self.stop, self.t_wall)])

    def events(self) -> dict[str, float]:
        """Named instants [s] the metrics refer to."""
        return {"start": self.t_approach, "stop": self.t_approach + self.t_wall}


@dataclass(frozen=True)
class CircleTaskConfig:
    """The paper's circle: radius 0.5 m through (2, 0), counter-clockwise, phi = 0.

    An approach segment (``t_approach``) brings the tip from ``home`` at rest to
    the circle's start point; then ``turns`` revolutions (negative: clockwise)
    in ``t_circle`` with a quintic time law on the angle (at rest at both ends).

    Attributes:
        home: Tip pose at rest at t = 0.
        center: Circle centre (x, y) [m].
        radius: Circle radius [m].
        start_angle: Angle of the start point about the centre [rad] (0: (2, 0)).
        turns: Revolutions; positive is counter-clockwise.
        t_approach: Approach duration [s].
        t_circle: Duration of the revolutions [s].
        phi: Tip orientation along the circle [rad].
        elbow: IK branch.
        diff: Joint reference derivatives.
    """

    home: Pose = (1.5, 0.3, 0.0)
    center: tuple[float, float] = (1.5, 0.0)
    radius: float = 0.5
    start_angle: float = 0.0
    turns: float = 1.0
    t_approach: float = 10.0
    t_circle: float = 20.0
    phi: float = 0.0
    elbow: str = "up"
    diff: str = "numerical"

    def __post_init__(self) -> None:
        _check_common(self)
        for key in ("t_approach", "t_circle"):
            _check_duration(key, getattr(self, key))
        if not (math.isfinite(self.radius) and self.radius > 0):
            raise ConfigError("scenario.radius", self.radius, "a finite number > 0")
        if not (math.isfinite(self.turns) and self.turns != 0):
            raise ConfigError("scenario.turns", self.turns, "a finite non-zero number")

    def path(self) -> CartesianPath:
        """Home -> circle start -> the revolutions."""
        circle = CircleSegment(self.center, self.radius, self.start_angle,
                               2.0 * math.pi * self.turns, self.t_circle, self.phi)
        return CartesianPath([Segment(self.home, circle.start, self.t_approach), circle])

    def events(self) -> dict[str, float]:
        """Named instants [s] the metrics refer to."""
        return {"start": self.t_approach, "stop": self.t_approach + self.t_circle}


@dataclass(frozen=True)
class ScenarioSpec:
    """A registry entry: task config type, environment type and its config type."""

    task: type
    env: type[Environment]
    env_config: type


SCENARIOS: dict[str, ScenarioSpec] = {
    "wall": ScenarioSpec(WallTaskConfig, Wall, WallConfig),
    "circle": ScenarioSpec(CircleTaskConfig, Bore, BoreConfig),
    "free": ScenarioSpec(WallTaskConfig, FreeSpace, FreeConfig),
}


@dataclass(frozen=True)
class Task:
    """A built scenario, ready for :func:`~planar_ctrl.sim.simulator.simulate`."""

    name: str
    env: Environment
    reference: Reference
    events: dict[str, float]


#: Bytes a run holds per step and joint count (references, logs and the recording's copy).
def _bytes_per_row(nv: int) -> int:
    return 8 * 2 * (7 * nv + 20)


def run_samples(duration: float, dt: float, nv: int = 1) -> int:
    """The samples of a run of ``duration`` [s] at step ``dt`` [s] (both ends), refused by
    :func:`check_run_size` before any work; ``nv`` joints (1 when the arm is not loaded yet:
    what no arm can run is refused before one is)."""
    steps = duration / dt
    if not math.isfinite(steps):  # 1e308 / 1e-3
        raise ConfigError("sim.duration", duration,
                          f"a run that fits in memory: sim.duration={duration:g} s at "
                          f"sim.dt={dt:g} s is more steps than a float can count")
    n = round(steps) + 1
    check_run_size(n, nv, duration, dt)
    return n


def check_run_size(n: int, nv: int, duration: float, dt: float) -> None:
    """Refuse, before any work, a run of fewer than :data:`MIN_SAMPLES` samples (2 steps)
    or one that would not fit in half of this machine's memory.

    Raises:
        ConfigError: Naming ``sim.duration`` / ``sim.dt``, the steps and the limit.
    """
    if n < MIN_SAMPLES:
        raise ConfigError("sim.dt", dt, f"a step short enough for {MIN_SAMPLES - 1} steps "
                          f"({MIN_SAMPLES} samples) in sim.duration={duration:g} s; this one "
                          f"makes {max(n - 1, 0)}")
    try:
        limit = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE") // 2
    except (OSError, ValueError):
        limit = 8 * 2**30
    need = n * _bytes_per_row(nv)
    if need > limit:
        raise ConfigError("sim.duration", duration,
                          f"a run that fits in memory: sim.duration={duration:g} s at "
                          f"sim.dt={dt:g} s is {n - 1:.3g} steps, about {need / 2**30:.3g} "
                          f"GiB; the limit is {limit / 2**30:.3g} GiB (half of this machine's "
                          "memory)")


def build_task(
    name: str,
    arm: ArmModel,
    dt: float,
    task_config: Any = None,
    env_config: Any = None,
    duration: float | None = None,
) -> Task:
    """Build scenario ``name`` on ``arm`` with step ``dt`` [s].

    Args:
        duration: Total simulated time [s]; default the path's own.  A shorter
            one truncates the task, a longer one holds the final pose.

    Raises:
        ConfigError: Unknown scenario or invalid parameter.
        UnreachableError: A point of the path is out of the arm's reach (named).
    """
    if name not in SCENARIOS:
        raise ConfigError("scenario", name, f"one of {sorted(SCENARIOS)}")
    spec = SCENARIOS[name]
    cfg = task_config if task_config is not None else spec.task()
    env = spec.env(env_config if env_config is not None else spec.env_config())
    path = cfg.path()
    total = path.duration if duration is None else float(duration)
    if not (math.isfinite(total) and total > 0):
        raise ConfigError("duration", duration, "a finite duration > 0 [s]")
    n = run_samples(total, dt, arm.nv)
    t = np.arange(n) * dt  # (N,)
    cart = path.sample(t)
    waypoints = [("home", cfg.home)] + [
        (f"segment {i + 1} end", seg.end) for i, seg in enumerate(path.segments)]
    for label, pose in waypoints:
        try:
            ik_point(arm, pose, elbow=cfg.elbow)
        except UnreachableError as err:
            raise UnreachableError(pose, err.r_min, err.r_max,
                                   detail=f"{name} task's {label} point") from err
    jref = joint_reference(arm, cart, dt, method=cfg.diff, elbow=cfg.elbow)
    ref = Reference(t=t, q=jref.q, v=jref.v, a=jref.a, x=cart.x, xd=cart.xd, xdd=cart.xdd,
                    f_n=env.desired_force(cart.x))
    return Task(name=name, env=env, reference=ref, events=cfg.events())
