"""A user's PD controller, written outside the planar_ctrl package.

``bench/bench_sim.py`` loads it as a user would, ``--controller user_pd:UserPD``
(with this folder importable), and runs the very same class inside its MuJoCo
loop, so the two engines are timed with one controller.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planar_ctrl import ArmModel, ControlInput, Controller

__all__ = ["UserPD", "UserPDConfig"]


@dataclass(frozen=True)
class UserPDConfig:
    """The paper's joint gains.

    Attributes:
        kp: Proportional gains [N m/rad].
        kd: Derivative gains [N m s/rad].
    """

    kp: tuple[float, ...] = (31.0, 45.0, 15.0)
    kd: tuple[float, ...] = (60.0, 80.0, 25.0)


class UserPD(Controller):
    """``tau = K_P (q_ref - q) + K_D (v_ref - v)``, in plain numpy."""

    name = "user-pd"
    Config = UserPDConfig
    config: UserPDConfig

    def reset(self, arm: ArmModel, dt: float) -> None:
        super().reset(arm, dt)
        self.kp = np.array(self.config.kp)  # (nv,)
        self.kd = np.array(self.config.kd)  # (nv,)

    def compute(self, inp: ControlInput) -> np.ndarray:
        return self.kp * (inp.q_ref - inp.q) + self.kd * (inp.v_ref - inp.v)
