"""Free space: no contact."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import Environment, native_env

__all__ = ["FreeConfig", "FreeSpace"]


@dataclass(frozen=True)
class FreeConfig:
    """Free space has no parameters."""


class FreeSpace(Environment):
    """No force anywhere; the force-control direction defaults to +x."""

    name = "free"

    def __init__(self, config: FreeConfig | None = None) -> None:
        self.config = config or FreeConfig()

    def force(self, x: float, y: float) -> tuple[float, float, float]:
        return 0.0, 0.0, 0.0

    def normal(self, x: float, y: float) -> tuple[float, float]:
        return 1.0, 0.0

    def normals(self, xy: np.ndarray) -> np.ndarray:
        out = np.zeros((np.asarray(xy).shape[0], 2))  # (N, 2)
        out[:, 0] = 1.0
        return out

    def desired_force(self, x_ref: np.ndarray) -> np.ndarray:
        return np.zeros(np.asarray(x_ref).shape[0])

    def native_spec(self) -> dict[str, float] | None:
        return native_env(0) if self._exact(FreeSpace) else None
