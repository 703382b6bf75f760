"""The compiled loop (planar_ctrl.native) against the Python loop and Pinocchio's bindings."""

from __future__ import annotations

import functools
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from planar_ctrl import native
from planar_ctrl.controllers.registry import make_controller
from planar_ctrl.errors import ConfigError, DivergenceError, LearningDivergedError
from planar_ctrl.fuzzy import table1_system, table2_system
from planar_ctrl.model import ArmModel
from planar_ctrl.run import RunSpec, run
from planar_ctrl.simulator import Reference, SimConfig, SimResult, simulate

# Without the compiled module every test that needs it skips, and one test fails and
# says why. On a machine without a C++ compiler the package runs every simulation in
# Python; there, set PLANAR_CTRL_ALLOW_PYTHON_ONLY=1 to turn that failure into a skip.
_ALLOW_MISSING = os.environ.get("PLANAR_CTRL_ALLOW_PYTHON_ONLY") == "1"
needs_native = pytest.mark.skipif(
    not native.available(), reason=f"compiled loop not built: {native.unavailable_reason()}")

ROOT = Path(__file__).resolve().parents[1]


def test_extension_is_built() -> None:
    """`pip install .` built planar_ctrl.native._core (CI needs it for the speed target)."""
    if _ALLOW_MISSING and not native.available():
        pytest.skip("PLANAR_CTRL_ALLOW_PYTHON_ONLY=1")
    assert native.available(), native.unavailable_reason()


def _both(spec: RunSpec) -> tuple[SimResult, SimResult]:
    py = run(RunSpec(**{**spec.__dict__, "backend": "python"})).result
    nat = run(RunSpec(**{**spec.__dict__, "backend": "native"})).result
    assert (py.backend, nat.backend) == ("python", "native")
    return py, nat


def _assert_agree(py: SimResult, nat: SimResult, atol_q: float, atol_tau: float) -> None:
    assert nat.steps == py.steps and nat.status == py.status
    assert_allclose(nat.t, py.t, rtol=0, atol=0)
    assert_allclose(nat.q, py.q, rtol=0, atol=atol_q)
    assert_allclose(nat.x, py.x, rtol=0, atol=atol_q)
    assert_allclose(nat.v, py.v, rtol=0, atol=100 * atol_q)
    assert_allclose(nat.tau, py.tau, rtol=0, atol=atol_tau)
    assert_allclose(nat.tau_ext, py.tau_ext, rtol=0, atol=atol_tau)
    assert_allclose(nat.f_n, py.f_n, rtol=0, atol=atol_tau)
    assert list(nat.signals) == list(py.signals)
    for key, val in py.signals.items():
        assert nat.signals[key].shape == val.shape, key
        assert_allclose(nat.signals[key], val, rtol=1e-6, atol=atol_tau, err_msg=key)


@needs_native
@pytest.mark.parametrize("urdf,tip", [(None, "tip"), ("urdf/planar_3dof_rods.urdf", "tip"),
                                      ("tests/data/planar_3r_other.urdf", "ee")])
def test_plant_matches_pinocchio_bindings(urdf: str | None, tip: str) -> None:
    """The C++ plant's ABA, tip Jacobian and tip pose equal pin's at random states."""
    from planar_ctrl.native.spec import plant_spec

    arm = ArmModel.from_urdf(urdf, tip_frame=tip)
    plant = native.load().Plant(plant_spec(arm))
    rng = np.random.default_rng(7)
    for _ in range(50):
        q, v = rng.uniform(-3, 3, arm.nv), rng.uniform(-5, 5, arm.nv)
        tau = rng.normal(0, 20, arm.nv)
        J = pin.computeFrameJacobian(arm.model, arm.data, q, arm.tip_id,
                                     pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        assert_allclose(plant.jacobian(q), J, rtol=0, atol=1e-13)
        assert_allclose(plant.tip(q), arm.data.oMf[arm.tip_id].homogeneous, rtol=0, atol=1e-13)
        a = pin.aba(arm.model, arm.data, q, v, tau)
        assert_allclose(plant.aba(q, v, tau), a, rtol=1e-12, atol=1e-10)


@needs_native
@pytest.mark.parametrize("make", [table1_system, table2_system])
@pytest.mark.parametrize("universe", [1.0, 0.5])
def test_fuzzy_tables_are_bit_exact(make: Any, universe: float) -> None:
    """The compiled fuzzy evaluation returns the Python engine's bits, clipping included."""
    from planar_ctrl.native.spec import fuzzy_spec

    system = make(e_range=(-universe, universe), de_range=(-universe, universe))
    spec = fuzzy_spec(system)
    assert spec is not None
    rng = np.random.default_rng(3)
    grid = np.linspace(-1.5 * universe, 1.5 * universe, 25)  # breakpoints and outside points
    x = np.concatenate([rng.uniform(-1.2, 1.2, 4000) * universe, np.repeat(grid, 25)])
    y = np.concatenate([rng.uniform(-1.2, 1.2, 4000) * universe, np.tile(grid, 25)])
    expected = np.array([system.evaluate(float(a), float(b)) for a, b in zip(x, y, strict=True)])
    assert_array_equal(native.load().fuzzy_evaluate(spec, x, y), expected)


@needs_native
def test_proposed_wall_task_agrees_over_the_whole_run() -> None:
    """The paper's run (proposed, wall, 20 s, RK4, 1 ms) is the same on both loops."""
    py, nat = _both(RunSpec("wall", "proposed"))
    _assert_agree(py, nat, atol_q=1e-9, atol_tau=1e-5)
    assert nat.steps == 20001


@needs_native
@pytest.mark.parametrize("scenario,controller,duration", [
    ("circle", "proposed", 14.0), ("wall", "nn-pid", 12.0), ("free", "nn-pid", 3.0),
    ("wall", "fuzzy-pid", 0.5), ("circle", "nn-pid", 12.0)])
def test_controllers_and_environments_agree(scenario: str, controller: str,
                                            duration: float) -> None:
    """Each supported controller on each environment gives the same run on both loops."""
    py, nat = _both(RunSpec(scenario, controller, duration=duration))
    _assert_agree(py, nat, atol_q=1e-9, atol_tau=1e-5)


_EARLY_WALL = {"env.x_e": 1.6}  # contact from about t = 2.5 s, so short runs press


@needs_native
@pytest.mark.parametrize("options", [
    {"integrator": "euler"},
    {"saturate": True},
    {"fuzzy.structure": "gain-updating"},
    {"fuzzy.rate_filter": 0.01, "fuzzy.feedforward": True},
    {"pid.inputs": "desired_actual_error", "pid.delays": 2},
    {"pid.learning": "magnitude"},
    {"pid.learn": False, "fuzzy.gain": "30"},
])
def test_options_agree(options: dict[str, Any]) -> None:
    """Every option the compiled loop reads changes both loops the same way."""
    top = {k: options[k] for k in ("integrator", "saturate") if k in options}
    sets = {**_EARLY_WALL, **{k: v for k, v in options.items() if k not in top}}
    py, nat = _both(RunSpec("wall", "proposed", duration=5.0, overrides=sets, **top))
    _assert_agree(py, nat, atol_q=1e-9, atol_tau=1e-5)
    assert np.any(nat.f_n > 0)  # the wall was reached


@needs_native
def test_learned_weights_are_written_back(arm: ArmModel) -> None:
    """After a native run the controller holds the weights the Python run leaves."""
    from planar_ctrl.scenarios import SCENARIOS, build_task

    entry = SCENARIOS["wall"]
    task = build_task("wall", arm, 1e-3, entry.task(), entry.env_config(), 3.0)
    nets = []
    for backend in ("python", "native"):
        ctrl = make_controller("nn-pid")
        simulate(arm, ctrl, task.env, task.reference, SimConfig(backend=backend))
        nets.append(ctrl.net)
    assert nets[1].updates == nets[0].updates == task.reference.t.shape[0]
    assert_allclose(nets[1].W, nets[0].W, rtol=0, atol=1e-9)
    assert_allclose(nets[1].b, nets[0].b, rtol=0, atol=1e-9)


def _assert_same_divergence(base: RunSpec) -> DivergenceError:
    errors = []
    for backend in ("python", "native"):
        outcome = run(RunSpec(**{**base.__dict__, "backend": backend}))
        assert outcome.error is not None
        errors.append(outcome.error)
    e_py, e_nat = errors
    assert (e_nat.step, e_nat.t, type(e_nat.__cause__)) == (e_py.step, e_py.t, type(e_py.__cause__))
    assert str(e_nat).split(":")[0] == str(e_py).split(":")[0]
    assert e_nat.result.steps == e_py.result.steps
    assert_allclose(e_nat.result.q, e_py.result.q, rtol=0, atol=1e-6)
    return e_py


@needs_native
def test_speed_divergence_is_reported_as_in_python() -> None:
    """A run that speeds up past max_speed stops at the same step on both loops."""
    err = _assert_same_divergence(RunSpec("wall", "nn-pid", duration=3.0, overrides={"kd": "3000"}))
    assert "joint speed" in str(err)


@needs_native
def test_learning_divergence_is_reported_as_in_python(monkeypatch: pytest.MonkeyPatch) -> None:
    """Weights past the network's max_norm stop both loops at the same update."""
    from planar_ctrl.controllers import nn_pid
    from planar_ctrl.nn import Adaline

    # A tiny norm bound stands in for a blow-up: the detection path is the same.
    monkeypatch.setattr(nn_pid, "Adaline", functools.partial(Adaline, max_norm=1.02))
    err = _assert_same_divergence(RunSpec("wall", "proposed", duration=3.0))
    assert isinstance(err.__cause__, LearningDivergedError)
    assert "LMS diverged at update" in str(err)


@needs_native
def test_non_finite_force_reference_names_the_fuzzy_controller(arm: ArmModel) -> None:
    """A NaN desired force stops both loops at its step with the fuzzy PID's message."""
    from planar_ctrl.scenarios import SCENARIOS, build_task

    entry = SCENARIOS["wall"]
    task = build_task("wall", arm, 1e-3, entry.task(), entry.env_config(), 1.0)
    ref = task.reference
    f_n = ref.f_n.copy()
    f_n[300] = np.nan
    bad = Reference(ref.t, ref.q, ref.v, ref.a, ref.x, ref.xd, ref.xdd, f_n)
    errors = []
    for backend in ("python", "native"):
        with pytest.raises(DivergenceError, match=r"step 300\).*fuzzy-pid: force error") as info:
            simulate(arm, make_controller("proposed"), task.env, bad, SimConfig(backend=backend))
        errors.append(info.value)
    assert str(errors[1]) == str(errors[0])
    assert errors[1].result.steps == errors[0].result.steps == 300


@needs_native
def test_auto_uses_native_where_it_applies() -> None:
    """`auto` runs proposed natively and falls back to Python for other controllers."""
    assert run(RunSpec("wall", "proposed", duration=0.2)).result.backend == "native"
    assert run(RunSpec("wall", "pd", duration=0.2)).result.backend == "python"
    assert run(RunSpec("wall", "proposed", duration=0.2, backend="python")).result.backend \
        == "python"


@needs_native
@pytest.mark.parametrize("controller", ["pd", "computed-torque", "hybrid"])
def test_native_refuses_unsupported_controllers(controller: str) -> None:
    """Asking for the compiled loop with a controller it lacks is a ConfigError naming it."""
    with pytest.raises(ConfigError, match=rf"backend.*{controller}.*not one of"):
        run(RunSpec("wall", controller, duration=0.1, backend="native"))


def test_bad_backend_is_rejected() -> None:
    """An unknown backend name is a ConfigError listing the valid ones."""
    with pytest.raises(ConfigError, match=r"backend.*'auto', 'python', 'native'"):
        SimConfig(backend="gpu")


@needs_native
def test_progress_is_reported_at_the_same_steps(arm: ArmModel) -> None:
    """The native loop calls progress at the steps the Python loop does."""
    from planar_ctrl.scenarios import SCENARIOS, build_task

    entry = SCENARIOS["wall"]
    task = build_task("wall", arm, 1e-3, entry.task(), entry.env_config(), 2.5)
    calls: dict[str, list[tuple[int, int]]] = {}
    for backend in ("python", "native"):
        seen: list[tuple[int, int]] = []
        simulate(arm, make_controller("proposed"), task.env, task.reference,
                 SimConfig(backend=backend), progress=lambda k, n, s=seen: s.append((k, n)))
        calls[backend] = seen
    assert calls["native"] == calls["python"] == [(0, 2501), (1000, 2501), (2000, 2501)]


@needs_native
@pytest.mark.slow
def test_late_circle_difference_is_within_round_off_sensitivity() -> None:
    """Where the loops part late in the circle task, a 1e-13 rad start change parts them as far."""
    spec = RunSpec("circle", "proposed")
    arm = ArmModel.from_urdf(None)
    nat = run(spec).result
    q0 = nat.q[0] + 1e-13 * np.random.default_rng(0).standard_normal(arm.nq)
    nat_moved = run(spec, q0=q0).result
    py = run(RunSpec(**{**spec.__dict__, "backend": "python"})).result
    d_backend = float(np.abs(py.q - nat.q).max())
    d_moved = float(np.abs(nat_moved.q - nat.q).max())
    assert float(np.abs(py.q[:14000] - nat.q[:14000]).max()) < 1e-9  # round-off until 14 s
    assert d_moved > 1e-6  # the closed loop amplifies round-off (switching): not a 1e-9 match
    assert d_backend < 10 * d_moved


def test_sensitivity_script_runs_quick() -> None:
    """sims/sensitivity.py --quick prints the spread table and the other loop's column."""
    proc = subprocess.run([sys.executable, str(ROOT / "sims" / "sensitivity.py"), "--quick"],
                          capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 0, proc.stderr
    assert "max_abs_joint_error[0]" in proc.stdout and "spread %" in proc.stdout
