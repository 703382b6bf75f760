"""Tests of planar_ctrl.task.environments: the wall (eq. 10, 11, 15), the bore, free space."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from planar_ctrl.errors import ConfigError
from planar_ctrl.task.environments import Bore, BoreConfig, FreeSpace, Wall, WallConfig


@pytest.mark.parametrize(("x", "expected"), [(1.93, 0.0), (1.94, 0.0), (1.95, 10.0),
                                             (1.96, 20.0)])
def test_wall_force_is_a_one_sided_spring_pushing_back(x: float, expected: float) -> None:
    """f = k_e (x - x_e) for x > x_e, acting on the tip along -x."""
    fx, fy, fn = Wall().force(x, 0.3)
    assert_allclose([fx, fy, fn], [-expected, 0.0, expected], atol=1e-9)


@pytest.mark.parametrize(("clip", "expected"), [(True, [0.0, 10.0]), (False, [-440.0, 10.0])])
def test_desired_force_eq10_and_clipping(clip: bool, expected: list[float]) -> None:
    """F^d = k_e (x^d - x_e), clipped at zero unless clip_desired is off."""
    wall = Wall(WallConfig(clip_desired=clip))
    xr = np.array([[1.5, 0.3, 0.0], [1.95, 0.05, 0.0]])
    assert_allclose(wall.desired_force(xr), expected, atol=1e-9)


@pytest.mark.parametrize("kwargs", [{"k_e": -1.0}, {"k_e": 0.0}, {"x_e": float("nan")}])
def test_bad_wall_parameters_are_rejected(kwargs: dict[str, float]) -> None:
    """Non-positive stiffness or a non-finite position raise ConfigError naming env.*."""
    with pytest.raises(ConfigError, match=r"env\."):
        WallConfig(**kwargs)


def test_bore_pushes_radially_inward_and_gives_10_newton_on_the_path() -> None:
    """On the 0.5 m path the bore of radius 0.49 m pushes 10 N towards the centre."""
    bore = Bore()
    for ang in np.linspace(0, 2 * np.pi, 9):
        x, y = 1.5 + 0.5 * np.cos(ang), 0.5 * np.sin(ang)
        fx, fy, fn = bore.force(x, y)
        assert_allclose(fn, 10.0, atol=1e-9)
        assert_allclose([fx, fy], [-10 * np.cos(ang), -10 * np.sin(ang)], atol=1e-9)
        assert_allclose(bore.normal(x, y), (np.cos(ang), np.sin(ang)), atol=1e-12)
    assert bore.force(1.5, 0.3) == (0.0, 0.0, 0.0)


def test_bore_rejects_bad_radius() -> None:
    """A non-positive bore radius raises ConfigError naming env.radius."""
    with pytest.raises(ConfigError, match=r"env\.radius"):
        BoreConfig(radius=0.0)


def test_desired_force_vector_points_into_the_surface() -> None:
    """The desired force the tip exerts is F^d along the surface normal."""
    bore = Bore()
    xr = np.array([[1.5, 0.5, 0.0]])
    assert_allclose(bore.desired_force_vector(xr), [[0.0, 10.0]], atol=1e-9)


def test_free_space_exerts_nothing() -> None:
    """Free space has no force and no desired force."""
    free = FreeSpace()
    assert free.force(5.0, 5.0) == (0.0, 0.0, 0.0)
    assert_allclose(free.desired_force(np.ones((4, 3))), 0.0)


@pytest.mark.parametrize("env", [Wall(), Bore(BoreConfig()), FreeSpace()],
                         ids=["wall", "bore", "free"])
def test_normals_on_arrays_match_normal_per_point(env) -> None:
    """Each built-in environment's vectorised normals equal its per-point normal."""
    rng = np.random.default_rng(7)
    pts = rng.uniform(-3.0, 3.0, size=(500, 3))
    pts[0, :2] = getattr(env, "_cx", 0.0), getattr(env, "_cy", 0.0)  # the centre itself
    expected = np.array([env.normal(float(x), float(y)) for x, y, _ in pts])
    assert_allclose(env.normals(pts), expected, rtol=0, atol=1e-15)
    assert_allclose(super(type(env), env).normals(pts), expected, rtol=0, atol=0)
