"""Bundled URDFs of the paper's arm, installed as package data (``planar_ctrl.arm.urdf``).

``planar_3dof.urdf`` (point masses at the distal link ends) is the default;
``planar_3dof_rods.urdf`` is the uniform-slender-rod reading.  See
``docs/paper-notes.md`` for why the point-mass reading is the default.
"""
