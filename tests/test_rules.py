"""The tip angle phi on arms drawn the usual ways: right, or the arm is refused (issue 20)."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
from helpers import script

from planar_ctrl.arm.model import ArmModel
from planar_ctrl.arm.robots import robot_source
from planar_ctrl.errors import URDFError
from planar_ctrl.task.placement import fit_to_arm
from planar_ctrl.task.scenarios import SCENARIOS, build_task

DATA = Path(__file__).parent / "data"


def _load_styles() -> ModuleType:
    """sims/arm_styles.py as a module (a script, not part of the package)."""
    path = Path(__file__).resolve().parents[1] / "sims" / "arm_styles.py"
    spec = importlib.util.spec_from_file_location("arm_styles", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


STYLES = _load_styles()
X_TOOL0 = DATA / "planar_3r_x_tool0.urdf"
_E, _LINK = STYLES.AXES, STYLES.LINK
_arm_urdf = STYLES.arm_urdf  # the arms of sims/arm_styles.py: one generator for both


def _last_link_angle(arm: ArmModel, q: np.ndarray) -> float:
    """The direction in the plane of the last link, last joint to tip point [rad]."""
    pose = arm.tip_pose(q)
    d = pose[:2] - np.asarray(arm.data.oMi[arm.nq].translation[:2])
    return math.atan2(d[1], d[0])


def _offset(axis: str, first_sign: int, tip_rot: np.ndarray) -> float | None:
    """Signed angle about the plane normal from the last link to the tip frame's x axis
    (``None``: that axis is not in the plane)."""
    n, u, x = first_sign * _E[axis], _E[_LINK[axis]], tip_rot[:, 0]
    if abs(float(x @ n)) > 1e-6:
        return None
    return math.atan2(float(np.cross(u, x) @ n), float(u @ x))


def _wrap(a: float) -> float:
    return math.remainder(a, 2.0 * math.pi)


_TIPS = STYLES.TIPS
_CASES = [(a, s, t) for a in "xyz" for s in ((1, 1, 1), (-1, -1, -1), (1, -1, 1))
          for t in _TIPS]


@pytest.mark.parametrize(("axis", "signs", "tip"), _CASES)
def test_phi_is_the_last_links_angle_or_the_frame_is_refused(
        tmp_path: Path, axis: str, signs: tuple[int, int, int], tip: str) -> None:
    """A named tip frame's x axis in the plane: phi = link angle + its turn; else refused."""
    rot = _TIPS[tip](axis)
    path = tmp_path / "arm.urdf"
    path.write_text(_arm_urdf(axis, signs, rot))
    offset = _offset(axis, signs[0], rot)
    if offset is None:
        with pytest.raises(URDFError, match=r"x axis is .* out of the arm's plane.*auto"):
            ArmModel.from_urdf(path, tip_frame="tool0")
        return
    arm = ArmModel.from_urdf(path, tip_frame="tool0")
    for q in np.random.default_rng(3).uniform(-3, 3, (6, 3)):
        assert _wrap(arm.tip_pose(q)[2] - _last_link_angle(arm, q) - offset) == pytest.approx(
            0.0, abs=1e-9)


@pytest.mark.parametrize(("axis", "signs", "tip"), _CASES)
def test_auto_phi_follows_the_last_link_and_the_wall_reference_is_smooth(
        tmp_path: Path, axis: str, signs: tuple[int, int, int], tip: str) -> None:
    """``auto``: phi = link angle (+ the frame's turn in the plane); the wall q_ref: no jump."""
    rot = _TIPS[tip](axis)
    path = tmp_path / "arm.urdf"
    path.write_text(_arm_urdf(axis, signs, rot))
    arm = ArmModel.from_urdf(path, tip_frame="auto")
    offset = _offset(axis, signs[0], rot) or 0.0
    for q in np.random.default_rng(5).uniform(-3, 3, (6, 3)):
        assert _wrap(arm.tip_pose(q)[2] - _last_link_angle(arm, q) - offset) == pytest.approx(
            0.0, abs=1e-9)
    _assert_smooth_wall_reference(arm)


def _assert_smooth_wall_reference(arm: ArmModel) -> None:
    wall = SCENARIOS["wall"]
    fit = fit_to_arm(arm, wall.task(), wall.env_config())
    ref = build_task("wall", arm, 1e-3, fit.task, fit.env).reference
    assert float(np.abs(np.diff(ref.q, axis=0)).max()) < 0.02  # rad per 1 ms step
    tips = np.array([arm.tip_pose(q) for q in ref.q[::250]])
    assert np.abs(tips[:, :2] - ref.x[::250, :2]).max() < 1e-6
    assert np.abs([_wrap(a) for a in tips[:, 2] - ref.x[::250, 2]]).max() < 1e-6


def test_the_issue_arm_with_tool0_is_refused_and_runs_with_auto() -> None:
    """tests/data/planar_3r_x_tool0.urdf: tool0 named is refused; auto reads phi = sum(q)."""
    with pytest.raises(URDFError, match=r"\[tool0\].*90 deg out of the arm's plane \(it is the "
                       r"joint axis\).*--tip-frame auto"):
        ArmModel.from_urdf(X_TOOL0, tip_frame="tool0")
    arm = ArmModel.from_urdf(X_TOOL0, tip_frame="auto")
    for q in ([0.3, 0.2, 0.1], [1.0, -0.5, 0.4]):
        assert arm.tip_pose(np.array(q))[2] == pytest.approx(sum(q), abs=1e-12)
    _assert_smooth_wall_reference(arm)


@pytest.mark.parametrize(("urdf", "given", "expected"), [
    (None, "tip", "tip"), (str(X_TOOL0), "tip", "auto"), (str(X_TOOL0), "tool0", "tool0"),
    (str(X_TOOL0), "auto", "auto")])
def test_tip_frame_tip_means_auto_for_a_urdf(urdf: str | None, given: str,
                                             expected: str) -> None:
    """The default ``tip`` means ``auto`` for a URDF (as for ``--robot``), not the bundled arm."""
    assert robot_source(urdf, None, given) == (urdf, expected)


@pytest.mark.parametrize(("name", "first"), [("tool", "'tool0'"), ("Link3", "'link3'"),
                                             ("tol0_joint", "'tool0_joint'")])
def test_a_missing_tip_frame_lists_the_closest_frames_first(name: str, first: str) -> None:
    """The error names the model's frames, the closest to the missing name first."""
    with pytest.raises(URDFError, match=rf"no link or joint named '{name}'.*closest first: "
                       rf"{first}, .*tip_frame='auto'"):
        ArmModel.from_urdf(X_TOOL0, tip_frame=name)


def test_the_arm_styles_study_runs_every_arm_without_a_jump(
        capfd: pytest.CaptureFixture[str]) -> None:
    """sims/arm_styles.py --quick: each arm completes with a smooth reference and a verdict."""
    res = script(capfd, Path(STYLES.__file__), "--quick")
    assert res.code in (0, None), res.err
    rows = res.out.strip().splitlines()[1:]
    assert len(rows) == 4
    for row in rows:
        status, jump = row[40:52].strip(), float(row[53:63])
        assert status == "completed" and jump < 0.02, row
        assert row[64:].startswith(("yes", "no:")), row
