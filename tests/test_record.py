"""Tests of planar_ctrl.runs.record: what a run's recording and summary say about the run."""

from __future__ import annotations

from pathlib import Path

import pytest
from helpers import cli

from planar_ctrl import RunSpec, make_controller, run

DATA = Path(__file__).resolve().parent / "data"
ARM_4R = str(DATA / "planar_4r.urdf")


@pytest.mark.parametrize("controller, urdf, meaningful", [
    ("impedance", ARM_4R, False),
    ("hybrid", ARM_4R, False),
    ("fuzzy-pid", ARM_4R, False),
    ("proposed", ARM_4R, True),
    ("pd", ARM_4R, True),
    ("impedance", None, True),
])
def test_joint_errors_are_flagged_for_tip_controllers_on_redundant_arms(
        controller: str, urdf: str | None, meaningful: bool) -> None:
    """joint_errors_meaningful is False only for a controller that does not track q_ref on an
    arm with more joints than the task's three coordinates."""
    outcome = run(RunSpec("wall", controller, urdf=urdf, overrides={"sim.duration": "0.3"}))
    assert outcome.metrics["joint_errors_meaningful"] is meaningful


def test_a_sum_tracks_joints_if_any_part_does() -> None:
    """pd + impedance follows the joint reference (through pd); impedance + hybrid does not."""
    assert (make_controller("pd") + make_controller("impedance")).tracks_joints()
    assert not (make_controller("impedance") + make_controller("hybrid")).tracks_joints()


def test_the_summary_says_why_joint_errors_mean_nothing(tmp_path: Path,
                                                        capfd: pytest.CaptureFixture[str]) -> None:
    """The text summary of impedance on the 4R arm carries the null-space caveat."""
    res = cli(capfd, "run", "wall", "--controller", "impedance", "--urdf", ARM_4R,
              "--duration", "0.3", "--quiet", "--out", tmp_path / "r.h5")
    assert res.code == 0, res.err
    assert "not a measure of this run: impedance acts on the tip" in res.out
