"""Computed-torque (inverse-dynamics) joint tracking, a pure motion baseline."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..arm.model import ArmModel
from ._params import check_gains, gain_vector
from .base import ControlInput, Controller
from .declare import JOINTS, PerJoint, Signal
from .kernel import KernelSpec, kernel_applies

if TYPE_CHECKING:
    from ._gain_rules import GainContext

__all__ = ["ComputedTorque", "ComputedTorqueConfig"]


@dataclass(frozen=True)
class ComputedTorqueConfig:
    """Outer-loop gains of the linearised error dynamics ``ë + K_D ė + K_P e = 0``.

    The defaults place every joint at ωn = 20 rad/s, ζ = 1 (K_P = ωn², K_D = 2ζωn).
    Because the inner loop cancels M(q), these are accelerations per unit error,
    independent of the (light) last link: ωn·dt = 0.02 at dt = 1 ms, far inside
    the zero-order-hold stability region, and dt·K_D = 0.04 << 2.

    Attributes:
        kp: Position gains [1/s^2], one per joint (or one for all).
        kd: Velocity gains [1/s], one per joint (or one for all).
        compensate_contact: Add ``-J^T f`` (f: measured force on the tip) so the
            contact force does not disturb tracking.  Off by default: the baseline
            is then a pure motion controller that treats contact as an unmodelled
            disturbance.  On, the wall force follows from position tracking alone,
            since the reference lies ``F^d / k_e`` inside the surface.
    """

    kp: PerJoint = (400.0, 400.0, 400.0)
    kd: PerJoint = (40.0, 40.0, 40.0)
    compensate_contact: bool = False

    def __post_init__(self) -> None:
        check_gains("kp", self.kp)
        check_gains("kd", self.kd)


class ComputedTorque(Controller):
    """``tau = M(q) (a_ref + K_P e + K_D ė) + h(q, v)`` with ``e = q_ref - q``, via RNEA.

    Signals: ``e`` joint error [rad] (nv,), ``a_des`` commanded acceleration
    [rad/s^2] (nv,), ``tau_f`` the contact-compensation torque [N m] (nv,) (zero
    unless ``compensate_contact``).
    """

    name = "computed-torque"
    Config = ComputedTorqueConfig
    SIGNALS = (Signal("e", JOINTS), Signal("a_des", JOINTS), Signal("tau_f", JOINTS))
    config: ComputedTorqueConfig

    @classmethod
    def auto_gains(cls, ctx: GainContext, *, alone: bool = True) -> dict[str, Any]:
        # Accelerations (the inner loop cancels M) fit any arm: the same on every joint.
        return {"kp": (400.0,), "kd": (40.0,)}

    def reset(self, arm: ArmModel, dt: float) -> None:
        super().reset(arm, dt)
        self._kp = gain_vector(self.name, "kp", self.config.kp, arm.nv)  # (nv,)
        self._kd = gain_vector(self.name, "kd", self.config.kd, arm.nv)  # (nv,)
        self._zero = np.zeros(arm.nv)  # (nv,)

    def compute(self, inp: ControlInput) -> np.ndarray:
        assert self.arm is not None  # set by reset(); not user input
        e = inp.q_ref - inp.q  # (nv,)
        a_des = inp.a_ref + self._kp * e + self._kd * (inp.v_ref - inp.v)  # (nv,)
        # RNEA with the desired acceleration is M a_des + h in one pass.
        tau = np.array(pin.rnea(self.arm.model, self.arm.data, inp.q, inp.v, a_des))  # (nv,)
        if self.config.compensate_contact:
            tau_f = -(inp.J[:2].T @ inp.force)  # (nv,) supplies the force the tip exerts
            tau += tau_f
        else:
            tau_f = self._zero
        self.emit(e, a_des, tau_f)
        return tau

    def native_kernel(self) -> KernelSpec | None:
        if not kernel_applies(self, ComputedTorque) or self.arm is None:
            return None
        return self.kernel_spec(ComputedTorque, {
            "kp": self._kp, "kd": self._kd,
            "compensate_contact": self.config.compensate_contact})
