"""The controller contract: what compute may return, how its failures and signals are reported."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from helpers import Raises, Zero, cli
from numpy.testing import assert_allclose

from planar_ctrl import native
from planar_ctrl.arm.model import ArmModel
from planar_ctrl.controllers.base import ControlInput, Controller
from planar_ctrl.errors import (
    ControllerDivergedError,
    ControllerFailedError,
    ControllerOutputError,
    DivergenceError,
)
from planar_ctrl.sim.simulator import SimConfig, simulate
from planar_ctrl.task.scenarios import SCENARIOS, Task, build_task

BACKENDS = ["python", pytest.param("native", marks=pytest.mark.skipif(
    not native.available(), reason="compiled plant not built"))]


def _task(arm: ArmModel, duration: float = 0.05) -> Task:
    entry = SCENARIOS["wall"]
    return build_task("wall", arm, 1e-3, entry.task(), entry.env_config(), duration)


class _Returns(Controller):
    """Returns whatever it was built with."""

    name = "returns"

    def __init__(self, value: Any) -> None:
        super().__init__()
        self.value = value

    def compute(self, inp: ControlInput) -> Any:
        return self.value


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("value,got", [
    (np.zeros(2), r"an array of shape \(2,\) and dtype float64"),
    (np.zeros((3, 1)), r"an array of shape \(3, 1\)"),
    (np.zeros(3, dtype=complex), r"an array of shape \(3,\) and dtype complex128"),
    (np.zeros(3, dtype=bool), r"an array of shape \(3,\) and dtype bool"),
    (None, r"NoneType None"),
    ("abc", r"str 'abc'"),
    ([1.0, 2.0], r"list \[1.0, 2.0\]"),
])
def test_wrong_torque_is_a_controller_error(arm: ArmModel, backend: str, value: Any,
                                            got: str) -> None:
    """A torque of the wrong shape or dtype names the controller, (nv,) and what came back."""
    with pytest.raises(ControllerOutputError,
                       match=rf"'returns' at step 0: compute\(\) returned {got}.*; expected a "
                             r"real array of shape \(3,\)") as info:
        simulate(arm, _Returns(value), _task(arm).env, _task(arm).reference,
                 SimConfig(backend=backend))
    assert info.value.result is not None and info.value.result.samples == 0


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("value", [[0.0, 0.0, 0.0], np.zeros(3, dtype=int),
                                   np.zeros(6)[::2], np.zeros(3, dtype=np.float32)])
def test_real_array_likes_are_accepted(arm: ArmModel, backend: str, value: Any) -> None:
    """Lists, integer, float32 and strided arrays of nv entries are taken as float64."""
    res = simulate(arm, _Returns(value), _task(arm).env, _task(arm).reference,
                   SimConfig(backend=backend))
    assert res.status == "completed"
    assert_allclose(res.tau, 0.0)


@pytest.mark.parametrize("backend", BACKENDS)
def test_exception_in_compute_is_a_controller_failure(arm: ArmModel, backend: str) -> None:
    """An exception inside compute is reported as the controller's, with the cause chained."""
    match = r"controller 'raises' raised KeyError at t=0.003 s \(step 3\)"
    with pytest.raises(ControllerFailedError, match=match) as info:
        simulate(arm, Raises(), _task(arm).env, _task(arm).reference, SimConfig(backend=backend))
    assert isinstance(info.value.__cause__, KeyError)
    assert not isinstance(info.value, DivergenceError)
    assert info.value.result.samples == 3  # the rows before the failing step are kept


class _Blows(Controller):
    """An adaptive law of a user's that declares its own divergence."""

    name = "blows"

    def compute(self, inp: ControlInput) -> np.ndarray:
        if inp.k == 5:
            raise ControllerDivergedError("my observer's covariance is not finite")
        return np.zeros(inp.q.shape[0])


@pytest.mark.parametrize("backend", BACKENDS)
def test_controller_divergence_stays_a_divergence(arm: ArmModel, backend: str) -> None:
    """A ControllerDivergedError is a DivergenceError of the run, with its partial result."""
    with pytest.raises(DivergenceError, match=r"step 5\): controller 'blows': my observer") as info:
        simulate(arm, _Blows(), _task(arm).env, _task(arm).reference, SimConfig(backend=backend))
    assert info.value.result.samples == 5


class _Signals(Controller):
    """Publishes signals; ``change`` says how they change at step 2."""

    name = "signals"

    def __init__(self, change: str) -> None:
        super().__init__()
        self.change = change

    def compute(self, inp: ControlInput) -> np.ndarray:
        e = inp.q_ref - inp.q
        self.signals["e"] = e
        self.signals["norm"] = float(e @ e)
        if inp.k == 2 and self.change == "shape":
            self.signals["e"] = e[:2]
        elif inp.k == 2 and self.change == "new":
            self.signals["extra"] = 1.0
        elif inp.k == 2 and self.change == "gone":
            del self.signals["norm"]
        elif inp.k == 2 and self.change == "text":
            self.signals["norm"] = "high"
        elif inp.k < 2 and self.change == "late":
            self.signals.clear()
        return np.zeros(inp.q.shape[0])


def test_declared_signals_are_recorded(arm: ArmModel) -> None:
    """Signals filled in compute are recorded per step with their shapes."""
    res = simulate(arm, _Signals("none"), _task(arm).env, _task(arm).reference)
    assert list(res.signals) == ["e", "norm"]
    assert res.signals["e"].shape == (res.samples, 3)
    assert res.signals["norm"].shape == (res.samples,)
    assert_allclose(res.signals["e"], res.reference.q - res.q, atol=1e-15)


@pytest.mark.parametrize("change,match", [
    ("shape", r"step 2: signal 'e' has shape \(2,\); expected shape \(3,\)"),
    ("new", r"step 2: signals changed names: \['e', 'norm', 'extra'\]"),
    ("gone", r"step 2: signals changed names: \['e'\]"),
    ("text", r"step 2: signal 'norm' is str; expected a number"),
    ("late", r"step 2: signals changed names: \['e', 'norm'\]; expected the names of step 0 \[\]"),
])
def test_changing_signals_is_refused(arm: ArmModel, change: str, match: str) -> None:
    """A signal whose name set, shape or type changes between steps is a clear error."""
    with pytest.raises(ControllerOutputError, match=match):
        simulate(arm, _Signals(change), _task(arm).env, _task(arm).reference)


@pytest.mark.parametrize("cls,message", [
    ("WrongShape", "'wrong-shape' at step 0: compute() returned an array of shape (2,)"),
    ("Raises", "'raises' raised KeyError at t=0.003 s (step 3): 3; the 3 rows before it are "
         "recorded (failed) in"),
])
def test_cli_reports_controller_errors_in_one_line(tmp_path: Path, cls: str, message: str,
                                                   capfd: pytest.CaptureFixture[str]) -> None:
    """At the CLI a broken controller exits 2 with one line, and --debug adds the traceback."""
    out = tmp_path / "r.h5"
    res = cli(capfd, "run", "wall", "--controller", f"helpers:{cls}", "--duration", "0.05",
              "--out", out, "--quiet")
    assert res.code == 2, res.err
    lines = res.err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], res.err
    # A failure after step 0 keeps the rows before it (issue 20), one at step 0 nothing.
    assert "Traceback" not in res.err and out.exists() == (cls == "Raises")
    debug = cli(capfd, "--debug", "run", "wall", "--controller", f"helpers:{cls}", "--duration",
                "0.05", "--out", out, "--quiet", "--force")
    assert debug.code == 2 and "Traceback" in debug.err


def test_zero_controller_still_runs(arm: ArmModel) -> None:
    """The shared zero-torque helper runs on the default plant (sanity of the helpers)."""
    assert simulate(arm, Zero(), _task(arm).env, _task(arm).reference).status == "completed"
