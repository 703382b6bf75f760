"""The paper's controller: ADALINE-tuned PID (tau_theta) + fuzzy PID (tau_f)."""

from __future__ import annotations

from dataclasses import dataclass, field

from ..errors import ControllerError
from .base import Sum
from .fuzzy_pid import FuzzyPID, FuzzyPIDConfig
from .nn_pid import NNPID, NNPIDConfig

__all__ = ["Proposed", "ProposedConfig"]


@dataclass(frozen=True)
class ProposedConfig:
    """The two parts' configs: keys ``pid.*`` and ``fuzzy.*``."""

    pid: NNPIDConfig = field(default_factory=NNPIDConfig)
    fuzzy: FuzzyPIDConfig = field(default_factory=FuzzyPIDConfig)


class Proposed(Sum):
    """``tau = tau_theta + tau_f`` (Fig. 2), a :class:`Sum` of :class:`NNPID` and :class:`FuzzyPID`.

    Signals appear as ``nn-pid/...`` and ``fuzzy-pid/...``.
    """

    name = "proposed"
    Config = ProposedConfig
    JOINT_KEYS = ("pid.kp", "pid.ki", "pid.kd", "pid.o_min", "pid.o_max", "fuzzy.gain")
    KEY_PARTS = (("pid", "nn-pid"), ("fuzzy", "fuzzy-pid"))
    config: ProposedConfig

    def __init__(self, config: ProposedConfig | None = None) -> None:
        config = ProposedConfig() if config is None else config
        if not isinstance(config, ProposedConfig):
            raise ControllerError(f"proposed: config must be a ProposedConfig, got "
                                  f"{type(config).__name__}")
        # The parts publish tau_theta and tau_f themselves.
        super().__init__([NNPID(config.pid), FuzzyPID(config.fuzzy)], publish_tau=False)
        self.config = config

    def __repr__(self) -> str:
        return f"Proposed({self.config!r})"
