"""The arm: a planar serial URDF read, checked and loaded into Pinocchio.

``model`` (:class:`~planar_ctrl.arm.model.ArmModel`), ``urdf_file`` / ``urdf_check``
/ ``model_check`` / ``validation_cache`` (reading and checking a URDF, once per
content), ``plane`` and ``rules`` (the motion plane and what a planar arm must be),
``robots`` (example-robot-data arms), ``kinematics`` / ``ik_numeric`` / ``ik_path`` /
``fk_batch`` (the paper's closed forms, checked against Pinocchio, and batch forms),
``native_spec`` (the arm's numbers for the compiled extension), and the bundled
URDFs in ``urdf/``.  Nothing here knows about tasks, controllers or runs.
"""

from __future__ import annotations

__all__: list[str] = []
