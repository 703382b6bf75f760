"""Refusing a spatial arm by what it is: not planar, which joints break planarity, and what
planar-ctrl supports (``--robot panda``, ``--robot ur5``).

Run on the parsed URDF before the joint-by-joint checks, so a 6- or 7-axis arm is not
refused for its gripper's prismatic joint or its first non-parallel axis alone.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import URDFError

__all__ = ["check_not_spatial"]

#: Turning joints whose world axes differ by more than this (the sine) are not parallel.
_PARALLEL_TOL = 1e-6
_SUPPORTED = ("planar-ctrl supports planar serial arms: one chain of revolute (or continuous) "
              "joints whose axes are all parallel, in any direction")


def _world_axes(robot: Any, root: str) -> list[tuple[str, np.ndarray]]:
    """(joint name, world axis at the zero pose) of each revolute or continuous joint,
    walked from ``root`` (nearest the root first)."""
    by_parent: dict[str, list[Any]] = {}
    for joint in robot.joints:
        by_parent.setdefault(joint.parent, []).append(joint)
    out: list[tuple[str, np.ndarray]] = []
    queue = [(root, np.eye(3))]
    while queue:
        link, R = queue.pop(0)
        for joint in by_parent.get(link, []):
            origin = np.asarray(joint.origin if joint.origin is not None else np.eye(4), float)
            R_joint = R @ origin[:3, :3]
            if joint.type in ("revolute", "continuous"):
                axis = np.asarray(joint.axis if joint.axis is not None else (1.0, 0, 0), float)
                norm = float(np.linalg.norm(axis))
                if np.all(np.isfinite(axis)) and norm > 0 and np.all(np.isfinite(R_joint)):
                    out.append((joint.name, R_joint @ axis / norm))
            queue.append((joint.child, R_joint))
    return out


def check_not_spatial(robot: Any, root: str, source: str) -> None:
    """Refuse an arm whose turning joints are not all parallel, naming every joint that
    breaks planarity (and any prismatic one), and saying what is supported.

    Raises:
        URDFError: Turning joints not parallel to the first one.
    """
    axes = _world_axes(robot, root)
    if len(axes) < 2:
        return
    first, n = axes[0]
    off = [name for name, a in axes[1:] if float(np.linalg.norm(np.cross(a, n))) > _PARALLEL_TOL]
    if len(off) < 2:
        return  # none, or one (a typo, most likely): planarize names it with both axes
    sliding = [j.name for j in robot.joints if j.type in ("prismatic", "planar", "floating")]
    also = f"; it also has joints that slide or float: {', '.join(sliding)}" if sliding else ""
    raise URDFError(source, f"is not a planar arm: {len(off)} of its {len(axes)} turning joints "
                    f"({', '.join(off)}) turn about axes not parallel to that of {first!r} "
                    f"({np.round(n, 6).tolist()} in the world){also}. {_SUPPORTED}")
