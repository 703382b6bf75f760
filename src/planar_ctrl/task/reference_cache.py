"""A per-process cache of joint references, keyed on what they depend on.

A sweep point that changes only gains, the environment's stiffness or the
payload reuses the joint reference of an earlier point instead of solving the
IK again (:func:`planar_ctrl.task.trajectory.joint_reference` looks it up).  The key holds
everything the reference depends on and nothing else:

* the arm's kinematics: each joint's kind, parent and placement and the tip
  frame's joint and placement, read from the Pinocchio model in its plane
  coordinates (so the payload, the inertias and the gravity's magnitude, which do
  not change the IK, are left out, and two loads of one URDF share entries; a
  gravity direction that turns the plane coordinates, in which the path is
  written, changes the placements and so the key);
* the sampled Cartesian path: a hash of the pose array's bytes and shape (and of
  the velocity and acceleration arrays for the ``"jacobian"`` method, which reads
  them);
* the step ``dt``, the elbow branch and the differentiation method.

The cache is a small LRU (:data:`MAX_ENTRIES` entries, :data:`MAX_BYTES` in all;
a reference larger than that is not kept), guarded by a lock.  Its arrays are
marked read-only (``flags.writeable = False``) and shared by every caller that
gets them: copy one before writing into it.
"""

from __future__ import annotations

import hashlib
import threading
from collections import OrderedDict
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from ..arm.model import ArmModel

__all__ = ["MAX_BYTES", "MAX_ENTRIES", "CacheInfo", "cache_clear", "cache_get", "cache_info",
           "cache_put", "kinematics_key", "reference_key"]

#: Joint references kept at most.
MAX_ENTRIES = 8
#: Bytes of arrays kept at most (a 20 s reference of a 3R arm at 1 ms is about 1.4 MB).
MAX_BYTES = 256 * 2**20


class CacheInfo(NamedTuple):
    """Counters of the cache since the process started (or :func:`cache_clear`)."""

    hits: int
    misses: int
    entries: int
    nbytes: int


_lock = threading.Lock()
_entries: OrderedDict[str, tuple[np.ndarray, ...]] = OrderedDict()
_counts = {"hits": 0, "misses": 0}


def _digest(h: hashlib.blake2b, a: np.ndarray) -> None:
    arr = np.ascontiguousarray(a, dtype=np.float64)
    h.update(repr(arr.shape).encode())
    h.update(arr.tobytes())


def kinematics_key(arm: ArmModel) -> str:
    """Hash of what ``arm``'s inverse kinematics depends on (see the module)."""
    m = arm.model
    h = hashlib.blake2b(digest_size=20)
    h.update(repr([m.joints[i].shortname() for i in range(1, m.njoints)]).encode())
    h.update(repr(list(m.parents)).encode())
    for i in range(m.njoints):
        _digest(h, m.jointPlacements[i].homogeneous)
    tip = m.frames[arm.tip_id]
    h.update(repr(int(tip.parentJoint)).encode())
    _digest(h, tip.placement.homogeneous)
    return h.hexdigest()


def reference_key(arm: ArmModel, arrays: Sequence[np.ndarray], dt: float, elbow: str,
                  method: str) -> str:
    """Key of a joint reference: the arm's kinematics, the path's ``arrays``, ``dt`` [s],
    ``elbow`` and ``method``."""
    h = hashlib.blake2b(digest_size=20)
    h.update(kinematics_key(arm).encode())
    h.update(repr((float(dt).hex(), str(elbow), str(method), len(arrays))).encode())
    for a in arrays:
        _digest(h, a)
    return h.hexdigest()


def cache_get(key: str) -> tuple[np.ndarray, ...] | None:
    """The arrays stored under ``key`` (read-only), or ``None``; counts a hit or a miss."""
    with _lock:
        found = _entries.get(key)
        if found is None:
            _counts["misses"] += 1
            return None
        _entries.move_to_end(key)
        _counts["hits"] += 1
        return found


def cache_put(key: str, arrays: Sequence[np.ndarray]) -> tuple[np.ndarray, ...]:
    """Store ``arrays`` under ``key``, evicting the least recently used beyond the bounds.

    Returns:
        The arrays as stored, marked read-only (the caller's own objects: the caller
        must not write into them afterwards either).
    """
    kept = tuple(np.asarray(a) for a in arrays)
    for a in kept:
        a.flags.writeable = False
    size = sum(a.nbytes for a in kept)
    if size > MAX_BYTES:
        return kept
    with _lock:
        _entries[key] = kept
        _entries.move_to_end(key)
        while len(_entries) > MAX_ENTRIES or _nbytes() > MAX_BYTES:
            _entries.popitem(last=False)
    return kept


def _nbytes() -> int:
    return sum(a.nbytes for arrays in _entries.values() for a in arrays)


def cache_info() -> CacheInfo:
    """Hits, misses, entries and bytes held."""
    with _lock:
        return CacheInfo(_counts["hits"], _counts["misses"], len(_entries), _nbytes())


def cache_clear() -> None:
    """Drop every entry and reset the counters."""
    with _lock:
        _entries.clear()
        _counts["hits"] = _counts["misses"] = 0
