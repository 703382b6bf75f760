"""Neural networks used by the controllers."""

from __future__ import annotations

from .adaline import Adaline, TappedDelayLine, lms_step_bound

__all__ = ["Adaline", "TappedDelayLine", "lms_step_bound"]
