"""planar-ctrl: model-based control of planar serial arms on Pinocchio."""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["__version__"]
