"""Writing a file so that it is never half-written, never silently overwritten.

The content goes to a temporary twin beside the target (named after it, a long name
by its hash, and with the writer's pid, so that a later write can tell a stale twin,
its writer killed, from one being written), is flushed to disk, given the
permissions any file the user writes gets (``0666 & ~umask``; ``mkstemp`` makes
0600), then renamed over the target (``force``) or linked to it, which fails if the target exists.
"""

from __future__ import annotations

import glob
import hashlib
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

__all__ = ["TWIN_EXTRA", "folder_refusal", "kept_path", "remove_stale_twins", "twin_stem",
           "write_new"]

#: Longest target name carried whole in its twin's name ``.NAME.<pid>.<8 random><suffix>``;
#: a longer one is carried as ``.<sha1 16 hex>~.<pid>...``, so the twin of any name that
#: fits NAME_MAX (255) fits too.
_WHOLE_NAME_MAX = 200
#: Bytes a twin adds to a hashed name at most: dots, a 7-digit pid, 8 random, a suffix of 16.
TWIN_EXTRA = len(".~...") + 16 + 7 + 8 + 16


def twin_stem(name: str) -> str:
    """What a twin of the file ``name`` is named after: ``name``, or its hash when long."""
    if len(name.encode()) <= _WHOLE_NAME_MAX:
        return name
    return hashlib.sha1(name.encode(errors="surrogateescape")).hexdigest()[:16] + "~"


def kept_path(target: str | Path) -> Path:
    """Where a result that could not be written to ``target`` is kept instead: the
    temporary folder, under this process's id and (the end of) the target's name."""
    return Path(tempfile.gettempdir()) / f"planar-ctrl-{os.getpid()}-{Path(target).name[-80:]}"


def folder_refusal(folder: Path) -> str | None:
    """Why no file can be created in ``folder``, or ``None`` if one can.

    Creates and removes a probe file: permission bits do not tell (root writes
    anywhere the bits say no; a read-only or pseudo file system refuses root too).
    """
    if not folder.is_dir():
        return f"{folder} is not a folder" if folder.exists() else f"{folder} does not exist"
    probe = folder / f".planar-ctrl-probe.{os.getpid()}"
    try:
        fd = os.open(probe, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o600)
    except FileExistsError:
        return None  # a probe of ours from a killed process: the folder takes files
    except OSError as err:
        return f"folder {folder} is not writable ({err.strerror})"
    os.close(fd)
    probe.unlink(missing_ok=True)
    return None


def remove_stale_twins(target: Path) -> None:
    """Remove ``.NAME.<pid>.*`` twins left beside ``target`` by writers that no longer run."""
    prefix = f".{twin_stem(target.name)}."
    for tmp in target.parent.glob(f"{glob.escape(prefix)}*"):
        pid_text = tmp.name[len(prefix):].split(".", 1)[0]
        if not pid_text.isdigit():
            continue
        try:
            os.kill(int(pid_text), 0)
        except ProcessLookupError:
            tmp.unlink(missing_ok=True)  # its writer is gone: the file is garbage
        except PermissionError:
            continue  # another user's live process


def write_new(target: Path, write: Callable[[Path], None], *, force: bool = False,
              suffix: str = ".tmp") -> None:
    """Call ``write(tmp)`` on a temporary twin of ``target``, then put it in place.

    Raises:
        FileExistsError: ``target`` exists (or appeared meanwhile) and ``force`` is off.
        OSError: The twin could not be made or written; nothing is left behind.
    """
    remove_stale_twins(target)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{twin_stem(target.name)}.{os.getpid()}.",
                                    suffix=suffix[-16:],
                                    dir=target.parent if str(target.parent) else ".")
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        write(tmp)
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        if force:
            os.replace(tmp, target)
        else:
            os.link(tmp, target)  # fails if the target appeared meanwhile: never overwrite
            tmp.unlink()
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
