"""Reproduce the paper's section 4: every run, figure and table, in one go.

Usage::

    python sims/reproduce_paper.py                    # full tasks, into ./reproduction
    python sims/reproduce_paper.py --quick            # shortened tasks (CI)
    python sims/reproduce_paper.py --out docs/reproduction --force   # regenerate the doc

The same code as ``planar-ctrl reproduce`` (:mod:`planar_ctrl.paper.reproduce`).
"""

from __future__ import annotations

import argparse
import sys

from planar_ctrl import PlanarCtrlError
from planar_ctrl.cli.reproduce import add_arguments, config_from_args
from planar_ctrl.paper.reproduce import reproduce


def main(argv: list[str] | None = None) -> int:
    """Parse the options, reproduce, print where everything went; the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(parser)
    args = parser.parse_args(argv)
    try:
        result = reproduce(config_from_args(args))
    except PlanarCtrlError as err:
        print(f"reproduce_paper: error: {err}", file=sys.stderr)
        return 2
    print(result.tables_md.read_text())
    for r in result.runs:
        print(f"{r.task:7s} {r.label:20s} {r.status[:70]}")
    return 1 if result.failed else 0


if __name__ == "__main__":
    sys.exit(main())
