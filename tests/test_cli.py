"""Tests of the planar-ctrl command line (run, ik, jacobian-check, errors)."""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import pytest
from helpers import cli

from planar_ctrl.cli import build_parser, main
from planar_ctrl.results.recording import DATASETS

DATA = Path(__file__).resolve().parent / "data"


def test_run_wall_pd_writes_a_complete_recording(tmp_path: Path,
                                                 capfd: pytest.CaptureFixture[str]) -> None:
    """`run wall --controller pd --json` writes every dataset and prints the summary keys."""
    out = tmp_path / "wall.h5"
    res = cli(capfd, "run", "wall", "--controller", "pd", "--duration", "1", "--out", out,
              "--json", "--quiet")
    assert res.code == 0, res.err
    summary = json.loads(res.out)
    for key in ("status", "steps", "wall_seconds", "max_abs_joint_error", "max_abs_force_error",
                "recording", "rtf"):
        assert key in summary
    assert summary["status"] == "completed"
    assert summary["steps"] == 1000 and summary["samples"] == 1001
    with h5py.File(out, "r") as h5:
        assert all(name in h5 for name in DATASETS)
        assert h5.attrs["integrator"] == "rk4"


@pytest.mark.parametrize("duration,dt,steps", [("0.05", "0.001", 50), ("0.05", "0.0005", 100),
                                               ("1.5", "0.01", 150)])
def test_duration_is_what_the_summary_reports(tmp_path: Path, duration: str, dt: str, steps: int,
                                              capfd: pytest.CaptureFixture[str]) -> None:
    """--duration T --dt h: T/h steps, T/h + 1 samples, T simulated seconds, t[-1] = T."""
    out = tmp_path / "short.h5"
    # gains=auto: the paper's gains are stable only near dt = 1 ms
    res = cli(capfd, "run", "free", "--controller", "pd", "--duration", duration, "--dt", dt,
              "--set", "sim.gains=auto", "--out", out, "--json", "--quiet")
    assert res.code == 0, res.err
    summary = json.loads(res.out)
    assert summary["steps"] == steps and summary["samples"] == steps + 1
    assert summary["simulated_seconds"] == pytest.approx(float(duration), rel=1e-12)
    with h5py.File(out, "r") as h5:
        assert h5["t"].shape == (steps + 1,)
        assert h5["t"][-1] == pytest.approx(float(duration), rel=1e-12)
    text = cli(capfd, "run", "free", "--controller", "pd", "--duration", duration, "--dt", dt,
               "--set", "sim.gains=auto", "--out", tmp_path / "b.h5", "--quiet")
    assert text.code == 0, text.err
    assert f"{float(duration):g} s simulated: {steps} steps, {steps + 1} samples" in text.out


def test_default_output_never_overwrites(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Without --out, each run gets a new numbered file under runs/."""
    monkeypatch.chdir(tmp_path)
    for _ in range(2):
        assert main(["run", "free", "--controller", "pd", "--duration", "0.05", "--quiet"]) == 0
    assert sorted(p.name for p in (tmp_path / "runs").iterdir()) == ["free-pd-1.h5", "free-pd.h5"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["run", "walls"], "invalid choice: 'walls'"),
        (["run", "wall", "--controller", "nope"], "pd-gravity"),
        (["run", "wall", "--set", "bogus=1"], "env.k_e"),
        (["run", "wall", "--set", "nokey"], "KEY=VALUE"),
        (["run", "wall", "--dt", "-0.001"], "--dt"),
        (["run", "wall", "--payload", "-1"], "--payload"),
        (["run", "wall", "--set", "env.k_e=-5"], "env.k_e"),
        (["run", "wall", "--set", "payload=-2"], "payload"),
        (["run", "wall", "--integrator", "rk45"], "invalid choice"),
        (["ik", "nan", "0", "0"], "must be finite"),
        (["jacobian-check", "--samples", "0"], ">= 1"),
    ],
)
def test_bad_input_exits_2_with_one_clear_line(args: list[str], message: str, tmp_path: Path,
                                               capfd: pytest.CaptureFixture[str]) -> None:
    """Bad arguments exit with code 2 and a message naming the valid values, no traceback."""
    res = cli(capfd, *args, "--quiet", cwd=tmp_path) if args[0] == "run" else cli(
        capfd, *args, cwd=tmp_path)
    assert res.code == 2, res.err
    assert message in res.err
    assert "Traceback" not in res.err
    assert list(tmp_path.iterdir()) == []


def test_existing_out_needs_force(tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    """An existing --out is refused (exit 2) and accepted with --force."""
    out = tmp_path / "r.h5"
    out.write_bytes(b"keep me")
    res = cli(capfd, "run", "free", "--controller", "pd", "--duration", "0.05", "--out", out)
    assert res.code == 2 and "--force" in res.err
    assert out.read_bytes() == b"keep me"
    assert main(["run", "free", "--controller", "pd", "--duration", "0.05", "--out", str(out),
                 "--force", "--quiet"]) == 0


def test_ik_prints_q_and_reports_unreachable(capsys: pytest.CaptureFixture[str]) -> None:
    """`ik --json` prints q; an unreachable target exits non-zero with the error on stderr."""
    assert main(["ik", "1.95", "0.05", "0", "--json"]) == 0
    q = json.loads(capsys.readouterr().out)["q"]
    assert len(q) == 3
    assert main(["ik", "3", "0", "0"]) == 2
    err = capsys.readouterr().err
    assert "unreachable" in err and "annulus" in err


def test_ik_on_a_user_urdf(capsys: pytest.CaptureFixture[str]) -> None:
    """`ik --urdf` works on another arm with its own tip frame."""
    assert main(["ik", "1.0", "0.8", "0.5", "--urdf", str(DATA / "planar_3r_other.urdf"),
                 "--tip-frame", "ee", "--elbow", "down", "--json"]) == 0
    assert len(json.loads(capsys.readouterr().out)["q"]) == 3


@pytest.mark.parametrize("urdf", [None, "planar_3r_other.urdf"])
def test_jacobian_check_json(urdf: str | None, capsys: pytest.CaptureFixture[str]) -> None:
    """`jacobian-check --json` reports per-entry errors; the printed form fails rows 1-2."""
    args = ["jacobian-check", "--samples", "50", "--json"]
    if urdf:
        args += ["--urdf", str(DATA / urdf), "--tip-frame", "ee"]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["samples"] == 50
    assert len(out["printed_max_abs_error"]) == 3 and len(out["printed_max_abs_error"][0]) == 2
    assert out["printed_agrees"][0] == [False, False]
    if urdf is None:
        assert out["printed_agrees"][2] == [True, True]
        assert max(max(r) for r in out["corrected_max_abs_error"]) < 1e-9


def test_help_on_every_command() -> None:
    """Every sub-command answers --help with exit code 0."""
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    names = list(sub.choices)  # type: ignore[union-attr]
    assert {"run", "ik", "jacobian-check"} <= set(names)
    for name in names:
        with pytest.raises(SystemExit) as info:
            parser.parse_args([name, "--help"])
        assert info.value.code == 0
