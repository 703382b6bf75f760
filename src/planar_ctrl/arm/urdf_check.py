"""Validation of a user's URDF before Pinocchio sees it.

Pinocchio and yourdfpy both accept URDFs that make no physical sense for a
planar arm (a negative mass, a joint whose parent link is missing).  This module
parses the text with yourdfpy and rejects, with a :class:`~planar_ctrl.errors.URDFError`
naming the element, everything planar-ctrl cannot simulate honestly.
"""

from __future__ import annotations

import io
import logging
import signal
import sys
import threading
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import URDFError
from .spatial import check_not_spatial

__all__ = ["MAX_JOINTS", "UrdfSummary", "validate_urdf"]

_MOVING_TYPES = {"revolute", "continuous"}
_AXIS_TOL = 1e-9
#: Moving joints planar-ctrl simulates at most: Pinocchio's Data alone takes seconds per
#: model past a few hundred joints, and no planar arm needs that many.
MAX_JOINTS = 64


@dataclass(frozen=True)
class UrdfSummary:
    """What validation learned about a URDF.

    Attributes:
        robot_name: The ``<robot name=...>``.
        moving_joints: Names of the revolute joints, base to tip.
        link_names: Every link name.
        robot: The parse itself (yourdfpy's ``Robot``), which the loaded model is
            checked against (:mod:`planar_ctrl.arm.model_check`); ``None`` in a summary
            read back from :mod:`planar_ctrl.arm.validation_cache` (nothing was parsed).
    """

    robot_name: str
    moving_joints: tuple[str, ...]
    link_names: tuple[str, ...]
    robot: Any = field(default=None, compare=False, repr=False)


def _import_yourdfpy() -> Any:
    """yourdfpy, imported with Ctrl-C held until the import is done.

    It imports trimesh, whose optional imports (scipy, ...) are guarded by
    ``except BaseException``: a Ctrl-C arriving meanwhile would be swallowed and the
    run go on.  During the import the handler only notes the signal; the
    KeyboardInterrupt is raised right after.  Imported here, not at the top: it costs
    ~0.3 s and only loading needs it.
    """
    if "yourdfpy" in sys.modules:
        return sys.modules["yourdfpy"]
    if threading.current_thread() is not threading.main_thread():
        import yourdfpy  # signal handlers belong to the main thread

        return yourdfpy
    noted: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: noted.append(signum))
    try:
        import yourdfpy
    finally:
        signal.signal(signal.SIGINT, previous)
    if noted and previous is signal.default_int_handler:
        raise KeyboardInterrupt
    return yourdfpy


def _parse(text: str, source: str):  # -> yourdfpy.URDF
    yourdfpy = _import_yourdfpy()
    from lxml import etree

    try:
        etree.fromstring(text.encode())
    except etree.XMLSyntaxError as err:
        raise URDFError(source, f"not well-formed XML: {err}") from err
    if "<!ENTITY" in text:
        # lxml would expand them and Pinocchio's parser would not: the two would read
        # two different arms, so entities are refused rather than half-supported.
        raise URDFError(source, "declares XML entities (<!ENTITY>): not supported, since "
                        "Pinocchio's URDF parser does not expand them; write the values out")
    # yourdfpy logs its own fallbacks; the typed error below says what matters.
    logging.getLogger("yourdfpy").setLevel(logging.CRITICAL)
    try:
        return yourdfpy.URDF.load(
            io.BytesIO(text.encode()), build_scene_graph=False, load_meshes=False
        )
    except Exception as err:  # yourdfpy raises bare Exceptions and KeyErrors
        raise URDFError(source, f"yourdfpy could not parse it: {err}") from err


def validate_urdf(text: str, source: str = "<urdf>", tip_frame: str | None = None) -> UrdfSummary:
    """Check that ``text`` describes a serial arm of revolute joints.

    Whether the axes are parallel (the arm planar) is checked on Pinocchio's model
    by :func:`planar_ctrl.arm.plane.planarize`, in world coordinates.

    Args:
        text: URDF XML.
        source: Name used in error messages (usually the path).
        tip_frame: If given, a link or joint with this name must exist.

    Returns:
        A summary of the validated arm.

    Raises:
        URDFError: Malformed XML, a joint naming a missing link, a moving link
            without positive mass or with a non-positive-definite inertia, a
            joint that is neither fixed, revolute nor continuous, a zero or
            non-finite axis, a branching chain, or a missing tip frame.
    """
    robot = _parse(text, source).robot
    links, children = _links_and_children(robot, source)
    _check_no_loop(robot, source)
    root = _root_link(robot, links, source)
    check_not_spatial(robot, root, source)
    joints = {j.name: j for j in robot.joints}
    moving = [joint.name for joint in robot.joints if _is_moving(joint, source)]
    for name in sorted(_moving_links(moving, children, joints)):
        _check_inertial(source, links[name])
    _check_chain(moving, children, joints, source)
    _check_mass(moving, children, joints, links, source)
    if tip_frame is not None and tip_frame not in links and tip_frame not in joints:
        raise URDFError(source, f"has no link or joint named {tip_frame!r} for the tip frame; "
                        f"its frames, closest first: {_closest(tip_frame, [*links, *joints])}; "
                        "or tip_frame='auto' (--tip-frame auto) to pick one by rule",
                        element=tip_frame)
    ordered = _order_chain(root, children, joints)
    return UrdfSummary(robot.name, tuple(j for j in ordered if j in moving), tuple(links), robot)


def _closest(name: str, names: list[str], most: int = 8) -> str:
    """``names`` (links and joints), the closest to ``name`` first, at most ``most`` of them."""
    import difflib

    def score(other: str) -> tuple[float, str]:
        return (-difflib.SequenceMatcher(None, name.lower(), other.lower()).ratio(), other)

    ranked = sorted(dict.fromkeys(names), key=score)
    more = f", ... ({len(ranked) - most} more)" if len(ranked) > most else ""
    return ", ".join(repr(n) for n in ranked[:most]) + more


def _links_and_children(robot: Any, source: str) -> tuple[dict[str, Any], dict[str, list[str]]]:
    """Links by name, and the joints leaving each link; every joint's two links must exist."""
    links = {link.name: link for link in robot.links}
    if not links:
        raise URDFError(source, "has no <link>")
    children: dict[str, list[str]] = {}
    for joint in robot.joints:
        for role, name in (("parent", joint.parent), ("child", joint.child)):
            if name not in links:
                raise URDFError(source, f"{role} link {name!r} does not exist", element=joint.name)
        children.setdefault(joint.parent, []).append(joint.name)
    return links, children


def _check_no_loop(robot: Any, source: str) -> None:
    """Refuse a link that is the child of two joints: it closes a loop."""
    seen_child: dict[str, str] = {}
    for joint in robot.joints:
        if joint.child in seen_child:
            raise URDFError(source, f"link {joint.child!r} is the child of both "
                            f"{seen_child[joint.child]!r} and {joint.name!r}: a closed kinematic "
                            "loop; planar-ctrl needs a serial chain", element=joint.child)
        seen_child[joint.child] = joint.name


def _root_link(robot: Any, links: dict[str, Any], source: str) -> str:
    """The one link that is no joint's child."""
    child_links = {j.child for j in robot.joints}
    roots = [name for name in links if name not in child_links]
    if len(roots) != 1:
        raise URDFError(source, f"needs exactly one root link, found {sorted(roots)}")
    return roots[0]


def _is_moving(joint: Any, source: str) -> bool:
    """False for a fixed joint; True for a revolute one with a real axis and ordered limits."""
    if joint.type == "fixed":
        return False
    if joint.type not in _MOVING_TYPES:
        raise URDFError(
            source,
            f"joint type {joint.type!r} is not supported: allowed 'revolute', "
            "'continuous' or 'fixed'",
            element=joint.name,
        )
    axis = np.asarray(joint.axis if joint.axis is not None else (1.0, 0.0, 0.0), float)
    norm = float(np.linalg.norm(axis))
    if not (np.all(np.isfinite(axis)) and norm > _AXIS_TOL):
        raise URDFError(source, f"axis {axis.tolist()} is not a direction", element=joint.name)
    limit = joint.limit
    lo = getattr(limit, "lower", None) if limit is not None else None
    hi = getattr(limit, "upper", None) if limit is not None else None
    if lo is not None and hi is not None and (not np.isfinite([lo, hi]).all() or lo > hi):
        raise URDFError(source, f"limit lower={lo!r} upper={hi!r}: lower must not exceed "
                        "upper (and both be finite)", element=joint.name)
    return True


def _moving_links(moving: list[str], children: dict[str, list[str]],
                  joints: dict[str, Any]) -> set[str]:
    """Every link downstream of a moving joint (it moves, so its inertia must be physical)."""
    # Walked with a stack, not recursion: a chain of any depth is fine.
    moving_links: set[str] = set()
    stack = [joints[jname].child for jname in moving]
    while stack:
        link_name = stack.pop()
        if link_name in moving_links:
            continue
        moving_links.add(link_name)
        stack.extend(joints[j].child for j in children.get(link_name, []))
    return moving_links


def _check_chain(moving: list[str], children: dict[str, list[str]], joints: dict[str, Any],
                 source: str) -> None:
    """Refuse a branching chain, or one with no moving joint or more than MAX_JOINTS."""
    for link_name, jnames in children.items():
        if sum(1 for j in jnames if joints[j].type != "fixed") > 1:
            raise URDFError(source, "branches: planar-ctrl needs a serial chain", element=link_name)
    if not moving:
        raise URDFError(source, "has no revolute joint")
    if len(moving) > MAX_JOINTS:
        raise URDFError(source, f"has {len(moving)} moving joints: planar-ctrl simulates chains "
                        f"of at most {MAX_JOINTS}")


def _has_mass(link: Any) -> bool:
    inertial = link.inertial
    return inertial is not None and inertial.mass is not None and inertial.mass > 0.0


def _check_mass(moving: list[str], children: dict[str, list[str]], joints: dict[str, Any],
                links: dict[str, Any], source: str) -> None:
    """Refuse a chain with no mass at all: its joint-space inertia M(q) is zero (singular; a
    LinAlgError later).  A massless last link is left alone: a tip payload may carry it."""
    carried = _moving_links(moving, children, joints)
    if not any(_has_mass(links[name]) for name in carried):
        raise URDFError(source, "the chain has zero mass: no moving link has an <inertial> "
                        "with mass > 0; every moving link needs its mass and inertia")


def _check_inertial(source: str, link) -> None:  # link: yourdfpy.Link
    inertial = link.inertial
    if inertial is None:
        # A massless moving link is allowed only if something downstream has mass;
        # Pinocchio handles that, and a zero-inertia chain is caught by M(q) > 0.
        return
    mass = inertial.mass
    inertia = np.asarray(inertial.inertia, float)
    if mass == 0.0 and np.all(inertia == 0.0):
        return  # a massless marker link (e.g. a tip frame on a fixed joint), as above
    if mass is None or not np.isfinite(mass) or mass <= 0.0:
        raise URDFError(source, f"mass {mass!r} must be > 0 on a moving link (or 0 with a zero "
                        "inertia, for a massless marker link)", element=link.name)
    eig = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
    if not np.all(np.isfinite(eig)) or eig.min() <= 0.0:
        raise URDFError(
            source,
            f"inertia is not positive definite (eigenvalues {eig.tolist()})",
            element=link.name,
        )


def _order_chain(root: str, children: dict[str, list[str]], joints) -> list[str]:
    ordered: list[str] = []
    link = root
    while children.get(link):
        nxt = [j for j in children[link] if joints[j].type != "fixed"] or children[link]
        ordered.append(nxt[0])
        link = joints[nxt[0]].child
    return ordered
