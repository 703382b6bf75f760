"""The verdict on a run: whether it did its task, beside how the simulation ended.

Every run here is far from the thresholds it is judged by (or cut before round-off decides
its fate), so each assertion holds on any x86-64 CPU.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

from planar_ctrl.choices import QUICK_OVERRIDES
from planar_ctrl.errors import ConfigError
from planar_ctrl.results.metrics import recording_metrics
from planar_ctrl.results.recording import read_recording
from planar_ctrl.results.verdict import VerdictConfig, judge, verdict_cell, verdict_line
from planar_ctrl.runs.plan import RunPlan
from planar_ctrl.runs.run import RunSpec, run
from planar_ctrl.runs.spec import valid_keys
from planar_ctrl.sweep.report import summary_markdown
from tests.helpers import cli

DATA = Path(__file__).resolve().parent / "data"
ARMS: dict[str, dict[str, Any]] = {
    "bundled": {},
    "double_pendulum": {"robot": "double_pendulum"},
    "3R other": {"urdf": str(DATA / "planar_3r_other.urdf"), "tip_frame": "ee"},
}
QUICK_WALL = {k: str(v) for k, v in QUICK_OVERRIDES["wall"].items()}


def _failures(out: Any) -> list[str]:
    return list(out.metrics["task_failures"])


@pytest.mark.parametrize("arm", sorted(ARMS))
def test_pd_never_touches_the_wall(arm: str) -> None:
    """pd completes the quick wall on every arm but its tip never touches: no contact."""
    out = run(RunSpec("wall", "pd", overrides=QUICK_WALL, **ARMS[arm]))
    assert out.completed and out.metrics["status"] == "completed"
    assert float(out.recording.data["f_n"].max()) == 0.0
    assert out.metrics["task_achieved"] is False
    assert _failures(out)[0].startswith("no contact over t = 1.2-2 s")


@pytest.mark.parametrize(("scenario", "controller"), [
    ("wall", "proposed"), ("circle", "proposed"), ("wall", "hybrid")])
def test_force_controllers_do_the_papers_task(scenario: str, controller: str) -> None:
    """The paper's controller (and hybrid) press at F^d and track the whole paper task."""
    out = run(RunSpec(scenario, controller))
    assert out.metrics["task_achieved"] is True, _failures(out)
    assert out.metrics["task_failures"] == []


@pytest.mark.parametrize("controller", ["impedance", "computed-torque"])
def test_position_controllers_in_contact_miss_the_force(controller: str) -> None:
    """Impedance and computed torque touch the wall but press about half of F^d."""
    out = run(RunSpec("wall", controller))
    assert out.metrics["task_achieved"] is False
    (reason,) = _failures(out)
    assert reason.startswith("force error above 10 % of F^d")


def test_a_stopped_run_is_not_achieved() -> None:
    """A run the simulator stopped (a divergence) is never achieved, its status named."""
    out = run(RunSpec("wall", "pd", duration=1.0, max_speed=1e-6))
    assert not out.completed
    assert out.metrics["task_achieved"] is False
    assert _failures(out)[0].startswith("simulation stopped (diverged")


def test_a_run_cut_before_the_task_window_says_so() -> None:
    """--duration 0.2 stops before the wall: "no contact", and why."""
    out = run(RunSpec("wall", "proposed", duration=0.2))
    assert out.metrics["task_achieved"] is False
    assert _failures(out) == ["no contact (the run stops at 0.2 s, before the task window "
                              "12-20 s)"]


@pytest.mark.parametrize("controller", ["computed-torque", "pd-gravity"])
def test_free_space_asks_no_contact(controller: str) -> None:
    """In free space the verdict asks only for tracking and no runaway."""
    out = run(RunSpec("free", controller))
    assert out.metrics["task_achieved"] is True, _failures(out)


def test_thresholds_are_keys_and_travel_with_the_recording(tmp_path: Path) -> None:
    """verdict.force_tol=0.6 accepts impedance's 50 % force error; the recording keeps the
    thresholds, and the verdict recomputed from it is the same."""
    path = tmp_path / "imp.h5"
    out = run(RunSpec("wall", "impedance", overrides={"verdict.force_tol": "0.6"}), out=path)
    assert out.metrics["task_achieved"] is True, _failures(out)
    rec = read_recording(path)
    assert rec.scenario["verdict"]["force_tol"] == 0.6
    again = recording_metrics(rec)
    assert (again["task_achieved"], again["task_failures"]) == (True, [])
    assert "verdict.force_tol" in valid_keys("wall", "pd")


@pytest.mark.parametrize(("key", "value"), [
    ("verdict.force_tol", "0"), ("verdict.force_tol", "-1"), ("verdict.force_tol", "nan"),
    ("verdict.track_tol", "inf"), ("verdict.max_speed", "0"), ("verdict.contact_min", "0"),
    ("verdict.contact_min", "1.5"), ("verdict.settle", "1"), ("verdict.settle", "-0.1"),
    ("verdict.force_tol", "abc")])
def test_bad_thresholds_are_refused(key: str, value: str) -> None:
    """A threshold out of range is a ConfigError naming its key, before any run."""
    with pytest.raises(ConfigError) as info:
        RunPlan.from_spec(RunSpec("wall", "pd", overrides={key: value}))
    assert info.value.key == key


def test_unknown_verdict_key_lists_the_valid_ones() -> None:
    """A misspelt verdict key is refused with the list of keys."""
    with pytest.raises(ConfigError, match=r"verdict\.force_tol"):
        RunPlan.from_spec(RunSpec("wall", "pd", overrides={"verdict.force": "1"}))


def test_verdict_config_checks_types() -> None:
    """VerdictConfig refuses a value that is not a number (a bool included)."""
    with pytest.raises(ConfigError, match=r"verdict\.settle"):
        VerdictConfig(settle=True)
    assert VerdictConfig.from_dict({"force_tol": 0.5, "unknown": 1}).force_tol == 0.5


def test_cli_summary_prints_the_verdict_and_exits_0(capfd: pytest.CaptureFixture[str],
                                                     tmp_path: Path) -> None:
    """run prints one verdict line under the status; a completed run exits 0 whatever it."""
    res = cli(capfd, "run", "wall", "--controller", "pd", "--quiet", "--out", tmp_path / "a.h5",
              *(a for k, v in QUICK_WALL.items() for a in ("--set", f"{k}={v}")))
    assert res.code == 0, res.err
    lines = res.out.splitlines()
    assert lines[0] == "wall with pd: completed"
    assert lines[1].startswith("  task NOT achieved: no contact over t = 1.2-2 s; tracking")


def test_cli_json_has_the_verdict(capfd: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """run --json carries task_achieved (a bool) and task_failures (a list of reasons)."""
    res = cli(capfd, "run", "wall", "--json", "--quiet", "--out", tmp_path / "a.h5")
    assert res.code == 0, res.err
    summary = json.loads(res.out)
    assert summary["task_achieved"] is True and summary["task_failures"] == []


def test_cli_bad_threshold_exits_2(capfd: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """A bad verdict key value is refused in one line, exit 2, nothing written."""
    res = cli(capfd, "run", "wall", "--set", "verdict.force_tol=-1", "--out", tmp_path / "a.h5")
    assert res.code == 2
    assert "verdict.force_tol" in res.err and not (tmp_path / "a.h5").exists()


def test_report_shows_the_verdict(capfd: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """report recomputes the verdict from the recording and prints it in its table."""
    path = tmp_path / "pd.h5"
    run(RunSpec("wall", "pd", overrides=QUICK_WALL), out=path)
    res = cli(capfd, "report", path, "--no-figures")
    assert res.code == 0, res.err
    assert "| verdict | task NOT achieved: no contact over t = 1.2-2 s" in res.out


def _rows(n: int, seed: int) -> dict[str, np.ndarray]:
    """Synthetic rows of a 2-joint run over [0, 2] s: exact tracking, F^d = 10 N from 1 s."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 2.0, n)
    x = np.column_stack([rng.uniform(1, 2, n), rng.uniform(0, 1, n), np.zeros(n)])
    fd = np.where(t >= 1.0, 10.0, 0.0)
    v_ref = rng.uniform(-0.5, 0.5, (n, 2))
    return {"t": t, "q": np.zeros((n, 2)), "v": v_ref.copy(), "v_ref": v_ref, "x": x,
            "x_ref": x.copy(), "tau": np.zeros((n, 2)), "f_n": fd.copy(), "f_n_ref": fd}


EVENTS = {"start": 1.0, "stop": 2.0}


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_judge_on_synthetic_rows(seed: int) -> None:
    """judge: an exact run passes; each requirement broken alone is the first reason given
    (and the only one, but for lost contact, which also costs force)."""
    d = _rows(201, seed)
    assert judge(d, EVENTS) == (True, ())
    cases: dict[str, tuple[str, Any]] = {
        "force error above 10 %": ("f_n", lambda a: np.where(a > 0, 8.0, 0.0)),
        "contact held for": ("f_n", lambda a: np.where(np.arange(a.size) % 2, a, 0.0)),
        "no contact over": ("f_n", np.zeros_like),
        "tracking error above 0.02 m": ("x", lambda a: a + np.array([0.03, 0.0, 0.0])),
        "joint speed": ("v", lambda a: a + 7.0),
        "non-finite state": ("q", lambda a: np.where(np.arange(a.shape[0])[:, None] == 9,
                                                     math.nan, a))}
    for head, (key, change) in cases.items():
        broken = {**d, key: change(d[key])}
        done = judge(broken, EVENTS)
        assert not done.achieved and done.failures[0].startswith(head), done
        assert len(done.failures) == (2 if head == "contact held for" else 1), done


def test_judge_scales_tracking_and_skips_contact_off_surface() -> None:
    """The tracking bound scales with the task; a task without a surface asks no contact."""
    d = _rows(201, 3)
    off = {**d, "x": d["x"] + np.array([0.01, 0.0, 0.0]), "f_n": np.zeros(201)}
    assert judge(off, EVENTS, contact=False) == (True, ())
    assert judge(off, EVENTS, contact=False, scale=0.25).failures[0].startswith(
        "tracking error above 0.005 m")
    assert judge(d, EVENTS, VerdictConfig(settle=0.5), status="diverged at t=1 s").failures == (
        "simulation stopped (diverged at t=1 s)",)


def test_verdict_cells_and_lines() -> None:
    """The one-line summary and the short table cell, from the metrics or a sweep column."""
    assert verdict_line({"task_achieved": True, "task_failures": []}) == "task achieved"
    assert verdict_line({}).startswith("task: no verdict")
    assert verdict_cell(False, ["no contact over t", "tracking error above 1 m"]) == \
        "no: no contact, tracking"
    assert verdict_cell(False, "joint speed 9 rad/s; force error above") == "no: runaway, force"
    assert verdict_cell(True) == "yes" and verdict_cell(None) == "–"


def test_sweep_rows_and_summary_carry_the_verdict() -> None:
    """A sweep row holds the reasons as one text column; the summary counts achieved runs."""
    from planar_ctrl.sweep.grid import RunPoint
    from planar_ctrl.sweep.task import make_row

    point = RunPoint("0" * 16, "wall", "pd", (), (), None, "tip")
    row = make_row(point, "completed", metrics={"task_achieved": False,
                                                "task_failures": ["no contact", "tracking"]})
    assert row["task_achieved"] is False and row["task_failures"] == "no contact; tracking"
    df = pd.DataFrame([{"controller": "pd", "x": 1.0, "status": "completed",
                        "task_achieved": False, "m": 1.0},
                       {"controller": "pd", "x": 1.0, "status": "completed",
                        "task_achieved": True, "m": 2.0}])
    text = summary_markdown(df, "x", ["m"], "controller")
    assert "| task achieved |" in text.splitlines()[0]
    assert text.splitlines()[2].startswith("| pd | 1 | 2 | 2 | 0 | 0 | 1 |")
