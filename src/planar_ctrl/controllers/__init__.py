"""Controllers: one interface, many classes, composed by summing."""

from __future__ import annotations

from .base import ControlInput, Controller, Sum
from .pd import PD, PDConfig, PDGravity
from .registry import REGISTRY, controller_class, controller_names, make_controller, register

__all__ = [
    "PD",
    "REGISTRY",
    "ControlInput",
    "Controller",
    "PDConfig",
    "PDGravity",
    "Sum",
    "controller_class",
    "controller_names",
    "make_controller",
    "register",
]
