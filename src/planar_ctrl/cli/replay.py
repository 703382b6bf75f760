"""``planar-ctrl replay``: recordings in Meshcat (served or one offline page), or a clip.

The parser needs only light constants; meshcat and matplotlib are imported when it runs.
"""

from __future__ import annotations

import argparse
import sys
import threading
import warnings
from pathlib import Path
from typing import TYPE_CHECKING

from ..choices import REPLAY_MAX_RUNS, REPLAY_SPEEDS
from ._common import port_number, positive_int

if TYPE_CHECKING:
    from ..results.recording import Recording

__all__ = ["add_parser"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``replay``."""
    p = sub.add_parser(
        "replay", help="replay recordings in Meshcat (browser), export them as HTML, or a clip",
        description="Draw recorded runs in Meshcat: the arm (from the recording's own URDF), "
        "its environment, the desired and actual tip paths and the contact-force arrow, "
        "animated at the recorded timing, with the force and tip error plotted under the "
        f"scene. Several recordings (up to {REPLAY_MAX_RUNS}) are compared on one timeline, one "
        "colour each. Serves on 127.0.0.1 until Ctrl-C; --html writes one offline page; "
        "--gif/--mp4 write a 2-D clip.")
    p.add_argument("recordings", nargs="+", metavar="RECORDING",
                   help="HDF5 recording(s) (planar-ctrl run --out)")
    p.add_argument("--port", type=port_number, default=None,
                   help="port to serve on (default: first free from 7000; 0: any free port)")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to bind (default 127.0.0.1; anything else is reachable from "
                   "the network and warns)")
    out = p.add_mutually_exclusive_group()
    out.add_argument("--html", metavar="OUT.html",
                     help="write one self-contained offline page instead of serving")
    out.add_argument("--gif", metavar="OUT.gif", help="write a 2-D GIF clip instead of serving")
    out.add_argument("--mp4", metavar="OUT.mp4",
                     help="write a 2-D MP4 clip instead of serving (needs ffmpeg)")
    p.add_argument("--force", action="store_true",
                   help="replace an existing --html/--gif/--mp4 file")
    p.add_argument("--highlight", type=positive_int, metavar="N",
                   help="draw run N (from 1, in the order given) opaque, the others "
                   "translucent (default 1)")
    p.add_argument("--no-open", action="store_true", help="do not open a browser tab")
    p.add_argument("--fps", type=positive_int, default=None,
                   help="animation keyframes (or clip frames) per second (default 30; 15 for "
                   "a clip)")
    p.add_argument("--speed", type=_speed, default=1.0,
                   help=f"playback speed, 2 = twice as fast (default 1; "
                   f"{REPLAY_SPEEDS[0]:g} to {REPLAY_SPEEDS[1]:g})")
    p.add_argument("--load-meshes", action="store_true",
                   help="read the mesh files the recording's URDF names (each is named on "
                   "stderr); by default none is read, a recording being data, and those "
                   "links are drawn as rods")
    p.set_defaults(func=_replay)


def _speed(text: str) -> float:
    """argparse type: a playback speed within REPLAY_SPEEDS."""
    lo, hi = REPLAY_SPEEDS
    try:
        value = float(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from err
    if not lo <= value <= hi:  # False for nan
        raise argparse.ArgumentTypeError(f"{text!r} must be a number in {lo:g}..{hi:g}")
    return value


def _size(n: int) -> str:
    return f"{n} bytes ({n / 1e6:.2f} MB)"


def _replay(args: argparse.Namespace) -> int:
    from ..errors import PlanarCtrlWarning
    from ..replay import export_html, load_all

    # Our own warnings (non-loopback host, undrawable geometry) must reach the user every time.
    warnings.simplefilter("always", PlanarCtrlWarning)
    highlight = _highlight(args)
    clip = _check_output(args)  # every check that needs no recording comes first
    recs = load_all(args.recordings)
    if clip:
        return _write_clip(args, recs, clip, highlight)
    fps = args.fps or 30
    if args.html:
        out = export_html(recs, args.html, fps=fps, speed=args.speed, highlight=highlight,
                          force=args.force, load_meshes=args.load_meshes)
        print(f"wrote {out}: {_size(out.stat().st_size)}")
        return 0
    return _serve(args, recs, fps, highlight)


def _highlight(args: argparse.Namespace) -> int | None:
    """The highlighted run from 0 (``None``: the default), once the run count is checked."""
    from ..errors import ConfigError
    from ..replay.runs import check_count

    check_count(len(args.recordings))  # before any file is read
    n = len(args.recordings)
    if args.highlight is not None and args.highlight > n:
        raise ConfigError("--highlight", args.highlight, f"a run number in 1..{n}")
    return None if args.highlight is None else args.highlight - 1


def _check_output(args: argparse.Namespace) -> str | None:
    """The clip to write (``None``: none), once its or the page's target may be written."""
    from ..errors import ConfigError
    from ..files import refuse_input
    from ..replay.clip import check_clip_target
    from ..replay.html import check_target

    clip: str | None = args.gif or args.mp4
    for flag in ("html", "gif", "mp4"):  # never written over what it draws
        refuse_input(getattr(args, flag), args.recordings, f"--{flag}")
    if clip:
        if args.gif and Path(args.gif).suffix.lower() != ".gif":
            raise ConfigError("--gif", args.gif, "a file ending in .gif (or --mp4 OUT.mp4)")
        if args.mp4 and Path(args.mp4).suffix.lower() != ".mp4":
            raise ConfigError("--mp4", args.mp4, "a file ending in .mp4 (or --gif OUT.gif)")
        check_clip_target(clip, args.force)
    elif args.html:
        check_target(args.html, args.force)
    return clip


def _write_clip(args: argparse.Namespace, recs: list[Recording], clip: str,
                highlight: int | None) -> int:
    from ..replay.clip import DEFAULT_CLIP_FPS, write_clip

    info = write_clip(recs, clip, fps=args.fps or DEFAULT_CLIP_FPS, speed=args.speed,
                      highlight=highlight, force=args.force)
    print(f"wrote {info.path}: {info.frames} frames at {info.fps} fps, "
          f"{info.size[0]}x{info.size[1]} px, {_size(info.path.stat().st_size)}")
    return 0


def _serve(args: argparse.Namespace, recs: list[Recording], fps: int,
           highlight: int | None) -> int:
    """Serve the replay until Ctrl-C."""
    from ..errors import terminal_safe
    from ..replay import replay
    from ..replay.viewer import can_open_browser

    viewer = replay(recs, fps=fps, speed=args.speed, host=args.host, port=args.port,
                    open_browser=not args.no_open, highlight=highlight,
                    load_meshes=args.load_meshes)
    try:
        info = viewer.info
        what = (f"{Path(args.recordings[0]).name} ({recs[0].scenario.get('name', 'run')}, "
                f"{info.run_duration:.3g} s)" if len(recs) == 1
                else f"{len(recs)} runs ({info.run_duration:.3g} s at most)")
        print(f"replaying {terminal_safe(what)}: {info.frames} frames at {info.fps:.3g} fps, "
              f"speed {info.speed:g}")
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
