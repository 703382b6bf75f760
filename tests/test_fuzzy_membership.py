"""Membership functions, terms, variables and uniform partitions."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal

from planar_ctrl.errors import FuzzyError, PlanarCtrlError
from planar_ctrl.fuzzy import (
    TABLE1_TERMS,
    TABLE2_INPUT_TERMS,
    TABLE2_OUTPUT_TERMS,
    Term,
    Trapezoid,
    Triangle,
    Variable,
    make_mf,
    uniform_partition,
)


@pytest.mark.parametrize(
    ("mf", "x", "expected"),
    [
        (Triangle(-1, 0, 1), -1.0, 0.0),
        (Triangle(-1, 0, 1), -0.5, 0.5),
        (Triangle(-1, 0, 1), 0.0, 1.0),
        (Triangle(-1, 0, 1), 0.25, 0.75),
        (Triangle(-1, 0, 1), 1.5, 0.0),
        (Triangle(0, 0, 0.2), 0.0, 1.0),  # left shoulder: value 1 at the vertical edge
        (Triangle(0, 0, 0.2), 0.05, 0.75),
        (Triangle(0, 0, 0.2), -0.01, 0.0),
        (Trapezoid(0.6, 0.8, 1, 1), 1.0, 1.0),  # right shoulder
        (Trapezoid(0.6, 0.8, 1, 1), 0.7, 0.5),
        (Trapezoid(0.6, 0.8, 1, 1), 0.9, 1.0),
        (Trapezoid(-1, -1, -0.75, -0.5), -0.625, 0.5),
        (Trapezoid(-1, -1, -0.75, -0.5), -0.5, 0.0),
    ],
)
def test_membership_values(mf: Triangle | Trapezoid, x: float, expected: float) -> None:
    """Scalar and array memberships match hand-computed values."""
    assert_allclose(mf(x), expected, rtol=0, atol=1e-15)
    assert_allclose(mf.evaluate_array(np.array([x]))[0], expected, rtol=0, atol=1e-15)


@pytest.mark.parametrize(
    "mf",
    [Triangle(-1, 0, 1), Triangle(0, 0, 1), Triangle(0, 1, 1), Trapezoid(-2, -1, 1, 3),
     Trapezoid(0, 0, 0.5, 1), Trapezoid(0.2, 0.3, 0.3, 0.9), Trapezoid(-1, 0, 1, 1)],
)
def test_array_path_is_bit_identical_to_scalar(mf: Triangle | Trapezoid) -> None:
    """evaluate_array uses the same formulas as __call__, so results are bit-identical."""
    a, b, c, d = mf.corners
    rng = np.random.default_rng(7)
    x = np.concatenate([rng.uniform(a - 1, d + 1, 500), [a, b, c, d]])
    assert_array_equal(mf.evaluate_array(x), np.array([mf(float(v)) for v in x]))


def test_shapes_params_and_corners() -> None:
    """Triangles report shape/params and their trapezoid-form corners; values become floats."""
    t = Triangle(0, 1, 2)
    assert (t.shape, t.params, t.corners) == ("triangle", (0.0, 1.0, 2.0), (0.0, 1.0, 1.0, 2.0))
    assert isinstance(t.a, float)
    z = Trapezoid(0, 1, 2, 3)
    assert (z.shape, z.params) == ("trapezoid", (0.0, 1.0, 2.0, 3.0))
    assert z.corners == (0.0, 1.0, 2.0, 3.0)


@pytest.mark.parametrize(
    ("factory", "match"),
    [
        (lambda: Triangle(0, 2, 1), r"a <= b <= c: b=2\.0 > c=1\.0"),
        (lambda: Triangle(1, 0, 2), r"a <= b <= c: a=1\.0 > b=0\.0"),
        (lambda: Trapezoid(0, 1, 0.5, 2), r"a <= b <= c <= d: b=1\.0 > c=0\.5"),
        (lambda: Triangle(1, 1, 1), r"zero-width support: a=1\.0 == c=1\.0"),
        (lambda: Trapezoid(2, 2, 2, 2), r"zero-width support"),
        (lambda: Triangle(0, math.nan, 1), r"parameter b=nan must be a finite number"),
        (lambda: Trapezoid(0, 1, 2, math.inf), r"parameter d=inf must be a finite number"),
        (lambda: Triangle(0, True, 1), r"parameter b=True"),
        (lambda: Triangle(0, "1", 2), r"parameter b='1'"),  # type: ignore[arg-type]
    ],
)
def test_invalid_breakpoints_raise(factory: object, match: str) -> None:
    """Invalid breakpoints raise FuzzyError naming the parameter and its value."""
    with pytest.raises(FuzzyError, match=match):
        factory()  # type: ignore[operator]


def test_fuzzy_error_is_value_error_and_planar_ctrl_error() -> None:
    """FuzzyError is catchable as both ValueError and PlanarCtrlError."""
    with pytest.raises(ValueError, match="zero-width"):
        Triangle(0, 0, 0)
    with pytest.raises(PlanarCtrlError):
        Triangle(0, 0, 0)


@pytest.mark.parametrize(
    ("shape", "params", "match"),
    [
        ("gauss", [0, 1], r"unknown membership shape 'gauss'"),
        ("triangle", [0, 1], r"triangle needs 3 params"),
        ("trapezoid", [0, 1, 2], r"trapezoid needs 4 params"),
    ],
)
def test_make_mf_errors(shape: str, params: list[float], match: str) -> None:
    """make_mf rejects unknown shapes and wrong parameter counts."""
    with pytest.raises(FuzzyError, match=match):
        make_mf(shape, params)


def test_make_mf_builds_both_shapes() -> None:
    """make_mf builds the right class from a shape name."""
    assert make_mf("triangle", [0, 1, 2]) == Triangle(0, 1, 2)
    assert make_mf("trapezoid", [0, 1, 2, 3]) == Trapezoid(0, 1, 2, 3)


@pytest.mark.parametrize(
    ("universe", "match"),
    [((1.0, 1.0), r"'x': universe \(1\.0, 1\.0\) is empty"),
     ((2.0, 1.0), r"universe \(2\.0, 1\.0\) is empty"),
     ((0.0, math.inf), r"is empty or not finite"),
     ((0.0,), r"universe must be \(lo, hi\)")],
)
def test_variable_rejects_bad_universe(universe: tuple[float, ...], match: str) -> None:
    """Empty, reversed, infinite or malformed universes raise FuzzyError naming the variable."""
    with pytest.raises(FuzzyError, match=match):
        Variable("x", universe, (Term("A", Triangle(0, 0.5, 1)),))  # type: ignore[arg-type]


def test_variable_rejects_bad_terms() -> None:
    """Duplicate names, no terms and terms outside the universe raise FuzzyError."""
    a = Term("A", Triangle(0, 0.5, 1))
    with pytest.raises(FuzzyError, match=r"'x': duplicate term name 'A'"):
        Variable("x", (0, 1), (a, a))
    with pytest.raises(FuzzyError, match=r"'x' has no terms"):
        Variable("x", (0, 1), ())
    with pytest.raises(FuzzyError, match=r"term 'B' support \[2\.0, 4\.0\] does not overlap"):
        Variable("x", (0, 1), (a, Term("B", Triangle(2, 3, 4))))
    with pytest.raises(FuzzyError, match=r"term name must be a non-empty string"):
        Term("", Triangle(0, 1, 2))


def test_variable_lookup() -> None:
    """index/term find terms by name and name the known terms when one is unknown."""
    v = Variable("e", (-1, 1), uniform_partition(TABLE1_TERMS, -1, 1))
    assert v.index("ZE") == 3
    assert v.term("PB").mf == Trapezoid(0.5, 0.75, 1.0, 1.0)
    assert v.universe == (-1.0, 1.0)
    with pytest.raises(FuzzyError, match=r"'e' has no term 'XX': known terms \['NB'"):
        v.index("XX")


def test_uniform_partition_table1_breakpoints() -> None:
    """Seven terms with trapezoid ends on [-1, 1] have step 0.25 and the documented params."""
    terms = uniform_partition(TABLE1_TERMS, -1, 1)
    got = {t.name: (t.mf.shape, t.mf.params) for t in terms}
    assert got == {
        "NB": ("trapezoid", (-1.0, -1.0, -0.75, -0.5)),
        "NM": ("triangle", (-0.75, -0.5, -0.25)),
        "NS": ("triangle", (-0.5, -0.25, 0.0)),
        "ZE": ("triangle", (-0.25, 0.0, 0.25)),
        "PS": ("triangle", (0.0, 0.25, 0.5)),
        "PM": ("triangle", (0.25, 0.5, 0.75)),
        "PB": ("trapezoid", (0.5, 0.75, 1.0, 1.0)),
    }


def test_uniform_partition_unipolar_output() -> None:
    """Table 2's output: ZE left-shoulder triangle at 0, PB trapezoid, step 0.2 on [0, 1]."""
    terms = uniform_partition(TABLE2_OUTPUT_TERMS, 0, 1, left="triangle")
    assert terms[0].mf == Triangle(0.0, 0.0, 0.2)
    assert terms[-1].mf == Trapezoid(0.6, 0.8, 1.0, 1.0)
    assert [t.mf.shape for t in terms] == ["triangle"] * 4 + ["trapezoid"]


def test_uniform_partition_is_symmetric() -> None:
    """On a symmetric universe mirrored breakpoints are exact negatives (5 terms, step 1/3)."""
    terms = uniform_partition(TABLE2_INPUT_TERMS, -1, 1)
    for t, m in zip(terms, reversed(terms), strict=True):
        assert t.mf.corners == tuple(-v for v in reversed(m.mf.corners))


@pytest.mark.parametrize(
    ("names", "lo", "hi", "kw"),
    [(TABLE1_TERMS, -1.0, 1.0, {}), (TABLE2_INPUT_TERMS, -3.0, 5.0, {}),
     (TABLE2_OUTPUT_TERMS, 0.0, 1.0, {"left": "triangle"}),
     (("A", "B"), 0.0, 10.0, {"left": "triangle", "right": "triangle"})],
)
@settings(max_examples=60, deadline=None)
@given(t=st.floats(0.0, 1.0))
def test_uniform_partition_sums_to_one(
    names: tuple[str, ...], lo: float, hi: float, kw: dict[str, str], t: float
) -> None:
    """Memberships of a uniform partition sum to 1 everywhere on the universe."""
    x = lo + t * (hi - lo)
    terms = uniform_partition(names, lo, hi, **kw)  # type: ignore[arg-type]
    assert_allclose(sum(term.mf(x) for term in terms), 1.0, rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    ("args", "kw", "match"),
    [((("A",), 0.0, 1.0), {}, r"at least 2 term names"),
     ((("A", "B"), 1.0, 1.0), {}, r"universe \[1\.0, 1\.0\] is empty"),
     ((("A", "B"), 0.0, 1.0), {"left": "bell"}, r"left='bell': allowed")],
)
def test_uniform_partition_errors(args: tuple[Any, ...], kw: dict[str, Any], match: str) -> None:
    """uniform_partition rejects too few names, empty universes and unknown end shapes."""
    with pytest.raises(FuzzyError, match=match):
        uniform_partition(*args, **kw)
