"""The arm model: a planar serial URDF loaded into Pinocchio.

Everything dynamic or kinematic here comes from Pinocchio (RNEA, ABA, CRBA,
frame Jacobians); nothing is re-derived by hand.  The paper's hand-derived
formulas live in :mod:`planar_ctrl.kinematics` to be *checked against* this.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin

from .errors import ConfigError, URDFError
from .urdf_check import validate_urdf

__all__ = ["BUNDLED_URDFS", "ArmModel", "LinkGeometry", "bundled_urdf_path"]

#: Names of the URDFs shipped with the package (``planar_ctrl.urdf``).
BUNDLED_URDFS = ("planar_3dof.urdf", "planar_3dof_rods.urdf")


def bundled_urdf_path(name: str = "planar_3dof.urdf") -> Path:
    """Path of a bundled URDF, resolved through :mod:`importlib.resources`."""
    if name not in BUNDLED_URDFS:
        raise ConfigError("urdf", name, f"one of {list(BUNDLED_URDFS)}")
    try:
        return Path(str(resources.files("planar_ctrl.urdf").joinpath(name)))
    except ModuleNotFoundError:
        # Imported from a source checkout that shadows the installed package:
        # the URDFs sit in the repository's urdf/ folder.
        return Path(__file__).resolve().parents[1] / "urdf" / name


@dataclass(frozen=True)
class LinkGeometry:
    """Planar geometry of the chain read from the model, for geometric IK.

    Attributes:
        lengths: Length of each link, joint axis to next joint axis (last: to the tip) [m].
        link_angles: Direction of each link in its joint frame, delta_i [rad].
        joint_yaws: Yaw of each joint's placement in its parent frame, rho_i [rad].
        tip_yaw: Yaw of the tip frame in the last joint frame [rad].
        base: Position (x, y) of the first joint axis in the world [m].
    """

    lengths: tuple[float, ...]
    link_angles: tuple[float, ...]
    joint_yaws: tuple[float, ...]
    tip_yaw: float
    base: tuple[float, float]


def _yaw(rotation: np.ndarray) -> float:
    return math.atan2(float(rotation[1, 0]), float(rotation[0, 0]))


class ArmModel:
    """A planar serial arm in Pinocchio, with a tip frame and an optional tip payload.

    Build it with :meth:`from_urdf`.  ``model`` and ``data`` are Pinocchio's own
    objects, exposed for code that needs the full API.

    Attributes:
        model: ``pin.Model`` (payload included).
        data: ``pin.Data`` scratch space (not thread-safe: one ArmModel per thread).
        tip_frame: Name of the tip frame.
        tip_id: Its Pinocchio frame index.
        urdf_text: The URDF text loaded.
        source: Path of the URDF (or ``"<string>"``).
        payload: Point mass added at the tip frame [kg].
        gravity: Gravity vector in the world [m/s^2], shape (3,).
        geometry: Planar chain geometry read from the model.
    """

    def __init__(
        self,
        model: pin.Model,
        *,
        tip_frame: str,
        urdf_text: str,
        source: str,
        payload: float,
    ) -> None:
        self.model = model
        self.data = model.createData()
        self.tip_frame = tip_frame
        self.tip_id = model.getFrameId(tip_frame)
        self.urdf_text = urdf_text
        self.source = source
        self.payload = payload
        self.gravity = np.array(model.gravity.linear, dtype=float)  # (3,)
        self.geometry = self._read_geometry()
        self._ref = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    @classmethod
    def from_urdf(
        cls,
        path: str | Path | None = None,
        *,
        tip_frame: str = "tip",
        gravity: Sequence[float] = (0.0, -9.81, 0.0),
        payload: float = 0.1,
        urdf_text: str | None = None,
    ) -> ArmModel:
        """Load and validate a planar serial URDF.

        Args:
            path: URDF file; ``None`` loads the bundled paper arm.
            tip_frame: Link or joint name of the end effector frame.
            gravity: World gravity [m/s^2]; the paper's vertical plane is (0, -9.81, 0).
            payload: Point mass added at the tip frame at load time [kg], >= 0.
            urdf_text: URDF XML given directly instead of ``path`` (e.g. from a recording).

        Raises:
            URDFError: The file is missing, malformed, or not a planar serial arm.
            ConfigError: ``payload`` or ``gravity`` is invalid.
        """
        if not (isinstance(payload, (int, float)) and math.isfinite(payload) and payload >= 0):
            raise ConfigError("payload", payload, "a finite mass >= 0 [kg]")
        g = np.asarray(gravity, dtype=float)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise ConfigError("gravity", gravity, "three finite numbers [m/s^2]")
        if urdf_text is None:
            file = bundled_urdf_path() if path is None else Path(path)
            source = str(file)
            try:
                urdf_text = file.read_text()
            except OSError as err:
                raise URDFError(source, f"cannot be read: {err.strerror or err}") from err
        else:
            source = str(path) if path is not None else "<string>"
        validate_urdf(urdf_text, source, tip_frame=tip_frame)
        try:
            model = pin.buildModelFromXML(urdf_text)
        except Exception as err:  # Pinocchio raises plain RuntimeError / ValueError
            raise URDFError(source, f"Pinocchio could not load it: {err}") from err
        if not model.existFrame(tip_frame):
            raise URDFError(source, f"Pinocchio has no frame {tip_frame!r}", element=tip_frame)
        model.gravity.linear = g
        if payload > 0.0:
            frame = model.frames[model.getFrameId(tip_frame)]
            point = pin.Inertia(float(payload), np.zeros(3), np.zeros((3, 3)))
            model.appendBodyToJoint(frame.parentJoint, point, frame.placement)
        return cls(model, tip_frame=tip_frame, urdf_text=urdf_text, source=source,
                   payload=float(payload))

    # ------------------------------------------------------------------ sizes
    @property
    def nq(self) -> int:
        """Number of configuration variables."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Number of velocity variables (= joints)."""
        return int(self.model.nv)

    def _read_geometry(self) -> LinkGeometry:
        m = self.model
        if m.nq != m.nv:
            raise URDFError(self.source, "continuous joints (nq != nv) are not supported")
        placements = [m.jointPlacements[i] for i in range(1, m.njoints)]
        tip = m.frames[self.tip_id]
        if tip.parentJoint != m.njoints - 1:
            raise URDFError(self.source, "the tip frame must hang on the last joint",
                            element=self.tip_frame)
        nxt = [*placements[1:], tip.placement]
        lengths = tuple(float(np.hypot(p.translation[0], p.translation[1])) for p in nxt)
        angles = tuple(math.atan2(p.translation[1], p.translation[0]) for p in nxt)
        yaws = tuple(_yaw(p.rotation) for p in placements)
        base = placements[0].translation
        return LinkGeometry(lengths, angles, yaws, _yaw(tip.placement.rotation),
                            (float(base[0]), float(base[1])))

    # ------------------------------------------------------------ kinematics
    def tip_pose(self, q: np.ndarray) -> np.ndarray:
        """Tip pose ``(x [m], y [m], phi [rad])`` in the world, shape (3,)."""
        pin.framesForwardKinematics(self.model, self.data, q)
        oMf = self.data.oMf[self.tip_id]
        return np.array([oMf.translation[0], oMf.translation[1], _yaw(oMf.rotation)])

    def tip_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Planar tip Jacobian, rows ``(vx, vy, wz)``, shape (3, nv).

        Taken from Pinocchio in ``LOCAL_WORLD_ALIGNED``: the linear rows are the
        velocity of the tip *point* expressed in world axes, which is what the
        paper's Cartesian trajectory and wall force are written in.  ``WORLD``
        would give the spatial velocity of the point at the world origin (wrong
        linear part), ``LOCAL`` the tip velocity in the rotating tip axes.
        """
        J6 = pin.computeFrameJacobian(self.model, self.data, q, self.tip_id, self._ref)
        return J6[(0, 1, 5), :]

    def tip_kinematics(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                                     np.ndarray]:
        """Tip pose (3,), planar Jacobian (3, nv) and tip velocity (3,) in one pass."""
        J = self.tip_jacobian(q)  # computeFrameJacobian also updates oMf[tip]
        oMf = self.data.oMf[self.tip_id]
        pose = np.array([oMf.translation[0], oMf.translation[1], _yaw(oMf.rotation)])
        return pose, J, J @ v

    # --------------------------------------------------------------- dynamics
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia M(q) [kg m^2], symmetric, shape (nv, nv)."""
        M = pin.crba(self.model, self.data, q)
        return np.triu(M) + np.triu(M, 1).T  # CRBA fills the upper triangle only

    def nonlinear_effects(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Coriolis, centrifugal and gravity torques h(q, v) [N m], shape (nv,)."""
        return np.array(pin.nonLinearEffects(self.model, self.data, q, v))

    def gravity_torque(self, q: np.ndarray) -> np.ndarray:
        """Gravity torque G(q) [N m], shape (nv,)."""
        return np.array(pin.computeGeneralizedGravity(self.model, self.data, q))

    def external_torque(self, q: np.ndarray, f: np.ndarray) -> np.ndarray:
        """Joint torque ``J(q)^T f`` of a planar force ``f`` = (fx, fy) [N] at the tip, (nv,)."""
        return self.tip_jacobian(q)[:2].T @ f

    def forward_dynamics(
        self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, f_tip: np.ndarray | None = None
    ) -> np.ndarray:
        """Joint accelerations [rad/s^2] from ABA: ``M a + h = tau + J^T f``, shape (nv,).

        ``f_tip`` is the planar force (fx, fy) [N] the environment exerts on the tip.
        """
        if f_tip is not None:
            tau = tau + self.external_torque(q, f_tip)
        return np.array(pin.aba(self.model, self.data, q, v, tau))

    def inverse_dynamics(
        self, q: np.ndarray, v: np.ndarray, a: np.ndarray, f_tip: np.ndarray | None = None
    ) -> np.ndarray:
        """Joint torques [N m] from RNEA that produce ``a`` under tip force ``f_tip``, (nv,)."""
        tau = np.array(pin.rnea(self.model, self.data, q, v, a))
        if f_tip is not None:
            tau = tau - self.external_torque(q, f_tip)
        return tau

    def kinetic_energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """Kinetic energy [J]."""
        return float(pin.computeKineticEnergy(self.model, self.data, q, v))

    def potential_energy(self, q: np.ndarray) -> float:
        """Gravitational potential energy [J] (Pinocchio's convention)."""
        return float(pin.computePotentialEnergy(self.model, self.data, q))

    @property
    def effort_limits(self) -> np.ndarray:
        """Joint torque limits from the URDF [N m], shape (nv,)."""
        return np.array(self.model.effortLimit, dtype=float)

    def __repr__(self) -> str:
        return (f"ArmModel(source={self.source!r}, nv={self.nv}, tip_frame={self.tip_frame!r}, "
                f"payload={self.payload})")
