"""What the compiled loop is given: the Python objects' numbers as dicts of arrays.

Nothing is re-derived here: the plant is the validated ``pinocchio.Model``'s
joint placements, inertias, armature, gravity and tip frame; the fuzzy systems
are the engine's own compiled cell tables; the controllers' parameters are
read from the instances after ``reset`` (so broadcast gains and initial
weights are the ones the Python path would use).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..controllers.base import Controller
from ..controllers.fuzzy_pid import FuzzyPID
from ..controllers.nn_pid import NNPID
from ..controllers.proposed import Proposed
from ..environments.base import Environment
from ..environments.circle import Bore
from ..environments.free import FreeSpace
from ..environments.wall import Wall
from ..errors import ControllerError
from ..fuzzy import FuzzySystem
from ..model import ArmModel

__all__ = [
    "controller_parts",
    "controller_spec",
    "env_spec",
    "fuzzy_spec",
    "plant_spec",
    "unsupported_reason",
]

#: Controllers the compiled loop runs (exact classes: a subclass may override compute).
NATIVE_CONTROLLERS: tuple[type[Controller], ...] = (Proposed, NNPID, FuzzyPID)
#: Environments it models (exact classes).
NATIVE_ENVIRONMENTS: tuple[type[Environment], ...] = (Wall, Bore, FreeSpace)
_MAX_CELL_TERMS = 16  # fixed buffer of the compiled centroid


def controller_parts(controller: Controller) -> tuple[NNPID | None, FuzzyPID | None]:
    """The NN-PID and fuzzy-PID parts of a natively supported controller."""
    if isinstance(controller, Proposed):
        nn, fz = controller.parts
        if isinstance(nn, NNPID) and isinstance(fz, FuzzyPID):
            return nn, fz
        return None, None
    if isinstance(controller, NNPID):
        return controller, None
    if isinstance(controller, FuzzyPID):
        return None, controller
    return None, None


def unsupported_reason(arm: ArmModel, controller: Controller, env: Environment) -> str | None:
    """Why the compiled loop cannot run this combination, or ``None`` if it can."""
    if type(controller) not in NATIVE_CONTROLLERS:
        names = sorted(c.name for c in NATIVE_CONTROLLERS)
        return f"controller {controller.name!r} ({type(controller).__name__}) is not one of {names}"
    parts = [type(p) for p in getattr(controller, "parts", ())]
    if isinstance(controller, Proposed) and parts != [NNPID, FuzzyPID]:
        return "proposed: its parts are not the plain NNPID and FuzzyPID"
    if type(env) not in NATIVE_ENVIRONMENTS:
        names = sorted(e.name for e in NATIVE_ENVIRONMENTS)
        return f"environment {type(env).__name__} is not one of {names}"
    model = arm.model
    kinds = [model.joints[i].shortname() for i in range(1, model.njoints)]
    if any(k != "JointModelRZ" for k in kinds) or model.nq != model.nv:
        return f"joints {kinds}: the compiled plant models revolute joints about z only"
    return None


def plant_spec(arm: ArmModel) -> dict[str, Any]:
    """The Pinocchio model's numbers: joints, inertias, armature, gravity, tip frame."""
    model = arm.model
    nj = model.njoints
    tip = model.frames[arm.tip_id]
    return {
        "parents": np.array(list(model.parents), dtype=np.int32),  # (njoints,)
        "placements": np.array([model.jointPlacements[i].homogeneous for i in range(nj)]),
        "mass": np.array([model.inertias[i].mass for i in range(nj)]),
        "lever": np.array([model.inertias[i].lever for i in range(nj)]),  # (njoints, 3)
        "inertia": np.array([model.inertias[i].inertia for i in range(nj)]),  # (njoints, 3, 3)
        "armature": np.array(model.armature, dtype=float),  # (nv,)
        "gravity": np.array(model.gravity.linear, dtype=float),  # (3,) [m/s^2]
        "tip_parent": int(tip.parentJoint),
        "tip_placement": np.array(tip.placement.homogeneous),
    }


def env_spec(env: Environment) -> dict[str, Any]:
    """Kind code and parameters of a wall, bore or free space."""
    spec = {"kind": 0, "k_e": 0.0, "x_e": 0.0, "cx": 0.0, "cy": 0.0, "radius": 0.0}
    if isinstance(env, Wall):
        spec.update(kind=1, k_e=env.config.k_e, x_e=env.config.x_e)
    elif isinstance(env, Bore):
        c = env.config
        spec.update(kind=2, k_e=c.k_e, cx=c.center_x, cy=c.center_y, radius=c.radius)
    return spec


def fuzzy_spec(system: FuzzySystem) -> dict[str, Any] | None:
    """The engine's compiled cell tables, flattened; ``None`` without a two-input hot path."""
    hot = system._c.hot
    if hot is None:
        return None
    lo0, hi0, bp0, lo1, hi1, bp1, nseg1, cells, c0 = hot
    if nseg1 != len(bp1) + 1 or len(cells) != (len(bp0) + 1) * nseg1:
        return None
    fire: list[tuple[float, float, float, float]] = []
    slot: list[int] = []
    geom: list[tuple[float, ...]] = []
    pw: list[float] = []
    pm: list[float] = []
    pi: list[int] = []
    pj: list[int] = []
    fire_off, geom_off, pair_off = [0], [0], [0]
    for cell_fire, cell_geom, cell_pairs, ncand in cells:
        if ncand > _MAX_CELL_TERMS or ncand != len(cell_geom):
            return None
        for oi, wi, oj, wj, k in cell_fire:
            fire.append((oi, wi, oj, wj))
            slot.append(k)
        geom.extend(cell_geom)
        for i, j, w, m0 in cell_pairs:
            pi.append(i)
            pj.append(j)
            pw.append(w)
            pm.append(m0)
        fire_off.append(len(slot))
        geom_off.append(len(geom))
        pair_off.append(len(pw))

    def ints(x: list[int]) -> np.ndarray:
        return np.array(x, dtype=np.int32)

    return {
        "lo0": lo0, "hi0": hi0, "lo1": lo1, "hi1": hi1, "c0": c0, "nseg1": nseg1,
        "bp0": np.array(bp0, dtype=float), "bp1": np.array(bp1, dtype=float),
        "fire": np.array(fire, dtype=float).reshape(-1, 4), "fire_slot": ints(slot),
        "geom": np.array(geom, dtype=float).reshape(-1, 5),
        "pair_w": np.array(pw, dtype=float), "pair_m0": np.array(pm, dtype=float),
        "pair_i": ints(pi), "pair_j": ints(pj),
        "fire_off": ints(fire_off), "geom_off": ints(geom_off), "pair_off": ints(pair_off),
    }


def _nn_spec(nn: NNPID) -> dict[str, Any]:
    c = nn.config
    return {
        "kp": np.array(nn._kp), "ki": np.array(nn._ki), "kd": np.array(nn._kd),
        "omin": np.array(nn._omin), "omax": np.array(nn._omax),
        "alpha": nn.net.alpha, "scale": nn._scale, "norm": nn._norm, "e_scale": c.e_scale,
        "leak": c.leak, "integral_limit": c.integral_limit, "max_norm": nn.net.max_norm,
        "delays": c.delays, "with_error": c.inputs == "desired_actual_error",
        "gradient": c.learning == "gradient", "learn": c.learn,
        "W": nn.net.W.copy(), "b": nn.net.b.copy(),
    }


def _fuzzy_pid_spec(fz: FuzzyPID) -> dict[str, Any]:
    c = fz.config
    t1, t2 = fuzzy_spec(fz._fis1), fuzzy_spec(fz._fis2)
    if t1 is None or t2 is None:  # Tables 1-2 always compile to cells; a subclass may not
        raise ControllerError(f"{fz.name}: its fuzzy systems have no two-input cell tables, "
                              "so the compiled loop cannot run it (use backend='python')")
    return {
        "gain": np.array(fz._gain, dtype=float), "k_err": c.k_err, "k_derr": c.k_derr,
        "lim": fz._lim, "alpha": c.alpha, "beta": c.beta, "g_min": c.g_min,
        "integral_limit": c.integral_limit, "rate_filter": c.rate_filter,
        "pid_type": c.structure == "pid-type", "feedforward": c.feedforward,
        "table1": t1, "table2": t2,
    }


def controller_spec(controller: Controller) -> dict[str, Any]:
    """``{"nn": ..., "fuzzy": ...}`` for a controller that has been ``reset``."""
    nn, fz = controller_parts(controller)
    spec: dict[str, Any] = {}
    if nn is not None:
        spec["nn"] = _nn_spec(nn)
    if fz is not None:
        spec["fuzzy"] = _fuzzy_pid_spec(fz)
    return spec
