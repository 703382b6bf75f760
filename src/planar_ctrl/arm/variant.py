"""The plant's arm when it is not the controller's: another payload, scaled masses and
inertias, another armature, or another URDF of the same joint structure.

The controller keeps the nominal :class:`~planar_ctrl.arm.model.ArmModel`; the plant
simulates the arm :func:`plant_arm` builds (issue 21, "plant vs model").
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import URDFError
from .model import ArmModel

__all__ = ["arm_numbers", "check_same_structure", "plant_arm"]


def _joints(arm: ArmModel) -> list[tuple[str, str]]:
    m = arm.model
    return [(m.names[i], m.joints[i].shortname()) for i in range(1, m.njoints)]


def check_same_structure(nominal: ArmModel, other: ArmModel) -> None:
    """Refuse ``other`` unless it has ``nominal``'s nv, joint names and joint types.

    Raises:
        URDFError: Naming the first difference.
    """
    if other.nv != nominal.nv:
        raise URDFError(other.source, f"plant.urdf has {other.nv} joints, the controller's "
                        f"arm {nominal.nv}: the plant must have the same joint structure")
    for (n0, k0), (n1, k1) in zip(_joints(nominal), _joints(other), strict=True):
        if n0 != n1 or k0 != k1:
            raise URDFError(other.source, f"plant.urdf joint {n1!r} ({k1}) where the "
                            f"controller's arm has {n0!r} ({k0}): the plant must have the "
                            "same joint structure", element=n1)


def _scaled(inertia: pin.Inertia, mass_scale: float, inertia_scale: float) -> pin.Inertia:
    """``inertia`` with its mass times ``mass_scale`` and its rotational inertia about its
    centre of mass times ``inertia_scale`` (the centre of mass stays)."""
    return pin.Inertia(mass_scale * inertia.mass, np.array(inertia.lever),
                       inertia_scale * np.array(inertia.inertia))


def plant_arm(nominal: ArmModel, *, urdf: str | Path | None = None, payload: float | None = None,
              mass_scale: float = 1.0, inertia_scale: float = 1.0,
              armature: Sequence[float] | np.ndarray | None = None) -> ArmModel:
    """The plant's arm: ``nominal`` (the same object when nothing differs) or a new one.

    Args:
        urdf: Another URDF (same nv, joint names and types); ``None``: the nominal URDF.
        payload: Tip payload [kg]; ``None``: the nominal payload.  Not scaled.
        mass_scale: Every link's mass times this [-].
        inertia_scale: Every link's rotational inertia (about its centre of mass) times this.
        armature: Rotor inertia per joint [kg m^2], (nv,); ``None``: the URDF's (model.armature).

    Raises:
        URDFError: ``urdf`` does not load or has another joint structure.
    """
    pay = nominal.payload if payload is None else float(payload)
    if (urdf is None and pay == nominal.payload and mass_scale == 1.0
            and inertia_scale == 1.0 and armature is None):
        return nominal
    if urdf is None:
        arm = ArmModel.from_urdf(urdf_text=nominal.urdf_text, tip_frame=nominal.tip_frame,
                                 gravity=nominal.gravity, payload=pay)
        arm.source = nominal.source
    else:
        try:
            arm = ArmModel.from_urdf(urdf, tip_frame=nominal.tip_frame, gravity=nominal.gravity,
                                     payload=pay)
        except URDFError:  # no frame of the nominal tip's name: its own tip, found by rule
            arm = ArmModel.from_urdf(urdf, tip_frame="auto", gravity=nominal.gravity,
                                     payload=pay)
        check_same_structure(nominal, arm)
    model = arm.model
    if mass_scale != 1.0 or inertia_scale != 1.0:
        tip = model.frames[arm.tip_id]
        point = pin.Inertia(pay, np.zeros(3), np.zeros((3, 3)))
        load = tip.placement.act(point) if pay > 0.0 else None
        for i in range(1, model.njoints):
            links = model.inertias[i] - load if (load is not None and i == tip.parentJoint) \
                else model.inertias[i]
            scaled = _scaled(links, mass_scale, inertia_scale)
            model.inertias[i] = scaled + load if (load is not None and i == tip.parentJoint) \
                else scaled
    if armature is not None:
        model.armature = np.array(armature, dtype=float)
    arm.data = model.createData()
    return arm


def arm_numbers(arm: ArmModel) -> dict[str, object]:
    """An arm's dynamic numbers as JSON (what a recording keeps of each arm)."""
    m = arm.model
    return {"source": arm.source, "payload": arm.payload,
            "mass": [float(m.inertias[i].mass) for i in range(1, m.njoints)],
            "com": [np.asarray(m.inertias[i].lever, dtype=float).tolist()
                    for i in range(1, m.njoints)],
            "inertia_zz": [float(m.inertias[i].inertia[2, 2]) for i in range(1, m.njoints)],
            "armature": np.asarray(m.armature, dtype=float).tolist(),
            "damping": np.asarray(m.damping, dtype=float).tolist(),
            "friction": np.asarray(m.friction, dtype=float).tolist()}
