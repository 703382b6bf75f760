"""Executes docs/controllers.md: its Python blocks and the commands of its bash blocks.

A Python block whose first line is ``# file: NAME`` is saved as ``NAME`` in the
scratch folder (tmp_path) before anything runs; the other Python blocks run there
in order, as one script (``python -c``, so the folder is importable as it is for a
user's script beside ``my_pd.py``), compiled with their line numbers in the page so
that a traceback points into it.  Each bash block runs command by command with
cwd=tmp_path: ``planar-ctrl ...`` through ``planar_ctrl.cli.main`` in this process
(``helpers.cli``: its exit code and what a terminal shows, without a new interpreter's
imports each time) and the few file commands the page uses (mkdir -p, touch, cp) in
Python.  The page itself uses short runs; rather than shortening them, the test
refuses a ``run`` or ``sweep`` command without a ``duration``, so that the page stays
quick to check.
"""

from __future__ import annotations

import json
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from helpers import cli

DOC = Path(__file__).resolve().parents[1] / "docs" / "controllers.md"
_FENCE = re.compile(r"^```(\w*)\n(.*?)^```", re.S | re.M)
_FILE = re.compile(r"#\s*file:\s*(\S+)")
_RUNNER = """
import json, sys
path, blocks = sys.argv[1], json.load(open(sys.argv[2]))
scope = {"__name__": "__main__"}
for line, source in blocks:
    exec(compile("\\n" * line + source, path, "exec"), scope)
"""


def _blocks(lang: str) -> list[tuple[int, str]]:
    """(line of the block's first line of code, minus one; its code) for ``lang`` blocks."""
    text = DOC.read_text()
    return [(text.count("\n", 0, m.start(2)), m.group(2)) for m in _FENCE.finditer(text)
            if m.group(1) == lang]


def _file_blocks() -> dict[str, str]:
    out = {}
    for _, code in _blocks("python"):
        m = _FILE.match(code.splitlines()[0])
        if m:
            out[m.group(1)] = code
    return out


def _write_files(folder: Path) -> None:
    for name, code in _file_blocks().items():
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_text(code)


def _commands(code: str) -> list[list[str]]:
    joined = re.sub(r"\\\n\s*", " ", code)  # continuation lines
    return [words for line in joined.splitlines()
            if (words := shlex.split(line, comments=True))]


def _run_command(words: list[str], cwd: Path, capfd: pytest.CaptureFixture[str]) -> None:
    prog, args = words[0], words[1:]
    if prog == "planar-ctrl":
        if args[:1] in (["run"], ["sweep"]):
            assert any("duration" in a for a in args), f"docs command without a duration: {words}"
        res = cli(capfd, *args, cwd=cwd)
        assert res.code == 0, f"{shlex.join(words)} exited {res.code}:\n{res.err}"
    elif prog == "mkdir" and args[:1] == ["-p"]:
        for name in args[1:]:
            (cwd / name).mkdir(parents=True, exist_ok=True)
    elif prog == "touch":
        for name in args:
            (cwd / name).touch()
    elif prog == "cp" and len(args) == 2:
        shutil.copy(cwd / args[0], cwd / args[1])
    else:
        pytest.fail(f"docs/controllers.md uses a command this test does not run: {words}")


def test_page_has_files_code_and_commands() -> None:
    """The page defines my_pd.py and my_ff.py and has code and planar-ctrl commands to run."""
    assert {"my_pd.py", "my_ff.py"} <= set(_file_blocks())
    code = [c for _, c in _blocks("python") if not _FILE.match(c.splitlines()[0])]
    assert len(code) >= 3
    commands = [w for _, c in _blocks("bash") for w in _commands(c)]
    assert sum(w[0] == "planar-ctrl" for w in commands) >= 3


@pytest.mark.slow
def test_python_blocks_run(tmp_path: Path) -> None:
    """Every Python block of the page runs, in order, beside the files it defines."""
    _write_files(tmp_path)
    blocks = [(line, code) for line, code in _blocks("python")
              if not _FILE.match(code.splitlines()[0])]
    (tmp_path / "blocks.json").write_text(json.dumps(blocks))
    res = subprocess.run([sys.executable, "-c", _RUNNER, str(DOC), "blocks.json"],
                         cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "my.h5").is_file() and (tmp_path / "my_pd_py.h5").is_file()


def _bash_params() -> list[Any]:
    """The bash blocks; a sweep's (a Dask cluster of its own: seconds) is ``slow``."""
    return [pytest.param(line, code, id=f"line{line + 1}",
                         marks=[pytest.mark.slow] if "planar-ctrl sweep" in code else [])
            for line, code in _blocks("bash")]


@pytest.mark.parametrize(("line", "code"), _bash_params())
def test_bash_commands_exit_0(line: int, code: str, tmp_path: Path,
                             capfd: pytest.CaptureFixture[str]) -> None:
    """Each command of a bash block exits 0, run in order beside the page's files."""
    _write_files(tmp_path)
    for words in _commands(code):
        _run_command(words, tmp_path, capfd)


def test_page_files_are_the_controllers_the_page_names(tmp_path: Path,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    """my_pd.py:MyPD and my_ff.py:MyFF load by path, with the names the page gives them."""
    from planar_ctrl.controllers.registry import controller_class

    _write_files(tmp_path)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "path", list(sys.path))
    assert controller_class("my_pd.py:MyPD").name == "my-pd"
    assert controller_class("my_ff.py:MyFF").Config is None
