"""The model simulated is the model validated: bad numbers Pinocchio would skip are refused."""

from __future__ import annotations

from pathlib import Path

import pytest
from helpers import cli

from planar_ctrl.arm.model import ArmModel, bundled_urdf_path
from planar_ctrl.errors import URDFError

GOOD = bundled_urdf_path().read_text()


def test_nan_in_an_inertial_origin_is_refused_naming_the_link() -> None:
    """urdfdom drops an inertial with a nan (mass 0); planar-ctrl refuses it, saying so."""
    bad = GOOD.replace('xyz="1 0 0"', 'xyz="nan 0 0"', 1)
    with pytest.raises(URDFError, match=r"\[link1\].*non-finite.*Pinocchio's URDF parser: "
                                        r"Error: +Unable to parse"):
        ArmModel.from_urdf(urdf_text=bad)


def test_xml_entities_are_refused() -> None:
    """An entity the validator would expand and Pinocchio would not is refused up front."""
    head = '<?xml version="1.0"?>'
    assert GOOD.startswith(head)
    bad = GOOD.replace(head, head + '\n<!DOCTYPE robot [<!ENTITY m "1">]>', 1).replace(
        '<mass value="1"/>', '<mass value="&m;"/>', 1)
    with pytest.raises(URDFError, match=r"declares XML entities"):
        ArmModel.from_urdf(urdf_text=bad)


@pytest.mark.parametrize("name", ["planar_3dof.urdf", "planar_3dof_rods.urdf"])
def test_bundled_urdfs_pass_the_cross_check(name: str) -> None:
    """Both bundled readings load: Pinocchio's masses, COMs, inertias, placements agree."""
    ArmModel.from_urdf(bundled_urdf_path(name))


def test_cli_refuses_the_nan_urdf_in_one_line(tmp_path: Path,
                                              capfd: pytest.CaptureFixture[str]) -> None:
    """At the CLI the nan URDF exits 2 with one line: no run, no recording, no chatter."""
    path = tmp_path / "nan.urdf"
    path.write_text(GOOD.replace('xyz="1 0 0"', 'xyz="nan 0 0"', 1))
    out = tmp_path / "r.h5"
    res = cli(capfd, "run", "free", "--urdf", path, "--duration", "0.1", "--out", out, "--quiet")
    assert res.code == 2
    assert len(res.err.strip().splitlines()) == 1 and "[link1]" in res.err
    assert res.out == "" and not out.exists()


def _chain(n: int) -> str:
    links = ['<link name="base"/>'] + [
        f'<link name="l{i}"><inertial><origin xyz="0.05 0 0"/><mass value="0.1"/><inertia '
        'ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial></link>'
        for i in range(n)]
    joints = [f'<joint name="j{i}" type="revolute"><parent link="{"base" if i == 0 else f"l{i-1}"}"'
              f'/><child link="l{i}"/><origin xyz="{0 if i == 0 else 0.1} 0 0"/><axis xyz="0 0 1"/>'
              '<limit lower="-3" upper="3" effort="10" velocity="10"/></joint>' for i in range(n)]
    return '<robot name="chain">' + "".join(links + joints) + "</robot>"


def test_a_deep_chain_is_refused_without_recursion_error() -> None:
    """A 1500-joint chain is walked iteratively (no RecursionError) and refused by its size."""
    with pytest.raises(URDFError, match=r"has 1500 moving joints: .* at most 64"):
        ArmModel.from_urdf(urdf_text=_chain(1500), tip_frame="l1499", payload=0.0)


def test_a_long_chain_within_the_cap_loads() -> None:
    """A 40-joint planar chain loads (and the plane check passes)."""
    assert ArmModel.from_urdf(urdf_text=_chain(40), tip_frame="l39", payload=0.0).nv == 40


def test_a_closed_loop_is_refused_naming_the_link() -> None:
    """A link that is the child of two joints closes a loop: one clear error."""
    text = _chain(3).replace("</robot>", '<joint name="close" type="revolute"><parent link="l2"/>'
                             '<child link="l0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" '
                             'effort="1" velocity="1"/></joint></robot>')
    with pytest.raises(URDFError, match=r"\[l0\].*child of both 'j0' and 'close'.*closed"):
        ArmModel.from_urdf(urdf_text=text, tip_frame="l2")


@pytest.mark.parametrize("make,match", [
    (lambda p: p.write_bytes(GOOD.encode("utf-16")), r"is UTF-16"),
    (lambda p: p.write_bytes(GOOD.replace('<?xml version="1.0"?>', '<?xml version="1.0" '
                                          'encoding="ISO-8859-1"?>').encode("latin-1")),
     r"declares the encoding 'iso-8859-1'"),
    (lambda p: p.write_bytes(GOOD.encode() + b"<!-- \xff -->"), r"is not UTF-8 \(byte"),
    (lambda p: p.mkdir(), r"is not a regular file"),
])
def test_files_that_are_not_utf8_urdfs_are_refused(tmp_path: Path, make: object,
                                                   match: str) -> None:
    """UTF-16, Latin-1, invalid bytes and folders: one clear URDFError, no traceback."""
    path = tmp_path / "arm.urdf"
    make(path)  # type: ignore[operator]
    with pytest.raises(URDFError, match=match):
        ArmModel.from_urdf(path)


def test_devices_and_huge_files_are_not_read_without_bound(tmp_path: Path) -> None:
    """/dev/zero is not a regular file; a file over the cap is refused before parsing."""
    with pytest.raises(URDFError, match=r"/dev/zero: is not a regular file"):
        ArmModel.from_urdf("/dev/zero")
    from planar_ctrl.arm.model import MAX_URDF_BYTES

    big = tmp_path / "big.urdf"
    with big.open("wb") as f:
        f.truncate(MAX_URDF_BYTES + 1)
    with pytest.raises(URDFError, match=r"larger than 16 MiB"):
        ArmModel.from_urdf(big)


def test_limits_with_lower_above_upper_are_refused() -> None:
    """A revolute limit with lower > upper is refused naming the joint."""
    bad = GOOD.replace('lower="-6.283185307179586" upper="6.283185307179586" effort="200"',
                       'lower="1" upper="-1" effort="200"', 1)
    with pytest.raises(URDFError, match=r"\[joint1\].*lower=1.0 upper=-1.0"):
        ArmModel.from_urdf(urdf_text=bad)
