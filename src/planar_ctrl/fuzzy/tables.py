"""The paper's rule tables (Tables 1 and 2) and the systems built from them.

The tables are transcribed verbatim from the paper (rows: e, columns: Δe).
The paper gives no breakpoints, only the shapes: triangles for the inner
sets, trapezoids for NB and PB.  Ours are uniform Ruspini partitions of
normalised universes (see :func:`uniform_partition` and docs/paper-notes.md, "Tables 1-2").
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from planar_ctrl.errors import FuzzyError
from planar_ctrl.fuzzy.engine import FuzzySystem, Rule
from planar_ctrl.fuzzy.membership import (
    MembershipFunction,
    Shape,
    Term,
    Trapezoid,
    Triangle,
    Variable,
)

__all__ = [
    "TABLE1",
    "TABLE1_TERMS",
    "TABLE2",
    "TABLE2_INPUT_TERMS",
    "TABLE2_OUTPUT_TERMS",
    "rules_from_table",
    "table1_system",
    "table2_system",
    "uniform_partition",
]

TABLE1_TERMS: tuple[str, ...] = ("NB", "NM", "NS", "ZE", "PS", "PM", "PB")

# Table 1: Rules for Fuzzy PID.  TABLE1[i][j] is the output for e = TERMS[i], Δe = TERMS[j].
TABLE1: tuple[tuple[str, ...], ...] = (
    ("NB", "NB", "NB", "NM", "NS", "NS", "ZE"),  # e = NB
    ("NB", "NM", "NM", "NM", "NS", "ZE", "PS"),  # e = NM
    ("NB", "NM", "NS", "NS", "ZE", "PS", "PM"),  # e = NS
    ("NB", "NM", "NS", "ZE", "PS", "PM", "PB"),  # e = ZE
    ("NM", "NS", "ZE", "PS", "PS", "PM", "PB"),  # e = PS
    ("NS", "ZE", "PS", "PM", "PM", "PM", "PB"),  # e = PM
    ("ZE", "PS", "PS", "PM", "PB", "PB", "PB"),  # e = PB
)

TABLE2_INPUT_TERMS: tuple[str, ...] = ("NB", "NS", "ZE", "PS", "PB")
TABLE2_OUTPUT_TERMS: tuple[str, ...] = ("ZE", "PVS", "PS", "PM", "PB")

# Table 2: Rules for Fuzzy gain.  Rows e, columns Δe, both over TABLE2_INPUT_TERMS.
TABLE2: tuple[tuple[str, ...], ...] = (
    ("ZE", "PVS", "ZE", "PVS", "ZE"),  # e = NB
    ("PVS", "PS", "PM", "PS", "PVS"),  # e = NS
    ("PS", "PM", "PB", "PM", "PS"),  # e = ZE
    ("ZE", "PVS", "PS", "PVS", "ZE"),  # e = PS
    ("ZE", "PVS", "PS", "PVS", "ZE"),  # e = PB
)

def uniform_partition(
    names: Sequence[str],
    lo: float,
    hi: float,
    *,
    left: Shape = "trapezoid",
    right: Shape = "trapezoid",
) -> tuple[Term, ...]:
    """Evenly spaced Ruspini partition of ``[lo, hi]`` (memberships sum to 1 everywhere).

    Inner terms are triangles whose peaks sit one grid step ``h`` apart.  An end
    term given as ``"trapezoid"`` has a plateau one step wide at the universe
    edge; as ``"triangle"`` it is a shoulder peaking exactly at the edge.  So
    ``h = (hi - lo) / (n - 1 + #trapezoid ends)``; e.g. 7 terms on [-1, 1] with
    trapezoid ends give ``h = 0.25``.  Grid points are computed once and shared,
    so neighbouring edges coincide bit-for-bit (the engine's fast path needs it).
    """
    n = len(names)
    if n < 2:
        raise FuzzyError(f"uniform_partition needs at least 2 term names, got {list(names)!r}")
    if not (math.isfinite(lo) and math.isfinite(hi)) or not lo < hi:
        raise FuzzyError(f"uniform_partition: universe [{lo!r}, {hi!r}] is empty or not finite")
    for side, kind in (("left", left), ("right", right)):
        if kind not in ("triangle", "trapezoid"):
            raise FuzzyError(f"uniform_partition: {side}={kind!r}: allowed 'triangle', 'trapezoid'")
    off = 1 if left == "trapezoid" else 0
    steps = n - 1 + off + (1 if right == "trapezoid" else 0)
    # Weighted form rounds correctly for integer bounds and keeps a symmetric universe symmetric.
    grid = [((steps - j) * lo + j * hi) / steps for j in range(steps + 1)]
    grid[0], grid[-1] = float(lo), float(hi)
    peaks = grid[off : off + n]
    terms: list[Term] = []
    for k, name in enumerate(names):
        left_pt = peaks[k - 1] if k > 0 else grid[0]
        right_pt = peaks[k + 1] if k < n - 1 else grid[-1]
        mf: MembershipFunction
        if k == 0 and left == "trapezoid":
            mf = Trapezoid(grid[0], grid[0], peaks[0], right_pt)
        elif k == n - 1 and right == "trapezoid":
            mf = Trapezoid(left_pt, peaks[-1], grid[-1], grid[-1])
        else:
            mf = Triangle(left_pt, peaks[k], right_pt)
        terms.append(Term(name, mf))
    return tuple(terms)


def rules_from_table(
    row_terms: Sequence[str], col_terms: Sequence[str], table: Sequence[Sequence[str]]
) -> tuple[Rule, ...]:
    """One rule ``IF e is row AND de is col THEN table[row][col]`` per cell, row-major."""
    if len(table) != len(row_terms) or any(len(r) != len(col_terms) for r in table):
        raise FuzzyError(
            f"rule table must be {len(row_terms)}x{len(col_terms)}, got rows of lengths "
            f"{[len(r) for r in table]}"
        )
    return tuple(
        Rule((rt, ct), out)
        for rt, row in zip(row_terms, table, strict=True)
        for ct, out in zip(col_terms, row, strict=True)
    )


def _universe(name: str, rng: tuple[float, float]) -> tuple[float, float]:
    lo, hi = (float(v) for v in rng)
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise FuzzyError(f"{name} universe {rng!r} is empty or not finite (need finite lo < hi)")
    return lo, hi


def table1_system(
    *,
    e_range: tuple[float, float] = (-1.0, 1.0),
    de_range: tuple[float, float] = (-1.0, 1.0),
    out_range: tuple[float, float] = (-1.0, 1.0),
) -> FuzzySystem:
    """Fuzzy PID system of Table 1: inputs ``e``, ``de``; output ``u``; 49 rules.

    Each variable gets the 7-term uniform partition of its range (step = range/8).
    """
    variables = [
        Variable(name, rng, uniform_partition(TABLE1_TERMS, *rng))
        for name, rng in (("e", _universe("e", e_range)), ("de", _universe("de", de_range)),
                          ("u", _universe("u", out_range)))
    ]
    return FuzzySystem(tuple(variables[:2]), variables[2],
                       rules_from_table(TABLE1_TERMS, TABLE1_TERMS, TABLE1))


def table2_system(
    *,
    e_range: tuple[float, float] = (-1.0, 1.0),
    de_range: tuple[float, float] = (-1.0, 1.0),
    out_range: tuple[float, float] = (0.0, 1.0),
) -> FuzzySystem:
    """Fuzzy gain system of Table 2: inputs ``e``, ``de``; unipolar output ``gain``; 25 rules.

    Inputs: 5-term uniform partitions (step = range/6).  Output: ZE is a
    left-shoulder triangle peaking at the lower end, PB a trapezoid with a
    plateau at the upper end, PVS/PS/PM triangles (step = range/5).
    """
    e = Variable("e", _universe("e", e_range), uniform_partition(TABLE2_INPUT_TERMS, *e_range))
    de = Variable("de", _universe("de", de_range),
                  uniform_partition(TABLE2_INPUT_TERMS, *de_range))
    lo, hi = _universe("gain", out_range)
    gain = Variable("gain", (lo, hi),
                    uniform_partition(TABLE2_OUTPUT_TERMS, lo, hi, left="triangle"))
    return FuzzySystem((e, de), gain,
                       rules_from_table(TABLE2_INPUT_TERMS, TABLE2_INPUT_TERMS, TABLE2))
