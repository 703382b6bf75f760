"""The paper's controller: ADALINE-tuned PID (tau_theta) + fuzzy PID (tau_f)."""

from __future__ import annotations

from dataclasses import dataclass, field

from .composition import Composition
from .fuzzy_pid import FuzzyPID, FuzzyPIDConfig
from .nn_pid import NNPID, NNPIDConfig

__all__ = ["Proposed", "ProposedConfig"]


@dataclass(frozen=True)
class ProposedConfig:
    """The two parts' configs: keys ``nn-pid.*`` and ``fuzzy-pid.*``."""

    pid: NNPIDConfig = field(default_factory=NNPIDConfig)
    fuzzy: FuzzyPIDConfig = field(default_factory=FuzzyPIDConfig)


class Proposed(Composition):
    """``tau = tau_theta + tau_f`` (Fig. 2): :class:`NNPID` + :class:`FuzzyPID`.

    Signals appear as ``nn-pid/...`` and ``fuzzy-pid/...``.
    """

    name = "proposed"
    Config = ProposedConfig
    PARTS = (("pid", NNPID), ("fuzzy", FuzzyPID))
    PUBLISH_TAU = False  # the parts publish tau_theta and tau_f themselves
    config: ProposedConfig
