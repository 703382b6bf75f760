"""Recording a controller's signals: one preallocated array per name, one row per step.

A controller class declares its signals once (``SIGNALS``, resolved by
:meth:`~planar_ctrl.controllers.base.Controller.signal_specs`): its ``compute``
publishes them in ``controller.signals``, its kernel's
:class:`~planar_ctrl.controllers.kernel.KernelSpec` carries them and the kernel writes
the same arrays.  On the Python path the first step must publish exactly the
declared names and shapes; a class that declares none fixes them by its first step.
A later step that changes either is refused
(:class:`~planar_ctrl.errors.ControllerOutputError`) rather than recorded wrongly.

Names become HDF5 paths under ``controller/``, so they are checked where they first
appear (declared: before step 0; published: at step 0), not when the run is written:
:data:`NAME_RULE`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, NoReturn

import numpy as np

from ..controllers.kernel import KernelSignal
from ..errors import ControllerOutputError

__all__ = ["NAME_RULE", "SignalLog", "check_signal_names"]

#: What a signal name must be (it is a path in the recording's ``controller/`` group).
NAME_RULE = ("signal names non-empty, without a leading or trailing '/', an empty segment "
             "('a//b') or a segment '.' or '..', and none both a signal and a group of "
             "signals ('a' beside 'a/b')")


def _name_problem(name: str, names: set[str]) -> str | None:
    if not name:
        return "is empty"
    if name.startswith("/") or name.endswith("/"):
        return f"{'starts' if name.startswith('/') else 'ends'} with '/'"
    parts = name.split("/")
    if any(part in ("", ".", "..") for part in parts):
        return "has an empty, '.' or '..' segment"
    for i in range(1, len(parts)):
        group = "/".join(parts[:i])
        if group in names:
            return f"is under {group!r}, itself a signal"
    return None


def check_signal_names(controller: str, names: Sequence[Any], step: int = 0) -> None:
    """Refuse names the recording cannot hold, naming the first bad one and the rule.

    Raises:
        ControllerOutputError: A name breaks :data:`NAME_RULE`.
    """
    given = [str(n) for n in names]
    known = set(given)
    for name in given:
        problem = _name_problem(name, known)
        if problem is not None:
            raise ControllerOutputError(controller, step, NAME_RULE, f"{name!r}, which {problem}",
                                        what="signal name")


class SignalLog:
    """The signal arrays of one run.

    Args:
        controller: The controller's name (for errors).
        n: Rows (steps) of the run.
        declared: The signals the controller's class declares, or ``None``.

    Attributes:
        arrays: Name -> (n, *shape) array, in the order the signals were declared.
    """

    def __init__(self, controller: str, n: int,
                 declared: Sequence[KernelSignal] | None = None) -> None:
        self.controller = controller
        self.n = n
        self.declared = None if declared is None else list(declared)
        if self.declared is not None:
            check_signal_names(controller, [s.name for s in self.declared])
        self.arrays: dict[str, np.ndarray] = {}
        self._rows: list[tuple[np.ndarray, str, tuple[int, ...]]] | None = None

    def allocate(self, signals: Sequence[KernelSignal]) -> list[np.ndarray]:
        """Arrays for declared signals (a kernel's), in their order."""
        check_signal_names(self.controller, [s.name for s in signals])
        for sig in signals:
            self.arrays[sig.name] = np.zeros((self.n, *sig.shape))
        return list(self.arrays.values())

    def _start(self, sig: Mapping[str, Any]) -> list[tuple[np.ndarray, str, tuple[int, ...]]]:
        if self.declared is not None:
            self._check_declared(sig)
        else:
            check_signal_names(self.controller, list(sig))
        rows = []
        for key, val in sig.items():
            shape = tuple(np.shape(val))
            arr = self.arrays[str(key)] = np.zeros((self.n, *shape))
            rows.append((arr, str(key), shape))
        self._rows = rows
        return rows

    def record(self, k: int, sig: Mapping[str, Any]) -> None:
        """Row ``k`` from a Python controller's ``signals`` after its ``compute``."""
        rows = self._rows
        if rows is None:
            if k:  # step 0 published nothing: it fixed the names to none
                raise ControllerOutputError(self.controller, k, "the names of step 0 []",
                                            f"{list(sig)}", what="signals changed names:")
            rows = self._start(sig)
        if len(sig) != len(rows):
            self._changed(k, sig)
        for arr, key, shape in rows:
            try:
                val = sig[key]
            except KeyError:
                self._changed(k, sig)
            got = val.shape if type(val) is np.ndarray else np.shape(val)
            if got != shape:
                raise ControllerOutputError(
                    self.controller, k, f"shape {shape} (its shape at step 0)",
                    f"shape {tuple(got)}", what=f"signal {key!r} has")
            try:
                arr[k] = val
            except (TypeError, ValueError) as err:
                raise ControllerOutputError(self.controller, k, "a number or a numeric array",
                                            f"{type(val).__name__}",
                                            what=f"signal {key!r} is") from err

    def _check_declared(self, sig: Mapping[str, Any]) -> None:
        assert self.declared is not None  # called only then
        want = [(s.name, s.shape) for s in self.declared]
        got = [(str(key), tuple(np.shape(val))) for key, val in sig.items()]
        if got != want:
            raise ControllerOutputError(self.controller, 0, f"the declared signals {want}",
                                        f"{got}", what="signals are not the declared ones:")

    def _changed(self, k: int, sig: Mapping[str, Any]) -> NoReturn:
        assert self._rows is not None  # called after _start
        before = [key for _, key, _ in self._rows]
        raise ControllerOutputError(self.controller, k, f"the names of step 0 {before}",
                                    f"{list(sig)}", what="signals changed names:")
