"""Tip poses and Jacobians of many configurations at once, on Pinocchio.

With the compiled extension (:mod:`planar_ctrl.native`) the loop over the
configurations runs in C++ on the same Pinocchio model the compiled plant uses
(:func:`planar_ctrl.arm.native_spec.model_spec`): the same algorithms as
:meth:`~planar_ctrl.arm.model.ArmModel.tip_pose` and
:meth:`~planar_ctrl.arm.model.ArmModel.tip_jacobian`, with the same results (the tests
compare them).  Without it, or for joints the compiled model does not have, the
loop calls those methods per configuration.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from .. import native
from ..errors import ConfigError
from .model import ArmModel
from .native_spec import model_spec

__all__ = ["native_spec", "tip_jacobians", "tip_poses"]

_FUNCTIONS = ("ik_path", "tip_poses", "tip_jacobians")  # what the callers use from _core


def native_spec(arm: ArmModel) -> dict[str, Any] | None:
    """The compiled model's spec of ``arm``, or ``None`` if the extension cannot model it.

    ``None`` when the extension is not built, is a build older than its kinematics
    functions (an in-place build left from before them: the Python loops then run), or
    a joint is not a revolute joint about z (the only kind the compiled model has;
    :func:`planar_ctrl.arm.plane.planarize` gives every loaded arm such joints).
    """
    model = arm.model
    kinds = [model.joints[i].shortname() for i in range(1, model.njoints)]
    if any(k != "JointModelRZ" for k in kinds) or model.nq != model.nv:
        return None
    if not native.available() or not all(hasattr(native.load(), f) for f in _FUNCTIONS):
        return None
    return model_spec(arm)


def _configs(arm: ArmModel, q: np.ndarray) -> np.ndarray:
    qs = np.ascontiguousarray(q, dtype=float)
    if qs.ndim != 2 or qs.shape[1] != arm.nq:
        raise ConfigError("q", list(qs.shape), f"an (N, {arm.nq}) array of joint angles [rad]")
    return qs


def tip_poses(arm: ArmModel, q: np.ndarray, spec: dict[str, Any] | None = None) -> np.ndarray:
    """Tip poses ``(x [m], y [m], phi [rad])`` of configurations ``q`` (N, nq), shape (N, 3).

    Args:
        spec: :func:`native_spec` of ``arm`` if the caller has it (else looked up).
    """
    return _each(arm, q, spec, "tip_poses", arm.tip_pose, (3,))


def tip_jacobians(arm: ArmModel, q: np.ndarray, spec: dict[str, Any] | None = None
                  ) -> np.ndarray:
    """Planar tip Jacobians, rows ``(vx, vy, wz)``, of configurations ``q`` (N, nq),
    shape (N, 3, nv) (LOCAL_WORLD_ALIGNED, as :meth:`ArmModel.tip_jacobian`).

    Args:
        spec: :func:`native_spec` of ``arm`` if the caller has it (else looked up).
    """
    return _each(arm, q, spec, "tip_jacobians", arm.tip_jacobian, (3, arm.nv))


def _each(arm: ArmModel, q: np.ndarray, spec: dict[str, Any] | None, compiled: str,
          one: Callable[[np.ndarray], np.ndarray], shape: tuple[int, ...]) -> np.ndarray:
    """``compiled`` of the extension on every row of ``q``, else ``one`` row by row."""
    qs = _configs(arm, q)
    spec = native_spec(arm) if spec is None else spec
    if spec is not None:
        return np.asarray(getattr(native.load(), compiled)(spec, qs))
    out = np.empty((qs.shape[0], *shape))
    for k, qk in enumerate(qs):
        out[k] = one(qk)
    return out
