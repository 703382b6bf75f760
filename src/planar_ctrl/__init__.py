"""planar-ctrl: model-based control of planar serial arms on Pinocchio.

The names a script needs are here, at the package root::

    from planar_ctrl import RunSpec, run, read_recording

They load on first use (PEP 562), so ``import planar_ctrl`` and the CLI's
``--help`` stay as light as before: nothing heavy (Pinocchio, h5py, Dask) is
imported until a name that needs it is touched.  The layers behind them, bottom
up: ``arm`` (URDF, Pinocchio model, kinematics), ``task`` (references and
environments), ``controllers``, ``sim`` (plants and the driver loop),
``results`` (recordings, metrics), ``runs`` (a run from its keys), then
``figures``, ``replay``, ``sweep``, ``paper`` and ``cli`` on top.
"""

from __future__ import annotations

import importlib
import sys
import types
from typing import TYPE_CHECKING, Any

from . import _moved
from ._version import __version__
from .errors import (
    ConfigError,
    ControllerError,
    ControllerFailedError,
    MissingDependencyError,
    PlanarCtrlError,
    PlanarCtrlWarning,
    RecordingError,
    RecordingExistsError,
    RecordingNotFoundError,
    UnreachableError,
    URDFError,
)

if TYPE_CHECKING:
    from .arm.load import load_arm
    from .arm.model import ArmModel
    from .controllers import ControlInput, Controller, Sum, controller_names, make_controller
    from .controllers.registry import register
    from .results.recording import Recording, read_recording
    from .runs.output import Output
    from .runs.plan import RunPlan
    from .runs.run import RunOutcome, RunSpec, run
    from .sim import SimConfig, SimResult, simulate
    from .task.reference import Reference
    from .task.scenarios import Task, build_task


#: Public name -> the module that defines it (imported on first access).
_LAZY: dict[str, str] = {
    "ArmModel": "arm.model",
    "load_arm": "arm.load",
    "Reference": "task.reference",
    "Task": "task.scenarios",
    "build_task": "task.scenarios",
    "ControlInput": "controllers",
    "Controller": "controllers",
    "Sum": "controllers",
    "controller_names": "controllers",
    "make_controller": "controllers",
    "register": "controllers.registry",
    "SimConfig": "sim",
    "SimResult": "sim",
    "simulate": "sim",
    "Recording": "results.recording",
    "read_recording": "results.recording",
    "Output": "runs.output",
    "RunOutcome": "runs.run",
    "RunPlan": "runs.plan",
    "RunSpec": "runs.run",
    "run": "runs.run",
}

__all__ = [
    "ArmModel",
    "ConfigError",
    "ControlInput",
    "Controller",
    "ControllerError",
    "ControllerFailedError",
    "MissingDependencyError",
    "Output",
    "PlanarCtrlError",
    "PlanarCtrlWarning",
    "Recording",
    "RecordingError",
    "RecordingExistsError",
    "RecordingNotFoundError",
    "Reference",
    "RunOutcome",
    "RunPlan",
    "RunSpec",
    "SimConfig",
    "SimResult",
    "Sum",
    "Task",
    "URDFError",
    "UnreachableError",
    "__version__",
    "build_task",
    "controller_names",
    "load_arm",
    "make_controller",
    "read_recording",
    "register",
    "run",
    "simulate",
]


def __getattr__(name: str) -> Any:
    home = _LAZY.get(name)
    if home is None:
        raise AttributeError(f"module 'planar_ctrl' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{home}"), name)
    globals()[name] = value  # later lookups skip this hook
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})


class _Root(types.ModuleType):
    """The package's module type: an old module path never hides a public name."""

    def __setattr__(self, name: str, value: Any) -> None:
        # `import planar_ctrl.run` (a 0.1 path, see _moved) makes the import system bind
        # the package attribute `run` to that module; the public `run` is the function.
        if name in _LAZY and isinstance(value, types.ModuleType):
            return
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Root
_moved.install()
