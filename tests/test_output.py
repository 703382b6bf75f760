"""Output: one naming, folder and write policy for the CLI, run(), sweeps and reproduce."""

from __future__ import annotations

from pathlib import Path

import pytest
from helpers import cli

from planar_ctrl.errors import ConfigError, RecordingError, RecordingExistsError
from planar_ctrl.results.recording import read_recording
from planar_ctrl.runs.output import Output, default_stem, make_folder
from planar_ctrl.runs.run import RunSpec, run

SPEC = RunSpec("free", "pd", duration=0.02)


def test_run_from_python_makes_the_folder_as_the_cli_does(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capfd: pytest.CaptureFixture[str]) -> None:
    """run(spec, out="new/dir/r.h5") creates new/dir, exactly as `run --out new/dir/r.h5`."""
    monkeypatch.chdir(tmp_path)
    outcome = run(SPEC, out="py/dir/r.h5")
    assert outcome.path == Path("py/dir/r.h5") and read_recording("py/dir/r.h5").samples == 21
    res = cli(capfd, "run", "free", "--controller", "pd", "--duration", "0.02",
              "--out", "cli/dir/r.h5", "--quiet", cwd=tmp_path)
    assert res.code == 0, res.err
    assert read_recording(tmp_path / "cli/dir/r.h5").samples == 21


def test_an_existing_file_is_never_overwritten_without_force(tmp_path: Path) -> None:
    """An existing out is a RecordingExistsError before anything runs; force replaces it."""
    out = tmp_path / "r.h5"
    out.write_bytes(b"keep me")
    with pytest.raises(RecordingExistsError, match=r"r\.h5"):
        run(SPEC, out=out)
    assert out.read_bytes() == b"keep me"
    assert run(SPEC, out=out, force=True).path == out and read_recording(out).samples == 21


def test_an_existing_file_exits_2_at_the_cli(tmp_path: Path,
                                             capfd: pytest.CaptureFixture[str]) -> None:
    """The CLI refuses an existing --out with exit 2, the file untouched."""
    out = tmp_path / "r.h5"
    out.write_bytes(b"keep me")
    res = cli(capfd, "run", "free", "--controller", "pd", "--duration", "0.02", "--out", out)
    assert res.code == 2 and "--force" in res.err and out.read_bytes() == b"keep me"


def test_a_run_refused_after_the_folder_was_made_takes_it_away(tmp_path: Path) -> None:
    """A run that fails before writing removes the folders its output made."""
    with pytest.raises(Exception, match="sample"):
        run(RunSpec("free", "pd", dt=100.0), out=tmp_path / "a" / "b" / "r.h5")
    assert list(tmp_path.iterdir()) == []


def test_default_names_are_reserved_and_numbered(tmp_path: Path) -> None:
    """Without a file, runs/<stem>.h5, then -1, -2: each reserved empty at once."""
    outs = [Output.open(stem="free-pd", folder=tmp_path / "runs") for _ in range(3)]
    assert [o.path.name for o in outs] == ["free-pd.h5", "free-pd-1.h5", "free-pd-2.h5"]
    assert all(o.reserved and o.path.stat().st_size == 0 for o in outs)
    for o in reversed(outs):  # the first made the folder: it takes it away, once empty
        o.abandon()
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("controller,stem", [
    ("pd", "wall-pd"), ("my/ctrl.py:MyPD", "wall-MyPD"), ("pkg.mod:A B", "wall-A_B")])
def test_default_stem_names_a_class_by_its_class(controller: str, stem: str) -> None:
    """A class by path or module is named by its class; odd characters become _."""
    assert default_stem("wall", controller) == stem


def test_abandon_keeps_a_written_file(tmp_path: Path) -> None:
    """abandon after a write leaves the recording and its folder alone."""
    out = Output.open(tmp_path / "new" / "r.h5")
    rec = run(SPEC).recording
    assert out.write(rec) == out.path
    out.abandon()
    assert read_recording(out.path).samples == 21


def test_make_folder_refuses_a_file_in_the_way(tmp_path: Path) -> None:
    """A file where the folder should be is a RecordingError naming it."""
    blocker = tmp_path / "f"
    blocker.write_text("x")
    for folder in (blocker, blocker / "sub"):
        with pytest.raises(RecordingError, match=r"/f\b.*cannot create the output folder"):
            make_folder(folder)


def test_an_output_needs_a_file_name() -> None:
    """An empty path is no output."""
    with pytest.raises(RecordingError, match="file name"):
        Output(Path(""))


def test_run_from_python_never_writes_over_its_urdf(tmp_path: Path) -> None:
    """run(spec, out=<its own URDF>, force=True) is refused and the URDF is left as it was."""
    from planar_ctrl.arm.model import bundled_urdf_path

    urdf = tmp_path / "arm.urdf"
    urdf.write_text(bundled_urdf_path().read_text())
    before = urdf.read_bytes()
    with pytest.raises(ConfigError, match="not one of the command's inputs"):
        run(RunSpec("free", "pd", urdf=str(urdf), overrides={"sim.duration": "0.1"}),
            out=urdf, force=True)
    assert urdf.read_bytes() == before
