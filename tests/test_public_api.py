"""The package root's public API, and the 0.1 module paths that still import with a warning."""

from __future__ import annotations

import importlib
import subprocess
import sys
import warnings

import pytest

import planar_ctrl
from planar_ctrl import _moved


@pytest.mark.parametrize("name", sorted(set(planar_ctrl.__all__) - {"__version__"}))
def test_every_public_name_resolves(name: str) -> None:
    """Each name in planar_ctrl.__all__ is an attribute (loaded on first use)."""
    value = getattr(planar_ctrl, name)
    assert getattr(value, "__name__", name) == name


def test_unknown_root_attribute_is_an_attribute_error() -> None:
    """A name the root does not export raises AttributeError naming it."""
    with pytest.raises(AttributeError, match="no_such_thing"):
        planar_ctrl.no_such_thing  # noqa: B018


def test_importing_the_root_stays_light() -> None:
    """`import planar_ctrl` loads neither Pinocchio nor h5py nor the controllers."""
    code = ("import sys, planar_ctrl; heavy = [m for m in ('pinocchio', 'h5py', 'dask', "
            "'planar_ctrl.controllers') if m in sys.modules]; print(heavy)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]"


@pytest.mark.parametrize("old", sorted(_moved.MOVED))
def test_old_paths_import_the_new_module_with_a_deprecation_warning(old: str) -> None:
    """planar_ctrl.<0.1 path> is the very module at its new home, and warns once."""
    new = importlib.import_module(f"planar_ctrl.{_moved.MOVED[old]}")
    sys.modules.pop(f"planar_ctrl.{old}", None)
    with pytest.warns(DeprecationWarning, match=f"planar_ctrl.{old} moved to"):
        alias = importlib.import_module(f"planar_ctrl.{old}")
    assert alias is new
    assert new.__spec__ is not None and new.__spec__.name == new.__name__


def test_an_old_path_never_hides_the_public_run_function() -> None:
    """`import planar_ctrl.run` (0.1's module) leaves planar_ctrl.run the function."""
    sys.modules.pop("planar_ctrl.run", None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        importlib.import_module("planar_ctrl.run")
    assert callable(planar_ctrl.run) and planar_ctrl.run.__module__ == "planar_ctrl.runs.run"


def test_old_from_import_of_a_moved_name_still_works() -> None:
    """`from planar_ctrl.model import ArmModel` gives the class planar_ctrl exports."""
    sys.modules.pop("planar_ctrl.model", None)
    with pytest.warns(DeprecationWarning):
        from planar_ctrl.model import ArmModel  # type: ignore[import-not-found]
    assert ArmModel is planar_ctrl.ArmModel
