"""Tests of the CLI's start-up: what ``--help`` and a plain run import (docs/architecture.md)."""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import planar_ctrl
from planar_ctrl.cli import build_parser

#: Stacks no ``--help`` may import: each costs from 0.1 s (numpy) to seconds (pandas, dask).
HELP_FORBIDDEN = ("matplotlib", "pandas", "dask", "distributed", "meshcat", "pinocchio", "h5py",
                  "yourdfpy", "trimesh", "scipy", "numpy")
#: Stacks ``run wall`` without --live does not need.
RUN_FORBIDDEN = ("matplotlib", "pandas", "dask", "distributed", "meshcat")

# Runs main(argv) in this fresh interpreter, then prints the top-level modules loaded.
_PROBE = """
import json, sys
from planar_ctrl.cli import main
try:
    code = main(json.loads(sys.argv[1]))
except SystemExit as exc:
    code = exc.code
print(json.dumps({"code": code, "modules": sorted({m.split(".")[0] for m in sys.modules})}))
"""


def _loaded(argv: list[str], env: dict[str, str] | None = None,
            cwd: Path | None = None) -> tuple[object, set[str]]:
    """Exit code and top-level modules of ``main(argv)`` in a fresh interpreter."""
    src = str(Path(planar_ctrl.__file__).resolve().parents[1])
    base = {**os.environ, **(env or {})}
    base["PYTHONPATH"] = os.pathsep.join(p for p in (src, base.get("PYTHONPATH")) if p)
    res = subprocess.run([sys.executable, "-c", _PROBE, json.dumps(argv)], capture_output=True,
                         text=True, timeout=300, env=base, cwd=cwd)
    assert res.returncode == 0, res.stderr
    report = json.loads(res.stdout.strip().splitlines()[-1])
    return report["code"], set(report["modules"])


def _commands(parser: argparse.ArgumentParser, prefix: tuple[str, ...] = ()) -> list[list[str]]:
    """Every command path of ``parser``, nested sub-commands included (``fuzzy export``)."""
    paths = [list(prefix)]
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                paths += _commands(sub, (*prefix, name))
    return paths


COMMANDS = _commands(build_parser())


def test_every_command_is_probed() -> None:
    """The probed commands include the top level, every sub-command and nested ones."""
    names = {" ".join(c) for c in COMMANDS}
    assert {"", "run", "sweep", "replay", "fuzzy export"} <= names


@pytest.mark.parametrize("command", COMMANDS, ids=lambda c: " ".join(c) or "top")
def test_help_imports_no_heavy_stack(command: list[str]) -> None:
    """`planar-ctrl [COMMAND] --help` loads none of the heavy stacks."""
    code, modules = _loaded([*command, "--help"])
    assert code == 0
    assert sorted(modules & set(HELP_FORBIDDEN)) == []


def test_version_imports_no_heavy_stack() -> None:
    """`planar-ctrl --version` loads none of the heavy stacks either."""
    code, modules = _loaded(["--version"])
    assert code == 0
    assert sorted(modules & set(HELP_FORBIDDEN)) == []


def test_run_wall_imports_no_plotting_or_cluster_stack(tmp_path: Path) -> None:
    """`run wall` without --live loads no matplotlib, pandas, dask or meshcat; once the
    URDF's validation is cached, no yourdfpy, trimesh or scipy either."""
    env = {"PLANAR_CTRL_CACHE_DIR": str(tmp_path / "cache")}
    argv = ["run", "wall", "--duration", "0.01", "--quiet", "--force",
            "--out", str(tmp_path / "w.h5")]
    code, cold = _loaded(argv, env=env, cwd=tmp_path)
    assert code == 0
    assert {"pinocchio", "h5py", "yourdfpy"} <= cold  # it did validate, run and record
    assert sorted(cold & set(RUN_FORBIDDEN)) == []
    code, warm = _loaded(argv, env=env, cwd=tmp_path)
    assert code == 0
    assert sorted(warm & {*RUN_FORBIDDEN, "yourdfpy", "trimesh", "scipy"}) == []
