"""A spatial arm is refused as not planar, naming the joints that break planarity (issue 20)."""

from __future__ import annotations

import pytest

from planar_ctrl.arm.model import ArmModel
from planar_ctrl.arm.robots import robot_source
from planar_ctrl.errors import URDFError

_SUPPORTED = r"planar-ctrl supports planar serial arms: .*axes are all parallel"


def _chain(axes: list[str], finger: bool = False) -> str:
    links = "".join(f'<link name="l{i}"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" '
                    'ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>'
                    for i in range(len(axes) + 1))
    joints = "".join(f'<joint name="j{i}" type="revolute"><parent link="l{i}"/><child '
                     f'link="l{i + 1}"/><origin xyz="0.3 0 0"/><axis xyz="{a}"/><limit '
                     'lower="-3" upper="3" effort="10" velocity="1"/></joint>'
                     for i, a in enumerate(axes))
    if finger:
        joints += ('<link name="f"><inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" '
                   'ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link><joint name="slide" '
                   f'type="prismatic"><parent link="l{len(axes)}"/><child link="f"/><axis '
                   'xyz="1 0 0"/><limit lower="0" upper="0.04" effort="10" velocity="1"/></joint>')
    return f'<robot name="spatial">{links}{joints}</robot>'


@pytest.mark.parametrize(("axes", "finger", "named"), [
    (["0 0 1", "0 1 0", "0 1 0", "0 0 1"], False, r"2 of its 4 turning joints \(j1, j2\)"),
    (["0 0 1", "1 0 0", "0 0 -1", "0 1 0"], True, r"2 of its 4 turning joints \(j1, j3\).*"
     r"slide or float: slide"),
])
def test_a_spatial_chain_is_refused_as_not_planar(axes: list[str], finger: bool,
                                                  named: str) -> None:
    """Non-parallel axes: 'not a planar arm', every joint that breaks it, and what is supported."""
    with pytest.raises(URDFError, match=rf"is not a planar arm: {named}.*{_SUPPORTED}"):
        ArmModel.from_urdf(urdf_text=_chain(axes, finger), tip_frame="auto")


@pytest.mark.parametrize(("robot", "joints"), [
    ("panda", r"panda_joint2, panda_joint4, panda_joint6\).*panda_finger_joint1"),
    ("ur5", r"shoulder_lift_joint, elbow_joint, wrist_1_joint, wrist_3_joint\)"),
])
def test_example_robot_datas_spatial_arms_are_refused_as_not_planar(robot: str,
                                                                    joints: str) -> None:
    """``--robot panda`` and ``--robot ur5``: not planar, naming the joints, saying what works."""
    pytest.importorskip("example_robot_data")
    urdf, tip = robot_source(None, robot)
    with pytest.raises(URDFError, match=rf"is not a planar arm: .*\({joints}.*{_SUPPORTED}"):
        ArmModel.from_urdf(urdf, tip_frame=tip)


def test_a_planar_chain_with_a_prismatic_joint_keeps_its_own_message() -> None:
    """Parallel turning joints plus a slider: refused for the slider, not as spatial."""
    with pytest.raises(URDFError, match=r"\[slide\]: joint type 'prismatic' is not supported"):
        ArmModel.from_urdf(urdf_text=_chain(["0 0 1", "0 0 -1"], finger=True), tip_frame="auto")
