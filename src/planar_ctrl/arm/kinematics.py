"""Geometric inverse kinematics (eq. 1-5) and the paper's Jacobian transpose (eq. 7).

Forward kinematics and the Jacobian used by the simulator come from Pinocchio
(:class:`planar_ctrl.arm.model.ArmModel`); the closed forms here exist so they can be
checked against it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal

import numpy as np

from ..choices import ELBOWS  # there for the CLI's parser (no heavy import)
from ..errors import ConfigError, UnreachableError
from .ik_numeric import ik_numeric
from .model import ArmModel, LinkGeometry

__all__ = [
    "ELBOWS",
    "Elbow",
    "ik_geometric",
    "inverse_kinematics",
    "jacobian_transpose_corrected",
    "jacobian_transpose_printed",
    "wrist_annulus",
    "wrist_reach",
]

Elbow = Literal["up", "down"]
# Targets on the annulus boundary are reachable; this absorbs rounding in r.
_EDGE_TOL = 1e-12


def wrist_annulus(a1: float, a2: float) -> tuple[float, float]:
    """Radii ``(r_min, r_max)`` [m] the wrist can reach with links a1, a2."""
    return abs(a1 - a2), a1 + a2


def _annulus(lengths: Sequence[float]) -> tuple[float, float]:
    """Radii ``(r_min, r_max)`` [m] the end of a chain of ``lengths`` reaches from its base."""
    total = float(sum(lengths))
    return max(0.0, 2.0 * float(max(lengths)) - total), total


def wrist_reach(arm: ArmModel, target: Sequence[float] | np.ndarray
                ) -> tuple[str, float, float, float]:
    """(point, r_min, r_max, r): the point whose reach decides ``target`` = (x, y[, phi]),
    ``"wrist"`` (the last joint's axis, placed from the tip by phi, from three joints on)
    or ``"tip"`` (2R), its annulus about the base over the links before it, and its radius [m].

    The wrist's annulus is ``|l1 - l2| .. l1 + l2`` on a 3R arm (in general
    ``max(0, 2 max l - sum l) .. sum l`` over the links before the wrist), not the whole
    arm's reach: a target outside it is out of reach whatever the joint angles.
    """
    t = np.asarray(target, dtype=float).ravel()
    geo = arm.geometry
    point, chain = np.array(t[:2]), geo.lengths
    if arm.nq >= 3:
        phi = float(t[2]) if t.size == 3 else 0.0
        zero = arm.tip_pose(np.zeros(arm.nq))  # also places the joints (data.oMi)
        d0 = zero[:2] - np.asarray(arm.data.oMi[arm.nq].translation[:2])
        c, s = math.cos(phi - zero[2]), math.sin(phi - zero[2])  # the last link turned rigidly
        point = point - np.array((c * d0[0] - s * d0[1], s * d0[0] + c * d0[1]))
        chain = geo.lengths[:-1]
    r = float(np.hypot(point[0] - geo.base[0], point[1] - geo.base[1]))
    return ("wrist" if arm.nq >= 3 else "tip", *_annulus(chain), r)


def ik_geometric(
    x: float, y: float, phi: float, a1: float, a2: float, a3: float, elbow: Elbow = "up"
) -> np.ndarray:
    """Joint angles of a 3R arm with zero offsets by the paper's eq. 1-5, shape (3,) [rad].

    The printed equations use the tip point (x, y); geometric IK needs the
    *wrist* point ``(x - a3 cos phi, y - a3 sin phi)`` in eq. 1-3, which is what
    this uses.  Eq. 1 gives theta2 = +acos(.) and eq. 4 theta1 = beta + psi, but
    beta + psi pairs with the *negative* root (elbow up); the positive root pairs
    with beta - psi (elbow down).  Both branches are offered.

    Raises:
        UnreachableError: The wrist point lies outside the annulus.
        ConfigError: Non-finite input or an unknown ``elbow``.
    """
    for name, value in (("x", x), ("y", y), ("phi", phi), ("a1", a1), ("a2", a2), ("a3", a3)):
        if not math.isfinite(value):
            raise ConfigError(name, value, "a finite number")
    if elbow not in ELBOWS:
        raise ConfigError("elbow", elbow, f"one of {list(ELBOWS)}")
    xw = x - a3 * math.cos(phi)
    yw = y - a3 * math.sin(phi)
    r2 = xw * xw + yw * yw
    r = math.sqrt(r2)
    r_min, r_max = wrist_annulus(a1, a2)
    if r > r_max + _EDGE_TOL or r < r_min - _EDGE_TOL or r == 0.0:
        raise UnreachableError((x, y, phi), r_min, r_max, detail=f"wrist radius {r:.6g} m")
    c2 = min(1.0, max(-1.0, (r2 - a1 * a1 - a2 * a2) / (2.0 * a1 * a2)))  # eq. 1
    beta = math.atan2(yw, xw)  # eq. 2
    cpsi = min(1.0, max(-1.0, (r2 + a1 * a1 - a2 * a2) / (2.0 * a1 * r)))  # eq. 3
    psi = math.acos(cpsi)
    if elbow == "up":
        theta2, theta1 = -math.acos(c2), beta + psi  # eq. 4 as printed
    else:
        theta2, theta1 = math.acos(c2), beta - psi
    theta3 = phi - theta1 - theta2  # eq. 5
    return np.array([theta1, theta2, theta3])


def _from_geometric(theta: np.ndarray, geo: LinkGeometry) -> np.ndarray:
    """Map absolute link-direction increments to joint coordinates (URDF offsets)."""
    absolute = np.cumsum(theta)  # direction of each link in the world
    q = np.empty_like(theta)
    frame_angle = 0.0
    for i in range(theta.size):
        q[i] = absolute[i] - geo.link_angles[i] - geo.joint_yaws[i] - frame_angle
        frame_angle += geo.joint_yaws[i] + q[i]
    return q


def inverse_kinematics(arm: ArmModel, target: Sequence[float], elbow: Elbow = "up",
                       seed: np.ndarray | None = None) -> np.ndarray:
    """Joint angles [rad] putting ``arm``'s tip at ``target`` = (x, y, phi), shape (nq,).

    2R and 3R arms use the paper's closed form (eq. 1-5), link lengths and
    placement offsets read from the model: for 3R the tip orientation phi is
    honoured, for 2R only (x, y) (phi is ignored: a 2R tip's orientation is not
    controllable).  Other arms (more joints, or joints turning both ways) use
    damped least squares from ``seed`` (:mod:`planar_ctrl.arm.ik_numeric`).  Every
    answer is checked by forward kinematics.

    Raises:
        UnreachableError: The target is out of reach (names the target and annulus).
        ConfigError: Wrong target shape or non-finite input.
    """
    t = np.asarray(target, dtype=float).ravel()
    if t.shape not in ((3,), (2,)):
        raise ConfigError("target", list(t), "(x, y, phi) [m, m, rad]")
    if not np.all(np.isfinite(t)):
        raise ConfigError("target", t.tolist(), "finite numbers")
    if t.size == 3:  # an orientation is an angle: 1e300 rad is some angle in (-pi, pi]
        t = t.copy()
        t[2] = math.remainder(float(t[2]), 2.0 * math.pi)
    geo = arm.geometry
    point, r_min, r_max, r = wrist_reach(arm, t)
    if not r_min - 1e-9 <= r <= r_max + 1e-9:
        raise UnreachableError(tuple(t), r_min, r_max, detail=f"{point} radius {r:.6g} m")
    x, y = t[0] - geo.base[0], t[1] - geo.base[1]
    phi = float(t[2]) if t.size == 3 else 0.0
    n = arm.nq
    if n in (2, 3) and geo.closed_form:
        q = _closed_form(arm, x, y, phi, elbow)
        if _reaches(arm, q, t):
            return q
    q_num = ik_numeric(arm, t, elbow=elbow, seed=seed)
    if q_num is None and seed is not None:  # the seed may sit across a singularity
        q_num = ik_numeric(arm, t, elbow=elbow)
    if q_num is None:
        raise UnreachableError(tuple(t), r_min, r_max, detail=f"{point} radius {r:.6g} m in it, "
                               "but no joint angles reach it (damped least squares)")
    return q_num


def _reaches(arm: ArmModel, q: np.ndarray, target: np.ndarray) -> bool:
    """Forward kinematics puts the tip at ``target`` (phi only where it is controlled)."""
    rows = [0, 1, 2] if arm.nq >= 3 and target.size == 3 else [0, 1]
    err = target[rows] - arm.tip_pose(q)[rows]
    if len(rows) == 3:
        err[2] = math.remainder(float(err[2]), 2.0 * math.pi)
    return bool(np.abs(err).max() < 1e-8)


def _closed_form(arm: ArmModel, x: float, y: float, phi: float, elbow: Elbow) -> np.ndarray:
    geo = arm.geometry
    n = arm.nq
    if n == 3:
        # Eq. 5 works with link 3's direction, which differs from the tip frame's
        # yaw by the URDF offsets (zero on the bundled arm).
        link3 = phi - geo.tip_yaw + geo.link_angles[2]
        a1, a2, a3 = geo.lengths
        theta = ik_geometric(x, y, link3, a1, a2, a3, elbow=elbow)
        return _from_geometric(theta, geo)
    if n == 2:
        theta = ik_geometric(x, y, 0.0, geo.lengths[0], geo.lengths[1], 0.0, elbow=elbow)[:2]
        return _from_geometric(theta, geo)
    raise ConfigError("arm.nq", n, "2 or 3 joints for the closed form")


def _trig(q: np.ndarray) -> tuple[float, ...]:
    q1, q2, q3 = (float(v) for v in q)
    return (math.sin(q1 + q2), math.cos(q1 + q2), math.sin(q1 + q2 + q3), math.cos(q1 + q2 + q3),
            math.sin(q2 + q3), math.cos(q2 + q3), math.cos(q3))


def jacobian_transpose_printed(q: Sequence[float], a1: float, a2: float, a3: float) -> np.ndarray:
    """The paper's eq. 7 J^T transcribed exactly as printed, shape (3, 2).

    ``A = a1 s23 + a2``, ``B = a1 c23 + a2 + a3``; rows joint 1..3, columns Fx, Fy.
    It does not agree with the kinematics (see ``planar-ctrl jacobian-check``).
    """
    s12, c12, s123, c123, s23, c23, c3 = _trig(np.asarray(q, dtype=float))
    A = a1 * s23 + a2
    B = a1 * c23 + a2 + a3
    return np.array([
        [c123 * A - s123 * B, s123 * A - c123 * B],
        [a2 * s12 - a3 * s123 * c3, a2 * c12 - a3 * c123 * c3],
        [-a3 * s123, a3 * c123],
    ])


def jacobian_transpose_corrected(q: Sequence[float], a1: float, a2: float, a3: float) -> np.ndarray:
    """Correct closed-form J^T of the planar 3R tip point in the base frame, shape (3, 2).

    From x = a1 c1 + a2 c12 + a3 c123, y = a1 s1 + a2 s12 + a3 s123:
    row i is (dx/dq_i, dy/dq_i).
    """
    qa = np.asarray(q, dtype=float)
    s1, c1 = math.sin(qa[0]), math.cos(qa[0])
    s12, c12, s123, c123, _, _, _ = _trig(qa)
    return np.array([
        [-a1 * s1 - a2 * s12 - a3 * s123, a1 * c1 + a2 * c12 + a3 * c123],
        [-a2 * s12 - a3 * s123, a2 * c12 + a3 * c123],
        [-a3 * s123, a3 * c123],
    ])
