"""Recording a controller's signals: one preallocated array per name, one row per step.

A Python controller declares its signals by filling ``controller.signals`` in
``compute``; the first step fixes their names and shapes, and a later step that
changes either is refused (:class:`~planar_ctrl.errors.ControllerOutputError`)
rather than recorded wrongly.  A kernel declares them in its
:class:`~planar_ctrl.controllers.kernel.KernelSpec` and writes the same arrays.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, NoReturn

import numpy as np

from ..controllers.kernel import KernelSignal
from ..errors import ControllerOutputError

__all__ = ["SignalLog"]


class SignalLog:
    """The signal arrays of one run.

    Args:
        controller: The controller's name (for errors).
        n: Rows (steps) of the run.

    Attributes:
        arrays: Name -> (n, *shape) array, in the order the signals were declared.
    """

    def __init__(self, controller: str, n: int) -> None:
        self.controller = controller
        self.n = n
        self.arrays: dict[str, np.ndarray] = {}
        self._rows: list[tuple[np.ndarray, str, tuple[int, ...]]] | None = None

    def allocate(self, signals: Sequence[KernelSignal]) -> list[np.ndarray]:
        """Arrays for declared signals (a kernel's), in their order."""
        for sig in signals:
            self.arrays[sig.name] = np.zeros((self.n, *sig.shape))
        return list(self.arrays.values())

    def _start(self, sig: Mapping[str, Any]) -> list[tuple[np.ndarray, str, tuple[int, ...]]]:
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

    def _changed(self, k: int, sig: Mapping[str, Any]) -> NoReturn:
        assert self._rows is not None  # called after _start
        before = [key for _, key, _ in self._rows]
        raise ControllerOutputError(self.controller, k, f"the names of step 0 {before}",
                                    f"{list(sig)}", what="signals changed names:")
