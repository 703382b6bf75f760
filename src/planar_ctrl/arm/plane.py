"""The plane of motion of a planar serial arm, and the arm's model in plane coordinates.

A planar serial arm is a chain of revolute joints whose axes are all parallel,
in any direction.  planar-ctrl works in the arm's own plane coordinates:

* the plane's normal ``n`` is the first joint's axis, so a positive joint
  angle turns counterclockwise in the plane (as the paper's angles do);
* its y axis points against gravity's in-plane part (the paper's vertical
  plane: y up), or, for an arm moving in a horizontal plane, along the world
  axis that lies most in the plane; its x axis is ``y × n``.

:func:`planarize` rebuilds the Pinocchio model in these coordinates with every
joint a revolute joint about its own z axis (``JointModelRZ``), so the
plants, the controllers and the environments see the familiar x-y plane
whatever way the URDF is drawn.  The joint angles keep their meaning: the joint
space (M(q), G(q), q itself) is unchanged, which :func:`planarize` checks.  The
bundled arm's x-y plane is the identity case.  Continuous joints (Pinocchio's
cos/sin pair) become ordinary angles without limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import URDFError

__all__ = ["Plane", "joint_axis", "planarize"]

_PARALLEL_TOL = 1e-9
_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}
_WORLD = ("x", "y", "z")


@dataclass(frozen=True)
class Plane:
    """Where the arm's plane lies in the world.

    Attributes:
        rotation: (3, 3) world directions of the plane's x, y and normal, as columns.
    """

    rotation: np.ndarray

    @property
    def is_world_xy(self) -> bool:
        """True if plane coordinates are the world's x, y (the bundled arm)."""
        return bool(np.allclose(self.rotation, np.eye(3), atol=1e-12))

    def axis_names(self) -> tuple[str, str, str]:
        """The world directions of the plane's x, y and normal, e.g. ``("+y", "+z", "+x")``."""
        return tuple(_name(self.rotation[:, i]) for i in range(3))  # type: ignore[return-value]

    def describe(self) -> str:
        """One line: which world axes the plane's x and y are."""
        x, y, n = self.axis_names()
        return f"plane x = world {x}, plane y = world {y} (normal {n})"

    def to_world(self, p: np.ndarray) -> np.ndarray:
        """Plane coordinates (…, 3) to world coordinates (…, 3)."""
        return np.asarray(p) @ self.rotation.T

    def attrs(self) -> dict[str, list[float]]:
        """For a recording's attributes: each plane axis as a world vector."""
        return {f"plane_{k}": self.rotation[:, i].tolist() for i, k in enumerate("xyn")}


def _name(v: np.ndarray) -> str:
    i = int(np.argmax(np.abs(v)))
    if abs(abs(v[i]) - 1.0) < 1e-9:
        return ("+" if v[i] > 0 else "-") + _WORLD[i]
    return "(" + ", ".join(f"{c:.4g}" for c in v) + ")"


def joint_axis(joint: pin.JointModel, name: str, source: str) -> np.ndarray:
    """The unit rotation axis of a revolute joint in its own frame.

    Raises:
        URDFError: The joint is not revolute (prismatic, spherical, free, ...).
    """
    kind = joint.shortname()
    for prefix in ("JointModelR", "JointModelRUB"):
        if kind in (prefix + "X", prefix + "Y", prefix + "Z"):
            return np.array(_AXES[kind[-1]])
    if kind in ("JointModelRevoluteUnaligned", "JointModelRevoluteUnboundedUnaligned"):
        concrete = joint.extract() if hasattr(joint, "extract") else joint
        axis = np.asarray(concrete.axis, dtype=float)
        return axis / np.linalg.norm(axis)
    raise URDFError(source, f"is a {kind.removeprefix('JointModel')} joint: a planar serial arm "
                    "has revolute (or continuous) joints only", element=name)


def _frame_of(axis: np.ndarray) -> pin.SE3:
    """A rotation whose z column is ``axis`` (the joint's new local frame)."""
    z = axis / np.linalg.norm(axis)
    helper = np.array((1.0, 0.0, 0.0)) if abs(z[0]) < 0.9 else np.array((0.0, 1.0, 0.0))
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    R = np.column_stack((x, np.cross(z, x), z))
    if np.allclose(z, (0.0, 0.0, 1.0), atol=1e-15):
        R = np.eye(3)  # keep an RZ joint's frame as it is: no round-off added
    return pin.SE3(R, np.zeros(3))


def _plane(normal: np.ndarray, gravity: np.ndarray) -> np.ndarray:
    g = gravity - (gravity @ normal) * normal
    if np.linalg.norm(g) > 1e-9 * max(1.0, float(np.linalg.norm(gravity))):
        y = -g / np.linalg.norm(g)
    else:  # a horizontal plane: y along the world axis that lies most in it
        cand = np.eye(3) - np.outer(np.eye(3) @ normal, normal)
        y = cand[int(np.argmax(np.linalg.norm(cand, axis=1)))]
        y /= np.linalg.norm(y)
    x = np.cross(y, normal)
    R = np.column_stack((x, y, normal))
    R[np.abs(R) < 1e-15] = 0.0
    return R


def planarize(model: pin.Model, source: str) -> tuple[pin.Model, Plane]:
    """``model`` rebuilt in its plane's coordinates with RZ joints, and the plane.

    Raises:
        URDFError: A joint that is not revolute, a branch, or axes that are not
            parallel, naming the joint.
    """
    names = list(model.names)
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    axes: list[np.ndarray] = []
    for i in range(1, model.njoints):
        if model.parents[i] != i - 1:
            raise URDFError(source, f"hangs on {names[model.parents[i]]!r}, not on the previous "
                            "joint: the chain branches; planar-ctrl needs a serial chain",
                            element=names[i])
        local = joint_axis(model.joints[i], names[i], source)
        world = data.oMi[i].rotation @ local
        if axes and np.linalg.norm(np.cross(world, axes[0])) > _PARALLEL_TOL:
            raise URDFError(source, f"turns about {np.round(world, 6).tolist()} in the world, "
                            f"not parallel to {names[1]!r} ({np.round(axes[0], 6).tolist()}): "
                            "a planar arm needs parallel joint axes", element=names[i])
        axes.append(world)
    if not axes:
        raise URDFError(source, "has no revolute joint")
    plane = Plane(_plane(axes[0], np.asarray(model.gravity.linear, dtype=float)))
    if plane.is_world_xy and all(model.joints[i].shortname() == "JointModelRZ"
                                 for i in range(1, model.njoints)):
        return model, plane  # nothing to rebuild: the same object, the same bits
    return _rebuild(model, plane, source), plane


def _rebuild(model: pin.Model, plane: Plane, source: str) -> pin.Model:
    new = pin.Model()
    new.name = model.name
    P = pin.SE3(plane.rotation, np.zeros(3))
    change = [P]  # per joint: old frame = new frame · change⁻¹ (universe: world → plane)
    for i in range(1, model.njoints):
        C = _frame_of(joint_axis(model.joints[i], model.names[i], source))
        change.append(C)
        iq, iv = model.joints[i].idx_q, model.joints[i].idx_v
        lo, hi = model.lowerPositionLimit[iq], model.upperPositionLimit[iq]
        if model.joints[i].nq != 1 or not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            lo, hi = -math.inf, math.inf  # continuous, or no usable limits in the URDF
        placement = change[model.parents[i]].inverse() * model.jointPlacements[i] * C
        jid = new.addJoint(i - 1, pin.JointModelRZ(), placement, model.names[i],
                           np.array([model.effortLimit[iv]]), np.array([model.velocityLimit[iv]]),
                           np.array([lo]), np.array([hi]))
        new.appendBodyToJoint(jid, C.inverse().act(model.inertias[i]), pin.SE3.Identity())
        new.armature[jid - 1] = model.armature[iv]
        new.damping[jid - 1] = model.damping[iv]
        new.friction[jid - 1] = model.friction[iv]
    for f in list(model.frames)[1:]:
        placement = change[f.parentJoint].inverse() * f.placement
        new.addFrame(pin.Frame(f.name, f.parentJoint, f.parentFrame, placement, f.type,
                               change[f.parentJoint].inverse().act(f.inertia)), False)
    new.gravity.linear = plane.rotation.T @ np.asarray(model.gravity.linear, dtype=float)
    _check_same_joint_space(model, new, source)
    return new


def _check_same_joint_space(old: pin.Model, new: pin.Model, source: str) -> None:
    """M(q) and G(q) of the rebuilt model equal the original's (the angles kept their meaning)."""
    d_old, d_new = old.createData(), new.createData()
    rng = np.random.default_rng(0)
    for _ in range(3):
        theta = rng.uniform(-math.pi, math.pi, new.nq)
        q_old = np.concatenate([(math.cos(t), math.sin(t)) if old.joints[i + 1].nq == 2 else (t,)
                                for i, t in enumerate(theta)])
        M_old = pin.crba(old, d_old, q_old)
        M_new = pin.crba(new, d_new, theta)
        g_old = pin.computeGeneralizedGravity(old, d_old, q_old)
        g_new = pin.computeGeneralizedGravity(new, d_new, theta)
        scale = 1.0 + float(np.abs(M_old).max()) + float(np.abs(g_old).max())
        if not (np.allclose(np.triu(M_old), np.triu(M_new), atol=1e-9 * scale)
                and np.allclose(g_old, g_new, atol=1e-9 * scale)):
            raise URDFError(source, "its model in plane coordinates does not reproduce M(q) and "
                            "G(q) (please report this URDF)")
