"""Simulation: a plant (compiled or Python), a driver loop, and what they read and write.

See ``docs/architecture.md`` for how the pieces fit.
"""

from __future__ import annotations

from .compiled import CompiledPlant
from .config import BACKENDS, INTEGRATORS, SimConfig
from .loop import drive
from .plant import Plant, PlantStatus, StepCode
from .python_plant import PythonPlant
from .result import SimResult, build_result
from .simulator import make_plant, simulate

__all__ = [
    "BACKENDS",
    "INTEGRATORS",
    "CompiledPlant",
    "Plant",
    "PlantStatus",
    "PythonPlant",
    "SimConfig",
    "SimResult",
    "StepCode",
    "build_result",
    "drive",
    "make_plant",
    "simulate",
]
