"""Tests of planar_ctrl.sim.simulator: integrators, contact, divergence."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from planar_ctrl.arm.kinematics import inverse_kinematics
from planar_ctrl.arm.model import ArmModel
from planar_ctrl.controllers.base import ControlInput, Controller
from planar_ctrl.controllers.pd import PD, PDGravity
from planar_ctrl.errors import ConfigError, DivergenceError
from planar_ctrl.sim import SimConfig, simulate
from planar_ctrl.task.environments import FreeSpace, Wall
from planar_ctrl.task.reference import Reference
from planar_ctrl.task.scenarios import build_task
from tests.helpers import Zero


class Constant(Controller):
    """A fixed torque, or NaN from a given step on."""

    name = "constant"

    def __init__(self, tau: np.ndarray, nan_from: int | None = None) -> None:
        super().__init__(None)
        self.tau, self.nan_from = tau, nan_from

    def compute(self, inp: ControlInput) -> np.ndarray:
        if self.nan_from is not None and inp.k >= self.nan_from:
            return np.full_like(self.tau, np.nan)
        return self.tau


def _hold(arm: ArmModel, q0: np.ndarray, n: int, dt: float) -> Reference:
    t = np.arange(n) * dt
    q = np.tile(q0, (n, 1))
    x = np.tile(arm.tip_pose(q0), (n, 1))
    z = np.zeros_like(q)
    return Reference(t, q, z, z, x, np.zeros_like(x), np.zeros_like(x), np.zeros(n))


@pytest.mark.parametrize(("integrator", "tol"), [("rk4", 1e-6), ("euler", 5e-2)])
def test_energy_is_conserved_in_a_free_unactuated_run(arm: ArmModel, integrator: str,
                                                      tol: float) -> None:
    """A free, unactuated swing under gravity keeps KE + PE (relative drift)."""
    q0 = np.array([0.3, -0.5, 0.4])
    ref = _hold(arm, q0, 2001, 1e-3)
    res = simulate(arm, Zero(), FreeSpace(), ref, SimConfig(integrator=integrator))
    energy = np.array([arm.kinetic_energy(q, v) + arm.potential_energy(q)
                       for q, v in zip(res.q, res.v, strict=True)])
    swing = np.ptp([arm.potential_energy(q) for q in res.q])
    assert swing > 1.0  # it really moved
    assert np.max(np.abs(energy - energy[0])) / swing < tol


def test_wall_pushes_the_tip_back(arm: ArmModel) -> None:
    """Pressed into the wall, tau_ext = J^T f has the sign of a force along -x."""
    q0 = inverse_kinematics(arm, (1.95, 0.05, 0.0))
    ref = _hold(arm, q0, 3, 1e-3)
    res = simulate(arm, Zero(), Wall(), ref)
    J = arm.tip_jacobian(q0)[:2]
    assert res.force[0, 0] == pytest.approx(-10.0, abs=1e-6)
    assert_allclose(res.tau_ext[0], J.T @ np.array([-10.0, 0.0]), atol=1e-9)
    assert res.f_n[0] == pytest.approx(10.0, abs=1e-6)


def test_nan_torque_names_the_controller_and_keeps_rows(arm: ArmModel) -> None:
    """A NaN torque stops the run with DivergenceError naming the controller; rows survive."""
    q0 = np.array([0.3, -0.5, 0.4])
    ref = _hold(arm, q0, 100, 1e-3)
    with pytest.raises(DivergenceError, match="controller 'constant'") as info:
        simulate(arm, Constant(np.zeros(3), nan_from=40), FreeSpace(), ref)
    assert info.value.step == 40
    assert info.value.result.samples == 40
    assert info.value.result.status.startswith("diverged at t=0.04")


def test_speed_bound_stops_a_diverging_run(arm: ArmModel) -> None:
    """A huge constant torque exceeds max_speed and is reported with the time."""
    ref = _hold(arm, np.array([0.3, -0.5, 0.4]), 1000, 1e-3)
    with pytest.raises(DivergenceError, match="max_speed"):
        simulate(arm, Constant(np.array([0.0, 0.0, 50.0])), FreeSpace(), ref,
                 SimConfig(max_speed=50.0))


def test_saturation_clips_to_effort_limits(arm: ArmModel) -> None:
    """With saturate=True the logged torque never exceeds the URDF effort limits."""
    ref = _hold(arm, np.array([0.3, -0.5, 0.4]), 20, 1e-3)
    res = simulate(arm, Constant(np.array([1e3, -1e3, 1e3])), FreeSpace(), ref,
                   SimConfig(saturate=True, max_speed=1e6))
    assert_allclose(np.abs(res.tau).max(axis=0), arm.effort_limits)


@pytest.mark.parametrize(("kwargs", "key"), [({"dt": -1.0}, "dt"), ({"dt": 0.0}, "dt"),
                                             ({"integrator": "rk45"}, "integrator")])
def test_bad_sim_config_is_rejected(kwargs: dict[str, object], key: str) -> None:
    """Invalid step or integrator raise ConfigError naming the key."""
    with pytest.raises(ConfigError, match=key):
        SimConfig(**kwargs)  # type: ignore[arg-type]


def test_rk4_and_euler_agree_on_a_smooth_run(arm: ArmModel) -> None:
    """Both integrators track the same wall approach to within a millimetre."""
    task = build_task("wall", arm, 1e-3, duration=2.0)
    a = simulate(arm, PDGravity(), task.env, task.reference, SimConfig(integrator="rk4"))
    b = simulate(arm, PDGravity(), task.env, task.reference, SimConfig(integrator="euler"))
    assert np.max(np.abs(a.x[:, :2] - b.x[:, :2])) < 1e-3


def test_rods_reading_diverges_at_the_papers_kd(rods_arm: ArmModel) -> None:
    """The slender-rod reading cannot run the paper's K_D at 1 ms (evidence for the default)."""
    task = build_task("wall", rods_arm, 1e-3, duration=1.0)
    with pytest.raises(DivergenceError):
        simulate(rods_arm, PD(), task.env, task.reference)
