"""Shared fixtures: arms built from the repository's URDFs."""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile
from pathlib import Path

import pytest

# --- i18-imports: the URDF validation cache (planar_ctrl.validation_cache) of a test session
# is a temporary folder of its own, never the user's cache; subprocesses inherit it.
_SESSION_CACHE = os.path.join(tempfile.gettempdir(), f"planar-ctrl-test-cache-{os.getpid()}")
if os.environ.setdefault("PLANAR_CTRL_CACHE_DIR", _SESSION_CACHE) == _SESSION_CACHE:
    atexit.register(shutil.rmtree, _SESSION_CACHE, ignore_errors=True)
# --- end i18-imports

from planar_ctrl.model import ArmModel  # noqa: E402  (after the cache folder is set)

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
