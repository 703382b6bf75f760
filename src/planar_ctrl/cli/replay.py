"""``planar-ctrl replay``: a recording in Meshcat, served on loopback or exported as one page."""

from __future__ import annotations

import argparse
import sys
import threading
import warnings
from pathlib import Path

from ._common import port_number, positive_float, positive_int

__all__ = ["add_parser"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``replay``."""
    p = sub.add_parser(
        "replay", help="replay a recording in Meshcat (browser) or export it as HTML",
        description="Draw a recorded run in Meshcat: the arm (from the recording's own URDF), "
        "its environment, the desired and actual tip paths and the contact-force arrow, "
        "animated at the recorded timing. Serves it on 127.0.0.1 until Ctrl-C, or with "
        "--html writes one offline HTML page and exits.")
    p.add_argument("recording", help="HDF5 recording (planar-ctrl run --out)")
    p.add_argument("--port", type=port_number, default=None,
                   help="port to serve on (default: first free from 7000; 0: any free port)")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to bind (default 127.0.0.1; anything else is reachable from "
                   "the network and warns)")
    p.add_argument("--html", metavar="OUT.html",
                   help="write one self-contained offline page instead of serving "
                   "(never overwrites)")
    p.add_argument("--no-open", action="store_true", help="do not open a browser tab")
    p.add_argument("--fps", type=positive_int, default=30,
                   help="animation keyframes per second (default 30)")
    p.add_argument("--speed", type=positive_float, default=1.0,
                   help="playback speed, 2 = twice as fast (default 1)")
    p.set_defaults(func=_replay)


def _size(n: int) -> str:
    return f"{n} bytes ({n / 1e6:.2f} MB)"


def _replay(args: argparse.Namespace) -> int:
    from ..errors import PlanarCtrlWarning
    from ..replay import export_html, load, replay
    from ..replay.viewer import can_open_browser

    # Our own warnings (non-loopback host, undrawable geometry) must reach the user every time.
    warnings.simplefilter("always", PlanarCtrlWarning)
    rec = load(args.recording)
    if args.html:
        out = export_html(rec, args.html, fps=args.fps, speed=args.speed)
        print(f"wrote {out}: {_size(out.stat().st_size)}")
        return 0
    viewer = replay(rec, fps=args.fps, speed=args.speed, host=args.host, port=args.port,
                    open_browser=not args.no_open)
    try:
        info = viewer.info
        name = rec.scenario.get("name", "run")
        print(f"replaying {Path(args.recording).name} ({name}, {info.run_duration:.3g} s): "
              f"{info.frames} frames at {info.fps:.3g} fps, speed {info.speed:g}")
        print(f"Meshcat viewer: {viewer.url()}", flush=True)
        if not args.no_open and not can_open_browser():
            print("no display here: open that URL in a browser (ssh -L forwards it)",
                  file=sys.stderr)
        print("press Ctrl-C to stop", file=sys.stderr, flush=True)
        threading.Event().wait()  # until Ctrl-C
    except KeyboardInterrupt:
        print("stopped", file=sys.stderr)
    finally:
        viewer.close()
    return 0
