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

    def desired_force(self, x_ref: np.ndarray) -> np.ndarray:
        return np.zeros(np.asarray(x_ref).shape[0])

    def native_spec(self) -> dict[str, float] | None:
        return native_env(0) if self._exact(FreeSpace) else None
