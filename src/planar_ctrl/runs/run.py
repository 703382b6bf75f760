"""One run from a specification: build the arm, task and controller, simulate, record.

:class:`RunSpec` is what ``planar-ctrl run`` and ``planar-ctrl sweep`` accept;
its dotted keys (``--set``) are:

* ``payload``, ``dt``, ``integrator``, ``duration``, ``saturate``, ``max_speed``;
* ``scenario.*``: the task (home pose, durations, IK branch, ...);
* ``env.*``: the environment (``env.k_e``, ``env.x_e``, ...);
* every other key: the controller's config (``kp``, ``fuzzy.gain``, ...).
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import math
import time
import typing
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..arm.model import AUTO_TIP, ArmModel
from ..arm.robots import robot_urdf
from ..arm.urdf_file import is_bundled
from ..choices import DEFAULT_CONTROLLER  # there for the CLI's parser (no heavy import)
from ..controllers.base import Controller, wrong_joint_keys
from ..controllers.gains import GAIN_RULES, auto_gains, stability_hint
from ..controllers.registry import controller_config, make_controller
from ..errors import ConfigError, DivergenceError
from ..overrides import apply_overrides, parse_value, to_jsonable
from ..results.metrics import run_metrics
from ..results.recording import Recording, check_writable, write_or_keep
from ..sim.loop import ChunkHook
from ..sim.simulator import SimConfig, SimResult, simulate
from ..task.placement import PLACEMENT_KEYS, fit_to_arm
from ..task.scenarios import SCENARIOS, Task, build_task
from .keys import KeyTable, key_table

__all__ = [
    "DEFAULT_CONTROLLER",
    "SIM_KEYS",
    "RunOutcome",
    "RunSpec",
    "RunTimings",
    "load_arm",
    "run",
    "valid_keys",
]

#: RunSpec fields reachable as top-level ``--set`` keys.
SIM_KEYS: tuple[str, ...] = ("payload", "dt", "integrator", "duration", "saturate", "max_speed",
                             "backend", "kernels", "gains", "gravity_scale")
#: ``RunSpec.gains`` values: ``default`` is ``paper`` on the bundled arm, ``auto`` elsewhere.
GAINS: tuple[str, ...] = ("default", *GAIN_RULES)


@dataclass(frozen=True)
class RunSpec:
    """Everything that defines a run.

    Attributes:
        scenario: ``wall``, ``circle`` or ``free``.
        controller: Registry name, ``path/to/file.py:ClassName``,
            ``package.module:ClassName``, or a controller
            instance (a composition ``PD() + MyFF()`` included), whose config is its
            own: controller keys in ``overrides`` are then refused.
        urdf: URDF path; ``None`` is the bundled arm (or ``robot``'s).
        robot: An example-robot-data robot by name (:func:`planar_ctrl.arm.robots.robot_urdf`),
            instead of ``urdf``.
        tip_frame: Tip frame name, or ``"auto"`` (:meth:`ArmModel.from_urdf`); for a
            ``robot``, ``"tip"`` (the default) means ``"auto"``, which prefers a frame
            named ``tip``.
        payload: Tip payload [kg].
        dt: Step [s].
        integrator: ``rk4`` or ``euler``.
        duration: Simulated time [s]; ``None`` runs the whole task.
        saturate: Clip torques to the URDF effort limits.
        max_speed: Divergence bound on joint speed [rad/s].
        backend: The plant: ``auto``, ``python`` or ``native``
            (:class:`~planar_ctrl.sim.simulator.SimConfig`).
        kernels: Run a controller's compiled kernel where the plant can.
        gains: ``auto`` (gains from the arm's inertia, :mod:`planar_ctrl.controllers.gains`),
            ``paper`` (the configs' defaults, the paper's) or ``default``: ``paper``
            on the bundled arm, ``auto`` on any other.  Keys you set win over both.
        gravity_scale: Gravity multiplied by this [-] (1: the arm's gravity, 0: none),
            applied after the plane is found, so the plane and the task do not move.
        overrides: Dotted-key overrides (``--set``), values as strings or typed.
    """

    scenario: str = "wall"
    controller: str | Controller = DEFAULT_CONTROLLER
    urdf: str | None = None
    robot: str | None = None
    tip_frame: str = "tip"
    payload: float = 0.1
    dt: float = 1e-3
    integrator: str = "rk4"
    duration: float | None = None
    saturate: bool = False
    max_speed: float = 200.0
    backend: str = "auto"
    kernels: bool = True
    gains: str = "default"
    gravity_scale: float = 1.0
    overrides: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.scenario not in SCENARIOS:
            raise ConfigError("scenario", self.scenario, f"one of {sorted(SCENARIOS)}")
        if self.robot is not None and self.urdf is not None:
            raise ConfigError("robot", self.robot, "a robot or a URDF, not both",
                              detail=f"urdf={self.urdf!r} given too")
        if not (isinstance(self.payload, (int, float)) and math.isfinite(self.payload)
                and self.payload >= 0):
            raise ConfigError("payload", self.payload, "a finite mass >= 0 [kg]")
        if self.duration is not None and not (math.isfinite(self.duration) and self.duration > 0):
            raise ConfigError("duration", self.duration, "a finite duration > 0 [s]")
        if not (isinstance(self.gravity_scale, (int, float))
                and math.isfinite(self.gravity_scale)):
            raise ConfigError("gravity_scale", self.gravity_scale, "a finite factor [-]")
        if self.gains not in GAINS:
            raise ConfigError("gains", self.gains, f"one of {list(GAINS)}")
        self.sim_config()  # validates

    @property
    def user_arm(self) -> bool:
        """True for an arm that is not the paper's: a robot, or a URDF other than the two
        bundled readings of the paper's arm (compared by content, wherever it lies)."""
        if self.robot is not None:
            return True
        return self.urdf is not None and not is_bundled(self.urdf)

    def sim_config(self) -> SimConfig:
        """The simulator settings of this spec."""
        return SimConfig(self.dt, self.integrator, self.saturate, self.max_speed, self.backend,
                         self.kernels)

    def resolved(self) -> tuple[RunSpec, Any, Any, Any]:
        """Split ``overrides`` and apply them: (spec, task config, env config, controller config).

        Raises:
            ConfigError: An unknown key (the message lists every valid key) or a bad value.
        """
        sim, task, env, ctrl = self.split()
        hints = typing.get_type_hints(RunSpec)
        table = key_table_of(self.scenario, self.controller)
        with _public_keys(table, "sim"):
            typed = {k: (parse_value(k, v, hints[k]) if isinstance(v, str) else v)
                     for k, v in sim.items()}
            spec = dataclasses.replace(self, overrides={}, **typed)
        entry = SCENARIOS[self.scenario]
        task_cfg = apply_overrides(entry.task(), task, "scenario.")
        env_cfg = apply_overrides(entry.env_config(), env, "env.")
        if isinstance(self.controller, Controller):
            return spec, task_cfg, env_cfg, self.controller.config
        with _public_keys(table, "controller"):
            return spec, task_cfg, env_cfg, controller_config(self.controller, ctrl)

    def split(self) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any], dict[str, Any]]:
        """``overrides`` by group: (run keys, ``scenario.*``, ``env.*``, controller keys),
        the group prefixes removed.

        Raises:
            ConfigError: An unknown key (the message lists every valid key).
        """
        table = key_table_of(self.scenario, self.controller)
        groups: dict[str, dict[str, Any]] = {"sim": {}, "scenario": {}, "env": {},
                                             "controller": {}}
        for key, value in self.overrides.items():
            try:
                _, where = table.lookup(key, value)
            except ConfigError as err:
                if isinstance(self.controller, Controller):
                    raise ConfigError(key, value, err.allowed,
                                      detail="the controller is an instance: set its config "
                                      "in Python") from err
                raise
            groups[where.group][where.field] = value
        sim, task, env, ctrl = (groups[g] for g in ("sim", "scenario", "env", "controller"))
        return sim, task, env, ctrl

    @property
    def controller_name(self) -> str:
        """The controller's name: registry name, class path, or an instance's label."""
        c = self.controller
        return c.label if isinstance(c, Controller) else c


def key_table_of(scenario: str, controller: str | Controller) -> KeyTable:
    """The ``--set`` keys of a scenario/controller pair (:mod:`planar_ctrl.runs.keys`)."""
    if scenario not in SCENARIOS:
        raise ConfigError("scenario", scenario, f"one of {sorted(SCENARIOS)}")
    entry = SCENARIOS[scenario]
    base = RunSpec(scenario=scenario)
    return key_table(entry.task(), entry.env_config(), controller,
                     {k: getattr(base, k) for k in SIM_KEYS})


def valid_keys(scenario: str, controller: str | Controller, *,
               aliases: bool = False) -> dict[str, Any]:
    """Every ``--set`` key of a scenario/controller pair with its default value (with
    ``aliases``, the earlier keys too).  An instance brings its own config: no keys of its own.
    """
    return key_table_of(scenario, controller).defaults(aliases=aliases)


@functools.lru_cache(maxsize=8)
def _cached_arm(path: str | None, mtime: float, tip_frame: str, payload: float,
                gravity_scale: float) -> ArmModel:
    arm = ArmModel.from_urdf(path, tip_frame=tip_frame, payload=payload)
    if gravity_scale != 1.0:
        # After planarize: the plane (found from gravity) stays the arm's own.
        arm.model.gravity.linear = gravity_scale * np.asarray(arm.model.gravity.linear)
        arm.gravity = gravity_scale * arm.gravity
    return arm


def load_arm(urdf: str | None, tip_frame: str = "tip", payload: float = 0.1,
             robot: str | None = None, gravity_scale: float = 1.0) -> ArmModel:
    """Load (once per process, cached on path, mtime, tip, payload and gravity) an arm.

    ``robot`` names an example-robot-data robot instead of ``urdf``; ``gravity_scale``
    multiplies the arm's gravity (0: none) in its plane coordinates.
    """
    if robot is not None:
        urdf = str(robot_urdf(robot))
        tip_frame = AUTO_TIP if tip_frame == "tip" else tip_frame
    mtime = Path(urdf).stat().st_mtime if urdf is not None and Path(urdf).exists() else 0.0
    return _cached_arm(urdf, mtime, tip_frame, float(payload), float(gravity_scale))


@dataclass(frozen=True)
class RunTimings:
    """Wall-clock seconds [s] :func:`run` spent in each phase, in order.

    Attributes:
        resolve: The spec's keys applied and checked.
        arm: The arm loaded and validated (nothing on a cached arm).
        task: The task placed and its reference built (IK, eq. 1-5).
        controller: The controller built (and its gains derived under ``sim.gains=auto``).
        loop: The simulation (plant and controller), including its start.
        record: The recording and its metrics assembled.
        write: The recording written (0 without ``out``).
    """

    resolve: float = 0.0
    arm: float = 0.0
    task: float = 0.0
    controller: float = 0.0
    loop: float = 0.0
    record: float = 0.0
    write: float = 0.0

    @property
    def total(self) -> float:
        """Their sum [s]."""
        return sum(dataclasses.astuple(self))


@dataclass
class RunOutcome:
    """What :func:`run` returns.

    Attributes:
        spec: The resolved spec (overrides applied to its own fields).
        result: The simulation result (partial if the run diverged).
        recording: The recording assembled from it.
        metrics: Summary metrics (``run --json``).
        path: Where the recording was written, if anywhere.
        error: The divergence that stopped the run, if any.
        timings: Where the call's time went, phase by phase.
    """

    spec: RunSpec
    result: SimResult
    recording: Recording
    metrics: dict[str, Any]
    path: Path | None = None
    error: DivergenceError | None = None
    timings: RunTimings = field(default_factory=RunTimings)

    @property
    def completed(self) -> bool:
        """True if the run reached its end."""
        return self.error is None


@contextlib.contextmanager
def _public_keys(table: KeyTable, group: str) -> Iterator[None]:
    """A bad value is reported under the key the user typed (``nn-pid.learning``), not
    the config's own field path (``pid.learning``)."""
    try:
        yield
    except ConfigError as err:
        name = table.public(group, err.key)
        if name == err.key:
            raise
        raise ConfigError(name, err.value, err.allowed) from err


def run(
    spec: RunSpec,
    *,
    out: str | Path | None = None,
    force: bool = False,
    progress: Callable[[int, int], None] | None = None,
    controller: Controller | None = None,
    q0: np.ndarray | None = None,
    watch: Callable[[ArmModel, Task], ChunkHook] | None = None,
) -> RunOutcome:
    """Run ``spec``; write its recording to ``out`` if given (atomically).

    ``q0`` [rad] (nq,) starts the arm elsewhere than the reference's first pose
    (at rest either way), e.g. to measure how sensitive a run is to its start.

    A divergence does not raise: the outcome carries it, and the recording up
    to that point is still written.

    ``watch(arm, task)``, called once the arm and task are built, returns a hook that
    :func:`~planar_ctrl.sim.drive` calls every 1000 steps with the rows done so far
    (``run --live`` streams the arm with it).

    Raises:
        ConfigError, URDFError, UnreachableError: Bad input, before anything runs.
        RecordingExistsError: ``out`` exists and ``force`` is off (checked first).
    """
    clock = _Clock()
    if out is not None:
        check_writable(out, force)
    _, task_keys, env_keys, ctrl_keys = spec.split()
    given = dict(spec.overrides)  # resolved() empties them; the recording names them
    spec, task_cfg, env_cfg, ctrl_cfg = spec.resolved()
    clock.lap("resolve")
    arm = load_arm(spec.urdf, spec.tip_frame, spec.payload, spec.robot, spec.gravity_scale)
    clock.lap("arm")
    sim_cfg = spec.sim_config()
    scale = 1.0
    placed_by_user = set(task_keys) & PLACEMENT_KEYS or set(env_keys) & PLACEMENT_KEYS
    if spec.user_arm and not placed_by_user:  # the paper's task, to this arm's reach
        task_cfg, env_cfg, scale = fit_to_arm(arm, task_cfg, env_cfg)
    task: Task = build_task(spec.scenario, arm, spec.dt, task_cfg, env_cfg, spec.duration)
    clock.lap("task")
    rule = spec.gains if spec.gains != "default" else ("auto" if spec.user_arm else "paper")
    auto: dict[str, Any] = {}
    if controller is None and isinstance(spec.controller, Controller):
        controller = spec.controller
    if controller is None:
        name = str(spec.controller)  # an instance was taken just above
        if rule == "auto":
            f_max = float(task.reference.f_n.max(initial=0.0)) or 10.0 * scale
            auto = {k: v for k, v in auto_gains(
                name, arm, task.reference.q, spec.dt,
                k_e=float(getattr(env_cfg, "k_e", 1000.0)), scale=scale, f_max=f_max).items()
                if k not in ctrl_keys}  # what the user set wins
            ctrl_cfg = controller_config(name, {**auto, **ctrl_keys})
        controller = make_controller(name, config=ctrl_cfg)
    names = key_table_of(spec.scenario, spec.controller)
    wrong = {names.public("controller", k): n
             for k, n in wrong_joint_keys(controller, arm.nv).items()}
    if wrong:  # every one at once, before any work
        raise ConfigError(", ".join(wrong), list(wrong.values()),
                          f"{arm.nv} values each (the arm has {arm.nv} joints), or 1 for all",
                          detail="entries given: "
                          + ", ".join(f"{k} {n}" for k, n in wrong.items()))
    clock.lap("controller")
    error: DivergenceError | None = None
    try:
        result = simulate(arm, controller, task.env, task.reference, sim_cfg, q0=q0,
                          progress=progress,
                          on_chunk=watch(arm, task) if watch is not None else None)
    except DivergenceError as err:
        error, result = err, err.result
        hint = stability_hint(spec.controller_name, controller.config, arm,
                              task.reference.q[0] if q0 is None else q0, spec.dt,
                              lambda field: names.public("controller", field))
        if hint is not None:  # the same error, told why
            error = DivergenceError(err.t, err.step, f"{err.what}; {hint}")
            error.result, error.__cause__ = result, err.__cause__
    clock.lap("loop")
    n = result.samples
    ref = task.reference
    force_ref = -ref.f_n[:n, None] * task.env.normals(ref.x[:n])  # (n, 2)
    scenario_json = {
        "name": spec.scenario,
        "controller": spec.controller_name,
        "controller_config": to_jsonable(ctrl_cfg),
        "task": to_jsonable(task_cfg),
        "env": to_jsonable(env_cfg),
        "environment": task.env.contact_surface(),
        "sim": to_jsonable(sim_cfg),
        "duration": spec.duration,
        "events": task.events,
        "urdf_path": arm.source,
        "robot": spec.robot,
        "payload": arm.payload,
        "gains": {"rule": rule, "auto": to_jsonable(auto)},
        "placement": {"scale": scale, "rule": "scaled by reach" if scale != 1.0 else "paper"},
        # Poses and forces are in the arm's plane coordinates: which world axes they are.
        "plane": {"axes": list(arm.plane.axis_names()), "describe": arm.plane.describe(),
                  **{k: v for k, v in zip(("x", "y", "normal"), arm.plane.rotation.T.tolist(),
                                          strict=True)}},
        "overrides": {k: str(v) for k, v in given.items()},
    }
    rec = Recording.from_result(
        result, force_ref=force_ref, scenario=scenario_json, urdf=arm.urdf_text,
        tip_frame=arm.tip_frame, payload_mass=arm.payload, gravity=arm.gravity,
        integrator=spec.integrator, dt=spec.dt)
    metrics = run_metrics(rec.data, arm, spec.scenario, task.events,
                          wall_seconds=result.wall_seconds, status=result.status,
                          signals=rec.signals, controller_config=scenario_json["controller_config"],
                          controller=type(controller))
    metrics["backend"] = result.backend  # which plant produced the numbers (and the rtf)
    metrics["controller_path"] = result.controller_path  # kernel or per-step Python
    metrics.update(gains=rule, task_scale=scale, payload=arm.payload)
    rec.metrics = metrics
    clock.lap("record")
    path = write_or_keep(rec, out, force=force) if out is not None else None
    clock.lap("write")
    return RunOutcome(spec, result, rec, metrics, path, error, RunTimings(**clock.laps))


class _Clock:
    """Seconds between successive :meth:`lap` calls, by phase name."""

    def __init__(self) -> None:
        self.laps: dict[str, float] = {}
        self._last = time.perf_counter()

    def lap(self, phase: str) -> None:
        now = time.perf_counter()
        self.laps[phase] = self.laps.get(phase, 0.0) + now - self._last
        self._last = now
