"""Planar arms drawn in any orientation: the plane inferred, the model in plane coordinates."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from numpy.testing import assert_allclose

from planar_ctrl.arm.model import ArmModel, bundled_urdf_path
from planar_ctrl.arm.robots import robot_urdf
from planar_ctrl.errors import URDFError
from planar_ctrl.runs.run import RunSpec, run

GOOD = bundled_urdf_path().read_text()
# Arm axes -> world: arm x -> world y, arm y -> world z (up), arm z -> world x.
_R = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def _rotated_bundled(tmp_path: Path) -> Path:
    """The bundled arm hung from a fixed root joint that turns its plane to world y-z."""
    r, p, y = (float(a) for a in pin.rpy.matrixToRpy(_R))
    root = (f'<link name="world_base"/>\n  <joint name="mount" type="fixed"><parent '
            f'link="world_base"/><child link="base_link"/><origin xyz="0 0 0" rpy="{r!r} {p!r} '
            f'{y!r}"/></joint>\n')
    assert '<link name="base_link"' in GOOD
    text = GOOD.replace('<link name="base_link"', root + '  <link name="base_link"', 1)
    path = tmp_path / "rotated.urdf"
    path.write_text(text)
    return path


def _pendulum(name: str) -> Path:
    pytest.importorskip("example_robot_data")
    return robot_urdf(name)


def test_bundled_arm_is_its_own_plane(arm: ArmModel) -> None:
    """The bundled arm's x-y plane is the identity: the model is Pinocchio's, untouched."""
    assert arm.plane.is_world_xy
    assert arm.plane.axis_names() == ("+x", "+y", "+z")
    assert all(arm.model.joints[i].shortname() == "JointModelRZ" for i in range(1, 4))


def test_rotated_arm_is_the_bundled_arm_in_plane_coordinates(tmp_path: Path,
                                                              arm: ArmModel) -> None:
    """Turned to the world's y-z plane (gravity -z), the arm's plane model equals the original."""
    rot = ArmModel.from_urdf(_rotated_bundled(tmp_path))
    assert rot.plane.axis_names() == ("+y", "+z", "+x")
    assert_allclose(rot.gravity, (0.0, 0.0, -9.81), atol=1e-12)
    rng = np.random.default_rng(4)
    for q in rng.uniform(-math.pi, math.pi, (10, 3)):
        assert_allclose(rot.tip_pose(q), arm.tip_pose(q), atol=1e-12)
        assert_allclose(rot.mass_matrix(q), arm.mass_matrix(q), atol=1e-12)
        assert_allclose(rot.gravity_torque(q), arm.gravity_torque(q), atol=1e-12)
        assert_allclose(rot.tip_jacobian(q), arm.tip_jacobian(q), atol=1e-12)


def test_rotated_arm_runs_the_wall_task_as_the_bundled_one(tmp_path: Path) -> None:
    """The paper's wall task on the rotated arm gives the bundled arm's run (compiled plant)."""
    path = str(_rotated_bundled(tmp_path))
    a = run(RunSpec("wall", "proposed", duration=8.0)).result
    b = run(RunSpec("wall", "proposed", urdf=path, duration=8.0, gains="paper")).result
    assert b.backend == a.backend
    assert_allclose(b.q, a.q, rtol=0, atol=1e-9)
    assert_allclose(b.f_n, a.f_n, rtol=0, atol=1e-6)


def test_recording_says_where_the_plane_is(tmp_path: Path) -> None:
    """The recording's scenario names the world axes of the plane's x, y and normal."""
    out = run(RunSpec("free", "pd-gravity", urdf=str(_rotated_bundled(tmp_path)), duration=0.1))
    plane = out.recording.scenario["plane"]
    assert plane["axes"] == ["+y", "+z", "+x"]
    assert_allclose(plane["x"], (0.0, 1.0, 0.0), atol=1e-12)


@pytest.mark.parametrize("name", ["double_pendulum", "double_pendulum_simple",
                                  "double_pendulum_continuous"])
def test_double_pendulums_load_as_shipped(name: str) -> None:
    """example-robot-data's pendulums (axes along x, z up) load: same M(q), G(q) as Pinocchio's."""
    path = _pendulum(name)
    arm = ArmModel.from_urdf(path, tip_frame="auto", payload=0.0)
    assert (arm.nq, arm.nv) == (2, 2)
    assert arm.plane.axis_names() == ("+y", "+z", "+x")
    ref = pin.buildModelFromUrdf(str(path))
    ref.gravity.linear = np.array((0.0, 0.0, -9.81))
    data = ref.createData()
    for th in np.random.default_rng(1).uniform(-3, 3, (5, 2)):
        q_ref = (np.array([math.cos(th[0]), math.sin(th[0]), math.cos(th[1]), math.sin(th[1])])
                 if ref.nq == 4 else th)
        M = pin.crba(ref, data, q_ref)
        assert_allclose(arm.mass_matrix(th), np.triu(M) + np.triu(M, 1).T, atol=1e-12)
        assert_allclose(arm.gravity_torque(th), pin.computeGeneralizedGravity(ref, data, q_ref),
                        atol=1e-12)


def test_auto_tip_is_steerable() -> None:
    """``tip_frame="auto"`` on the pendulum puts the tip off the last joint's axis."""
    arm = ArmModel.from_urdf(_pendulum("double_pendulum"), tip_frame="auto", payload=0.0)
    J = arm.tip_jacobian(np.array([0.3, 0.4]))
    assert np.linalg.matrix_rank(J[:2], tol=1e-9) == 2  # both joints move the tip point


def _two_r(axis: str, second: str | None = None) -> str:
    """A 2R arm along x whose joints turn about ``axis`` (the second about ``second``)."""
    def link(name: str, x: float) -> str:
        return (f'<link name="{name}"><inertial><origin xyz="{x} 0 0"/><mass value="1"/>'
                '<inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/>'
                "</inertial></link>")

    def joint(name: str, parent: str, child: str, x: float, ax: str) -> str:
        return (f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child '
                f'link="{child}"/><origin xyz="{x} 0 0"/><axis xyz="{ax}"/>'
                '<limit lower="-3" upper="3" effort="100" velocity="10"/></joint>')

    return ('<robot name="two_r"><link name="base"/>' + link("l1", 0.5) + link("l2", 0.4)
            + '<link name="tip"/>' + joint("j1", "base", "l1", 0.0, axis)
            + joint("j2", "l1", "l2", 0.5, second or axis)
            + '<joint name="jt" type="fixed"><parent link="l2"/><child link="tip"/>'
              '<origin xyz="0.4 0 0"/></joint></robot>')


def test_two_r_arm_in_the_x_z_plane() -> None:
    """A 2R arm turning about world y moves in x-z: plane y is world z (up), x is world -x."""
    arm = ArmModel.from_urdf(urdf_text=_two_r("0 1 0"), payload=0.0)
    assert arm.plane.axis_names() == ("-x", "+z", "+y")
    pose = arm.tip_pose(np.zeros(2))
    assert_allclose(pose[:2], (-0.9, 0.0), atol=1e-12)  # world (0.9, 0, 0) in plane coordinates
    g = arm.gravity_torque(np.array([0.0, 0.0]))
    assert g[0] != 0.0  # the links lie across gravity at q = 0


def test_flipped_axis_is_still_planar() -> None:
    """A joint turning about -n is parallel: the arm loads and its joint space is kept."""
    arm = ArmModel.from_urdf(urdf_text=_two_r("0 0 1", "0 0 -1"), payload=0.0)
    ref = pin.buildModelFromXML(_two_r("0 0 1", "0 0 -1"))
    data = ref.createData()
    q = np.array([0.4, -0.7])
    M = pin.crba(ref, data, q)
    assert_allclose(arm.mass_matrix(q), np.triu(M) + np.triu(M, 1).T, atol=1e-12)


def test_non_parallel_axes_are_refused_naming_the_joint() -> None:
    """Axes that are not parallel are not planar: the error names the joint and both axes."""
    with pytest.raises(URDFError, match=r"\[j2\].*turns about \[1.0, 0.0, 0.0\].*not parallel to "
                                        r"'j1' \(\[0.0, 0.0, 1.0\]\)"):
        ArmModel.from_urdf(urdf_text=_two_r("0 0 1", "1 0 0"), payload=0.0)


def test_unknown_robot_lists_the_names() -> None:
    """An unknown example-robot-data name is a ConfigError listing the valid ones."""
    from planar_ctrl.errors import ConfigError

    with pytest.raises(ConfigError, match=r"robot='nosuch'.*double_pendulum"):
        robot_urdf("nosuch")


def test_non_planar_robot_is_refused_naming_the_joint() -> None:
    """The panda is refused as not planar, naming the joints that break it (issue 20)."""
    with pytest.raises(URDFError, match=r"not a planar arm: .*panda_joint2.*panda_finger_joint1"):
        ArmModel.from_urdf(robot_urdf("panda"), tip_frame="auto")


def test_wrong_length_keys_are_reported_at_once() -> None:
    """Every per-joint key of the wrong length on a 2R arm is named in one error."""
    from planar_ctrl.errors import ConfigError

    with pytest.raises(ConfigError, match=r"nn-pid.kp, nn-pid.ki, nn-pid.kd, nn-pid.o_min, "
                                          r"nn-pid.o_max, fuzzy-pid.gain.*2 values each "
                                          r"\(the arm has 2 joints\)"):
        run(RunSpec("free", "proposed", robot="double_pendulum", duration=0.1, gains="paper"))



def test_pendulum_replay_finds_its_package_meshes() -> None:
    """Asked to (load_meshes), a robot's replay draws its package:// meshes, each named."""
    import warnings

    from planar_ctrl.errors import PlanarCtrlWarning
    from planar_ctrl.replay.scene import build_scene
    from planar_ctrl.replay.timing import ReplayOptions

    out = run(RunSpec("free", "pd-gravity", robot="double_pendulum", duration=0.2))
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always", PlanarCtrlWarning)
        scene = build_scene(out.recording, ReplayOptions(load_meshes=True))
    notes = [str(w.message) for w in seen if issubclass(w.category, PlanarCtrlWarning)]
    assert notes and all(n.startswith("replay: reading mesh file") for n in notes), notes
    meshes = [c for c in scene.commands if hasattr(c, "object") and "visuals" in c.path.lower()]
    assert meshes, "no visual was drawn"
