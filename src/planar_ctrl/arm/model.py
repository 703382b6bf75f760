"""The arm model: a planar serial URDF loaded into Pinocchio.

Everything dynamic or kinematic here comes from Pinocchio (RNEA, ABA, CRBA,
frame Jacobians); nothing is re-derived by hand.  The paper's hand-derived
formulas live in :mod:`planar_ctrl.arm.kinematics` to be *checked against* this.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import ConfigError, URDFError
from .model_check import checked_model
from .plane import Plane, planarize
from .rules import AUTO_FRAME, AUTO_TIP, add_auto_tip, check_tip_axis, default_gravity
from .urdf_file import BUNDLED_URDFS, MAX_URDF_BYTES, bundled_urdf_path, read_urdf

__all__ = ["AUTO_TIP", "BUNDLED_URDFS", "MAX_URDF_BYTES", "ArmModel", "LinkGeometry",
           "bundled_urdf_path", "read_urdf"]


@dataclass(frozen=True)
class LinkGeometry:
    """Planar geometry of the chain read from the model, for geometric IK.

    Attributes:
        lengths: Length of each link, joint axis to next joint axis (last: to the tip) [m].
        link_angles: Direction of each link in its joint frame, delta_i [rad].
        joint_yaws: Yaw of each joint's placement in its parent frame, rho_i [rad].
        tip_yaw: Yaw of the tip frame in the last joint frame [rad].
        base: Position (x, y) of the first joint axis in the world [m].
        closed_form: True if every joint turns counterclockwise in the plane, so the
            paper's closed-form IK applies (given 2 or 3 joints).
    """

    lengths: tuple[float, ...]
    link_angles: tuple[float, ...]
    joint_yaws: tuple[float, ...]
    tip_yaw: float
    base: tuple[float, float]
    closed_form: bool = True


def _yaw(rotation: np.ndarray) -> float:
    return math.atan2(float(rotation[1, 0]), float(rotation[0, 0]))


def _checked_gravity(payload: float, gravity: Sequence[float] | None) -> np.ndarray | None:
    """``gravity`` as an array (``None``: chosen by rule later), once both arguments are sound."""
    if not (isinstance(payload, (int, float)) and math.isfinite(payload) and payload >= 0):
        raise ConfigError("payload", payload, "a finite mass >= 0 [kg]")
    g = None if gravity is None else np.asarray(gravity, dtype=float)
    if g is not None and (g.shape != (3,) or not np.all(np.isfinite(g))):
        raise ConfigError("gravity", gravity, "three finite numbers [m/s^2]")
    return g


def _urdf_and_source(path: str | Path | None, urdf_text: str | None) -> tuple[str, str]:
    """The URDF text (read from ``path``, or the bundled arm, unless given) and its name."""
    if urdf_text is None:
        file = bundled_urdf_path() if path is None else Path(path)
        return read_urdf(file), str(file)
    return urdf_text, str(path) if path is not None else "<string>"


def _add_tip_and_payload(model: pin.Model, tip_frame: str, payload: float, source: str) -> None:
    """Add the automatic tip frame (or check the named one) and the payload at the tip."""
    if tip_frame == AUTO_TIP:
        add_auto_tip(model, source)
    elif not model.existFrame(tip_frame):
        raise URDFError(source, f"Pinocchio has no frame {tip_frame!r}", element=tip_frame)
    elif model.frames[model.getFrameId(tip_frame)].parentJoint == model.njoints - 1:
        check_tip_axis(model, tip_frame, source)  # (elsewhere: _read_geometry says why not)
    tip_name = AUTO_FRAME if tip_frame == AUTO_TIP else tip_frame
    if payload > 0.0:
        frame = model.frames[model.getFrameId(tip_name)]
        point = pin.Inertia(float(payload), np.zeros(3), np.zeros((3, 3)))
        model.appendBodyToJoint(frame.parentJoint, point, frame.placement)
    _check_moves_mass(model, source)


def _check_moves_mass(model: pin.Model, source: str) -> None:
    """Refuse a chain with a joint that moves no mass or inertia (its links and the payload
    beyond it all massless): its row of M(q) is zero, so it has no dynamics to simulate.

    Only an exact zero: a merely small entry (1e-15 kg beside 1e300 kg) is the user's arm,
    and its run says what it does."""
    M = pin.crba(model, model.createData(), pin.neutral(model))  # (nv, nv) [kg m^2]
    idle = [model.names[j + 1] for j in range(model.nv) if not M[j, j] > 0.0]
    if idle:
        raise URDFError(source, f"joint(s) {', '.join(map(repr, idle))} move no mass: every "
                        "joint needs a link with an <inertial> (mass and inertia) beyond it, "
                        "or a payload at the tip (--payload > 0)")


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
        gravity: Gravity vector in the world [m/s^2], shape (3,) (``model.gravity`` holds
            it in plane coordinates).
        geometry: Planar chain geometry read from the model.
        plane: Where the arm's plane of motion lies in the world; ``model`` is
            expressed in its coordinates (:mod:`planar_ctrl.arm.plane`).
    """

    def __init__(
        self,
        model: pin.Model,
        *,
        tip_frame: str,
        urdf_text: str,
        source: str,
        payload: float,
        plane: Plane | None = None,
    ) -> None:
        self.model = model
        self.plane = plane if plane is not None else Plane(np.eye(3))
        self.data = model.createData()
        self.tip_frame = tip_frame
        self.tip_id = model.getFrameId(AUTO_FRAME if tip_frame == AUTO_TIP else tip_frame)
        self.urdf_text = urdf_text
        self.source = source
        self.payload = payload
        # In the world, as from_urdf takes it (the model holds it in plane coordinates).
        self.gravity = self.plane.rotation @ np.array(model.gravity.linear, dtype=float)  # (3,)
        self.geometry = self._read_geometry()
        self._ref = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    @classmethod
    def from_urdf(
        cls,
        path: str | Path | None = None,
        *,
        tip_frame: str = "tip",
        gravity: Sequence[float] | None = None,
        payload: float = 0.1,
        urdf_text: str | None = None,
    ) -> ArmModel:
        """Load and validate a planar serial URDF.

        The joints may turn about any common axis: the model is expressed in the
        arm's plane coordinates (:func:`planar_ctrl.arm.plane.planarize`).

        Args:
            path: URDF file; ``None`` loads the bundled paper arm.
            tip_frame: Link or joint name of the end effector frame, or ``"auto"``:
                the first of ``tip``, ``ee``, ``end_effector``, ``tool0``, ``tcp``
                that exists, else the last link's frame, moved (when it lies on the
                last joint's axis, where it could not be steered) to the link's far
                end, read as twice its centre of mass in the plane (the end of a
                uniform link).
            gravity: World gravity [m/s^2]; ``None`` picks it by rule: (0, -9.81, 0) for
                an arm whose joints turn about world z (drawn in the x-y plane, as the
                paper's vertical plane and the bundled arm are), else (0, 0, -9.81),
                the URDF's usual z-up world.
            payload: Point mass added at the tip frame at load time [kg], >= 0.
            urdf_text: URDF XML given directly instead of ``path`` (e.g. from a recording).

        Raises:
            URDFError: The file is missing, malformed, or not a planar serial arm.
            ConfigError: ``payload`` or ``gravity`` is invalid.
        """
        g = _checked_gravity(payload, gravity)
        urdf_text, source = _urdf_and_source(path, urdf_text)
        # Validated and checked against a second parse, or found so by an earlier process
        # (model_check.checked_model: the validation cache).
        _, model = checked_model(urdf_text, source,
                                 tip_frame=None if tip_frame == AUTO_TIP else tip_frame)
        model.gravity.linear = default_gravity(model) if g is None else g
        model, plane = planarize(model, source)
        _add_tip_and_payload(model, tip_frame, payload, source)
        return cls(model, tip_frame=tip_frame, urdf_text=urdf_text, source=source,
                   payload=float(payload), plane=plane)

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
        # Frames whose z is not the plane normal turn clockwise (or tilt): no closed form.
        frames = [*placements, tip.placement]
        upright = all(abs(float(p.rotation[2, 2]) - 1.0) < 1e-9 for p in frames)
        return LinkGeometry(lengths, angles, yaws, _yaw(tip.placement.rotation),
                            (float(base[0]), float(base[1])), upright)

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
