"""Tests of planar_ctrl.arm.fk_batch: many tip poses and Jacobians at once, against ArmModel."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from planar_ctrl import native
from planar_ctrl.arm import fk_batch
from planar_ctrl.arm.fk_batch import native_spec, tip_jacobians, tip_poses
from planar_ctrl.arm.model import ArmModel
from planar_ctrl.errors import ConfigError

DATA = Path(__file__).resolve().parent / "data"
URDFS = [(Path(__file__).resolve().parents[1] / "urdf" / "planar_3dof.urdf", "tip"),
         (DATA / "planar_3r_other.urdf", "ee"), (DATA / "planar_4r.urdf", "tip"),
         (DATA / "planar_2r_xz.urdf", "tip")]


@pytest.fixture(scope="module", params=URDFS, ids=lambda p: p[0].stem)
def any_arm(request: pytest.FixtureRequest) -> ArmModel:
    """Each test arm."""
    path, tip = request.param
    return ArmModel.from_urdf(path, tip_frame=tip)


@pytest.mark.parametrize("compiled", [True, False])
def test_batch_equals_the_per_configuration_methods(any_arm: ArmModel, compiled: bool,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    """C++ and Python loops both give tip_pose and tip_jacobian of each configuration."""
    if compiled and not native.available():
        pytest.skip(native.unavailable_reason() or "no compiled extension")
    if not compiled:
        monkeypatch.setattr(fk_batch, "native_spec", lambda arm: None)
    q = np.random.default_rng(1).uniform(-3.0, 3.0, (50, any_arm.nq))
    assert_allclose(tip_poses(any_arm, q), [any_arm.tip_pose(qk) for qk in q],
                    rtol=0, atol=1e-14)
    assert_allclose(tip_jacobians(any_arm, q), [any_arm.tip_jacobian(qk) for qk in q],
                    rtol=0, atol=1e-14)


def test_native_spec_is_none_without_the_extension(any_arm: ArmModel,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    """No compiled extension: no spec, so the callers take the Python loop."""
    monkeypatch.setattr(native, "available", lambda: False)
    assert native_spec(any_arm) is None


def test_an_older_build_without_the_functions_is_not_used(
        any_arm: ArmModel, monkeypatch: pytest.MonkeyPatch) -> None:
    """An extension built before ik_path and tip_poses existed leaves the Python loops on."""
    monkeypatch.setattr(native, "available", lambda: True)
    monkeypatch.setattr(native, "load", lambda: SimpleNamespace(Plant=None))
    assert native_spec(any_arm) is None
    q = np.zeros((2, any_arm.nq))
    assert_allclose(tip_poses(any_arm, q), [any_arm.tip_pose(qk) for qk in q], atol=1e-15)


def test_configurations_must_be_rows_of_nq(any_arm: ArmModel) -> None:
    """A q array that is not (N, nq) is refused naming the shape."""
    with pytest.raises(ConfigError, match=r"\(N, \d\)"):
        tip_poses(any_arm, np.zeros((3, any_arm.nq + 1)))
