"""A run from its keys: ``RunSpec`` in, a recording and a summary out.

``keys`` (the dotted ``--set`` key table), ``run`` (:func:`~planar_ctrl.runs.run.run`).
Built on every layer below (arm, task, controllers, sim, results).
"""

from __future__ import annotations

__all__: list[str] = []
