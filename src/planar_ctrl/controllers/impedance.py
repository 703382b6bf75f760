"""Hogan's Cartesian impedance control with gravity compensation (a baseline).

The tip behaves as a spring-damper about the reference pose; contact force is
not controlled but follows from the spring and the surface stiffness.  On the
wall, with the reference ``d_r = F^d / k_e`` (10 mm) inside the surface and the
Cartesian stiffness K_x along the normal, the static balance
``K_x (d_r - d) = k_e d`` gives the penetration ``d = K_x d_r / (K_x + k_e)``
and the force ``f = K_x k_e / (K_x + k_e) d_r``: 5 N for K_x = k_e = 1 kN/m,
half of F^d.  Feeding the desired force forward (``force_feedforward``) adds
``F^d`` along the normal, and the balance becomes ``K_x (d_r - d) + k_e d_r =
k_e d``, i.e. ``d = d_r`` and ``f = F^d`` exactly, whatever K_x.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..arm.model import ArmModel
from ..errors import ConfigError
from ._gain_rules import task_space
from .base import ControlInput, Controller
from .declare import JOINTS, Signal
from .kernel import KernelSpec, kernel_applies

if TYPE_CHECKING:
    from ._gain_rules import GainContext

__all__ = ["Impedance", "ImpedanceConfig", "cartesian_error", "check_planar_gains"]


def check_planar_gains(key: str, values: Sequence[float]) -> None:
    """Raise :class:`ConfigError` unless ``values`` holds three finite gains >= 0."""
    allowed = "three finite gains >= 0 (x, y, phi)"
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as err:
        raise ConfigError(key, values, allowed) from err
    if arr.shape != (3,) or not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ConfigError(key, values, allowed)


def cartesian_error(x_ref: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Pose error ``x_ref - x`` (3,) with the angle wrapped to (-pi, pi] [m, m, rad]."""
    e = x_ref - x  # (3,)
    # An unwrapped phi error would make the spring wind the last link a full turn.
    e[2] = math.remainder(float(e[2]), 2.0 * math.pi)
    return e


@dataclass(frozen=True)
class ImpedanceConfig:
    """Cartesian stiffness and damping over the planar rows (x, y, phi).

    Defaults: K_x = 1 kN/m in x and y, equal to the wall's k_e (force 5 N on
    the wall without feed-forward, see the module docstring), and 50 N m/rad in
    phi.  D_x is near critical for the tip's operational-space inertia along
    the paper's paths (Λ_xx ≈ 2.0-2.7 kg, Λ_yy ≈ 1.5-3 kg, Λ_φφ ≈ 0.08 kg m^2):
    2·sqrt(K Λ) ≈ 90-110 N s/m and 4 N m s/rad.  The sampled loop keeps a
    factor 4 of margin: the largest eigenvalue of dt·Λ⁻¹·D_x (that of
    dt·M⁻¹·J^T D_x J) is ≈ 0.5 at dt = 1 ms along the wall and circle paths
    (limit 2).  The light last link sets it (Λ⁻¹ reaches ~63 in phi), so the
    phi damping is the one to watch: 40 N m s/rad diverges within 0.1 s.

    Attributes:
        stiffness: K_x diagonal [N/m, N/m, N m/rad].
        damping: D_x diagonal [N s/m, N s/m, N m s/rad].
        force_feedforward: Add the desired force F^d along the contact normal
            (zero while F^d = 0, i.e. out of the contact phase).
    """

    stiffness: tuple[float, ...] = (1000.0, 1000.0, 50.0)
    damping: tuple[float, ...] = (100.0, 100.0, 4.0)
    force_feedforward: bool = False

    def __post_init__(self) -> None:
        check_planar_gains("stiffness", self.stiffness)
        check_planar_gains("damping", self.damping)


class Impedance(Controller):
    """``tau = J^T (K_x e_x + D_x (xd_ref - xd) + F^d n) + G(q)``, ``e_x = x_ref - x``.

    The ``F^d n`` term is present only with ``force_feedforward``.

    Signals: ``e_x`` pose error (3,), ``F_imp`` commanded wrench (Fx, Fy [N],
    Mz [N m]) (3,), ``F_n`` its component along the normal [N], ``e_f`` force
    error F^d - f [N], ``tau_f`` the joint torque of the normal component of the
    wrench [N m] (nv,): the part that presses on the surface.
    """

    TRACKS_JOINTS = False  # it acts on the tip pose (x, y, phi), not on q
    name = "impedance"
    Config = ImpedanceConfig
    SIGNALS = (Signal("e_x", 3), Signal("F_imp", 3), Signal("F_n"), Signal("e_f"),
               Signal("tau_f", JOINTS))
    config: ImpedanceConfig

    @classmethod
    def auto_gains(cls, ctx: GainContext, *, alone: bool = True) -> dict[str, Any]:
        return task_space(ctx, "stiffness", "damping")[0]

    def reset(self, arm: ArmModel, dt: float) -> None:
        super().reset(arm, dt)
        self._k = np.asarray(self.config.stiffness, dtype=float)  # (3,)
        self._d = np.asarray(self.config.damping, dtype=float)  # (3,)

    def compute(self, inp: ControlInput) -> np.ndarray:
        assert self.arm is not None  # set by reset(); not user input
        e_x = cartesian_error(inp.x_ref, inp.x)  # (3,)
        w = self._k * e_x + self._d * (inp.xd_ref - inp.xd)  # (3,)
        n = inp.normal  # (2,)
        if self.config.force_feedforward:
            w[:2] += inp.f_n_ref * n
        f_n = float(n @ w[:2])
        J = inp.J  # (3, nv)
        tau_f = J[:2].T @ (f_n * n)  # (nv,)
        g = pin.computeGeneralizedGravity(self.arm.model, self.arm.data, inp.q)  # (nv,)
        tau = J.T @ w + g  # (nv,)
        self.emit(e_x, w, f_n, inp.f_n_ref - inp.f_n, tau_f)
        return tau

    def native_kernel(self) -> KernelSpec | None:
        if not kernel_applies(self, Impedance) or self.arm is None:
            return None
        return self.kernel_spec(Impedance, {
            "stiffness": self._k, "damping": self._d,
            "force_feedforward": self.config.force_feedforward})
