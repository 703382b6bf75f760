"""Tests of planar_ctrl.task.reference_cache: a sweep point reuses the joint reference."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from planar_ctrl.arm.model import ArmModel
from planar_ctrl.task import reference_cache, trajectory
from planar_ctrl.task.environments import WallConfig
from planar_ctrl.task.reference_cache import (
    MAX_ENTRIES,
    cache_clear,
    cache_get,
    cache_info,
    cache_put,
    kinematics_key,
)
from planar_ctrl.task.scenarios import WallTaskConfig, build_task

URDF = Path(__file__).resolve().parents[1] / "urdf" / "planar_3dof.urdf"
# A short wall task: the cache's behaviour does not depend on the length.
SHORT = WallTaskConfig(t_approach=0.5, t_wall=0.5)


@pytest.fixture(autouse=True)
def empty_cache() -> Iterator[None]:
    """Each test starts from an empty cache and leaves one behind."""
    cache_clear()
    yield
    cache_clear()


@pytest.fixture
def ik_calls(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Counts the batch IK solves of joint_reference (one entry per call)."""
    calls: list[int] = []
    real = trajectory.ik_path

    def counting(*args: Any, **kwargs: Any) -> np.ndarray:
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(trajectory, "ik_path", counting)
    return calls


def test_a_new_environment_reuses_the_reference(arm: ArmModel, ik_calls: list[int]) -> None:
    """A second build_task that changes only k_e solves no IK and shares the arrays."""
    first = build_task("wall", arm, 1e-3, SHORT, WallConfig(k_e=1000.0))
    second = build_task("wall", arm, 1e-3, SHORT, WallConfig(k_e=5000.0))
    assert len(ik_calls) == 1
    assert (cache_info().hits, cache_info().misses) == (1, 1)
    assert second.reference.q is first.reference.q
    assert not np.array_equal(first.reference.f_n, second.reference.f_n)


def test_payload_and_gravity_do_not_change_the_key(arm: ArmModel) -> None:
    """Another load of the arm with another payload and gravity magnitude shares the key;
    another tip frame, or a gravity that turns the arm's plane coordinates, does not."""
    other = ArmModel.from_urdf(URDF, payload=2.0, gravity=(0.0, -3.0, 0.0))
    assert kinematics_key(other) == kinematics_key(arm)
    turned = ArmModel.from_urdf(URDF, gravity=(0.0, 0.0, -9.81))
    assert kinematics_key(turned) != kinematics_key(arm)
    assert kinematics_key(ArmModel.from_urdf(URDF, tip_frame="link3")) != kinematics_key(arm)


@pytest.mark.parametrize("change", [
    {"task": dataclasses.replace(SHORT, stop=(1.95, 0.35, 0.0))},
    {"task": dataclasses.replace(SHORT, elbow="down")},
    {"task": dataclasses.replace(SHORT, diff="jacobian")},
    {"dt": 2e-3},
])
def test_a_changed_path_step_elbow_or_method_solves_again(
        arm: ArmModel, ik_calls: list[int], change: dict[str, Any]) -> None:
    """Changing the path, dt, the elbow or the differentiation method misses the cache."""
    build_task("wall", arm, 1e-3, SHORT)
    build_task("wall", arm, change.get("dt", 1e-3), change.get("task", SHORT))
    assert len(ik_calls) == 2 and cache_info().hits == 0


def test_cached_arrays_are_read_only(arm: ArmModel) -> None:
    """A caller cannot write into the cached reference."""
    task = build_task("wall", arm, 1e-3, SHORT)
    for a in (task.reference.q, task.reference.v, task.reference.a):
        with pytest.raises(ValueError, match="read-only"):
            a[0, 0] = 1.0


def test_cache_off_keeps_nothing(arm: ArmModel) -> None:
    """joint_reference(cache=False) neither reads nor fills the cache, and stays writable."""
    cart = SHORT.path().sample(np.arange(101) * 1e-2)
    ref = trajectory.joint_reference(arm, cart, 1e-2, cache=False)
    assert cache_info().entries == 0 and ref.q.flags.writeable


def test_the_cache_is_bounded() -> None:
    """Past MAX_ENTRIES the least recently used entry goes."""
    for i in range(MAX_ENTRIES + 3):
        cache_put(f"k{i}", [np.full(4, float(i))])
    assert cache_info().entries == MAX_ENTRIES
    assert cache_get("k0") is None
    found = cache_get(f"k{MAX_ENTRIES + 2}")
    assert found is not None and found[0][0] == MAX_ENTRIES + 2


def test_a_reference_larger_than_the_budget_is_not_kept(monkeypatch: pytest.MonkeyPatch) -> None:
    """An entry above MAX_BYTES is returned read-only but not stored."""
    monkeypatch.setattr(reference_cache, "MAX_BYTES", 100)
    kept = cache_put("big", [np.zeros(50)])
    assert not kept[0].flags.writeable and cache_info().entries == 0
