"""Registers the built-in controllers (imported by the registry on first use)."""

from __future__ import annotations

from .pd import PD, PDGravity
from .registry import register

__all__: list[str] = []

for _cls in (PD, PDGravity):
    register(_cls)
