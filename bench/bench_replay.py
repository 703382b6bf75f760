"""The replay page's frame rate for 1, 2, 4 and 8 compared runs, and run --live's overhead.

Usage::

    python bench/bench_replay.py            # both parts
    python bench/bench_replay.py --quick    # shorter windows and fewer repeats
    python bench/bench_replay.py --part fps | --part live

**Frame rate.**  Eight 6 s wall runs (four controllers, two durations of the
approach) are recorded; for N = 1, 2, 4, 8 the offline compare page of the first
N is opened in Debian's headless chromium (the tests' flags: software WebGL via
SwiftShader, a 1280x720 viewport), the animation is played from the start, and
for ``--window`` seconds the page counts ``requestAnimationFrame`` callbacks and
meshcat renders (``viewer.render`` wrapped).  Printed: renders per second, the
ratio to one run, and the slowest frame interval.

**Live overhead.**  The same run (the wall task, ``proposed``) is simulated
alternately with and without a live view in one process, ``--repeat`` times
each: with it, a :class:`~planar_ctrl.replay.live.LiveView` on a loopback
server streaming to (a) a headless chromium page, which draws every frame with
software WebGL on the same cores, or (b) a websocket client process that
acknowledges each frame at once (a browser that draws in no time: the stream's
own cost at the full 30 frames a second).  Compared: the stepping loop's wall time
(``SimResult.wall_seconds``), median of the repeats, for the compiled kernel
path and the per-step Python path (``kernels=False``), and the time spent in
the live hook itself.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

try:  # the installed package; else this checkout's source
    import planar_ctrl  # noqa: F401
except ImportError:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from planar_ctrl import RunSpec, run
from planar_ctrl.replay import export_html
from planar_ctrl.replay.live import LiveView
from planar_ctrl.replay.server import FRAME_SHOWN
from planar_ctrl.replay.viewer import ReplayViewer, ServerWindow

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--enable-unsafe-swiftshader",
        "--disable-background-networking", "--disable-component-update", "--disable-sync",
        "--no-first-run"]
CONTROLLERS = ("proposed", "pd-gravity", "impedance", "hybrid")

_MEASURE = """
async (window_s) => {
  let renders = 0, frames = 0;
  const render = viewer.render.bind(viewer);
  viewer.render = () => { renders++; render(); };
  viewer.animator.reset(); viewer.animator.play();
  const stamps = [];
  const t0 = performance.now();
  await new Promise((done) => {
    const tick = (now) => {
      frames++; stamps.push(now);
      if (now - t0 < window_s * 1000) requestAnimationFrame(tick); else done();
    };
    requestAnimationFrame(tick);
  });
  const elapsed = (performance.now() - t0) / 1000;
  let worst = 0;
  for (let i = 1; i < stamps.length; i++) worst = Math.max(worst, stamps[i] - stamps[i - 1]);
  return {renders: renders / elapsed, frames: frames / elapsed, worst_ms: worst};
}
"""


def _browser(pw: Any, profile: str) -> Any:
    return pw.chromium.launch_persistent_context(profile, executable_path=CHROMIUM, args=ARGS,
                                                 headless=True,
                                                 viewport={"width": 1280, "height": 720})


def _recordings(folder: Path, duration: float) -> list[Path]:
    paths = []
    for i in range(8):
        name = CONTROLLERS[i % 4]
        approach = 1.0 + 0.5 * (i // 4)
        path = folder / f"run{i}-{name}.h5"
        run(RunSpec(scenario="wall", controller=name, duration=duration,
                    overrides={"scenario.t_approach": approach, "scenario.t_wall": 1.0}),
            out=path)
        paths.append(path)
    return paths


def bench_fps(window: float) -> None:
    """Print the page's frame rate for 1, 2, 4 and 8 runs."""
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as tmp, tempfile.TemporaryDirectory() as profile, \
            sync_playwright() as pw:
        folder = Path(tmp)
        recs = _recordings(folder, duration=window + 2.0)
        context = _browser(pw, profile)
        print(f"frame rate of the offline compare page, headless chromium (SwiftShader), "
              f"1280x720, {window:g} s of playback")
        print(f"{'runs':>5} {'renders/s':>10} {'rAF/s':>8} {'vs 1 run':>9} {'worst frame':>12}")
        base = None
        for n in (1, 2, 4, 8):
            page_path = export_html(recs[:n], folder / f"compare{n}.html")
            page = context.new_page()
            page.goto(page_path.as_uri())
            page.wait_for_function("() => window.viewer && viewer.animator.duration > 0")
            page.wait_for_timeout(500)
            got = page.evaluate(_MEASURE, window)
            page.close()
            base = base or got["renders"]
            print(f"{n:>5} {got['renders']:>10.1f} {got['frames']:>8.1f} "
                  f"{got['renders'] / base:>9.2f} {got['worst_ms']:>10.0f} ms")
        context.close()


_CLIENT = """
import asyncio, sys
import tornado.websocket

async def main(url, ack):
    conn = await tornado.websocket.websocket_connect(url)
    print("ready", flush=True)
    while True:
        msg = await conn.read_message()
        if msg is None:
            return
        if isinstance(msg, str) and msg.startswith('{"frame":'):
            await conn.write_message(ack)

asyncio.run(main(sys.argv[1], sys.argv[2]))
"""


class _InstantClient:
    """A websocket client process that answers every live frame at once: a browser that
    draws in no time, so the stream's own cost shows at the full ``fps``."""

    def __init__(self, url: str) -> None:
        ws = url.replace("http://", "ws://").split("/planar-ctrl/")[0] + "/"
        self.proc = subprocess.Popen([sys.executable, "-c", _CLIENT, ws, FRAME_SHOWN],
                                     stdout=subprocess.PIPE, text=True)
        assert self.proc.stdout is not None
        self.proc.stdout.readline()  # "ready"

    def close(self) -> None:
        self.proc.terminate()
        self.proc.wait(10)


def bench_live(repeat: int, duration: float, settle: float) -> None:
    """Print the stepping loop's time with and without a live view, side by side."""
    from playwright.sync_api import sync_playwright

    print(f"\nrun --live overhead: wall task (proposed), {duration:g} s simulated, median of "
          f"{repeat} alternating runs each")
    print("  page: a headless chromium page draws the stream (software WebGL, on the same "
          f"cores; given {settle:g} s to settle first)")
    print("  instant: a websocket client that acknowledges every frame at once (the stream's "
          "own cost at the full 30 frames/s)")
    print("  fps: --live-fps, the most frames a second")
    print("  in hook: time in the live hook itself, over the plain run's time")
    print(f"{'path':>7} {'client':>8} {'fps':>4} {'without [s]':>12} {'with [s]':>9} "
          f"{'overhead':>9} {'in hook':>8} {'frames':>7}")
    with tempfile.TemporaryDirectory() as profile, sync_playwright() as pw:
        context = _browser(pw, profile)
        for kernels in (True, False):
            spec = RunSpec(scenario="wall", controller="proposed", duration=duration,
                           kernels=kernels)
            run(spec)  # warm-up: imports, caches
            for client, fps in (("page", 30), ("page", 5), ("instant", 30)):
                plain: list[float] = []
                live: list[float] = []
                poses: list[int] = []
                hook: list[float] = []
                for _ in range(repeat):
                    plain.append(run(spec).result.wall_seconds)
                    viewer = ReplayViewer(window=ServerWindow("127.0.0.1", 0))
                    page: Any = None
                    instant: _InstantClient | None = None
                    try:
                        view = LiveView(viewer, fps=fps)
                        if client == "page":
                            page = context.new_page()
                            page.goto(viewer.url())
                        else:
                            instant = _InstantClient(viewer.url())
                        viewer.window.server.wait_for_viewer(30)
                        time.sleep(settle if client == "page" else 0.2)
                        live.append(run(spec, watch=view.watch).result.wall_seconds)
                        poses.append(view.stats.poses)
                        hook.append(view.stats.seconds)
                    finally:
                        if page is not None:
                            page.close()
                        if instant is not None:
                            instant.close()
                        viewer.close()
                a, b = statistics.median(plain), statistics.median(live)
                print(f"{'kernel' if kernels else 'python':>7} {client:>8} {fps:>4} {a:>12.4f} "
                      f"{b:>9.4f} {(b / a - 1) * 100:>8.1f}% "
                      f"{statistics.median(hook) / a * 100:>7.2f}% "
                      f"{statistics.median(poses):>7.0f}")
        context.close()


def main() -> None:
    """Run the chosen parts."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="shorter windows, fewer repeats")
    parser.add_argument("--part", choices=("fps", "live", "all"), default="all")
    parser.add_argument("--window", type=float, default=None,
                        help="seconds of playback measured per page (default 4; 2 quick)")
    parser.add_argument("--repeat", type=int, default=None,
                        help="runs with and without live each (default 7; 3 quick)")
    parser.add_argument("--settle", type=float, default=2.0,
                        help="seconds the live page gets after loading, before the run "
                        "(default 2)")
    args = parser.parse_args()
    if not Path(CHROMIUM).exists():
        sys.exit(f"bench_replay: needs Debian's chromium at {CHROMIUM}")
    window = args.window or (2.0 if args.quick else 4.0)
    repeat = args.repeat or (3 if args.quick else 7)
    if args.part in ("fps", "all"):
        bench_fps(window)
    if args.part in ("live", "all"):
        bench_live(repeat, duration=5.0 if args.quick else 20.0, settle=args.settle)


if __name__ == "__main__":
    main()
