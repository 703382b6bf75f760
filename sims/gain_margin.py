"""How large a gain multiplier O can each joint's PID loop take at dt = 1 ms?

For each joint j, the paper's PID gains of that joint are scaled by m (the
others kept) and the wall task is run with the multiplier frozen; bisection
finds the largest m that completes without divergence.  Beside it, the
linearised estimate of planar_ctrl.paper.audit.sampled_damping_margin.  The NN-PID's
``o_max`` default must sit below these numbers (docs/paper-notes.md).

    python sims/gain_margin.py [--quick] [--urdf PATH | --robot NAME] [--tip-frame NAME]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from planar_ctrl import PlanarCtrlError, RunSpec, build_task, load_arm, run
from planar_ctrl.controllers.nn_pid import NNPIDConfig
from planar_ctrl.paper.audit import sampled_damping_margin


def survives(j: int, m: float, arm_keys: dict[str, str | None], duration: float | None) -> bool:
    """True if the wall task completes with joint j's PID gains scaled by m."""
    base = NNPIDConfig()
    scaled = {}
    for key in ("kp", "ki", "kd"):
        g = np.array(getattr(base, key))
        g[j] *= m
        scaled[f"nn-pid.{key}"] = ",".join(f"{x:.9g}" for x in g)
    spec = RunSpec(controller="nn-pid", duration=duration, **arm_keys,  # type: ignore[arg-type]
                   overrides={"nn-pid.learn": "false", **scaled})
    return run(spec).error is None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="2 s of the task, 4 bisection steps")
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--urdf", default=None, help="a planar arm's URDF (default: the bundled)")
    which.add_argument("--robot", default=None, help="an example-robot-data robot by name")
    parser.add_argument("--tip-frame", default="tip", help="tip frame, or auto (default tip)")
    args = parser.parse_args(argv)
    duration = 2.0 if args.quick else None
    steps = 4 if args.quick else 8
    keys = {"urdf": args.urdf, "robot": args.robot, "tip_frame": args.tip_frame}
    try:
        arm = load_arm(args.urdf, args.tip_frame, robot=args.robot)
        task = build_task("wall", arm, 1e-3)
    except PlanarCtrlError as err:  # a bad arm or an unreachable task: one line, exit 2
        print(f"gain_margin: error: {err}", file=sys.stderr)
        return 2
    lin = sampled_damping_margin(arm, NNPIDConfig().kd, 1e-3, task.reference.q[::50])
    print("joint  simulated max multiplier  linearised (others at 1)")
    for j in range(arm.nv):
        lo, hi = 1.0, 64.0
        if not survives(j, lo, keys, duration):
            print(f"{j + 1:5d}  < 1 (the base gains already diverge)")
            continue
        for _ in range(steps):
            mid = np.sqrt(lo * hi) if hi / lo > 2 else 0.5 * (lo + hi)
            lo, hi = (mid, hi) if survives(j, mid, keys, duration) else (lo, mid)
        print(f"{j + 1:5d}  {lo:24.3f}  {lin.per_joint_multiplier[j]:.3f}")
    print(f"max eigenvalue of dt M^-1 K_D along the wall path: {lin.max_eigenvalue:.3f} "
          "(the held-torque loop needs < 2)")
    print(f"linearised common multiplier (all joints): {lin.max_gain_multiplier:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
