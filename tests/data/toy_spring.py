"""A toy built-in-style controller: the whole Python side of a new kernel controller.

Its C++ twin is ``src/planar_ctrl/native/src/kernels/toy_spring.cpp``; together they are
everything ``tests/test_toy_kernel.py`` needs: no list, registry or table elsewhere
names it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planar_ctrl.arm.model import ArmModel
from planar_ctrl.controllers._params import check_gains, gain_vector
from planar_ctrl.controllers.base import ControlInput, Controller
from planar_ctrl.controllers.declare import JOINTS, PerJoint, Signal
from planar_ctrl.controllers.kernel import KernelSpec, kernel_applies

__all__ = ["ToySpring", "ToySpringConfig"]


@dataclass(frozen=True)
class ToySpringConfig:
    """Attributes: k: joint stiffness [N m/rad], one per joint or one for all."""

    k: PerJoint = (20.0,)

    def __post_init__(self) -> None:
        check_gains("k", self.k)


class ToySpring(Controller):
    """``tau = K (q_ref - q)``; signals ``e`` (nv,) and their sum ``e_sum``."""

    name = "test-toy-spring"
    Config = ToySpringConfig
    SIGNALS = (Signal("e", JOINTS), Signal("e_sum"))
    config: ToySpringConfig

    def reset(self, arm: ArmModel, dt: float) -> None:
        super().reset(arm, dt)
        self._k = gain_vector(self.name, "k", self.config.k, arm.nv)

    def compute(self, inp: ControlInput) -> np.ndarray:
        e = inp.q_ref - inp.q
        self.emit(e, sum(e.tolist()))  # a plain sum, as the twin's loop
        return self._k * e

    def native_kernel(self) -> KernelSpec | None:
        if not kernel_applies(self, ToySpring):
            return None
        return self.kernel_spec(ToySpring, {"k": self._k})
