"""The compiled step loop: the simulator's hot path in C++ on Pinocchio's C++ API.

The Python loop (:func:`planar_ctrl.simulator.simulate` with ``backend="python"``)
is the reference: readable, general (any controller, any environment).  This
backend runs the same loop -- RK4 or semi-implicit Euler, the torque held over
the step, contact at every stage through the tip Jacobian, Pinocchio's ABA --
together with the paper's controllers (``proposed``, ``nn-pid``, ``fuzzy-pid``)
against the wall, the bore or free space, without leaving C++ between steps.
Both backends agree to round-off (``tests/test_native.py``).

The extension ``planar_ctrl.native._core`` is built by ``pip install .`` when a
C++17 compiler is present; without it everything falls back to Python.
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
    """True if the compiled loop can be used."""
    try:
        load()
    except NativeUnavailableError:
        return False
    return True


def unavailable_reason() -> str | None:
    """Why the compiled loop cannot be loaded, or ``None`` if it can."""
    try:
        load()
    except NativeUnavailableError as err:
        return str(err)
    return None
