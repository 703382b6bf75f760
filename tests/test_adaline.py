"""Tests of planar_ctrl.nn.adaline: LMS (eq. 12-14) and the tapped delay line."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from planar_ctrl.errors import ConfigError, LearningDivergedError, PlanarCtrlWarning
from planar_ctrl.nn import Adaline, TappedDelayLine, lms_step_bound


def _problem(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    W = rng.normal(size=(3, 6))
    b = rng.normal(size=3)
    P = rng.normal(size=(4000, 6))
    return W, b, P, P @ W.T + b


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_lms_converges_on_a_linear_target(seed: int) -> None:
    """Below the stability bound LMS recovers the weights and biases of a linear map."""
    W, b, P, T = _problem(seed)
    net = Adaline(6, 3, 0.1 * lms_step_bound(P))
    for p, t in zip(P, T, strict=True):
        net.train(p, t)
    assert_allclose(net.W, W, atol=1e-6)
    assert_allclose(net.b, b, atol=1e-6)


def test_lms_divergence_above_the_bound_is_detected() -> None:
    """Well above 1/lambda_max the weights blow up and LearningDivergedError is raised."""
    _, _, P, T = _problem(3)
    net = Adaline(6, 3, 3.0 * lms_step_bound(P))
    with pytest.raises(LearningDivergedError, match="LMS diverged"):
        for p, t in zip(P, T, strict=True):
            net.train(p, t)


def test_rate_check_warns_and_states_the_bound() -> None:
    """check_rate warns with the bound when alpha is too large for the inputs."""
    net = Adaline(30, 3, 0.5)
    with pytest.warns(PlanarCtrlWarning, match=r"stability bound 0\.0322"):
        bound = net.check_rate(np.ones(30))
    assert_allclose(bound, 1 / 31, rtol=1e-9)


def test_update_is_eq_13_14() -> None:
    """One update adds 2 alpha E P^T to W and 2 alpha E to b."""
    net = Adaline(2, 2, 0.25, bias0=1.0)
    net.update(np.array([1.0, 2.0]), np.array([1.0, -1.0]))
    assert_allclose(net.W, [[0.5, 1.0], [-0.5, -1.0]])
    assert_allclose(net.b, [1.5, 0.5])


@pytest.mark.parametrize(("kwargs", "key"), [({"alpha": 0.0}, "alpha"),
                                             ({"alpha": float("nan")}, "alpha"),
                                             ({"n_inputs": 0}, "n_inputs")])
def test_bad_parameters_are_rejected(kwargs: dict[str, float], key: str) -> None:
    """Non-positive sizes or rates raise ConfigError naming the parameter."""
    args = {"n_inputs": 3, "n_outputs": 1, "alpha": 0.1, **kwargs}
    with pytest.raises(ConfigError, match=key):
        Adaline(**args)  # type: ignore[arg-type]


def test_tapped_delay_line_gives_r_30_for_the_paper() -> None:
    """6 signals with 4 delays make R = 30 inputs, newest first."""
    line = TappedDelayLine(6, 4)
    assert line.size == 30
    line.fill(np.zeros(6))
    for k in range(1, 4):
        P = line.push(np.full(6, float(k)))
    assert_allclose(P[:6], 3.0)
    assert_allclose(P[6:12], 2.0)
    assert_allclose(P[24:], 0.0)
