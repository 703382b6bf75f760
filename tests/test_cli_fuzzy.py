"""``planar-ctrl fuzzy export|surface`` through a local parser and through ``main``."""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from planar_ctrl.cli import fuzzy as cli_fuzzy
from planar_ctrl.fuzzy import from_fis, table1_system, table2_system, to_json

SYSTEMS = {1: table1_system(), 2: table2_system()}


def run(argv: list[str]) -> int:
    """Parse with a parser holding only our sub-command, then call the handler."""
    parser = argparse.ArgumentParser(prog="planar-ctrl")
    sub = parser.add_subparsers(dest="command", required=True)
    cli_fuzzy.add_parser(sub)
    args = parser.parse_args(argv)
    return int(args.func(args))


@pytest.mark.parametrize("table", [1, 2])
def test_export_json_stdout(table: int, capsys: pytest.CaptureFixture[str]) -> None:
    """export --format json prints exactly to_json of the table's system."""
    assert run(["fuzzy", "export", "--table", str(table), "--format", "json"]) == 0
    assert json.loads(capsys.readouterr().out) == to_json(SYSTEMS[table])


@pytest.mark.parametrize("table", [1, 2])
def test_export_fis_to_file(table: int, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """export --format fis --out writes .fis text that parses back to the system."""
    out = tmp_path / f"t{table}.fis"
    argv = ["fuzzy", "export", "--table", str(table), "--format", "fis", "--out", str(out)]
    assert run(argv) == 0
    assert capsys.readouterr().out.strip() == str(out)
    text = out.read_text()
    assert text.startswith("[System]\nName='planar_ctrl_table") and "Type='mamdani'" in text
    assert from_fis(text) == SYSTEMS[table]


def test_export_defaults_to_json(capsys: pytest.CaptureFixture[str]) -> None:
    """Without --format the export is JSON."""
    assert run(["fuzzy", "export", "--table", "1"]) == 0
    assert json.loads(capsys.readouterr().out)["defuzzifier"] == "centroid"


@pytest.mark.parametrize(("table", "k"), [(1, 2), (1, 7), (2, 5)])
def test_surface_json(table: int, k: int, capsys: pytest.CaptureFixture[str]) -> None:
    """surface --json gives K e/de values over the universe and out[i][j] = f(e[i], de[j])."""
    assert run(["fuzzy", "surface", "--table", str(table), "--points", str(k), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert set(d) == {"e", "de", "out"}
    s = SYSTEMS[table]
    assert_array_equal(d["e"], np.linspace(*s.inputs[0].universe, k))
    assert_array_equal(d["de"], np.linspace(*s.inputs[1].universe, k))
    assert np.shape(d["out"]) == (k, k)
    assert d["out"][0][k - 1] == s.evaluate(d["e"][0], d["de"][k - 1])
    assert d["out"][k - 1][0] == s.evaluate(d["e"][k - 1], d["de"][0])


def test_surface_json_to_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """surface --json --out writes the JSON to the file and prints its path."""
    out = tmp_path / "s.json"
    assert run(["fuzzy", "surface", "--table", "2", "--points", "3", "--json", "--out",
                str(out)]) == 0
    assert capsys.readouterr().out.strip() == str(out)
    assert np.shape(json.loads(out.read_text())["out"]) == (3, 3)


def test_surface_png(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """surface without --json saves a PNG and prints its path."""
    out = tmp_path / "surf.png"
    assert run(["fuzzy", "surface", "--table", "1", "--points", "9", "--out", str(out)]) == 0
    assert capsys.readouterr().out.strip() == str(out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_surface_png_default_name(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                  capsys: pytest.CaptureFixture[str]) -> None:
    """Without --out the PNG goes to fuzzy-table<N>-surface.png in the working directory."""
    monkeypatch.chdir(tmp_path)
    assert run(["fuzzy", "surface", "--table", "2", "--points", "4"]) == 0
    assert capsys.readouterr().out.strip() == "fuzzy-table2-surface.png"
    assert (tmp_path / "fuzzy-table2-surface.png").stat().st_size > 1000


@pytest.mark.parametrize(
    ("argv", "match"),
    [(["fuzzy", "export", "--table", "3"], r"invalid choice: 3 \(choose from 1, 2\)"),
     (["fuzzy", "surface", "--table", "1", "--points", "1"],
      r"1 is out of range \(allowed: 2\.\.2001\)"),
     (["fuzzy", "surface", "--table", "1", "--points", "abc"], r"'abc' is not an integer"),
     (["fuzzy", "export", "--table", "1", "--format", "xml"], r"invalid choice: 'xml'"),
     (["fuzzy"], r"required: SUBCOMMAND|the following arguments are required")],
)
def test_bad_arguments_exit_2(argv: list[str], match: str,
                              capsys: pytest.CaptureFixture[str]) -> None:
    """Bad values are argparse errors (exit 2) that name the allowed values."""
    with pytest.raises(SystemExit) as exc:
        run(argv)
    assert exc.value.code == 2
    assert re.search(match, capsys.readouterr().err)


def _main() -> object:
    cli = pytest.importorskip("planar_ctrl.cli")
    if not hasattr(cli, "main"):
        pytest.skip("planar_ctrl.cli.main does not exist yet")
    return cli.main


def test_main_export_and_surface(capsys: pytest.CaptureFixture[str]) -> None:
    """The full CLI (planar_ctrl.cli.main) dispatches to our handlers."""
    main = _main()
    assert main(["fuzzy", "export", "--table", "2"]) == 0  # type: ignore[operator]
    assert json.loads(capsys.readouterr().out) == to_json(SYSTEMS[2])
    assert main(["fuzzy", "surface", "--table", "1", "--points", "3", "--json"]) == 0  # type: ignore[operator]
    assert np.shape(json.loads(capsys.readouterr().out)["out"]) == (3, 3)


def test_main_unwritable_out_is_error_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """An unwritable --out becomes a planar-ctrl error: exit 2 and one line on stderr."""
    main = _main()
    bad = tmp_path / "missing-dir" / "x.json"
    assert main(["fuzzy", "export", "--table", "1", "--out", str(bad)]) == 2  # type: ignore[operator]
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--out" in err[0] and "writable" in err[0]


def test_main_bad_table_exits_2(capsys: pytest.CaptureFixture[str]) -> None:
    """Through main, --table 3 is an argparse error with exit code 2."""
    main = _main()
    with pytest.raises(SystemExit) as exc:
        main(["fuzzy", "surface", "--table", "3", "--points", "5"])  # type: ignore[operator]
    assert exc.value.code == 2
    assert "choose from 1, 2" in capsys.readouterr().err


def test_out_files_are_never_overwritten_without_force(tmp_path: Path) -> None:
    """`fuzzy export/surface --out` refuse an existing file (exit 2) and replace it with --force."""
    from planar_ctrl.cli import main

    out = tmp_path / "t1.json"
    out.write_text("mine")
    assert main(["fuzzy", "export", "--table", "1", "--out", str(out)]) == 2
    assert out.read_text() == "mine"
    assert main(["fuzzy", "export", "--table", "1", "--out", str(out), "--force"]) == 0
    assert out.read_text() != "mine"
    png = tmp_path / "s.png"
    png.write_bytes(b"mine")
    assert main(["fuzzy", "surface", "--table", "2", "--points", "5", "--out", str(png)]) == 2
    assert png.read_bytes() == b"mine"


def test_unknown_figure_extension_is_one_line(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    """A surface --out with an unknown extension lists the allowed ones (no traceback)."""
    from planar_ctrl.cli import main

    assert main(["fuzzy", "surface", "--table", "1", "--out", str(tmp_path / "s.xyz")]) == 2
    err = capsys.readouterr().err
    assert "a file name ending in one of" in err and ".png" in err
    assert not list(tmp_path.iterdir())  # no temporary file left behind
