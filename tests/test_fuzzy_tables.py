"""The paper's rule tables: verbatim transcription and the systems built from them."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from planar_ctrl.errors import FuzzyError
from planar_ctrl.fuzzy import (
    TABLE1,
    TABLE1_TERMS,
    TABLE2,
    TABLE2_INPUT_TERMS,
    TABLE2_OUTPUT_TERMS,
    Trapezoid,
    Triangle,
    rules_from_table,
    table1_system,
    table2_system,
)

PAPER = (Path(__file__).resolve().parents[1].parent / "shared" / "paper"
         / "impedance-fuzzy-nn-3dof.txt")


def parse_table(caption: str) -> tuple[list[str], list[str], list[list[str]]]:
    """Header terms, row terms and cells of the table whose caption line starts with ``caption``."""
    if not PAPER.is_file():
        pytest.skip(f"paper text not found at {PAPER} (shared/paper/ is not beside this checkout)")
    lines = PAPER.read_text(encoding="utf-8").splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith(caption))
    header_at = next(i for i in range(start + 1, len(lines)) if "setminus" in lines[i])
    # Cells are tab-separated; the first header cell is the LaTeX "e \ Δe" label.
    header = [c.strip() for c in lines[header_at].split("\t")[1:]]
    rows, cells = [], []
    for ln in lines[header_at + 1:]:
        parts = [c.strip() for c in ln.split("\t")]
        if len(parts) != len(header) + 1:
            break
        rows.append(parts[0])
        cells.append(parts[1:])
    return header, rows, cells


def test_table1_matches_paper_verbatim() -> None:
    """TABLE1 and its term order equal Table 1 parsed out of the paper text."""
    header, rows, cells = parse_table("Table 1:")
    assert header == list(TABLE1_TERMS)
    assert rows == list(TABLE1_TERMS)
    assert cells == [list(r) for r in TABLE1]


def test_table2_matches_paper_verbatim() -> None:
    """TABLE2, its input terms and its output terms equal Table 2 parsed from the paper."""
    header, rows, cells = parse_table("Table 2:")
    assert header == list(TABLE2_INPUT_TERMS)
    assert rows == list(TABLE2_INPUT_TERMS)
    assert cells == [list(r) for r in TABLE2]
    assert {c for r in cells for c in r} == set(TABLE2_OUTPUT_TERMS)


@pytest.mark.parametrize(
    ("factory", "n_rules", "out_name", "out_range"),
    [(table1_system, 49, "u", (-1.0, 1.0)), (table2_system, 25, "gain", (0.0, 1.0))],
)
def test_factories_build_expected_systems(
    factory: object, n_rules: int, out_name: str, out_range: tuple[float, float]
) -> None:
    """Factories give 2 normalised inputs, the named output, one rule per table cell."""
    s = factory()  # type: ignore[operator]
    assert [v.name for v in s.inputs] == ["e", "de"]
    assert all(v.universe == (-1.0, 1.0) for v in s.inputs)
    assert (s.output.name, s.output.universe) == (out_name, out_range)
    assert len(s.rules) == n_rules
    assert s.uses_fast_centroid


@pytest.mark.parametrize("factory", [table1_system, table2_system])
def test_shapes_follow_the_paper(factory: object) -> None:
    """NB/PB are trapezoids, inner sets triangles; Table 2's output ZE is a triangle."""
    s = factory()  # type: ignore[operator]
    for v in (*s.inputs, s.output):
        for t in v.terms:
            want = Trapezoid if t.name in ("NB", "PB") else Triangle
            assert isinstance(t.mf, want), (v.name, t.name)


def test_rules_follow_table_cells() -> None:
    """Rule (e=row, de=col) of the Table 1 system has consequent TABLE1[row][col]."""
    s = table1_system()
    lookup = {r.antecedent: r.consequent for r in s.rules}
    for i, a in enumerate(TABLE1_TERMS):
        for j, b in enumerate(TABLE1_TERMS):
            assert lookup[(a, b)] == TABLE1[i][j]


def test_custom_ranges_scale_breakpoints() -> None:
    """Custom universes rescale every breakpoint; the output scales with the output universe."""
    s = table1_system(e_range=(-2.0, 2.0), de_range=(-10.0, 10.0), out_range=(-5.0, 5.0))
    assert s.inputs[0].term("PS").mf == Triangle(0.0, 0.5, 1.0)
    assert s.inputs[1].term("NB").mf == Trapezoid(-10.0, -10.0, -7.5, -5.0)
    base = table1_system()
    assert abs(s.evaluate(0.6, 3.0) - 5.0 * base.evaluate(0.3, 0.3)) < 1e-12
    g = table2_system(out_range=(0.0, 4.0))
    assert abs(g.evaluate(0.1, 0.2) - 4.0 * table2_system().evaluate(0.1, 0.2)) < 1e-12


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"e_range": (1.0, -1.0)}, r"e universe \(1\.0, -1\.0\) is empty"),
     ({"out_range": (0.0, float("inf"))}, r"u universe .* not finite")],
)
def test_factory_rejects_bad_ranges(kwargs: dict[str, tuple[float, float]], match: str) -> None:
    """A factory given an empty or infinite range raises FuzzyError naming the variable."""
    with pytest.raises(FuzzyError, match=match):
        table1_system(**kwargs)


def test_rules_from_table_checks_shape() -> None:
    """rules_from_table rejects a table whose shape does not match the term lists."""
    with pytest.raises(FuzzyError, match=r"rule table must be 2x2"):
        rules_from_table(("A", "B"), ("A", "B"), (("A", "B"), ("A",)))


def test_missing_paper_skips_with_reason(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """Where the paper text is absent, the parser skips and says the file was not found."""
    monkeypatch.setattr(sys.modules[__name__], "PAPER", tmp_path / "absent.txt")
    with pytest.raises(pytest.skip.Exception, match=r"paper text not found at .*absent\.txt"):
        parse_table("Table 1:")
