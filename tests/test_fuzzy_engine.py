"""Mamdani engine: exact centroid, fast/general/vectorised agreement, errors, symmetries."""

from __future__ import annotations

import copy
import math
import pickle
import warnings
from collections.abc import Sequence

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal

from planar_ctrl.errors import FuzzyError, PlanarCtrlWarning
from planar_ctrl.fuzzy import (
    TABLE1,
    TABLE1_TERMS,
    TABLE2,
    FuzzySystem,
    MembershipFunction,
    Rule,
    Term,
    Trapezoid,
    Triangle,
    Variable,
    clipped_union_centroid,
    table1_system,
    table2_system,
    uniform_partition,
)

T1 = table1_system()
T2 = table2_system()
unit = st.floats(-1.0, 1.0)
wide = st.floats(-3.0, 3.0)


def dense_centroid(
    mfs: list[MembershipFunction], alphas: list[float], lo: float, hi: float, n: int = 2_000_001
) -> float:
    """Numerical reference: trapezoid rule on a very fine grid of the aggregated set."""
    y = np.linspace(lo, hi, n)
    f = np.zeros_like(y)
    for mf, a in zip(mfs, alphas, strict=True):
        f = np.maximum(f, np.minimum(a, mf.evaluate_array(y)))
    return float(np.trapezoid(f * y, y) / np.trapezoid(f, y))


def centroid(mfs: Sequence[MembershipFunction], alphas: Sequence[float],
             universe: tuple[float, float]) -> float:
    """clipped_union_centroid, asserting the aggregated set is not empty."""
    r = clipped_union_centroid(mfs, alphas, universe)
    assert r is not None
    return r


def hand_system(two_inputs: bool) -> FuzzySystem:
    """Input x in [0, 1]: P == 1 everywhere, Q rises to 1 at x = 1; P -> A, Q -> B on [0, 3]."""
    x = Variable("x", (0, 1), (Term("P", Trapezoid(0, 0, 1, 1)), Term("Q", Triangle(0, 1, 1))))
    out = Variable("y", (0, 3), (Term("A", Triangle(0, 1, 2)), Term("B", Triangle(1, 2, 3))))
    if not two_inputs:
        return FuzzySystem((x,), out, (Rule(("P",), "A"), Rule(("Q",), "B")))
    z = Variable("z", (0, 1), (Term("ANY", Trapezoid(0, 0, 1, 1)),))
    return FuzzySystem((x, z), out, (Rule(("P", "ANY"), "A"), Rule(("Q", "ANY"), "B")))


@pytest.mark.parametrize(
    ("alphas", "expected"),
    [((1.0, 0.5), 17 / 12), ((1.0, 1.0), 1.5), ((0.5, 0.0), 1.0), ((0.0, 0.3), 2.0),
     ((0.25, 0.25), 1.5)],
)
def test_clipped_union_centroid_hand_cases(alphas: tuple[float, float], expected: float) -> None:
    """Two overlapping triangles (0,1,2), (1,2,3): centroids worked out by hand."""
    mfs = [Triangle(0, 1, 2), Triangle(1, 2, 3)]
    assert_allclose(centroid(mfs, alphas, (0, 3)), expected, rtol=0, atol=1e-15)


@pytest.mark.parametrize(
    ("mf", "universe", "expected"),
    [(Triangle(0, 0, 1), (0, 1), 1 / 3),  # left shoulder at full height
     (Trapezoid(-1, -1, -0.75, -0.5), (-1, 1), -29 / 36),  # Table 1's NB, by hand
     (Triangle(-1, 0, 1), (0, 1), 1 / 3)],  # half of a triangle cut by the universe
)
def test_single_set_centroids(mf: MembershipFunction, universe: tuple[float, float],
                              expected: float) -> None:
    """Centroids of single unclipped sets match closed-form hand values."""
    assert_allclose(centroid([mf], [1.0], universe), expected, rtol=0, atol=1e-15)


def test_clipped_union_centroid_empty_is_none() -> None:
    """No positive strength means no area, reported as None."""
    assert clipped_union_centroid([Triangle(0, 1, 2)], [0.0], (0, 2)) is None


@pytest.mark.parametrize("two_inputs", [False, True])
def test_hand_system_fast_paths(two_inputs: bool) -> None:
    """At x = 0.5 strengths are A=1, B=0.5, so every path gives 17/12."""
    s = hand_system(two_inputs)
    args = (0.5, 0.3) if two_inputs else (0.5,)
    assert s.uses_fast_centroid
    assert s.strengths(*args) == {"A": 1.0, "B": 0.5}
    assert_allclose(s.evaluate(*args), 17 / 12, rtol=0, atol=1e-15)
    assert_allclose(s.evaluate_general(*args), 17 / 12, rtol=0, atol=1e-15)
    assert_allclose(s.evaluate_many(*(np.array([a]) for a in args)), [17 / 12], rtol=0, atol=1e-15)


def irregular_mfs(rng: np.random.Generator, n: int) -> list[MembershipFunction]:
    """Random overlapping triangles/trapezoids, some reaching past the universe [0, 1]."""
    out: list[MembershipFunction] = []
    for _ in range(n):
        p = np.sort(rng.uniform(-0.3, 1.3, 4))
        out.append(Trapezoid(*p) if rng.random() < 0.5 else Triangle(p[0], p[1], p[3]))
    return out


@pytest.mark.parametrize("seed", range(8))
def test_exact_centroid_matches_dense_reference_irregular(seed: int) -> None:
    """General centroid equals a 2,000,001-point numerical integral within 1e-9."""
    rng = np.random.default_rng(seed)
    mfs = irregular_mfs(rng, 5)
    alphas = list(rng.uniform(0.05, 1.0, 5))
    ref = dense_centroid(mfs, alphas, 0.0, 1.0)
    assert_allclose(centroid(mfs, alphas, (0.0, 1.0)), ref, rtol=0, atol=1e-9)


@pytest.mark.parametrize("system", [T1, T2], ids=["table1", "table2"])
@pytest.mark.parametrize("seed", range(4))
def test_system_output_matches_dense_reference(system: FuzzySystem, seed: int) -> None:
    """evaluate() at random inputs equals the dense integral of its own aggregated set."""
    rng = np.random.default_rng(100 + seed)
    e, de = rng.uniform(-1, 1, 2)
    strengths = system.strengths(e, de)
    mfs = [t.mf for t in system.output.terms]
    ref = dense_centroid(mfs, [strengths[t.name] for t in system.output.terms],
                         *system.output.universe)
    assert_allclose(system.evaluate(e, de), ref, rtol=0, atol=1e-9)


@pytest.mark.parametrize("system", [T1, T2], ids=["table1", "table2"])
def test_fast_general_and_vectorised_paths_agree(system: FuzzySystem) -> None:
    """Scalar == vectorised bit for bit; the general path agrees to rounding (1e-12)."""
    rng = np.random.default_rng(3)
    E, DE = rng.uniform(-1.3, 1.3, (2, 3000))
    scalar = np.array([system.evaluate(a, b) for a, b in zip(E, DE, strict=True)])
    general = np.array([system.evaluate_general(a, b) for a, b in zip(E, DE, strict=True)])
    assert_array_equal(system.evaluate_many(E, DE), scalar)
    assert_allclose(general, scalar, rtol=0, atol=1e-12)


@pytest.mark.parametrize("system", [T1, T2], ids=["table1", "table2"])
def test_grid_points_on_breakpoints_agree(system: FuzzySystem) -> None:
    """Inputs exactly on every breakpoint (segment edges) give the same result on all paths."""
    pts = sorted({x for t in system.inputs[0].terms for x in t.mf.corners})
    E, DE = np.meshgrid(pts, pts, indexing="ij")
    scalar = np.array([[system.evaluate(a, b) for b in pts] for a in pts])
    general = np.array([[system.evaluate_general(a, b) for b in pts] for a in pts])
    assert_array_equal(system.evaluate_many(E, DE), scalar)
    assert_allclose(general, scalar, rtol=0, atol=1e-12)


@settings(max_examples=300, deadline=None)
@given(e=wide, de=wide)
def test_hypothesis_evaluate_equals_evaluate_many(e: float, de: float) -> None:
    """For any (e, de), clipped or not, evaluate == evaluate_many exactly (both tables)."""
    for s in (T1, T2):
        assert s.evaluate(e, de) == s.evaluate_many(np.array([e]), np.array([de]))[0]


@settings(max_examples=300, deadline=None)
@given(e=wide, de=wide)
def test_hypothesis_centroid_within_universe(e: float, de: float) -> None:
    """The defuzzified output always lies inside the output universe."""
    for s in (T1, T2):
        lo, hi = s.output.universe
        assert lo <= s.evaluate(e, de) <= hi


def test_table1_is_antisymmetric() -> None:
    """Table 1 satisfies T[-e][-de] == -T[e][de] (checked before relying on it)."""
    neg = {t: t.replace("N", "#").replace("P", "N").replace("#", "P") for t in TABLE1_TERMS}
    n = len(TABLE1)
    assert all(TABLE1[n - 1 - i][n - 1 - j] == neg[TABLE1[i][j]]
               for i in range(n) for j in range(n))
    assert any(TABLE1[i][j] != TABLE1[j][i] for i in range(n) for j in range(n))  # not symmetric


@settings(max_examples=300, deadline=None)
@given(e=unit, de=unit)
def test_hypothesis_table1_output_antisymmetric(e: float, de: float) -> None:
    """With the symmetric partitions, out(-e, -de) == -out(e, de) to rounding."""
    assert_allclose(T1.evaluate(-e, -de), -T1.evaluate(e, de), rtol=0, atol=1e-12)


def test_table2_symmetry_in_de_only() -> None:
    """Table 2 is even in Δe (rows are palindromes) but not even in e (rows NB/PB differ)."""
    assert all(tuple(reversed(row)) == row for row in TABLE2)
    assert TABLE2[0] != TABLE2[4] and TABLE2[1] != TABLE2[3]


@settings(max_examples=300, deadline=None)
@given(e=unit, de=unit)
def test_hypothesis_table2_even_in_de(e: float, de: float) -> None:
    """Table 2's gain satisfies out(e, -de) == out(e, de) to rounding."""
    assert_allclose(T2.evaluate(e, -de), T2.evaluate(e, de), rtol=0, atol=1e-12)


@pytest.mark.parametrize(("e", "de", "ce", "cde"),
                         [(5.0, -7.0, 1.0, -1.0), (-1.5, 0.3, -1.0, 0.3), (0.2, 1e9, 0.2, 1.0)])
def test_inputs_are_clipped_to_universe(e: float, de: float, ce: float, cde: float) -> None:
    """Out-of-universe inputs give the output at the clipped point, on both paths."""
    assert T1.evaluate(e, de) == T1.evaluate(ce, cde)
    assert T1.evaluate_many([e], [de])[0] == T1.evaluate(ce, cde)


@pytest.mark.parametrize(("e", "de", "match"),
                         [(math.nan, 0.0, r"input 'e' is nan"),
                          (0.0, math.inf, r"input 'de' is inf"),
                          (-math.inf, 0.1, r"input 'e' is -inf")])
def test_non_finite_inputs_raise(e: float, de: float, match: str) -> None:
    """NaN and infinite inputs raise FuzzyError naming the input and its value."""
    with pytest.raises(FuzzyError, match=match):
        T1.evaluate(e, de)
    with pytest.raises(FuzzyError, match=match):
        T1.evaluate_many(np.array([0.5, e]), np.array([0.5, de]))


@pytest.mark.parametrize(("e", "match"), [("abc", r"input 'e' is 'abc': not a real number"),
                                          (np.array([0.1, 0.2]), r"input 'e' is array")])
def test_non_numeric_inputs_raise(e: object, match: str) -> None:
    """Strings and arrays given to the scalar path raise FuzzyError naming the input."""
    with pytest.raises(FuzzyError, match=match):
        T1.evaluate(e, 0.0)  # type: ignore[arg-type]


def test_numpy_and_int_scalars_match_floats() -> None:
    """NumPy scalars and ints give the same result as the equivalent Python floats."""
    assert T1.evaluate(np.float64(0.3), np.float32(-0.5)) == T1.evaluate(0.3, -0.5)  # type: ignore[arg-type]
    assert T2.evaluate(0, 1) == T2.evaluate(0.0, 1.0)


def test_pickle_and_deepcopy_round_trip() -> None:
    """Systems pickle (e.g. for dask workers) and deep-copy with identical outputs."""
    for s in (T1, T2):
        for back in (pickle.loads(pickle.dumps(s)), copy.deepcopy(s)):
            assert back == s
            assert back.evaluate(0.37, -0.81) == s.evaluate(0.37, -0.81)
            assert hash(back) == hash(s)


def test_wrong_number_of_inputs_raises() -> None:
    """Calling with the wrong number of inputs raises FuzzyError."""
    with pytest.raises(FuzzyError, match="expected 2 input values, got 3"):
        T1.evaluate(0.1, 0.2, 0.3)
    with pytest.raises(FuzzyError, match="expected 2 input arrays, got 1"):
        T1.evaluate_many([0.1])


def test_evaluate_many_broadcasts() -> None:
    """evaluate_many broadcasts its inputs and returns the broadcast shape."""
    e = np.linspace(-1, 1, 5)
    de = np.linspace(-1, 1, 4)
    out = T1.evaluate_many(e[:, None], de[None, :])
    assert out.shape == (5, 4)
    assert out[2, 1] == T1.evaluate(e[2], de[1])
    assert T1.evaluate_many(0.1, 0.2).shape == ()


def test_no_rule_fired_gives_universe_midpoint() -> None:
    """When no rule fires, the output is the output universe midpoint on every path."""
    terms = uniform_partition(TABLE1_TERMS, -1, 1)
    e, de = Variable("e", (-1, 1), terms), Variable("de", (-1, 1), terms)
    out = Variable("u", (0.0, 4.0), uniform_partition(TABLE1_TERMS, 0.0, 4.0))
    s = FuzzySystem((e, de), out, (Rule(("NB", "NB"), "NB"),))
    assert s.evaluate(0.9, 0.9) == 2.0
    assert s.evaluate_general(0.9, 0.9) == 2.0
    assert_array_equal(s.evaluate_many([0.9, -1.0], [0.9, -1.0]), [2.0, s.evaluate(-1, -1)])
    assert s.evaluate(-1.0, -1.0) < 1.0


def test_non_partition_output_uses_general_path() -> None:
    """Overlapping non-neighbour output sets switch to the general centroid, still consistent."""
    rng = np.random.default_rng(11)
    terms = uniform_partition(TABLE1_TERMS, -1, 1)
    e, de = Variable("e", (-1, 1), terms), Variable("de", (-1, 1), terms)
    outs = tuple(Term(n, mf) for n, mf in zip(TABLE1_TERMS, irregular_mfs(rng, 7), strict=True))
    out = Variable("u", (0.0, 1.0), outs)
    rules = tuple(Rule((a, b), TABLE1[i][j]) for i, a in enumerate(TABLE1_TERMS)
                  for j, b in enumerate(TABLE1_TERMS))
    s = FuzzySystem((e, de), out, rules)
    assert not s.uses_fast_centroid
    E, DE = rng.uniform(-1, 1, (2, 200))
    scalar = np.array([s.evaluate(a, b) for a, b in zip(E, DE, strict=True)])
    assert_array_equal(s.evaluate_many(E, DE), scalar)
    for a, b, v in zip(E[:5], DE[:5], scalar[:5], strict=True):
        st_ = s.strengths(a, b)
        ref = dense_centroid([t.mf for t in outs], [st_[t.name] for t in outs], 0.0, 1.0)
        assert_allclose(v, ref, rtol=0, atol=1e-9)


def test_interior_vertical_edge_input_is_handled() -> None:
    """An input set with an interior vertical falling edge has value 1 at the edge itself."""
    x = Variable("x", (0, 1),
                 (Term("L", Trapezoid(0, 0, 0.5, 0.5)), Term("R", Triangle(0.5, 1, 1))))
    z = Variable("z", (0, 1), (Term("ANY", Trapezoid(0, 0, 1, 1)),))
    out = Variable("y", (0, 3), (Term("A", Triangle(0, 1, 2)), Term("B", Triangle(1, 2, 3))))
    s = FuzzySystem((x, z), out, (Rule(("L", "ANY"), "A"), Rule(("R", "ANY"), "B")))
    assert s.strengths(0.5, 0.0) == {"A": 1.0, "B": 0.0}
    assert_allclose(s.evaluate(0.5, 0.0), 1.0, rtol=0, atol=1e-15)
    pts = np.array([0.0, 0.25, 0.5, 0.5000001, 0.75, 1.0])
    assert_array_equal(s.evaluate_many(pts, 0.0), [s.evaluate(p, 0.0) for p in pts])


@pytest.mark.parametrize(
    ("rules", "match"),
    [((Rule(("NB", "XX"), "NB"),), r"rule #0: unknown term 'XX' for variable 'de'"),
     ((Rule(("NB", "NB"), "NB"), Rule(("QQ", "NB"), "NB")), r"rule #1: unknown term 'QQ' for "
      r"variable 'e'"),
     ((Rule(("NB", "NB"), "PVS"),), r"unknown term 'PVS' for variable 'u'"),
     ((Rule(("NB",), "NB"),), r"rule #0 \('NB',\) has 1 antecedent terms; the system has 2"),
     ((), r"needs at least one rule")],
)
def test_bad_rules_raise(rules: tuple[Rule, ...], match: str) -> None:
    """Rules with unknown terms or the wrong arity raise FuzzyError naming rule and term."""
    terms = uniform_partition(TABLE1_TERMS, -1, 1)
    e, de, u = (Variable(n, (-1, 1), terms) for n in ("e", "de", "u"))
    with pytest.raises(FuzzyError, match=match):
        FuzzySystem((e, de), u, rules)


def test_bad_system_structure_raises() -> None:
    """Duplicate variable names, no inputs and empty rule terms raise FuzzyError."""
    terms = uniform_partition(TABLE1_TERMS, -1, 1)
    e, u = Variable("e", (-1, 1), terms), Variable("u", (-1, 1), terms)
    with pytest.raises(FuzzyError, match=r"duplicate variable name 'e'"):
        FuzzySystem((e, e), u, (Rule(("NB", "NB"), "NB"),))
    with pytest.raises(FuzzyError, match=r"at least one input"):
        FuzzySystem((), u, (Rule((), "NB"),))
    with pytest.raises(FuzzyError, match=r"rule terms must be non-empty strings"):
        Rule(("NB", ""), "NB")


@pytest.mark.parametrize(("second", "word"), [("NB", "duplicate"), ("PB", "conflicting")])
def test_repeated_antecedent_warns(second: str, word: str) -> None:
    """A repeated antecedent warns (PlanarCtrlWarning); conflicting ones are max-aggregated."""
    terms = uniform_partition(TABLE1_TERMS, -1, 1)
    e, de, u = (Variable(n, (-1, 1), terms) for n in ("e", "de", "u"))
    with pytest.warns(PlanarCtrlWarning, match=rf"rule #1: {word} rule"):
        s = FuzzySystem((e, de), u, (Rule(("ZE", "ZE"), "NB"), Rule(("ZE", "ZE"), second)))
    assert s.evaluate(0.0, 0.0) == s.evaluate_general(0.0, 0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        table1_system()  # the paper's table has no repeats


@pytest.mark.filterwarnings("ignore::DeprecationWarning")  # skfuzzy's own np.maximum call
def test_skfuzzy_agreement_few_hundred_points() -> None:
    """Agrees with scikit-fuzzy (same MFs, breakpoints on its grid) within 1e-4 at 150 points."""
    pytest.importorskip("skfuzzy")
    from bench.bench_fuzzy import skfuzzy_engine  # the benchmark's translation, not a copy

    rng = np.random.default_rng(2024)
    # Table 1 on skfuzzy's usual 201-pt grid; Table 2 on 301 pts, whose grid holds its 1/3 steps.
    for system, n_grid, n_pts in ((T1, 201, 150), (T2, 301, 100)):
        compute = skfuzzy_engine(system, n_universe=n_grid)
        for a, b in rng.uniform(-1, 1, (n_pts, 2)):
            assert_allclose(compute(a, b), system.evaluate(a, b), rtol=0, atol=1e-4)
