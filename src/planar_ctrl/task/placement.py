"""Placing the paper's tasks for an arm that is not the paper's.

The paper's wall, circle and home pose are drawn for its arm (reach 2.25 m,
base at the origin).  For another arm, with no ``scenario.*`` or ``env.*`` key
set, every position of the task -- home, start, stop, the wall's ``x_e``, the
circle's centre and radius, the bore -- is scaled about the arm's base by the
ratio of reaches ``s = reach / 2.25 m`` (reach: the sum of its link lengths),
orientations kept.  Setting a key that places the task (:data:`PLACEMENT_KEYS`)
turns this off; other keys (durations, elbow, stiffness) keep it.  The wall
spring keeps ``k_e``, so the desired force, which the reference's 10 mm (times s)
inside the wall sets, becomes ``10 s`` N.  If a
point of the task is then out of reach, s is lowered in steps of 5 % of it
(down to 40 %) until the whole path is reachable.
"""

from __future__ import annotations

import dataclasses
from typing import Any, NamedTuple

import numpy as np

from ..arm.ik_path import ik_path
from ..arm.model import ArmModel
from ..errors import UnreachableError

__all__ = ["PAPER_REACH", "PLACEMENT_KEYS", "Placement", "fit_to_arm"]

#: The bundled arm's reach [m]: 1 + 1 + 0.25.
PAPER_REACH = 2.25
#: Keys (``scenario.*`` and ``env.*`` without the prefix) that place the task: setting
#: any of them means the user places it, and nothing is scaled.  Durations, the
#: elbow or the stiffness leave the placement on.
PLACEMENT_KEYS = frozenset(("home", "start", "stop", "center", "radius", "start_angle",
                            "x_e", "center_x", "center_y"))
_PATH_SAMPLES = 24


class Placement(NamedTuple):
    """The task and environment configs placed for an arm, and the scale used."""

    task: Any
    env: Any
    scale: float


def _scaled(cfg: Any, s: float, base: tuple[float, float]) -> Any:
    bx, by = base
    changes: dict[str, Any] = {}
    for f in dataclasses.fields(cfg):
        v = getattr(cfg, f.name)
        if f.name in ("home", "start", "stop"):
            changes[f.name] = (bx + s * v[0], by + s * v[1], *v[2:])
        elif f.name == "center":
            changes[f.name] = (bx + s * v[0], by + s * v[1])
        elif f.name in ("radius", "x_e", "center_x", "center_y"):
            offset = {"x_e": bx, "center_x": bx, "center_y": by}.get(f.name, 0.0)
            changes[f.name] = offset + s * v
    return dataclasses.replace(cfg, **changes) if changes else cfg


def _reachable(arm: ArmModel, task: Any) -> bool:
    path = task.path()
    t = np.linspace(0.0, path.duration, _PATH_SAMPLES)
    poses = np.array([task.home, *(seg.end for seg in path.segments), *path.sample(t).x])
    try:  # each pose seeded by the previous one's answer
        ik_path(arm, poses, elbow=task.elbow)
    except UnreachableError:
        return False
    return True


def fit_to_arm(arm: ArmModel, task: Any, env: Any) -> Placement:
    """``task`` and ``env`` scaled to ``arm``'s reach about its base (see the module)."""
    reach = float(sum(arm.geometry.lengths))
    s0 = reach / PAPER_REACH
    for k in range(13):
        s = s0 * (1.0 - 0.05 * k)
        placed = Placement(_scaled(task, s, arm.geometry.base),
                           _scaled(env, s, arm.geometry.base), s)
        if _reachable(arm, placed.task):
            return placed
    return Placement(_scaled(task, s0, arm.geometry.base), _scaled(env, s0, arm.geometry.base),
                     s0)  # build_task then names the unreachable point
