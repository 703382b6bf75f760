"""Tests of planar_ctrl.arm.ik_path: the batch IK of a path against the per-sample oracle.

Tolerances: the batch and the per-sample path perform the same operations, the
closed form in numpy instead of ``math`` and the damped least squares in C++
instead of numpy, so they may differ by round-off only: ``Q_TOL`` = 1e-12 rad on q
(both agree bit for bit on x86-64, where the C++ sums follow numpy's OpenBLAS
kernels; a C++ solve with plain sums differed by 5e-15 rad).  ``np.gradient``
turns a q difference e into at most ``4 e / dt`` on v (the second-order end
stencil) and ``16 e / dt**2`` on a, the bounds used for v and a.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from planar_ctrl import native
from planar_ctrl.arm import ik_path as ik_path_module
from planar_ctrl.arm.fk_batch import native_spec
from planar_ctrl.arm.ik_numeric import solve_seeded, task_rows
from planar_ctrl.arm.ik_path import (
    closed_form_batch,
    ik_path,
    ik_path_per_sample,
    ik_point,
    wrap_angles,
)
from planar_ctrl.arm.kinematics import inverse_kinematics
from planar_ctrl.arm.model import ArmModel
from planar_ctrl.errors import ConfigError, UnreachableError
from planar_ctrl.runs.run import load_arm
from planar_ctrl.task.placement import fit_to_arm
from planar_ctrl.task.scenarios import SCENARIOS
from planar_ctrl.task.trajectory import CartesianPath, Segment, joint_reference

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).resolve().parent / "data"
Q_TOL = 1e-12  # [rad]
# Every arm the repository ships or tests with, and the tip frame each needs.
ARMS: dict[str, Callable[[], ArmModel]] = {
    "paper": lambda: load_arm(str(ROOT / "urdf" / "planar_3dof.urdf")),
    "paper rods": lambda: load_arm(str(ROOT / "urdf" / "planar_3dof_rods.urdf")),
    "3R other": lambda: load_arm(str(DATA / "planar_3r_other.urdf"), "ee"),
    "4R": lambda: load_arm(str(DATA / "planar_4r.urdf")),
    "2R x-z": lambda: load_arm(str(DATA / "planar_2r_xz.urdf")),
    "double_pendulum": lambda: load_arm(None, robot="double_pendulum"),
}
CLOSED_FORM = ("paper", "paper rods", "3R other", "double_pendulum")


def _arm(name: str) -> ArmModel:
    arm = ARMS[name]()
    assert (arm.nq in (2, 3) and arm.geometry.closed_form) == (name in CLOSED_FORM)
    return arm


def _task_path(arm: ArmModel, scenario: str, elbow: str, dt: float) -> Any:
    """The scenario placed for the arm as ``run`` places it, sampled every ``dt``."""
    spec = SCENARIOS[scenario]
    placed = fit_to_arm(arm, dataclasses.replace(spec.task(), elbow=elbow), spec.env_config())
    path = placed.task.path()
    return path.sample(np.arange(round(path.duration / dt) + 1) * dt)


def _assert_same_reference(batch: Any, oracle: Any, dt: float) -> None:
    assert_allclose(batch.q, oracle.q, rtol=0, atol=Q_TOL)
    assert_allclose(batch.v, oracle.v, rtol=0, atol=4 * Q_TOL / dt)
    assert_allclose(batch.a, oracle.a, rtol=0, atol=16 * Q_TOL / dt**2)


@pytest.mark.parametrize("elbow", ["up", "down"])
@pytest.mark.parametrize("scenario", ["wall", "circle", "free"])
@pytest.mark.parametrize("name", sorted(ARMS))
def test_batch_reference_equals_the_per_sample_path(name: str, scenario: str,
                                                    elbow: str) -> None:
    """Each task's joint reference from the batch equals the per-sample IK's to round-off."""
    arm = _arm(name)
    dt = 1e-2  # a coarser step than the runs' keeps the oracle affordable; same code
    cart = _task_path(arm, scenario, elbow, dt)
    batch = joint_reference(arm, cart, dt, elbow=elbow, cache=False)
    oracle = joint_reference(arm, cart, dt, elbow=elbow, batch=False)
    _assert_same_reference(batch, oracle, dt)


@pytest.mark.parametrize("name", ["paper", "4R"])
def test_batch_equals_the_per_sample_path_at_the_runs_step(name: str) -> None:
    """At the runs' 1 ms step (20,001 samples of the wall task) the two agree too."""
    arm = _arm(name)
    cart = _task_path(arm, "wall", "up", 1e-3)
    batch = joint_reference(arm, cart, 1e-3, cache=False)
    oracle = joint_reference(arm, cart, 1e-3, batch=False)
    _assert_same_reference(batch, oracle, 1e-3)


@pytest.mark.parametrize("elbow", ["up", "down"])
@pytest.mark.parametrize("scenario", ["wall", "circle"])
@pytest.mark.parametrize("name", CLOSED_FORM)
def test_closed_form_meets_forward_kinematics_at_every_sample(name: str, scenario: str,
                                                              elbow: str) -> None:
    """The vectorised eq. 1-5 put the tip on the target at every 1 ms sample (Python FK)."""
    arm = _arm(name)
    t = _task_path(arm, scenario, elbow, 1e-3).x.copy()
    t[:, 2] = wrap_angles(t[:, 2])
    q, inside = closed_form_batch(arm, t, elbow)
    assert inside.all()
    rows = [0, 1, 2] if arm.nq == 3 else [0, 1]
    err = t[:, rows] - np.array([arm.tip_pose(qk) for qk in q])[:, rows]
    if arm.nq == 3:
        err[:, 2] = wrap_angles(err[:, 2])
    assert float(np.abs(err).max()) < 1e-12


@pytest.mark.parametrize("elbow", ["up", "down"])
@pytest.mark.parametrize("name", CLOSED_FORM)
def test_closed_form_meets_forward_kinematics_across_the_workspace(name: str,
                                                                   elbow: str) -> None:
    """From random configurations' tip poses, the batch closed form reaches each pose."""
    arm = _arm(name)
    q_true = np.random.default_rng(5).uniform(-3.0, 3.0, (400, arm.nq))
    t = np.array([arm.tip_pose(q) for q in q_true])
    q, inside = closed_form_batch(arm, t, elbow)
    assert inside.all()
    back = np.array([arm.tip_pose(qk) for qk in q])
    geo = arm.geometry
    a1, a2 = geo.lengths[:2]
    wrist = t[:, :2] - np.array(geo.base)
    if arm.nq == 3:
        link3 = t[:, 2] - geo.tip_yaw + geo.link_angles[2]
        wrist -= geo.lengths[2] * np.column_stack([np.cos(link3), np.sin(link3)])
    r = np.hypot(wrist[:, 0], wrist[:, 1])
    # At the annulus edges the branches meet and acos loses precision: stay 1e-3 inside.
    keep = (r < a1 + a2 - 1e-3) & (r > abs(a1 - a2) + 1e-3)
    assert_allclose(back[keep, :2], t[keep, :2], rtol=0, atol=1e-9)
    if arm.nq == 3:
        assert float(np.abs(wrap_angles(back[keep, 2] - t[keep, 2])).max()) < 1e-9


def _messages(fn: Callable[[], object]) -> tuple[type, str]:
    with pytest.raises((UnreachableError, ConfigError)) as info:
        fn()
    return type(info.value), str(info.value)


@pytest.mark.parametrize("elbow", ["up", "down"])
@pytest.mark.parametrize("name", sorted(ARMS))
def test_unreachable_path_raises_the_per_sample_error(name: str, elbow: str) -> None:
    """A path leaving the reach raises the per-sample path's error, first sample named."""
    arm = _arm(name)
    home = arm.tip_pose(np.full(arm.nq, 0.3))
    base = np.array([*arm.geometry.base, 0.0])
    far = tuple(base + 1.5 * (home - base))
    far = (far[0], far[1], float(home[2]))
    cart = CartesianPath([Segment(tuple(home), far, 1.0)]).sample(np.arange(101) * 1e-2)
    batch = _messages(lambda: ik_path(arm, cart.x, elbow))
    oracle = _messages(lambda: ik_path_per_sample(arm, cart.x, elbow))
    assert batch == oracle and batch[0] is UnreachableError


@pytest.mark.parametrize("name", ["paper", "4R", "2R x-z"])
def test_non_finite_sample_raises_the_per_sample_error(name: str) -> None:
    """A NaN in the path is refused at the same sample with the same ConfigError."""
    arm = _arm(name)
    x = _task_path(arm, "wall", "up", 0.05).x.copy()
    x[37, 1] = np.nan
    assert _messages(lambda: ik_path(arm, x)) == _messages(lambda: ik_path_per_sample(arm, x))


def test_unknown_elbow_raises_the_per_sample_error() -> None:
    """The closed form's refusal of an unknown elbow is the per-sample path's."""
    arm = _arm("paper")
    x = _task_path(arm, "wall", "up", 0.5).x
    batch = _messages(lambda: ik_path(arm, x, "sideways"))
    assert batch == _messages(lambda: ik_path_per_sample(arm, x, "sideways"))
    assert batch[0] is ConfigError


@pytest.mark.parametrize("native_fk", [True, False])
def test_closed_form_that_misses_the_model_falls_back_to_numeric(
        native_fk: bool, monkeypatch: pytest.MonkeyPatch) -> None:
    """A closed form that disagrees with the model (a misread tip yaw) is caught at every
    sample, by C++ FK or the Python spot checks, and replaced by numeric IK as per sample."""
    arm = ArmModel.from_urdf(ROOT / "urdf" / "planar_3dof.urdf")  # its own: it is altered
    x = _task_path(arm, "wall", "up", 2e-2).x
    arm.geometry = dataclasses.replace(arm.geometry, tip_yaw=arm.geometry.tip_yaw + 0.01)
    if not native_fk:
        monkeypatch.setattr(ik_path_module, "native_spec", lambda arm: None)
    q = ik_path(arm, x)
    assert_array_equal(q, ik_path_per_sample(arm, x))
    t = x.copy()
    t[:, 2] = wrap_angles(x[:, 2])
    assert np.abs(closed_form_batch(arm, t, "up")[0] - q).max(axis=1).min() > 1e-3
    assert_allclose(np.array([arm.tip_pose(qk) for qk in q])[:, :2], x[:, :2], atol=1e-9)


@pytest.mark.parametrize("name", ["4R", "2R x-z", "paper"])
def test_python_fallback_is_bit_for_bit_the_per_sample_path(
        name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """Without the compiled extension the batch gives exactly the per-sample answer."""
    arm = _arm(name)
    monkeypatch.setattr(ik_path_module, "native_spec", lambda arm: None)
    x = _task_path(arm, "circle", "up", 5e-2).x
    assert_array_equal(ik_path(arm, x), ik_path_per_sample(arm, x))


@pytest.mark.parametrize("name", ["4R", "2R x-z"])
def test_failed_seeded_solve_takes_the_multi_seed_fallback(name: str) -> None:
    """From a stretched posture a radially inward target defeats the seeded solve; the
    batch then solves from the fixed seeds, as the per-sample path does."""
    arm = _arm(name)
    tip = arm.tip_pose(np.zeros(arm.nq))  # the arm stretched: a singular seed
    base = np.array([*arm.geometry.base, 0.0])
    x = np.array([tip, base + 0.8 * (tip - base), base + 0.79 * (tip - base)])
    x[:, 2] = tip[2]
    assert solve_seeded(arm, x[1], np.zeros(arm.nq), task_rows(arm)) is None
    assert_allclose(ik_path(arm, x), ik_path_per_sample(arm, x), rtol=0, atol=Q_TOL)


@pytest.mark.parametrize("name", sorted(ARMS))
def test_point_solve_matches_inverse_kinematics(name: str) -> None:
    """ik_point agrees with inverse_kinematics, and refuses what it refuses, word for word."""
    arm = _arm(name)
    target = arm.tip_pose(np.linspace(0.2, 0.6, arm.nq))
    assert_allclose(ik_point(arm, target), inverse_kinematics(arm, target), rtol=0,
                    atol=Q_TOL)
    far = (10.0 * sum(arm.geometry.lengths), 0.0, 0.0)
    assert _messages(lambda: ik_point(arm, far)) == _messages(
        lambda: inverse_kinematics(arm, far))


def test_wrap_angles_is_math_remainder_bit_for_bit() -> None:
    """The vectorised wrap equals math.remainder(a, 2 pi) exactly, ties and large angles too."""
    rng = np.random.default_rng(3)
    a = np.concatenate([rng.uniform(-50, 50, 2000), [math.pi, -math.pi, 3 * math.pi,
                                                     -3 * math.pi, 0.0, 1e300, -1e17]])
    expected = np.array([math.remainder(v, 2 * math.pi) for v in a])
    assert_array_equal(wrap_angles(a), expected)
    assert np.isnan(wrap_angles(np.array([np.nan]))[0])


def test_targets_must_be_rows_of_three() -> None:
    """A target array that is not (N, 3) is refused naming the shape."""
    with pytest.raises(ConfigError, match="targets"):
        ik_path(_arm("paper"), np.zeros((4, 2)))


@pytest.mark.parametrize("name", ["paper", "4R"])
def test_an_empty_path_has_no_rows(name: str) -> None:
    """Zero samples give a (0, nq) array, as the per-sample loop does."""
    arm = _arm(name)
    assert ik_path(arm, np.zeros((0, 3))).shape == (0, arm.nq)


@pytest.mark.skipif(not native.available(), reason="no compiled extension")
def test_compiled_path_solve_refuses_wrong_shapes() -> None:
    """The C++ ik_path names what is wrong with its arguments."""
    arm = _arm("4R")
    spec, core = native_spec(arm), native.load()
    with pytest.raises(ValueError, match="targets must be"):
        core.ik_path(spec, np.zeros((3, 2)), np.zeros(4), 3, 1e-10, 200, 0.5)
    with pytest.raises(ValueError, match="seed must have"):
        core.ik_path(spec, np.zeros((3, 3)), np.zeros(3), 3, 1e-10, 200, 0.5)
    with pytest.raises(ValueError, match="rows must be"):
        core.ik_path(spec, np.zeros((3, 3)), np.zeros(4), 4, 1e-10, 200, 0.5)
