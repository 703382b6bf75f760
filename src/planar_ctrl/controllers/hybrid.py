"""Raibert–Craig hybrid position/force control with a selection matrix (a baseline).

The task frame has axes (normal n, tangent t, phi), n being the direction in
which the tip pushes on the surface (``ControlInput.normal``) and
``t = (-n_y, n_x)``.  A selection ``S = diag(s, 0, 0)`` picks the
force-controlled axis:

* along n (when ``s = 1``): ``F_cmd = F^d + k_fp e_f + k_fi ∫e_f`` with
  ``e_f = F^d - f``, plus an active damping ``-d_n (n · (xd - xd_ref))``;
* along t and phi (and along n when ``s = 0``): a Cartesian PD on the pose error.

The task-frame wrench is rotated to the world, mapped by J^T, and G(q) added.

Switching rule: ``s = 1`` exactly while the desired force F^d > 0, i.e. while
the reference lies inside the surface (the contact phase); during the
approach, F^d = 0 and every axis is position controlled.  The rule reads the
reference, not the measured force, so a tip that loses contact keeps pushing
towards the surface, and chatter at first touch cannot toggle the mode.  The
integrator is cleared whenever ``s = 0`` and clamped (anti-windup) to
``|k_fi ∫e_f| <= f_int_max``: while F^d > 0 but the tip has not touched yet,
e_f = F^d and the integral would otherwise wind up during the approach gap.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..arm.model import ArmModel
from ._gain_rules import force_loop, task_space
from ._params import check_scalar
from .base import ControlInput, Controller
from .declare import JOINTS, Signal
from .impedance import cartesian_error, check_planar_gains
from .kernel import KernelSpec, kernel_applies

if TYPE_CHECKING:
    from ._gain_rules import GainContext

__all__ = ["Hybrid", "HybridConfig"]


@dataclass(frozen=True)
class HybridConfig:
    """Position gains in the task frame and the normal force loop.

    Position defaults (2.5 kN/m, 150 N s/m along n and t; 100 N m/rad, 5 N m s/rad
    in phi) are near critical damping for the operational-space inertia along
    the paper's paths (Λ ≈ 1.5-2.7 kg in x, y; ≈ 0.08 kg m^2 in phi): a stiffer
    tracker than the impedance baseline since no contact is expected on these
    axes.  The largest eigenvalue of dt·Λ⁻¹·D is ≈ 0.7 at dt = 1 ms along the
    paper's paths (limit 2).

    Force-loop defaults: along n the plant is the tip's inertia m ≈ 2.3 kg on
    the surface spring k_e = 1 kN/m, giving the characteristic polynomial
    ``m s^3 + d_n s^2 + k_e (1 + k_fp) s + k_e k_fi`` (stable if
    ``k_fi < d_n (1 + k_fp) / m``: here 8 < 52).  With d_n = 80 N s/m,
    k_fp = 0.5, k_fi = 8 1/s the poles are about -7.9 and -13.4 ± 16.1j [1/s]
    (ζ ≈ 0.64 on the oscillatory pair).

    Attributes:
        kp: Position stiffness along (n, t, phi) [N/m, N/m, N m/rad].
        kd: Position damping along (n, t, phi) [N s/m, N s/m, N m s/rad].
        k_fp: Proportional force gain [-].
        k_fi: Integral force gain [1/s].
        d_n: Damping along n while force controlled [N s/m]; without it the tip
            would oscillate on the surface spring.
        f_int_max: Clamp on the integral term |k_fi ∫e_f| [N].
    """

    kp: tuple[float, ...] = (2500.0, 2500.0, 100.0)
    kd: tuple[float, ...] = (150.0, 150.0, 5.0)
    k_fp: float = 0.5
    k_fi: float = 8.0
    d_n: float = 80.0
    f_int_max: float = 20.0

    def __post_init__(self) -> None:
        check_planar_gains("kp", self.kp)
        check_planar_gains("kd", self.kd)
        for key in ("k_fp", "k_fi", "d_n", "f_int_max"):
            check_scalar(key, getattr(self, key))


class Hybrid(Controller):
    """Hybrid position/force control: PI force along the normal, PD elsewhere, + G(q).

    Signals: ``e_x`` pose error (3,), ``S`` selection (force-controlled axes,
    1/0) along (n, t, phi) (3,), ``e_f`` force error F^d - f [N], ``e_f_int``
    ∫e_f [N s], ``F_cmd`` normal force command [N], ``F_damp`` normal damping
    force [N], ``tau_f`` joint torque of the force-controlled axis [N m] (nv,),
    ``tau_p`` joint torque of the position-controlled axes [N m] (nv,).
    """

    TRACKS_JOINTS = False  # it acts on the tip pose and the normal force, not on q
    name = "hybrid"
    Config = HybridConfig
    SIGNALS = (Signal("e_x", 3), Signal("S", 3), Signal("e_f"), Signal("e_f_int"),
               Signal("F_cmd"), Signal("F_damp"), Signal("tau_f", JOINTS),
               Signal("tau_p", JOINTS))
    config: HybridConfig

    @classmethod
    def auto_gains(cls, ctx: GainContext, *, alone: bool = True) -> dict[str, Any]:
        out, m_n = task_space(ctx, "kp", "kd")
        return {**out, **force_loop(ctx, m_n)}

    def reset(self, arm: ArmModel, dt: float) -> None:
        super().reset(arm, dt)
        self._kp = np.asarray(self.config.kp, dtype=float)  # (3,)
        self._kd = np.asarray(self.config.kd, dtype=float)  # (3,)
        self._int = 0.0  # ∫e_f [N s]
        k_fi = self.config.k_fi
        self._int_max = self.config.f_int_max / k_fi if k_fi > 0 else 0.0  # [N s]

    def compute(self, inp: ControlInput) -> np.ndarray:
        assert self.arm is not None  # set by reset(); not user input
        c = self.config
        n = inp.normal  # (2,)
        R = np.array(((n[0], -n[1]), (n[1], n[0])))  # columns n, t: task -> world
        e_x = cartesian_error(inp.x_ref, inp.x)  # (3,) world
        de_x = inp.xd_ref - inp.xd  # (3,) world
        e_task = np.array((*(R.T @ e_x[:2]), e_x[2]))  # (3,) along n, t, phi
        de_task = np.array((*(R.T @ de_x[:2]), de_x[2]))  # (3,)
        w_pos = self._kp * e_task + self._kd * de_task  # (3,) task-frame wrench
        e_f = inp.f_n_ref - inp.f_n
        force_mode = inp.f_n_ref > 0.0
        if force_mode:
            self._int = float(np.clip(self._int + e_f * self.dt, -self._int_max, self._int_max))
            f_cmd = inp.f_n_ref + c.k_fp * e_f + c.k_fi * self._int
            f_damp = c.d_n * float(de_task[0])
            w_pos[0] = 0.0  # S removes the normal axis from position control
        else:
            self._int = 0.0
            f_cmd = f_damp = 0.0
        J = inp.J  # (3, nv)
        tau_f = J[:2].T @ ((f_cmd + f_damp) * n)  # (nv,)
        w_world = np.array((*(R @ w_pos[:2]), w_pos[2]))  # (3,)
        tau_p = J.T @ w_world  # (nv,)
        g = pin.computeGeneralizedGravity(self.arm.model, self.arm.data, inp.q)  # (nv,)
        self.emit(e_x, np.array((float(force_mode), 0.0, 0.0)), e_f, self._int, f_cmd, f_damp,
                  tau_f, tau_p)
        return tau_f + tau_p + g

    def native_kernel(self) -> KernelSpec | None:
        if not kernel_applies(self, Hybrid) or self.arm is None:
            return None
        c = self.config
        return self.kernel_spec(Hybrid, {
            "kp": self._kp, "kd": self._kd, "k_fp": c.k_fp, "k_fi": c.k_fi, "d_n": c.d_n,
            "int_max": self._int_max, "dt": self.dt})
