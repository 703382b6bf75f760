"""Figures and tables of recordings: the paper's Figs. 5-17 and Tables 3-4, side by side."""

from __future__ import annotations

from .plots import FigureFile, PaperRef, figure_keys, paper_reference, render_figures

__all__ = ["FigureFile", "PaperRef", "figure_keys", "paper_reference", "render_figures"]
