"""What a controller class declares once: per-joint config fields, signals, gain bounds.

* **Per-joint fields** are marked in the config's type, ``kp: PerJoint = (31.0, 45.0,
  15.0)``: their keys (:func:`joint_fields`) are checked against the arm's nv before a
  run, and a config that nests another (``pid: NNPIDConfig``) brings its parts' keys
  (``pid.kp``, ...) with it.
* **Signals** are declared on the class, ``SIGNALS = (Signal("O", JOINTS), Signal("U"))``:
  names and shapes (per joint, fixed, or scalar), in the order ``compute`` publishes
  them (:meth:`~planar_ctrl.controllers.base.Controller.emit`), the kernel logs them
  and the recording holds them.
* **Gain bounds** (:class:`GainBounds`) name the signal of a gain multiplier and its
  bounds, for the bound-occupancy metric (:func:`planar_ctrl.results.metrics.gain_bounds`).
"""

from __future__ import annotations

import dataclasses
import functools
import typing
from dataclasses import dataclass
from typing import Annotated, Any, NamedTuple

from .kernel import KernelSignal

__all__ = ["JOINTS", "PER_JOINT", "GainBounds", "PerJoint", "Signal", "config_part", "joint_fields"]


class _PerJointMarker:
    """The marker :data:`PerJoint` carries in its metadata."""

    def __repr__(self) -> str:
        return "PER_JOINT"


#: Metadata that marks a config field as one value per joint (or one for all).
PER_JOINT = _PerJointMarker()
#: A config field holding one value per joint, or one for every joint.
PerJoint = Annotated[tuple[float, ...], PER_JOINT]
#: A signal dimension of the arm's nv.
JOINTS = "nv"


@functools.lru_cache(maxsize=256)
def joint_fields(config_type: type, prefix: str = "") -> tuple[str, ...]:
    """The dotted keys of ``config_type``'s per-joint fields, nested configs included."""
    if not dataclasses.is_dataclass(config_type):
        return ()
    # include_extras keeps Annotated's metadata; the module's globals resolve the names.
    hints = typing.get_type_hints(config_type, include_extras=True)
    out: list[str] = []
    for f in dataclasses.fields(config_type):
        hint = hints.get(f.name)
        if PER_JOINT in getattr(hint, "__metadata__", ()):
            out.append(prefix + f.name)
        elif isinstance(hint, type) and dataclasses.is_dataclass(hint):
            out.extend(joint_fields(hint, f"{prefix}{f.name}."))
    return tuple(out)


@dataclass(frozen=True)
class Signal:
    """One declared signal: its name and its shape per step.

    Attributes:
        name: The key in ``controller.signals`` and under ``controller/`` in the recording.
        shape: Dimensions, each an int or :data:`JOINTS` (the arm's nv); ``()`` is a scalar.
    """

    name: str
    shape: tuple[int | str, ...] = ()

    def __init__(self, name: str, *shape: int | str) -> None:
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "shape", tuple(shape))
        self.__post_init__()

    def __post_init__(self) -> None:
        if not self.name or "/" in self.name:
            raise ValueError(f"signal name {self.name!r}: non-empty, without '/'")
        for dim in self.shape:
            if dim != JOINTS and not (isinstance(dim, int) and dim > 0):
                raise ValueError(f"signal {self.name!r}: dimension {dim!r} is neither a "
                                 f"positive int nor {JOINTS!r}")

    def resolve(self, nv: int, prefix: str = "") -> KernelSignal:
        """The signal's name (with ``prefix``) and concrete shape on an arm of ``nv`` joints."""
        return KernelSignal(prefix + self.name,
                            tuple(nv if d == JOINTS else int(d) for d in self.shape))


class GainBounds(NamedTuple):
    """A gain multiplier's signal and bounds, read from a run's (JSON) config.

    Attributes:
        metric: The key of the occupancy in the run's metrics (``"nn_pid"``).
        signal: The signal's full name in the recording (``"O"``, ``"nn-pid/O"``).
        lower: Lower bounds, one per joint or one for all.
        upper: Upper bounds, likewise.
    """

    metric: str
    signal: str
    lower: list[float]
    upper: list[float]


def config_part(config: Any, group: str) -> Any:
    """``config[group]`` of a JSON config (a mapping), or ``None``."""
    return config.get(group) if isinstance(config, typing.Mapping) else None
