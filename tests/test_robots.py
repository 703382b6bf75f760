"""arm.robots.robot_source and arm.load.load_arm: one robot-to-URDF rule, one arm cache."""

from __future__ import annotations

import pytest

from planar_ctrl.arm.load import load_arm
from planar_ctrl.arm.robots import robot_source, robot_urdf
from planar_ctrl.errors import ConfigError


@pytest.mark.parametrize("tip,want", [("tip", "auto"), ("auto", "auto"), ("link2", "link2")])
def test_a_robot_is_its_urdf_and_its_default_tip_is_auto(tip: str, want: str) -> None:
    """robot_source gives the robot's URDF file; the default tip means auto."""
    assert robot_source(None, "double_pendulum", tip) == (str(robot_urdf("double_pendulum")),
                                                          want)


def test_without_a_robot_the_source_is_as_given() -> None:
    """No robot: the URDF and tip frame pass through (None: the bundled arm)."""
    assert robot_source(None, None) == (None, "tip")
    assert robot_source("a.urdf", None, "ee") == ("a.urdf", "ee")


def test_a_robot_and_a_urdf_are_refused() -> None:
    """Both a robot and a URDF is a ConfigError naming the choice."""
    with pytest.raises(ConfigError, match="a robot or a URDF, not both"):
        robot_source("a.urdf", "double_pendulum")


def test_load_arm_is_cached_per_source() -> None:
    """The same source gives the same arm object; another payload another one."""
    assert load_arm(None) is load_arm(None)
    assert load_arm(None, payload=0.0) is not load_arm(None)
    assert load_arm(None, robot="double_pendulum") is load_arm(None, "tip", 0.1,
                                                               "double_pendulum")
