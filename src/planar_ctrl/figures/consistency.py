"""The paper's own numbers checked against each other, with the arm's Jacobian.

With eq. 10-11, ``F^d - f = k_e (x^d - x)``: on the wall the force error *is*
the x error times k_e = 1 kN/m.  Mapping Table 3's joint errors through the tip
Jacobian at the start and stop poses gives the tip error they imply, hence the
force error they imply, to set against the 5.795e-3 N of Fig. 14.  Table 3's
"torques", read as the joint image ``J_x^T e_f`` of a normal force error, must
vanish at joint 3 (phi = 0: the last link is parallel to the wall normal) and
have the ratio ``J_x1 / J_x2`` between joints 1 and 2.  On the circle, a radial
spring gives ``e_Fx = k_e e_x`` at the start point (2, 0) and ``e_Fy = F e_y / r``
(the normal turns with the tangential error): Table 4's force/position ratios
are the stiffness they would need.  Only the paper's parameters enter (k_e,
x_e, F = 10 N, r = 0.5 m, the arm); none of our runs does.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..arm.kinematics import ELBOWS, inverse_kinematics
from ..arm.model import ArmModel
from ..results.tables import PAPER_TABLE3, PAPER_TABLE4, fmt, md_table

__all__ = ["PAPER_K_E", "PAPER_POSES", "consistency_markdown", "paper_consistency"]

PAPER_K_E = 1000.0  # [N/m], section 4
PAPER_FORCE = 10.0  # [N], the circle's radial force
PAPER_RADIUS = 0.5  # [m], the circle's radius
#: The wall task's start and stop poses (x, y, phi).
PAPER_POSES: dict[str, tuple[float, float, float]] = {"start": (1.95, 0.05, 0.0),
                                                      "stop": (1.95, 0.40, 0.0)}


def paper_consistency(arm: ArmModel) -> dict[str, Any]:
    """Implied tip and force errors of Table 3, and the stiffness Table 4 implies."""
    wall = []
    max_f = PAPER_TABLE3["max_force_error_last_10s"]
    for loc, pose in PAPER_POSES.items():
        e = np.asarray(PAPER_TABLE3[f"joint_error_{loc}"])
        tau = np.asarray(PAPER_TABLE3[f"torque_error_{loc}"])
        for elbow in ELBOWS:
            q = inverse_kinematics(arm, pose, elbow=elbow)  # type: ignore[arg-type]
            J = arm.tip_jacobian(q)  # (3, nv)
            tip = J @ e  # (3,) implied tip error
            jx = J[0]
            wall.append({
                "location": loc, "elbow": elbow, "tip_error": tip.tolist(),
                "implied_force_error": float(PAPER_K_E * tip[0]),
                "ratio_to_fig14_max": float(abs(PAPER_K_E * tip[0]) / max_f),
                "jx": jx.tolist(), "paper_tau_ratio_12": float(tau[0] / tau[1]),
                "jx_ratio_12": float(jx[0] / jx[1]),
                "force_error_from_tau": [float(tau[i] / jx[i]) for i in (0, 1)]})
    circle = {}
    for loc in ("start", "stop"):
        pos = np.asarray(PAPER_TABLE4[f"position_error_{loc}"])
        force = np.asarray(PAPER_TABLE4[f"force_error_{loc}"])
        circle[loc] = {"implied_stiffness": (force / pos).tolist(),
                       "expected_force_error": [PAPER_K_E * pos[0],
                                                PAPER_FORCE * pos[1] / PAPER_RADIUS]}
    return {"wall": wall, "circle": circle, "k_e": PAPER_K_E,
            "fig14_max_force_error": max_f}


def consistency_markdown(c: dict[str, Any]) -> str:
    """Two tables: Table 3 against Fig. 14 and itself; Table 4 against k_e."""
    rows = []
    for w in c["wall"]:
        tip = w["tip_error"]
        rows.append([w["location"].capitalize(), w["elbow"], fmt(tip[0] * 1e3),
                     fmt(tip[1] * 1e3), fmt(w["implied_force_error"]),
                     fmt(w["ratio_to_fig14_max"]), fmt(w["paper_tau_ratio_12"]),
                     fmt(w["jx_ratio_12"]), fmt(w["force_error_from_tau"])])
    wall = md_table(["Table 3 row", "IK branch", "implied tip error x (mm)",
                     "implied tip error y (mm)", "implied F^d − f = k_e e_x (N)",
                     "÷ Fig. 14's 5.795e-3 N", "paper τ1/τ2", "J_x1/J_x2 (τ = J_xᵀ e_f)",
                     "e_f from τ1 / τ2 (N)"], rows)
    crow = []
    for loc, v in c["circle"].items():
        crow.append([loc.capitalize(), fmt(v["implied_stiffness"]),
                     fmt(v["expected_force_error"]),
                     " / ".join(f"{f:g}" for f in PAPER_TABLE4[f"force_error_{loc}"])])
    circle = md_table(["Table 4 row", "force ÷ position error, x / y (N/m)",
                       "force error a 1 kN/m bore implies, x / y (N)",
                       "paper's force error, x / y (N)"], crow)
    return wall + "\n\n" + circle
