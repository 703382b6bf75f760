"""Run a simulation on the compiled loop and return the same :class:`SimResult`.

The controller object is still the one the user built: it is ``reset`` here
(so its parameters, broadcast gains and initial weights are the Python
ones), its LMS-rate warning is raised here, and the learned weights are
written back to it after the run.  Errors are rebuilt as the Python loop
raises them (the same types and messages), with the partial result attached.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from ..controllers.base import Controller
from ..controllers.proposed import Proposed
from ..environments.base import Environment
from ..errors import ConfigError, DivergenceError, FuzzyError, LearningDivergedError
from ..model import ArmModel
from ..simulator import Reference, SimConfig, SimResult, build_result
from . import load
from .spec import controller_parts, controller_spec, env_spec, plant_spec, unsupported_reason

__all__ = ["simulate_native"]

_NN_SIGNALS = ("O", "tau_theta", "e_int")
_FUZZY_SIGNALS = ("e_f", "de_f", "u_F", "gain", "int_e_f", "e_f_int", "U", "tau_f")
_PER_JOINT = frozenset(("O", "tau_theta", "e_int", "tau_f"))  # (n, nv); the others (n,)
_CHUNK = 1000  # steps per call into C++: progress and Ctrl-C between chunks


def _f64(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64)


def simulate_native(
    arm: ArmModel,
    controller: Controller,
    env: Environment,
    ref: Reference,
    config: SimConfig,
    *,
    q0: np.ndarray | None = None,
    v0: np.ndarray | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> SimResult:
    """:func:`planar_ctrl.simulator.simulate` on the compiled loop (same arguments).

    Raises:
        NativeUnavailableError: The extension is not built.
        ConfigError: This controller, environment or arm is not one the compiled loop runs.
        DivergenceError: As the Python loop raises it, with the partial result.
    """
    core = load()
    reason = unsupported_reason(arm, controller, env)
    if reason is not None:
        raise ConfigError("backend", "native", "'python' or 'auto' for this run", reason)
    n, nv, h = int(ref.t.shape[0]), arm.nv, config.dt
    q = np.array(ref.q[0] if q0 is None else q0, dtype=float)  # (nq,)
    v = np.zeros(nv) if v0 is None else np.array(v0, dtype=float)  # (nv,)
    controller.reset(arm, dt=h)
    nn, fz = controller_parts(controller)
    if nn is not None:  # the Python loop warns on its first step; so does this one
        nn.start(np.asarray(ref.q[0], dtype=float), q)
    logs: dict[str, np.ndarray] = {
        "q": np.zeros((n, nv)), "v": np.zeros((n, nv)), "tau": np.zeros((n, nv)),
        "ext": np.zeros((n, nv)), "x": np.zeros((n, 3)), "xd": np.zeros((n, 3)),
        "f": np.zeros((n, 2)), "fn": np.zeros(n),
    }
    signals: dict[str, np.ndarray] = {}
    prefix = isinstance(controller, Proposed)  # a Sum: part signals are prefixed
    for part, names in ((nn, _NN_SIGNALS), (fz, _FUZZY_SIGNALS)):
        if part is None:
            continue
        for key in names:
            arr = np.zeros((n, nv)) if key in _PER_JOINT else np.zeros(n)
            logs[key] = arr
            signals[f"{part.name}/{key}" if prefix else key] = arr
    sim = {"dt": h, "rk4": config.integrator == "rk4", "saturate": config.saturate,
           "effort": _f64(arm.effort_limits), "vmax2": config.max_speed**2,
           "max_speed": config.max_speed}
    ref_arrays = {"q": _f64(ref.q), "v": _f64(ref.v), "f_n": _f64(ref.f_n)}
    loop = core.Simulation(plant_spec(arm), env_spec(env), sim, controller_spec(controller),
                           ref_arrays, logs, _f64(q), _f64(v))
    start = time.perf_counter()
    end = min(1, n)
    while True:
        st = loop.run(end)
        if st["kind"] or end >= n:
            break
        if progress is not None and (end - 1) % _CHUNK == 0:
            progress(end - 1, n)
        end = min(n, end + _CHUNK)
    wall = time.perf_counter() - start
    if nn is not None:  # the learned weights, as the Python loop leaves them
        nn.net.W[:] = st["W"]
        nn.net.b[:] = st["b"]
        nn.net.updates = int(st["updates"])
    err = None
    if st["kind"]:
        err = _divergence(st, controller, ref, config, nn.net.alpha if nn is not None else 0.0)
    result = build_result(ref, logs["q"], logs["v"], logs["tau"], logs["ext"], logs["x"],
                          logs["xd"], logs["f"], logs["fn"], signals, int(st["done"]),
                          "completed" if err is None else str(err), wall, backend="native")
    if err is not None:
        err.result = result
        raise err from err.__cause__
    return result


def _divergence(st: dict[str, Any], controller: Controller, ref: Reference, config: SimConfig,
                alpha: float) -> DivergenceError:
    """The error the Python loop would raise for this status."""
    name, kind, k = controller.name, st["kind"], int(st["k"])
    t = float(ref.t[k - 1]) + config.dt if kind in ("state", "speed") else float(ref.t[k])
    cause: Exception | None = None
    if kind == "learning":
        cause = LearningDivergedError(int(st["updates"]), float(st["norm"]),
                                      f"alpha={alpha:g}, |P|^2={float(st['input_norm2']):.3g}")
    elif kind == "fuzzy":
        _, fz = controller_parts(controller)
        fnr, fn = float(ref.f_n[k]), float(st["value"])
        cause = FuzzyError(f"{fz.name if fz else 'fuzzy-pid'}: force error e_f={fnr - fn!r} "
                           f"(F^d={fnr!r}, f={fn!r}) is not finite")
    if cause is not None:
        err = DivergenceError(t, k, f"controller {name!r}: {cause}")
        err.__cause__ = cause
        return err
    if kind == "tau":
        return DivergenceError(t, k, f"controller {name!r} returned tau={st['tau'].tolist()}")
    if kind == "state":
        return DivergenceError(t, k, "non-finite joint state")
    return DivergenceError(t, k, f"joint speed {float(st['value']):.3g} rad/s above max_speed "
                                 f"{config.max_speed:g} (controller {name!r})")
