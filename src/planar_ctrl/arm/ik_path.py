"""Inverse kinematics of a whole sampled path at once (the joint reference's IK).

:func:`ik_path` gives what calling :func:`~planar_ctrl.arm.kinematics.inverse_kinematics`
on every sample in turn, each seeded by the previous sample's answer, gives
(:func:`ik_path_per_sample`, kept as the tests' oracle), without the per-sample
Python work:

* **Closed form** (2R and 3R arms with ``geometry.closed_form``): eq. 1-5, the 3R
  mapping of the tip yaw to link 3's direction, the elbow branches and the URDF
  offsets (:func:`~planar_ctrl.arm.kinematics.ik_geometric` and its mapping) for all N
  samples in numpy, operation for operation, so q agrees to round-off (numpy's and
  libm's sin, cos, atan2 and acos may differ in the last bit); the orientation is
  wrapped by :func:`wrap_angles`, bit for bit ``math.remainder``.
* **The forward-kinematics check.**  The per-sample path checks every answer by
  Pinocchio's forward kinematics (tip within 1e-8) and, where the closed form misses,
  falls back to numeric IK; the check is there to catch a closed form that disagrees
  with the model.  With the compiled extension every sample is checked, by
  Pinocchio's C++ forward kinematics on the same model (a few milliseconds for
  20,001 samples).  Without it, Pinocchio's Python bindings check 17 evenly spaced
  samples, and every sample if any of them misses: a closed form that disagrees
  with the model (a misread offset or length) misses along the whole path, not at
  isolated samples, and ``tests/test_ik_path.py`` checks the batch closed form
  against forward kinematics at every sample of every task on every test arm.
* **Numeric IK** (other arms): the damped least squares of
  :func:`~planar_ctrl.arm.ik_numeric.solve_seeded` along the path, sample k seeded by
  sample k-1's solution.  With the extension it runs in C++
  (``native/src/ik.hpp``: the same steps, damping schedule and tolerance, on
  Pinocchio's C++ forward kinematics and Jacobian, each sum in the order numpy's
  OpenBLAS kernels take it), agreeing bit for bit where numpy runs on those kernels
  (x86-64 with FMA) and to round-off elsewhere; without it, a loop over the Python
  solve itself, so the answer is bit for bit the per-sample path's.
* **Exceptional samples** -- the first sample of a numeric path (no seed), a sample
  whose seeded solve fails, whose closed form misses the check, that is out of the
  closed form's annulus or that is not finite -- get what the per-sample path gives
  them: the multi-seed solve of :func:`~planar_ctrl.arm.ik_numeric.multi_seed` (with
  the compiled seeded solve where the extension is built), and where that fails, or
  for the closed form's exceptions, :func:`~planar_ctrl.arm.kinematics.inverse_kinematics`
  itself, seeded as the per-sample path seeds it.  So the fallbacks, and the
  :class:`~planar_ctrl.errors.UnreachableError` (or
  :class:`~planar_ctrl.errors.ConfigError`) naming the first bad sample, are the
  per-sample path's own, message included.

:func:`ik_point` is the same for one target without a seed (the task's waypoint
checks).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from .. import native
from ..errors import ConfigError
from .fk_batch import native_spec, tip_poses
from .ik_numeric import IK_MAX_ITER, IK_MAX_STEP, IK_TOL, multi_seed, solve_seeded, task_rows
from .kinematics import ELBOWS, Elbow, inverse_kinematics, wrist_annulus
from .model import ArmModel, LinkGeometry

__all__ = ["closed_form_batch", "ik_path", "ik_path_per_sample", "ik_point", "wrap_angles"]

_TWO_PI = 2.0 * math.pi
_FK_TOL = 1e-8  # kinematics._reaches' tolerance [m], [rad]
_EDGE_TOL = 1e-12  # kinematics' annulus-edge tolerance [m]
_SPOT_CHECKS = 17


def wrap_angles(a: np.ndarray) -> np.ndarray:
    """``math.remainder(a, 2 pi)`` of each finite entry, bit for bit [rad]; a copy.

    Non-finite entries are left as they are (the per-sample path refuses them first).
    """
    out = np.array(a, dtype=float)
    # remainder(a, 2 pi) is a itself for |a| <= pi; only the rest needs computing.
    big = np.isfinite(out) & (np.abs(out) > math.pi)
    if big.any():
        out[big] = [math.remainder(v, _TWO_PI) for v in out[big].tolist()]
    return out


def _targets(targets: np.ndarray) -> np.ndarray:
    x = np.asarray(targets, dtype=float)
    if x.ndim != 2 or x.shape[1] != 3:
        raise ConfigError("targets", list(x.shape), "an (N, 3) array of (x, y, phi) [m, m, rad]")
    return x


def ik_path_per_sample(arm: ArmModel, targets: np.ndarray, elbow: Elbow = "up") -> np.ndarray:
    """Joint angles [rad] (N, nq) for tip poses ``targets`` (N, 3), one
    :func:`~planar_ctrl.arm.kinematics.inverse_kinematics` call per sample, each seeded by
    the previous answer: the reference :func:`ik_path` is tested against.

    Raises:
        UnreachableError: A sample is out of reach (the first one is named).
        ConfigError: A sample is not finite, or an unknown ``elbow`` (closed form).
    """
    x = _targets(targets)
    q = np.empty((x.shape[0], arm.nq))  # (N, nq)
    for k in range(x.shape[0]):
        # Seeded by the previous sample: closed-loop IK along the path where it is numeric.
        q[k] = inverse_kinematics(arm, x[k], elbow=elbow, seed=q[k - 1] if k else None)
    return q


def ik_path(arm: ArmModel, targets: np.ndarray, elbow: Elbow = "up") -> np.ndarray:
    """Joint angles [rad] (N, nq) for tip poses ``targets`` (N, 3) = (x, y, phi) [m, m, rad]:
    :func:`ik_path_per_sample`'s answer, to round-off, computed for all samples at once
    (see the module).

    Raises:
        UnreachableError: A sample is out of reach; the first one is named, with the
            message the per-sample path gives.
        ConfigError: A sample is not finite, or an unknown ``elbow`` (closed form).
    """
    x = _targets(targets)
    closed = arm.nq in (2, 3) and arm.geometry.closed_form
    if x.shape[0] == 0 or (closed and elbow not in ELBOWS):
        return ik_path_per_sample(arm, x, elbow)  # nothing to do, or its error to raise
    t = x.copy()  # (N, 3): the targets as the per-sample path solves for them
    t[:, 2] = wrap_angles(x[:, 2])
    finite = np.isfinite(x).all(axis=1)  # (N,)
    spec = native_spec(arm)
    if closed:
        return _closed_form_path(arm, x, t, finite, elbow, spec)
    return _numeric_path(arm, x, t, finite, elbow, spec)


# ---------------------------------------------------------------- closed form
def _geometric(x: np.ndarray, y: np.ndarray, phi: np.ndarray, a1: float, a2: float, a3: float,
               elbow: Elbow) -> tuple[np.ndarray, np.ndarray]:
    """ik_geometric on arrays: theta (N, 3) and whether the wrist is in the annulus (N,)."""
    xw = x - a3 * np.cos(phi)
    yw = y - a3 * np.sin(phi)
    r2 = xw * xw + yw * yw
    r = np.sqrt(r2)
    r_min, r_max = wrist_annulus(a1, a2)
    inside = ~((r > r_max + _EDGE_TOL) | (r < r_min - _EDGE_TOL) | (r == 0.0))
    c2 = np.minimum(1.0, np.maximum(-1.0, (r2 - a1 * a1 - a2 * a2) / (2.0 * a1 * a2)))  # eq. 1
    beta = np.arctan2(yw, xw)  # eq. 2
    cpsi = np.minimum(1.0, np.maximum(-1.0, (r2 + a1 * a1 - a2 * a2) / (2.0 * a1 * r)))  # eq. 3
    psi = np.arccos(cpsi)
    if elbow == "up":
        theta2, theta1 = -np.arccos(c2), beta + psi  # eq. 4 as printed
    else:
        theta2, theta1 = np.arccos(c2), beta - psi
    theta3 = phi - theta1 - theta2  # eq. 5
    return np.column_stack([theta1, theta2, theta3]), inside


def _from_geometric(theta: np.ndarray, geo: LinkGeometry) -> np.ndarray:
    """kinematics._from_geometric on rows: link-direction increments (N, n) to q (N, n)."""
    absolute = np.cumsum(theta, axis=1)  # direction of each link in the world
    q = np.empty_like(theta)
    frame_angle = np.zeros(theta.shape[0])
    for i in range(theta.shape[1]):
        q[:, i] = absolute[:, i] - geo.link_angles[i] - geo.joint_yaws[i] - frame_angle
        frame_angle = frame_angle + (geo.joint_yaws[i] + q[:, i])
    return q


def closed_form_batch(arm: ArmModel, targets: np.ndarray, elbow: Elbow
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 1-5 for every row of ``targets`` (N, 3) (phi already wrapped) on a 2R or 3R arm.

    Returns:
        ``(q, inside)``: joint angles (N, nq) [rad] and, (N,), whether the sample's wrist
        lies in the annulus (where it does not, that row of q is meaningless).
    """
    geo = arm.geometry
    x = targets[:, 0] - geo.base[0]
    y = targets[:, 1] - geo.base[1]
    with np.errstate(all="ignore"):  # rows outside the annulus are flagged, not used
        if arm.nq == 3:
            # Eq. 5 works with link 3's direction (kinematics._closed_form).
            link3 = targets[:, 2] - geo.tip_yaw + geo.link_angles[2]
            a1, a2, a3 = geo.lengths
            theta, inside = _geometric(x, y, link3, a1, a2, a3, elbow)
            return _from_geometric(theta, geo), inside
        if arm.nq == 2:
            theta, inside = _geometric(x, y, np.zeros_like(x), geo.lengths[0], geo.lengths[1],
                                       0.0, elbow)
            return _from_geometric(theta[:, :2], geo), inside
    raise ConfigError("arm.nq", arm.nq, "2 or 3 joints for the closed form")


def _fk_misses(arm: ArmModel, q: np.ndarray, t: np.ndarray, spec: dict[str, Any] | None
               ) -> np.ndarray:
    """kinematics._reaches negated for rows of q (M, nq) and targets t (M, 3): (M,) bool."""
    rows = [0, 1, 2] if arm.nq >= 3 else [0, 1]

    def misses(idx: np.ndarray) -> np.ndarray:
        err = t[idx][:, rows] - tip_poses(arm, q[idx], spec)[:, rows]
        if len(rows) == 3:
            err[:, 2] = wrap_angles(err[:, 2])
        return ~(np.abs(err).max(axis=1) < _FK_TOL)

    every = np.arange(q.shape[0])
    if spec is not None or q.shape[0] <= _SPOT_CHECKS:
        return misses(every)
    spots = np.unique(np.linspace(0, q.shape[0] - 1, _SPOT_CHECKS).round().astype(int))
    if not misses(spots).any():
        return np.zeros(q.shape[0], dtype=bool)
    return misses(every)


def _closed_form_path(arm: ArmModel, x: np.ndarray, t: np.ndarray, finite: np.ndarray,
                      elbow: Elbow, spec: dict[str, Any] | None) -> np.ndarray:
    q, inside = closed_form_batch(arm, t, elbow)  # (N, nq), (N,)
    good = finite & inside
    special = ~good
    special[good] = _fk_misses(arm, q[good], t[good], spec)
    for k in np.flatnonzero(special):  # ascending: each seed q[k - 1] is final
        q[k] = inverse_kinematics(arm, x[k], elbow=elbow, seed=q[k - 1] if k else None)
    return q


# ------------------------------------------------------------------- numeric
class _NativeDLS:
    """solve_seeded's compiled twin (native/src/ik.hpp) on one arm."""

    def __init__(self, arm: ArmModel, spec: dict[str, Any]) -> None:
        self._core = native.load()
        self._spec = spec
        self._rows = len(task_rows(arm))

    def path(self, t: np.ndarray, seed: np.ndarray, out: np.ndarray) -> int:
        """Solves targets t (M, 3) in turn from seed (nv,) into out (M, nv); how many did."""
        q, done = self._core.ik_path(self._spec, t, seed, self._rows, IK_TOL, IK_MAX_ITER,
                                     IK_MAX_STEP)
        out[:done] = np.asarray(q)[:done]
        return int(done)

    def one(self, target: np.ndarray, seed: np.ndarray) -> np.ndarray | None:
        """One seeded solve of target (3,), or ``None``."""
        q = np.empty((1, seed.size))
        return q[0] if self.path(target[None, :], seed, q) else None

    def fresh(self, target: np.ndarray, elbow: str, nv: int) -> np.ndarray | None:
        """The multi-seed solve of ik_numeric (no seed), or ``None``."""
        return multi_seed(lambda s: self.one(target, s), nv, elbow)


def _python_path(arm: ArmModel, t: np.ndarray, seed: np.ndarray, out: np.ndarray) -> int:
    rows = task_rows(arm)
    q = seed
    for i in range(t.shape[0]):
        solved = solve_seeded(arm, t[i], q, rows)
        if solved is None:
            return i
        out[i] = q = solved
    return t.shape[0]


def ik_point(arm: ArmModel, target: Sequence[float], elbow: Elbow = "up") -> np.ndarray:
    """``inverse_kinematics(arm, target, elbow)`` (no seed), its multi-seed numeric solve in
    C++ where the extension is built (the answer agrees to round-off), shape (nq,) [rad].

    Raises:
        UnreachableError: As inverse_kinematics (its own message).
        ConfigError: As inverse_kinematics.
    """
    t = np.asarray(target, dtype=float).ravel()
    closed = arm.nq in (2, 3) and arm.geometry.closed_form
    spec = None if closed or t.shape != (3,) or not np.isfinite(t).all() else native_spec(arm)
    if spec is not None:
        t = t.copy()
        t[2] = math.remainder(float(t[2]), _TWO_PI)
        q = _NativeDLS(arm, spec).fresh(t, elbow, arm.nv)
        if q is not None:
            return q
    return inverse_kinematics(arm, target, elbow=elbow)


def _numeric_path(arm: ArmModel, x: np.ndarray, t: np.ndarray, finite: np.ndarray,
                  elbow: Elbow, spec: dict[str, Any] | None) -> np.ndarray:
    n = x.shape[0]
    q = np.empty((n, arm.nq))  # (N, nq)
    dls = _NativeDLS(arm, spec) if spec is not None else None
    bad = np.flatnonzero(~finite)
    k = 0
    while k < n:
        # The first sample, one whose seeded solve failed, or a non-finite one: the
        # per-sample path's multi-seed solve, its error if that fails too.
        q_k = dls.fresh(t[k], elbow, arm.nv) if dls is not None and finite[k] else None
        if q_k is None:
            q_k = inverse_kinematics(arm, x[k], elbow=elbow, seed=q[k - 1] if k else None)
        q[k] = q_k
        k += 1
        after = bad[bad >= k]
        end = int(after[0]) if after.size else n
        if k < end:
            seed = q[k - 1]
            if dls is not None:
                k += dls.path(t[k:end], seed, q[k:end])
            else:
                k += _python_path(arm, t[k:end], seed, q[k:end])
    return q
