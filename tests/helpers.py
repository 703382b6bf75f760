"""Shared test helpers: controllers (as ``tests.helpers:Zero``), ``cli`` and ``script``."""

from __future__ import annotations

import os
import sys
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from planar_ctrl.controllers.base import ControlInput, Controller

__all__ = ["Raises", "Result", "WrongShape", "Zero", "cli", "script"]


@dataclass(frozen=True)
class Result:
    """What a `planar-ctrl` command left: its exit code and what it printed."""

    code: int
    out: str
    err: str


def cli(capture: Any, *args: str | os.PathLike[str], cwd: Path | None = None) -> Result:
    """`planar-ctrl ARGS` run in this process by ``planar_ctrl.cli.main``, as a shell would.

    ``capture`` is pytest's ``capfd`` (everything written to file descriptors 1 and 2,
    C libraries included: what a terminal shows) or ``capsys``.  argparse's exits
    (``SystemExit``) become the exit code.  ``cwd`` is the working directory for the
    command.  The warning filters are a fresh interpreter's (pytest's show
    DeprecationWarnings a user never sees), and what the command changes in this
    process (``warnings.showwarning``, the cwd, ``sys.path``) is put back after it; the
    modules it imported from ``cwd`` (a user's ``package.module``) are forgotten, so that
    another folder's package of the same name is imported afresh.
    """
    from planar_ctrl.cli import main

    return _in_process(capture, lambda: main([os.fspath(a) for a in args]), cwd)


def script(capture: Any, path: Path, *args: str | os.PathLike[str],
           cwd: Path | None = None) -> Result:
    """`python PATH ARGS` run in this process (``runpy``, as ``__main__``, its folder first
    on ``sys.path`` and ``sys.argv`` set), with what :func:`cli` puts back."""
    import runpy

    def run() -> int:
        argv = sys.argv
        sys.argv = [str(path), *(os.fspath(a) for a in args)]
        sys.path.insert(0, str(Path(path).resolve().parent))
        try:
            runpy.run_path(str(path), run_name="__main__")
        finally:
            sys.argv = argv
        return 0

    return _in_process(capture, run, cwd)


def _in_process(capture: Any, command: Callable[[], int], cwd: Path | None) -> Result:
    capture.readouterr()  # what came before is not this command's
    path, here = list(sys.path), os.getcwd()
    with warnings.catch_warnings():
        warnings.resetwarnings()
        warnings.filterwarnings("default", category=DeprecationWarning, module="__main__")
        for category in (DeprecationWarning, PendingDeprecationWarning, ImportWarning,
                         ResourceWarning):
            warnings.simplefilter("ignore", category, append=True)
        try:
            if cwd is not None:
                os.chdir(cwd)
            code = command()
        except SystemExit as exit_:
            code = exit_.code if isinstance(exit_.code, int) else (0 if exit_.code is None
                                                                   else 1)
        finally:
            os.chdir(here)
            sys.path[:] = path
            if cwd is not None:
                _forget_modules_under(Path(cwd))
    out, err = capture.readouterr()
    return Result(int(code), out, err)


def _forget_modules_under(folder: Path) -> None:
    prefixes = tuple({os.path.join(os.path.abspath(folder), ""),
                      os.path.join(os.path.realpath(folder), "")})
    for name, module in list(sys.modules.items()):
        file = getattr(module, "__file__", None)
        if isinstance(file, str) and file.startswith(prefixes):
            del sys.modules[name]


class Zero(Controller):
    """No torque at all: the reference every tracking controller must beat."""

    name = "zero"

    def compute(self, inp: ControlInput) -> np.ndarray:
        return np.zeros(inp.q.shape[0])


class WrongShape(Controller):
    """Returns one torque too few: the plant must refuse it, naming this controller."""

    name = "wrong-shape"

    def compute(self, inp: ControlInput) -> np.ndarray:
        return np.zeros(inp.q.shape[0] - 1)


class Raises(Controller):
    """A controller with a bug that shows at step 3."""

    name = "raises"

    def compute(self, inp: ControlInput) -> np.ndarray:
        gains = {0: 1.0, 1: 1.0, 2: 1.0}
        return np.zeros(inp.q.shape[0]) / gains[inp.k]  # KeyError at step 3
