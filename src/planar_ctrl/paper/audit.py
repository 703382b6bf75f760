"""Checks of the paper's hand-derived formulas against Pinocchio.

* :func:`jacobian_check`: eq. 7's printed J^T and a corrected closed form
  against Pinocchio's tip Jacobian at random configurations.
* :func:`sampled_damping_margin`: how much of the sampled-data stability
  margin the paper's K_D leaves at a step dt, on a given arm.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..arm.kinematics import jacobian_transpose_corrected, jacobian_transpose_printed
from ..arm.model import ArmModel
from ..errors import ConfigError

__all__ = ["DampingMargin", "JacobianCheck", "jacobian_check", "sampled_damping_margin"]


@dataclass(frozen=True)
class JacobianCheck:
    """Result of :func:`jacobian_check`; matrices are (3, 2), rows joints, columns (Fx, Fy).

    Attributes:
        samples: Number of configurations.
        seed: Random seed used.
        lengths: Link lengths read from the model [m].
        printed_max_abs_error: Max |printed - Pinocchio| per entry.
        corrected_max_abs_error: Max |corrected - Pinocchio| per entry.
        printed_agrees: Entries where the printed form agrees within ``tol``.
        tol: Agreement tolerance.
    """

    samples: int
    seed: int
    lengths: tuple[float, ...]
    printed_max_abs_error: np.ndarray
    corrected_max_abs_error: np.ndarray
    printed_agrees: np.ndarray
    tol: float

    def to_json(self) -> dict[str, object]:
        """JSON-ready dict (the ``jacobian-check --json`` output)."""
        return {
            "samples": self.samples,
            "seed": self.seed,
            "lengths": list(self.lengths),
            "printed_max_abs_error": self.printed_max_abs_error.tolist(),
            "corrected_max_abs_error": self.corrected_max_abs_error.tolist(),
            "printed_agrees": self.printed_agrees.tolist(),
            "corrected_agrees": (self.corrected_max_abs_error <= self.tol).tolist(),
            "tol": self.tol,
        }


def jacobian_check(arm: ArmModel, samples: int = 1000, seed: int = 0,
                   tol: float = 1e-9) -> JacobianCheck:
    """Compare eq. 7 (printed and corrected) with Pinocchio's J^T at random q.

    Configurations are uniform in [-pi, pi]^3.  The closed forms assume zero
    URDF offsets (links along each joint frame's x), which holds for the
    bundled arm; on other arms the corrected form's error shows the offsets.

    Raises:
        ConfigError: ``samples`` < 1 or the arm is not 3R.
    """
    if not isinstance(samples, int) or samples < 1:
        raise ConfigError("samples", samples, "an integer >= 1")
    if arm.nq != 3:
        raise ConfigError("arm.nq", arm.nq, "3 (eq. 7 is the 3R Jacobian)")
    rng = np.random.default_rng(seed)
    a1, a2, a3 = arm.geometry.lengths
    printed = np.zeros((3, 2))
    corrected = np.zeros((3, 2))
    for q in rng.uniform(-np.pi, np.pi, size=(samples, 3)):
        ref = arm.tip_jacobian(q)[:2].T  # (3, 2)
        printed = np.maximum(printed, np.abs(jacobian_transpose_printed(q, a1, a2, a3) - ref))
        corrected = np.maximum(corrected,
                               np.abs(jacobian_transpose_corrected(q, a1, a2, a3) - ref))
    return JacobianCheck(samples, seed, (a1, a2, a3), printed, corrected, printed <= tol, tol)


@dataclass(frozen=True)
class DampingMargin:
    """Sampled-data margin of a joint-space derivative gain.

    With the torque held over a step, pure velocity feedback ``tau = -K_D v``
    on ``M vdot = tau`` maps ``v_{k+1} = (I - dt M^-1 K_D) v_k`` to first order;
    it is stable only if every eigenvalue of ``dt M^-1 K_D`` is below 2.

    Attributes:
        max_eigenvalue: Largest eigenvalue of dt M^-1 K_D over the samples [-].
        worst_q: Configuration where it occurs [rad].
        max_gain_multiplier: 2 / max_eigenvalue: the largest common scale of
            K_D the sampled loop survives [-].
        per_joint_multiplier: For each joint alone, the largest scale of its
            own K_D entry (the others kept) that keeps max eigenvalue < 2 [-].
    """

    max_eigenvalue: float
    worst_q: np.ndarray
    max_gain_multiplier: float
    per_joint_multiplier: np.ndarray


def _max_eig(Minv: np.ndarray, kd: np.ndarray, dt: float) -> float:
    return float(np.max(np.linalg.eigvals(dt * Minv @ np.diag(kd)).real))


def sampled_damping_margin(arm: ArmModel, kd: Sequence[float], dt: float,
                           configurations: np.ndarray) -> DampingMargin:
    """Evaluate :class:`DampingMargin` of ``kd`` [N m s/rad] at step ``dt`` [s] over
    ``configurations`` (K, nq)."""
    kd_arr = np.asarray(kd, dtype=float)
    if len(configurations) == 0:
        raise ConfigError("configurations", [], "at least one configuration (K >= 1 rows)")
    if kd_arr.shape != (arm.nv,) or not np.all(np.isfinite(kd_arr)) or np.any(kd_arr < 0):
        raise ConfigError("kd", list(kd), f"{arm.nv} finite gains >= 0")
    worst, worst_q, worst_minv = -np.inf, configurations[0], None
    for q in configurations:
        Minv = np.linalg.inv(arm.mass_matrix(q))
        lam = _max_eig(Minv, kd_arr, dt)
        if lam > worst:
            worst, worst_q, worst_minv = lam, q, Minv
    per = np.zeros(kd_arr.size)
    assert worst_minv is not None  # configurations is non-empty (checked above)
    for j in range(kd_arr.size):
        lo, hi = 0.0, 1e3
        for _ in range(60):  # bisection on the scale of joint j's gain
            mid = 0.5 * (lo + hi)
            trial = kd_arr.copy()
            trial[j] *= mid
            if _max_eig(worst_minv, trial, dt) < 2.0:
                lo = mid
            else:
                hi = mid
        per[j] = lo
    return DampingMargin(worst, np.asarray(worst_q), 2.0 / worst, per)
