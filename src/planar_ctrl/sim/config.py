"""Simulator settings."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..choices import BACKENDS, INTEGRATORS  # there for the CLI's parser (no heavy import)
from ..errors import ConfigError
from .actuation import whole_steps

__all__ = ["BACKENDS", "INTEGRATORS", "SimConfig"]


@dataclass(frozen=True)
class SimConfig:
    """Simulator settings.

    Attributes:
        dt: Fixed step [s] (the paper: 1 ms).
        integrator: ``"rk4"`` (classic 4-stage) or ``"euler"`` (semi-implicit:
            ``v += dt a(q, v)`` then ``q += dt v``).
        saturate: Clip the controller's torque to the URDF effort limits.
        max_speed: Divergence bound on any joint speed [rad/s].
        backend: The plant: ``"native"`` (the compiled plant of
            :mod:`planar_ctrl.native`, for revolute-about-z chains on the wall, the
            bore or free space), ``"python"`` (:class:`~planar_ctrl.sim.PythonPlant`:
            any arm and environment, the oracle) or ``"auto"`` (native where it is
            built and applies, else Python).  Either plant runs any controller: a
            controller's kernel where the compiled plant has one, else its
            ``compute`` from Python once per step.
        kernels: Run a controller's compiled kernel when the plant can (``False``:
            always call its ``compute`` from Python, e.g. to compare the two).
        control_dt: The controller's period [s], a whole multiple of ``dt``; ``None``:
            ``dt``.  The controller runs every :attr:`control_every` steps and its
            torque is held in between (zero-order hold); its own ``dt`` is this.
    """

    dt: float = 1e-3
    integrator: str = "rk4"
    saturate: bool = False
    max_speed: float = 200.0
    backend: str = "auto"
    kernels: bool = True
    control_dt: float | None = None

    def __post_init__(self) -> None:
        if not (isinstance(self.dt, (int, float)) and math.isfinite(self.dt) and self.dt > 0):
            raise ConfigError("dt", self.dt, "a finite step > 0 [s]")
        if self.integrator not in INTEGRATORS:
            raise ConfigError("integrator", self.integrator, f"one of {list(INTEGRATORS)}")
        if not (math.isfinite(self.max_speed) and self.max_speed > 0):
            raise ConfigError("max_speed", self.max_speed, "a finite speed > 0 [rad/s]")
        if self.backend not in BACKENDS:
            raise ConfigError("backend", self.backend, f"one of {list(BACKENDS)}")
        if not isinstance(self.kernels, bool):
            raise ConfigError("kernels", self.kernels, "true or false")
        _ = self.control_every  # validates control_dt

    @property
    def control_every(self) -> int:
        """Integrator steps per controller update (``control_dt / dt``, 1 by default)."""
        if self.control_dt is None:
            return 1
        return whole_steps("control_dt", self.control_dt, self.dt)

    @property
    def controller_dt(self) -> float:
        """The period the controller sees [s] (``control_dt``, else ``dt``)."""
        return self.dt if self.control_dt is None else self.control_every * self.dt
