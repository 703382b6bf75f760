"""Tests of planar_ctrl.results.recording: round trip, atomicity, typed errors."""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
from numpy.testing import assert_allclose

from planar_ctrl.errors import RecordingError, RecordingExistsError, RecordingNotFoundError
from planar_ctrl.results.recording import DATASETS, read_recording, write_recording
from planar_ctrl.runs.run import RunSpec, run

ATTRS = ("scenario", "urdf", "tip_frame", "payload_mass", "gravity", "dt", "integrator",
         "package_versions", "status")


@pytest.fixture(scope="module")
def short_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 0.5 s wall run with the PD + gravity baseline, recorded."""
    out = tmp_path_factory.mktemp("rec") / "short.h5"
    run(RunSpec(controller="pd-gravity", duration=0.5), out=out)
    return out


def test_every_dataset_and_attribute_is_written(short_run: Path) -> None:
    """The file holds each root dataset (float64, N rows) and each root attribute."""
    with h5py.File(short_run, "r") as h5:
        n = h5["t"].shape[0]
        for name in DATASETS:
            assert h5[name].dtype == np.float64
            assert h5[name].shape[0] == n
        for name in ATTRS:
            assert name in h5.attrs
        assert json.loads(h5.attrs["scenario"])["name"] == "wall"
        assert "<robot" in h5.attrs["urdf"]
        assert h5.attrs["status"] == "completed"


def test_round_trip_preserves_data(short_run: Path, tmp_path: Path) -> None:
    """Reading then writing then reading gives identical arrays and metadata."""
    rec = read_recording(short_run)
    again = write_recording(rec, tmp_path / "copy.h5")
    rec2 = read_recording(again)
    for name in DATASETS:
        assert_allclose(rec2.data[name], rec.data[name], rtol=0, atol=0)
    assert rec2.scenario == rec.scenario and rec2.urdf == rec.urdf
    assert rec2.dt == rec.dt and rec2.status == rec.status
    assert_allclose(rec.q, rec.data["q"])


def test_existing_recording_is_not_overwritten(short_run: Path, tmp_path: Path) -> None:
    """Writing onto an existing file fails unless force=True."""
    rec = read_recording(short_run)
    target = tmp_path / "r.h5"
    write_recording(rec, target)
    before = target.read_bytes()
    with pytest.raises(RecordingExistsError, match="--force"):
        write_recording(rec, target)
    assert target.read_bytes() == before
    write_recording(rec, target, force=True)


def test_failed_write_leaves_no_file(short_run: Path, tmp_path: Path,
                                     monkeypatch: pytest.MonkeyPatch) -> None:
    """An exception in the middle of writing leaves neither the target nor a temp file."""
    rec = read_recording(short_run)
    calls = {"n": 0}
    real = h5py.Group.create_dataset

    def flaky(self: h5py.Group, name: str, *args: object, **kwargs: object) -> object:
        calls["n"] += 1
        if calls["n"] == 5:
            raise OSError("disk full (simulated)")
        return real(self, name, *args, **kwargs)

    monkeypatch.setattr(h5py.Group, "create_dataset", flaky)
    with pytest.raises(RecordingError, match="write failed"):
        write_recording(rec, tmp_path / "x.h5")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_killed_run_leaves_no_file_under_the_target_name(tmp_path: Path) -> None:
    """A run killed mid-way (SIGKILL) leaves nothing under the target name."""
    target = tmp_path / "killed.h5"
    # Killed once its progress line shows (the run has started), not after a fixed sleep
    # that a slow import outlasts, or a quick one overshoots: on the Python plant the
    # 60 s task is still running then.
    proc = subprocess.Popen([sys.executable, "-m", "planar_ctrl", "run", "wall", "--controller",
                             "pd", "--backend", "python", "--duration", "60", "--out",
                             str(target)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    assert proc.stderr is not None
    seen = b""
    try:
        deadline = time.monotonic() + 120
        while b"%" not in seen and time.monotonic() < deadline:
            if select.select([proc.stderr], [], [], 1.0)[0]:
                chunk = os.read(proc.stderr.fileno(), 4096)
                if not chunk:
                    break
                seen += chunk
        assert b"%" in seen and proc.poll() is None, seen  # started, and still running
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=60)
    finally:
        proc.kill()
        proc.stderr.close()
    assert proc.returncode == -signal.SIGKILL
    assert not target.exists()


def test_missing_file_is_not_found(tmp_path: Path) -> None:
    """A missing path raises RecordingNotFoundError (a FileNotFoundError)."""
    with pytest.raises(FileNotFoundError, match="no such recording"):
        read_recording(tmp_path / "none.h5")
    with pytest.raises(RecordingNotFoundError):
        read_recording(tmp_path / "none.h5")


def test_corrupt_and_foreign_files_are_typed_errors(short_run: Path, tmp_path: Path) -> None:
    """Garbage, a foreign HDF5 and a truncated copy raise RecordingError naming the file."""
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"not hdf5 at all" * 10)
    with pytest.raises(RecordingError, match=r"junk\.h5: not a readable HDF5"):
        read_recording(junk)
    foreign = tmp_path / "foreign.h5"
    with h5py.File(foreign, "w") as h5:
        h5["t"] = np.zeros(3)
    with pytest.raises(RecordingError, match="not a planar-ctrl recording"):
        read_recording(foreign)
    cut = tmp_path / "cut.h5"
    cut.write_bytes(short_run.read_bytes()[: short_run.stat().st_size // 2])
    with pytest.raises(RecordingError, match=r"cut\.h5"):
        read_recording(cut)


def test_missing_dataset_is_named(short_run: Path, tmp_path: Path) -> None:
    """A recording without a required dataset names the dataset."""
    copy = tmp_path / "nox.h5"
    copy.write_bytes(short_run.read_bytes())
    with h5py.File(copy, "a") as h5:
        del h5["force"]
    with pytest.raises(RecordingError, match=r"missing dataset\(s\) \['force'\]"):
        read_recording(copy)


def test_diverged_run_is_still_recorded(tmp_path: Path) -> None:
    """A diverging run writes the rows before the failure with its error as status."""
    out = tmp_path / "div.h5"
    outcome = run(RunSpec(controller="pd", urdf=str(Path(__file__).parents[1] / "urdf"
                                                   / "planar_3dof_rods.urdf"), duration=1.0),
                  out=out)
    assert outcome.error is not None
    rec = read_recording(out)
    assert rec.status.startswith("diverged at t=")
    assert 0 < rec.samples < 1001
