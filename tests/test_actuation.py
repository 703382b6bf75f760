"""Control rate and actuation on both plants and paths (issue 21): exact answers."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from test_plants import assert_same_run, needs_native

from planar_ctrl.arm.load import load_arm
from planar_ctrl.controllers.base import ControlInput, Controller
from planar_ctrl.controllers.pd import PD, PDConfig
from planar_ctrl.errors import ConfigError
from planar_ctrl.runs.plan import RunPlan
from planar_ctrl.runs.run import RunSpec, run
from planar_ctrl.sim import SimConfig, SimResult, simulate
from planar_ctrl.sim.actuation import ActuatorConfig
from planar_ctrl.task.scenarios import SCENARIOS, build_task

#: (backend, kernels): the compiled plant with the kernel, the compiled plant calling the
#: Python compute, the Python plant.
PATHS = [pytest.param("native", True, marks=needs_native),
         pytest.param("native", False, marks=needs_native), ("python", False)]
BACKENDS = ["python", pytest.param("native", marks=needs_native)]
#: Gains a 4 ms loop keeps stable (the paper's PD is tuned for 1 ms).
SOFT = {"pd.kp": (50.0, 50.0, 5.0), "pd.kd": (2.0, 2.0, 0.2)}


def _wall(backend: str, kernels: bool, controller: str = "pd", duration: float = 1.0,
          **keys: Any) -> SimResult:
    over = {**(SOFT if controller == "pd" else {}), **keys}
    out = run(RunSpec("wall", controller, duration=duration, backend=backend, kernels=kernels,
                      overrides=over))
    assert out.result.status == "completed", out.result.status
    return out.result


@pytest.mark.parametrize("backend,kernels", PATHS)
def test_torque_is_held_over_control_dt(backend: str, kernels: bool) -> None:
    """control_dt = 4 dt: tau is exactly equal within each hold of 4 steps, and moves
    from one hold to the next."""
    res = _wall(backend, kernels, **{"sim.control_dt": 0.004})
    assert res.controller_path == ("kernel" if kernels else "python")
    blocks = res.tau[: res.samples // 4 * 4].reshape(-1, 4, res.tau.shape[1])
    assert_array_equal(blocks, np.repeat(blocks[:, :1], 4, axis=1))
    assert np.count_nonzero(np.any(blocks[1:, 0] != blocks[:-1, 0], axis=1)) > 0.9 * len(blocks)


@needs_native
@pytest.mark.parametrize("controller,duration", [("pd", 2.0), ("nn-pid", 1.0),
                                                 ("fuzzy-pid", 0.5)])
def test_control_rate_agrees_on_both_plants_and_paths(controller: str, duration: float) -> None:
    """The kernel in the C++ chunk loop and the Python compute on the Python plant give
    the same run (signals included) with the controller at 1 kHz (its tuned rate) over an
    integrator at 2 kHz (control_dt = 2 dt)."""
    keys = {"sim.dt": 0.0005, "sim.control_dt": 0.001}
    nat = _wall("native", True, controller, duration, **keys)
    py = _wall("python", False, controller, duration, **keys)
    assert nat.controller_path == "kernel"
    assert_same_run(nat, py)


def test_controller_sees_control_dt() -> None:
    """Every controller's own dt (reset(arm, dt)) is control_dt, not the step."""
    arm = load_arm(None)
    entry = SCENARIOS["wall"]
    task = build_task("wall", arm, 1e-3, entry.task(), entry.env_config(), 0.05)
    ctrl = PD(PDConfig(kp=SOFT["pd.kp"], kd=SOFT["pd.kd"]))
    simulate(arm, ctrl, task.env, task.reference, SimConfig(control_dt=0.005, backend="python"))
    assert ctrl.dt == pytest.approx(0.005, rel=0, abs=1e-15)
    simulate(arm, ctrl, task.env, task.reference, SimConfig(backend="python"))
    assert ctrl.dt == 1e-3


@pytest.mark.parametrize("key,make", [
    ("control_dt", lambda v: SimConfig(control_dt=v)),
    ("actuator.delay", lambda v: ActuatorConfig(delay=v).resolve(1e-3)),
    ("control_dt", lambda v: RunSpec("wall", "pd", control_dt=v)),
    ("sim.control_dt", lambda v: RunPlan.from_spec(
        RunSpec("wall", "pd", overrides={"sim.control_dt": v}))),
    ("actuator.delay", lambda v: RunPlan.from_spec(
        RunSpec("wall", "pd", overrides={"actuator.delay": v}))),
])
def test_a_non_whole_number_of_steps_is_refused(key: str, make: Any) -> None:
    """2.5 steps: a ConfigError naming the key and the nearest valid values."""
    with pytest.raises(ConfigError) as err:
        make(0.0025)
    text = str(err.value)
    assert key.split(".")[-1] in text and "0.002 s" in text and "0.003 s" in text, text


class Scripted(Controller):
    """Open loop: the torque of step k is ``table[k]`` (the commanded torque, known)."""

    name = "scripted"

    def __init__(self, table: np.ndarray) -> None:
        super().__init__()
        self.table = table

    def compute(self, inp: ControlInput) -> np.ndarray:
        return self.table[inp.k].copy()


def _scripted(backend: str, table: np.ndarray, actuator: ActuatorConfig,
              control_dt: float | None = None) -> SimResult:
    arm = load_arm(None)
    entry = SCENARIOS["free"]
    n = table.shape[0]
    task = build_task("free", arm, 1e-3, entry.task(), entry.env_config(), (n - 1) * 1e-3)
    cfg = SimConfig(backend=backend, control_dt=control_dt)
    res = simulate(arm, Scripted(table), task.env, task.reference, cfg,
                   actuation=actuator.resolve(cfg.dt))
    assert res.samples == n
    return res


def _command(n: int, seed: int = 3) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-2.0, 2.0, (n, 3))


@pytest.mark.parametrize("backend", BACKENDS)
def test_delay_shifts_the_command_exactly(backend: str) -> None:
    """actuator.delay = 7 dt: tau[k] is the command of step k - 7, zero before."""
    cmd = _command(300)
    res = _scripted(backend, cmd, ActuatorConfig(delay=0.007))
    assert_array_equal(res.tau[7:], cmd[:-7])
    assert_array_equal(res.tau[:7], 0.0)


@pytest.mark.parametrize("backend", BACKENDS)
def test_lag_step_response_is_exact(backend: str) -> None:
    """A step of the command through the 20 Hz lag: tau[k] = u (1 - exp(-t_{k+1} / T)),
    T = 1 / (2 pi f_c), the continuous response at the end of each held step."""
    u = np.array([1.0, -2.0, 0.5])
    res = _scripted(backend, np.tile(u, (200, 1)), ActuatorConfig(cutoff=20.0))
    tc = 1.0 / (2.0 * math.pi * 20.0)
    t_end = (np.arange(200) + 1) * 1e-3
    assert_allclose(res.tau, np.outer(1.0 - np.exp(-t_end / tc), u), rtol=0, atol=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
def test_rate_limit_bounds_the_slope(backend: str) -> None:
    """actuator.rate_limit = 500 N m/s: |d tau / dt| <= 500, and a step is reached in a
    ramp of |u| / (500 dt) steps."""
    u = np.array([1.0, -2.0, 0.5])
    res = _scripted(backend, np.tile(u, (20, 1)), ActuatorConfig(rate_limit=500.0))
    slope = np.abs(np.diff(np.vstack([np.zeros(3), res.tau]), axis=0)) / 1e-3
    assert np.all(slope <= 500.0 * (1 + 1e-12))
    assert_allclose(res.tau[1], [1.0, -1.0, 0.5], rtol=0, atol=1e-12)  # 0.5 N m per step
    assert_allclose(res.tau[3:], np.tile(u, (17, 1)), rtol=0, atol=1e-12)


@needs_native
def test_actuation_agrees_on_both_plants_and_paths() -> None:
    """Delay, lag and rate limit together, with control_dt: the kernel on the compiled
    plant equals the Python compute on the Python plant."""
    keys = {"actuator.delay": 0.002, "actuator.cutoff": 80.0, "actuator.rate_limit": 2000.0,
            "sim.control_dt": 0.002}
    nat = _wall("native", True, duration=2.0, **keys)
    py = _wall("python", False, duration=2.0, **keys)
    assert_same_run(nat, py)


def test_settings_are_in_the_recording() -> None:
    """scenario["actuation"] holds the control rate and the actuator; absent by default."""
    keys = {"sim.control_dt": 0.002, "actuator.delay": 0.003, "actuator.cutoff": 50.0}
    rec = run(RunSpec("wall", "pd", duration=0.1, backend="python",
                      overrides={**SOFT, **keys})).recording
    act = rec.scenario["actuation"]
    assert (act["control_dt"], act["control_every"]) == (0.002, 2)
    assert act["actuator"] == {"delay": 0.003, "cutoff": 50.0, "rate_limit": None}
    assert act["per_step"]["delay"] == 3
    assert act["per_step"]["alpha"] == pytest.approx(1 - math.exp(-2 * math.pi * 50 * 1e-3))
    plain = run(RunSpec("wall", "pd", duration=0.1, backend="python")).recording
    assert "actuation" not in plain.scenario
