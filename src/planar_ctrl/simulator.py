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

import numpy as np
import pinocchio as pin

from .controllers.base import ControlInput, Controller
from .environments.base import Environment
from .errors import ConfigError, DivergenceError, PlanarCtrlError
from .model import ArmModel

__all__ = ["BACKENDS", "INTEGRATORS", "Reference", "SimConfig", "SimResult", "build_result",
           "simulate"]

INTEGRATORS: tuple[str, ...] = ("rk4", "euler")
#: ``auto``: the compiled loop where it runs this controller and environment, else Python.
BACKENDS: tuple[str, ...] = ("auto", "python", "native")


@dataclass(frozen=True)
class SimConfig:
    """Simulator settings.

    Attributes:
        dt: Fixed step [s] (the paper: 1 ms).
        integrator: ``"rk4"`` (classic 4-stage) or ``"euler"`` (semi-implicit:
            ``v += dt a(q, v)`` then ``q += dt v``).
        saturate: Clip the controller's torque to the URDF effort limits.
        max_speed: Divergence bound on any joint speed [rad/s].
        backend: ``"python"`` (this module's loop, any controller), ``"native"``
            (:mod:`planar_ctrl.native`: the same loop compiled, for the paper's
            controllers on the wall, bore or free space) or ``"auto"`` (native
            when it is built and supports the run, else Python).
    """

    dt: float = 1e-3
    integrator: str = "rk4"
    saturate: bool = False
    max_speed: float = 200.0
    backend: str = "auto"

    def __post_init__(self) -> None:
        if not (isinstance(self.dt, (int, float)) and math.isfinite(self.dt) and self.dt > 0):
            raise ConfigError("dt", self.dt, "a finite step > 0 [s]")
        if self.integrator not in INTEGRATORS:
            raise ConfigError("integrator", self.integrator, f"one of {list(INTEGRATORS)}")
        if not (math.isfinite(self.max_speed) and self.max_speed > 0):
            raise ConfigError("max_speed", self.max_speed, "a finite speed > 0 [rad/s]")
        if self.backend not in BACKENDS:
            raise ConfigError("backend", self.backend, f"one of {list(BACKENDS)}")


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
        backend: Which loop ran: ``"python"`` or ``"native"``.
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
    backend: str = "python"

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
    if cfg.backend != "python":
        from . import native  # imported here: native.loop imports this module
        from .native.spec import unsupported_reason

        if cfg.backend == "native" or (native.available()
                                       and unsupported_reason(arm, controller, env) is None):
            from .native.loop import simulate_native

            return simulate_native(arm, controller, env, ref, cfg, q0=q0, v0=v0,
                                   progress=progress)
    model, data, tip = arm.model, arm.data, arm.tip_id
    n = int(ref.t.shape[0])
    nv = arm.nv
    h = cfg.dt
    q = np.array(ref.q[0] if q0 is None else q0, dtype=float)
    v = np.zeros(nv) if v0 is None else np.array(v0, dtype=float)
    L_q, L_v, L_tau, L_ext = (np.zeros((n, nv)) for _ in range(4))
    L_x, L_xd, L_f = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 2))
    L_fn = np.zeros(n)
    sig_log: dict[str, np.ndarray] = {}
    sig_pairs: list[tuple[np.ndarray, str]] = []
    ctrl_name = controller.name
    controller.reset(arm, dt=h)
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    jac = pin.computeFrameJacobian
    aba = pin.aba
    env_force = env.force
    env_normal = env.normal
    lim = arm.effort_limits if cfg.saturate else None
    vmax2 = cfg.max_speed**2
    rk4 = cfg.integrator == "rk4"
    hh, h6 = 0.5 * h, h / 6.0
    atan2 = math.atan2
    t_ref, qr, vr, ar = ref.t.tolist(), ref.q, ref.v, ref.a
    xr, xdr, xddr, fnr = ref.x, ref.xd, ref.xdd, ref.f_n.tolist()

    oMf_all = data.oMf  # Pinocchio's vector, bound once: indexing it is cheaper

    def accel(qs: np.ndarray, vs: np.ndarray, tau: np.ndarray) -> np.ndarray:
        # Contact is part of the plant, so it is re-evaluated at every stage.
        J6 = jac(model, data, qs, tip, lwa)
        px, py, _ = oMf_all[tip].translation.tolist()  # floats: cheaper than numpy scalars
        fx, fy, _ = env_force(px, py)
        if fx != 0.0 or fy != 0.0:
            tau = tau + fx * J6[0] + fy * J6[1]
        return aba(model, data, qs, vs, tau)

    Jp = np.zeros((3, nv))  # planar rows (vx, vy, wz), refilled in place every step
    inp = ControlInput(0, 0.0, q, v, qr[0], vr[0], ar[0], np.zeros(3), np.zeros(3),
                       xr[0], xdr[0], xddr[0], Jp, np.zeros(2), 0.0, 0.0, np.zeros(2))
    start = time.perf_counter()
    done = 0  # rows fully logged
    try:
        for k in range(n):
            J6 = jac(model, data, q, tip, lwa)
            oMf = oMf_all[tip]
            px, py, _ = oMf.translation.tolist()
            R = oMf.rotation
            Jp[0:2] = J6[0:2]
            Jp[2] = J6[5]
            r = R[:2, 0].tolist()
            pose = np.array((px, py, atan2(r[1], r[0])))
            fx, fy, fn = env_force(px, py)
            force = np.array((fx, fy))
            inp.k, inp.t, inp.q, inp.v = k, t_ref[k], q, v
            inp.q_ref, inp.v_ref, inp.a_ref = qr[k], vr[k], ar[k]
            inp.x, inp.xd = pose, Jp @ v
            inp.x_ref, inp.xd_ref, inp.xdd_ref = xr[k], xdr[k], xddr[k]
            inp.force, inp.f_n, inp.f_n_ref = force, fn, fnr[k]
            inp.normal = np.array(env_normal(px, py))
            try:
                tau = controller.compute(inp)
            except (PlanarCtrlError, ArithmeticError) as err:
                # A learning law that blew up or NaN fed to the fuzzy engine is a
                # divergence of this run, not bad input: keep the rows so far.
                raise DivergenceError(t_ref[k], k, f"controller {ctrl_name!r}: {err}") from err
            s = float(tau @ tau)
            if s - s != 0.0:  # NaN or inf anywhere in tau
                raise DivergenceError(t_ref[k], k,
                                      f"controller {ctrl_name!r} returned tau={tau.tolist()}")
            if lim is not None:
                tau = np.clip(tau, -lim, lim)
            L_q[k] = q
            L_v[k] = v
            L_tau[k] = tau
            L_x[k] = pose
            L_xd[k] = inp.xd
            if fn != 0.0:
                L_ext[k] = J6[0] * fx + J6[1] * fy
                L_f[k] = force
                L_fn[k] = fn
            if not sig_pairs:
                for key, val in controller.signals.items():
                    sig_log[key] = np.zeros((n, *np.shape(val)))
                    sig_pairs.append((sig_log[key], key))
            sig = controller.signals
            for arr, key in sig_pairs:
                arr[k] = sig[key]
            done = k + 1
            if rk4:
                a1 = accel(q, v, tau)
                v2 = v + hh * a1
                a2 = accel(q + hh * v, v2, tau)
                v3 = v + hh * a2
                a3 = accel(q + hh * v2, v3, tau)
                v4 = v + h * a3
                a4 = accel(q + h * v3, v4, tau)
                q = q + h6 * (v + 2.0 * (v2 + v3) + v4)
                v = v + h6 * (a1 + 2.0 * (a2 + a3) + a4)
            else:
                v = v + h * accel(q, v, tau)
                q = q + h * v
            sv, sq = float(v @ v), float(q @ q)
            if not (sv < vmax2 and sq - sq == 0.0):  # catches NaN/inf and the speed bound
                if (sv + sq) - (sv + sq) != 0.0:
                    raise DivergenceError(t_ref[k] + h, k + 1, "non-finite joint state")
                vmax = float(np.max(np.abs(v)))
                if vmax > cfg.max_speed:
                    raise DivergenceError(t_ref[k] + h, k + 1,
                                          f"joint speed {vmax:.3g} rad/s above max_speed "
                                          f"{cfg.max_speed:g} (controller {ctrl_name!r})")
            if progress is not None and k % 1000 == 0:
                progress(k, n)
    except DivergenceError as err:
        err.result = build_result(ref, L_q, L_v, L_tau, L_ext, L_x, L_xd, L_f, L_fn, sig_log, done,
                             str(err), time.perf_counter() - start)
        raise
    return build_result(ref, L_q, L_v, L_tau, L_ext, L_x, L_xd, L_f, L_fn, sig_log, n, "completed",
                   time.perf_counter() - start)


def build_result(ref: Reference, q: np.ndarray, v: np.ndarray, tau: np.ndarray, ext: np.ndarray,
                 x: np.ndarray, xd: np.ndarray, f: np.ndarray, fn: np.ndarray,
                 sig: dict[str, np.ndarray], n: int, status: str, wall: float, *,
                 backend: str = "python") -> SimResult:
    """A :class:`SimResult` of the first ``n`` logged rows (shared by both backends)."""
    return SimResult(reference=ref.truncated(n), t=ref.t[:n].copy(), q=q[:n], v=v[:n],
                     tau=tau[:n], tau_ext=ext[:n], x=x[:n], xd=xd[:n], force=f[:n], f_n=fn[:n],
                     signals={key: arr[:n] for key, arr in sig.items()}, status=status,
                     wall_seconds=wall, backend=backend)
