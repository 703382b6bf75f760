"""ADALINE: the adaptive linear network of the paper's section 3.1 (eq. 12-14).

``o = W P + b`` (purelin), trained by the Widrow-Hoff LMS rule
``W <- W + 2 alpha E P^T``, ``b <- b + 2 alpha E``.  A tapped delay line turns
it into the "adaptive filter" the paper describes.  Usable without a robot.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence

import numpy as np

from ..errors import ConfigError, LearningDivergedError, PlanarCtrlWarning

__all__ = ["Adaline", "TappedDelayLine", "lms_step_bound"]


def lms_step_bound(P: np.ndarray) -> float:
    """Largest stable LMS rate for inputs ``P`` (K, R): ``1 / lambda_max(E[p p^T])``.

    The bias is an input fixed at 1, so it is appended.  LMS with
    ``W += 2 alpha E P^T`` converges in the mean for ``0 < alpha < 1/lambda_max``.
    """
    X = np.column_stack([np.atleast_2d(P), np.ones(np.atleast_2d(P).shape[0])])  # (K, R+1)
    lam = float(np.linalg.eigvalsh(X.T @ X / X.shape[0]).max())
    return 1.0 / lam if lam > 0 else math.inf


class Adaline:
    """S linear neurons on R inputs.

    Args:
        n_inputs: R.
        n_outputs: S.
        alpha: LMS learning rate alpha (eq. 13-14), > 0.
        bias0: Initial bias [-]: one number for all neurons, or one per neuron (S,).
        weight0: Initial weight (all entries) [-].
        max_norm: Weight norm above which the network is declared diverged.

    Raises:
        ConfigError: Non-positive sizes, or a non-finite / non-positive ``alpha``.
    """

    def __init__(self, n_inputs: int, n_outputs: int, alpha: float, *,
                 bias0: float | Sequence[float] | np.ndarray = 0.0,
                 weight0: float = 0.0, max_norm: float = 1e6) -> None:
        if not (isinstance(n_inputs, int) and n_inputs >= 1):
            raise ConfigError("adaline.n_inputs", n_inputs, "an integer >= 1")
        if not (isinstance(n_outputs, int) and n_outputs >= 1):
            raise ConfigError("adaline.n_outputs", n_outputs, "an integer >= 1")
        if not (isinstance(alpha, (int, float)) and math.isfinite(alpha) and alpha > 0):
            raise ConfigError("adaline.alpha", alpha, "a finite learning rate > 0")
        self.R, self.S = n_inputs, n_outputs
        self.alpha = float(alpha)
        self.max_norm = float(max_norm)
        b0 = np.asarray(bias0, dtype=float)
        if b0.shape not in ((), (n_outputs,)) or not np.all(np.isfinite(b0)):
            raise ConfigError("adaline.bias0", bias0, f"a finite number or {n_outputs} of them")
        self._bias0 = np.broadcast_to(b0, (n_outputs,)).copy()  # (S,)
        self._weight0 = float(weight0)
        self.updates = 0
        self.reset()

    def reset(self) -> None:
        """Back to the initial weights."""
        self.W = np.full((self.S, self.R), self._weight0)  # (S, R)
        self.b = self._bias0.copy()  # (S,)
        self.updates = 0

    def output(self, P: np.ndarray) -> np.ndarray:
        """Network output o = W P + b (eq. 12), shape (S,)."""
        return self.W @ P + self.b

    def update(self, P: np.ndarray, E: np.ndarray) -> None:
        """One LMS step with error vector ``E`` (S,) at input ``P`` (R,) (eq. 13-14).

        Raises:
            LearningDivergedError: The weights became non-finite or exceeded ``max_norm``.
        """
        gE = (2.0 * self.alpha) * E
        self.W += np.multiply.outer(gE, P)
        self.b += gE
        self.updates += 1
        # The norm is checked every 16 updates: cheap, and a blow-up (which reaches
        # inf/NaN, caught too) is still stopped within a few milliseconds of control.
        if self.updates & 15 and self.updates > 16:
            return
        norm = float(np.abs(self.W).max() + np.abs(self.b).max())
        if not norm < self.max_norm:  # also catches NaN
            raise LearningDivergedError(self.updates, norm,
                                        f"alpha={self.alpha:g}, |P|^2={float(P @ P):.3g}")

    def train(self, P: np.ndarray, target: np.ndarray) -> np.ndarray:
        """Supervised step: E = target - o; returns o before the update, (S,)."""
        o = self.output(P)
        self.update(P, np.asarray(target, dtype=float) - o)
        return o

    def check_rate(self, P: np.ndarray, where: str = "adaline", feedback: float = 1.0) -> float:
        """Warn if ``alpha`` is at or above the stability bound for inputs like ``P``;
        return the bound.

        ``feedback`` is -dE/do, how the training error depends on the output.  LMS
        proper (E = target - o) has 1, and the bound is ``1 / lambda_max(E[p p^T])``,
        ``1 / (|P|^2 + 1)`` for a single input vector (bias included).  A rule
        ``E = ... - k o`` has ``k`` and the bound ``1 / (k lambda_max)``.  An error that
        does not depend on the output (``feedback=0``, e.g. a plant gradient) has no
        such bound: ``inf``, and no warning.
        """
        if not (math.isfinite(feedback) and feedback >= 0):
            raise ConfigError("feedback", feedback, "a finite number >= 0")
        if feedback == 0.0:
            return math.inf
        bound = lms_step_bound(np.atleast_2d(P)) / feedback
        if self.alpha >= bound:
            warnings.warn(f"{where}: alpha={self.alpha:g} is at or above the stability "
                          f"bound {bound:.4g} for inputs of this scale (0 < alpha < "
                          f"1/({feedback:g} lambda_max(E[p p^T]))); learning may diverge",
                          PlanarCtrlWarning, stacklevel=2)
        return bound


class TappedDelayLine:
    """The last ``delays + 1`` samples of ``n_signals`` signals, newest first, flattened.

    ``R = n_signals * (delays + 1)``: the paper's 6 signals (desired and actual
    angle of 3 joints) with 4 delays give R = 30.
    """

    def __init__(self, n_signals: int, delays: int) -> None:
        if not (isinstance(delays, int) and delays >= 0):
            raise ConfigError("delays", delays, "an integer >= 0")
        if not (isinstance(n_signals, int) and n_signals >= 1):
            raise ConfigError("n_signals", n_signals, "an integer >= 1")
        self.n_signals, self.delays = n_signals, delays
        self.buffer = np.zeros((delays + 1, n_signals))  # (taps, signals)

    @property
    def size(self) -> int:
        """R: length of the output vector."""
        return self.buffer.size

    def fill(self, sample: Sequence[float] | np.ndarray) -> np.ndarray:
        """Set every tap to ``sample`` (start at rest, no spurious history); returns P."""
        self.buffer[:] = sample
        return self.buffer.ravel()

    def push(self, sample: Sequence[float] | np.ndarray) -> np.ndarray:
        """Shift in ``sample`` (n_signals,); returns the flattened line P, shape (R,)."""
        buf = self.buffer
        buf[1:] = buf[:-1]
        buf[0] = sample
        return buf.ravel()
