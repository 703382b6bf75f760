"""Compare two folders of recordings run by run: how far apart are the same runs?

Usage::

    python bench/compare_runs.py OLD_DIR NEW_DIR

For every recording name present in both folders (e.g. two ``planar-ctrl
reproduce --out DIR`` of two releases, ``DIR/runs/*.h5``) it prints the number of
rows, max |dq| [rad], max |dtau| [N m], max |df_n| [N], the largest difference
over the controller signals the two share, and whether the signal names agree.
``docs/benchmarks.md`` quotes its output for the plant/kernel split.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

try:
    import planar_ctrl  # noqa: F401
except ImportError:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from planar_ctrl import read_recording


def main(argv: list[str] | None = None) -> int:
    """Print the comparison table; 0, or 2 when a folder has no recording."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old", type=Path, help="folder of recordings (searched recursively)")
    parser.add_argument("new", type=Path, help="folder of recordings (searched recursively)")
    args = parser.parse_args(argv)
    old = {p.name: p for p in sorted(args.old.rglob("*.h5"))}
    new = {p.name: p for p in sorted(args.new.rglob("*.h5"))}
    common = sorted(set(old) & set(new))
    if not common:
        print(f"no recording name in both {args.old} and {args.new}", file=sys.stderr)
        return 2
    print(f"{'recording':40s} {'rows':>7s} {'max|dq|':>9s} {'max|dtau|':>9s} {'max|dfn|':>9s} "
          f"{'max|dsig|':>9s} names")
    worst = [0.0, 0.0]
    for name in common:
        a, b = read_recording(old[name]), read_recording(new[name])
        rows = min(a.data["q"].shape[0], b.data["q"].shape[0])
        same_rows = a.data["q"].shape[0] == b.data["q"].shape[0]
        dq = float(np.abs(a.data["q"][:rows] - b.data["q"][:rows]).max())
        dtau = float(np.abs(a.data["tau"][:rows] - b.data["tau"][:rows]).max())
        dfn = float(np.abs(a.data["f_n"][:rows] - b.data["f_n"][:rows]).max())
        shared = set(a.signals) & set(b.signals)
        dsig = max((float(np.abs(np.asarray(a.signals[k])[:rows] - np.asarray(b.signals[k])[:rows]
                                 ).max()) for k in shared), default=0.0)
        names = "same" if list(a.signals) == list(b.signals) else "DIFFER"
        worst = [max(worst[0], dq), max(worst[1], dtau)]
        print(f"{name:40s} {rows:7d}{'' if same_rows else '*'} {dq:9.2e} {dtau:9.2e} {dfn:9.2e} "
              f"{dsig:9.2e} {names}")
    print(f"\n{len(common)} runs; max |dq| {worst[0]:.2e} rad, max |dtau| {worst[1]:.2e} N m"
          " (* rows differ: compared over the shorter)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
