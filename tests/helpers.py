"""Controllers shared by the tests (loadable as ``tests.helpers:Zero``)."""

from __future__ import annotations

import numpy as np

from planar_ctrl.controllers.base import ControlInput, Controller

__all__ = ["Raises", "WrongShape", "Zero"]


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
