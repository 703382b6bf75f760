"""Results out: what a simulation produced (its inputs: planar_ctrl.task.reference)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..task.reference import Reference

__all__ = ["SimResult", "build_result"]


@dataclass
class SimResult:
    """What a run produced; row k is the state at the start of step k.

    Attributes:
        reference: The references of the rows that ran.
        t, q, v, tau, tau_ext, x, xd, force, f_n: Logged signals; ``tau`` is the
            torque held over step k, ``tau_ext = J^T f`` at the start of step k.
        signals: Controller signals by name, each (N, ...).
        status: ``"completed"`` or the message of the error that stopped the run.
        wall_seconds: Wall-clock time of the stepping loop [s].
        backend: Which plant ran: ``"python"`` or ``"native"``.
        controller_path: How the controller ran: ``"kernel"`` (its compiled twin,
            inside the compiled plant) or ``"python"`` (its ``compute``, once per step).
    """

    reference: Reference
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    tau_ext: np.ndarray
    x: np.ndarray
    xd: np.ndarray
    force: np.ndarray
    f_n: np.ndarray
    signals: dict[str, np.ndarray] = field(default_factory=dict)
    status: str = "completed"
    wall_seconds: float = 0.0
    backend: str = "python"
    controller_path: str = "python"

    @property
    def samples(self) -> int:
        """Number of logged rows: t = 0, dt, ..., both ends included."""
        return int(self.t.shape[0])

    @property
    def steps(self) -> int:
        """Number of steps the rows span, ``samples - 1`` (a run of T [s] at dt has
        T / dt steps and T / dt + 1 samples)."""
        return max(self.samples - 1, 0)

    @property
    def rtf(self) -> float:
        """Real-time factor: simulated seconds (``steps * dt``) per wall-clock second of
        the loop."""
        sim = float(self.t[-1] - self.t[0]) if self.samples > 1 else 0.0
        return sim / self.wall_seconds if self.wall_seconds > 0 else float("inf")


def build_result(ref: Reference, q: np.ndarray, v: np.ndarray, tau: np.ndarray, ext: np.ndarray,
                 x: np.ndarray, xd: np.ndarray, f: np.ndarray, fn: np.ndarray,
                 sig: dict[str, np.ndarray], n: int, status: str, wall: float, *,
                 backend: str = "python", controller_path: str = "python") -> SimResult:
    """A :class:`SimResult` of the first ``n`` logged rows."""
    return SimResult(reference=ref.truncated(n), t=ref.t[:n].copy(), q=q[:n], v=v[:n],
                     tau=tau[:n], tau_ext=ext[:n], x=x[:n], xd=xd[:n], force=f[:n], f_n=fn[:n],
                     signals={key: arr[:n] for key, arr in sig.items()}, status=status,
                     wall_seconds=wall, backend=backend,
                     controller_path=controller_path)
