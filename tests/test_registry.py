"""Tests of controller_class's user forms: path/to/file.py:Class and package.module:Class."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from helpers import cli

from planar_ctrl.controllers.base import Controller
from planar_ctrl.controllers.registry import controller_class, make_controller
from planar_ctrl.errors import ConfigError, ControllerError

FORMS = r"path/to/file\.py:ClassName or package\.module:ClassName"

MY_PD = '''
from dataclasses import dataclass

import numpy as np

from planar_ctrl.controllers.base import Controller


@dataclass(frozen=True)
class MyPDConfig:
    kp: tuple[float, ...] = (31.0, 45.0, 15.0)
    kd: tuple[float, ...] = (60.0, 80.0, 25.0)


class MyPD(Controller):
    name = "my-pd"
    Config = MyPDConfig

    def compute(self, inp):
        return np.array(self.config.kp) * (inp.q_ref - inp.q) + np.array(
            self.config.kd) * (inp.v_ref - inp.v)


class Helper(Controller):
    name = "helper"

    def compute(self, inp):
        return np.zeros(3)


def not_a_class():
    pass


instance = Helper()
'''


@pytest.fixture(autouse=True)
def _own_sys_path(monkeypatch: pytest.MonkeyPatch) -> None:
    # Loading adds folders to sys.path for the rest of the process: not past a test.
    monkeypatch.setattr(sys, "path", list(sys.path))


def _write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(textwrap.dedent(text))
    return path


def test_file_by_relative_and_absolute_path_is_one_class(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A relative and an absolute path to one file, loaded twice, give the same class."""
    path = _write(tmp_path / "ctrl" / "my_pd.py", MY_PD)
    monkeypatch.chdir(tmp_path)
    cls = controller_class("ctrl/my_pd.py:MyPD")
    assert issubclass(cls, Controller) and cls.name == "my-pd"
    assert controller_class(f"{path}:MyPD") is cls
    assert controller_class("ctrl/my_pd.py:MyPD") is cls
    assert cls.__module__.startswith("planar_ctrl_file_my_pd_")
    assert sys.modules[cls.__module__].__file__ == str(path)


def test_file_from_another_cwd_makes_a_configured_controller(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """An absolute path works from any directory, and --set keys reach its Config."""
    path = _write(tmp_path / "a" / "my_pd.py", MY_PD)
    elsewhere = tmp_path / "b"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    ctrl = make_controller(f"{path}:MyPD", {"kp": "10,20,5"})
    assert ctrl.config.kp == (10.0, 20.0, 5.0)


def test_file_imports_a_sibling_module_and_keeps_its_folder_last(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A file imports modules beside it; its folder then stays at the end of sys.path."""
    _write(tmp_path / "sib" / "sibling_gains_1.py", "GAIN = 7.0\n")
    _write(tmp_path / "sib" / "uses_sibling.py", """
        import numpy as np
        from sibling_gains_1 import GAIN
        from planar_ctrl.controllers.base import Controller

        class Sib(Controller):
            name = "sib"
            gain = GAIN

            def compute(self, inp):
                return np.zeros(3)
        """)
    monkeypatch.chdir(tmp_path / "sib")
    assert controller_class("uses_sibling.py:Sib").gain == 7.0
    folder = str((tmp_path / "sib").resolve())
    assert sys.path[-1] == folder and sys.path.count(folder) == 1


def test_edited_file_is_loaded_again(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A file whose modification time changed is re-executed; an unchanged one is not."""
    path = _write(tmp_path / "my_pd.py", MY_PD)
    monkeypatch.chdir(tmp_path)
    first = controller_class("my_pd.py:MyPD")
    path.write_text(MY_PD.replace('name = "my-pd"', 'name = "my-pd-2"'))
    stat = path.stat()
    os.utime(path, ns=(stat.st_atime_ns, stat.st_mtime_ns + 10**9))
    second = controller_class("my_pd.py:MyPD")
    assert second is not first and second.name == "my-pd-2"
    assert second.__module__ == first.__module__  # one stable module name per file
    assert controller_class("my_pd.py:MyPD") is second


def test_module_form_with_the_cwd_importable(tmp_path: Path,
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    """`package.module:ClassName` finds a package in the current directory."""
    _write(tmp_path / "regpkg_cwd" / "__init__.py", "")
    _write(tmp_path / "regpkg_cwd" / "mymod.py", MY_PD)
    monkeypatch.chdir(tmp_path)
    cls = controller_class("regpkg_cwd.mymod:MyPD")
    assert cls.name == "my-pd" and cls.__module__ == "regpkg_cwd.mymod"
    assert str(tmp_path) in sys.path and sys.path.index(str(tmp_path)) > 0


#: (files to write, controller string, message pattern, type of the chained cause)
FAILURES: list[tuple[dict[str, str], str, str, type | None]] = [
    ({}, "missing.py:MyPD", r"file not found: .*missing\.py", FileNotFoundError),
    ({"ctrl.txt": "x = 1\n"}, "ctrl.txt:MyPD", r"not a \.py file: .*ctrl\.txt", None),
    ({"folder.py/x": ""}, "folder.py:MyPD", r"not a file: .*folder\.py", None),
    ({"syn.py": "x = 1\ndef broken(:\n"}, "syn.py:MyPD",
     r"syntax error in .*syn\.py line 2: ", SyntaxError),
    ({"boom.py": "x = 1\ny = 1 / 0\n"}, "boom.py:MyPD",
     r"importing .*boom\.py raised ZeroDivisionError at .*boom\.py line 2: division by "
     r"zero", ZeroDivisionError),
    ({"imp.py": "import no_such_module_xyz\n"}, "imp.py:MyPD",
     r"raised ModuleNotFoundError at .*imp\.py line 1: No module named "
     r"'no_such_module_xyz'", ModuleNotFoundError),
    ({"ex.py": "raise SystemExit(3)\n"}, "ex.py:MyPD", r"raised SystemExit", SystemExit),
    ({"my_pd.py": MY_PD}, "my_pd.py:MyPd",
     r"has no class MyPd; the Controller subclasses it defines: Helper, MyPD", None),
    ({"my_pd.py": MY_PD}, "my_pd.py:not_a_class",
     r"not_a_class in .* is a function object, not a subclass of "
     r"planar_ctrl\.controllers\.base\.Controller", None),
    ({"my_pd.py": MY_PD}, "my_pd.py:MyPDConfig", r"is a class, not a subclass", None),
    ({"my_pd.py": MY_PD}, "my_pd.py:instance", r"an instance: name its class", None),
    ({"my_pd.py": MY_PD}, "my_pd.py:Controller", r"is abstract: it does not define compute",
     None),
    ({"my_pd.py": MY_PD}, "my_pd.py", r"no ':ClassName' after the file or module", None),
    ({"my_pd.py": MY_PD}, "my_pd.py:1st", r"after the last ':' comes a class name", None),
    ({}, "no_pkg_xyz.mod:MyPD", r"module no_pkg_xyz\.mod is not importable: no module "
     r"named 'no_pkg_xyz'", ModuleNotFoundError),
    ({"regpkg_bad/__init__.py": "", "regpkg_bad/mod.py": "1/0\n"}, "regpkg_bad.mod:X",
     r"importing module regpkg_bad\.mod raised ZeroDivisionError at .*mod\.py line 1",
     ZeroDivisionError),
    ({}, "pd-gravty", r"did you mean pd-gravity\?", None),
    ({"req.py": MY_PD.replace(" = (31.0, 45.0, 15.0)", "")}, "req.py:MyPD",
     r"MyPD\.Config\(\) must build the defaults \(a default for every field\), but it raised "
     r"TypeError", TypeError),
    ({"cfg.py": MY_PD.replace("Config = MyPDConfig", "Config = dict")}, "cfg.py:MyPD",
     r"MyPD\.Config must be a dataclass or None, got <class 'dict'>", None),
]


@pytest.mark.parametrize(("files", "name", "match", "cause"), FAILURES,
                         ids=[case[1] for case in FAILURES])
def test_each_failure_is_one_config_error_line(
        files: dict[str, str], name: str, match: str, cause: type | None, tmp_path: Path,
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Every failure is a one-line ConfigError naming the string, the forms and the reason."""
    for rel, text in files.items():
        _write(tmp_path / rel, text)
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ConfigError, match=match) as info:
        controller_class(name)
    message = str(info.value)
    assert "\n" not in message and f"invalid controller={name!r}" in message
    assert re.search(FORMS, message) and "pd-gravity" in message
    if cause is None:
        assert info.value.__cause__ is None
    else:
        assert isinstance(info.value.__cause__, cause)


def test_failed_load_leaves_no_module_or_path_behind(tmp_path: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    """A file that fails to import leaves sys.modules and sys.path as they were."""
    _write(tmp_path / "half.py", "import numpy\nraise RuntimeError('half way')\n")
    monkeypatch.chdir(tmp_path)
    path_before, modules_before = list(sys.path), set(sys.modules)
    with pytest.raises(ConfigError, match="RuntimeError"):
        controller_class("half.py:X")
    assert sys.path == path_before
    assert not any(m.startswith("planar_ctrl_file_half_") for m in set(sys.modules)
                   - modules_before)


def test_an_init_that_raises_is_a_controller_error(tmp_path: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    """An exception in a user's __init__ becomes a ControllerError naming the controller."""
    _write(tmp_path / "bad_init.py", """
        from planar_ctrl.controllers.base import Controller

        class BadInit(Controller):
            def __init__(self):
                raise KeyError("gains")

            def compute(self, inp):
                return None
        """)
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ControllerError, match=r"bad_init\.py:BadInit: cannot be constructed: "
                       r"KeyError: 'gains'"):
        make_controller("bad_init.py:BadInit")


def test_cli_runs_a_file_by_absolute_path_from_any_cwd(tmp_path: Path,
                                                       capfd: pytest.CaptureFixture[str]) -> None:
    """`planar-ctrl run wall --controller /abs/my_pd.py:MyPD` exits 0 elsewhere."""
    path = _write(tmp_path / "ctrl" / "my_pd.py", MY_PD)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    out = tmp_path / "x.h5"
    res = cli(capfd, "run", "wall", "--controller", f"{path}:MyPD", "--duration", "0.2",
              "--out", out, "--quiet", cwd=elsewhere)
    assert res.code == 0, res.err
    assert out.is_file() and list(elsewhere.iterdir()) == []


@pytest.mark.slow
def test_console_script_imports_a_package_from_the_cwd(tmp_path: Path) -> None:
    """The `planar-ctrl` script (cwd not on its sys.path) loads `package.module:Class`."""
    script = Path(sys.executable).with_name("planar-ctrl")
    if not script.is_file():
        pytest.skip(f"no console script beside {sys.executable}")
    _write(tmp_path / "regpkg_cli" / "__init__.py", "")
    _write(tmp_path / "regpkg_cli" / "mymod.py", MY_PD)
    res = subprocess.run([str(script), "run", "wall", "--controller", "regpkg_cli.mymod:MyPD",
                          "--duration", "0.2", "--out", "x.h5", "--quiet"], cwd=tmp_path,
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr


@pytest.mark.parametrize(("text", "match"), [
    ("def broken(:\n", r"syntax error in .*broken\.py line 1"),
    ("import numpy\nnumpy.nope\n", r"raised AttributeError at .*broken\.py line 2"),
])
def test_cli_broken_file_exits_2_with_one_line(text: str, match: str, tmp_path: Path,
                                               capfd: pytest.CaptureFixture[str]) -> None:
    """A broken controller file exits 2 with exactly one stderr line and no traceback."""
    _write(tmp_path / "broken.py", text)
    res = cli(capfd, "run", "wall", "--controller", "broken.py:MyPD", "--duration", "0.2",
              "--out", "x.h5", "--quiet", cwd=tmp_path)
    assert res.code == 2
    lines = res.err.splitlines()
    assert len(lines) == 1 and "Traceback" not in res.err, res.err
    assert lines[0].startswith("planar-ctrl: error: invalid controller='broken.py:MyPD'")
    assert re.search(match, lines[0])
    assert not (tmp_path / "x.h5").exists()


@pytest.mark.parametrize("name", ["pd+fuzzy-pid", "impedance+pd-gravity"])
def test_a_plus_of_registry_names_says_how_to_compose(name: str) -> None:
    """``pd+fuzzy-pid`` is refused with the Python composition that works, and that one runs."""
    from planar_ctrl.controllers.registry import controller_class, make_controller

    with pytest.raises(ConfigError, match=r"'\+' does not compose at the CLI: compose in "
                       r"Python, RunSpec\(controller=make_controller\("):
        controller_class(name)
    total = make_controller(name.split("+")[0]) + make_controller(name.split("+")[1])
    assert total.label == name
