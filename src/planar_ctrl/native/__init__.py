"""The compiled extension: the plant's step and the controllers' kernels in C++.

``planar_ctrl.native._core`` holds the compiled plant (RK4 or semi-implicit
Euler, the torque held over the step, contact at every stage through the tip
Jacobian, Pinocchio's C++ ABA; :class:`planar_ctrl.sim.CompiledPlant` wraps it)
and a C++ kernel for every built-in controller (each class's
``native_kernel``).  The pure-Python plant (:class:`planar_ctrl.sim.PythonPlant`)
is its oracle; ``tests/test_plants.py`` and ``tests/test_kernels.py`` compare them.

The extension is built by ``pip install .`` when a C++17 compiler is present;
without it everything runs on the Python plant.
"""

from __future__ import annotations

import importlib
from types import ModuleType

from ..errors import NativeUnavailableError

__all__ = ["available", "load", "unavailable_reason"]

_core: ModuleType | None = None
_error: str | None = None


def load() -> ModuleType:
    """The compiled module.

    Raises:
        NativeUnavailableError: It was not built (no compiler at install time) or fails to load.
    """
    global _core, _error
    if _core is None and _error is None:
        try:
            _core = importlib.import_module("planar_ctrl.native._core")
        except ImportError as err:
            _error = (f"planar_ctrl.native._core is not importable ({err}); it is built by "
                      "`pip install .` with a C++17 compiler (in a checkout: `pip install -e .`)")
    if _core is None:
        raise NativeUnavailableError(_error or "planar_ctrl.native._core is not importable")
    return _core


def available() -> bool:
    """True if the compiled extension can be used."""
    try:
        load()
    except NativeUnavailableError:
        return False
    return True


def unavailable_reason() -> str | None:
    """Why the compiled extension cannot be loaded, or ``None`` if it can."""
    try:
        load()
    except NativeUnavailableError as err:
        return str(err)
    return None
