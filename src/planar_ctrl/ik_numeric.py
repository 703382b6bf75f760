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
from collections.abc import Sequence

import numpy as np

from .model import ArmModel

__all__ = ["IK_TOL", "ik_numeric", "task_rows"]

#: Tip error a solution must meet, [m] and [rad].
IK_TOL = 1e-10
_MAX_ITER = 200
_MAX_STEP = 0.5  # [rad] per iteration: keeps the linearisation honest far from the target


def task_rows(arm: ArmModel) -> list[int]:
    """The controlled rows of (x, y, phi): all three from three joints on, (x, y) for 2R."""
    return [0, 1, 2] if arm.nv >= 3 else [0, 1]


def _error(arm: ArmModel, q: np.ndarray, target: np.ndarray, rows: list[int]) -> np.ndarray:
    e = target - arm.tip_pose(q)  # (3,)
    e[2] = math.remainder(float(e[2]), 2.0 * math.pi)
    return e[rows]


def _solve(arm: ArmModel, target: np.ndarray, seed: np.ndarray, rows: list[int]
           ) -> np.ndarray | None:
    q = seed.astype(float).copy()
    lam2 = 1e-6
    e = _error(arm, q, target, rows)
    for _ in range(_MAX_ITER):
        if float(np.abs(e).max()) < IK_TOL:
            return q
        J = arm.tip_jacobian(q)[rows]  # (m, nv)
        dq = J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(len(rows)), e)
        step = float(np.abs(dq).max())
        if step > _MAX_STEP:
            dq *= _MAX_STEP / step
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
        return _solve(arm, t, np.asarray(seed, dtype=float), rows)
    best: tuple[float, np.ndarray] | None = None
    for s in _seeds(arm.nv, elbow):
        q = _solve(arm, t, s, rows)
        if q is not None:
            q = np.array([math.remainder(a, 2.0 * math.pi) for a in q])
            dist = float(np.linalg.norm(q - s))
            if best is None or dist < best[0]:
                best = (dist, q)
    return None if best is None else best[1]
