"""Concurrent and failing writers: no name taken twice, nothing left behind, the user's umask."""

from __future__ import annotations

import os
import signal
import stat
import subprocess
import sys
from pathlib import Path

import pytest
from helpers import cli

ROOT = Path(__file__).resolve().parents[1]


def _process(cwd: Path, *args: str) -> subprocess.Popen[str]:
    """`python -m planar_ctrl ARGS` started in its own process (for concurrent runs)."""
    # The caller's PYTHONPATH kept after tests/: the checkout under test, not whatever
    # planar_ctrl is installed.
    paths = [str(ROOT / "tests"), *filter(None, [os.environ.get("PYTHONPATH")])]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(paths)}
    return subprocess.Popen([sys.executable, "-m", "planar_ctrl", *args], cwd=cwd, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.mark.slow
def test_two_runs_started_together_get_two_default_names(tmp_path: Path) -> None:
    """Two `run` with the default output, started at once, both succeed with their own file."""
    procs = [_process(tmp_path, "run", "free", "--controller", "pd", "--duration", "0.3",
                      "--quiet") for _ in range(2)]
    for p in procs:
        _, err = p.communicate(timeout=120)
        assert p.returncode == 0, err
    files = sorted(f.name for f in (tmp_path / "runs").iterdir())
    assert files == ["free-pd-1.h5", "free-pd.h5"]
    assert all((tmp_path / "runs" / f).stat().st_size > 1000 for f in files)


def test_a_failed_run_leaves_no_reservation(tmp_path: Path,
                                            capfd: pytest.CaptureFixture[str]) -> None:
    """A run whose controller fails at its first step removes its default name's reservation."""
    res = cli(capfd, "run", "free", "--controller", "helpers:WrongShape", "--duration", "0.3",
              "--quiet", cwd=tmp_path)
    assert res.code == 2 and "wrong-shape" in res.err
    assert list(tmp_path.iterdir()) == []  # nor the runs/ folder it made


@pytest.mark.parametrize("umask", [0o022, 0o077, 0o002])
def test_recordings_follow_the_umask(tmp_path: Path, capfd: pytest.CaptureFixture[str],
                                     umask: int) -> None:
    """A recording gets 0666 & ~umask, like any file the user writes (not mkstemp's 0600)."""
    out = tmp_path / "r.h5"
    previous = os.umask(umask)
    try:
        res = cli(capfd, "run", "free", "--controller", "pd", "--duration", "0.1", "--quiet",
                  "--out", out, cwd=tmp_path)
    finally:
        os.umask(previous)
    assert res.code == 0, res.err
    assert stat.S_IMODE(out.stat().st_mode) == 0o666 & ~umask


def test_a_name_too_long_is_refused_before_the_run(tmp_path: Path,
                                                   capfd: pytest.CaptureFixture[str]) -> None:
    """A name over NAME_MAX (256 bytes) is refused up front: exit 2, nothing run."""
    out = tmp_path / ("a" * 253 + ".h5")
    res = cli(capfd, "run", "wall", "--controller", "pd", "--quiet", "--out", out, cwd=tmp_path)
    assert res.code == 2 and "the name is too long" in res.err
    assert len(res.err.strip().splitlines()) == 1 and not any(tmp_path.iterdir())


@pytest.mark.parametrize("length", [200, 241, 252])
def test_a_legal_long_name_is_written(tmp_path: Path, length: int,
                                      capfd: pytest.CaptureFixture[str]) -> None:
    """Any name that fits NAME_MAX is written: a long one's temporary twin is named by a hash."""
    from planar_ctrl.files import write_new

    out = tmp_path / ("a" * (length - 3) + ".h5")
    res = cli(capfd, "run", "free", "--controller", "pd", "--duration", "0.01", "--quiet",
              "--out", out, cwd=tmp_path)
    assert res.code == 0, res.err
    assert [p.name for p in tmp_path.iterdir()] == [out.name] and out.stat().st_size > 1000
    write_new(out, lambda tmp: tmp.write_text("x"), force=True, suffix=".html")
    assert out.read_text() == "x" and [p.name for p in tmp_path.iterdir()] == [out.name]


def test_a_write_that_fails_after_the_run_keeps_the_result(tmp_path: Path,
                                                           monkeypatch: object) -> None:
    """If writing fails after the simulation, the recording is kept in the temp folder, named."""
    import pytest

    from planar_ctrl.errors import RecordingError
    from planar_ctrl.results import recording
    from planar_ctrl.results.recording import read_recording
    from planar_ctrl.runs import run as run_mod

    real = recording.write_recording
    target = tmp_path / "r.h5"

    def flaky(rec: object, path: object, *, force: bool = False) -> Path:
        if Path(str(path)) == target:
            raise RecordingError(str(path), "write failed: [Errno 28] No space left on device")
        return real(rec, path, force=force)  # type: ignore[arg-type]

    monkeypatch.setattr(recording, "write_recording", flaky)  # type: ignore[attr-defined]
    with pytest.raises(RecordingError, match=r"No space left.*the run was kept at (\S+)") as info:
        run_mod.run(run_mod.RunSpec("free", "pd", duration=0.1), out=target)
    kept = Path(str(info.value).rsplit("kept at ", 1)[1])
    try:
        assert read_recording(kept).samples == 101
    finally:
        kept.unlink()


def test_runs_that_cannot_fit_are_refused_before_any_work() -> None:
    """A step count below 2 or a run beyond half the memory is a ConfigError naming the keys."""
    import pytest

    from planar_ctrl.errors import ConfigError
    from planar_ctrl.runs.run import RunSpec, run

    with pytest.raises(ConfigError, match=r"sim.dt=100.0: allowed a step short enough for 2 "
                                          r"steps \(3 samples\).*makes 0"):
        run(RunSpec("wall", "pd", dt=100.0))
    with pytest.raises(ConfigError, match=r"sim.duration=1e\+08 s at sim.dt=0.001 s is "
                                          r"1e\+11 steps.*half of this machine's memory"):
        run(RunSpec("wall", "pd", duration=1e8))


def test_negative_seeds_are_refused_at_the_cli(tmp_path: Path,
                                               capfd: pytest.CaptureFixture[str]) -> None:
    """`sweep --seed -1` and `jacobian-check --seed -1` exit 2 before any work."""
    for args in (["jacobian-check", "--seed", "-1"],
                 ["sweep", "wall", "--grid", "sim.duration=0.1", "--seed", "-1", "--out",
                  str(tmp_path / "s.csv")]):
        res = cli(capfd, *args, cwd=tmp_path)
        assert res.code == 2 and "-1" in res.err, res.err
    assert list(tmp_path.iterdir()) == []


def test_a_write_killed_midway_is_cleaned_by_the_next(tmp_path: Path,
                                                       capfd: pytest.CaptureFixture[str]) -> None:
    """A SIGKILL during the HDF5 write leaves a temp; the next write there removes it."""
    import signal
    import time

    out = tmp_path / "r.h5"
    # The writer dies at its flush, as a SIGKILL would take it: its temporary stays behind.
    script = ("import os, signal\nimport h5py\n"
              "def die(self):\n    os.kill(os.getpid(), signal.SIGKILL)\n"
              "h5py.File.flush = die\n"
              "from planar_ctrl.runs.run import RunSpec, run\n"
              f"run(RunSpec('free', 'pd', duration=0.1), out={str(out)!r})\n")
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120, check=False)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    stale = list(tmp_path.glob(".r.h5.*.tmp"))
    assert len(stale) == 1 and not out.exists()
    time.sleep(0.1)
    res = cli(capfd, "run", "free", "--controller", "pd", "--duration", "0.1", "--quiet",
              "--out", out, cwd=tmp_path)
    assert res.code == 0 and out.exists(), res.err
    assert list(tmp_path.glob(".r.h5.*.tmp")) == []


def test_save_runs_never_overwrites_an_earlier_sweeps_recordings(
        tmp_path: Path, scheduler: str, capfd: pytest.CaptureFixture[str]) -> None:
    """A second `sweep --save-runs DIR` over the same runs is refused without --force/--resume."""
    args = ["sweep", "free", "--controller", "pd", "--grid", "sim.duration=0.05",
            "--scheduler", scheduler, "--quiet", "--save-runs", str(tmp_path / "runs")]
    first = cli(capfd, *args, "--out", tmp_path / "a.csv", cwd=tmp_path)
    assert first.code == 0, first.err
    saved = {f: f.stat().st_mtime_ns for f in (tmp_path / "runs").iterdir()}
    assert len(saved) == 1
    second = cli(capfd, *args, "--out", tmp_path / "b.csv", cwd=tmp_path)
    assert second.code == 2 and "already holds the recordings" in second.err
    assert {f: f.stat().st_mtime_ns for f in (tmp_path / "runs").iterdir()} == saved
    assert not (tmp_path / "b.csv").exists()


def test_ctrl_c_during_an_import_that_swallows_it_still_stops(tmp_path: Path,
                                                              monkeypatch: object) -> None:
    """A Ctrl-C inside yourdfpy's import (trimesh guards imports with `except BaseException`)
    is raised once the import is done, not lost."""
    import pytest

    from planar_ctrl.arm import urdf_check

    (tmp_path / "yourdfpy.py").write_text(
        "import os, signal, time\n"
        "FAKE = True\n"
        "try:  # as trimesh guards its optional imports\n"
        "    os.kill(os.getpid(), signal.SIGINT)\n"
        "    for _ in range(100):  # time for the handler to run, however late it is delivered\n"
        "        time.sleep(0.01)\n"
        "except BaseException:\n"
        "    pass\n")
    monkeypatch.syspath_prepend(str(tmp_path))  # type: ignore[attr-defined]
    monkeypatch.delitem(sys.modules, "yourdfpy", raising=False)  # type: ignore[attr-defined]
    # A Ctrl-C at a terminal reaches Python's default handler; an earlier test in this
    # process must not decide that.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            urdf_check._import_yourdfpy()
        assert getattr(sys.modules.get("yourdfpy"), "FAKE", False), "the fake was not imported"
    finally:
        signal.signal(signal.SIGINT, previous)
        sys.modules.pop("yourdfpy", None)  # the fake; monkeypatch restores the real one
