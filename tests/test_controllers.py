"""Tests of the controller interface, composition, registry and the paper's controllers."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

from planar_ctrl.arm.model import ArmModel
from planar_ctrl.controllers import PD, PDGravity, Sum, controller_names, make_controller
from planar_ctrl.controllers.base import ControlInput, Controller
from planar_ctrl.controllers.fuzzy_pid import FuzzyPID, FuzzyPIDConfig
from planar_ctrl.controllers.nn_pid import NNPID, NNPIDConfig
from planar_ctrl.controllers.proposed import Proposed
from planar_ctrl.controllers.registry import controller_class
from planar_ctrl.errors import ConfigError, ControllerError, PlanarCtrlWarning
from planar_ctrl.runs.run import RunSpec, run

PAPER_NAMES = {"pd", "pd-gravity", "computed-torque", "impedance", "hybrid", "nn-pid",
               "fuzzy-pid", "proposed"}


class NaNAt(Controller):
    """Returns NaN torque from step 5 on."""

    name = "nan-at-5"

    def compute(self, inp: ControlInput) -> np.ndarray:
        return np.full(3, np.nan) if inp.k >= 5 else np.zeros(3)


def _input(arm: ArmModel, seed: int) -> ControlInput:
    rng = np.random.default_rng(seed)
    q = rng.uniform(-1, 1, 3)
    J = arm.tip_jacobian(q)
    return ControlInput(k=0, t=0.0, q=q, v=rng.normal(size=3), q_ref=q + 0.01,
                        v_ref=np.zeros(3), a_ref=np.zeros(3), x=arm.tip_pose(q),
                        xd=np.zeros(3), x_ref=arm.tip_pose(q), xd_ref=np.zeros(3),
                        xdd_ref=np.zeros(3), J=J, force=np.array([-4.0, 0.0]), f_n=4.0,
                        f_n_ref=10.0, normal=np.array([1.0, 0.0]))


def test_registry_has_every_paper_and_baseline_name() -> None:
    """All the names of the issue are registered."""
    assert PAPER_NAMES <= set(controller_names())


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sum_is_exactly_the_sum_of_its_parts(arm: ArmModel, seed: int) -> None:
    """A Sum's torque equals the parts' torques added; parts' signals are prefixed."""
    parts = [NNPID(), FuzzyPID()]
    total = Sum([NNPID(), FuzzyPID()])
    for c in (*parts, total):
        c.reset(arm, 1e-3)
    inp = _input(arm, seed)
    expected = parts[0].compute(inp) + parts[1].compute(inp)
    assert_allclose(total.compute(inp), expected, rtol=0, atol=0)
    assert "fuzzy-pid/tau_f" in total.signals and "nn-pid/O" in total.signals


def test_plus_operator_composes(arm: ArmModel) -> None:
    """`PD() + PDGravity()` is a Sum of both with their names."""
    both = PD() + PDGravity()
    assert isinstance(both, Sum) and [p.name for p in both.parts] == ["pd", "pd-gravity"]
    with pytest.raises(ControllerError, match="unique"):
        Sum([PD(), PD()])


def test_proposed_is_nn_pid_plus_fuzzy_pid() -> None:
    """The paper's controller is the general Sum of its two parts."""
    p = make_controller("proposed", {"fuzzy.gain": "40,30,20", "pid.alpha": "0.01"})
    assert isinstance(p, Proposed) and isinstance(p, Sum)
    assert p.config.fuzzy.gain == (40.0, 30.0, 20.0)
    assert [type(x) for x in p.parts] == [NNPID, FuzzyPID]


def test_user_class_loads_by_module_path() -> None:
    """`package.module:ClassName` loads a user's controller class."""
    assert controller_class("planar_ctrl.controllers.pd:PD") is PD
    with pytest.raises(ConfigError, match="importable"):
        controller_class("nowhere.module:Thing")
    with pytest.raises(ConfigError, match="subclass"):
        controller_class("planar_ctrl.errors:ConfigError")


@pytest.mark.parametrize(
    ("cfg", "kwargs", "match"),
    [(NNPIDConfig, {"kp": (-1.0, 2.0, 3.0)}, "kp"),
     (NNPIDConfig, {"kd": (float("nan"), 1.0, 1.0)}, "kd"),
     (NNPIDConfig, {"alpha": 0.0}, "alpha"),
     (NNPIDConfig, {"learning": "hebb"}, "gradient"),
     (NNPIDConfig, {"o_min": (2.0, 2.0, 2.0)}, "o_max"),
     (FuzzyPIDConfig, {"gain": (45.0, -35.0, 20.0)}, "gain"),
     (FuzzyPIDConfig, {"structure": "mamdani"}, "pid-type"),
     (FuzzyPIDConfig, {"k_derr": float("inf")}, "k_derr")],
)
def test_bad_controller_parameters_are_typed_errors(cfg: type, kwargs: dict[str, object],
                                                    match: str) -> None:
    """Negative, non-finite or unknown values raise ConfigError naming the key."""
    with pytest.raises(ConfigError, match=match):
        cfg(**kwargs)


def test_wrong_gain_length_names_the_controller(other_arm: ArmModel) -> None:
    """Gains with the wrong number of joints raise ControllerError at reset."""
    pd = PD(PD.Config(kp=(1.0, 2.0), kd=(1.0, 2.0)))
    with pytest.raises(ControllerError, match="pd: kp has 2 entries but the arm has 3"):
        pd.reset(other_arm, 1e-3)


@pytest.mark.parametrize("rule,alpha,warns", [("target", "0.5", True), ("target", "0.025", False),
                                               ("magnitude", "5", True),
                                               ("magnitude", "1", False),
                                               ("gradient", "5", False)])
def test_large_alpha_warns_with_the_bound_of_its_rule(rule: str, alpha: str, warns: bool) -> None:
    """A rate above its training rule's bound warns (LMS: 1/lambda, magnitude: 1/(leak lambda));
    the gradient rule's error does not depend on the output, so it has no such bound."""
    spec = RunSpec(controller="nn-pid", duration=0.003,
                   overrides={"nn-pid.alpha": alpha, "nn-pid.learning": rule})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        run(spec)
    hits = [w for w in caught if issubclass(w.category, PlanarCtrlWarning)
            and "stability bound" in str(w.message) and f"{rule} rule" in str(w.message)]
    assert bool(hits) == warns, [str(w.message) for w in caught]


def test_nan_torque_is_caught_and_names_the_controller() -> None:
    """A controller returning NaN stops the run with the controller named."""
    outcome = run(RunSpec(controller="tests.test_controllers:NaNAt", duration=0.1))
    assert outcome.error is not None and "nan-at-5" in str(outcome.error)


@pytest.mark.parametrize("name", ["pd", "pd-gravity", "nn-pid", "proposed", "computed-torque",
                                  "impedance", "hybrid"])
def test_controllers_beat_zero_torque_in_free_space(name: str) -> None:
    """Each tracking controller keeps the free-space error below zero torque's."""
    spec = dict(scenario="free", duration=2.0)
    zero = run(RunSpec(controller="tests.helpers:Zero", **spec))  # type: ignore[arg-type]
    ours = run(RunSpec(controller=name, **spec))  # type: ignore[arg-type]
    assert ours.error is None
    assert max(ours.metrics["max_abs_joint_error"]) < 0.5 * max(zero.metrics["max_abs_joint_error"])


def test_nn_pid_learns_during_the_first_10_s() -> None:
    """Over the approach, learning moves O away from 1 and halves the RMS error of joint 1."""
    learned = run(RunSpec(controller="nn-pid", duration=10.0))
    frozen = run(RunSpec(controller="nn-pid", duration=10.0, overrides={"learn": "false"}))
    gains = learned.result.signals["O"]
    assert np.abs(gains[-1] - 1.0).max() > 0.1
    assert_allclose(frozen.result.signals["O"], 1.0)
    assert learned.metrics["rms_joint_error"][0] < 0.5 * frozen.metrics["rms_joint_error"][0]
    cfg = NNPIDConfig()
    assert np.all(gains <= np.array(cfg.o_max) + 1e-12)
    assert np.all(gains >= np.array(cfg.o_min) - 1e-12)


@pytest.mark.parametrize("structure", ["pid-type", "gain-updating"])
def test_fuzzy_pid_pushes_into_the_surface_when_force_is_short(arm: ArmModel,
                                                               structure: str) -> None:
    """With F^d > f the force command is positive and tau_f = Gain J^T n U."""
    c = FuzzyPID(FuzzyPIDConfig(structure=structure))
    c.reset(arm, 1e-3)
    inp = _input(arm, 0)
    tau = c.compute(inp)
    sig = c.signals
    assert sig["e_f"] == pytest.approx(6.0) and sig["U"] > 0
    assert_allclose(tau, np.array([45.0, 35.0, 20.0]) * inp.J[0] * sig["U"], rtol=1e-12)


@pytest.mark.slow
def test_nn_pid_margin_default_o_max_is_stable_along_the_paths(arm: ArmModel) -> None:
    """dt M^-1 diag(o_max) K_D stays below 2 on the wall and circle references."""
    from planar_ctrl.paper.audit import sampled_damping_margin
    from planar_ctrl.task.scenarios import build_task

    cfg = NNPIDConfig()
    kd = np.array(cfg.kd) * np.array(cfg.o_max)
    qs = np.vstack([build_task(name, arm, 1e-3).reference.q[::50] for name in ("wall", "circle")])
    margin = sampled_damping_margin(arm, kd, 1e-3, qs)
    assert margin.max_eigenvalue < 2.0


class NaNForce(FuzzyPID):
    """The fuzzy PID fed a NaN force measurement from step 3 on."""

    name = "fuzzy-nan"

    def compute(self, inp: ControlInput) -> np.ndarray:
        if inp.k >= 3:
            inp.f_n = float("nan")
        return super().compute(inp)


def test_nan_into_the_fuzzy_engine_is_a_named_divergence() -> None:
    """NaN reaching the fuzzy engine stops the run naming the controller; rows are kept."""
    outcome = run(RunSpec(controller="tests.test_controllers:NaNForce", duration=0.1))
    assert outcome.error is not None and "fuzzy-nan" in str(outcome.error)
    assert outcome.result.samples == 3


@pytest.mark.parametrize("overrides,at_upper", [
    ({"nn-pid.learn": "false", "nn-pid.o_init": "3,2.5,1.05"}, [1.0, 1.0, 1.0]),
    ({"nn-pid.learning": "target"}, [0.0, 0.0, 0.0])])
def test_nn_pid_bound_occupancy_per_reading(overrides: dict[str, str],
                                            at_upper: list[float]) -> None:
    """Frozen at o_max sits at the bound all run; the target rule never reaches it; the
    recording gives back the same occupancy."""
    from planar_ctrl.results.metrics import recording_metrics

    out = run(RunSpec(controller="nn-pid", duration=2.0, overrides=overrides))
    occ = out.metrics["nn_pid"]
    assert_allclose(occ["at_upper"], at_upper, atol=0)
    again = recording_metrics(out.recording)["nn_pid"]
    assert set(again) == set(occ)
    for key, value in occ.items():  # NaN (never at o_max) compares equal here
        assert_allclose(again[key], value, rtol=0, atol=0, err_msg=key)


def test_gravity_scale_zero_removes_gravity_and_keeps_the_plane() -> None:
    """sim.gravity_scale=0: no gravity torque, same plane; a non-finite factor is refused."""
    from planar_ctrl.runs.run import load_arm, valid_keys

    arm, free = load_arm(None), load_arm(None, gravity_scale=0.0)
    q = np.array([0.3, -0.5, 0.2])
    assert_allclose(free.gravity_torque(q), 0.0, atol=1e-15)
    assert np.abs(arm.gravity_torque(q)).max() > 1.0
    assert_allclose(free.plane.rotation, arm.plane.rotation, atol=0)
    assert valid_keys("circle", "proposed")["sim.gravity_scale"] == 1.0
    with pytest.raises(ConfigError, match="gravity_scale"):
        RunSpec(gravity_scale=float("nan"))
