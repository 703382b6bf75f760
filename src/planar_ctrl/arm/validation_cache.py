"""The on-disk record of URDFs already validated, so a run need not import yourdfpy again.

Validating a URDF (:func:`planar_ctrl.arm.urdf_check.validate_urdf`, then
:func:`planar_ctrl.arm.model_check.build_checked`) parses it a second time with
yourdfpy, whose import (trimesh, scipy, networkx, ...) costs one to three seconds:
more than a short run itself.  A successful validation depends only on its
inputs -- the URDF text, the tip frame asked for, the checks' code and the
versions of the parsers involved -- so its outcome is kept in one small JSON file
per input, named by the sha256 of all of them (:func:`validation_key`).

Where: ``$PLANAR_CTRL_CACHE_DIR/urdf-validation/`` if that variable is set, else
``platformdirs.user_cache_dir("planar-ctrl")/urdf-validation/``;
``PLANAR_CTRL_CACHE_DIR=off`` (or ``0``, ``no``, ``false``, ``none``) turns the
cache off.  Only successes are stored (an error is derived afresh each time, so
its message is always current).  The cache never fails a run: a file that is
missing, unreadable, corrupt or of another format is a miss, and a folder that
cannot be written is left alone.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

from .._version import __version__

__all__ = ["ENV_VAR", "FORMAT", "CachedValidation", "cache_dir", "load_validation",
           "store_validation", "validation_key"]

#: The environment variable naming the cache folder (or ``off``).
ENV_VAR = "PLANAR_CTRL_CACHE_DIR"
#: Version of the file layout; a file of another format is a miss (and is rewritten).
FORMAT = 1
_OFF = frozenset({"off", "0", "no", "false", "none"})
_SUBDIR = "urdf-validation"
#: A cache file is a few hundred bytes; anything much larger is not one of ours.
_MAX_BYTES = 1 << 20
#: The code whose verdict is cached: an edit to any of them (a new check) is a new key,
#: even before the package's version is bumped.
_CHECK_SOURCES = ("urdf_check.py", "model_check.py", "plane.py")
#: Distributions whose parsers the verdict depends on; the first name found counts
#: (Pinocchio's wheel is ``pin``, its conda package ``pinocchio``).
_PARSERS = (("pinocchio", ("pin", "pinocchio")), ("yourdfpy", ("yourdfpy",)),
            ("lxml", ("lxml",)))


@dataclass(frozen=True)
class CachedValidation:
    """What an earlier, successful validation of a URDF found.

    Attributes:
        robot_name: The ``<robot name=...>``.
        moving_joints: Names of the revolute joints, base to tip.
        link_names: Every link name, in document order.
        model_digest: :func:`planar_ctrl.arm.model_check.model_digest` of Pinocchio's model
            that was checked against the URDF: a model built now must have the same.
    """

    robot_name: str
    moving_joints: tuple[str, ...]
    link_names: tuple[str, ...]
    model_digest: str


def cache_dir() -> Path | None:
    """The folder of the validation files, or ``None`` when the cache is off."""
    value = os.environ.get(ENV_VAR, "").strip()
    if value.lower() in _OFF:
        return None
    if value:
        return Path(value).expanduser() / _SUBDIR
    import platformdirs  # only a miss or a store gets here, and it is light

    return Path(platformdirs.user_cache_dir("planar-ctrl")) / _SUBDIR


def _dist_version(names: tuple[str, ...]) -> str:
    # importlib.metadata reads the installed metadata: it does not import the package.
    for name in names:
        try:
            return metadata.version(name)
        except metadata.PackageNotFoundError:
            continue
    return "absent"


def _checks_digest() -> str:
    h = hashlib.sha256()
    here = Path(__file__).parent
    for name in _CHECK_SOURCES:
        try:
            h.update((here / name).read_bytes())
        except OSError:  # e.g. a zipped install: the version alone then tells
            h.update(b"unreadable")
        h.update(b"\0")
    return h.hexdigest()


def validation_key(text: str, tip_frame: str | None) -> str:
    """The sha256 naming the validation of ``text`` with ``tip_frame`` (``None``: auto).

    It covers the text (its own sha256), the tip frame argument, the format,
    planar-ctrl's version and the checks' source, and the installed versions of
    Pinocchio, yourdfpy and lxml (read from their metadata, not by importing them).
    """
    parts = {
        "format": FORMAT,
        "urdf_sha256": hashlib.sha256(text.encode("utf-8", "surrogatepass")).hexdigest(),
        "tip_frame": tip_frame,
        "planar_ctrl": __version__,
        "checks": _checks_digest(),
        **{label: _dist_version(names) for label, names in _PARSERS},
    }
    return hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()


def _strings(value: object) -> tuple[str, ...] | None:
    if isinstance(value, list) and all(isinstance(v, str) for v in value):
        return tuple(value)
    return None


def load_validation(key: str) -> CachedValidation | None:
    """The validation stored under ``key``, or ``None`` (off, absent, unreadable, corrupt,
    another format or another key)."""
    try:
        folder = cache_dir()
        if folder is None:
            return None
        with open(folder / f"{key}.json", "rb") as fh:
            raw = fh.read(_MAX_BYTES + 1)
        if len(raw) > _MAX_BYTES:
            return None
        data = json.loads(raw.decode("utf-8"))
    except (OSError, ValueError, RecursionError):  # ValueError: bad UTF-8 or JSON, NUL in a path
        return None
    if not isinstance(data, dict) or data.get("format") != FORMAT or data.get("key") != key:
        return None
    moving, links = _strings(data.get("moving_joints")), _strings(data.get("link_names"))
    name, digest = data.get("robot_name"), data.get("model_digest")
    if moving is None or links is None or not isinstance(name, str) or not isinstance(digest,
                                                                                       str):
        return None
    return CachedValidation(name, moving, links, digest)


def store_validation(key: str, entry: CachedValidation) -> None:
    """Keep ``entry`` under ``key``: written whole to a temporary twin, then renamed into
    place (:func:`planar_ctrl.files.write_new`), so a reader -- or a concurrent writer of
    the same key -- never sees half a file.  Any failure is ignored: the cache only saves
    time."""
    from ..files import write_new

    payload = json.dumps({"format": FORMAT, "key": key, "robot_name": entry.robot_name,
                          "moving_joints": list(entry.moving_joints),
                          "link_names": list(entry.link_names),
                          "model_digest": entry.model_digest}, indent=1) + "\n"

    def write(tmp: Path) -> None:
        tmp.write_text(payload, encoding="utf-8")

    try:
        folder = cache_dir()
        if folder is None:
            return
        folder.mkdir(parents=True, exist_ok=True)
        write_new(folder / f"{key}.json", write, force=True, suffix=".tmp")
    except (OSError, ValueError):
        return
