"""Numeric inverse kinematics on Pinocchio: damped least squares for any planar chain.

Used where the paper's closed form (eq. 1-5, 2R and 3R) does not apply: arms
with more than three joints, or chains whose joints turn both ways.  The task
is the tip's (x, y, phi) for three joints or more and (x, y) for two.

Redundancy resolution: each solve starts from a seed and takes damped
least-squares steps ``dq = J^T (J J^T + lambda^2 I)^-1 e``, the smallest joint
motion that reduces the error, so the solution stays near the seed.  Along a
path every sample is seeded with the previous sample's solution (closed-loop IK
along the path), so the joint reference moves continuously and the redundant
joints drift only as the path requires.  A single target is solved from a fixed
set of seeds (the zero posture and bent postures whose bends follow ``elbow``)
and the solution nearest its seed is kept.  Every solution is checked by
forward kinematics.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from .model import ArmModel

__all__ = ["IK_MAX_ITER", "IK_MAX_STEP", "IK_TOL", "ik_numeric", "multi_seed", "solve_seeded",
           "task_rows"]

#: Tip error a solution must meet, [m] and [rad].
IK_TOL = 1e-10
#: Damped least-squares iterations per solve.
IK_MAX_ITER = 200
#: Largest joint step per iteration [rad]: keeps the linearisation honest far from the target.
IK_MAX_STEP = 0.5


def task_rows(arm: ArmModel) -> list[int]:
    """The controlled rows of (x, y, phi): all three from three joints on, (x, y) for 2R."""
    return [0, 1, 2] if arm.nv >= 3 else [0, 1]


def _error(arm: ArmModel, q: np.ndarray, target: np.ndarray, rows: list[int]) -> np.ndarray:
    e = target - arm.tip_pose(q)  # (3,)
    e[2] = math.remainder(float(e[2]), 2.0 * math.pi)
    return e[rows]


def solve_seeded(arm: ArmModel, target: np.ndarray, seed: np.ndarray, rows: list[int]
                 ) -> np.ndarray | None:
    """One damped least-squares solve from ``seed`` (nv,) [rad], or ``None`` if it fails.

    ``target`` is the (3,) tip pose with phi in [-pi, pi] [m, m, rad]; ``rows`` are
    :func:`task_rows`.  The compiled twin (``native/src/ik.hpp``) mirrors this step
    for step.
    """
    q = seed.astype(float).copy()
    lam2 = 1e-6
    e = _error(arm, q, target, rows)
    for _ in range(IK_MAX_ITER):
        if float(np.abs(e).max()) < IK_TOL:
            return q
        J = arm.tip_jacobian(q)[rows]  # (m, nv)
        dq = J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(len(rows)), e)
        step = float(np.abs(dq).max())
        if step > IK_MAX_STEP:
            dq *= IK_MAX_STEP / step
        q_new = q + dq
        e_new = _error(arm, q_new, target, rows)
        if np.linalg.norm(e_new) < np.linalg.norm(e):
            q, e, lam2 = q_new, e_new, max(lam2 / 10.0, 1e-12)
        else:  # a worse step: damp more (Levenberg-Marquardt)
            lam2 *= 10.0
            if lam2 > 1e6:
                return None
    return q if float(np.abs(e).max()) < IK_TOL else None


def _seeds(nv: int, elbow: str) -> list[np.ndarray]:
    sign = -1.0 if elbow == "up" else 1.0
    bends = [np.zeros(nv)]
    for bend in (0.5, 1.0, 1.5):
        q = np.full(nv, sign * bend * 2.0 / nv)
        q[0] = -0.5 * sign * bend
        bends.append(q)
    return bends


def ik_numeric(arm: ArmModel, target: Sequence[float] | np.ndarray, *, elbow: str = "up",
               seed: np.ndarray | None = None) -> np.ndarray | None:
    """Joint angles [rad] (nq,) putting the tip at ``target`` (x, y, phi), or ``None``.

    Args:
        seed: Start of the search (the previous path sample); without it a fixed set
            of seeds is tried (see the module).
    """
    t = np.zeros(3)
    tt = np.asarray(target, dtype=float).ravel()
    t[: tt.size] = tt
    rows = task_rows(arm)
    if seed is not None:
        return solve_seeded(arm, t, np.asarray(seed, dtype=float), rows)
    return multi_seed(lambda s: solve_seeded(arm, t, s, rows), arm.nv, elbow)


def multi_seed(solve: Callable[[np.ndarray], np.ndarray | None], nv: int, elbow: str
               ) -> np.ndarray | None:
    """The solution nearest its seed over the fixed seeds (see the module), wrapped to
    [-pi, pi] [rad] (nv,), or ``None`` if no seed converges.

    Args:
        solve: One seeded solve of the target (:func:`solve_seeded`, or its compiled twin).
    """
    best: tuple[float, np.ndarray] | None = None
    for s in _seeds(nv, elbow):
        q = solve(s)
        if q is not None:
            q = np.array([math.remainder(a, 2.0 * math.pi) for a in q])
            dist = float(np.linalg.norm(q - s))
            if best is None or dist < best[0]:
                best = (dist, q)
    return None if best is None else best[1]
