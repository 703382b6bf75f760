"""The driver: any controller on any plant, one loop.

With a kernel (the controller's compiled twin, on the compiled plant) the
plant runs chunks of :data:`CHUNK` steps in C++ without the GIL; progress and
Ctrl-C are handled between chunks.  Otherwise the controller's ``compute`` is
called from Python once per step on the plant's read-only observation.  On both
paths the controller runs every ``plant.control_every`` steps (``sim.control_dt``)
and its torque and signals are held in between (zero-order hold).

``on_chunk(done, logs)`` (optional) is called on the calling thread every
:data:`CHUNK` steps on either path, between chunks on the compiled one (so the
chunking is kept): ``done`` rows of ``logs`` (the plant's own arrays, keyed as
:data:`~planar_ctrl.sim.plant.LOG_KEYS`, each with one row per step of the run)
are final.  It must only read them; ``run --live`` streams the arm's pose this
way.  Whatever it raises stops the run (as Ctrl-C does).  The
plant's stopping status becomes a :class:`~planar_ctrl.errors.DivergenceError`
carrying the partial result; an exception inside ``compute`` (``sys.exit`` too, but
not Ctrl-C) becomes a :class:`~planar_ctrl.errors.ControllerFailedError` (a controller's
own :class:`~planar_ctrl.errors.ControllerDivergedError` stays a divergence), its
partial result's status ``"failed: ..."``.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from ..controllers.base import Controller
from ..controllers.kernel import KernelSpec
from ..errors import (
    ControllerDivergedError,
    ControllerFailedError,
    ControllerOutputError,
    DivergenceError,
)
from .plant import Plant, StepCode
from .result import SimResult
from .signals import SignalLog

__all__ = ["CHUNK", "ChunkHook", "drive"]

#: Steps per call into the compiled plant with a kernel (and the progress cadence).
CHUNK = 1000
#: ``on_chunk(done, logs)``: rows ``[0, done)`` of ``logs`` are final.
ChunkHook = Callable[[int, Mapping[str, np.ndarray]], None]
_Stop = (DivergenceError, ControllerFailedError, ControllerOutputError)


def drive(plant: Plant, controller: Controller, *, use_kernel: bool = True,
          progress: Callable[[int, int], None] | None = None,
          on_chunk: ChunkHook | None = None) -> SimResult:
    """Run ``controller`` (already ``reset``) on ``plant`` to the end of its reference.

    ``progress(k, N)`` and ``on_chunk(done, logs)`` (see the module) are called every
    :data:`CHUNK` steps.

    Raises:
        DivergenceError: The state, the torque or the controller diverged.
        ControllerFailedError: ``compute`` raised.
        ControllerOutputError: ``compute`` returned no (nv,) real array, or its
            signals changed names or shapes.
        Each carries ``result``, the rows before the failure.
    """
    spec = controller.native_kernel() if use_kernel and plant.runs_kernels else None
    path = "python" if spec is None else "kernel"
    signals = SignalLog(controller.label, plant.n, controller.signal_specs(plant.nv))
    start = time.perf_counter()
    try:
        if spec is None:
            _python_steps(plant, controller, signals, progress, on_chunk)
        else:
            _kernel_steps(plant, controller, spec, signals, progress, on_chunk)
    except _Stop as err:
        status = str(err) if isinstance(err, DivergenceError) else f"failed: {err}"
        err.result = plant.result(signals.arrays, status, time.perf_counter() - start, path)
        raise
    return plant.result(signals.arrays, "completed", time.perf_counter() - start, path)


def _python_steps(plant: Plant, controller: Controller, signals: SignalLog,
                  progress: Callable[[int, int], None] | None,
                  on_chunk: ChunkHook | None = None) -> None:
    name, n, nv = controller.label, plant.n, plant.nv
    inp, scalars, compute, step = plant.inp, plant.scalars, controller.compute, plant.stepper()
    record = signals.record
    bad, recording = int(StepCode.BAD_TAU), False  # locals: this loop is the hot path
    every = CHUNK if progress is not None or on_chunk is not None else 0
    logs, hold = plant.logs, plant.control_every
    tau: Any = None
    for k in range(n):
        if hold != 1 and k % hold:  # between two updates: the torque is held
            if recording:
                record(k, controller.signals)
            code = step(tau)
            if code:
                raise plant.divergence(plant.status(), name)
            _report(k, n, every, progress, on_chunk, logs)
            continue
        t, inp.f_n, inp.f_n_ref, _ = scalars.tolist()
        inp.k, inp.t = k, t
        try:
            tau = compute(inp)
        except ControllerDivergedError as err:
            # A learning law that blew up or NaN fed to the fuzzy engine is a
            # divergence of this run, not a bug: keep the rows so far.
            raise DivergenceError(t, k, f"controller {name!r}: {err}") from err
        except (Exception, SystemExit) as err:  # a controller never ends the process
            raise ControllerFailedError(name, t, k, err) from err
        sig = controller.signals
        if sig or recording:  # a controller without signals costs one truth test
            recording = True
            record(k, sig)
        code = step(tau)
        if code:
            if code == bad:
                tau = _as_torque(tau, name, k, nv)
                code = step(tau)
            if code:
                raise plant.divergence(plant.status(), name)
        if every and k % every == 0:
            _report(k, n, every, progress, on_chunk, logs)


def _report(k: int, n: int, every: int, progress: Callable[[int, int], None] | None,
            on_chunk: ChunkHook | None, logs: Mapping[str, np.ndarray]) -> None:
    """``progress`` and ``on_chunk`` after step k, every ``every`` steps."""
    if every and k % every == 0:
        if progress is not None:
            progress(k, n)
        if on_chunk is not None:
            on_chunk(k + 1, logs)


def _kernel_steps(plant: Plant, controller: Controller, spec: KernelSpec, signals: SignalLog,
                  progress: Callable[[int, int], None] | None,
                  on_chunk: ChunkHook | None = None) -> None:
    n = plant.n
    flat = spec.flat()
    logs = signals.allocate(spec.all_signals())
    kernel = plant.kernel(spec, logs)
    inp = plant.inp
    if n:
        inp.t, inp.f_n, inp.f_n_ref, _ = plant.scalars.tolist()
    for part in flat:  # e.g. the warning the Python path gives on its first step
        if part.begin is not None:
            part.begin(inp)
    end, code = min(1, n), 0
    try:
        while end <= n and n:
            code = plant.run_kernel(kernel, end)
            if code or end >= n:
                break
            if progress is not None and (end - 1) % CHUNK == 0:
                progress(end - 1, n)
            if on_chunk is not None:
                on_chunk(end, plant.logs)
            end = min(n, end + CHUNK)
    finally:  # the learned state, as the Python path leaves it, even on Ctrl-C
        for part, state in zip(flat, kernel.states(), strict=True):
            if part.finish is not None:
                part.finish(state)
    if code == StepCode.KERNEL:
        fail: dict[str, Any] = kernel.failure()
        part = flat[int(fail["id"])]
        cause = (part.error(int(fail["code"]), fail["info"]) if part.error is not None
                 else RuntimeError(f"kernel {part.kind!r} failed with code {fail['code']}"))
        k = plant.status().k
        err = DivergenceError(float(plant.ref.t[k]), k, f"controller {controller.label!r}: {cause}")
        raise err from cause
    if code:
        raise plant.divergence(plant.status(), controller.label)


def _as_torque(tau: Any, name: str, k: int, nv: int) -> np.ndarray:
    """``tau`` as a C-contiguous float64 (nv,) array, or a ControllerOutputError."""
    expected = f"a real array of shape ({nv},) [N m]"
    try:
        arr = np.asarray(tau)
    except Exception as err:  # e.g. a ragged list
        raise ControllerOutputError(name, k, expected, type(tau).__name__) from err
    if arr.dtype.kind not in "fiu" or arr.shape != (nv,):
        got = (f"an array of shape {arr.shape} and dtype {arr.dtype}"
               if isinstance(tau, np.ndarray) else f"{type(tau).__name__} {_short(tau)}")
        raise ControllerOutputError(name, k, expected, got)
    return np.ascontiguousarray(arr, dtype=np.float64)


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."
