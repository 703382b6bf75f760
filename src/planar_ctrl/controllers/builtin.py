"""The built-in controllers (the registry adds them on first use)."""

from __future__ import annotations

from .base import Controller
from .computed_torque import ComputedTorque
from .fuzzy_pid import FuzzyPID
from .hybrid import Hybrid
from .impedance import Impedance
from .nn_pid import NNPID
from .pd import PD, PDGravity
from .proposed import Proposed

__all__ = ["BUILTIN"]

#: Every built-in controller class, in the order the docs list them.
BUILTIN: tuple[type[Controller], ...] = (PD, PDGravity, NNPID, FuzzyPID, Proposed,
                                         ComputedTorque, Impedance, Hybrid)
