"""Your controller on 3R arms drawn every usual way: does each run do its task?

The same arm (links 0.6, 0.5 and 0.3 m of 1 kg) is written with its joints about x,
y or z, with three sign patterns (all +, all -, mixed), and with four tip frames:
unturned (a ``tool0`` as most URDFs have it), turned along the last link, along it
and yawed, and turned about the joint axis.  Each is loaded as a user URDF
(``tip_frame`` auto) and run on the wall task; one line per arm and controller
gives the status, the verdict (:mod:`planar_ctrl.results.verdict`) and the largest
step of the joint reference (a jump means the tip angle was misread).

    python sims/arm_styles.py                       # 36 arms x proposed, pd, impedance
    python sims/arm_styles.py --controller hybrid   # your choice of controllers
    python sims/arm_styles.py --quick               # 4 arms, one controller, short task

``tests/test_rules.py`` builds its arms with :func:`arm_urdf` from here.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path

import numpy as np
import pinocchio as pin

from planar_ctrl import PlanarCtrlError, RunSpec, run
from planar_ctrl.choices import QUICK_OVERRIDES
from planar_ctrl.results.verdict import verdict_cell

AXES = {"x": np.array((1.0, 0, 0)), "y": np.array((0, 1.0, 0)), "z": np.array((0, 0, 1.0))}
#: Each arm's links lie along the next world axis.
LINK = {"x": "y", "y": "z", "z": "x"}
SIGNS = ((1, 1, 1), (-1, -1, -1), (1, -1, 1))


def rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """The rotation of ``angle`` [rad] about ``axis``, (3, 3)."""
    return np.asarray(pin.AngleAxis(angle, axis).matrix())


def turn_x_to(u: np.ndarray) -> np.ndarray:
    """A rotation taking the frame's x axis to ``u``, (3, 3)."""
    x = np.array((1.0, 0, 0))
    c = np.cross(x, u)
    if np.linalg.norm(c) < 1e-12:
        return np.eye(3)
    return rotation(c / np.linalg.norm(c), math.acos(float(x @ u)))


#: Tip frame name -> its rotation for an arm turning about the given axis.
TIPS = {"none": lambda a: np.eye(3),
        "along-link": lambda a: turn_x_to(AXES[LINK[a]]),
        "along-link-yawed": lambda a: rotation(AXES[a], 0.3) @ turn_x_to(AXES[LINK[a]]),
        "about-axis": lambda a: rotation(AXES[a], 0.4)}


def arm_urdf(axis: str, signs: tuple[int, int, int], tip_rot: np.ndarray) -> str:
    """A 3R arm: joints about ``axis`` with ``signs``, links 0.6, 0.5, 0.3 m along the next
    axis, and a tip frame ``tool0`` on a fixed joint turned by ``tip_rot``."""
    u = AXES[LINK[axis]]

    def xyz(v: np.ndarray) -> str:
        return " ".join(repr(float(c)) for c in v)

    links, joints, parent = [], [], "base"
    for i, (length, s) in enumerate(zip((0.6, 0.5, 0.3), signs, strict=True)):
        links.append(f'<link name="l{i}"><inertial><origin xyz="{xyz(u * length / 2)}"/>'
                     '<mass value="1"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" '
                     'izz="0.02"/></inertial></link>')
        at = u * (0.6, 0.5)[i - 1] if i else np.zeros(3)
        joints.append(f'<joint name="j{i}" type="revolute"><parent link="{parent}"/><child '
                      f'link="l{i}"/><origin xyz="{xyz(at)}"/><axis xyz="{xyz(s * AXES[axis])}"/>'
                      '<limit lower="-6.3" upper="6.3" effort="200" velocity="20"/></joint>')
        parent = f"l{i}"
    rpy = xyz(pin.rpy.matrixToRpy(tip_rot))
    tip = (f'<link name="tool0"/><joint name="tool0_joint" type="fixed"><parent link="l2"/>'
           f'<child link="tool0"/><origin xyz="{xyz(u * 0.3)}" rpy="{rpy}"/></joint>')
    return ('<robot name="r3"><link name="base"/>' + "".join(links) + "".join(joints) + tip
            + "</robot>")


def _row(urdf: Path, controller: str, keys: dict[str, str]) -> str:
    """One arm and controller: status, verdict, largest joint-reference step [rad]."""
    try:
        out = run(RunSpec("wall", controller, urdf=str(urdf), overrides=keys))
    except PlanarCtrlError as err:
        return f"refused: {err}"
    m, q_ref = out.metrics, out.recording.data["q_ref"]
    jump = float(np.abs(np.diff(q_ref, axis=0)).max()) if len(q_ref) > 1 else 0.0
    return (f"{m['status'][:12]:12s} {jump:10.2e} "
            f"{verdict_cell(m['task_achieved'], m['task_failures'])}")


def main(argv: list[str] | None = None) -> int:
    """Print one line per arm and controller; 0 (2: a bad argument)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controller", action="append",
                        help="a controller to run (repeatable; default proposed, pd, impedance)")
    parser.add_argument("--quick", action="store_true", help="4 arms, the short wall task (CI)")
    args = parser.parse_args(argv)
    controllers = args.controller or (["proposed"] if args.quick else
                                      ["proposed", "pd", "impedance"])
    styles = [(a, s, t) for a in "xyz" for s in SIGNS for t in TIPS]
    if args.quick:
        styles = [("x", (1, 1, 1), "none"), ("y", (-1, -1, -1), "along-link"),
                  ("z", (1, -1, 1), "about-axis"), ("x", (1, -1, 1), "along-link-yawed")]
    # --quick: the short wall task of reproduce --quick (1 s approach, 1 s up the wall).
    keys = dict(QUICK_OVERRIDES["wall"]) if args.quick else {}
    print(f"{'arm':28s} {'controller':10s} {'status':12s} {'max dq_ref':>10s} task done")
    with tempfile.TemporaryDirectory() as tmp:
        for axis, signs, tip in styles:
            name = f"{axis} {''.join('+' if s > 0 else '-' for s in signs)} {tip}"
            urdf = Path(tmp) / "arm.urdf"
            urdf.write_text(arm_urdf(axis, signs, TIPS[tip](axis)))
            for controller in controllers:
                print(f"{name:28s} {controller:10s} "
                      f"{_row(urdf, controller, keys)}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
