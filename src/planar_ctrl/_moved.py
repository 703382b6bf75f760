"""Module paths of release 0.1 that moved in 0.2: still importable, with a DeprecationWarning.

``import planar_ctrl.model`` (or ``from planar_ctrl.model import ArmModel``) finds
the module at its new home, ``planar_ctrl.arm.model``, and warns once per path.
The old name is an alias of the same module object, so ``isinstance`` checks,
monkeypatching and pickles agree between old and new paths.  The aliases go in
the release after 0.2.
"""

from __future__ import annotations

import importlib
import importlib.machinery
import sys
import warnings
from collections.abc import Sequence
from types import ModuleType
from typing import Any

__all__ = ["MOVED", "install"]

#: Old module path (under ``planar_ctrl.``) -> its home since 0.2.
MOVED: dict[str, str] = {
    "model": "arm.model", "urdf_file": "arm.urdf_file", "urdf_check": "arm.urdf_check",
    "model_check": "arm.model_check", "validation_cache": "arm.validation_cache",
    "plane": "arm.plane", "arm_rules": "arm.rules", "robots": "arm.robots",
    "kinematics": "arm.kinematics", "ik_numeric": "arm.ik_numeric", "ik_path": "arm.ik_path",
    "fk_batch": "arm.fk_batch", "urdf": "arm.urdf",
    "scenarios": "task.scenarios", "trajectory": "task.trajectory",
    "placement": "task.placement", "environments": "task.environments",
    "environments.base": "task.environments.base",
    "environments.circle": "task.environments.circle",
    "environments.free": "task.environments.free",
    "environments.wall": "task.environments.wall",
    "reference_cache": "task.reference_cache",
    "gains": "controllers.gains", "simulator": "sim.simulator", "config": "overrides",
    "keys": "runs.keys", "run": "runs.run", "recording": "results.recording",
    "metrics": "results.metrics", "reproduce": "paper.reproduce", "envelope": "paper.envelope",
    "audit": "paper.audit", "figures.tables": "results.tables",
}

_PREFIX = "planar_ctrl."


class _Alias:
    """Loads an old path as the module at its new one (a loader by protocol: subclassing
    importlib.abc would cost ``import planar_ctrl`` 5 ms of importlib.resources)."""

    def __init__(self, new: str) -> None:
        self.new = new
        self._own: tuple[Any, Any] = (None, None)

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        warnings.warn(f"{spec.name} moved to {self.new} in planar-ctrl 0.2; the old path "
                      "goes in the next release", DeprecationWarning, stacklevel=4)
        module = importlib.import_module(self.new)
        self._own = (module.__spec__, module.__loader__)
        return module

    def exec_module(self, module: ModuleType) -> None:
        """Nothing to run (the module ran under its new name): give it back its own spec,
        which the import machinery set to the alias's after :meth:`create_module`."""
        module.__spec__, module.__loader__ = self._own


class _Finder:
    """Answers only for the old paths in :data:`MOVED`."""

    def find_spec(self, fullname: str, path: Sequence[str] | None,
                  target: ModuleType | None = None) -> importlib.machinery.ModuleSpec | None:
        if not fullname.startswith(_PREFIX):
            return None
        new = MOVED.get(fullname[len(_PREFIX):])
        if new is None:
            return None
        loader: Any = _Alias(_PREFIX + new)  # a Loader by protocol (see _Alias)
        return importlib.machinery.ModuleSpec(fullname, loader)


def install() -> None:
    """Put the finder first on :data:`sys.meta_path` (once).

    First, because the path finder would otherwise find ``environments/wall.py``
    through the aliased package's ``__path__`` and load a second copy of it.
    """
    if not any(isinstance(f, _Finder) for f in sys.meta_path):
        sys.meta_path.insert(0, _Finder())
