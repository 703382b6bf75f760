"""The compiled plant against the Python plant (its oracle) and Pinocchio's bindings."""

from __future__ import annotations

import functools
import os
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
from helpers import script
from numpy.testing import assert_allclose, assert_array_equal

from planar_ctrl import native
from planar_ctrl.arm.model import ArmModel
from planar_ctrl.arm.native_spec import model_spec
from planar_ctrl.controllers.base import ControlInput, Controller
from planar_ctrl.controllers.registry import controller_names, make_controller
from planar_ctrl.errors import ConfigError, ControllerFailedError, DivergenceError
from planar_ctrl.fuzzy import table1_system, table2_system
from planar_ctrl.fuzzy.cells import flat_cells
from planar_ctrl.runs.run import RunSpec, run
from planar_ctrl.sim import CompiledPlant, PythonPlant, SimConfig, SimResult, simulate
from planar_ctrl.task.environments.wall import Wall, WallConfig
from planar_ctrl.task.reference import Reference
from planar_ctrl.task.scenarios import SCENARIOS, Task, build_task

# Without the compiled module every test that needs it skips, and one test fails and
# says why. On a machine without a C++ compiler the package runs every simulation on
# the Python plant; there, set PLANAR_CTRL_ALLOW_PYTHON_ONLY=1 to turn that failure
# into a skip.
_ALLOW_MISSING = os.environ.get("PLANAR_CTRL_ALLOW_PYTHON_ONLY") == "1"
needs_native = pytest.mark.skipif(
    not native.available(), reason=f"compiled plant not built: {native.unavailable_reason()}")

ROOT = Path(__file__).resolve().parents[1]
BUILTIN = tuple(controller_names())
# A run of seconds on the Python plant (the oracle) costs seconds: the quick set
# (-m "not slow") compares the plants with a PD and a model-based controller, the full
# run with every one.
QUICK = ("pd", "computed-torque")
BUILTIN_QUICK_FIRST = [c if c in QUICK else pytest.param(c, marks=pytest.mark.slow)
                       for c in BUILTIN]


def test_extension_is_built() -> None:
    """`pip install .` built planar_ctrl.native._core (CI needs it for the speed targets)."""
    if _ALLOW_MISSING and not native.available():
        pytest.skip("PLANAR_CTRL_ALLOW_PYTHON_ONLY=1")
    assert native.available(), native.unavailable_reason()


def _runs(spec: RunSpec, *variants: dict[str, Any]) -> list[SimResult]:
    return [run(RunSpec(**{**spec.__dict__, **v})).result for v in variants]


def assert_same_run(a: SimResult, b: SimResult, atol_q: float = 1e-9,
                    atol_tau: float = 1e-5) -> None:
    """Every logged array and signal of two runs agree (same rows, same names)."""
    assert a.samples == b.samples and a.status == b.status
    assert_array_equal(a.t, b.t)
    assert_allclose(a.q, b.q, rtol=0, atol=atol_q)
    assert_allclose(a.x, b.x, rtol=0, atol=atol_q)
    assert_allclose(a.v, b.v, rtol=0, atol=100 * atol_q)
    assert_allclose(a.xd, b.xd, rtol=0, atol=100 * atol_q)
    assert_allclose(a.tau, b.tau, rtol=0, atol=atol_tau)
    assert_allclose(a.tau_ext, b.tau_ext, rtol=0, atol=atol_tau)
    assert_allclose(a.force, b.force, rtol=0, atol=atol_tau)
    assert_allclose(a.f_n, b.f_n, rtol=0, atol=atol_tau)
    assert list(a.signals) == list(b.signals)
    for key, val in b.signals.items():
        assert a.signals[key].shape == val.shape, key
        assert_allclose(a.signals[key], val, rtol=1e-6, atol=atol_tau, err_msg=key)


@needs_native
@pytest.mark.parametrize("urdf,tip", [(None, "tip"), ("urdf/planar_3dof_rods.urdf", "tip"),
                                      ("tests/data/planar_3r_other.urdf", "ee")])
def test_compiled_dynamics_match_pinocchio_bindings(urdf: str | None, tip: str) -> None:
    """The C++ ABA, RNEA, gravity, tip Jacobian and tip pose equal pin's at random states."""
    arm = ArmModel.from_urdf(urdf if urdf is None else ROOT / urdf, tip_frame=tip)
    dyn = native.load().Dynamics(model_spec(arm))
    rng = np.random.default_rng(7)
    for _ in range(50):
        q, v = rng.uniform(-3, 3, arm.nv), rng.uniform(-5, 5, arm.nv)
        tau, a = rng.normal(0, 20, arm.nv), rng.normal(0, 5, arm.nv)
        J = pin.computeFrameJacobian(arm.model, arm.data, q, arm.tip_id,
                                     pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        assert_allclose(dyn.jacobian(q), J, rtol=0, atol=1e-13)
        assert_allclose(dyn.tip(q), arm.data.oMf[arm.tip_id].homogeneous, rtol=0, atol=1e-13)
        assert_allclose(dyn.aba(q, v, tau), pin.aba(arm.model, arm.data, q, v, tau),
                        rtol=1e-12, atol=1e-10)
        assert_allclose(dyn.rnea(q, v, a), pin.rnea(arm.model, arm.data, q, v, a),
                        rtol=1e-12, atol=1e-10)
        assert_allclose(dyn.gravity(q), arm.gravity_torque(q), rtol=1e-12, atol=1e-12)


@needs_native
@pytest.mark.parametrize("make", [table1_system, table2_system])
@pytest.mark.parametrize("universe", [1.0, 0.5])
def test_fuzzy_tables_are_bit_exact(make: Any, universe: float) -> None:
    """The compiled fuzzy evaluation returns the Python engine's bits, clipping included."""
    system = make(e_range=(-universe, universe), de_range=(-universe, universe))
    spec = flat_cells(system)
    assert spec is not None
    rng = np.random.default_rng(3)
    grid = np.linspace(-1.5 * universe, 1.5 * universe, 25)  # breakpoints and outside points
    x = np.concatenate([rng.uniform(-1.2, 1.2, 4000) * universe, np.repeat(grid, 25)])
    y = np.concatenate([rng.uniform(-1.2, 1.2, 4000) * universe, np.tile(grid, 25)])
    expected = np.array([system.evaluate(float(a), float(b)) for a, b in zip(x, y, strict=True)])
    assert_array_equal(native.load().fuzzy_evaluate(spec, x, y), expected)


# nn-pid's adaptive loop amplifies round-off on the wall: the plants part by 1e-9 rad
# after 16.9 s, and a 1e-13 rad start change moves one plant by 3e-3 rad by 20 s
# (docs/benchmarks.md); 14 s keeps the comparison at round-off.
_FULL = {"nn-pid": 14.0}


@needs_native
@pytest.mark.parametrize("controller", BUILTIN)
@pytest.mark.slow
def test_kernel_runs_equal_the_python_plant(controller: str) -> None:
    """Each built-in kernel on the compiled plant gives the Python plant's whole wall run."""
    spec = RunSpec("wall", controller, duration=_FULL.get(controller))
    nat, py = _runs(spec, {"backend": "native"}, {"backend": "python"})
    assert (nat.backend, nat.controller_path) == ("native", "kernel")
    assert (py.backend, py.controller_path) == ("python", "python")
    assert_same_run(nat, py)


@needs_native
@pytest.mark.parametrize("controller", BUILTIN_QUICK_FIRST)
def test_compiled_plant_with_python_compute_equals_the_python_plant(controller: str) -> None:
    """The same Python controller on either plant: every logged array agrees."""
    spec = RunSpec("wall", controller, duration=8.0, kernels=False)
    nat, py = _runs(spec, {"backend": "native"}, {"backend": "python"})
    assert (nat.backend, nat.controller_path) == ("native", "python")
    assert_same_run(nat, py)


@needs_native
@pytest.mark.parametrize("scenario,controller,duration", [
    pytest.param("circle", "proposed", 14.0, marks=pytest.mark.slow),
    pytest.param("circle", "nn-pid", 12.0, marks=pytest.mark.slow), ("free", "nn-pid", 3.0),
    pytest.param("circle", "impedance", 8.0, marks=pytest.mark.slow),
    pytest.param("circle", "hybrid", 8.0, marks=pytest.mark.slow),
    ("free", "computed-torque", 3.0), ("circle", "fuzzy-pid", 0.5)])
def test_environments_agree(scenario: str, controller: str, duration: float) -> None:
    """Controllers on the bore and free space give the same run on both plants."""
    nat, py = _runs(RunSpec(scenario, controller, duration=duration),
                    {"backend": "native"}, {"backend": "python"})
    assert_same_run(nat, py)


_EARLY_WALL = {"env.x_e": 1.6}  # contact from about t = 2.5 s, so short runs press


@needs_native
@pytest.mark.parametrize("options", [
    {"integrator": "euler"},
    {"saturate": True},
    # The controller's options (each reaches its kernel: test_kernels.py, in the quick set)
    # on the Python plant take seconds each: the full run.
    *(pytest.param(options, marks=pytest.mark.slow) for options in (
        {"fuzzy.structure": "gain-updating"},
        {"fuzzy.rate_filter": 0.01, "fuzzy.feedforward": True},
        {"pid.inputs": "desired_actual_error", "pid.delays": 2},
        {"pid.learning": "magnitude"},
        {"pid.learn": False, "fuzzy.gain": "30"},
        {"fuzzy-pid.structure": "blend", "fuzzy-pid.rescale_gain": True},
        {"nn-pid.learning": "target", "nn-pid.o_init": "2,1.5,1"})),
])
def test_options_agree(options: dict[str, Any]) -> None:
    """Every simulator and proposed option changes both plants the same way."""
    top = {k: options[k] for k in ("integrator", "saturate") if k in options}
    sets = {**_EARLY_WALL, **{k: v for k, v in options.items() if k not in top}}
    nat, py = _runs(RunSpec("wall", "proposed", duration=5.0, overrides=sets, **top),
                    {"backend": "native"}, {"backend": "python"})
    assert_same_run(nat, py)
    assert np.any(nat.f_n > 0)  # the wall was reached


def _task(arm: ArmModel, duration: float, scenario: str = "wall") -> Task:
    entry = SCENARIOS[scenario]
    return build_task(scenario, arm, 1e-3, entry.task(), entry.env_config(), duration)


@needs_native
def test_learned_weights_are_written_back(arm: ArmModel) -> None:
    """After a kernel run the controller holds the weights the Python run leaves."""
    task = _task(arm, 3.0)
    nets = []
    for backend in ("python", "native"):
        ctrl = make_controller("nn-pid")
        simulate(arm, ctrl, task.env, task.reference, SimConfig(backend=backend))
        nets.append(ctrl.net)
    assert nets[1].updates == nets[0].updates == task.reference.t.shape[0]
    assert_allclose(nets[1].W, nets[0].W, rtol=0, atol=1e-9)
    assert_allclose(nets[1].b, nets[0].b, rtol=0, atol=1e-9)


def _same_divergence(base: RunSpec) -> DivergenceError:
    errors = []
    for backend in ("python", "native"):
        outcome = run(RunSpec(**{**base.__dict__, "backend": backend}))
        assert outcome.error is not None
        errors.append(outcome.error)
    e_py, e_nat = errors
    assert (e_nat.step, e_nat.t, type(e_nat.__cause__)) == (e_py.step, e_py.t, type(e_py.__cause__))
    assert str(e_nat).split(":")[0] == str(e_py).split(":")[0]
    assert e_nat.result.samples == e_py.result.samples
    assert_allclose(e_nat.result.q, e_py.result.q, rtol=0, atol=1e-6)
    return e_py


@needs_native
@pytest.mark.parametrize("controller,key", [("nn-pid", "kd"), ("pd", "kd")])
def test_speed_divergence_is_the_same_on_both_plants(controller: str, key: str) -> None:
    """A run that speeds up past max_speed stops at the same step on both plants."""
    err = _same_divergence(RunSpec("wall", controller, duration=3.0, overrides={key: "3000"}))
    assert "joint speed" in str(err)


@needs_native
def test_learning_divergence_is_the_same_on_both_plants(monkeypatch: pytest.MonkeyPatch) -> None:
    """Weights past the network's max_norm stop both plants at the same update."""
    from planar_ctrl.controllers import nn_pid
    from planar_ctrl.errors import LearningDivergedError
    from planar_ctrl.nn import Adaline

    # A tiny norm bound stands in for a blow-up: the detection path is the same.
    monkeypatch.setattr(nn_pid, "Adaline", functools.partial(Adaline, max_norm=1.02))
    err = _same_divergence(RunSpec("wall", "proposed", duration=3.0))
    assert isinstance(err.__cause__, LearningDivergedError)
    assert "LMS diverged at update" in str(err)


@needs_native
def test_non_finite_force_reference_names_the_fuzzy_controller(arm: ArmModel) -> None:
    """A NaN desired force stops both plants at its step with the fuzzy PID's message."""
    ref = _task(arm, 1.0).reference
    f_n = ref.f_n.copy()
    f_n[300] = np.nan
    bad = Reference(ref.t, ref.q, ref.v, ref.a, ref.x, ref.xd, ref.xdd, f_n)
    errors = []
    for backend in ("python", "native"):
        with pytest.raises(DivergenceError, match=r"step 300\).*fuzzy-pid: force error") as info:
            simulate(arm, make_controller("proposed"), _task(arm, 1.0).env, bad,
                     SimConfig(backend=backend))
        errors.append(info.value)
    assert str(errors[1]) == str(errors[0])
    assert errors[1].result.samples == errors[0].result.samples == 300


@needs_native
def test_auto_takes_the_compiled_plant_and_kernels() -> None:
    """`auto` runs every built-in on the compiled plant with its kernel; `python` does not."""
    assert run(RunSpec("wall", "pd", duration=0.2)).metrics["controller_path"] == "kernel"
    out = run(RunSpec("wall", "pd", duration=0.2, backend="python"))
    assert (out.metrics["backend"], out.metrics["controller_path"]) == ("python", "python")
    out = run(RunSpec("wall", "pd", duration=0.2, kernels=False))
    assert (out.metrics["backend"], out.metrics["controller_path"]) == ("native", "python")


class _SoftWall(Wall):
    """A user's environment: a wall whose force law the compiled plant does not know."""

    def force(self, x: float, y: float) -> tuple[float, float, float]:
        fx, fy, fn = super().force(x, y)
        return 0.5 * fx, 0.5 * fy, 0.5 * fn


@needs_native
def test_user_environment_runs_on_the_python_plant(arm: ArmModel) -> None:
    """A subclassed environment is never bypassed: auto falls back, native refuses it."""
    task = _task(arm, 0.2)
    env = _SoftWall(WallConfig())
    res = simulate(arm, make_controller("pd"), env, task.reference)
    assert res.backend == "python"
    with pytest.raises(ConfigError, match=r"backend.*_SoftWall has no compiled twin"):
        simulate(arm, make_controller("pd"), env, task.reference, SimConfig(backend="native"))


@needs_native
@pytest.mark.parametrize("kernels", [True, False])
def test_progress_is_reported_at_the_same_steps(arm: ArmModel, kernels: bool) -> None:
    """Both plants, with and without the kernel, call progress at the same steps."""
    task = _task(arm, 2.5)
    calls: dict[str, list[tuple[int, int]]] = {}
    for backend in ("python", "native"):
        seen: list[tuple[int, int]] = []
        simulate(arm, make_controller("proposed"), task.env, task.reference,
                 SimConfig(backend=backend, kernels=kernels),
                 progress=lambda k, n, s=seen: s.append((k, n)))
        calls[backend] = seen
    assert calls["native"] == calls["python"] == [(0, 2501), (1000, 2501), (2000, 2501)]


class _Writer(Controller):
    """Tries to move the arm by writing into its input."""

    name = "writer"

    def compute(self, inp: ControlInput) -> np.ndarray:
        inp.q[0] = 10.0
        return np.zeros(inp.q.shape[0])


@pytest.mark.parametrize("backend", ["python", pytest.param("native", marks=needs_native)])
def test_inputs_are_read_only(arm: ArmModel, backend: str) -> None:
    """Writing into ControlInput is refused; the error names the controller and the step."""
    task = _task(arm, 0.1)
    with pytest.raises(ControllerFailedError,
                       match=r"'writer' raised ValueError.*step 0.*read-only"):
        simulate(arm, _Writer(), task.env, task.reference, SimConfig(backend=backend))


@pytest.mark.parametrize("backend", ["python", pytest.param("native", marks=needs_native)])
def test_plant_views_are_refilled_in_place(arm: ArmModel, backend: str) -> None:
    """The observation is the same arrays every step, holding the current state."""
    task = _task(arm, 0.05)
    plant = (PythonPlant if backend == "python" else CompiledPlant)(
        arm, task.env, task.reference, SimConfig())
    q_view = plant.inp.q
    assert not q_view.flags.writeable
    for k in range(5):
        q_k = q_view.copy()
        assert plant.step(np.zeros(arm.nv)) == 0
        assert plant.inp.q is q_view  # no new array per step
        assert_array_equal(plant.logs["q"][k], q_k)  # row k is the state the input showed
        assert plant.scalars[3] == k + 1
    assert not np.array_equal(q_view, plant.logs["q"][0])  # the arm fell: the view moved


def test_bad_backend_is_rejected() -> None:
    """An unknown backend name is a ConfigError listing the valid ones."""
    with pytest.raises(ConfigError, match=r"backend.*'auto', 'python', 'native'"):
        SimConfig(backend="gpu")


@needs_native
@pytest.mark.slow
def test_late_circle_difference_is_within_round_off_sensitivity() -> None:
    """Where the plants part late in the circle task, a 1e-13 rad start change parts them as far."""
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


def test_sensitivity_script_runs_quick(capfd: pytest.CaptureFixture[str]) -> None:
    """sims/sensitivity.py --quick prints the spread table and the other plant's column."""
    res = script(capfd, ROOT / "sims" / "sensitivity.py", "--quick")
    assert res.code == 0, res.err
    assert "max_abs_joint_error[0]" in res.out and "spread %" in res.out
