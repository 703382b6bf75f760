"""Tests of the packaging: what `pip install .` ships, and the README's commands that CI runs."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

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
    assert install.startswith('python3 -m pip install ".[all]" && planar-ctrl run')
    assert tests.startswith("python3 -m pip install -r requirements/test.txt && "
                            "python3 -m pytest -q")
    assert " . " not in tests and "[test]" not in tests  # no second build of the package


def test_ci_runs_the_readme_test_command_after_installing_the_package() -> None:
    """.ci/run installs the package (compiled loop required), then runs command 2 verbatim."""
    _, tests = _quick_start()
    lines = [line.strip() for line in CI.read_text().splitlines()]
    assert tests in lines, f"{CI} must run the README's test command verbatim: {tests}"
    install = lines.index('python3 -m pip install ".[all]"')
    assert lines.index("export PLANAR_CTRL_REQUIRE_NATIVE=1") < install < lines.index(tests)


def test_test_extra_is_requirements_test() -> None:
    """pyproject's `test` extra is requirements/test.txt (one list), which has what -n needs."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "optional-dependencies" in project["project"]["dynamic"]
    assert "optional-dependencies" not in project["project"]
    extras = project["tool"]["setuptools"]["dynamic"]["optional-dependencies"]
    assert extras["test"] == {"file": ["requirements/test.txt"]}
    manifest = [line.split() for line in (ROOT / "MANIFEST.in").read_text().splitlines()]
    shipped = {name for words in manifest if words[:1] == ["include"] for name in words[1:]}
    for files in extras.values():
        for name in files["file"]:
            assert (ROOT / name).is_file(), name
            assert name in shipped or f"{name.rsplit('/', 1)[0]}/*.txt" in shipped, name
    names = {line.split(">")[0].split("<")[0].split("=")[0].strip().lower()
             for line in (ROOT / "requirements/test.txt").read_text().splitlines()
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


# ------------------------------------------------ the optional stacks (extras)

_WITHOUT = """
import importlib.util, sys
HIDDEN = {hidden!r}
# the extra's modules are not installed, whatever this machine has
_real = importlib.util.find_spec
importlib.util.find_spec = lambda name, *a: None if name in HIDDEN else _real(name, *a)
for name in HIDDEN:
    sys.modules[name] = None  # an import of it fails like a missing package
from planar_ctrl.cli import main
sys.exit(main({argv!r}))
"""


def test_each_extra_lists_the_modules_the_code_checks() -> None:
    """errors.EXTRAS names, for each of replay/sweep/figures, what requirements/<extra>.txt
    installs; `all` is the three."""
    from planar_ctrl.errors import EXTRAS

    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"][
        "dynamic"]["optional-dependencies"]
    for extra, modules in EXTRAS.items():
        assert extras[extra] == {"file": [f"requirements/{extra}.txt"]}
        text = (ROOT / f"requirements/{extra}.txt").read_text()
        packages = {line.split(">")[0].split("[")[0].strip() for line in text.splitlines()
                    if line.strip() and not line.startswith("#")}
        assert {m for m in modules if m != "distributed"} <= packages, extra
    assert sorted(extras["all"]["file"]) == sorted(f"requirements/{e}.txt" for e in EXTRAS)


@pytest.mark.slow
@pytest.mark.parametrize("hidden, argv, extra", [
    (("meshcat",), ["replay", "missing.h5"], "replay"),
    (("dask", "distributed"), ["sweep", "wall", "--controller", "pd", "--grid",
                               "env.k_e=500", "--out", "x.parquet"], "sweep"),
    (("matplotlib",), ["fuzzy", "surface", "--table", "1", "--out", "x.png"], "figures"),
])
def test_a_missing_extra_is_one_line_naming_it(tmp_path: Path, hidden: tuple[str, ...],
                                               argv: list[str], extra: str) -> None:
    """Without an extra's package the command stops with exit 2 and one line naming the extra."""
    code = _WITHOUT.format(hidden=set(hidden), argv=argv)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=tmp_path, timeout=120)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and f'pip install "planar-ctrl[{extra}]"' in lines[0], done.stderr


# ------------------------------------------------ the repository's size

#: What git may hold under docs/ [bytes]: the prose, the tables and the images the README
#: shows. Generated figures are not in git (.gitignore): `planar-ctrl reproduce --out
#: docs/reproduction` and `python sims/envelope.py` regenerate them.
DOCS_BUDGET = 2 * 1024 * 1024
DOCS_FILE_BUDGET = 1024 * 1024


def _tracked(folder: str) -> list[Path]:
    try:
        done = subprocess.run(["git", "ls-files", "-z", folder], cwd=ROOT, capture_output=True,
                              check=True)
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout (the budget is about what git holds)")
    return [ROOT / name for name in done.stdout.decode().split("\0") if name]


def test_docs_stay_within_their_size_budget() -> None:
    """docs/ in git holds at most 2 MiB, no file over 1 MiB, and no generated figure beyond
    the one the README shows."""
    files = [p for p in _tracked("docs") if p.is_file()]
    sizes = {str(p.relative_to(ROOT)): p.stat().st_size for p in files}
    assert sum(sizes.values()) <= DOCS_BUDGET, sorted(sizes.items(), key=lambda kv: -kv[1])[:5]
    assert all(size <= DOCS_FILE_BUDGET for size in sizes.values()), sizes
    generated = [name for name in sizes if name.startswith("docs/reproduction/figures/")
                 or (name.startswith("docs/reproduction/envelope/") and name.endswith(".png"))]
    assert generated == ["docs/reproduction/figures/wall-proposed/force_normal.png"], generated
    assert "docs/reproduction/figures/wall-proposed/force_normal.png" in README.read_text()
