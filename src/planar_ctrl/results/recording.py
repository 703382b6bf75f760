"""HDF5 recordings of runs: one self-describing file per run.

Root datasets are float64, one row per step (MATLAB's ``h5read`` shows them
transposed, n-by-N, because it is column-major).  The file is written to a
temporary name in the target folder and linked into place only when complete,
so an interrupted run never leaves a half-written file under the target name
and an existing recording is never replaced without ``force``.
"""

from __future__ import annotations

import functools
import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from ..errors import RecordingError, RecordingExistsError, RecordingNotFoundError
from ..files import folder_refusal, kept_path, twin_stem, write_new
from ..sim.simulator import SimResult

__all__ = [
    "DATASETS",
    "FORMAT",
    "FORMAT_VERSION",
    "Recording",
    "RecordingHeader",
    "check_writable",
    "package_versions",
    "read_recording",
    "write_or_keep",
    "write_recording",
]

FORMAT = "planar-ctrl-recording"
FORMAT_VERSION = 1
#: Root datasets every recording holds.
DATASETS: tuple[str, ...] = ("t", "q", "v", "tau", "tau_ext", "q_ref", "v_ref", "a_ref", "x",
                             "xd", "x_ref", "xd_ref", "force", "force_ref", "f_n", "f_n_ref")
#: How every dataset is stored (``bench/bench_recording.py`` measures the alternatives).
DATASET_OPTIONS: Mapping[str, Any] = MappingProxyType({})  # contiguous, unfiltered; read-only
_PACKAGES = ("planar-ctrl", "pin", "numpy", "h5py", "meshcat", "yourdfpy")


def package_versions() -> dict[str, str]:
    """Installed versions of the packages a run depends on."""
    return dict(_package_versions())


@functools.lru_cache(maxsize=1)
def _package_versions() -> tuple[tuple[str, str], ...]:
    # Read once per process: the metadata lookups cost ~10 ms, a sweep pays them per run.
    out = {}
    for name in _PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return tuple(out.items())


@dataclass
class Recording:
    """A run read back from (or about to be written to) HDF5.

    Attributes:
        data: Root datasets by name (see :data:`DATASETS`).
        signals: Controller signals by name (``controller/`` group).
        scenario: Every parameter of the run (the ``scenario`` attribute).
        urdf: URDF text the run used.
        tip_frame: Tip frame name.
        payload_mass: Payload at the tip [kg].
        gravity: Gravity [m/s^2], (3,).
        dt: Step [s].
        integrator: ``"rk4"`` or ``"euler"``.
        status: ``"completed"`` or the error that stopped the run.
        metrics: Summary metrics of the run.
        package_versions: Versions of the packages used.
        path: File it was read from, if any.
    """

    data: dict[str, np.ndarray]
    signals: dict[str, np.ndarray]
    scenario: dict[str, Any]
    urdf: str
    tip_frame: str
    payload_mass: float
    gravity: np.ndarray
    dt: float
    integrator: str
    status: str
    metrics: dict[str, Any] = field(default_factory=dict)
    package_versions: dict[str, str] = field(default_factory=dict)
    path: str | None = None

    def __getattr__(self, name: str) -> np.ndarray:
        # recording.q, recording.x ... read the datasets
        data = self.__dict__.get("data", {})
        if name in data:
            return data[name]
        raise AttributeError(name)

    @property
    def samples(self) -> int:
        """Number of logged rows (t = 0, dt, ..., both ends included)."""
        return int(self.data["t"].shape[0])

    @property
    def steps(self) -> int:
        """Number of steps the rows span, ``samples - 1``."""
        return max(self.samples - 1, 0)

    @classmethod
    def from_result(cls, result: SimResult, header: RecordingHeader, *,
                    force_ref: np.ndarray) -> Recording:
        """Assemble a recording from a simulation result and the run's ``header``.

        ``force_ref`` is the desired force on the tip, world frame [N], (N, 2).
        """
        ref = result.reference
        data = {"t": result.t, "q": result.q, "v": result.v, "tau": result.tau,
                "tau_ext": result.tau_ext, "q_ref": ref.q, "v_ref": ref.v, "a_ref": ref.a,
                "x": result.x, "xd": result.xd, "x_ref": ref.x, "xd_ref": ref.xd,
                "force": result.force, "force_ref": force_ref, "f_n": result.f_n,
                "f_n_ref": ref.f_n}
        return cls(data={k: np.asarray(v, dtype=float) for k, v in data.items()},
                   signals=dict(result.signals), scenario=dict(header.scenario),
                   urdf=header.urdf, tip_frame=header.tip_frame,
                   payload_mass=float(header.payload_mass),
                   gravity=np.asarray(header.gravity, dtype=float), dt=float(header.dt),
                   integrator=header.integrator, status=result.status,
                   package_versions=package_versions())


@dataclass(frozen=True)
class RecordingHeader:
    """What a recording says about its run besides the datasets (its attributes).

    Attributes:
        scenario: Every parameter of the run (the ``scenario`` attribute).
        urdf: URDF text the run used.
        tip_frame: Tip frame name.
        payload_mass: Payload at the tip [kg].
        gravity: Gravity [m/s^2], (3,).
        dt: Step [s].
        integrator: ``"rk4"`` or ``"euler"``.
    """

    scenario: Mapping[str, Any]
    urdf: str
    tip_frame: str
    payload_mass: float
    gravity: np.ndarray
    dt: float
    integrator: str

    def __post_init__(self) -> None:
        if not self.dt > 0:
            raise RecordingError("<header>", f"dt must be > 0 [s], got {self.dt!r}")


#: What the temporary name adds to a recording's name, besides the pid:
#: ``.NAME.<pid>.<8 random>.tmp``, a long NAME hashed (:func:`planar_ctrl.files.twin_stem`).
_TMP_EXTRA = len("...xxxxxxxx.tmp")


def check_writable(path: str | Path, force: bool = False) -> Path:
    """Fail early, before a run, if ``path`` could not be written: it exists and ``force`` is
    off, its folder is missing or not writable, or its (temporary) name is too long."""
    target = Path(path)
    folder = target.parent
    if not folder.exists():
        raise RecordingError(str(target), f"folder {folder} does not exist")
    refusal = folder_refusal(folder)
    if refusal is not None:
        raise RecordingError(str(target), refusal)
    try:
        name_max = os.pathconf(folder, "PC_NAME_MAX")
    except (OSError, ValueError):
        name_max = 255
    twin = len(twin_stem(target.name).encode()) + _TMP_EXTRA + len(str(os.getpid()))
    if max(len(target.name.encode()), twin) > name_max:
        raise RecordingError(str(target), f"the name is too long for this file system: at most "
                             f"{name_max} bytes (the write goes through a temporary name "
                             "beside it, which must fit too)")
    if target.exists() and not force:  # after the length check: stat fails on a long name
        raise RecordingExistsError(str(target))
    return target


def write_recording(rec: Recording, path: str | Path, *, force: bool = False) -> Path:
    """Write ``rec`` to ``path`` atomically.

    Raises:
        RecordingExistsError: ``path`` exists and ``force`` is False.
        RecordingError: The folder does not exist or the write failed.
    """
    import h5py

    target = check_writable(path, force)

    def write(tmp: Path) -> None:
        with h5py.File(tmp, "w") as h5:
            for name in DATASETS:
                h5.create_dataset(name, data=np.asarray(rec.data[name], dtype=np.float64),
                                  **DATASET_OPTIONS)
            group = h5.create_group("controller")
            for name, arr in rec.signals.items():
                group.create_dataset(name, data=np.asarray(arr, dtype=np.float64),
                                     **DATASET_OPTIONS)
            attrs = h5.attrs
            attrs["format"] = FORMAT
            attrs["format_version"] = FORMAT_VERSION
            attrs["scenario"] = json.dumps(rec.scenario)
            attrs["urdf"] = rec.urdf
            attrs["tip_frame"] = rec.tip_frame
            attrs["payload_mass"] = rec.payload_mass
            attrs["gravity"] = np.asarray(rec.gravity, dtype=np.float64)
            attrs["dt"] = rec.dt
            attrs["integrator"] = rec.integrator
            attrs["package_versions"] = json.dumps(rec.package_versions)
            attrs["status"] = rec.status
            attrs["metrics"] = json.dumps(rec.metrics)
            h5.flush()

    try:
        write_new(target, write, force=force)
    except FileExistsError as err:
        raise RecordingExistsError(str(target)) from err
    except OSError as err:
        raise RecordingError(str(target), f"write failed: {err}") from err
    rec.path = str(target)
    return target


def write_or_keep(rec: Recording, path: str | Path, *, force: bool = False) -> Path:
    """:func:`write_recording`, and if that fails (after a run that cannot be redone cheaply)
    the recording kept in the temporary folder, the error saying where.

    Raises:
        RecordingExistsError: ``path`` exists and ``force`` is False.
        RecordingError: The write failed; the message names where the recording was kept.
    """
    try:
        return write_recording(rec, path, force=force)
    except RecordingExistsError:
        raise
    except RecordingError as err:
        keep = kept_path(path)
        try:
            write_recording(rec, keep, force=True)
        except RecordingError:
            raise err from None
        raise RecordingError(str(path), f"{err}; the run was kept at {keep}") from err


def _text(value: Any) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def read_recording(path: str | Path) -> Recording:
    """Read a recording written by :func:`write_recording`.

    Raises:
        RecordingNotFoundError: No such file.
        RecordingError: Not HDF5, not a planar-ctrl recording, or a required
            dataset or attribute is missing (named in the message).
    """
    import h5py

    p = Path(path)
    if not p.is_file():
        raise RecordingNotFoundError(str(p))
    try:
        h5 = h5py.File(p, "r")
    except OSError as err:
        raise RecordingError(str(p), f"not a readable HDF5 file ({err})") from err
    with h5:
        if _text(h5.attrs.get("format", "")) != FORMAT:
            raise RecordingError(str(p), f"not a planar-ctrl recording (no format={FORMAT!r})")
        _check_version(h5.attrs.get("format_version"), str(p))
        missing = [n for n in DATASETS if n not in h5]
        if missing:
            raise RecordingError(str(p), f"missing dataset(s) {missing}")
        for name in DATASETS:
            _check_dataset(h5[name], name, str(p))
        need = ("scenario", "urdf", "tip_frame", "payload_mass", "gravity", "dt", "integrator",
                "status")
        absent = [a for a in need if a not in h5.attrs]
        if absent:
            raise RecordingError(str(p), f"missing attribute(s) {absent}")
        try:
            data = {n: np.asarray(h5[n][()], dtype=float) for n in DATASETS}
            signals: dict[str, np.ndarray] = {}
            if "controller" in h5:
                def visit(name: str, obj: Any) -> None:
                    if isinstance(obj, h5py.Dataset):
                        _check_dataset(obj, f"controller/{name}", str(p))
                        signals[name] = np.asarray(obj[()], dtype=float)
                h5["controller"].visititems(visit)
            attrs = h5.attrs
            rec = Recording(
                data=data, signals=signals, scenario=json.loads(_text(attrs["scenario"])),
                urdf=_text(attrs["urdf"]), tip_frame=_text(attrs["tip_frame"]),
                payload_mass=float(attrs["payload_mass"]),
                gravity=np.asarray(attrs["gravity"], dtype=float), dt=float(attrs["dt"]),
                integrator=_text(attrs["integrator"]), status=_text(attrs["status"]),
                metrics=json.loads(_text(attrs.get("metrics", "{}"))),
                package_versions=json.loads(_text(attrs.get("package_versions", "{}"))),
                path=str(p))
        except (OSError, ValueError, KeyError, TypeError) as err:
            raise RecordingError(str(p), f"corrupt content ({err})") from err
    for key in ("scenario", "metrics", "package_versions"):
        value = getattr(rec, key)
        if not isinstance(value, dict):
            raise RecordingError(str(p), f"attribute {key!r} is JSON {type(value).__name__}, "
                                 "not an object")
    _check_shapes(data, {k: v for k, v in signals.items()}, str(p))
    return rec


def _check_version(value: Any, path: str) -> None:
    """Refuse a format version this reader does not know, naming both."""
    if value is None:
        return  # the first recordings wrote none: version 1
    if isinstance(value, (bytes, str)) or not float(np.asarray(value)).is_integer():
        raise RecordingError(path, f"format_version {value!r} is not an integer (this reader "
                             f"reads format_version {FORMAT_VERSION})")
    if int(np.asarray(value)) > FORMAT_VERSION:
        raise RecordingError(path, f"format_version {int(np.asarray(value))} is newer than this "
                             f"reader's {FORMAT_VERSION}: update planar-ctrl to read it")


def _check_dataset(obj: Any, name: str, path: str) -> None:
    import h5py

    if not isinstance(obj, h5py.Dataset):
        raise RecordingError(path, f"{name!r} is a {type(obj).__name__}, not a dataset")
    if obj.dtype.names is not None or obj.dtype.kind not in "fiub":
        raise RecordingError(path, f"dataset {name!r} has dtype {obj.dtype}: a numeric array "
                             "is needed")


def _check_shapes(data: dict[str, np.ndarray], signals: dict[str, np.ndarray], path: str) -> None:
    """Every array one row per step, with the columns its name implies."""
    t = data["t"]
    if t.ndim != 1 or t.shape[0] < 1:
        raise RecordingError(path, f"dataset 't' has shape {t.shape}: (N,) with N >= 1 is needed")
    n, nv = t.shape[0], (data["q"].shape[1] if data["q"].ndim == 2 else -1)
    columns = {"q": nv, "v": nv, "tau": nv, "tau_ext": nv, "q_ref": nv, "v_ref": nv,
               "a_ref": nv, "x": 3, "xd": 3, "x_ref": 3, "xd_ref": 3, "force": 2,
               "force_ref": 2, "f_n": None, "f_n_ref": None}
    for key, cols in columns.items():
        want = (n,) if cols is None else (n, cols)
        if data[key].shape != want or (cols is not None and cols < 1):
            raise RecordingError(path, f"dataset {key!r} has shape {data[key].shape}; {want} is "
                                 "needed (one row per step)")
    for key, arr in signals.items():
        if arr.ndim < 1 or arr.shape[0] != n:
            raise RecordingError(path, f"signal 'controller/{key}' has shape {arr.shape}: "
                                 f"{n} rows are needed")
