"""Registers the built-in controllers (imported by the registry on first use)."""

from __future__ import annotations

from .computed_torque import ComputedTorque
from .fuzzy_pid import FuzzyPID
from .hybrid import Hybrid
from .impedance import Impedance
from .nn_pid import NNPID
from .pd import PD, PDGravity
from .proposed import Proposed
from .registry import register

__all__: list[str] = []

for _cls in (PD, PDGravity, NNPID, FuzzyPID, Proposed, ComputedTorque, Impedance, Hybrid):
    register(_cls)
