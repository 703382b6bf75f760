"""Kernel specs: how a controller hands its compiled twin to the compiled plant.

A controller whose :meth:`~planar_ctrl.controllers.base.Controller.native_kernel`
returns a :class:`KernelSpec` runs inside the compiled plant, whole chunks of
steps without the GIL; one that returns ``None`` (the default, and every
user's controller unless it says otherwise) is called from Python once per
step.  Both give the same run to round-off: ``tests/test_kernels.py`` checks
each kernel against its class's ``compute``, step by step and field by field.

A spec carries numbers only (``params``, read into the kernel's typed parameter
struct, ``Params::read`` in ``native/src/``), the signals the kernel writes (the
class's declared :attr:`~planar_ctrl.controllers.base.Controller.SIGNALS`, whose
order the compiled side takes by name), and three optional hooks that keep
the Python object in step with its kernel: ``begin`` (called with the first
observation, e.g. for a warning the Python path gives on its first step),
``finish`` (called with the kernel's final state, e.g. learned weights) and
``error`` (turns the kernel's failure code into the exception the Python path
would raise).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from .. import native

if TYPE_CHECKING:
    from .base import ControlInput, Controller

# KERNEL_KINDS is served by the module's __getattr__ (the compiled module's list).
__all__ = ["KERNEL_KINDS", "KernelSignal",  # noqa: F822 "KernelSpec", "kernel_applies", "kernel_kinds",
           "sum_kernel"]


def kernel_kinds() -> tuple[str, ...]:
    """The kinds the compiled module's kernel factory builds (each kernel registers
    itself in its own C++ file) and ``"sum"``.

    Raises:
        NativeUnavailableError: The extension is not built (the Python plant needs no kernel).
    """
    return tuple(native.load().KERNEL_KINDS)


def __getattr__(name: str) -> Any:
    # KERNEL_KINDS is the compiled module's own list, read when first asked for, so that
    # importing this module neither loads the extension nor needs it.
    if name == "KERNEL_KINDS":
        return kernel_kinds()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@dataclass(frozen=True)
class KernelSignal:
    """One recorded signal: its name and its shape per step (``()`` for a scalar)."""

    name: str
    shape: tuple[int, ...] = ()


@dataclass(frozen=True)
class KernelSpec:
    """A compiled controller: its kind, its numbers, its signals, and the hooks.

    Attributes:
        kind: One of :func:`kernel_kinds`: the owner class's registry name.
        params: Numbers and arrays the kernel reads (see each controller's
            ``native_kernel``).
        signals: The signals the kernel writes, in its order, unprefixed.
        parts: The parts of a ``"sum"`` kernel.
        part_names: Their names (signal prefixes).
        begin: ``begin(inp)`` with the first observation, before the first step.
        finish: ``finish(state)`` after the run, with the kernel's final state.
        error: ``error(code, info)`` -> the exception for a failure code and its
            four numbers.
    """

    kind: str
    params: Mapping[str, Any] = field(default_factory=dict)
    signals: tuple[KernelSignal, ...] = ()
    parts: tuple[KernelSpec, ...] = ()
    part_names: tuple[str, ...] = ()
    begin: Callable[[ControlInput], None] | None = None
    finish: Callable[[Mapping[str, Any]], None] | None = None
    error: Callable[[int, Sequence[float]], Exception] | None = None

    def __post_init__(self) -> None:
        # Checked only where a compiled side exists to disagree with.
        if native.available() and self.kind not in (kinds := kernel_kinds()):
            raise ValueError(f"kernel kind {self.kind!r} is not one of {list(kinds)}: no C++ "
                             "kernel registers it (native/src/kernels/*.cpp, then rebuild)")

    def flat(self) -> list[KernelSpec]:
        """This spec and its parts, in pre-order (the compiled kernels' ids)."""
        out = [self]
        for part in self.parts:
            out.extend(part.flat())
        return out

    def all_signals(self, prefix: str = "") -> list[KernelSignal]:
        """Every signal the tree writes, full names, in the order the compiled side binds them.

        A sum publishes, per part, ``"<part>/tau"`` (when ``publish_tau``) and then
        the part's own signals under ``"<part>/"``, as
        :class:`~planar_ctrl.controllers.base.Sum` does.
        """
        if self.kind != "sum":
            return [KernelSignal(prefix + s.name, s.shape) for s in self.signals]
        out: list[KernelSignal] = []
        publish = bool(self.params.get("publish_tau", False))
        for name, part in zip(self.part_names, self.parts, strict=True):
            if publish:
                out.append(KernelSignal(f"{prefix}{name}/tau", self.signals[0].shape))
            out.extend(part.all_signals(f"{prefix}{name}/"))
        return out


def kernel_applies(controller: Controller, owner: type) -> bool:
    """True if ``owner``'s kernel describes ``controller``: it runs ``owner``'s own
    ``compute`` and ``reset`` (a subclass that overrides either is never bypassed)."""
    cls = type(controller)
    return all(getattr(cls, name) is getattr(owner, name) for name in ("compute", "reset"))


def sum_kernel(parts: Sequence[Controller], publish_tau: bool, nv: int) -> KernelSpec | None:
    """The sum of the parts' kernels, or ``None`` if any part has none."""
    specs = [p.native_kernel() for p in parts]
    if any(s is None for s in specs):
        return None
    tau = (KernelSignal("tau", (nv,)),)
    return KernelSpec("sum", {"publish_tau": publish_tau}, signals=tau,
                      parts=tuple(s for s in specs if s is not None),
                      part_names=tuple(p.name for p in parts))
