"""Mamdani inference with an exact centroid.

Operators are fixed: AND = min, implication = min (clipping), aggregation =
max, centroid defuzzification.  The aggregated output set is piecewise
linear, so its area and first moment are integrated in closed form — no
sampling of the output universe anywhere.

Crisp inputs outside a variable's universe are clipped to it (as
scikit-fuzzy does by default); NaN or infinite inputs raise
:class:`~planar_ctrl.errors.FuzzyError`.  If no rule fires, which cannot
happen when every input is a partition covered by a complete rule table,
the output is the midpoint of the output universe.

Two centroid paths give the same number up to rounding: the general one
(any shapes, any overlap) and a fast one used when the output terms lie
inside the universe and only neighbours overlap, along shared edges (a
Ruspini partition).  The fast one adds the closed-form area/moment of each
clipped term and subtracts each neighbour overlap, using max(u, v) = u + v - min(u, v).
"""

from __future__ import annotations

import math
import warnings
from bisect import bisect_right
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planar_ctrl.errors import FuzzyError, PlanarCtrlWarning
from planar_ctrl.fuzzy.membership import MembershipFunction, Variable

__all__ = ["FuzzySystem", "Rule", "clipped_union_centroid"]

# (term index, origin, signed width): membership = (x - origin) / width, or 1 if width == 0.
_Active = tuple[tuple[int, float, float], ...]


@dataclass(frozen=True, slots=True)
class Rule:
    """``IF in_1 is antecedent[0] AND ... THEN out is consequent``."""

    antecedent: tuple[str, ...]
    consequent: str

    def __post_init__(self) -> None:
        object.__setattr__(self, "antecedent", tuple(self.antecedent))
        for t in (*self.antecedent, self.consequent):
            if not isinstance(t, str) or not t:
                raise FuzzyError(f"rule terms must be non-empty strings, got {t!r} in {self!r}")


_Corners = tuple[float, float, float, float]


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


def _piece(k: int, corner: _Corners, x: float) -> tuple[int, float, float] | None:
    """The branch the membership function itself takes at ``x`` (None if zero there)."""
    a, b, c, d = corner
    if x < a or x > d:
        return None
    if x < b:
        return (k, a, b - a)
    if x <= c:
        return (k, 0.0, 0.0)
    return (k, d, c - d)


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
    for x0, x1 in zip(xs[:-1], xs[1:], strict=True):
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


def _segments(var: Variable) -> tuple[list[float], list[_Active], dict[float, _Active]]:
    """Breakpoints strictly inside the universe and the active pieces on each segment.

    Segment ``i`` is ``[bp[i-1], bp[i])`` (the last one closed at ``hi``), so a
    clipped input finds its terms with one ``bisect_right``.  Values exactly at
    an interior vertical falling edge (c == d) need the left piece, so they get
    their own entry in the returned dict.
    """
    lo, hi = var.universe
    corners = [t.mf.corners for t in var.terms]
    bp = sorted({x for cr in corners for x in cr if lo < x < hi})
    edges = [lo, *bp, hi]
    segs: list[_Active] = []
    for s0, s1 in zip(edges[:-1], edges[1:], strict=True):
        m = 0.5 * (s0 + s1)
        segs.append(tuple(p for k, cr in enumerate(corners) if (p := _piece(k, cr, m))))
    special: dict[float, _Active] = {}
    for x in bp:
        if any(c == d == x for _, _, c, d in corners):
            special[x] = tuple(p for k, cr in enumerate(corners) if (p := _piece(k, cr, x)))
    return bp, segs, special


def _fast_output_geometry(
    var: Variable,
) -> tuple[list[int], list[tuple[float, ...]], list[tuple[int, float, float]]] | None:
    """Positional order, per-term area/moment polynomials and neighbour overlaps, or None.

    None means the output is not a neighbour-only, shared-edge arrangement
    inside its universe; the general centroid is used then.
    """
    lo, hi = var.universe
    c0 = 0.5 * (lo + hi)
    order = sorted(range(len(var.terms)), key=lambda k: var.terms[k].mf.corners)
    cr = [var.terms[k].mf.corners for k in order]
    if any(a < lo or d > hi for a, _, _, d in cr):
        return None
    for i in range(len(cr)):
        for j in range(i + 2, len(cr)):
            if cr[j][0] < cr[i][3]:
                return None  # a non-neighbour overlap
    pairs: list[tuple[int, float, float]] = []
    for i in range(len(cr) - 1):
        (_, _, lc, ld), (ra, rb, _, _) = cr[i], cr[i + 1]
        if ld <= ra:
            continue
        if not (lc == ra and ld == rb and lc < ld):
            return None
        pairs.append((i, ld - lc, 0.5 * (lc + ld) - c0))
    geom: list[tuple[float, ...]] = []
    for a, b, c, d in cr:
        a, b, c, d = a - c0, b - c0, c - c0, d - c0
        wl, wr = b - a, d - c
        # area(al) = al*(A1 + al*A2), moment(al) = al*(M1 + al*(M2 + al*M3)), derived in the docs.
        geom.append(
            (d - a, -0.5 * (wl + wr), 0.5 * (d * d - a * a), -0.5 * (a * wl + d * wr),
             (wr * wr - wl * wl) / 6.0)
        )
    return order, geom, pairs


class _Compiled:
    """Precomputed lookup tables; built once per system, never mutated."""

    __slots__ = (
        "bounds", "c0", "cons", "fast", "geom", "hot", "inp", "mid", "mfs", "n_out", "order",
        "pairs", "pos", "rule_ant", "rule_out", "sizes",
    )

    def __init__(self, system: FuzzySystem) -> None:
        out = system.output
        fast = _fast_output_geometry(out)
        self.fast = fast is not None
        self.order = fast[0] if fast else list(range(len(out.terms)))
        self.geom, self.pairs = (fast[1], fast[2]) if fast else ([], [])
        # Output terms are handled by position along the universe, not by declaration order.
        self.pos = {k: p for p, k in enumerate(self.order)}
        self.mfs = [out.terms[k].mf for k in self.order]
        self.n_out = len(self.order)
        lo, hi = out.universe
        self.c0 = self.mid = 0.5 * (lo + hi)
        self.bounds = [v.universe for v in system.inputs]
        self.inp = [(*v.universe, *_segments(v)) for v in system.inputs]
        self.sizes = [len(v.terms) for v in system.inputs]
        flat_n = math.prod(self.sizes)
        table: list[list[int]] = [[] for _ in range(flat_n)]
        ant = []
        for r in system.rules:
            idx = [v.index(t) for v, t in zip(system.inputs, r.antecedent, strict=True)]
            ant.append(idx)
            f = 0
            for i, n in zip(idx, self.sizes, strict=True):
                f = f * n + i
            k = self.pos[out.index(r.consequent)]
            if k not in table[f]:
                table[f].append(k)
        self.rule_out = [tuple(t) for t in table]
        self.rule_ant = np.array(ant, dtype=np.intp).reshape(len(ant), len(self.sizes))
        self.cons = np.array([self.pos[out.index(r.consequent)] for r in system.rules])
        self.hot = self._hot_tables() if len(self.sizes) == 2 and self.fast else None

    def _hot_tables(self) -> tuple[object, ...] | None:
        """Per (e-segment, de-segment) cell: flat fire instructions and local centroid data.

        Each cell lists (o_e, w_e, o_de, w_de, slot) for every rule that can fire
        there, the geometry of the output terms those rules reach (in position
        order, which the vectorised path also sums in) and their neighbour overlaps.
        """
        (lo0, hi0, bp0, seg0, sp0), (lo1, hi1, bp1, seg1, sp1) = self.inp
        if sp0 or sp1:
            return None
        cells = []
        for a0 in seg0:
            for a1 in seg1:
                hits = [(i, oi, wi, j, oj, wj, k) for i, oi, wi in a0 for j, oj, wj in a1
                        for k in self.rule_out[i * self.sizes[1] + j]]
                cand = sorted({h[6] for h in hits})
                slot = {k: n for n, k in enumerate(cand)}
                fire = tuple((oi, wi, oj, wj, slot[k]) for _, oi, wi, _, oj, wj, k in hits)
                pairs = tuple((slot[k], slot[k + 1], w, m0) for k, w, m0 in self.pairs
                              if k in slot and k + 1 in slot)
                cells.append((fire, tuple(self.geom[k] for k in cand), pairs, len(cand)))
        return (lo0, hi0, bp0, lo1, hi1, bp1, len(seg1), cells, self.c0, self.mid)


@dataclass(frozen=True)
class FuzzySystem:
    """A Mamdani system: input variables, one output variable and its rules.

    ``evaluate(*x)`` is the scalar path for a control loop; ``evaluate_many(*X)``
    evaluates broadcast arrays with the same arithmetic and so the same numbers.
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
                    raise FuzzyError(
                        f"rule #{n}: unknown term {t!r} for variable {v.name!r} "
                        f"(known: {list(v.term_names)})"
                    )
            if r.antecedent in seen:
                what = "duplicate" if seen[r.antecedent] == r.consequent else "conflicting"
                warnings.warn(
                    f"rule #{n}: {what} rule for antecedent {r.antecedent!r}", PlanarCtrlWarning,
                    stacklevel=3,
                )
            seen[r.antecedent] = r.consequent
        object.__setattr__(self, "_c", _Compiled(self))

    @property
    def uses_fast_centroid(self) -> bool:
        """True if the output is a shared-edge partition and the closed-form sum applies."""
        return self._c.fast

    def _clean(self, values: Sequence[float]) -> list[float]:
        if len(values) != len(self.inputs):
            raise FuzzyError(f"expected {len(self.inputs)} input values, got {len(values)}")
        out = []
        for v, x, (lo, hi) in zip(self.inputs, values, self._c.bounds, strict=True):
            x = float(x)
            if not math.isfinite(x):
                raise FuzzyError(f"input {v.name!r} is {x!r}: inputs must be finite")
            out.append(lo if x < lo else hi if x > hi else x)
        return out

    def _fire(self, xs: Sequence[float]) -> list[float]:
        """Output-term strengths (by position) from segment lookups; any number of inputs."""
        c = self._c
        combos = [(0, 1.0)]
        for x, n, (_, _, bp, segs, special) in zip(xs, c.sizes, c.inp, strict=True):
            acts = special.get(x, segs[bisect_right(bp, x)]) if special else segs[bisect_right(bp, x)]
            mus = [(k, 1.0 if w == 0.0 else (x - o) / w) for k, o, w in acts]
            combos = [(f * n + k, s if s < m else m) for f, s in combos for k, m in mus if m > 0.0]
        alpha = [0.0] * c.n_out
        for f, s in combos:
            for k in c.rule_out[f]:
                if s > alpha[k]:
                    alpha[k] = s
        return alpha

    def _centroid(self, alpha: list[float]) -> float:
        c = self._c
        if not c.fast:
            r = clipped_union_centroid(c.mfs, alpha, self.output.universe)
            return c.mid if r is None else r
        area = mom = 0.0
        for a, (A1, A2, M1, M2, M3) in zip(alpha, c.geom, strict=True):
            if a > 0.0:
                area += a * (A1 + a * A2)
                mom += a * (M1 + a * (M2 + a * M3))
        for k, w, m0 in c.pairs:
            a, b = alpha[k], alpha[k + 1]
            if a > 0.0 and b > 0.0:
                m = a if a < b else b
                ov = w * (m - m * m) if m <= 0.5 else 0.25 * w
                area -= ov
                mom -= ov * m0
        return c.c0 + mom / area if area > 0.0 else c.mid

    def evaluate(self, *values: float) -> float:
        """Crisp output for one crisp value per input (clipped to each universe)."""
        hot = self._c.hot
        if hot is None or len(values) != 2:
            return self._centroid(self._fire(self._clean(values)))
        # Hot path for 2-input controllers: one cell lookup, flat loops, one list allocated.
        lo0, hi0, bp0, lo1, hi1, bp1, nseg1, cells, c0, mid = hot
        x, y = values
        if not (lo0 <= x <= hi0 and lo1 <= y <= hi1):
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
        for a, (A1, A2, M1, M2, M3) in zip(al, geom):  # noqa: B905 - equal lengths by build
            if a > 0.0:
                area += a * (A1 + a * A2)
                mom += a * (M1 + a * (M2 + a * M3))
        for i, j, w, m0 in pairs:
            a = al[i] if al[i] < al[j] else al[j]
            if a > 0.0:
                ov = w * (a - a * a) if a <= 0.5 else 0.25 * w
                area -= ov
                mom -= ov * m0
        return c0 + mom / area if area > 0.0 else mid

    def evaluate_many(self, *arrays: ArrayLike) -> NDArray[np.float64]:
        """Vectorised :meth:`evaluate` over broadcast arrays; returns the broadcast shape."""
        c = self._c
        if len(arrays) != len(self.inputs):
            raise FuzzyError(f"expected {len(self.inputs)} input arrays, got {len(arrays)}")
        xs = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64) for a in arrays))
        shape = xs[0].shape
        mus = []
        for v, x, (lo, hi) in zip(self.inputs, xs, c.bounds, strict=True):
            x = x.ravel()
            bad = ~np.isfinite(x)
            if bad.any():
                raise FuzzyError(
                    f"input {v.name!r} is {float(x[bad][0])!r} at flat index "
                    f"{int(np.flatnonzero(bad)[0])}: inputs must be finite"
                )
            x = np.minimum(np.maximum(x, lo), hi)
            mus.append(np.stack([t.mf.evaluate_array(x) for t in v.terms]))
        s = mus[0][c.rule_ant[:, 0]]
        for i in range(1, len(mus)):
            s = np.minimum(s, mus[i][c.rule_ant[:, i]])
        n = s.shape[1]
        alpha = np.zeros((c.n_out, n))
        for k in range(c.n_out):
            sel = c.cons == k
            if sel.any():
                alpha[k] = s[sel].max(axis=0)
        if not c.fast:
            res = [clipped_union_centroid(c.mfs, list(alpha[:, p]), self.output.universe)
                   for p in range(n)]
            return np.array([c.mid if r is None else r for r in res]).reshape(shape)
        area = np.zeros(n)
        mom = np.zeros(n)
        for a, (A1, A2, M1, M2, M3) in zip(alpha, c.geom, strict=True):
            area = area + a * (A1 + a * A2)
            mom = mom + a * (M1 + a * (M2 + a * M3))
        for k, w, m0 in c.pairs:
            m = np.minimum(alpha[k], alpha[k + 1])
            ov = np.where(m <= 0.5, w * (m - m * m), 0.25 * w)
            area = area - ov
            mom = mom - ov * m0
        with np.errstate(divide="ignore", invalid="ignore"):
            out = np.where(area > 0.0, c.c0 + mom / area, c.mid)
        return out.reshape(shape)

    def evaluate_general(self, *values: float) -> float:
        """Reference path: direct memberships, every rule, general exact centroid.

        No segment tables, no partition assumptions; slower, for checking the fast paths.
        """
        xs = self._clean(values)
        alpha = [0.0] * self._c.n_out
        for r in self.rules:
            s = min(v.term(t).mf(x) for v, t, x in zip(self.inputs, r.antecedent, xs, strict=True))
            k = self._c.pos[self.output.index(r.consequent)]
            alpha[k] = max(alpha[k], s)
        res = clipped_union_centroid(self._c.mfs, alpha, self.output.universe)
        return self._c.mid if res is None else res

    def strengths(self, *values: float) -> dict[str, float]:
        """Aggregated firing strength of every output term at one input point."""
        alpha = self._fire(self._clean(values))
        return {self.output.terms[k].name: alpha[p] for p, k in enumerate(self._c.order)}
