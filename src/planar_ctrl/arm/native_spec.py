"""An arm's numbers as the compiled extension reads them (:mod:`planar_ctrl.native`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .model import ArmModel

__all__ = ["model_spec"]


def model_spec(arm: ArmModel) -> dict[str, Any]:
    """The Pinocchio model's numbers: joints, inertias, armature, gravity, tip frame."""
    model = arm.model
    nj = model.njoints
    tip = model.frames[arm.tip_id]
    return {
        "parents": np.array(list(model.parents), dtype=np.int32),  # (njoints,)
        "placements": np.array([model.jointPlacements[i].homogeneous for i in range(nj)]),
        "mass": np.array([model.inertias[i].mass for i in range(nj)]),
        "lever": np.array([model.inertias[i].lever for i in range(nj)]),  # (njoints, 3)
        "inertia": np.array([model.inertias[i].inertia for i in range(nj)]),  # (njoints, 3, 3)
        "armature": np.array(model.armature, dtype=float),  # (nv,)
        "gravity": np.array(model.gravity.linear, dtype=float),  # (3,) [m/s^2]
        "tip_parent": int(tip.parentJoint),
        "tip_placement": np.array(tip.placement.homogeneous),
    }
