"""The controller interface and the sum that composes controllers.

A controller is called once per simulation step with a :class:`ControlInput`
and returns joint torques ``tau`` (nv,) that the simulator holds over the step
(a digital controller with a zero-order hold).  It may publish named internal
signals in :attr:`Controller.signals`, recorded under ``controller/`` in the
HDF5 file.  A controller with a compiled twin says so in
:meth:`Controller.native_kernel`; see ``docs/architecture.md``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..arm.model import ArmModel
from ..errors import ControllerError
from .kernel import KernelSpec, kernel_applies, sum_kernel

__all__ = ["ControlInput", "Controller", "Sum", "wrong_joint_keys"]


@dataclass(slots=True)
class ControlInput:
    """Everything a controller may read at step k.

    The arrays are read-only views of the plant's buffers, refilled in place at
    every step: copy what you keep (``inp.q.copy()``), and never write into them
    (numpy raises ``ValueError: assignment destination is read-only``).  World
    quantities are in the arm's plane: x, y in metres, phi and wz about the
    plane's normal.

    Attributes:
        k: Step index.
        t: Time [s].
        q: Joint positions [rad], (nq,).
        v: Joint velocities [rad/s], (nv,).
        q_ref: Reference joint positions [rad], (nq,).
        v_ref: Reference joint velocities [rad/s], (nv,).
        a_ref: Reference joint accelerations [rad/s^2], (nv,).
        x: Tip pose (x [m], y [m], phi [rad]), (3,).
        xd: Tip velocity (vx, vy [m/s], wz [rad/s]), (3,).
        x_ref: Reference tip pose, (3,).
        xd_ref: Reference tip velocity, (3,).
        xdd_ref: Reference tip acceleration, (3,).
        J: Planar tip Jacobian (rows vx, vy, wz), (3, nv).
        force: Measured contact force on the tip, world frame [N], (2,).
        f_n: Measured normal force f >= 0 [N] (the paper's f).
        f_n_ref: Desired normal force F^d [N].
        normal: Unit direction in which the tip pushes on the surface [-], (2,).
    """

    k: int
    t: float
    q: np.ndarray
    v: np.ndarray
    q_ref: np.ndarray
    v_ref: np.ndarray
    a_ref: np.ndarray
    x: np.ndarray
    xd: np.ndarray
    x_ref: np.ndarray
    xd_ref: np.ndarray
    xdd_ref: np.ndarray
    J: np.ndarray
    force: np.ndarray
    f_n: float
    f_n_ref: float
    normal: np.ndarray


class Controller(ABC):
    """Base class of every controller.

    Subclasses set ``name`` and, when they have parameters, ``Config`` (a frozen
    dataclass validated in ``__post_init__``, whose fields are the ``--set``
    keys) and accept ``config`` in ``__init__``.  :meth:`reset` is called by
    the simulator before the first step; :meth:`compute` at every step.

    Attributes:
        config: The parameters (an instance of ``Config``), or ``None``.
        arm: The arm of the current run (set by :meth:`reset`).
        dt: The control period of the current run [s] (set by :meth:`reset`).
        signals: Internal signals of the last :meth:`compute`, name -> float or
            array, recorded every step under ``controller/<name>``.  Fill it in
            ``compute`` (``self.signals["e"] = e``); keep the same names and
            shapes at every step (the simulator refuses a change).  Cleared by
            :meth:`reset`.
    """

    #: Registry name.
    name: ClassVar[str] = "controller"
    #: Frozen dataclass of parameters, or ``None``.
    Config: ClassVar[type | None] = None
    #: Dotted config keys that hold one value per joint (or one for all): checked
    #: against the arm's nv before a run, all at once (:func:`wrong_joint_keys`).
    JOINT_KEYS: ClassVar[tuple[str, ...]] = ()
    #: Config groups that are parts with registry names of their own, (group, name):
    #: their fields' ``--set`` keys are ``<name>.<field>`` (:mod:`planar_ctrl.runs.keys`).
    KEY_PARTS: ClassVar[tuple[tuple[str, str], ...]] = ()

    def __init__(self, config: Any = None) -> None:
        cfg_type = type(self).Config
        if cfg_type is not None:
            config = cfg_type() if config is None else config
            if not isinstance(config, cfg_type):
                raise ControllerError(
                    f"{self.name}: config must be a {cfg_type.__name__}, "
                    f"got {type(config).__name__}"
                )
        self.config = config
        self.arm: ArmModel | None = None
        self.dt = 0.0
        self.signals: dict[str, Any] = {}

    def reset(self, arm: ArmModel, dt: float) -> None:
        """Prepare for a new run on ``arm`` with step ``dt`` [s]; clears internal state."""
        self.arm = arm
        self.dt = dt
        self.signals = {}

    @abstractmethod
    def compute(self, inp: ControlInput) -> np.ndarray:
        """Joint torque [N m] to hold over this step, a float array of shape (nv,)."""

    @property
    def label(self) -> str:
        """What summaries and recordings call this controller: its name (a sum joins its
        parts' names with ``+``)."""
        return self.name

    def native_kernel(self) -> KernelSpec | None:
        """The compiled twin of this controller after :meth:`reset`, or ``None``.

        ``None`` (the default) runs :meth:`compute` from Python at every step.  A
        kernel must give what :meth:`compute` gives; built-in controllers return
        one only for their own class (see
        :func:`~planar_ctrl.controllers.kernel.kernel_applies`).
        """
        return None

    def __add__(self, other: Controller) -> Sum:
        if not isinstance(other, Controller):
            return NotImplemented
        left = list(self.parts) if isinstance(self, Sum) else [self]
        right = list(other.parts) if isinstance(other, Sum) else [other]
        return Sum([*left, *right])

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.config!r})"


class Sum(Controller):
    """``tau = sum_i tau_i``: a general composition of controllers.

    Each part's signals are published under ``"<part name>/<signal>"``, plus
    ``"<part name>/tau"`` (unless ``publish_tau`` is off, for parts that publish
    their own torque), so the recording keeps every contribution.

    Args:
        parts: The controllers to add; names must be unique.
        publish_tau: Also record each part's torque.
    """

    name = "sum"

    def __init__(self, parts: Sequence[Controller], publish_tau: bool = True) -> None:
        super().__init__(None)
        if not parts:
            raise ControllerError("sum: needs at least one controller")
        names = [p.name for p in parts]
        if len(set(names)) != len(names):
            raise ControllerError(f"sum: part names must be unique, got {names}")
        self.parts = tuple(parts)
        self.publish_tau = publish_tau
        self._keys: dict[str, list[tuple[str, str]]] = {}

    def reset(self, arm: ArmModel, dt: float) -> None:
        super().reset(arm, dt)
        self._keys = {}
        for part in self.parts:
            part.reset(arm, dt)

    def compute(self, inp: ControlInput) -> np.ndarray:
        total = None
        sig = self.signals
        for part in self.parts:
            tau = part.compute(inp)
            total = tau if total is None else total + tau
            pname = part.name
            if self.publish_tau:
                sig[pname + "/tau"] = tau
            psig = part.signals
            keys = self._keys.get(pname)
            if keys is None or len(keys) != len(psig):
                # Prefixed names are built once, not every step.
                keys = self._keys[pname] = [(k, pname + "/" + k) for k in psig]
            for key, full in keys:
                sig[full] = psig[key]
        assert total is not None  # parts is non-empty (checked in __init__)
        return total.copy() if len(self.parts) == 1 else total

    @property
    def label(self) -> str:
        # A named composition (``proposed``) keeps its name; a plain sum shows its parts.
        return "+".join(p.label for p in self.parts) if self.name == Sum.name else self.name

    def native_kernel(self) -> KernelSpec | None:
        """The sum of the parts' kernels when every part has one."""
        if not kernel_applies(self, Sum) or self.arm is None:
            return None
        return sum_kernel(self.parts, self.publish_tau, self.arm.nv)

    def __repr__(self) -> str:
        return " + ".join(repr(p) for p in self.parts)


def wrong_joint_keys(controller: Controller, nv: int, prefix: str = "") -> dict[str, int]:
    """The per-joint keys (:attr:`Controller.JOINT_KEYS`) whose length is neither 1 nor
    ``nv``, key -> length; a sum without keys of its own is searched part by part
    (keys ``"<part>.<key>"``)."""
    out: dict[str, int] = {}
    keys = type(controller).JOINT_KEYS
    if not keys and isinstance(controller, Sum):
        for part in controller.parts:
            out.update(wrong_joint_keys(part, nv, f"{prefix}{part.name}."))
        return out
    for key in keys:
        value: Any = controller.config
        for name in key.split("."):
            value = getattr(value, name)
        if len(value) not in (1, nv):
            out[prefix + key] = len(value)
    return out
