"""A new kernel controller needs its own file and its C++ twin, and nothing else.

The toy (``tests/data/toy_spring.py``, twin ``native/src/kernels/toy_spring.cpp``)
declares its config, its signals and its kernel spec; this checks that it registers,
runs on both plants with the same numbers, and that no other file names it.  Beside
it: the compiled factory's names are the registry's kernel-backed names, and a
composition's per-joint keys come from its parts.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from planar_ctrl import native
from planar_ctrl.arm.model import ArmModel
from planar_ctrl.controllers.base import Controller
from planar_ctrl.controllers.kernel import KernelSpec, kernel_kinds
from planar_ctrl.controllers.registry import (
    REGISTRY,
    controller_class,
    controller_names,
    make_controller,
    register,
)
from planar_ctrl.errors import ConfigError
from planar_ctrl.runs.run import RunSpec, run
from planar_ctrl.sim.simulator import SimConfig, simulate
from planar_ctrl.task.scenarios import build_task

ROOT = Path(__file__).resolve().parents[1]
TOY_FILE = ROOT / "tests" / "data" / "toy_spring.py"
TOY_TWIN = ROOT / "src" / "planar_ctrl" / "native" / "src" / "kernels" / "toy_spring.cpp"
TOY = f"{TOY_FILE}:ToySpring"
TOY_NAME = "test-toy-spring"
#: Kernel kinds registered only as test fixtures (not built-ins).
TEST_ONLY = "test-"
needs_native = pytest.mark.skipif(not native.available(),
                                  reason=f"compiled kernels not built: "
                                         f"{native.unavailable_reason()}")


@pytest.fixture
def toy() -> Iterator[type[Controller]]:
    """The toy class, loaded by path and registered for the test only."""
    cls = controller_class(TOY)
    register(cls)
    try:
        yield cls
    finally:
        REGISTRY.pop(TOY_NAME, None)


def test_toy_registers_from_its_file_alone(toy: type[Controller]) -> None:
    """Loaded by path and registered, the toy is a registry name like a built-in."""
    assert TOY_NAME in controller_names()
    assert controller_class(TOY_NAME) is toy
    assert toy.joint_keys() == ("k",)


def test_toy_is_no_builtin() -> None:
    """Without its registration the registry does not know the toy."""
    assert TOY_NAME not in controller_names()


@needs_native
def test_toy_runs_the_same_on_both_plants(toy: type[Controller], arm: ArmModel) -> None:
    """The toy's kernel on the compiled plant gives the Python plant's run, signals too."""
    task = build_task("wall", arm, 1e-3, duration=0.5)
    runs = {}
    for backend in ("python", "native"):
        ctrl = make_controller(TOY_NAME, {"k": (40.0, 30.0, 10.0)})
        ctrl.reset(arm, 1e-3)
        runs[backend] = simulate(arm, ctrl, task.env, task.reference, SimConfig(backend=backend))
    py, nat = runs["python"], runs["native"]
    assert (py.controller_path, nat.controller_path) == ("python", "kernel")
    assert list(nat.signals) == list(py.signals) == ["e", "e_sum"]
    np.testing.assert_allclose(nat.q, py.q, rtol=0, atol=1e-9)
    for key in py.signals:
        np.testing.assert_allclose(nat.signals[key], py.signals[key], rtol=0, atol=1e-9)


@needs_native
def test_toy_kernel_step_is_bit_exact(toy: type[Controller], arm: ArmModel) -> None:
    """Step by step the toy's kernel returns its compute's torque and signals, bit for bit."""
    from test_kernels import _inputs, _kernel_run  # the drift guards' observations

    inputs = _inputs(np.random.default_rng(0), arm.nv, 50)
    ctrl = make_controller(TOY_NAME, {"k": (40.0, 30.0, 10.0)})
    taus, signals, spec = _kernel_run(arm, ctrl, inputs)
    assert spec.kind == TOY_NAME
    ctrl.reset(arm, 1e-3)
    for k, inp in enumerate(inputs):
        assert_array_equal(taus[k], ctrl.compute(inp))
        assert_array_equal(signals["e"][k], ctrl.signals["e"])
        assert signals["e_sum"][k] == ctrl.signals["e_sum"]


def _text_files() -> Iterator[Path]:
    for top in ("src", "tests", "bench", "sims", "docs"):
        for path in (ROOT / top).rglob("*"):
            if path.suffix in {".py", ".cpp", ".hpp", ".md", ".toml", ".cfg", ".txt"}:
                yield path
    yield from (ROOT / name for name in ("setup.py", "pyproject.toml") if (ROOT / name).exists())


def test_no_other_file_names_the_toy() -> None:
    """Only the toy's file, its C++ twin and this test mention it: no central list."""
    own = {TOY_FILE, TOY_TWIN, Path(__file__).resolve()}
    naming = [str(p.relative_to(ROOT)) for p in _text_files()
              if p.resolve() not in own
              and ("ToySpring" in (text := p.read_text(errors="replace")) or TOY_NAME in text)]
    assert naming == []


def _kernel_kind(name: str, arm: ArmModel) -> str | None:
    ctrl = make_controller(name)
    ctrl.reset(arm, 1e-3)
    spec = ctrl.native_kernel()
    return None if spec is None else spec.kind


@needs_native
def test_factory_names_are_the_registrys_kernel_names(arm: ArmModel) -> None:
    """The compiled factory builds exactly the kinds the built-ins' kernel specs name."""
    kinds = {k for k in kernel_kinds() if not k.startswith(TEST_ONLY)}
    python = {_kernel_kind(name, arm) for name in controller_names()} - {None}
    assert kinds == python | {"sum"}
    assert TOY_NAME in kernel_kinds()


@needs_native
def test_unregistered_kernel_kind_is_refused() -> None:
    """A spec of a kind no C++ kernel registers is refused before any run."""
    with pytest.raises(ValueError, match=r"no C\+\+ kernel registers it"):
        KernelSpec("no-such-kernel")


@pytest.mark.parametrize("name", ["nn-pid", "proposed"])
def test_composition_checks_its_parts_joint_keys(name: str) -> None:
    """nn-pid.o_init of the wrong length is the same ConfigError alone or in proposed."""
    with pytest.raises(ConfigError, match=r"nn-pid\.o_init.*2 values each \(the arm has 2"):
        run(RunSpec("free", name, robot="double_pendulum", duration=0.1,
                    overrides={"nn-pid.o_init": "1,1,1"}))
