"""A two-input fuzzy system's compiled cells as flat arrays, for the compiled kernel.

Nothing is re-derived here: the engine compiles a system into cells (one per
pair of input segments) holding the rules that can fire there and the
closed-form centroid coefficients of the output terms they reach
(:meth:`~planar_ctrl.fuzzy.engine.FuzzySystem.cell_tables`); this module only
flattens them, so the compiled evaluation returns the engine's own bits.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .engine import FuzzySystem

__all__ = ["MAX_CELL_TERMS", "flat_cells"]

#: Output terms one cell may reach: the compiled centroid's fixed buffer.
MAX_CELL_TERMS = 16


def flat_cells(system: FuzzySystem) -> dict[str, Any] | None:
    """The system's cell tables as arrays; ``None`` when it has no two-input hot path."""
    hot = system.cell_tables()
    if hot is None:
        return None
    lo0, hi0, bp0, lo1, hi1, bp1, nseg1, cells, c0 = hot
    if nseg1 != len(bp1) + 1 or len(cells) != (len(bp0) + 1) * nseg1:
        return None
    fire: list[tuple[float, float, float, float]] = []
    slot: list[int] = []
    geom: list[tuple[float, ...]] = []
    pw: list[float] = []
    pm: list[float] = []
    pi: list[int] = []
    pj: list[int] = []
    fire_off, geom_off, pair_off = [0], [0], [0]
    for cell_fire, cell_geom, cell_pairs, ncand in cells:
        if ncand > MAX_CELL_TERMS or ncand != len(cell_geom):
            return None
        for oi, wi, oj, wj, k in cell_fire:
            fire.append((oi, wi, oj, wj))
            slot.append(k)
        geom.extend(cell_geom)
        for i, j, w, m0 in cell_pairs:
            pi.append(i)
            pj.append(j)
            pw.append(w)
            pm.append(m0)
        fire_off.append(len(slot))
        geom_off.append(len(geom))
        pair_off.append(len(pw))

    def ints(x: list[int]) -> np.ndarray:
        return np.array(x, dtype=np.int32)

    return {
        "lo0": lo0, "hi0": hi0, "lo1": lo1, "hi1": hi1, "c0": c0, "nseg1": nseg1,
        "bp0": np.array(bp0, dtype=float), "bp1": np.array(bp1, dtype=float),
        "fire": np.array(fire, dtype=float).reshape(-1, 4), "fire_slot": ints(slot),
        "geom": np.array(geom, dtype=float).reshape(-1, 5),
        "pair_w": np.array(pw, dtype=float), "pair_m0": np.array(pm, dtype=float),
        "pair_i": ints(pi), "pair_j": ints(pj),
        "fire_off": ints(fire_off), "geom_off": ints(geom_off), "pair_off": ints(pair_off),
    }
