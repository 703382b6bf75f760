"""Joint friction on both plants (issue 21): answers known by conservation or in closed form."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from test_plants import assert_same_run, needs_native

from planar_ctrl import native
from planar_ctrl.arm.load import load_arm
from planar_ctrl.arm.model import ArmModel
from planar_ctrl.controllers.pd import PD, PDConfig
from planar_ctrl.errors import ConfigError
from planar_ctrl.runs.run import RunSpec, run
from planar_ctrl.sim import SimConfig, SimResult, simulate
from planar_ctrl.sim.realism import FrictionConfig, JointFriction, PlantConfig
from planar_ctrl.task.scenarios import SCENARIOS, build_task

BACKENDS = ["python", pytest.param("native", marks=needs_native)]
INTEGRATORS = ["rk4", "euler"]


def _free_run(arm: ArmModel, friction: JointFriction | None, backend: str, integrator: str,
              duration: float, v0: np.ndarray | None = None) -> SimResult:
    """The free arm under zero torque (``pd`` with zero gains) from the task's home pose."""
    entry = SCENARIOS["free"]
    task = build_task("free", arm, 1e-3, entry.task(), entry.env_config(), duration)
    zero = PD(PDConfig(kp=(0.0,) * arm.nv, kd=(0.0,) * arm.nv))
    return simulate(arm, zero, task.env, task.reference,
                    SimConfig(integrator=integrator, backend=backend), v0=v0, friction=friction)


def _friction(arm: ArmModel, **keys: tuple[float, ...]) -> JointFriction:
    fr = PlantConfig(friction=FrictionConfig(**keys)).joint_friction(arm)  # type: ignore[arg-type]
    assert fr is not None
    return fr


def _kinetic(arm: ArmModel, q: np.ndarray, v: np.ndarray) -> float:
    M = pin.crba(arm.model, arm.data, q)
    M = np.triu(M) + np.triu(M, 1).T
    return 0.5 * float(v @ M @ v)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_viscous_energy_balance(backend: str, integrator: str) -> None:
    """Free arm, no gravity, zero torque: E(0) - E(T) equals the integral of v^T B v to 1 %."""
    arm = load_arm(None, gravity_scale=0.0)
    b = np.array([0.4, 0.3, 0.05])
    fr = _friction(arm, viscous=tuple(b))
    res = _free_run(arm, fr, backend, integrator, 2.0, v0=np.array([1.5, -2.0, 3.0]))
    assert res.status == "completed"
    lost = _kinetic(arm, res.q[0], res.v[0]) - _kinetic(arm, res.q[-1], res.v[-1])
    power = np.einsum("ij,j,ij->i", res.v, b, res.v)  # v^T B v [W]
    dissipated = float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(res.t)))
    assert lost > 0.2 * _kinetic(arm, res.q[0], res.v[0])  # the friction matters
    assert abs(lost - dissipated) <= 0.01 * dissipated


def _gravity_levels(arm: ArmModel, q: np.ndarray) -> np.ndarray:
    return np.abs(arm.gravity_torque(q))  # (nv,) [N m]


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_stiction_holds_and_a_lower_level_slips(backend: str, integrator: str) -> None:
    """Gravity below the static level with zero torque: the arm stays still to 1e-9 rad;
    with the static level below gravity's torque, it falls."""
    arm = load_arm(None)
    probe = _free_run(arm, None, "python", integrator, 0.002)
    q0 = probe.q[0]
    g = _gravity_levels(arm, q0)
    assert np.all(g[:2] > 0.1)  # gravity loads the joints
    hold = _friction(arm, coulomb=tuple(0.8 * (1.2 * g + 0.05)), static=tuple(1.2 * g + 0.05))
    held = _free_run(arm, hold, backend, integrator, 1.0)
    assert held.status == "completed"
    assert float(np.max(np.abs(held.q - q0))) <= 1e-9
    slip = _friction(arm, coulomb=tuple(0.3 * g), static=tuple(0.5 * g))
    fell = _free_run(arm, slip, backend, integrator, 1.0)
    assert float(np.max(np.abs(fell.q[-1] - q0))) > 1e-2


@pytest.mark.parametrize("backend", BACKENDS)
def test_coulomb_stops_a_sliding_joint(backend: str) -> None:
    """A free arm without gravity launched against Coulomb friction stops and stays stopped
    (dry friction never reverses a motion)."""
    arm = load_arm(None, gravity_scale=0.0)
    fr = _friction(arm, coulomb=(4.0, 2.0, 0.2), static=(5.0, 2.5, 0.3))
    res = _free_run(arm, fr, backend, "rk4", 2.0, v0=np.array([0.3, -0.6, 1.0]))
    assert np.all(res.v[-200:] == 0.0)
    assert float(np.max(np.abs(res.q[-1] - res.q[-200]))) == 0.0


@needs_native
@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("model", ["stick", "tanh"])
def test_plants_agree_with_friction(integrator: str, model: str) -> None:
    """The compiled plant gives the Python plant's wall run with friction on, to round-off."""
    keys = {"friction.viscous": "0.2,0.1,0.02", "friction.coulomb": "0.6,0.4,0.05",
            "friction.static": "0.9,0.6,0.08", "friction.model": model,
            "plant.armature": "0.01"}
    spec = dict(scenario="wall", controller="pd", duration=3.0, integrator=integrator)
    nat = run(RunSpec(**spec, backend="native", overrides=keys)).result  # type: ignore[arg-type]
    py = run(RunSpec(**spec, backend="python", overrides=keys)).result  # type: ignore[arg-type]
    assert nat.backend == "native" and py.backend == "python"
    assert_same_run(nat, py)
    plain = run(RunSpec(**spec, backend="native")).result  # type: ignore[arg-type]
    assert float(np.max(np.abs(plain.q - nat.q))) > 1e-4  # the friction did something


def test_friction_keys_are_checked() -> None:
    """Bad friction keys are refused by name."""
    with pytest.raises(ConfigError, match=r"friction\.coulomb"):
        FrictionConfig(coulomb=(-1.0,))
    with pytest.raises(ConfigError, match=r"friction\.model"):
        FrictionConfig(model="smooth")
    arm = load_arm(None)
    with pytest.raises(ConfigError, match=r"friction\.static"):
        PlantConfig(friction=FrictionConfig(coulomb=(0.5,), static=(0.2,))).joint_friction(arm)
    with pytest.raises(ConfigError, match=r"friction\.viscous"):
        PlantConfig(friction=FrictionConfig(viscous=(0.1, 0.2))).joint_friction(arm)
    assert PlantConfig().joint_friction(arm) is None  # off by default (the bundled arm)


def test_urdf_dynamics_are_read_by_default(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """A URDF's <dynamics damping friction> is simulated by default, and the summary says so."""
    text = ArmModel.from_urdf().urdf_text.replace(
        "</joint>", '<dynamics damping="0.3" friction="0.2"/></joint>')
    path = tmp_path / "damped.urdf"
    path.write_text(text)
    arm = ArmModel.from_urdf(path)
    fr = PlantConfig().joint_friction(arm)
    assert fr is not None
    assert fr.viscous.tolist() == [0.3] * arm.nv and fr.coulomb.tolist() == [0.2] * arm.nv
    out = run(RunSpec("wall", "pd", urdf=str(path), duration=0.2,
                      backend="native" if native.available() else "python"))
    assert any("URDF's <dynamics damping friction>" in line for line in out.metrics["realism"])
    assert out.recording.scenario["plant"]["friction"]["viscous"] == [0.3] * arm.nv


def test_tanh_model_creeps_where_stick_holds() -> None:
    """The regularised model is smooth but cannot hold: under the load the stick model
    holds exactly, it creeps (why ``stick`` is the default; docs/realism.md)."""
    arm = load_arm(None)
    q0 = _free_run(arm, None, "python", "rk4", 0.002).q[0]
    g = _gravity_levels(arm, q0)
    levels = {"coulomb": tuple(0.8 * (1.2 * g + 0.05)), "static": tuple(1.2 * g + 0.05)}
    smooth = _friction(arm, **levels, model="tanh")  # type: ignore[arg-type]
    crept = float(np.max(np.abs(_free_run(arm, smooth, "python", "rk4", 1.0).q[-1] - q0)))
    assert 1e-9 < crept < 1e-1
