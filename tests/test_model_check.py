"""The model simulated is the model validated: bad numbers Pinocchio would skip are refused."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from planar_ctrl.errors import URDFError
from planar_ctrl.model import ArmModel, bundled_urdf_path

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


def test_cli_refuses_the_nan_urdf_in_one_line(tmp_path: Path) -> None:
    """At the CLI the nan URDF exits 2 with one line: no run, no recording, no chatter."""
    path = tmp_path / "nan.urdf"
    path.write_text(GOOD.replace('xyz="1 0 0"', 'xyz="nan 0 0"', 1))
    out = tmp_path / "r.h5"
    proc = subprocess.run([sys.executable, "-m", "planar_ctrl", "run", "free", "--urdf",
                           str(path), "--duration", "0.1", "--out", str(out), "--quiet"],
                          capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and "[link1]" in proc.stderr
    assert not out.exists()
