"""Fixed-step simulation of an arm, a controller and an environment.

The controller runs once per step and its torque is held over the step (a
digital controller with a zero-order hold).  The environment is part of the
plant: its force is evaluated at every integrator stage and enters the
dynamics through Pinocchio's tip Jacobian, ``M a + h = tau + J^T f``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from .controllers.base import ControlInput, Controller
from .environments.base import Environment
from .errors import ConfigError, DivergenceError
from .model import ArmModel

__all__ = ["INTEGRATORS", "SimConfig", "Reference", "SimResult", "simulate"]

INTEGRATORS: tuple[str, ...] = ("rk4", "euler")


@dataclass(frozen=True)
class SimConfig:
    """Simulator settings.

    Attributes:
        dt: Fixed step [s] (the paper: 1 ms).
        integrator: ``"rk4"`` (classic 4-stage) or ``"euler"`` (semi-implicit:
            ``v += dt a(q, v)`` then ``q += dt v``).
        saturate: Clip the controller's torque to the URDF effort limits.
        max_speed: Divergence bound on any joint speed [rad/s].
    """

    dt: float = 1e-3
    integrator: str = "rk4"
    saturate: bool = False
    max_speed: float = 200.0

    def __post_init__(self) -> None:
        if not (isinstance(self.dt, (int, float)) and math.isfinite(self.dt) and self.dt > 0):
            raise ConfigError("dt", self.dt, "a finite step > 0 [s]")
        if self.integrator not in INTEGRATORS:
            raise ConfigError("integrator", self.integrator, f"one of {list(INTEGRATORS)}")
        if not (math.isfinite(self.max_speed) and self.max_speed > 0):
            raise ConfigError("max_speed", self.max_speed, "a finite speed > 0 [rad/s]")


@dataclass(frozen=True)
class Reference:
    """Sampled references, one row per step (N rows).

    Attributes:
        t: Times [s], (N,).
        q, v, a: Joint references [rad, rad/s, rad/s^2], (N, nq).
        x, xd, xdd: Tip pose references and derivatives, (N, 3).
        f_n: Desired normal force F^d [N], (N,).
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    x: np.ndarray
    xd: np.ndarray
    xdd: np.ndarray
    f_n: np.ndarray

    def truncated(self, n: int) -> Reference:
        """The first ``n`` rows."""
        return Reference(*(getattr(self, f)[:n] for f in self.__dataclass_fields__))


@dataclass
class SimResult:
    """What a run produced; row k is the state at the start of step k.

    Attributes:
        reference: The references of the rows that ran.
        t, q, v, tau, tau_ext, x, xd, force, f_n: Logged signals; ``tau`` is the
            torque held over step k, ``tau_ext = J^T f`` at the start of step k.
        signals: Controller signals by name, each (N, ...).
        status: ``"completed"`` or the message of the error that stopped the run.
        wall_seconds: Wall-clock time of the stepping loop [s].
    """

    reference: Reference
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    tau_ext: np.ndarray
    x: np.ndarray
    xd: np.ndarray
    force: np.ndarray
    f_n: np.ndarray
    signals: dict[str, np.ndarray] = field(default_factory=dict)
    status: str = "completed"
    wall_seconds: float = 0.0

    @property
    def steps(self) -> int:
        """Number of rows."""
        return int(self.t.shape[0])

    @property
    def rtf(self) -> float:
        """Real-time factor: simulated seconds per wall-clock second of the loop."""
        sim = self.steps * (float(self.t[1] - self.t[0]) if self.steps > 1 else 0.0)
        return sim / self.wall_seconds if self.wall_seconds > 0 else float("inf")


def simulate(
    arm: ArmModel,
    controller: Controller,
    env: Environment,
    ref: Reference,
    config: SimConfig | None = None,
    *,
    q0: np.ndarray | None = None,
    v0: np.ndarray | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> SimResult:
    """Run ``controller`` on ``arm`` against ``env`` along ``ref``.

    Args:
        q0: Initial joint positions [rad], (nq,); default ``ref.q[0]``.
        v0: Initial joint velocities [rad/s], (nv,); default zero (at rest).
        progress: Called as ``progress(k, N)`` every 1000 steps.

    Raises:
        DivergenceError: Non-finite torque or state, or a joint speed above
            ``config.max_speed``; its ``result`` holds the rows before the failure.
    """
    cfg = config or SimConfig()
    model, data, tip = arm.model, arm.data, arm.tip_id
    n = int(ref.t.shape[0])
    nv = arm.nv
    dt = cfg.dt
    q = np.array(ref.q[0] if q0 is None else q0, dtype=float)
    v = np.zeros(nv) if v0 is None else np.array(v0, dtype=float)
    log = {name: np.zeros((n, w)) for name, w in
           (("q", nv), ("v", nv), ("tau", nv), ("tau_ext", nv), ("x", 3), ("xd", 3),
            ("force", 2))}
    f_n_log = np.zeros(n)
    sig_log: dict[str, np.ndarray] = {}
    ctrl_name = controller.name
    controller.reset(arm, dt)
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    env_force = env.force
    env_normal = env.normal
    lim = arm.effort_limits if cfg.saturate else None
    rows = (0, 1, 5)

    def accel(qs: np.ndarray, vs: np.ndarray, tau: np.ndarray) -> np.ndarray:
        # Contact is part of the plant, so it is re-evaluated at every stage.
        J6 = pin.computeFrameJacobian(model, data, qs, tip, lwa)
        p = data.oMf[tip].translation
        fx, fy, _ = env_force(p[0], p[1])
        if fx != 0.0 or fy != 0.0:
            tau = tau + J6[0] * fx + J6[1] * fy
        return pin.aba(model, data, qs, vs, tau)

    inp = ControlInput(0, 0.0, q, v, ref.q[0], ref.v[0], ref.a[0], np.zeros(3), np.zeros(3),
                       ref.x[0], ref.xd[0], ref.xdd[0], np.zeros((3, nv)), np.zeros(2), 0.0,
                       0.0, np.zeros(2))
    h = dt
    start = time.perf_counter()
    done = 0  # rows fully logged
    try:
        for k in range(n):
            J6 = pin.computeFrameJacobian(model, data, q, tip, lwa)
            oMf = data.oMf[tip]
            p = oMf.translation
            R = oMf.rotation
            J = J6[rows, :]
            pose = np.array((p[0], p[1], math.atan2(R[1, 0], R[0, 0])))
            fx, fy, fn = env_force(p[0], p[1])
            nx, ny = env_normal(p[0], p[1])
            inp.k, inp.t, inp.q, inp.v = k, float(ref.t[k]), q, v
            inp.q_ref, inp.v_ref, inp.a_ref = ref.q[k], ref.v[k], ref.a[k]
            inp.x, inp.xd, inp.J = pose, J @ v, J
            inp.x_ref, inp.xd_ref, inp.xdd_ref = ref.x[k], ref.xd[k], ref.xdd[k]
            inp.force = np.array((fx, fy))
            inp.f_n, inp.f_n_ref = fn, float(ref.f_n[k])
            inp.normal = np.array((nx, ny))
            tau = controller.compute(inp)
            s = float(np.sum(tau))
            if s - s != 0.0:  # NaN or inf anywhere in tau
                raise DivergenceError(float(ref.t[k]), k,
                                      f"controller {ctrl_name!r} returned tau={tau.tolist()}")
            if lim is not None:
                tau = np.clip(tau, -lim, lim)
            log["q"][k] = q
            log["v"][k] = v
            log["tau"][k] = tau
            log["tau_ext"][k] = J6[0] * fx + J6[1] * fy
            log["x"][k] = pose
            log["xd"][k] = inp.xd
            log["force"][k] = inp.force
            f_n_log[k] = fn
            done = k + 1
            for key, val in controller.signals.items():
                arr = sig_log.get(key)
                if arr is None:
                    arr = sig_log[key] = np.zeros((n, *np.shape(val)))
                arr[k] = val
            if cfg.integrator == "rk4":
                a1 = accel(q, v, tau)
                a2 = accel(q + 0.5 * h * v, v + 0.5 * h * a1, tau)
                v2 = v + 0.5 * h * a1
                a3 = accel(q + 0.5 * h * v2, v + 0.5 * h * a2, tau)
                v3 = v + 0.5 * h * a2
                a4 = accel(q + h * v3, v + h * a3, tau)
                v4 = v + h * a3
                q = q + (h / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4)
                v = v + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            else:
                v = v + h * accel(q, v, tau)
                q = q + h * v
            sq = float(np.sum(q)) + float(np.sum(v))
            if sq - sq != 0.0:
                raise DivergenceError(float(ref.t[k]) + h, k + 1, "non-finite joint state")
            vmax = float(np.max(np.abs(v)))
            if vmax > cfg.max_speed:
                raise DivergenceError(float(ref.t[k]) + h, k + 1,
                                      f"joint speed {vmax:.3g} rad/s above max_speed "
                                      f"{cfg.max_speed:g} (controller {ctrl_name!r})")
            if progress is not None and k % 1000 == 0:
                progress(k, n)
    except DivergenceError as err:
        err.result = _result(ref, log, f_n_log, sig_log, done, str(err),
                             time.perf_counter() - start)
        raise
    return _result(ref, log, f_n_log, sig_log, n, "completed", time.perf_counter() - start)


def _result(ref: Reference, log: dict[str, np.ndarray], f_n: np.ndarray,
            sig: dict[str, np.ndarray], n: int, status: str, wall: float) -> SimResult:
    cut: dict[str, Any] = {key: arr[:n] for key, arr in log.items()}
    return SimResult(reference=ref.truncated(n), t=ref.t[:n].copy(), f_n=f_n[:n],
                     signals={key: arr[:n] for key, arr in sig.items()}, status=status,
                     wall_seconds=wall, **cut)
