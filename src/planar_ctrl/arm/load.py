"""An arm by its source, loaded once per process (``--urdf``, ``--robot``, the bundled arm).

The cache lives here, beside the loader, so every layer above (runs, figures,
sweeps, scripts) shares one arm per source instead of each keeping its own.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from .model import ArmModel
from .robots import robot_source

__all__ = ["load_arm"]


@functools.lru_cache(maxsize=8)
def _cached_arm(path: str | None, mtime: float, tip_frame: str, payload: float,
                gravity_scale: float) -> ArmModel:
    arm = ArmModel.from_urdf(path, tip_frame=tip_frame, payload=payload)
    if gravity_scale != 1.0:
        # After planarize: the plane (found from gravity) stays the arm's own.
        arm.model.gravity.linear = gravity_scale * np.asarray(arm.model.gravity.linear)
        arm.gravity = gravity_scale * arm.gravity
    return arm


def load_arm(urdf: str | None, tip_frame: str = "tip", payload: float = 0.1,
             robot: str | None = None, gravity_scale: float = 1.0) -> ArmModel:
    """Load (once per process, cached on path, mtime, tip, payload and gravity) an arm.

    ``robot`` names an example-robot-data robot instead of ``urdf``
    (:func:`~planar_ctrl.arm.robots.robot_source`); ``payload`` is the tip mass [kg];
    ``gravity_scale`` multiplies the arm's gravity [-] (0: none) in its plane coordinates.
    """
    urdf, tip_frame = robot_source(urdf, robot, tip_frame)
    # The mtime is part of the key: an edited URDF is read again, not served stale.
    mtime = Path(urdf).stat().st_mtime if urdf is not None and Path(urdf).exists() else 0.0
    return _cached_arm(urdf, mtime, tip_frame, float(payload), float(gravity_scale))
