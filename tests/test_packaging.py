"""Tests of the packaging: what `pip install .` ships, and the README's commands that CI runs."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_folder_of_modules_is_a_package_setuptools_finds() -> None:
    """Each folder of planar_ctrl holding modules has an __init__.py, so packages.find ships it."""
    from setuptools import find_packages

    find = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"][
        "packages"]["find"]
    shipped = set(find_packages(str(ROOT / find["where"][0]), include=find["include"]))
    folders = {".".join(p.parent.relative_to(ROOT / "src").parts)
               for p in (ROOT / "src" / "planar_ctrl").rglob("*.py")}
    assert folders <= shipped, f"folders setuptools would not ship: {sorted(folders - shipped)}"


def test_bundled_urdfs_and_marker_are_package_data() -> None:
    """The URDFs and py.typed are declared as package data."""
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"][
        "package-data"]
    assert "*.urdf" in data["planar_ctrl.arm.urdf"] and "py.typed" in data["planar_ctrl"]
    assert (ROOT / "src" / "planar_ctrl" / "py.typed").is_file()


# ------------------------------------------------ the README's commands and CI

README = ROOT / "README.md"
CI = ROOT / ".ci" / "run"


def _quick_start() -> list[str]:
    """The commands of the README's Quick start block, in order."""
    text = README.read_text()
    block = text.split("## Quick start", 1)[1].split("```bash\n", 1)[1].split("```", 1)[0]
    return [line for line in block.splitlines() if line and not line.startswith("#")]


def test_readme_quick_start_installs_once_then_tests() -> None:
    """Command 1 builds and installs planar-ctrl; command 2 installs only the test tools."""
    install, tests = _quick_start()
    assert install.startswith("python3 -m pip install . && planar-ctrl run")
    assert tests.startswith("python3 -m pip install -r requirements-test.txt && "
                            "python3 -m pytest -q")
    assert " . " not in tests and "[test]" not in tests  # no second build of the package


def test_ci_runs_the_readme_test_command_after_installing_the_package() -> None:
    """.ci/run installs the package (compiled loop required), then runs command 2 verbatim."""
    _, tests = _quick_start()
    lines = [line.strip() for line in CI.read_text().splitlines()]
    assert tests in lines, f"{CI} must run the README's test command verbatim: {tests}"
    install = lines.index("python3 -m pip install .")
    assert lines.index("export PLANAR_CTRL_REQUIRE_NATIVE=1") < install < lines.index(tests)


def test_test_extra_is_requirements_test() -> None:
    """pyproject's `test` extra is requirements-test.txt (one list), which has what -n needs."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "optional-dependencies" in project["project"]["dynamic"]
    assert "optional-dependencies" not in project["project"]
    extras = project["tool"]["setuptools"]["dynamic"]["optional-dependencies"]
    assert extras["test"] == {"file": ["requirements-test.txt"]}
    manifest = [line.split() for line in (ROOT / "MANIFEST.in").read_text().splitlines()]
    shipped = {name for words in manifest if words[:1] == ["include"] for name in words[1:]}
    for files in extras.values():
        for name in files["file"]:
            assert (ROOT / name).is_file() and name in shipped, name  # an sdist builds too
    names = {line.split(">")[0].split("<")[0].split("=")[0].strip().lower()
             for line in (ROOT / "requirements-test.txt").read_text().splitlines()
             if line.strip() and not line.startswith("#")}
    assert {"pytest", "hypothesis", "playwright", "ruff", "mypy"} <= names
    if " -n " in _quick_start()[1]:
        assert "pytest-xdist" in names


def test_readme_documents_the_quick_set() -> None:
    """The README gives `-m "not slow"` for the edit-test loop; pyproject declares `slow`."""
    assert 'python3 -m pytest -q -m "not slow"' in README.read_text()
    markers = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["pytest"][
        "ini_options"]["markers"]
    assert any(m.startswith("slow:") for m in markers)


_HIDDEN = """
import importlib.abc, sys

class Hide(importlib.abc.MetaPathFinder):
    # planar_ctrl is not installed, whatever sys.path or an editable install says
    def find_spec(self, name, path=None, target=None):
        if name == "planar_ctrl" or name.startswith("planar_ctrl."):
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return None

sys.meta_path.insert(0, Hide())
import pytest
sys.exit(pytest.main(sys.argv[1:]))
"""


def test_the_suite_without_planar_ctrl_stops_in_one_line() -> None:
    """Without planar-ctrl installed, pytest exits at once with one line naming command 1."""
    proc = subprocess.run([sys.executable, "-c", _HIDDEN, "-q", "-p", "no:cacheprovider",
                           str(ROOT / "tests")], capture_output=True, text=True, timeout=120,
                          cwd=ROOT, check=False)
    lines = [line for line in (proc.stdout + proc.stderr).splitlines() if line.strip()]
    assert proc.returncode == 4, proc.stdout + proc.stderr
    assert len(lines) == 1 and "python3 -m pip install ." in lines[0], lines
