"""example-robot-data's robots by name, through its loaders (``--robot NAME``)."""

from __future__ import annotations

import stat
from pathlib import Path
from typing import Any

from ..errors import ConfigError

__all__ = ["robot_names", "robot_source", "robot_urdf"]


def _loaders() -> dict[str, Any]:
    try:
        from example_robot_data.robots_loader import ROBOTS
    except ImportError as err:  # a dependency, but a broken install should say so
        raise ConfigError("robot", "", "a name, with example-robot-data installed",
                          detail=str(err)) from err
    return dict(ROBOTS)


def robot_names() -> list[str]:
    """The robots example-robot-data knows, sorted."""
    return sorted(_loaders())


def robot_urdf(name: str) -> Path:
    """The URDF file of example-robot-data's robot ``name``, found by its loader.

    Only the file is located here: the arm is loaded, validated and checked for
    planarity as any URDF is (:meth:`planar_ctrl.arm.model.ArmModel.from_urdf`), so a
    robot that is not a planar serial arm is refused naming the joint.

    Raises:
        ConfigError: An unknown name (the valid ones are listed) or a missing file.
    """
    loaders = _loaders()
    if name not in loaders:
        raise ConfigError("robot", name, "an example-robot-data robot: "
                          + ", ".join(sorted(loaders)))
    from example_robot_data.robots_loader import getModelPath

    loader = loaders[name]
    try:
        root = Path(getModelPath(loader.path))
    except (OSError, ValueError) as err:  # its own "cannot find" error is an IOError
        raise ConfigError("robot", name, "an installed example-robot-data robot",
                          detail=str(err)) from err
    path = root / loader.path / getattr(loader, "urdf_subpath", "urdf") / loader.urdf_filename
    if not path.is_file():
        raise ConfigError("robot", name, "a robot whose URDF is installed", detail=str(path))
    return path


def _bundled_file(urdf: str) -> bool:
    """``urdf`` is a regular file of a URDF's size holding the bundled arm (never reads a
    device, a FIFO or a huge file: loading refuses those, naming why)."""
    from .urdf_file import MAX_URDF_BYTES, is_bundled

    try:
        st = Path(urdf).stat()
    except (OSError, ValueError):
        return False
    return stat.S_ISREG(st.st_mode) and st.st_size <= MAX_URDF_BYTES and is_bundled(urdf)


def robot_source(urdf: str | None, robot: str | None, tip_frame: str = "tip"
                 ) -> tuple[str | None, str]:
    """The (URDF path, tip frame) an arm source names: ``robot`` is its URDF file; for a
    robot or a URDF other than the bundled arm, the default tip ``"tip"`` means ``"auto"``
    (which takes a frame named ``tip`` first, and a user's tip frame is often called
    otherwise); for the bundled arm (``urdf`` ``None`` or its file), ``tip_frame`` as given.

    Raises:
        ConfigError: Both ``urdf`` and ``robot``, or an unknown robot.
    """
    from .rules import AUTO_TIP  # here: the rules import Pinocchio, the names need not

    auto = AUTO_TIP if tip_frame == "tip" else tip_frame
    if robot is None:
        return urdf, (tip_frame if urdf is None or _bundled_file(urdf) else auto)
    if urdf is not None:
        raise ConfigError("robot", robot, "a robot or a URDF, not both",
                          detail=f"urdf={urdf!r} given too")
    return str(robot_urdf(robot)), auto
