"""The model simulated is the model validated: Pinocchio's numbers against the URDF's.

Pinocchio's URDF parser (urdfdom) skips an element it cannot parse -- a ``nan``
in an inertial origin, an XML entity in a value -- prints a line on stderr and
goes on, leaving that link without mass.  planar-ctrl's validator reads the same
text with another parser.  After Pinocchio builds the model, every moving
joint's body (its link and the links fixed to it), mass, centre of mass and
rotational inertia, every joint placement, axis and limit are recomputed from the
validator's parse and compared (and every axis and revolute limit); any mismatch
is refused, naming the joint or
link and the field, with urdfdom's own message when it printed one.

:func:`checked_model` is the way in: it skips the second parse (and yourdfpy's
import) when :mod:`planar_ctrl.arm.validation_cache` holds a successful validation of
the same text, tip frame, checks and parser versions, and the model Pinocchio
builds now is, number for number (:func:`model_digest`), the one checked then.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import tempfile
from collections.abc import Iterator
from typing import Any

import numpy as np
import pinocchio as pin

from ..errors import URDFError
from .urdf_check import UrdfSummary, validate_urdf
from .validation_cache import (
    CachedValidation,
    load_validation,
    store_validation,
    validation_key,
)

__all__ = ["build_checked", "captured_stderr", "checked_model", "model_digest"]

_TOL = 1e-9


@contextlib.contextmanager
def captured_stderr() -> Iterator[list[str]]:
    """Capture what C++ code writes to file descriptor 2 (urdfdom's "Error:" lines)."""
    lines: list[str] = []
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        saved = os.dup(2)
        os.dup2(tmp.fileno(), 2)
        try:
            yield lines
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            lines.extend(line.strip() for line in tmp.read().decode(errors="replace")
                         .splitlines() if line.strip())


def _se3(matrix: Any) -> pin.SE3:
    m = np.eye(4) if matrix is None else np.asarray(matrix, dtype=float)
    return pin.SE3(m[:3, :3], m[:3, 3])


def build_checked(text: str, source: str, robot: Any) -> pin.Model:
    """Pinocchio's model of ``text``, checked against ``robot`` (the validator's yourdfpy parse).

    Raises:
        URDFError: Pinocchio cannot load it, or its numbers differ from the URDF's.
    """
    with captured_stderr() as chatter:
        try:
            model = pin.buildModelFromXML(text)
        except Exception as err:  # Pinocchio raises plain RuntimeError / ValueError
            raise URDFError(source, f"Pinocchio could not load it: {err}") from err
    said = f" (Pinocchio's URDF parser: {' '.join(chatter[:2])})" if chatter else ""
    links = {link.name: link for link in robot.links}
    joint_of = {j.child: j for j in robot.joints}
    for i in range(1, model.njoints):
        name = model.names[i]
        joint = next((j for j in robot.joints if j.name == name), None)
        if joint is None:
            raise URDFError(source, f"Pinocchio has a joint the URDF lacks{said}", element=name)
        _compare(source, name, "placement", model.jointPlacements[i],
                 _placement_to_parent_joint(joint, joint_of), said)
        _compare_axis_and_limits(source, name, model, i, joint, said)
        expected = _body_inertia(joint.child, links, robot, source, said)
        got = model.inertias[i]
        for field, a, b in (("mass", got.mass, expected.mass), ("centre of mass", got.lever,
                             expected.lever), ("inertia", got.inertia, expected.inertia)):
            if not np.all(np.isfinite(b)):  # finite inputs whose products overflow
                raise URDFError(source, f"its <inertial> numbers are too large: the {field} "
                                f"about the joint is not finite (mass {expected.mass:g} kg, "
                                f"centre of mass {expected.lever.tolist()} m){said}",
                                element=joint.child)
            if not np.allclose(a, b, rtol=_TOL, atol=_TOL):
                raise URDFError(source, f"Pinocchio's {field} {np.round(a, 9).tolist()} is not "
                                f"the URDF's {np.round(b, 9).tolist()}{said}",
                                element=joint.child)
    _compare_frame_names(source, model, robot, said)
    if chatter:  # everything matched, yet the parser complained: say so rather than hide it
        raise URDFError(source, f"Pinocchio's URDF parser reported a problem{said}")
    return model


def checked_model(text: str, source: str,
                  tip_frame: str | None = None) -> tuple[UrdfSummary, pin.Model]:
    """The validated summary of ``text`` and Pinocchio's model of it, checked.

    A validation found in the cache (same key, :func:`~planar_ctrl.arm.validation_cache.
    validation_key`) is reused when the model built now has the digest recorded then
    and Pinocchio's parser printed nothing; its summary then has no ``robot``.
    Otherwise ``text`` is validated and checked in full, and a success is stored.

    Raises:
        URDFError: As :func:`~planar_ctrl.arm.urdf_check.validate_urdf` and
            :func:`build_checked` (errors are never cached).
    """
    key = validation_key(text, tip_frame)
    cached = load_validation(key)
    if cached is not None:
        model = _rebuilt(text, cached)
        if model is not None:
            return UrdfSummary(cached.robot_name, cached.moving_joints, cached.link_names), model
    summary = validate_urdf(text, source, tip_frame=tip_frame)
    model = build_checked(text, source, summary.robot)
    digest = model_digest(model)
    if digest is not None:
        store_validation(key, CachedValidation(summary.robot_name, summary.moving_joints,
                                               summary.link_names, digest))
    return summary, model


def _rebuilt(text: str, cached: CachedValidation) -> pin.Model | None:
    """Pinocchio's model of ``text`` if it is the one validated, else ``None`` (a miss)."""
    with captured_stderr() as chatter:
        try:
            model = pin.buildModelFromXML(text)
        except Exception:  # the full path below reports it properly
            return None
    if chatter or model_digest(model) != cached.model_digest:
        return None
    return model


def model_digest(model: pin.Model) -> str | None:
    """sha256 of every number and name :func:`build_checked` compared (joint names, types,
    axes, placements, limits, body inertias, frames), or ``None`` for a joint it cannot read.

    Equal digests mean the same model, as built by the same Pinocchio: the bytes of the
    float64 values are hashed, not rounded ones.
    """
    from .plane import joint_axis

    h = hashlib.sha256()

    def numbers(*values: Any) -> None:
        for v in values:
            h.update(np.ascontiguousarray(v, dtype=np.float64).tobytes())

    h.update(f"{model.nq} {model.nv} {model.njoints}\0".encode())
    for i in range(1, model.njoints):
        joint = model.joints[i]
        h.update(f"{model.names[i]}\0{joint.shortname()}\0{model.parents[i]}\0".encode())
        try:
            axis = joint_axis(joint, model.names[i], "<model>")
        except URDFError:
            return None
        inertia = model.inertias[i]
        numbers(axis, model.jointPlacements[i].homogeneous, inertia.mass, inertia.lever,
                inertia.inertia)
    numbers(model.lowerPositionLimit, model.upperPositionLimit, model.effortLimit,
            model.velocityLimit)
    for frame in model.frames:
        h.update(f"{frame.name}\0{int(frame.type)}\0{frame.parentJoint}\0".encode())
        numbers(frame.placement.homogeneous)
    return h.hexdigest()


def _placement_to_parent_joint(joint: Any, joint_of: dict[str, Any]) -> pin.SE3:
    """The joint's frame in its parent joint's frame, through the fixed joints between."""
    placement = _se3(joint.origin)
    link = joint.parent
    while link in joint_of and joint_of[link].type == "fixed":
        placement = _se3(joint_of[link].origin) * placement
        link = joint_of[link].parent
    return placement


def _body_inertia(link_name: str, links: dict[str, Any], robot: Any, source: str,
                  said: str) -> pin.Inertia:
    """The inertia of a link and of every link fixed to it, in the link's frame."""
    total = pin.Inertia.Zero()
    stack = [(link_name, pin.SE3.Identity())]
    while stack:
        name, placement = stack.pop()
        inertial = links[name].inertial
        if inertial is not None and inertial.mass is not None:
            raw = np.asarray(np.eye(4) if inertial.origin is None else inertial.origin, float)
            tensor = np.asarray(inertial.inertia, dtype=float)
            if not (np.all(np.isfinite(raw)) and np.all(np.isfinite(tensor))
                    and np.isfinite(inertial.mass)):
                raise URDFError(source, f"its <inertial> holds a non-finite number (origin "
                                f"{raw[:3, 3].tolist()}){said}", element=name)
            origin = _se3(raw)
            try:
                local = pin.Inertia(float(inertial.mass), origin.translation,
                                    origin.rotation @ tensor @ origin.rotation.T)
            except (RuntimeError, ValueError) as err:
                raise URDFError(source, f"its <inertial> is not an inertia: {err}{said}",
                                element=name) from err
            total += placement.act(local)
        for j in robot.joints:
            if j.parent == name and j.type == "fixed":
                stack.append((j.child, placement * _se3(j.origin)))
    return total


def _compare_axis_and_limits(source: str, name: str, model: pin.Model, i: int, joint: Any,
                             said: str) -> None:
    """The joint turns about the URDF's axis, within the URDF's limits."""
    from .plane import joint_axis

    axis = np.asarray(joint.axis if joint.axis is not None else (1.0, 0.0, 0.0), dtype=float)
    axis = axis / np.linalg.norm(axis)
    got = joint_axis(model.joints[i], name, source)
    if not np.allclose(got, axis, rtol=_TOL, atol=_TOL):
        raise URDFError(source, f"Pinocchio's axis {np.round(got, 9).tolist()} is not the "
                        f"URDF's {np.round(axis, 9).tolist()}{said}", element=name)
    limit = joint.limit
    if joint.type != "revolute" or limit is None or limit.lower is None or limit.upper is None:
        return
    iq = model.joints[i].idx_q
    got_lim = (float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq]))
    if not np.allclose(got_lim, (limit.lower, limit.upper), rtol=_TOL, atol=_TOL):
        raise URDFError(source, f"Pinocchio's limits {got_lim} are not the URDF's "
                        f"{(limit.lower, limit.upper)}{said}", element=name)


def _compare_frame_names(source: str, model: pin.Model, robot: Any, said: str) -> None:
    """Every URDF link is a Pinocchio body frame and every joint a joint frame, by name
    (a tip frame is looked up by these names)."""
    kinds = {pin.FrameType.BODY: "link", pin.FrameType.JOINT: "joint",
             pin.FrameType.FIXED_JOINT: "joint"}
    frames = {(kinds[f.type], f.name) for f in model.frames if f.type in kinds}
    wanted = [("link", link.name) for link in robot.links]
    wanted += [("joint", j.name) for j in robot.joints]
    for kind, name in wanted:
        if (kind, name) not in frames:
            raise URDFError(source, f"Pinocchio has no frame for the URDF's {kind}{said}",
                            element=name)


def _compare(source: str, name: str, field: str, got: pin.SE3, expected: pin.SE3,
             said: str) -> None:
    a, b = got.homogeneous, expected.homogeneous
    if not (np.all(np.isfinite(b)) and np.allclose(a, b, rtol=_TOL, atol=_TOL)):
        raise URDFError(source, f"Pinocchio's joint {field} is not the URDF's origin "
                        f"{np.round(b[:3, 3], 9).tolist()}{said}", element=name)
