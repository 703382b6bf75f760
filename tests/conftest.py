"""Shared fixtures: arms built from the repository's URDFs."""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile
from pathlib import Path

import pytest

# --- i18-imports: the URDF validation cache (planar_ctrl.arm.validation_cache) of a test session
# is a temporary folder of its own, never the user's cache; subprocesses inherit it.
_SESSION_CACHE = os.path.join(tempfile.gettempdir(), f"planar-ctrl-test-cache-{os.getpid()}")
if os.environ.setdefault("PLANAR_CTRL_CACHE_DIR", _SESSION_CACHE) == _SESSION_CACHE:
    atexit.register(shutil.rmtree, _SESSION_CACHE, ignore_errors=True)
# --- end i18-imports

try:  # after the cache folder is set
    from planar_ctrl.arm.model import ArmModel
except ModuleNotFoundError as err:  # not installed: pytest_configure (below) says so
    if err.name != "planar_ctrl":
        raise

ROOT = Path(__file__).resolve().parents[1]
URDF_DIR = ROOT / "urdf"
DATA = Path(__file__).resolve().parent / "data"
PAPER = ROOT.parent / "shared" / "paper" / "impedance-fuzzy-nn-3dof.txt"


@pytest.fixture(scope="session")
def arm() -> ArmModel:
    """The bundled paper arm (point masses) with the 0.1 kg payload."""
    return ArmModel.from_urdf(URDF_DIR / "planar_3dof.urdf")


@pytest.fixture(scope="session")
def rods_arm() -> ArmModel:
    """The slender-rod reading of the paper arm."""
    return ArmModel.from_urdf(URDF_DIR / "planar_3dof_rods.urdf")


@pytest.fixture(scope="session")
def other_arm() -> ArmModel:
    """A user URDF with other lengths, joint yaws, a link along y and a base offset."""
    return ArmModel.from_urdf(DATA / "planar_3r_other.urdf", tip_frame="ee")


@pytest.fixture(scope="session")
def paper_text() -> str:
    """The paper's text, from ../shared beside the checkout (skips where absent)."""
    if not PAPER.is_file():
        pytest.skip(f"the paper text is not at {PAPER} (../shared is beside the checkout in CI)")
    return PAPER.read_text()


# ----------------------------------------------------------------------------------------
# Suite speed and set-up (i18-tests): the install check, children that import this
# checkout, shared expensive results, the `slow` budget.  Kept together, below the
# fixtures above.
# ----------------------------------------------------------------------------------------
import importlib  # noqa: E402
import os  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from collections.abc import Iterator  # noqa: E402

#: A test not marked ``slow`` that takes longer than this (call phase, seconds, on an
#: idle machine) gets a warning: mark it, or make it quicker (PLANAR_CTRL_SLOW_BUDGET
#: overrides; 0 turns it off).  Where the cores are shared (pytest-xdist's workers, other
#: jobs: the load average) the budget grows in proportion.
SLOW_BUDGET = float(os.environ.get("PLANAR_CTRL_SLOW_BUDGET", "3"))


def _budget() -> float:
    workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    try:
        load = os.getloadavg()[0] / (os.cpu_count() or 1)
    except OSError:  # no load average here
        load = 1.0
    return SLOW_BUDGET * max(1.0, workers, load)


def pytest_configure(config: pytest.Config) -> None:
    """Stop at once, in one line, where planar-ctrl is not installed (the README's step 1)."""
    try:
        importlib.import_module("planar_ctrl")
    except ModuleNotFoundError as err:
        if err.name != "planar_ctrl":
            raise
        pytest.exit("planar-ctrl is not installed in this Python: run the README's first "
                    "command (python3 -m pip install .) before the tests", returncode=4)
    # Children (python -m planar_ctrl, sims/*.py, the console script) started from any
    # folder import the planar_ctrl under test: a relative PYTHONPATH entry (as in
    # PYTHONPATH=src) would otherwise be lost, or worse find another checkout's.
    entries = os.environ.get("PYTHONPATH", "").split(os.pathsep)
    if any(entries):
        os.environ["PYTHONPATH"] = os.pathsep.join(os.path.abspath(e) for e in entries if e)


@pytest.fixture(scope="session")
def scheduler() -> Iterator[str]:
    """A 2-worker local Dask cluster shared by the session's sweeps that do not test the
    cluster itself (each LocalCluster costs its workers' start-up: seconds)."""
    from planar_ctrl.sweep import local_cluster

    with local_cluster(2) as cluster:
        yield cluster.scheduler_address


@pytest.fixture(scope="session")
def quick_wall(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 3 s wall run of pd-gravity that presses on the wall (1.5 s approach, 1.5 s up it),
    recorded once for the session: the replay tests and the browser's read it, never
    write beside it."""
    from planar_ctrl.runs.run import RunSpec, run

    path = tmp_path_factory.mktemp("quick-wall") / "wall.h5"
    run(RunSpec(scenario="wall", controller="pd-gravity", duration=3.0,
                overrides={"scenario.t_approach": 1.5, "scenario.t_wall": 1.5}), out=path)
    return path


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_call(item: pytest.Item) -> Iterator[None]:
    """Warn when a test not marked ``slow`` runs longer than SLOW_BUDGET seconds."""
    show = warnings.showwarning
    start = time.perf_counter()
    yield
    seconds = time.perf_counter() - start
    # planar_ctrl.cli.main replaces showwarning (one line per warning, for the terminal):
    # pytest's own is put back, so that this warning, and later ones, reach pytest.
    warnings.showwarning = show
    budget = _budget()
    if budget and seconds > budget and item.get_closest_marker("slow") is None:
        item.warn(pytest.PytestWarning(
            f"took {seconds:.1f} s (> {budget:.1f} s) without @pytest.mark.slow: mark it, "
            "or make it quicker"))
