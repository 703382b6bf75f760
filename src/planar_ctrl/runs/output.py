"""Where a run's file goes, and how it gets there: one :class:`Output` for every writer.

The CLI's ``run``, :func:`planar_ctrl.runs.run.run` from Python, sweeps and
``reproduce`` all place their files through it, so they share one policy:

* naming: a file given is used as is; without one, ``runs/<scenario>-<controller>.h5``,
  numbered (``-1``, ``-2``, ...) so that nothing is overwritten, and reserved at once
  (an empty file created exclusively and locked, :func:`~planar_ctrl.files.try_lock`, for
  the run's life) so that two runs started together get two names; an empty file nobody
  holds locked is the reservation of a run that was killed (SIGKILL): it is taken over;
* folders: a missing folder is created, and removed again if the run writes nothing;
* refusal before any work: an existing file without ``force``, a folder that takes no
  file, a name too long for its temporary twin (:func:`~planar_ctrl.results.recording.
  check_writable`);
* the write is atomic (:func:`planar_ctrl.files.write_new`), and a write that fails
  after the run keeps the result in the temporary folder, the error saying where.
"""

from __future__ import annotations

import contextlib
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import RecordingError
from ..files import folder_refusal, try_lock
from ..results.recording import Recording, check_writable, write_or_keep

__all__ = ["DEFAULT_FOLDER", "Output", "default_stem", "make_folder"]

#: Where a run without a file name is recorded (relative to the current directory).
DEFAULT_FOLDER = Path("runs")


def default_stem(scenario: str, controller: str) -> str:
    """``<scenario>-<controller>``, a class given by path or module named by its class
    (``wall-MyPD``), characters a file name should not hold replaced by ``_``."""
    label = controller.rsplit(":", 1)[-1] if ":" in controller else controller
    return f"{scenario}-{re.sub(r'[^A-Za-z0-9_.-]+', '_', label)}"


def _missing_top(folder: Path) -> Path | None:
    """The top-most folder of ``folder`` that does not exist yet, or ``None``."""
    top = None
    for f in (folder, *folder.parents):
        if f.exists():
            break
        top = f
    return top


def make_folder(folder: str | Path) -> Path:
    """Create ``folder`` (and its parents) if missing, and check that it takes files.

    Raises:
        RecordingError: It cannot be created, or no file can be created in it.
    """
    path = Path(folder)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise RecordingError(str(path), f"cannot create the output folder: {err.strerror}"
                             ) from err
    refusal = folder_refusal(path)
    if refusal is not None:
        raise RecordingError(str(path), refusal)
    return path


def _remove_empty(folder: Path, top: Path) -> None:
    """Remove ``folder`` and its parents up to ``top``, the folders a run made, while empty."""
    with contextlib.suppress(OSError):  # not empty: another run's file is there
        for f in (folder, *folder.parents):
            f.rmdir()
            if f == top:
                return


@dataclass(frozen=True)
class Output:
    """A run's output file, its folder made and its name checked or reserved.

    Build one with :meth:`open`; then :meth:`write` the recording, or :meth:`abandon`
    a run that wrote nothing (its reservation and the folders it made go away).

    Attributes:
        path: The file.
        force: Replace an existing file (a reserved name is always replaced: it is ours).
        reserved: The name was reserved by :meth:`open` (an empty file holds it).
        made: The top-most folder :meth:`open` created, if it created any.
        lock: The open, locked reservation (its lock tells later runs the name is taken).
    """

    path: Path
    force: bool = False
    reserved: bool = False
    made: Path | None = None
    lock: _Held | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        if not str(self.path.name):
            raise RecordingError(str(self.path), "an output needs a file name")

    @classmethod
    def open(cls, out: str | Path | None = None, *, force: bool = False, stem: str = "run",
             folder: Path = DEFAULT_FOLDER, suffix: str = ".h5") -> Output:
        """The output ``out``, or without it a new ``folder/<stem><suffix>`` reserved.

        Raises:
            RecordingExistsError: ``out`` exists and ``force`` is off.
            RecordingError: A folder cannot be made, takes no file, or the name is too long.
        """
        target = Path(out) if out is not None else None
        parent = target.parent if target is not None else folder
        made = _missing_top(parent)  # `--out new/dir/r.h5` on a fresh clone just works
        lock = None
        try:
            make_folder(parent)
            if target is None:
                target, lock = _reserve(parent, stem, suffix)
            output = cls(target, force, out is None, made, lock)
            check_writable(target, force or output.reserved)
        except BaseException:
            if target is not None and out is None:
                target.unlink(missing_ok=True)
            if lock is not None:
                lock.close()
            if made is not None:
                _remove_empty(parent, made)
            raise
        return output

    def write(self, rec: Recording) -> Path:
        """Write ``rec`` atomically (kept in the temporary folder if the write fails).

        Raises:
            RecordingExistsError: The file exists (appeared meanwhile) and ``force`` is off.
            RecordingError: The write failed; the message names where the run was kept.
        """
        try:
            return write_or_keep(rec, self.path, force=self.force or self.reserved)
        except BaseException:
            self.abandon()
            raise
        finally:
            if self.lock is not None:
                self.lock.close()

    def abandon(self) -> None:
        """Undo :meth:`open` for a run that wrote nothing (safe to call more than once)."""
        path = self.path
        if self.reserved and path.is_file() and path.stat().st_size == 0:
            path.unlink()  # the reservation of a run that wrote nothing
        if self.lock is not None:
            self.lock.close()
        if self.made is not None and not path.exists():
            _remove_empty(path.parent, self.made)


class _Held:
    """A reservation's open, locked file descriptor, closed once."""

    def __init__(self, fd: int) -> None:
        self.fd: int | None = fd

    def close(self) -> None:
        if self.fd is not None:
            with contextlib.suppress(OSError):
                os.close(self.fd)
            self.fd = None

    def __del__(self) -> None:
        self.close()


def _reserve(folder: Path, stem: str, suffix: str) -> tuple[Path, _Held]:
    """``folder/<stem><suffix>``, or the first of ``<stem>-1``, ``-2``, ... free, created empty
    and exclusively and locked (two runs started together get two names); an empty file
    that nobody holds locked, left by a killed run, is taken over.  Returns it and its lock."""
    path = folder / f"{stem}{suffix}"
    i = 1
    while True:
        fd = _claim(path)
        if fd is not None:
            return path, _Held(fd)
        path = folder / f"{stem}-{i}{suffix}"
        i += 1


def _claim(path: Path) -> int | None:
    """``path`` created (or an abandoned reservation of it taken over) and locked, or None."""
    try:
        fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666)
    except FileExistsError:
        try:
            fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW)
        except OSError:
            return None
        st = os.fstat(fd)
        if st.st_size == 0 and os.path.isfile(path) and try_lock(fd) and _same(fd, path):
            return fd  # a killed run's reservation: nobody holds it
        os.close(fd)
        return None
    if not try_lock(fd):  # taken over by another run between our create and lock
        os.close(fd)
        return None
    return fd


def _same(fd: int, path: Path) -> bool:
    """``path`` is still the file ``fd`` holds (not replaced by a recording meanwhile)."""
    try:
        st, own = os.stat(path), os.fstat(fd)
    except OSError:
        return False
    return (st.st_dev, st.st_ino, st.st_size) == (own.st_dev, own.st_ino, 0)
