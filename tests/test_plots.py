"""planar-ctrl report: the paper's figures and tables from a recording alone."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from planar_ctrl.cli import main
from planar_ctrl.cli.report import default_figures_dir
from planar_ctrl.figures import PaperRef, figure_keys, paper_reference
from planar_ctrl.figures._common import thin
from planar_ctrl.runs.run import RunSpec, run

SHORT_WALL = {"scenario.t_approach": 1.0, "scenario.t_wall": 1.0}


@pytest.fixture(scope="module")
def recordings(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Short wall runs of proposed (has tau_f) and pd (has none), written to disk."""
    folder = tmp_path_factory.mktemp("report")
    out = {}
    for name in ("proposed", "pd"):
        path = folder / f"wall-{name}.h5"
        run(RunSpec(scenario="wall", controller=name, overrides=SHORT_WALL), out=path)
        out[name] = path
    return out


@pytest.mark.parametrize("controller", ["proposed", "pd"])
@pytest.mark.slow
def test_report_writes_every_figure(recordings: dict[str, Path], controller: str,
                                    capsys: pytest.CaptureFixture[str]) -> None:
    """report --json writes one PNG per figure key into RUN_figures/ and lists them."""
    path = recordings[controller]
    assert main(["report", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    folder = default_figures_dir(path)
    assert folder == path.parent / f"wall-{controller}_figures"
    keys = figure_keys(3)
    assert [f["key"] for f in out["figures"]] == keys
    for key in keys:
        png = folder / f"{key}.png"
        assert png.is_file()
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert all("Fig. " in f["title"] for f in out["figures"])
    assert out["metrics"]["steps"] == 2000 and out["metrics"]["samples"] == 2001
    notes = {f["key"]: f["note"] for f in out["figures"]}
    if controller == "pd":  # no force part: the tau_f figures say so
        assert all("tau_f" in notes[f"tau_f_joint{j}"] for j in (1, 2, 3))
    else:
        assert not any(notes.values())


@pytest.mark.slow
def test_report_markdown_and_figures_option(recordings: dict[str, Path], tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    """Without --json: Markdown tables with the paper's Table 3; --figures picks the folder."""
    assert main(["report", str(recordings["proposed"]), "--figures", str(tmp_path / "f")]) == 0
    text = capsys.readouterr().out
    assert "Table 3 analogue" in text
    assert "| Angular position (rad) | Start | 0.00039 |" in text
    assert "Fig. 6 analogue: link 1 trajectory (proposed)" in text
    assert sorted(p.stem for p in (tmp_path / "f").glob("*.png")) == sorted(figure_keys(3))


def test_report_no_figures(recordings: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    """--no-figures prints the tables and lists no figure."""
    assert main(["report", str(recordings["pd"]), "--no-figures", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["figures"] == []


def test_report_missing_recording(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A missing file is a planar-ctrl error: exit code 2, one line on stderr."""
    assert main(["report", str(tmp_path / "none.h5")]) == 2
    assert "no such recording" in capsys.readouterr().err


@pytest.mark.parametrize(("kind", "scenario", "controller", "joint", "expected"), [
    ("joint", "wall", "nn-pid", 1, PaperRef(5, True)),
    ("joint", "wall", "proposed", 1, PaperRef(6, True)),
    ("joint", "wall", "proposed", 3, PaperRef(8, True)),
    ("joint", "circle", "proposed", 2, PaperRef(7, False)),
    ("path", "wall", "proposed", 0, PaperRef(9, True)),
    ("path", "circle", "proposed", 0, PaperRef(15, True)),
    ("tau_f", "wall", "proposed", 2, PaperRef(11, True)),
    ("tau_f", "wall", "pd", 1, PaperRef(10, False)),
    ("tau", "wall", "proposed", 0, PaperRef(13, True)),
    ("force_normal", "wall", "proposed", 0, PaperRef(14, True)),
    ("force_x", "circle", "proposed", 0, PaperRef(16, True)),
    ("force_y", "wall", "proposed", 0, PaperRef(17, False)),
    ("joint", "wall", "proposed", 4, None),
])
def test_paper_reference(kind: str, scenario: str, controller: str, joint: int,
                         expected: PaperRef | None) -> None:
    """Each plot maps to the paper's figure number, exact only for the paper's run."""
    assert paper_reference(kind, scenario, controller, joint) == expected


def test_thin_keeps_extremes() -> None:
    """Min/max decimation keeps a one-sample spike and both ends."""
    t = np.linspace(0.0, 20.0, 20001)
    y = np.sin(t)
    y[12345] = 5.0
    tt, yy = thin(t, y, bins=500)
    assert yy.size < 1500
    assert_allclose(yy.max(), 5.0, rtol=0)
    assert_allclose(yy.min(), y.min(), rtol=0)
    assert tt[0] == t[0] and tt[-1] == t[-1]
    assert np.all(np.diff(tt) > 0)
