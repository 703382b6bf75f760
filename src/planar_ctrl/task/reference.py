"""What a task asks of a run: its references, sampled at every step."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Reference"]


@dataclass(frozen=True)
class Reference:
    """Sampled references, one row per step (N rows).

    Attributes:
        t: Times [s], (N,).
        q, v, a: Joint references [rad, rad/s, rad/s^2], (N, nq).
        x, xd, xdd: Tip pose references and derivatives, (N, 3).
        f_n: Desired normal force F^d [N], (N,).
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    x: np.ndarray
    xd: np.ndarray
    xdd: np.ndarray
    f_n: np.ndarray

    def truncated(self, n: int) -> Reference:
        """The first ``n`` rows."""
        return Reference(*(getattr(self, f)[:n] for f in self.__dataclass_fields__))
