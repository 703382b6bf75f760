"""Membership functions, terms and linguistic variables.

Every shape is stored in trapezoid form ``(a, b, c, d)`` (a triangle is the
trapezoid with ``b == c``) because the engine's closed-form geometry only
needs one set of formulas that way.  A membership function is zero outside
its support ``[a, d]``; at a vertical edge (``a == b`` or ``c == d``) the value
at the edge itself is 1, the same convention scikit-fuzzy and MATLAB use.
"""

from __future__ import annotations

import itertools
import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planar_ctrl.errors import FuzzyError

__all__ = [
    "MembershipFunction",
    "Shape",
    "Term",
    "Trapezoid",
    "Triangle",
    "Variable",
    "clipped_union_centroid",
    "make_mf",
]

Shape = Literal["triangle", "trapezoid"]


def _check_params(kind: str, names: str, values: Sequence[object]) -> tuple[float, ...]:
    """Validate breakpoints and return them as floats."""
    out: list[float] = []
    for name, v in zip(names, values, strict=True):
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v):
            raise FuzzyError(f"{kind} parameter {name}={v!r} must be a finite number")
        out.append(float(v))
    for i in range(len(out) - 1):
        if out[i] > out[i + 1]:
            raise FuzzyError(f"{kind} breakpoints must satisfy {' <= '.join(names)}: "
                             f"{names[i]}={out[i]!r} > {names[i + 1]}={out[i + 1]!r}")
    if out[0] == out[-1]:
        raise FuzzyError(f"{kind} has zero-width support: "
                         f"{names[0]}={out[0]!r} == {names[-1]}={out[-1]!r}")
    return tuple(out)


class _MFBase:
    """Shared evaluation code; subclasses provide ``corners``."""

    __slots__ = ()

    @property
    def corners(self) -> tuple[float, float, float, float]:
        """Breakpoints in trapezoid form ``(a, b, c, d)``."""
        raise NotImplementedError

    def __call__(self, x: float) -> float:
        """Membership of the scalar ``x``."""
        a, b, c, d = self.corners
        if x < a or x > d:
            return 0.0
        if x < b:
            return (x - a) / (b - a)
        if x <= c:
            return 1.0
        # Written as (x - d)/(c - d) so it is bit-identical to the engine's fast path.
        return (x - d) / (c - d)

    def evaluate_array(self, x: ArrayLike) -> NDArray[np.float64]:
        """Membership of every element of ``x`` (same formulas as the scalar call)."""
        xa = np.asarray(x, dtype=np.float64)
        a, b, c, d = self.corners
        rise = (xa - a) / (b - a) if b > a else np.ones_like(xa)  # unused where a == b
        fall = (xa - d) / (c - d) if d > c else np.ones_like(xa)
        out = np.where(xa < b, rise, np.where(xa <= c, 1.0, fall))
        return np.where((xa < a) | (xa > d), 0.0, out)


@dataclass(frozen=True, slots=True)
class Triangle(_MFBase):
    """Triangular set rising on ``[a, b]`` and falling on ``[b, c]``.

    ``a == b`` or ``b == c`` gives a shoulder (a vertical edge); ``a == c`` is
    rejected because the set would have no width.
    """

    a: float
    b: float
    c: float

    def __post_init__(self) -> None:
        vals = _check_params("triangle", "abc", (self.a, self.b, self.c))
        for name, v in zip("abc", vals, strict=True):
            object.__setattr__(self, name, v)

    @property
    def shape(self) -> Shape:
        return "triangle"

    @property
    def params(self) -> tuple[float, ...]:
        return (self.a, self.b, self.c)

    @property
    def corners(self) -> tuple[float, float, float, float]:
        return (self.a, self.b, self.b, self.c)


@dataclass(frozen=True, slots=True)
class Trapezoid(_MFBase):
    """Trapezoidal set: rises on ``[a, b]``, equals 1 on ``[b, c]``, falls on ``[c, d]``."""

    a: float
    b: float
    c: float
    d: float

    def __post_init__(self) -> None:
        vals = _check_params("trapezoid", "abcd", (self.a, self.b, self.c, self.d))
        for name, v in zip("abcd", vals, strict=True):
            object.__setattr__(self, name, v)

    @property
    def shape(self) -> Shape:
        return "trapezoid"

    @property
    def params(self) -> tuple[float, ...]:
        return (self.a, self.b, self.c, self.d)

    @property
    def corners(self) -> tuple[float, float, float, float]:
        return (self.a, self.b, self.c, self.d)


MembershipFunction = Triangle | Trapezoid


def make_mf(shape: str, params: Sequence[float]) -> MembershipFunction:
    """Build a membership function from its shape name and parameter list."""
    p = list(params)
    if shape == "triangle":
        if len(p) != 3:
            raise FuzzyError(f"triangle needs 3 params [a, b, c], got {p!r}")
        return Triangle(*p)
    if shape == "trapezoid":
        if len(p) != 4:
            raise FuzzyError(f"trapezoid needs 4 params [a, b, c, d], got {p!r}")
        return Trapezoid(*p)
    raise FuzzyError(f"unknown membership shape {shape!r}: allowed 'triangle', 'trapezoid'")


@dataclass(frozen=True, slots=True)
class Term:
    """A named fuzzy set of a variable, e.g. ``Term("NB", Trapezoid(-1, -1, -0.75, -0.5))``."""

    name: str
    mf: MembershipFunction

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise FuzzyError(f"term name must be a non-empty string, got {self.name!r}")
        if not isinstance(self.mf, Triangle | Trapezoid):
            raise FuzzyError(f"term {self.name!r}: mf must be a Triangle or Trapezoid: {self.mf!r}")


@dataclass(frozen=True, slots=True)
class Variable:
    """A linguistic variable: a name, a universe ``(lo, hi)`` and its terms.

    The universe bounds clipping of crisp inputs and the range over which the
    output's centroid is integrated.  Every term must overlap the universe on
    an interval of positive length, otherwise it could never fire (input) or
    would contribute no area (output).
    """

    name: str
    universe: tuple[float, float]
    terms: tuple[Term, ...]

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise FuzzyError(f"variable name must be a non-empty string, got {self.name!r}")
        try:
            lo, hi = (float(v) for v in self.universe)
        except (TypeError, ValueError) as exc:
            raise FuzzyError(f"variable {self.name!r}: universe must be (lo, hi), "
                             f"got {self.universe!r}") from exc
        if not (math.isfinite(lo) and math.isfinite(hi)) or not lo < hi:
            raise FuzzyError(f"variable {self.name!r}: universe {self.universe!r} is empty or "
                             "not finite (need finite lo < hi)")
        object.__setattr__(self, "universe", (lo, hi))
        terms = tuple(self.terms)
        object.__setattr__(self, "terms", terms)
        if not terms:
            raise FuzzyError(f"variable {self.name!r} has no terms")
        seen: set[str] = set()
        for t in terms:
            if not isinstance(t, Term):
                raise FuzzyError(f"variable {self.name!r}: terms must be Term objects, got {t!r}")
            if t.name in seen:
                raise FuzzyError(f"variable {self.name!r}: duplicate term name {t.name!r}")
            seen.add(t.name)
            a, _, _, d = t.mf.corners
            if min(d, hi) - max(a, lo) <= 0.0:
                raise FuzzyError(f"variable {self.name!r}: term {t.name!r} support [{a!r}, "
                                 f"{d!r}] does not overlap the universe [{lo!r}, {hi!r}]")

    @property
    def term_names(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.terms)

    def index(self, term: str) -> int:
        """Position of ``term`` in :attr:`terms`; FuzzyError if unknown."""
        for i, t in enumerate(self.terms):
            if t.name == term:
                return i
        raise FuzzyError(f"variable {self.name!r} has no term {term!r}: "
                         f"known terms {list(self.term_names)}")

    def term(self, name: str) -> Term:
        """The term called ``name``; FuzzyError if unknown."""
        return self.terms[self.index(name)]


_Corners = tuple[float, float, float, float]
_Piece = tuple[float, float]  # (origin, signed width): mu = (x - origin) / width; width 0 => 1


def _line_at(corner: _Corners, alpha: float, m: float) -> tuple[float, float]:
    """The linear piece ``p + q * x`` of ``min(alpha, mu)`` around the point ``m``."""
    a, b, c, d = corner
    if m <= a or m >= d:
        return 0.0, 0.0
    if m < b and (m - a) / (b - a) < alpha:
        return -a / (b - a), 1.0 / (b - a)
    if m > c and (d - m) / (d - c) < alpha:
        return d / (d - c), -1.0 / (d - c)
    return alpha, 0.0


def clipped_union_centroid(
    mfs: Sequence[MembershipFunction], alphas: Sequence[float], universe: tuple[float, float]
) -> float | None:
    """Exact centroid over ``universe`` of ``max_k min(alphas[k], mfs[k](y))``.

    Breakpoints are the universe ends, every corner of every clipped set and
    every crossing of two clipped sets' edges; between consecutive ones the
    upper envelope is a single line, so trapezoid sums are exact.  Returns
    ``None`` when the aggregated set has zero area.  Works for any shapes and
    overlaps; used as the general path and as the fast path's reference.
    """
    lo, hi = universe
    c0 = 0.5 * (lo + hi)  # moments about the centre keep the division well conditioned
    act = [(m.corners, float(al)) for m, al in zip(mfs, alphas, strict=True) if al > 0.0]
    if not act:
        return None
    pts = {lo, hi}
    for (a, b, c, d), al in act:
        for x in (a, b, c, d, a + al * (b - a), d - al * (d - c)):
            if lo < x < hi:
                pts.add(x)
    xs = sorted(pts)
    area = mom = 0.0
    for x0, x1 in itertools.pairwise(xs):
        lines = [_line_at(cr, al, 0.5 * (x0 + x1)) for cr, al in act]
        cuts = {x0, x1}
        for i in range(len(lines)):
            for j in range(i + 1, len(lines)):
                dq = lines[i][1] - lines[j][1]
                if dq != 0.0:
                    t = (lines[j][0] - lines[i][0]) / dq
                    if x0 < t < x1:
                        cuts.add(t)
        us = sorted(cuts)
        fs = [max(p + q * u for p, q in lines) for u in us]
        for u0, u1, f0, f1 in zip(us[:-1], us[1:], fs[:-1], fs[1:], strict=True):
            w = u1 - u0
            area += 0.5 * w * (f0 + f1)
            mom += w * (f0 * (2.0 * u0 + u1 - 3.0 * c0) + f1 * (u0 + 2.0 * u1 - 3.0 * c0)) / 6.0
    if not area > 0.0:
        return None
    return c0 + mom / area


def _segments(var: Variable) -> tuple[list[float], list[tuple[tuple[int, _Piece], ...]], bool]:
    """Interior breakpoints, the active pieces on each segment, and a "needs care" flag.

    Segment ``i`` is ``[bp[i-1], bp[i])`` (the last closed at ``hi``), so one
    ``bisect_right`` finds it.  The pieces use the very formulas of
    ``mf(x)``, so memberships match the vectorised path bit for bit, except at
    an interior vertical falling edge (c == d), where the value at the edge is
    1 but the right-hand segment says 0; the flag reports such edges.
    """
    lo, hi = var.universe
    corners = [t.mf.corners for t in var.terms]
    bp = sorted({x for cr in corners for x in cr if lo < x < hi})
    segs = []
    for s0, s1 in itertools.pairwise([lo, *bp, hi]):
        m = 0.5 * (s0 + s1)
        act: list[tuple[int, _Piece]] = []
        for k, (a, b, c, d) in enumerate(corners):
            if a < m < b:
                act.append((k, (a, b - a)))
            elif b <= m <= c:
                act.append((k, (0.0, 0.0)))
            elif c < m < d:
                act.append((k, (d, c - d)))
        segs.append(tuple(act))
    return bp, segs, any(lo < c == d < hi for _, _, c, d in corners)
