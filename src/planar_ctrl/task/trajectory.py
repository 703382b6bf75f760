"""Reference trajectories: quintic segments (eq. 6), multi-segment paths, the circle.

A :class:`CartesianPath` gives the tip reference ``(x, y, phi)`` and its first two
time derivatives at any time.  :func:`joint_reference` turns it into joint
references either as the paper does (IK per sample, q-dot and q-double-dot by
numerical differentiation) or analytically through Pinocchio's Jacobian.  The IK
of all samples is solved at once (:mod:`planar_ctrl.arm.ik_path`) and the result
cached per process (:mod:`planar_ctrl.task.reference_cache`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np

from ..arm.fk_batch import tip_jacobians
from ..arm.ik_path import ik_path, ik_path_per_sample
from ..arm.kinematics import Elbow
from ..arm.model import ArmModel
from ..errors import ConfigError
from .reference_cache import cache_get, cache_put, reference_key

__all__ = [
    "DIFF_METHODS",
    "CartesianPath",
    "CartesianSample",
    "CircleSegment",
    "JointReference",
    "Segment",
    "joint_reference",
    "quintic_coefficients",
    "quintic_profile",
]

DIFF_METHODS: tuple[str, ...] = ("numerical", "jacobian")


def quintic_coefficients(p0: float, p1: float, T: float) -> np.ndarray:
    """Coefficients c0..c5 of eq. 6 for a rest-to-rest move p0 -> p1 in T [s], shape (6,)."""
    if not (T > 0 and math.isfinite(T)):
        raise ConfigError("duration", T, "a finite time > 0 [s]")
    d = p1 - p0
    return np.array([p0, 0.0, 0.0, 10.0 * d / T**3, -15.0 * d / T**4, 6.0 * d / T**5])


def quintic_profile(t: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Normalised rest-to-rest time law s(t) in [0, 1] and its derivatives, for 0 <= t <= T."""
    if not (T > 0 and math.isfinite(T)):
        raise ConfigError("duration", T, "a finite time > 0 [s]")
    tau = np.clip(np.asarray(t, dtype=float) / T, 0.0, 1.0)
    s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    ds = 30.0 * tau**2 * (1.0 - tau) ** 2 / T
    dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / T**2
    return s, ds, dds


class CartesianSample(NamedTuple):
    """Tip reference at sample times: pose, velocity, acceleration, each (N, 3)."""

    x: np.ndarray
    xd: np.ndarray
    xdd: np.ndarray


@dataclass(frozen=True)
class Segment:
    """Straight quintic move of (x, y, phi) from ``start`` to ``end`` in ``duration`` [s]."""

    start: tuple[float, float, float]
    end: tuple[float, float, float]
    duration: float

    def __post_init__(self) -> None:
        _check_pose("segment.start", self.start)
        _check_pose("segment.end", self.end)
        if not (self.duration > 0 and math.isfinite(self.duration)):
            raise ConfigError("segment.duration", self.duration, "a finite time > 0 [s]")

    def sample(self, t: np.ndarray) -> CartesianSample:
        """Reference at local times ``t`` (N,) in [0, duration]."""
        s, ds, dds = quintic_profile(t, self.duration)
        d = np.subtract(self.end, self.start)  # (3,)
        return CartesianSample(np.add(self.start, np.outer(s, d)), np.outer(ds, d),
                               np.outer(dds, d))


@dataclass(frozen=True)
class CircleSegment:
    """Circle of ``radius`` [m] about ``center``, from ``start_angle`` [rad] through
    ``sweep`` [rad] (positive: counter-clockwise) with a quintic time law on the angle;
    ``phi`` is the constant tip orientation [rad]."""

    center: tuple[float, float]
    radius: float
    start_angle: float
    sweep: float
    duration: float
    phi: float = 0.0

    def __post_init__(self) -> None:
        if not (self.radius > 0 and math.isfinite(self.radius)):
            raise ConfigError("circle.radius", self.radius, "a finite length > 0 [m]")
        if not (self.duration > 0 and math.isfinite(self.duration)):
            raise ConfigError("circle.duration", self.duration, "a finite time > 0 [s]")
        for name in ("start_angle", "sweep", "phi"):
            if not math.isfinite(getattr(self, name)):
                raise ConfigError(f"circle.{name}", getattr(self, name), "a finite angle [rad]")

    @property
    def start(self) -> tuple[float, float, float]:
        """Pose at the start of the circle."""
        return self._pose(self.start_angle)

    @property
    def end(self) -> tuple[float, float, float]:
        """Pose at the end of the circle."""
        return self._pose(self.start_angle + self.sweep)

    def _pose(self, angle: float) -> tuple[float, float, float]:
        return (self.center[0] + self.radius * math.cos(angle),
                self.center[1] + self.radius * math.sin(angle), self.phi)

    def sample(self, t: np.ndarray) -> CartesianSample:
        """Reference at local times ``t`` (N,) in [0, duration]."""
        s, ds, dds = quintic_profile(t, self.duration)
        th = self.start_angle + self.sweep * s
        w = self.sweep * ds
        al = self.sweep * dds
        c, sn, r = np.cos(th), np.sin(th), self.radius
        zeros = np.zeros_like(th)
        x = np.column_stack([self.center[0] + r * c, self.center[1] + r * sn, zeros + self.phi])
        xd = np.column_stack([-r * sn * w, r * c * w, zeros])
        xdd = np.column_stack([-r * (c * w**2 + sn * al), r * (-sn * w**2 + c * al), zeros])
        return CartesianSample(x, xd, xdd)


def _check_pose(name: str, pose: Sequence[float]) -> None:
    if len(pose) != 3 or not all(math.isfinite(float(p)) for p in pose):
        raise ConfigError(name, pose, "(x, y, phi): three finite numbers [m, m, rad]")


class CartesianPath:
    """Consecutive segments, each starting where the previous one ends.

    Args:
        segments: Straight or circle segments.
        hold: Time [s] to hold the last pose after the last segment.

    Raises:
        ConfigError: A segment does not start where the previous one ended.
    """

    def __init__(self, segments: Sequence[Segment | CircleSegment], hold: float = 0.0) -> None:
        if not segments:
            raise ConfigError("segments", [], "at least one segment")
        for i in range(1, len(segments)):
            if not np.allclose(segments[i - 1].end, segments[i].start, atol=1e-9):
                raise ConfigError(f"segments[{i}].start", segments[i].start,
                                  f"the end of segment {i - 1}: {segments[i - 1].end}")
        self.segments = tuple(segments)
        self.hold = float(hold)
        self.breaks = np.concatenate([[0.0], np.cumsum([s.duration for s in segments])])

    @property
    def duration(self) -> float:
        """Total duration including the final hold [s]."""
        return float(self.breaks[-1] + self.hold)

    def sample(self, t: np.ndarray) -> CartesianSample:
        """Pose, velocity and acceleration at times ``t`` (N,) [s]; past the end: held."""
        t = np.asarray(t, dtype=float)
        x = np.empty((t.size, 3))
        xd = np.zeros((t.size, 3))
        xdd = np.zeros((t.size, 3))
        idx = np.clip(np.searchsorted(self.breaks, t, side="right") - 1, 0, len(self.segments))
        for i, seg in enumerate(self.segments):
            mask = idx == i
            if mask.any():
                xs = seg.sample(t[mask] - self.breaks[i])
                x[mask], xd[mask], xdd[mask] = xs
        after = idx >= len(self.segments)
        x[after] = self.segments[-1].end
        return CartesianSample(x, xd, xdd)


class JointReference(NamedTuple):
    """Joint references at sample times, each (N, nq)."""

    q: np.ndarray
    v: np.ndarray
    a: np.ndarray


def joint_reference(
    arm: ArmModel,
    cart: CartesianSample,
    dt: float,
    *,
    method: Literal["numerical", "jacobian"] = "numerical",
    elbow: Elbow = "up",
    batch: bool = True,
    cache: bool = True,
) -> JointReference:
    """Joint references for a sampled Cartesian reference.

    ``"numerical"`` (the paper: "higher derivatives are obtained by numerical
    differentiation") differentiates the IK samples with second-order central
    differences (one-sided at the ends).  ``"jacobian"`` uses Pinocchio's tip
    Jacobian: ``v = J^-1 xd`` and ``a = J^-1 (xdd - Jdot v)`` (the pseudo-inverse, the
    minimal joint rates on a redundant arm), with ``Jdot v`` by a central difference
    of ``J`` along the path.

    Args:
        batch: Solve the IK of all samples at once (:func:`planar_ctrl.arm.ik_path.ik_path`);
            ``False`` calls :func:`~planar_ctrl.arm.kinematics.inverse_kinematics` per
            sample, the reference the batch is tested against (agreeing to round-off).
        cache: With ``batch``, keep the result in the per-process cache
            (:mod:`planar_ctrl.task.reference_cache`) and reuse it for the same arm
            kinematics, path, ``dt``, ``method`` and ``elbow``; its arrays are then
            read-only and shared.

    Raises:
        UnreachableError: A sample is out of reach (names it).
        ConfigError: Unknown ``method``.
    """
    if method not in DIFF_METHODS:
        raise ConfigError("traj.diff", method, f"one of {list(DIFF_METHODS)}")
    if not batch:
        return _joint_reference(arm, cart, dt, method, elbow, batch=False)
    if not cache:
        return _joint_reference(arm, cart, dt, method, elbow, batch=True)
    arrays = (cart.x,) if method == "numerical" else (cart.x, cart.xd, cart.xdd)
    key = reference_key(arm, arrays, dt, elbow, method)
    found = cache_get(key)
    if found is None:
        found = cache_put(key, _joint_reference(arm, cart, dt, method, elbow, batch=True))
    return JointReference(*found)


def _joint_reference(arm: ArmModel, cart: CartesianSample, dt: float, method: str,
                     elbow: Elbow, *, batch: bool) -> JointReference:
    q = ik_path(arm, cart.x, elbow) if batch else ik_path_per_sample(arm, cart.x, elbow)
    q = np.unwrap(q, axis=0)  # keep the branch continuous across +-pi
    if method == "numerical":
        v = np.asarray(np.gradient(q, dt, axis=0, edge_order=2))
        a = np.asarray(np.gradient(v, dt, axis=0, edge_order=2))
        return JointReference(q, v, a)
    rows = [0, 1, 2] if arm.nq >= 3 else [0, 1]  # (x, y, phi) from 3 joints on; (x, y) for 2R
    if not batch:
        return _jacobian_per_sample(arm, cart, dt, q, rows)
    Js = tip_jacobians(arm, q)[:, rows]  # (N, m, nv)
    # The pseudo-inverse with lstsq's default cut-off (rcond=None): the same solutions.
    pinv = np.linalg.pinv(Js, rcond=max(Js.shape[1:]) * np.finfo(float).eps)  # (N, nv, m)
    v = np.einsum("nij,nj->ni", pinv, cart.xd[:, rows])
    Jdot = np.asarray(np.gradient(Js, dt, axis=0, edge_order=2))
    rhs = cart.xdd[:, rows] - np.einsum("nij,nj->ni", Jdot, v)  # (N, m)
    a = np.einsum("nij,nj->ni", pinv, rhs)
    return JointReference(q, v, a)


def _jacobian_per_sample(arm: ArmModel, cart: CartesianSample, dt: float, q: np.ndarray,
                         rows: list[int]) -> JointReference:
    n = q.shape[0]
    v = np.empty_like(q)
    Js = np.empty((n, len(rows), arm.nv))
    for k in range(n):
        Js[k] = arm.tip_jacobian(q[k])[rows]
        v[k] = np.linalg.lstsq(Js[k], cart.xd[k][rows], rcond=None)[0]
    Jdot = np.asarray(np.gradient(Js, dt, axis=0, edge_order=2))
    a = np.empty_like(q)
    for k in range(n):
        a[k] = np.linalg.lstsq(Js[k], cart.xdd[k][rows] - Jdot[k] @ v[k], rcond=None)[0]
    return JointReference(q, v, a)
