"""Figures of recordings: the paper's Figs. 5-17 and cross-run comparisons (matplotlib).

The tables beside them are :mod:`planar_ctrl.results.tables` (no matplotlib needed).
"""

from __future__ import annotations

from ..errors import require_extra

require_extra("figures", "figures")

from .plots import FigureFile, PaperRef, figure_keys, paper_reference, render_figures  # noqa: E402

__all__ = ["FigureFile", "PaperRef", "figure_keys", "paper_reference", "render_figures"]
