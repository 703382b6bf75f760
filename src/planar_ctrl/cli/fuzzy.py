"""``planar-ctrl fuzzy``: export the paper's rule systems and plot their control surfaces.

The parser needs only argparse; numpy, the rule systems and matplotlib are imported
when a command runs.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import ConfigError
from ..files import folder_refusal, write_new

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..fuzzy import FuzzySystem

__all__ = ["MAX_POINTS", "add_parser"]

MAX_POINTS = 2001  # a 2001 x 2001 surface is already 4 M evaluations; more is a typo


def _points(text: str) -> int:
    try:
        value = int(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not an integer (allowed: integers 2..{MAX_POINTS})") from err
    if not 2 <= value <= MAX_POINTS:
        raise argparse.ArgumentTypeError(f"{value} is out of range (allowed: 2..{MAX_POINTS})")
    return value


def _system(table: int) -> FuzzySystem:
    from ..fuzzy import table1_system, table2_system

    return table1_system() if table == 1 else table2_system()


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``fuzzy`` with its ``export`` and ``surface`` sub-commands."""
    p = subparsers.add_parser("fuzzy", help="the fuzzy rule systems of Tables 1 and 2",
                              description="Export the paper's fuzzy systems or evaluate "
                              "their control surfaces (inputs on normalised universes).")
    sub = p.add_subparsers(dest="fuzzy_command", required=True, metavar="SUBCOMMAND")

    ex = sub.add_parser("export", help="write a system as JSON or MATLAB .fis",
                        description="Write Table 1 (fuzzy PID) or Table 2 (fuzzy gain) "
                        "as planar-ctrl JSON or MATLAB Fuzzy Logic Toolbox .fis text.")
    ex.add_argument("--table", type=int, choices=(1, 2), required=True)
    ex.add_argument("--format", choices=("json", "fis"), default="json")
    ex.add_argument("--out", metavar="FILE", help="write here instead of stdout")
    ex.add_argument("--force", action="store_true", help="overwrite an existing --out")
    ex.set_defaults(func=_export)

    sf = sub.add_parser("surface", help="evaluate the output over a K x K input grid",
                        description="Evaluate the system on K evenly spaced e and de values "
                        "spanning each input universe; print JSON or save a 3-D plot.")
    sf.add_argument("--table", type=int, choices=(1, 2), required=True)
    sf.add_argument("--points", type=_points, default=41, metavar="K",
                    help=f"grid points per input, 2..{MAX_POINTS} (default 41)")
    sf.add_argument("--json", action="store_true",
                    help='print {"e": [K], "de": [K], "out": [K][K]}; out[i][j] at e[i], de[j]')
    sf.add_argument("--out", metavar="FILE",
                    help="file to write (PNG default: fuzzy-table<N>-surface.png; with --json "
                    "the JSON goes here instead of stdout)")
    sf.add_argument("--force", action="store_true", help="overwrite an existing --out")
    sf.set_defaults(func=_surface)


def _write(path: str, data: str | Figure, force: bool = False) -> None:
    """Write a new file atomically (a temporary twin, then a rename), never silently over one."""
    target = Path(path)
    if target.exists() and not force:
        raise ConfigError("--out", path, "a new file, or --force to overwrite it")
    refusal = folder_refusal(target.parent)
    if refusal is not None:
        raise ConfigError("--out", path, "a file in a writable folder", detail=refusal)
    if not isinstance(data, str):
        kinds = sorted(data.canvas.get_supported_filetypes())
        if target.suffix.lower().lstrip(".") not in kinds:
            raise ConfigError("--out", path, "a file name ending in one of "
                              + ", ".join("." + k for k in kinds))

    def write(tmp: Path) -> None:
        if isinstance(data, str):
            tmp.write_text(data, encoding="utf-8")
        else:
            data.savefig(tmp, dpi=120)

    try:
        write_new(target, write, force=force, suffix=target.suffix)
    except FileExistsError as err:
        raise ConfigError("--out", path, "a new file, or --force to overwrite it") from err
    except OSError as err:
        raise ConfigError("--out", path, "a writable file path", detail=str(err)) from err


def _export(args: argparse.Namespace) -> int:
    from ..fuzzy import to_fis, to_json

    system = _system(args.table)
    if args.format == "json":
        text = json.dumps(to_json(system), indent=2) + "\n"
    else:
        text = to_fis(system, name=f"planar_ctrl_table{args.table}")
    return _emit(args.out, text, args.force)


def _emit(out: str | None, text: str, force: bool = False) -> int:
    """Write ``text`` to ``out`` (printing its path) or to stdout."""
    if out:
        _write(out, text, force)
        print(out)
    else:
        sys.stdout.write(text)
    return 0


def _surface(args: argparse.Namespace) -> int:
    import numpy as np

    system = _system(args.table)
    e_var, de_var = system.inputs
    e = np.linspace(*e_var.universe, args.points)
    de = np.linspace(*de_var.universe, args.points)
    out = system.evaluate_many(e[:, None], de[None, :])
    if args.json:
        text = json.dumps({"e": e.tolist(), "de": de.tolist(), "out": out.tolist()}) + "\n"
        return _emit(args.out, text, args.force)
    from ..errors import require_extra

    require_extra("figures", "the fuzzy surface plot")
    # Figure + Agg canvas directly: no pyplot state, no global backend switch for the caller.
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 5.5))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(projection="3d")
    E, DE = np.meshgrid(e, de, indexing="ij")
    ax.plot_surface(E, DE, out, cmap="viridis", linewidth=0, antialiased=True)
    ax.set_xlabel(f"{e_var.name} (normalised)")
    ax.set_ylabel(f"{de_var.name} (normalised)")
    ax.set_zlabel(system.output.name)
    title = "Table 1: fuzzy PID" if args.table == 1 else "Table 2: fuzzy gain"
    ax.set_title(f"{title} ({args.points}x{args.points}, exact centroid)")
    path = args.out or f"fuzzy-table{args.table}-surface.png"
    _write(path, fig, args.force)
    print(path)
    return 0
