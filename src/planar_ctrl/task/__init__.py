"""The task: what the arm must do, as references and an environment.

``reference`` (:class:`~planar_ctrl.task.reference.Reference`, sampled per step),
``trajectory`` (Cartesian paths and their joint references), ``placement`` (where a
task sits in an arm's workspace), ``scenarios`` (the named tasks: wall, circle,
free), ``environments`` (contact models) and ``reference_cache``.  Built on ``arm``.
"""

from __future__ import annotations

__all__: list[str] = []
