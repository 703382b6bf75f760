"""Tests of planar_ctrl.arm.model: loading, payload, Pinocchio quantities."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from planar_ctrl.arm.model import ArmModel, bundled_urdf_path
from planar_ctrl.errors import ConfigError, URDFError

angles = st.lists(st.floats(-np.pi, np.pi), min_size=3, max_size=3).map(np.array)


def test_bundled_urdf_resolves_through_importlib_resources() -> None:
    """Both bundled URDFs are found as package data and load."""
    for name in ("planar_3dof.urdf", "planar_3dof_rods.urdf"):
        path = bundled_urdf_path(name)
        assert path.is_file()
        assert ArmModel.from_urdf(path).nv == 3


def test_unknown_bundled_name_lists_the_valid_ones() -> None:
    """Asking for a bundled URDF that does not exist names the valid ones."""
    with pytest.raises(ConfigError, match=r"planar_3dof_rods\.urdf"):
        bundled_urdf_path("nope.urdf")


def test_geometry_is_read_from_the_model(arm: ArmModel) -> None:
    """Link lengths of the paper arm come out of the URDF as 1, 1, 0.25 m."""
    assert_allclose(arm.geometry.lengths, (1.0, 1.0, 0.25), atol=1e-12)


@pytest.mark.parametrize("payload", [0.0, 0.1, 0.7])
def test_payload_is_a_point_mass_at_the_tip(payload: float) -> None:
    """The payload adds exactly its mass and its gravity torque at the tip."""
    base = ArmModel.from_urdf(payload=0.0)
    loaded = ArmModel.from_urdf(payload=payload)
    q = np.array([0.3, -0.4, 0.2])
    J = base.tip_jacobian(q)[:2]
    expected = base.gravity_torque(q) - J.T @ (payload * base.gravity[:2])
    assert_allclose(loaded.gravity_torque(q), expected, atol=1e-10)
    total = sum(inertia.mass for inertia in loaded.model.inertias)
    assert_allclose(total, 2.25 + payload, atol=1e-12)


@pytest.mark.parametrize("payload", [-0.1, float("nan"), float("inf")])
def test_bad_payload_is_rejected(payload: float) -> None:
    """Negative or non-finite payloads raise ConfigError naming payload."""
    with pytest.raises(ConfigError, match="payload"):
        ArmModel.from_urdf(payload=payload)


@settings(max_examples=40, deadline=None)
@given(q=angles)
def test_mass_matrix_is_symmetric_positive_definite(arm: ArmModel, q: np.ndarray) -> None:
    """M(q) from CRBA is symmetric and positive definite."""
    M = arm.mass_matrix(q)
    assert_allclose(M, M.T, atol=1e-12)
    assert np.linalg.eigvalsh(M).min() > 0


@settings(max_examples=40, deadline=None)
@given(q=angles)
def test_jacobian_matches_finite_differences_of_fk(arm: ArmModel, q: np.ndarray) -> None:
    """The planar Jacobian equals central differences of the tip pose."""
    h = 1e-6
    J = arm.tip_jacobian(q)
    def diff(e: np.ndarray) -> np.ndarray:
        d = arm.tip_pose(q + h * e) - arm.tip_pose(q - h * e)
        d[2] = (d[2] + np.pi) % (2 * np.pi) - np.pi  # phi wraps at +-pi
        return d / (2 * h)

    fd = np.column_stack([diff(e) for e in np.eye(3)])
    assert_allclose(J, fd, atol=1e-6)


def test_jacobian_is_local_world_aligned(arm: ArmModel) -> None:
    """The linear rows are the tip point velocity in world axes, not WORLD's origin velocity."""
    q = np.array([0.5, 0.2, -0.3])
    J6 = pin.computeFrameJacobian(arm.model, arm.data, q, arm.tip_id,
                                  pin.ReferenceFrame.WORLD)
    assert not np.allclose(arm.tip_jacobian(q)[:2], J6[:2])


@settings(max_examples=25, deadline=None)
@given(q=angles, v=angles, tau=angles)
def test_aba_and_rnea_are_inverse(arm: ArmModel, q: np.ndarray, v: np.ndarray,
                                  tau: np.ndarray) -> None:
    """Forward dynamics with a tip force inverts inverse dynamics with the same force."""
    f = np.array([3.0, -2.0])
    a = arm.forward_dynamics(q, v, tau, f)
    assert_allclose(arm.inverse_dynamics(q, v, a, f), tau, atol=1e-8)


def test_external_force_sign(arm: ArmModel) -> None:
    """A force along -x at the tip accelerates the tip along -x (from rest, no gravity)."""
    flat = ArmModel.from_urdf(gravity=(0.0, 0.0, 0.0))
    q = np.array([0.5835, -1.1082, 0.5247])
    a = flat.forward_dynamics(q, np.zeros(3), np.zeros(3), np.array([-10.0, 0.0]))
    xdd = flat.tip_jacobian(q) @ a
    assert xdd[0] < 0


def test_other_urdf_loads_with_its_own_geometry(other_arm: ArmModel) -> None:
    """A user URDF with offsets reports its own link lengths and yaws."""
    assert_allclose(other_arm.geometry.lengths, (0.8, 0.6, 0.3), atol=1e-12)
    assert_allclose(other_arm.geometry.base, (0.1, -0.05), atol=1e-12)


def test_missing_file_is_a_urdf_error(tmp_path: Path) -> None:
    """A path that does not exist raises URDFError naming it."""
    with pytest.raises(URDFError, match="cannot be read"):
        ArmModel.from_urdf(tmp_path / "absent.urdf")


def test_energy_functions_are_consistent(arm: ArmModel) -> None:
    """Kinetic energy equals v^T M v / 2."""
    q, v = np.array([0.1, 0.2, 0.3]), np.array([0.5, -1.0, 2.0])
    assert_allclose(arm.kinetic_energy(q, v), 0.5 * v @ arm.mass_matrix(q) @ v, rtol=1e-12)


@pytest.mark.parametrize("payload", [0.0])
def test_a_joint_that_moves_no_mass_is_refused(tmp_path: Path, payload: float) -> None:
    """The bundled arm without link3's inertial and no payload: joint3 has no dynamics."""
    text = bundled_urdf_path().read_text()
    start = text.index('<link name="link3">')
    inertial = text[text.index("<inertial>", start):text.index("</inertial>", start) + 11]
    path = tmp_path / "no_last_inertial.urdf"
    path.write_text(text.replace(inertial, "", 1))
    with pytest.raises(URDFError, match="'joint3' move no mass"):
        ArmModel.from_urdf(path, payload=payload)
    assert ArmModel.from_urdf(path, payload=0.1).nv == 3  # a payload gives it its dynamics
