"""Mamdani inference with an exact centroid.

Operators are fixed: AND = min, implication = min (clipping), aggregation =
max, centroid defuzzification.  The aggregated output set is piecewise
linear, so its area and first moment are integrated in closed form; the
output universe is never sampled.

Crisp inputs outside a variable's universe are clipped to it (as
scikit-fuzzy does by default); NaN or infinite inputs raise
:class:`~planar_ctrl.errors.FuzzyError`.  If no rule fires (impossible when
the inputs are partitions covered by a complete rule table) the output is the
midpoint of the output universe.

Centroid paths: the general one (:func:`clipped_union_centroid`, any shapes)
and a fast one used when the output terms lie inside the universe and only
neighbours overlap, along shared edges (a Ruspini partition).  The fast one
sums the closed-form area and moment of each clipped term and subtracts each
neighbour overlap, because max(u, v) = u + v - min(u, v).  Both are exact;
they differ only by rounding.
"""

from __future__ import annotations

import itertools
import math
import warnings
from bisect import bisect_right
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planar_ctrl.errors import FuzzyError, PlanarCtrlWarning
from planar_ctrl.fuzzy.membership import Variable, _segments, clipped_union_centroid

__all__ = ["FuzzySystem", "Rule"]

_Geom = tuple[float, float, float, float, float]  # area/moment polynomial coefficients
_Pair = tuple[int, int, float, float]  # (left, right, overlap width, overlap centre - c0)
_Cell = tuple[tuple[tuple[float, float, float, float, int], ...], tuple[_Geom, ...],
              tuple[_Pair, ...], int]
_Hot = tuple[float, float, list[float], float, float, list[float], int, list[_Cell], float]


@dataclass(frozen=True, slots=True)
class Rule:
    """``IF in_1 is antecedent[0] AND ... THEN output is consequent``."""

    antecedent: tuple[str, ...]
    consequent: str

    def __post_init__(self) -> None:
        object.__setattr__(self, "antecedent", tuple(self.antecedent))
        for t in (*self.antecedent, self.consequent):
            if not isinstance(t, str) or not t:
                raise FuzzyError(f"rule terms must be non-empty strings, got {t!r} in {self!r}")


def _fast_geometry(var: Variable) -> tuple[list[int], list[_Geom], list[tuple[int, float, float]]]:
    """Position order, per-term polynomials and neighbour overlaps; empty order if not fast."""
    lo, hi = var.universe
    c0 = 0.5 * (lo + hi)  # moments about the centre keep c0 + mom/area well conditioned
    order = sorted(range(len(var.terms)), key=lambda k: var.terms[k].mf.corners)
    cr = [var.terms[k].mf.corners for k in order]
    if any(a < lo or d > hi for a, _, _, d in cr):
        return [], [], []
    if any(cr[j][0] < cr[i][3] for i in range(len(cr)) for j in range(i + 2, len(cr))):
        return [], [], []  # a non-neighbour overlap
    pairs = []
    for i, ((_, _, lc, ld), (ra, rb, _, _)) in enumerate(itertools.pairwise(cr)):
        if ld <= ra:
            continue
        if not (lc == ra and ld == rb and lc < ld):
            return [], [], []
        pairs.append((i, ld - lc, 0.5 * (lc + ld) - c0))
    geom = []
    for a, b, c, d in ((a - c0, b - c0, c - c0, d - c0) for a, b, c, d in cr):
        wl, wr = b - a, d - c
        # area(al) = al*(A1 + al*A2), moment(al) = al*(M1 + al*(M2 + al*M3)); see docs.
        geom.append((d - a, -0.5 * (wl + wr), 0.5 * (d * d - a * a),
                     -0.5 * (a * wl + d * wr), (wr * wr - wl * wl) / 6.0))
    return order, geom, pairs


class _Compiled:
    """Lookup tables built once per system and never mutated."""

    __slots__ = ("ant", "cons", "geom", "hot", "mfs", "mid", "n_out", "order", "pairs")

    def __init__(self, system: FuzzySystem) -> None:
        out = system.output
        order, self.geom, self.pairs = _fast_geometry(out)
        # Output terms are handled by position along the universe, not declaration order.
        self.order = order or list(range(len(out.terms)))
        pos = {k: p for p, k in enumerate(self.order)}
        self.mfs = [out.terms[k].mf for k in self.order]
        self.n_out = len(self.order)
        self.mid = 0.5 * (out.universe[0] + out.universe[1])
        self.ant = np.array(
            [[v.index(t) for v, t in zip(system.inputs, r.antecedent, strict=True)]
             for r in system.rules], dtype=np.intp)
        self.cons = np.array([pos[out.index(r.consequent)] for r in system.rules], dtype=np.intp)
        self.hot = self._hot_tables(system) if len(system.inputs) == 2 and order else None

    def _hot_tables(self, system: FuzzySystem) -> _Hot | None:
        """Per (e-segment, de-segment) cell: flat fire list and the local centroid data.

        A fire entry (o_e, w_e, o_de, w_de, slot) is one rule that can fire in
        the cell; slots number the output terms reachable there in position
        order, the order the vectorised path sums in, so both agree exactly.
        """
        (v0, v1), tabs = system.inputs, [_segments(v) for v in system.inputs]
        if tabs[0][2] or tabs[1][2]:
            return None
        outs: dict[tuple[int, int], list[int]] = {}
        for (i, j), k in zip(self.ant.tolist(), self.cons.tolist(), strict=True):
            if k not in outs.setdefault((i, j), []):
                outs[(i, j)].append(k)
        cells: list[_Cell] = []
        for a0, a1 in itertools.product(tabs[0][1], tabs[1][1]):
            hits = [(p, q, k) for (i, p), (j, q) in itertools.product(a0, a1)
                    for k in outs.get((i, j), ())]
            cand = sorted({k for _, _, k in hits})
            slot = {k: n for n, k in enumerate(cand)}
            fire = tuple((*p, *q, slot[k]) for p, q, k in hits)
            pairs = tuple((slot[k], slot[k + 1], w, m0) for k, w, m0 in self.pairs
                          if k in slot and k + 1 in slot)
            cells.append((fire, tuple(self.geom[k] for k in cand), pairs, len(cand)))
        (lo0, hi0), (lo1, hi1) = v0.universe, v1.universe
        return (lo0, hi0, tabs[0][0], lo1, hi1, tabs[1][0], len(tabs[1][1]), cells, self.mid)


@dataclass(frozen=True)
class FuzzySystem:
    """A Mamdani system: input variables, one output variable and its rules.

    :meth:`evaluate` is the scalar path for a control loop;
    :meth:`evaluate_many` evaluates broadcast arrays with the same arithmetic,
    so it returns the same numbers.
    """

    inputs: tuple[Variable, ...]
    output: Variable
    rules: tuple[Rule, ...]
    _c: _Compiled = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "inputs", tuple(self.inputs))
        object.__setattr__(self, "rules", tuple(self.rules))
        if not self.inputs:
            raise FuzzyError("a fuzzy system needs at least one input variable")
        names: set[str] = set()
        for v in (*self.inputs, self.output):
            if not isinstance(v, Variable):
                raise FuzzyError(f"inputs and output must be Variable objects, got {v!r}")
            if v.name in names:
                raise FuzzyError(f"duplicate variable name {v.name!r}")
            names.add(v.name)
        if not self.rules:
            raise FuzzyError("a fuzzy system needs at least one rule")
        seen: dict[tuple[str, ...], str] = {}
        for n, r in enumerate(self.rules):
            if not isinstance(r, Rule):
                raise FuzzyError(f"rule #{n} must be a Rule, got {r!r}")
            if len(r.antecedent) != len(self.inputs):
                raise FuzzyError(
                    f"rule #{n} {r.antecedent!r} has {len(r.antecedent)} antecedent terms; "
                    f"the system has {len(self.inputs)} inputs"
                )
            for v, t in (*zip(self.inputs, r.antecedent, strict=True), (self.output, r.consequent)):
                if t not in v.term_names:
                    raise FuzzyError(f"rule #{n}: unknown term {t!r} for variable {v.name!r} "
                                     f"(known: {list(v.term_names)})")
            if r.antecedent in seen:
                what = "duplicate" if seen[r.antecedent] == r.consequent else "conflicting"
                warnings.warn(f"rule #{n}: {what} rule for antecedent {r.antecedent!r}",
                              PlanarCtrlWarning, stacklevel=3)
            seen[r.antecedent] = r.consequent
        object.__setattr__(self, "_c", _Compiled(self))

    @property
    def uses_fast_centroid(self) -> bool:
        """True if the output is a shared-edge partition, so the closed-form sum applies."""
        return bool(self._c.geom)

    def cell_tables(self) -> _Hot | None:
        """The two-input hot path's cell tables (what :func:`~planar_ctrl.fuzzy.cells.flat_cells`
        exports to the compiled kernel), or ``None`` for other systems."""
        return self._c.hot

    def _clean(self, values: Sequence[float]) -> list[float]:
        if len(values) != len(self.inputs):
            raise FuzzyError(f"expected {len(self.inputs)} input values, got {len(values)}")
        out = []
        for v, raw in zip(self.inputs, values, strict=True):
            try:
                x = float(raw)
            except (TypeError, ValueError) as exc:
                raise FuzzyError(f"input {v.name!r} is {raw!r}: not a real number "
                                 "(use evaluate_many for arrays)") from exc
            if not math.isfinite(x):
                raise FuzzyError(f"input {v.name!r} is {x!r}: inputs must be finite")
            lo, hi = v.universe
            out.append(lo if x < lo else hi if x > hi else x)
        return out

    def _strengths(self, xs: Sequence[float]) -> list[float]:
        """Aggregated strength per output position: direct memberships, every rule."""
        mus = [[t.mf(x) for t in v.terms] for v, x in zip(self.inputs, xs, strict=True)]
        alpha = [0.0] * self._c.n_out
        for idx, k in zip(self._c.ant.tolist(), self._c.cons.tolist(), strict=True):
            s = min(m[i] for m, i in zip(mus, idx, strict=True))
            if s > alpha[k]:
                alpha[k] = s
        return alpha

    def _fast_centroid(self, alpha: Sequence[Any] | NDArray[np.float64]) -> NDArray[np.float64]:
        """Closed-form centroid; ``alpha`` rows are floats or equal-shape arrays.

        Zero strengths add exact zeros, so summing every term in position order
        gives the same bits as the hot path, which sums only the terms that fired.
        """
        c = self._c
        area = mom = np.zeros(np.shape(alpha[0]))
        for a, (A1, A2, M1, M2, M3) in zip(alpha, c.geom, strict=True):
            area = area + a * (A1 + a * A2)
            mom = mom + a * (M1 + a * (M2 + a * M3))
        for k, w, m0 in c.pairs:
            m = np.minimum(alpha[k], alpha[k + 1])
            ov = np.where(m <= 0.5, w * (m - m * m), 0.25 * w)
            area = area - ov
            mom = mom - ov * m0
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(area > 0.0, c.mid + mom / area, c.mid)

    def _centroid(self, alpha: Sequence[float]) -> float:
        if self._c.geom:
            return float(self._fast_centroid(alpha))
        r = clipped_union_centroid(self._c.mfs, alpha, self.output.universe)
        return self._c.mid if r is None else r

    def evaluate(self, *values: float) -> float:
        """Crisp output for one crisp value per input (each clipped to its universe)."""
        hot = self._c.hot
        if hot is None or len(values) != 2:
            return self._centroid(self._strengths(self._clean(values)))
        # Hot path of the 2-input controllers: one cell lookup, flat loops, one small list.
        lo0, hi0, bp0, lo1, hi1, bp1, nseg1, cells, c0 = hot
        x, y = values
        try:
            inside = lo0 <= x <= hi0 and lo1 <= y <= hi1
        except (TypeError, ValueError):  # strings, arrays: let _clean name the culprit
            inside = False
        if not inside:
            x, y = self._clean(values)
        fire, geom, pairs, ncand = cells[bisect_right(bp0, x) * nseg1 + bisect_right(bp1, y)]
        al = [0.0] * ncand
        for oi, wi, oj, wj, k in fire:
            mi = 1.0 if wi == 0.0 else (x - oi) / wi
            mj = 1.0 if wj == 0.0 else (y - oj) / wj
            if mj < mi:
                mi = mj
            if mi > al[k]:
                al[k] = mi
        area = mom = 0.0
        for a, (A1, A2, M1, M2, M3) in zip(al, geom):  # noqa: B905 - same length by build
            if a > 0.0:
                area += a * (A1 + a * A2)
                mom += a * (M1 + a * (M2 + a * M3))
        for i, j, w, m0 in pairs:
            a = al[i] if al[i] < al[j] else al[j]
            if a > 0.0:
                ov = w * (a - a * a) if a <= 0.5 else 0.25 * w
                area -= ov
                mom -= ov * m0
        return c0 + mom / area if area > 0.0 else c0

    def evaluate_many(self, *arrays: ArrayLike) -> NDArray[np.float64]:
        """Vectorised :meth:`evaluate` over broadcast arrays; returns the broadcast shape."""
        c = self._c
        if len(arrays) != len(self.inputs):
            raise FuzzyError(f"expected {len(self.inputs)} input arrays, got {len(arrays)}")
        xs = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64) for a in arrays))
        shape = xs[0].shape
        s: NDArray[np.float64] | None = None
        for i, (v, x) in enumerate(zip(self.inputs, xs, strict=True)):
            x = x.ravel()
            bad = np.flatnonzero(~np.isfinite(x))
            if bad.size:
                raise FuzzyError(f"input {v.name!r} is {float(x[bad[0]])!r} at flat index "
                                 f"{int(bad[0])}: inputs must be finite")
            x = np.minimum(np.maximum(x, v.universe[0]), v.universe[1])
            mu = np.stack([t.mf.evaluate_array(x) for t in v.terms])[c.ant[:, i]]
            s = mu if s is None else np.minimum(s, mu)
        assert s is not None  # at least one input, checked at construction
        alpha = np.zeros((c.n_out, s.shape[1]))
        for k in range(c.n_out):
            sel = c.cons == k
            if sel.any():
                alpha[k] = s[sel].max(axis=0)
        if not c.geom:
            return np.array([self._centroid(col) for col in alpha.T.tolist()]).reshape(shape)
        return self._fast_centroid(alpha).reshape(shape)

    def evaluate_general(self, *values: float) -> float:
        """Reference path: direct memberships, every rule, general exact centroid.

        Makes no partition assumption anywhere; slower, meant for checking the fast paths.
        """
        alpha = self._strengths(self._clean(values))
        r = clipped_union_centroid(self._c.mfs, alpha, self.output.universe)
        return self._c.mid if r is None else r

    def strengths(self, *values: float) -> dict[str, float]:
        """Aggregated firing strength of every output term at one input point."""
        alpha = self._strengths(self._clean(values))
        return {self.output.terms[k].name: alpha[p] for p, k in enumerate(self._c.order)}
