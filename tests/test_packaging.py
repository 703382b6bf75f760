"""Tests of the packaging: what `pip install .` ships."""

from __future__ import annotations

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_subpackage_is_listed_in_pyproject() -> None:
    """Each folder of planar_ctrl with an __init__.py is in [tool.setuptools] packages."""
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
                 ["packages"])
    found = {".".join(p.parent.relative_to(ROOT / "src").parts)
             for p in (ROOT / "src" / "planar_ctrl").rglob("__init__.py")}
    assert found <= listed, f"missing from pyproject: {sorted(found - listed)}"


def test_bundled_urdfs_and_marker_are_package_data() -> None:
    """The URDFs and py.typed are declared as package data."""
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"][
        "package-data"]
    assert "*.urdf" in data["planar_ctrl.urdf"] and "py.typed" in data["planar_ctrl"]
    assert (ROOT / "src" / "planar_ctrl" / "py.typed").is_file()
