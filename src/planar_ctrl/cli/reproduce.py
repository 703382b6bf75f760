"""``planar-ctrl reproduce``: every run, figure and table of the paper's section 4.

The parser needs only light constants; the runs' stack is imported when it runs.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from ..choices import QUICK_OVERRIDES

if TYPE_CHECKING:
    from ..paper.reproduce import ReproduceConfig

__all__ = ["add_arguments", "add_parser", "config_from_args"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``reproduce`` (shared with ``sims/reproduce_paper.py``)."""
    quick = ", ".join(f"{k}={v:g}" for d in QUICK_OVERRIDES.values() for k, v in d.items())
    p.add_argument("--out", default="reproduction", metavar="DIR",
                   help="output folder (default ./reproduction)")
    p.add_argument("--quick", action="store_true", help=f"shortened tasks for CI ({quick})")
    p.add_argument("--force", action="store_true", help="overwrite existing recordings")
    p.add_argument("--runs", metavar="DIR", help="recordings folder (default DIR/runs)")
    p.add_argument("--doc", metavar="FILE",
                   help="Markdown file whose GENERATED: tables block to rewrite (default: "
                   "DIR.md if it has the markers, e.g. docs/reproduction.md for --out "
                   "docs/reproduction)")
    p.add_argument("--no-doc", action="store_true", help="do not rewrite any document")
    p.add_argument("--all-figures", action="store_true",
                   help="per-run figures of every run, not only the paper's three")
    p.add_argument("--controllers", metavar="A,B",
                   help="comma-separated registry names (default: every registered one)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``reproduce``."""
    p = sub.add_parser("reproduce", help="run everything the paper reports; tables and figures",
                       description="Run the wall and circle tasks with every registry "
                       "controller (proposed, the nn-pid ablation of Fig. 5, the baselines); "
                       "write recordings, figures, tables.md and tables.json.")
    add_arguments(p)
    p.set_defaults(func=_reproduce)


def config_from_args(args: argparse.Namespace) -> ReproduceConfig:
    """The :class:`ReproduceConfig` of parsed options."""
    from ..paper.reproduce import ReproduceConfig

    names = (tuple(n.strip() for n in args.controllers.split(",") if n.strip())
             if args.controllers else None)
    return ReproduceConfig(out=Path(args.out), quick=args.quick, force=args.force,
                           runs_dir=Path(args.runs) if args.runs else None,
                           doc=Path(args.doc) if args.doc else None, auto_doc=not args.no_doc,
                           all_figures=args.all_figures, controllers=names, quiet=args.quiet)


def _reproduce(args: argparse.Namespace) -> int:
    from ..paper.reproduce import reproduce

    result = reproduce(config_from_args(args))
    diverged = [r for r in result.runs
                if r.status != "completed" and not r.status.startswith("error")]
    print(f"wrote {result.tables_md} and {result.tables_json}")
    print(f"wrote {len(result.figures)} figures under {Path(args.out) / 'figures'}")
    print(f"wrote {sum(r.path is not None for r in result.runs)} recordings")
    if result.doc is not None:
        print(f"rewrote the generated tables of {result.doc}")
    for r in diverged:
        print(f"note: {r.task}/{r.label} stopped early: {r.status}", file=sys.stderr)
    for r in result.failed:
        print(f"planar-ctrl: {r.task}/{r.label}: {r.status}", file=sys.stderr)
    return 1 if result.failed else 0
