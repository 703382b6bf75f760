"""Writing a file so that it is never half-written, never silently overwritten.

The content goes to a temporary twin beside the target (named after it, a long name
by its hash, and with the writer's pid, so that a later write can tell a stale twin,
its writer killed, from one being written), is flushed to disk, given the
permissions any file the user writes gets (``0666 & ~umask``; ``mkstemp`` makes
0600), then renamed over the target (``force``) or linked to it, which fails if the
target exists.

A twin whose writer is gone (killed, even by SIGKILL) is removed by the next write to
its folder.  :class:`WriterLock` is the one-writer-per-output rule: an advisory lock
(``flock``) on a file that also holds the owner's pid, released by the kernel when the
owner dies, so a dead owner's lock is taken over without any guess.  An output may never
be one of the command's inputs (:func:`refuse_input`).
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import os
import re
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path

from .errors import ConfigError

__all__ = ["TWIN_EXTRA", "WriterLock", "folder_refusal", "kept_path", "refuse_input",
           "remove_stale_twins", "same_file", "try_lock", "twin_stem", "write_new"]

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

#: A twin of ours: ``.NAME.<pid>.<8 random><suffix>`` (write_new), ``.NAME.<pid>.tmp``
#: (results tables) or ``.planar-ctrl-probe.<pid>`` (folder_refusal).
_TWIN = re.compile(r"\.(?:planar-ctrl-probe\.(?P<probe>\d+)|.+\.(?P<pid>\d+)\."
                   r"(?:[a-z0-9_]{8}(?:\..*)?|tmp))")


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


def _alive(pid: int) -> bool:
    """Whether process ``pid`` runs (another user's process counts as running)."""
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale_twins(target: Path) -> None:
    """Remove the twins left in ``target``'s folder by writers that no longer run (of any
    name: a run killed while writing leaves nothing for the next write to that folder)."""
    folder = target.parent if str(target.parent) else Path(".")
    try:
        names = [e.name for e in os.scandir(folder) if e.name.startswith(".")]
    except OSError:
        return
    for name in names:
        match = _TWIN.fullmatch(name)
        if match is not None and not _alive(int(match["pid"] or match["probe"])):
            with contextlib.suppress(OSError):
                (folder / name).unlink()  # its writer is gone: the file is garbage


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


def try_lock(fd: int) -> bool:
    """Take the advisory lock on open file ``fd`` without waiting; False if another holds it.

    The kernel releases it when its holder closes the file or dies (SIGKILL included).
    """
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


def _same_inode(fd: int, path: Path) -> bool:
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return False
    own = os.fstat(fd)
    return (st.st_dev, st.st_ino) == (own.st_dev, own.st_ino)


class WriterLock:
    """The one writer of ``output``: ``.NAME.lock`` beside it, locked and holding the pid.

    Raises:
        BlockingIOError: Another live process writes ``output`` (``.pid`` says which,
            0 if unknown).
        OSError: The lock file cannot be made.
    """

    def __init__(self, output: str | Path) -> None:
        target = Path(output)
        self.path = target.with_name(f".{target.name}.lock")
        while True:
            fd = os.open(self.path, os.O_CREAT | os.O_RDWR, 0o666)
            if not try_lock(fd):
                pid = _read_pid(fd)
                os.close(fd)
                err = BlockingIOError(f"{target} is being written by process {pid or '?'}")
                err.pid = pid  # type: ignore[attr-defined]
                raise err
            if _same_inode(fd, self.path):  # not one its owner removed meanwhile
                break
            os.close(fd)
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self._fd: int | None = fd

    def release(self) -> None:
        """Remove the lock file and let go (safe to call more than once)."""
        if self._fd is None:
            return
        with contextlib.suppress(OSError):
            self.path.unlink()
        os.close(self._fd)
        self._fd = None

    def __del__(self) -> None:
        with contextlib.suppress(Exception):
            self.release()


def _read_pid(fd: int) -> int:
    try:
        text = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
    except OSError:
        return 0
    return int(text) if text.isdigit() else 0


def same_file(a: str | Path, b: str | Path) -> bool:
    """Whether ``a`` and ``b`` name one file (or folder): the same resolved path, or
    the same inode where both exist (a hard link, a symlink, ``./x`` and ``x``)."""
    pa, pb = Path(a), Path(b)
    try:
        if pa.exists() and pb.exists():
            return os.path.samefile(pa, pb)
        return pa.resolve() == pb.resolve()
    except OSError:
        return False


def refuse_input(output: str | Path | None, inputs: Iterable[str | Path | None],
                 flag: str) -> None:
    """Refuse an ``output`` (given as ``flag``) that is one of ``inputs``: writing it would
    destroy what the command reads.

    Raises:
        ConfigError: ``output`` is one of ``inputs`` (named).
    """
    if output is None:
        return
    for given in inputs:
        if given is not None and same_file(output, given):
            raise ConfigError(flag, str(output), "a file that is not one of the command's "
                              "inputs", detail=f"it is the input {given}; writing it would "
                              "destroy it")
