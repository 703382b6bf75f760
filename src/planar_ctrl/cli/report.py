"""``planar-ctrl report``: the paper's figures and tables of one recording.

The parser needs only argparse; matplotlib and h5py are imported when it runs.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ._common import print_json

__all__ = ["add_parser", "default_figures_dir"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``report``."""
    p = sub.add_parser("report", help="figures and metric tables of a recording",
                       description="Redraw, from a recording alone, the analogues of the "
                       "paper's Figs. 5-17 (PNG) and print its metric tables (Markdown, or "
                       "JSON with --json); metrics are recomputed from the datasets.")
    p.add_argument("recording", help="HDF5 recording (planar-ctrl run --out)")
    p.add_argument("--figures", metavar="DIR",
                   help="figures folder (default: RUN_figures/ next to the recording)")
    p.add_argument("--no-figures", action="store_true", help="tables only")
    p.add_argument("--json", action="store_true", help="print metrics and figure list as JSON")
    p.set_defaults(func=_report)


def default_figures_dir(recording: Path) -> Path:
    """``<folder>/<stem>_figures`` next to the recording."""
    return recording.with_name(f"{recording.stem}_figures")


def _report(args: argparse.Namespace) -> int:
    from ..errors import terminal_safe
    from ..figures.plots import render_figures
    from ..files import refuse_input
    from ..results.metrics import recording_metrics
    from ..results.recording import read_recording
    from ..results.tables import run_summary_markdown

    path = Path(args.recording)
    refuse_input(args.figures, [path], "--figures")
    rec = read_recording(path)
    metrics = recording_metrics(rec)
    files = [] if args.no_figures else render_figures(
        rec, Path(args.figures) if args.figures else default_figures_dir(path))
    if args.json:
        print_json({
            "recording": str(path), "scenario": rec.scenario.get("name"),
            "controller": rec.scenario.get("controller"), "metrics": metrics,
            "figures": [{"key": f.key, "path": str(f.path), "title": f.title,
                         "paper_figure": f.paper.number if f.paper else None,
                         "paper_match": bool(f.paper and f.paper.exact), "note": f.note}
                        for f in files]})
        return 0
    # A recording's names are data: no escape sequence of theirs reaches the terminal.
    print(terminal_safe(run_summary_markdown(_shown(metrics), _shown(rec.scenario)),
                        keep_lines=True))
    if files:
        print("\n### Figures\n")
        for f in files:
            line = f"- `{f.path}`: {f.title.splitlines()[0]}"
            print(terminal_safe(line + (f" ({f.note})" if f.note else "")))
    return 0


def _shown(obj: Any) -> Any:
    """``obj`` with every string in it escaped for the terminal (new lines too)."""
    from ..errors import terminal_safe

    if isinstance(obj, str):
        return terminal_safe(obj)
    if isinstance(obj, dict):
        return {k: _shown(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return type(obj)(_shown(v) for v in obj)
    return obj
