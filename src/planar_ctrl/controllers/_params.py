"""Validation helpers shared by controller configs."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..errors import ConfigError, ControllerError

__all__ = ["check_gains", "check_scalar", "gain_vector"]


def check_gains(key: str, values: Sequence[float], *, positive: bool = False) -> None:
    """Raise :class:`ConfigError` unless ``values`` is a non-empty tuple of finite gains >= 0."""
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as err:
        raise ConfigError(key, values, "a list of finite numbers") from err
    if arr.ndim != 1 or arr.size == 0:
        raise ConfigError(key, values, "a non-empty list of numbers, one per joint")
    if not np.all(np.isfinite(arr)) or np.any(arr < 0) or (positive and np.any(arr == 0)):
        bound = "> 0" if positive else ">= 0"
        raise ConfigError(key, values, f"finite gains {bound}, one per joint")


def check_scalar(key: str, value: float, *, lo: float = 0.0, strict: bool = False) -> None:
    """Raise :class:`ConfigError` unless ``value`` is finite and >= lo (> lo if strict)."""
    ok = isinstance(value, (int, float)) and math.isfinite(value)
    ok = ok and (value > lo if strict else value >= lo)
    if not ok:
        raise ConfigError(key, value, f"a finite number {'>' if strict else '>='} {lo}")


def gain_vector(owner: str, key: str, values: Sequence[float], nv: int) -> np.ndarray:
    """Gains as an (nv,) array; a 1-element list is broadcast to every joint."""
    arr = np.asarray(values, dtype=float)
    if arr.size == 1:
        return np.full(nv, float(arr[0]))
    if arr.size != nv:
        raise ControllerError(
            f"{owner}: {key} has {arr.size} entries but the arm has {nv} joints"
        )
    return arr.copy()
