"""The environment interface: what the world pushes back on the tip with."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np

__all__ = ["Environment"]


class Environment(ABC):
    """A contact environment seen by the tip point.

    Subclasses hold a frozen config dataclass in ``config`` whose fields are the
    ``env.*`` keys of ``planar-ctrl run --set``.
    """

    #: Registry name (``wall``, ``circle``, ``free``).
    name: ClassVar[str]

    def __init__(self, config: Any = None) -> None:
        self.config = config

    @abstractmethod
    def force(self, x: float, y: float) -> tuple[float, float, float]:
        """Force the environment exerts **on the tip**, world frame.

        Args:
            x: Tip x position [m].
            y: Tip y position [m].

        Returns:
            ``(fx, fy, f_n)``: force components [N] and the normal-force
            magnitude f >= 0 [N] (the paper's f).
        """

    @abstractmethod
    def normal(self, x: float, y: float) -> tuple[float, float]:
        """Unit direction [-] in which the tip pushes on the surface near (x, y)."""

    @abstractmethod
    def desired_force(self, x_ref: np.ndarray) -> np.ndarray:
        """Desired normal force F^d [N] along a tip reference ``x_ref`` (N, 3), shape (N,)."""

    def desired_force_vector(self, x_ref: np.ndarray) -> np.ndarray:
        """Desired force the tip exerts on the surface, world frame [N], shape (N, 2)."""
        fd = self.desired_force(x_ref)
        n = np.array([self.normal(float(p[0]), float(p[1])) for p in x_ref])  # (N, 2)
        return fd[:, None] * n

    def contact_surface(self) -> dict[str, float | str]:
        """Geometry for drawing (replay): a dict with a ``"kind"`` key."""
        return {"kind": "none"}
