"""The classical baselines: computed torque, Hogan impedance, Raibert–Craig hybrid."""

from __future__ import annotations

import re
from typing import Any

import numpy as np
import pytest

from planar_ctrl.controllers.computed_torque import ComputedTorqueConfig
from planar_ctrl.controllers.hybrid import HybridConfig
from planar_ctrl.controllers.impedance import ImpedanceConfig
from planar_ctrl.controllers.registry import controller_class, controller_names
from planar_ctrl.errors import ConfigError
from planar_ctrl.runs.run import RunOutcome, RunSpec, load_arm, run
from tests.helpers import Zero

NAMES = ("computed-torque", "impedance", "hybrid")
FORCE_NAMES = ("impedance", "hybrid")
SHORT_WALL = {"scenario.t_approach": "2", "scenario.t_wall": "2"}
SHORT_CIRCLE = {"scenario.t_approach": "2", "scenario.t_circle": "4"}


def _run(scenario: str, name: str, overrides: dict[str, Any] | None = None,
         duration: float | None = None) -> RunOutcome:
    return run(RunSpec(scenario=scenario, controller=name, duration=duration,
                       overrides=overrides or {}))


@pytest.fixture(scope="module")
def zero_free_error() -> float:
    """Largest joint error of the zero-torque arm over 3 s of the free task [rad]."""
    out = run(RunSpec(scenario="free", duration=3.0), controller=Zero())
    return float(np.max(out.metrics["max_abs_joint_error"]))


@pytest.mark.parametrize("name", NAMES)
def test_registered(name: str) -> None:
    """Each baseline is a built-in registry name."""
    assert name in controller_names()
    assert controller_class(name).name == name


@pytest.mark.parametrize("name", NAMES)
def test_reduces_free_tracking_error(name: str, zero_free_error: float) -> None:
    """In free space each baseline tracks far better than zero torque."""
    out = _run("free", name, duration=3.0)
    assert out.completed
    err = float(np.max(out.metrics["max_abs_joint_error"]))
    assert zero_free_error > 1.0  # gravity pulls the unactuated arm well away
    assert err < 0.01 * zero_free_error
    assert err < 1e-3


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("scenario", ["wall", "circle"])
def test_runs_tasks_without_diverging(name: str, scenario: str) -> None:
    """Each baseline completes the shortened wall and circle tasks."""
    overrides = SHORT_WALL if scenario == "wall" else SHORT_CIRCLE
    out = _run(scenario, name, overrides)
    assert out.completed, out.error
    assert np.all(np.isfinite(out.recording.data["tau"]))
    assert out.recording.signals["tau_f"].shape == out.recording.data["tau"].shape


@pytest.mark.parametrize(("name", "bound"), [("impedance", 6.0), ("hybrid", 1.0)])
def test_reaches_contact_with_bounded_force_error(name: str, bound: float) -> None:
    """On the shortened wall the force controllers touch and hold a bounded force."""
    out = _run("wall", name, SHORT_WALL)
    assert out.completed
    m = out.metrics
    assert m["contact_fraction"] > 0.4
    assert out.result.f_n[-1] > 4.0
    assert m["table3"]["max_force_error_last_10s"] < bound


def test_impedance_static_force_matches_spring_balance() -> None:
    """Impedance on the wall ends at f = K_x k_e / (K_x + k_e) d_r."""
    out = _run("wall", "impedance", SHORT_WALL)
    k_x, k_e, d_r = ImpedanceConfig().stiffness[0], 1000.0, 0.01
    assert out.result.f_n[-1] == pytest.approx(k_x * k_e / (k_x + k_e) * d_r, abs=0.1)


@pytest.mark.parametrize(("name", "option"), [("impedance", "force_feedforward"),
                                              ("computed-torque", "compensate_contact")])
def test_contact_options_remove_force_error(name: str, option: str) -> None:
    """Force feed-forward / contact compensation bring the wall force to F^d."""
    out = _run("wall", name, {**SHORT_WALL, option: "true"})
    assert out.completed
    data = out.recording.data
    late = data["t"] >= 3.0  # the second half of the wall segment, after the touch-down
    assert np.max(np.abs(data["f_n_ref"] - data["f_n"])[late]) < 0.2


def test_hybrid_switches_on_desired_force() -> None:
    """Hybrid force-controls the normal exactly while F^d > 0, with a clamped integral."""
    out = _run("wall", "hybrid", SHORT_WALL)
    sig, f_ref = out.recording.signals, out.recording.data["f_n_ref"]
    np.testing.assert_array_equal(sig["S"][:, 0], (f_ref > 0).astype(float))
    assert np.all(sig["e_f_int"][f_ref == 0] == 0.0)
    cfg = HybridConfig()
    assert np.max(np.abs(cfg.k_fi * sig["e_f_int"])) <= cfg.f_int_max + 1e-9
    np.testing.assert_array_equal(sig["tau_f"][f_ref == 0], 0.0)


@pytest.mark.parametrize(("name", "key"), [("impedance", "damping"), ("hybrid", "kd")])
def test_sampled_cartesian_damping_margin(name: str, key: str) -> None:
    """dt·M⁻¹·J^T D J stays well below the ZOH limit 2 along the wall and circle paths."""
    arm = load_arm(None)
    cfg_type = controller_class(name).Config
    assert cfg_type is not None
    d = np.diag(getattr(cfg_type(), key))  # (3, 3)
    worst = 0.0
    for scenario in ("wall", "circle"):
        overrides = SHORT_WALL if scenario == "wall" else SHORT_CIRCLE
        data = _run(scenario, name, overrides).recording.data
        for q in np.vstack([data["q_ref"][::50], data["q"][::50]]):
            J = arm.tip_jacobian(q)  # (3, nv)
            lam_inv = J @ np.linalg.solve(arm.mass_matrix(q), J.T)  # (3, 3)
            worst = max(worst, float(np.max(np.linalg.eigvals(1e-3 * lam_inv @ d).real)))
    assert worst < 1.0


def test_excess_phi_damping_diverges() -> None:
    """The margin is real: 10x the phi damping destabilises the sampled loop."""
    out = _run("wall", "impedance", {**SHORT_WALL, "damping": "100,100,40"})
    assert not out.completed


@pytest.mark.parametrize(
    ("cfg_type", "key", "value"),
    [
        (ComputedTorqueConfig, "kp", (-1.0, 400.0, 400.0)),
        (ComputedTorqueConfig, "kd", (40.0, float("nan"), 40.0)),
        (ImpedanceConfig, "stiffness", (1000.0, 1000.0)),
        (ImpedanceConfig, "damping", (100.0, -1.0, 4.0)),
        (ImpedanceConfig, "stiffness", (1000.0, float("inf"), 50.0)),
        (HybridConfig, "kp", (2500.0, 2500.0, 100.0, 1.0)),
        (HybridConfig, "kd", (150.0, 150.0, -5.0)),
        (HybridConfig, "k_fi", -8.0),
        (HybridConfig, "d_n", float("nan")),
        (HybridConfig, "f_int_max", float("inf")),
    ],
)
def test_config_validation(cfg_type: type, key: str, value: Any) -> None:
    """Negative, non-finite or wrongly shaped gains raise ConfigError naming key and value."""
    with pytest.raises(ConfigError, match=re.escape(f"{key}={value!r}")):
        cfg_type(**{key: value})


def test_override_validation_through_run() -> None:
    """A bad ``--set`` value is rejected before the run starts."""
    with pytest.raises(ConfigError, match="stiffness"):
        _run("wall", "impedance", {"stiffness": "1000,1000"})
