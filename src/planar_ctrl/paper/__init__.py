"""The paper's studies: ``reproduce`` (its tables and figures), ``envelope`` (the
sampled parameter study) and ``audit`` (its equations checked against Pinocchio).
Built on ``runs``, ``figures`` and ``sweep``.
"""

from __future__ import annotations

__all__: list[str] = []
