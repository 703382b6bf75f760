"""Tests of planar_ctrl.task.trajectory: quintics (eq. 6), segments, circle, joint references."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from planar_ctrl.arm.model import ArmModel
from planar_ctrl.errors import ConfigError
from planar_ctrl.task.trajectory import (
    CartesianPath,
    CircleSegment,
    Segment,
    joint_reference,
    quintic_coefficients,
    quintic_profile,
)

ROOT = Path(__file__).resolve().parents[1]


@settings(max_examples=50, deadline=None)
@given(p0=st.floats(-5, 5), p1=st.floats(-5, 5), T=st.floats(0.1, 50))
def test_quintic_boundary_conditions_are_exact(p0: float, p1: float, T: float) -> None:
    """Eq. 6 coefficients give p0, p1 and zero velocity/acceleration at both ends."""
    c = quintic_coefficients(p0, p1, T)
    poly = np.polynomial.Polynomial(c)
    assert_allclose([poly(0.0), poly(T)], [p0, p1], atol=1e-9 * (1 + abs(p0) + abs(p1)))
    for d in (poly.deriv(1), poly.deriv(2)):
        assert_allclose([d(0.0), d(T)], [0.0, 0.0], atol=1e-9 * (1 + abs(p1 - p0)))


def test_profile_matches_the_polynomial() -> None:
    """The normalised time law equals the eq. 6 polynomial of a 0 -> 1 move."""
    t = np.linspace(0, 7.0, 101)
    s, ds, dds = quintic_profile(t, 7.0)
    poly = np.polynomial.Polynomial(quintic_coefficients(0.0, 1.0, 7.0))
    assert_allclose(s, poly(t), atol=1e-12)
    assert_allclose(ds, poly.deriv(1)(t), atol=1e-12)
    assert_allclose(dds, poly.deriv(2)(t), atol=1e-12)


def test_multi_segment_path_is_continuous() -> None:
    """Pose, velocity and acceleration are continuous across segment boundaries."""
    path = CartesianPath([Segment((1.5, 0.3, 0.0), (1.95, 0.05, 0.0), 10.0),
                          Segment((1.95, 0.05, 0.0), (1.95, 0.4, 0.0), 10.0)])
    eps = 1e-9
    a = path.sample(np.array([10.0 - eps]))
    b = path.sample(np.array([10.0 + eps]))
    for x, y in zip(a, b, strict=True):
        assert_allclose(x, y, atol=1e-6)
    end = path.sample(np.array([25.0]))
    assert_allclose(end.x[0], (1.95, 0.4, 0.0))
    assert_allclose(end.xd[0], 0.0)


def test_discontinuous_path_is_rejected() -> None:
    """A segment that does not start where the previous ended raises ConfigError."""
    with pytest.raises(ConfigError, match=r"segments\[1\]\.start"):
        CartesianPath([Segment((0, 0, 0), (1, 0, 0), 1.0), Segment((2, 0, 0), (3, 0, 0), 1.0)])


@pytest.mark.parametrize("sweep", [2 * math.pi, -math.pi])
def test_circle_stays_on_radius_and_ends_at_rest(sweep: float) -> None:
    """The circle keeps its radius, starts at (2, 0), and its velocity matches differences."""
    c = CircleSegment((1.5, 0.0), 0.5, 0.0, sweep, 20.0)
    t = np.linspace(0, 20.0, 20001)
    s = c.sample(t)
    assert_allclose(np.hypot(s.x[:, 0] - 1.5, s.x[:, 1]), 0.5, atol=1e-12)
    assert_allclose(s.x[0, :2], (2.0, 0.0), atol=1e-12)
    assert_allclose(s.xd[[0, -1]], 0.0, atol=1e-12)
    fd = np.gradient(s.x[:, :2], t, axis=0)
    assert_allclose(s.xd[1:-1, :2], fd[1:-1], atol=1e-6)
    if sweep > 0:
        assert s.xd[t.size // 8, 1] > 0  # counter-clockwise from (2, 0) goes up


def test_numerical_and_jacobian_joint_references_agree(arm: ArmModel) -> None:
    """IK + numerical differences (the paper) agrees with the analytic Jacobian route."""
    path = CartesianPath([Segment((1.5, 0.3, 0.0), (1.95, 0.05, 0.0), 2.0)])
    dt = 1e-3
    cart = path.sample(np.arange(2001) * dt)
    num = joint_reference(arm, cart, dt, method="numerical")
    jac = joint_reference(arm, cart, dt, method="jacobian")
    assert_allclose(num.q, jac.q, atol=1e-12)
    assert_allclose(num.v, jac.v, atol=1e-5)
    assert_allclose(num.a, jac.a, atol=5e-3)


def test_unknown_differentiation_method_is_rejected(arm: ArmModel) -> None:
    """An unknown traj.diff method lists the valid ones."""
    cart = CartesianPath([Segment((1.5, 0.3, 0.0), (1.6, 0.3, 0.0), 1.0)]).sample(np.zeros(3))
    with pytest.raises(ConfigError, match="numerical"):
        joint_reference(arm, cart, 1e-3, method="spline")  # type: ignore[arg-type]


@pytest.mark.parametrize("urdf, tip", [("urdf/planar_3dof.urdf", "tip"),
                                       ("tests/data/planar_4r.urdf", "tip"),
                                       ("tests/data/planar_2r_xz.urdf", "tip")])
def test_batched_jacobian_route_equals_the_per_sample_lstsq(urdf: str, tip: str) -> None:
    """The stacked pseudo-inverse gives the per-sample lstsq's v and a to round-off."""
    arm = ArmModel.from_urdf(ROOT / urdf, tip_frame=tip)
    home = arm.tip_pose(np.full(arm.nq, 0.4))
    end = arm.tip_pose(np.full(arm.nq, 0.6))
    path = CartesianPath([Segment(tuple(home), (end[0], end[1], home[2]), 2.0)])
    dt = 1e-3
    cart = path.sample(np.arange(2001) * dt)
    batch = joint_reference(arm, cart, dt, method="jacobian", cache=False)
    oracle = joint_reference(arm, cart, dt, method="jacobian", batch=False)
    assert_allclose(batch.q, oracle.q, rtol=0, atol=1e-12)
    assert_allclose(batch.v, oracle.v, rtol=0, atol=1e-12)
    assert_allclose(batch.a, oracle.a, rtol=0, atol=1e-10)
