"""Tests of planar_ctrl.arm.urdf_check: what a user URDF must satisfy."""

from __future__ import annotations

import pytest

from planar_ctrl.arm.model import ArmModel, bundled_urdf_path
from planar_ctrl.arm.urdf_check import validate_urdf
from planar_ctrl.errors import URDFError

GOOD = bundled_urdf_path().read_text()


@pytest.mark.parametrize(
    ("old", "new", "pattern"),
    [
        ('<mass value="1"/>', '<mass value="-1"/>', r"link1.*mass -1.0 must be > 0"),
        ('<mass value="0.25"/>', '<mass value="0"/>', r"link3.*mass 0.0 must be > 0"),
        ('izz="1e-06"/>\n    </inertial>\n    <visual>\n      <origin xyz="0.5',
         'izz="-1e-06"/>\n    </inertial>\n    <visual>\n      <origin xyz="0.5',
         r"link1.*not positive definite"),
        ('<parent link="link1"/>', '<parent link="nolink"/>', r"joint2.*'nolink' does not exist"),
        ('<axis xyz="0 0 1"/>', '<axis xyz="0 0 0"/>', r"joint1.*axis \[0.0, 0.0, 0.0\] is not"),
        ('type="revolute"', 'type="prismatic"', r"joint1.*'prismatic' is not supported"),
        ("</robot>", "<robot", "not well-formed XML"),
    ],
)
def test_invalid_urdfs_are_rejected_naming_the_element(old: str, new: str, pattern: str) -> None:
    """Each defect raises URDFError naming the offending element."""
    assert old in GOOD
    bad = GOOD.replace(old, new, 1)
    with pytest.raises(URDFError, match=pattern):
        validate_urdf(bad, "bad.urdf", tip_frame="tip")


def test_missing_tip_frame_is_rejected() -> None:
    """A tip frame name that is neither a link nor a joint is rejected with the links listed."""
    with pytest.raises(URDFError, match=r"no link or joint named 'hand'.*link3"):
        ArmModel.from_urdf(urdf_text=GOOD, tip_frame="hand")


def test_branching_chain_is_rejected() -> None:
    """Two revolute joints on one parent link make a tree, which is rejected."""
    extra = """  <link name="side"><inertial><mass value="1"/>
    <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <joint name="side_joint" type="revolute"><parent link="link1"/><child link="side"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>"""
    with pytest.raises(URDFError, match="serial chain"):
        validate_urdf(GOOD.replace("</robot>", extra), "tree.urdf")


def test_good_urdf_summary_lists_joints_in_order() -> None:
    """The bundled URDF validates and lists its joints base to tip."""
    summary = validate_urdf(GOOD, "good.urdf", tip_frame="tip")
    assert summary.moving_joints == ("joint1", "joint2", "joint3")
