"""Joint-space PD and PD with gravity compensation (baselines)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..arm.model import ArmModel
from ._gain_rules import joint_pid
from ._params import check_gains, gain_vector
from .base import ControlInput, Controller
from .declare import PerJoint
from .kernel import KernelSpec, kernel_applies

if TYPE_CHECKING:
    from ._gain_rules import GainContext

__all__ = ["PD", "PDConfig", "PDGravity"]


@dataclass(frozen=True)
class PDConfig:
    """Joint PD gains; defaults are the paper's K_P and K_D (section 4).

    Attributes:
        kp: Proportional gains [N m/rad], one per joint.
        kd: Derivative gains [N m s/rad], one per joint.
    """

    kp: PerJoint = (31.0, 45.0, 15.0)
    kd: PerJoint = (60.0, 80.0, 25.0)

    def __post_init__(self) -> None:
        check_gains("kp", self.kp)
        check_gains("kd", self.kd)


class PD(Controller):
    """``tau = K_P (q_ref - q) + K_D (v_ref - v)``."""

    name = "pd"
    Config = PDConfig
    config: PDConfig

    @classmethod
    def auto_gains(cls, ctx: GainContext, *, alone: bool = True) -> dict[str, Any]:
        pid = joint_pid(ctx)
        return {"kp": pid["kp"], "kd": pid["kd"]}

    @classmethod
    def damping(cls) -> tuple[str, str | None] | None:
        return "kd", None

    def reset(self, arm: ArmModel, dt: float) -> None:
        super().reset(arm, dt)
        self._kp = gain_vector(self.name, "kp", self.config.kp, arm.nv)
        self._kd = gain_vector(self.name, "kd", self.config.kd, arm.nv)

    def compute(self, inp: ControlInput) -> np.ndarray:
        return self._kp * (inp.q_ref - inp.q) + self._kd * (inp.v_ref - inp.v)

    def native_kernel(self) -> KernelSpec | None:
        if not kernel_applies(self, PD):
            return None
        return self.kernel_spec(PD, {"kp": self._kp, "kd": self._kd})


class PDGravity(PD):
    """PD plus Pinocchio's gravity torque G(q)."""

    name = "pd-gravity"

    def compute(self, inp: ControlInput) -> np.ndarray:
        assert self.arm is not None  # set by reset(); not user input
        g = pin.computeGeneralizedGravity(self.arm.model, self.arm.data, inp.q)
        return self._kp * (inp.q_ref - inp.q) + self._kd * (inp.v_ref - inp.v) + g

    def native_kernel(self) -> KernelSpec | None:
        if not kernel_applies(self, PDGravity):
            return None
        return self.kernel_spec(PDGravity, {"kp": self._kp, "kd": self._kd})
