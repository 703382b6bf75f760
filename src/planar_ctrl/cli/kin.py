"""``planar-ctrl ik`` and ``planar-ctrl jacobian-check``: the paper's kinematics.

The parser needs only light constants; Pinocchio is imported when a command runs.
"""

from __future__ import annotations

import argparse
from typing import Any

from ..choices import ELBOWS
from ..errors import UnreachableError
from ._common import finite_float, nonneg_int, positive_int, print_json

__all__ = ["add_parser"]

_TIP_HELP = ("tip frame name, or auto (a frame named tip, ee, ..., else the last link's far "
             "end); the default tip means auto with --urdf (default tip)")


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``ik`` and ``jacobian-check``."""
    p = sub.add_parser("ik", help="geometric inverse kinematics (eq. 1-5)",
                       description="Joint angles that put the tip at (X, Y, PHI).")
    p.add_argument("x", type=finite_float, metavar="X", help="tip x [m]")
    p.add_argument("y", type=finite_float, metavar="Y", help="tip y [m]")
    p.add_argument("phi", type=finite_float, metavar="PHI", help="tip orientation [rad]")
    p.add_argument("--urdf", help="URDF (default: the bundled arm)")
    p.add_argument("--tip-frame", default="tip", help=_TIP_HELP)
    p.add_argument("--elbow", choices=ELBOWS, default="up",
                   help="branch: up (theta2 < 0, theta1 = beta + psi) or down")
    p.add_argument("--json", action="store_true", help='print {"q": [...]}')
    p.set_defaults(func=_ik)

    j = sub.add_parser("jacobian-check", help="eq. 7 against Pinocchio's Jacobian",
                       description="Compare the paper's printed J^T, a corrected closed form "
                       "and Pinocchio's at random configurations.")
    j.add_argument("--urdf", help="URDF (default: the bundled arm)")
    j.add_argument("--tip-frame", default="tip", help=_TIP_HELP)
    j.add_argument("--samples", type=positive_int, default=1000)
    j.add_argument("--seed", type=nonneg_int, default=0, help="seed, >= 0 (default 0)")
    j.add_argument("--json", action="store_true")
    j.set_defaults(func=_jacobian)


def _arm(args: argparse.Namespace) -> Any:
    """The arm of ``--urdf`` and ``--tip-frame`` (``tip`` means ``auto`` off the bundled arm)."""
    from ..arm.model import ArmModel
    from ..arm.robots import robot_source

    urdf, tip = robot_source(args.urdf, None, args.tip_frame)
    return ArmModel.from_urdf(urdf, tip_frame=tip, payload=0.0)


def _ik(args: argparse.Namespace) -> int:
    from ..arm.kinematics import inverse_kinematics, wrist_reach

    arm = _arm(args)
    q = inverse_kinematics(arm, (args.x, args.y, args.phi), elbow=args.elbow)
    lo, hi = arm.model.lowerPositionLimit, arm.model.upperPositionLimit
    outside = [f"{arm.model.names[j + 1]} {q[j]:+.6g} rad outside [{lo[j]:.6g}, {hi[j]:.6g}]"
               for j in range(arm.nq) if lo[j] < hi[j] and not lo[j] <= q[j] <= hi[j]]
    if outside:
        _, r_min, r_max, _ = wrist_reach(arm, (args.x, args.y, args.phi))
        raise UnreachableError((args.x, args.y, args.phi), r_min, r_max,
                               detail="beyond the URDF's joint limits: " + "; ".join(outside))
    if args.json:
        print_json({"q": q.tolist(), "elbow": args.elbow})
    else:
        print("q [rad] = " + "  ".join(f"{v:+.9f}" for v in q))
    return 0


def _jacobian(args: argparse.Namespace) -> int:
    from ..paper.audit import jacobian_check

    arm = _arm(args)
    res = jacobian_check(arm, samples=args.samples, seed=args.seed)
    if args.json:
        print_json(res.to_json())
        return 0
    print(f"J^T (rows joint 1-3, columns Fx Fy) over {res.samples} random q (seed {res.seed}), "
          f"links {res.lengths} m")
    print(f"{'entry':>8} {'printed max|err|':>18} {'agrees':>7} {'corrected max|err|':>20}")
    for i in range(3):
        for c, col in enumerate(("Fx", "Fy")):
            print(f"{f'({i + 1},{col})':>8} {res.printed_max_abs_error[i, c]:18.3e} "
                  f"{'yes' if res.printed_agrees[i, c] else 'no':>7} "
                  f"{res.corrected_max_abs_error[i, c]:20.3e}")
    return 0
