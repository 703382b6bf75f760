"""Broken recordings: every kind is one clear RecordingError, at the API and the CLI."""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pytest
from helpers import cli

from planar_ctrl.errors import RecordingError
from planar_ctrl.results.recording import read_recording
from planar_ctrl.runs.run import RunSpec, run


@pytest.fixture(scope="module")
def good(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A short recording to break copies of."""
    path = tmp_path_factory.mktemp("rec") / "good.h5"
    run(RunSpec("free", "pd", duration=0.05), out=path)
    return path


def _replace(name: str, value: Any) -> Callable[[h5py.File], None]:
    def edit(h5: h5py.File) -> None:
        del h5[name]
        h5[name] = value
    return edit


def _group(h5: h5py.File) -> None:
    del h5["q"]
    h5.create_group("q")


def _attr(key: str, value: Any) -> Callable[[h5py.File], None]:
    def edit(h5: h5py.File) -> None:
        h5.attrs[key] = value
    return edit


BREAKS: list[tuple[str, Callable[[h5py.File], None], str]] = [
    ("scalar t", _replace("t", 1.0), r"dataset 't' has shape \(\)"),
    ("wrong columns", _replace("x", np.zeros((51, 2))), r"dataset 'x' has shape \(51, 2\); "
                                                          r"\(51, 3\) is needed"),
    ("compound dtype", _replace("f_n", np.zeros(51, dtype=[("a", "f8"), ("b", "i4")])),
     r"dataset 'f_n' has dtype .*numeric array"),
    ("string dtype", _replace("f_n", np.array(["a"] * 51, dtype="S1")), r"dtype \|S1"),
    ("group for a dataset", _group, r"'q' is a Group, not a dataset"),
    ("scenario not an object", _attr("scenario", json.dumps([1, 2])),
     r"attribute 'scenario' is JSON list"),
    ("newer format", _attr("format_version", 99), r"format_version 99 is newer than this "
                                                    r"reader's 1"),
    ("format not an integer", _attr("format_version", "one"), r"format_version 'one' is not "
                                                               r"an integer"),
    ("short signal", lambda h5: h5["controller"].create_dataset("x", data=np.zeros(3)),
     r"signal 'controller/x' has shape \(3,\): 51 rows"),
]


@pytest.mark.parametrize("label,edit,match", BREAKS, ids=[b[0] for b in BREAKS])
def test_broken_recordings_are_refused_in_one_line(good: Path, tmp_path: Path, label: str,
                                                  edit: Callable[[h5py.File], None],
                                                  match: str) -> None:
    """Wrong shapes, dtypes, groups, JSON or versions: a RecordingError naming the thing."""
    bad = tmp_path / "bad.h5"
    shutil.copy(good, bad)
    with h5py.File(bad, "r+") as h5:
        edit(h5)
    with pytest.raises(RecordingError, match=match):
        read_recording(bad)


@pytest.mark.parametrize("command", [["report"], ["replay", "--html"]])
def test_report_and_replay_refuse_a_broken_recording_in_one_line(
        good: Path, tmp_path: Path, command: list[str], capfd: pytest.CaptureFixture[str]) -> None:
    """`report` and `replay --html` exit 2 with one line on a recording with a scalar t."""
    bad = tmp_path / "bad.h5"
    shutil.copy(good, bad)
    with h5py.File(bad, "r+") as h5:
        _replace("t", 1.0)(h5)
    args = [command[0], str(bad), *command[1:]]
    if command[0] == "replay":
        args.append(str(tmp_path / "page.html"))
    res = cli(capfd, *args, cwd=tmp_path)
    assert res.code == 2, res.err
    assert len(res.err.strip().splitlines()) == 1 and "Traceback" not in res.err
    assert "dataset 't' has shape" in res.err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.h5"]
