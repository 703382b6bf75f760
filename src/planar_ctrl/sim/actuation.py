"""Control rate and actuation (issue 21): ``sim.control_dt`` and ``actuator.*``.

``sim.control_dt`` makes the controller run every k = control_dt / dt integrator steps,
its torque held in between (:attr:`~planar_ctrl.sim.config.SimConfig.control_every`).
:class:`ActuatorConfig` (``actuator.*``) is what lies between the controller's torque
and today's effort saturation: a pure delay, a first-order lag and a rate limit.
:meth:`ActuatorConfig.resolve` turns it into the per-step numbers both plants read
(:class:`Actuation`).  Everything is off by default; the model and its discretisation
are in ``docs/realism.md`` ("Control rate", "Actuation").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ..errors import ConfigError

__all__ = ["Actuation", "ActuatorConfig", "whole_steps"]

#: How far a ratio may be from a whole number and still count as one (relative).
_TOL = 1e-9


def whole_steps(key: str, value: float, dt: float, *, least: int = 1) -> int:
    """``value / dt`` as a whole number >= ``least`` of steps.

    Raises:
        ConfigError: Naming ``key``, and the nearest valid values when it is not.
    """
    if not (isinstance(value, (int, float)) and not isinstance(value, bool)
            and math.isfinite(value) and value >= 0):
        raise ConfigError(key, value, f"a whole multiple of sim.dt={dt:g} s")
    ratio = value / dt
    k = round(ratio)
    if abs(ratio - k) <= _TOL * max(1.0, ratio) and k >= least:
        return int(k)
    lo, hi = max(least, math.floor(ratio)), max(least, math.ceil(ratio))
    near = sorted({lo, hi})
    nearest = " or ".join(f"{n * dt:.12g} s ({n} step{'' if n == 1 else 's'})" for n in near)
    raise ConfigError(key, value, f"a whole multiple of sim.dt={dt:g} s (the nearest: "
                      f"{nearest})", detail=f"{ratio:.6g} steps")


@dataclass(frozen=True)
class Actuation:
    """The actuator as both plants run it, per integrator step of ``dt``.

    Attributes:
        delay: The delay in whole steps (0: none).
        lag: The first-order lag is on.
        alpha: Its exact discrete gain, 1 - exp(-2 pi f_c dt) (1 without lag).
        rate: The rate limit [N m/s] (0: none); a step moves at most ``rate * dt``.
    """

    delay: int
    lag: bool
    alpha: float
    rate: float

    def native_spec(self) -> dict[str, Any]:
        """The numbers as the compiled plant reads them."""
        return {"delay": self.delay, "lag": self.lag, "alpha": self.alpha, "rate": self.rate}


@dataclass(frozen=True)
class ActuatorConfig:
    """The actuator (``actuator.*``), applied to the controller's torque before the
    effort saturation, in this order; each ``None`` is off.

    Attributes:
        delay: Pure delay [s], a whole number of ``sim.dt`` steps.
        cutoff: First-order lag's cutoff frequency f_c [Hz] (time constant 1 / (2 pi f_c)).
        rate_limit: Bound on |d tau / dt| [N m/s], per joint.
    """

    delay: float | None = None
    cutoff: float | None = None
    rate_limit: float | None = None

    def __post_init__(self) -> None:
        if self.delay is not None and not (
                isinstance(self.delay, (int, float)) and math.isfinite(self.delay)
                and self.delay >= 0):
            raise ConfigError("actuator.delay", self.delay, "a delay >= 0 [s]")
        for key, unit in (("cutoff", "Hz"), ("rate_limit", "N m/s")):
            x = getattr(self, key)
            if x is not None and not (isinstance(x, (int, float)) and not isinstance(x, bool)
                                      and math.isfinite(x) and x > 0):
                raise ConfigError(f"actuator.{key}", x, f"a finite value > 0 [{unit}]")

    def resolve(self, dt: float) -> Actuation | None:
        """The per-step actuator for a step ``dt`` [s], or ``None`` when it is off.

        Raises:
            ConfigError: ``delay`` is not a whole number of steps (the nearest named).
        """
        delay = 0 if self.delay is None else whole_steps("actuator.delay", self.delay, dt,
                                                         least=0)
        if delay == 0 and self.cutoff is None and self.rate_limit is None:
            return None
        lag = self.cutoff is not None
        alpha = -math.expm1(-2.0 * math.pi * self.cutoff * dt) if self.cutoff is not None else 1.0
        return Actuation(delay, lag, alpha, float(self.rate_limit or 0.0))
