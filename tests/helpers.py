"""Controllers shared by the tests (loadable as ``tests.helpers:Zero``)."""

from __future__ import annotations

import numpy as np

from planar_ctrl.controllers.base import ControlInput, Controller

__all__ = ["Zero"]


class Zero(Controller):
    """No torque at all: the reference every tracking controller must beat."""

    name = "zero"

    def compute(self, inp: ControlInput) -> np.ndarray:
        return np.zeros(inp.q.shape[0])
