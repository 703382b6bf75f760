"""Tests of planar_ctrl.arm.kinematics: eq. 1-5 IK and eq. 7 J^T against Pinocchio."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from planar_ctrl.arm.kinematics import (
    ik_geometric,
    inverse_kinematics,
    jacobian_transpose_corrected,
    jacobian_transpose_printed,
)
from planar_ctrl.arm.model import ArmModel
from planar_ctrl.errors import ConfigError, UnreachableError


def _wrap(a: np.ndarray) -> np.ndarray:
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


joint_sets = st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3).map(np.array)


@pytest.mark.parametrize("fixture", ["arm", "other_arm"])
@pytest.mark.parametrize("elbow", ["up", "down"])
@settings(max_examples=30, deadline=None)
@given(q=joint_sets)
def test_fk_ik_round_trip(fixture: str, elbow: str, q: np.ndarray,
                          request: pytest.FixtureRequest) -> None:
    """IK of the FK of a random configuration reproduces the tip pose on both branches."""
    arm: ArmModel = request.getfixturevalue(fixture)
    pose = arm.tip_pose(q)
    geo = arm.geometry
    a1, a2, a3 = geo.lengths
    # At the annulus edges (elbow stretched or folded) the two branches meet and
    # acos loses precision: stay 1e-3 m inside.
    link3 = pose[2] - geo.tip_yaw + geo.link_angles[2]
    r = math.hypot(pose[0] - geo.base[0] - a3 * math.cos(link3),
                   pose[1] - geo.base[1] - a3 * math.sin(link3))
    if r > a1 + a2 - 1e-3 or r < abs(a1 - a2) + 1e-3:
        return
    try:
        q_ik = inverse_kinematics(arm, pose, elbow=elbow)
    except UnreachableError:
        pytest.fail(f"reachable pose {pose} reported unreachable ({a1}, {a2})")
    back = arm.tip_pose(q_ik)
    assert_allclose(back[:2], pose[:2], atol=1e-9)
    assert_allclose(_wrap(back[2] - pose[2]), 0.0, atol=1e-9)


def test_elbow_branches_pair_signs_as_documented() -> None:
    """Elbow up gives theta2 < 0 with theta1 = beta + psi; down gives theta2 > 0."""
    up = ik_geometric(1.95, 0.05, 0.0, 1.0, 1.0, 0.25, "up")
    down = ik_geometric(1.95, 0.05, 0.0, 1.0, 1.0, 0.25, "down")
    assert up[1] < 0 < down[1]
    beta = math.atan2(0.05, 1.7)
    assert up[0] > beta > down[0]


@pytest.mark.parametrize("target", [(3.0, 0.0, 0.0), (0.25, 0.0, 0.0), (0.0, 2.3, math.pi / 2)])
def test_unreachable_target_names_target_and_annulus(arm: ArmModel,
                                                     target: tuple[float, ...]) -> None:
    """A target outside the wrist annulus raises UnreachableError with target and radii."""
    with pytest.raises(UnreachableError, match=r"annulus 0 m <= r <= 2 m") as info:
        inverse_kinematics(arm, target)
    assert info.value.target == target


@pytest.mark.parametrize("bad", [(float("nan"), 0.0, 0.0), (1.0, float("inf"), 0.0),
                                 (1.0, 0.0, float("nan"))])
def test_non_finite_target_raises(arm: ArmModel, bad: tuple[float, ...]) -> None:
    """NaN or inf in the target raises instead of returning NaN angles."""
    with pytest.raises(ConfigError, match="finite"):
        inverse_kinematics(arm, bad)


def test_unknown_elbow_is_rejected() -> None:
    """An elbow other than up/down raises ConfigError listing both."""
    with pytest.raises(ConfigError, match=r"\['up', 'down'\]"):
        ik_geometric(1.5, 0.0, 0.0, 1.0, 1.0, 0.25, "left")  # type: ignore[arg-type]


@settings(max_examples=50, deadline=None)
@given(q=joint_sets)
def test_corrected_jacobian_transpose_matches_pinocchio(arm: ArmModel, q: np.ndarray) -> None:
    """The corrected closed form equals Pinocchio's J^T to round-off."""
    assert_allclose(jacobian_transpose_corrected(q, 1.0, 1.0, 0.25),
                    arm.tip_jacobian(q)[:2].T, atol=1e-12)


def test_printed_jacobian_transpose_is_wrong_in_rows_1_and_2(arm: ArmModel) -> None:
    """Eq. 7 as printed agrees with Pinocchio only in its third row."""
    rng = np.random.default_rng(7)
    err = np.zeros((3, 2))
    for q in rng.uniform(-np.pi, np.pi, size=(200, 3)):
        err = np.maximum(err, np.abs(jacobian_transpose_printed(q, 1.0, 1.0, 0.25)
                                     - arm.tip_jacobian(q)[:2].T))
    assert np.all(err[:2] > 0.1)
    assert np.all(err[2] < 1e-12)


def test_huge_orientation_is_wrapped(arm: ArmModel) -> None:
    """phi = 1e300 rad is an angle: the IK answer is finite and FK gives the wrapped phi back."""
    import math

    q = inverse_kinematics(arm, (1.0, 0.5, 1e300))
    assert np.all(np.isfinite(q)) and np.all(np.abs(q) < 2 * math.pi)
    pose = arm.tip_pose(q)
    wrapped = math.remainder(1e300, 2 * math.pi)  # what 1e300 rad is, as an angle
    assert abs(math.remainder(pose[2] - wrapped, 2 * math.pi)) < 1e-9


def test_ik_cli_refuses_angles_beyond_the_urdf_limits(tmp_path: Path) -> None:
    """`ik` on an arm whose joint 1 is limited to +-0.1 rad refuses, naming the joint."""
    from planar_ctrl.arm.model import bundled_urdf_path
    from planar_ctrl.cli import main

    text = bundled_urdf_path().read_text().replace(
        'lower="-6.283185307179586" upper="6.283185307179586" effort="200"',
        'lower="-0.1" upper="0.1" effort="200"', 1)
    path = tmp_path / "tight.urdf"
    path.write_text(text)
    assert main(["ik", "1.95", "0.05", "0", "--urdf", str(path)]) == 2


_X_TOOL0 = Path(__file__).parent / "data" / "planar_3r_x_tool0.urdf"
_FOUR_R = Path(__file__).parent / "data" / "planar_4r.urdf"


@pytest.mark.parametrize(("path", "target", "annulus"), [
    (_X_TOOL0, (0.1, 0.1, 0.5), r"annulus 0\.2 m <= r <= 1\.2 m \(wrist radius 0\.121"),
    (_X_TOOL0, (1.6, 0.0, 0.0), r"annulus 0\.2 m <= r <= 1\.2 m \(wrist radius 1\.35 m\)"),
    (_FOUR_R, (1.8, 0.0, 0.0), r"annulus 0 m <= r <= 1\.5 m \(wrist radius 1\.6 m\)"),
])
def test_unreachable_message_states_the_wrists_true_annulus(
        path: Path, target: tuple[float, float, float], annulus: str) -> None:
    """Out of reach, the message gives the wrist's annulus (|l1-l2|..l1+l2), not the arm's reach."""
    arm = ArmModel.from_urdf(path, tip_frame="auto", payload=0.0)
    with pytest.raises(UnreachableError, match=annulus) as info:
        inverse_kinematics(arm, target)
    assert info.value.r_max < sum(arm.geometry.lengths)


@pytest.mark.parametrize("target", [(0.9, 0.6, 0.5), (0.2, 1.3, 1.5708), (1.0, -0.4, -0.7),
                                    (0.45, 0.0, 0.0)])
def test_ik_reaches_every_pose_in_the_wrist_annulus_on_the_x_axis_arm(
        target: tuple[float, float, float]) -> None:
    """On the arm with joints about x, a pose whose wrist is in reach is solved, phi honoured."""
    arm = ArmModel.from_urdf(_X_TOOL0, tip_frame="auto", payload=0.0)
    q = inverse_kinematics(arm, target)
    assert_allclose(arm.tip_pose(q), target, atol=1e-8)
