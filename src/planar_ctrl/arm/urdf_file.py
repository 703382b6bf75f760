"""Reading a URDF file with bounds, and telling the bundled arm's files apart."""

from __future__ import annotations

import functools
import re
from pathlib import Path

from ..errors import ConfigError, URDFError

__all__ = ["BUNDLED_URDFS", "MAX_URDF_BYTES", "bundled_urdf_path", "is_bundled", "read_urdf"]


#: The largest URDF file read [bytes]; a URDF of a planar arm is a few kB.
MAX_URDF_BYTES = 16 * 1024 * 1024

#: Names of the URDFs shipped with the package (``planar_ctrl.arm.urdf``).
BUNDLED_URDFS = ("planar_3dof.urdf", "planar_3dof_rods.urdf")


def bundled_urdf_path(name: str = "planar_3dof.urdf") -> Path:
    """Path of a bundled URDF (package data in ``planar_ctrl/arm/urdf/``)."""
    if name not in BUNDLED_URDFS:
        raise ConfigError("urdf", name, f"one of {list(BUNDLED_URDFS)}")
    # The URDFs are package data beside this module (planar_ctrl/arm/urdf/), so a
    # source checkout on PYTHONPATH finds them exactly as an installed wheel does.
    return Path(__file__).resolve().with_name("urdf") / name


def read_urdf(path: Path) -> str:
    """The text of a URDF file: a regular file of at most :data:`MAX_URDF_BYTES`, UTF-8.

    Raises:
        URDFError: Missing, not a regular file (a device, a folder), too large, or
            not UTF-8 (a declared other encoding, or a UTF-16 byte order mark).
    """
    source = str(path)
    try:
        if not path.is_file():
            raise URDFError(source, "is not a regular file" if path.exists() else
                            "cannot be read: No such file or directory")
        with path.open("rb") as f:
            data = f.read(MAX_URDF_BYTES + 1)
    except OSError as err:
        raise URDFError(source, f"cannot be read: {err.strerror or err}") from err
    if len(data) > MAX_URDF_BYTES:
        raise URDFError(source, f"is larger than {MAX_URDF_BYTES // 2**20} MiB: not a URDF "
                        "planar-ctrl reads")
    if data[:2] in (b"\xff\xfe", b"\xfe\xff"):
        raise URDFError(source, "is UTF-16: planar-ctrl reads UTF-8 URDFs (convert it, e.g. "
                        "iconv -f UTF-16 -t UTF-8)")
    declaration = data[:200].decode("ascii", errors="replace").split("?>")[0]
    match = re.search(r"encoding\s*=\s*[\"']([^\"']+)", declaration)
    if match:
        declared = match.group(1).lower()
        if declared.replace("-", "").replace("_", "") not in ("utf8", "ascii", "usascii"):
            raise URDFError(source, f"declares the encoding {declared!r}: planar-ctrl reads "
                            f"UTF-8 URDFs (convert it, e.g. iconv -f {declared} -t UTF-8)")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise URDFError(source, f"is not UTF-8 (byte {err.start}): planar-ctrl reads UTF-8 "
                        "URDFs") from err


@functools.lru_cache(maxsize=16)
def is_bundled(urdf: str) -> bool:
    """True if the file at ``urdf`` is one of the bundled readings of the paper's arm
    (compared by content, wherever it lies)."""
    try:
        text = Path(urdf).read_bytes()
    except OSError:
        return False  # loading it reports why
    return any(text == bundled_urdf_path(name).read_bytes() for name in BUNDLED_URDFS)
