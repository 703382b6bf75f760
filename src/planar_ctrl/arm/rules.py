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

__all__ = ["AUTO_FRAME", "AUTO_TIP", "TIP_NAMES", "add_auto_tip", "check_tip_axis",
           "default_gravity", "x_in_plane"]

#: ``tip_frame`` value that picks the tip by rule.
AUTO_TIP = "auto"
#: Frame names taken as the tip, in this order.
TIP_NAMES = ("tip", "ee", "end_effector", "tool0", "tcp")
#: The frame ``tip_frame="auto"`` adds to the model.
AUTO_FRAME = "planar_ctrl_tip"
#: Largest out-of-plane component (the sine of its tilt) of a tip frame's x axis whose
#: in-plane direction is read as the tip angle phi.
_IN_PLANE_TOL = 1e-6


def default_gravity(model: pin.Model) -> np.ndarray:
    """(0, -9.81, 0) if the first joint turns about world z, else (0, 0, -9.81)."""
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    try:
        axis = data.oMi[1].rotation @ joint_axis(model.joints[1], model.names[1], "")
    except (URDFError, IndexError):
        return np.array((0.0, -9.81, 0.0))  # planarize names the problem
    return np.array((0.0, -9.81, 0.0) if abs(axis[2]) > 0.5 else (0.0, 0.0, -9.81))


def x_in_plane(placement: pin.SE3) -> bool:
    """True if a frame placed by ``placement`` in a joint frame (z: the joint axis, the
    plane's normal) has its x axis in the plane, so that phi, read as that axis's
    direction in the plane, turns with the arm."""
    return abs(float(placement.rotation[2, 0])) <= _IN_PLANE_TOL


def _along_link(placement: pin.SE3, source: str, name: str) -> pin.SE3:
    """``placement``'s point with its x axis along the last link (from the joint's axis to
    the point), z the joint's: phi is then the last link's direction in the plane."""
    p = np.asarray(placement.translation, dtype=float)
    if math.hypot(p[0], p[1]) < 1e-9:
        raise URDFError(source, "tip_frame='auto': this frame lies on the last joint's axis "
                        "and its x axis is not in the arm's plane, so no direction gives the "
                        "tip angle phi; name a tip frame off the axis whose x axis lies in "
                        "the plane", element=name)
    return pin.SE3(pin.utils.rotate("z", math.atan2(p[1], p[0])), p.copy())


def check_tip_axis(model: pin.Model, frame: str, source: str) -> None:
    """Refuse a named tip frame whose x axis is not in the arm's plane (see docs/paper-notes.md,
    "Other arms": phi would read a constant, or a skewed angle)."""
    f = model.frames[model.getFrameId(frame)]
    if x_in_plane(f.placement):
        return
    tilt = math.degrees(math.asin(min(1.0, abs(float(f.placement.rotation[2, 0])))))
    raise URDFError(source, f"the tip frame's x axis is {tilt:.3g} deg out of the arm's plane"
                    f"{' (it is the joint axis)' if tilt > 89.999 else ''}: planar-ctrl reads "
                    "the tip angle phi as the direction of that axis in the plane, which would "
                    "not follow the arm. Turn the frame (its <origin rpy>) so its x axis lies "
                    "in the plane, e.g. along the last link, or use tip_frame='auto' "
                    "(--tip-frame auto, the default with --urdf), which keeps this point and "
                    "reads phi as the last link's direction", element=frame)


def add_auto_tip(model: pin.Model, source: str) -> None:
    """Add the frame ``tip_frame="auto"`` stands for (see :meth:`ArmModel.from_urdf`)."""
    last = model.njoints - 1
    for name in TIP_NAMES:
        if model.existFrame(name) and model.frames[model.getFrameId(name)].parentJoint == last:
            f = model.frames[model.getFrameId(name)]
            placement = f.placement if x_in_plane(f.placement) else _along_link(f.placement,
                                                                                source, name)
            model.addFrame(pin.Frame(AUTO_FRAME, last, placement, pin.FrameType.OP_FRAME),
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
        placement = _along_link(pin.SE3(np.eye(3), np.array((2.0 * com[0], 2.0 * com[1], 0.0))),
                                source, model.names[last])
    elif not x_in_plane(placement):
        placement = _along_link(placement, source, model.names[last])
    model.addFrame(pin.Frame(AUTO_FRAME, last, placement, pin.FrameType.OP_FRAME), False)
