"""Rules for an arm planar-ctrl did not draw: which frame is the tip, which way is down.

Both are documented in :meth:`planar_ctrl.arm.model.ArmModel.from_urdf` and
``docs/paper-notes.md`` ("Other arms").
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ..errors import URDFError
from .plane import joint_axis

__all__ = ["AUTO_FRAME", "AUTO_TIP", "TIP_NAMES", "add_auto_tip", "default_gravity"]

#: ``tip_frame`` value that picks the tip by rule.
AUTO_TIP = "auto"
#: Frame names taken as the tip, in this order.
TIP_NAMES = ("tip", "ee", "end_effector", "tool0", "tcp")
#: The frame ``tip_frame="auto"`` adds to the model.
AUTO_FRAME = "planar_ctrl_tip"


def default_gravity(model: pin.Model) -> np.ndarray:
    """(0, -9.81, 0) if the first joint turns about world z, else (0, 0, -9.81)."""
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    try:
        axis = data.oMi[1].rotation @ joint_axis(model.joints[1], model.names[1], "")
    except (URDFError, IndexError):
        return np.array((0.0, -9.81, 0.0))  # planarize names the problem
    return np.array((0.0, -9.81, 0.0) if abs(axis[2]) > 0.5 else (0.0, 0.0, -9.81))


def add_auto_tip(model: pin.Model, source: str) -> None:
    """Add the frame ``tip_frame="auto"`` stands for (see :meth:`ArmModel.from_urdf`)."""
    last = model.njoints - 1
    for name in TIP_NAMES:
        if model.existFrame(name) and model.frames[model.getFrameId(name)].parentJoint == last:
            f = model.frames[model.getFrameId(name)]
            model.addFrame(pin.Frame(AUTO_FRAME, last, f.placement, pin.FrameType.OP_FRAME),
                           False)
            return
    bodies = [f for f in model.frames if f.parentJoint == last and f.type == pin.FrameType.BODY]
    placement = bodies[-1].placement if bodies else pin.SE3.Identity()
    # In the last joint's frame z is the joint axis: only x, y can be steered.
    if math.hypot(*placement.translation[:2]) < 1e-9:
        com = np.asarray(model.inertias[last].lever, dtype=float)
        if math.hypot(com[0], com[1]) < 1e-9:
            raise URDFError(source, "tip_frame='auto' finds no point to steer: the last link's "
                            "frame and centre of mass lie on its joint axis; name a tip frame",
                            element=model.names[last])
        placement = pin.SE3(np.eye(3), np.array((2.0 * com[0], 2.0 * com[1], 0.0)))
    model.addFrame(pin.Frame(AUTO_FRAME, last, placement, pin.FrameType.OP_FRAME), False)
