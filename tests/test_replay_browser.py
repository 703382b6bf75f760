"""Meshcat replay in a real browser (Debian's chromium through Playwright).

Skipped when chromium (or Playwright) is missing, unless ``CI`` is set: then
that is a failure.  With ``PLANAR_CTRL_SCREENSHOT=docs/img/replay.png`` the
offline-page test also saves its screenshot there (the docs image).
"""

from __future__ import annotations

import io
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from planar_ctrl.replay import ReplayOptions, export_html, frame_rows, replay
from planar_ctrl.replay.arrow import HEAD_LENGTH
from planar_ctrl.results.recording import Recording, read_recording

pytestmark = pytest.mark.browser

# PLANAR_CTRL_CHROMIUM points at another build (or, set to a missing path, checks the skip).
CHROMIUM = os.environ.get("PLANAR_CTRL_CHROMIUM") or (
    "/usr/bin/chromium" if os.path.exists("/usr/bin/chromium") else shutil.which("chromium"))
ARGS = ["--headless", "--no-sandbox", "--enable-unsafe-swiftshader",
        "--disable-background-networking", "--disable-component-update", "--disable-sync",
        "--no-first-run"]
FPS = 30

# Runs in the page: the replay's nodes, the animation's duration, and, after seeking,
# tip and arrow-end positions in the arm's world frame (relative to /meshcat/planar_ctrl).
_INSPECT = """
([tipBody, seekTimes, headLength]) => {
  const THREE = MeshCat.THREE;
  const find = (path) => {
    let node = viewer.scene_tree;
    for (const name of path) { node = node.children[name]; if (!node) return null; }
    return node;
  };
  const kind = (path) => {
    const node = find(path);
    const obj = node && node.children["<object>"];
    return obj ? obj.object.type : null;
  };
  const R = ["meshcat", "planar_ctrl"];
  const arm = find([...R, "arm"]);
  const links = {};
  for (const [name, node] of Object.entries(arm ? arm.children : {})) {
    const visuals = node.children["visuals"];
    links[name] = visuals ? Object.values(visuals.children).flatMap(
      (link) => Object.values(link.children).map(
        (v) => v.children["<object>"] ? v.children["<object>"].object.type : null)) : [];
  }
  const env = find([...R, "environment"]);
  const out = {
    links, envKinds: env ? Object.fromEntries(Object.keys(env.children).map(
      (n) => [n, kind([...R, "environment", n])])) : {},
    desired: kind([...R, "paths", "desired"]), actual: kind([...R, "paths", "actual"]),
    shaft: kind([...R, "force", "shaft"]), head: kind([...R, "force", "head"]),
    payload: kind([...R, "arm", tipBody, "tip", "payload"]),
    duration: viewer.animator.duration, seeks: [],
  };
  const root = find(R).object;
  const inRoot = (obj, local) => {
    const p = obj.localToWorld(local);
    return root.worldToLocal(p).toArray();
  };
  viewer.animator.pause();
  for (const t of seekTimes) {
    viewer.animator.seek(t);
    viewer.scene.updateMatrixWorld(true);
    out.seeks.push({
      tip: inRoot(find([...R, "arm", tipBody, "tip"]).object, new THREE.Vector3()),
      arrowEnd: inRoot(find([...R, "force", "head"]).object,
                       new THREE.Vector3(0, headLength / 2, 0)),
      arrowStart: inRoot(find([...R, "force"]).object, new THREE.Vector3()),
    });
  }
  return out;
}
"""


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    """A headless chromium; skip (or, with CI set, fail) when there is none."""
    def missing(why: str) -> None:
        if os.environ.get("CI"):
            pytest.fail(f"CI is set but {why}")
        pytest.skip(why)

    if not CHROMIUM or not os.path.exists(CHROMIUM):
        missing(f"chromium is not installed ({CHROMIUM or '/usr/bin/chromium'})")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        missing("playwright is not installed")
    with tempfile.TemporaryDirectory(prefix="planar-ctrl-chromium-") as profile, \
            sync_playwright() as pw:
        context = pw.chromium.launch_persistent_context(
            profile, executable_path=CHROMIUM, args=ARGS, headless=True,
            viewport={"width": 1280, "height": 720})
        try:
            yield context
        finally:
            context.close()


@pytest.fixture(scope="module")
def wall(quick_wall: Path) -> Recording:
    """A 3 s wall run that presses on the wall (the paper's task, time-compressed; the
    session's recording, tests/conftest.py)."""
    return read_recording(quick_wall)


def _distinct_colours(png: bytes) -> int:
    from PIL import Image

    with Image.open(io.BytesIO(png)) as image:
        colours = image.convert("RGB").getcolors(maxcolors=1 << 24)
    return len(colours or [])


def _check_page(page: Any, rec: Recording) -> bytes:
    """Assert the scene, timing, final tip position and arrow; return a screenshot."""
    page.wait_for_function("() => window.viewer && viewer.animator.duration > 0",
                           timeout=30_000)
    force = np.linalg.norm(rec.force, axis=1)
    rows, _ = frame_rows(rec.t, ReplayOptions(fps=FPS))
    k = int(rows[np.argmax(force[rows])])  # the keyframe of largest force: no interpolation
    t_end, t_force = float(rec.t[-1]), float(rec.t[k])
    got = page.evaluate(_INSPECT, ["link3", [t_force, t_end], HEAD_LENGTH])
    for link in ("link1", "link2", "link3"):
        assert "Mesh" in got["links"][link], got["links"]
    assert got["envKinds"] == {"wall": "Mesh"}
    assert (got["desired"], got["actual"]) == ("Line", "Line")
    assert (got["shaft"], got["head"], got["payload"]) == ("Mesh", "Mesh", "Mesh")
    assert abs(got["duration"] - t_end) <= 1.0 / FPS
    at_force, at_end = got["seeks"]
    # Seeking to the end puts the tip on the last recorded x, within 1 mm.
    assert np.allclose(at_end["tip"][:2], rec.x[-1, :2], atol=1e-3), at_end
    assert abs(at_end["tip"][2]) < 1e-3
    # The arrow starts at the tip and points along -force, |f| * scale long.
    direction = -rec.force[k] / force[k]
    start, end = np.array(at_force["arrowStart"][:2]), np.array(at_force["arrowEnd"][:2])
    assert np.allclose(start, rec.x[k, :2], atol=1e-3)
    length = float(np.linalg.norm(end - start))
    # The run's largest force is drawn ReplayOptions.arrow_length (0.3 m) long.
    assert abs(length - 0.3 * force[k] / force.max()) < 1e-3
    assert np.allclose((end - start) / length, direction, atol=1e-2)
    # Show the moment of contact for the screenshot.
    page.evaluate("(t) => { viewer.animator.seek(t); viewer.set_dirty(); }", t_force)
    page.wait_for_timeout(500)
    png = page.screenshot()
    assert _distinct_colours(png) > 50  # a blank or failed WebGL canvas has a handful
    return png


def _guard_origin(page: Any, origin: str) -> list[str]:
    """Abort every request that does not go to ``origin``; return the blocked list."""
    blocked: list[str] = []

    def guard(route: Any) -> None:
        if route.request.url.startswith(origin + "/"):
            route.continue_()
        else:
            blocked.append(route.request.url)
            route.abort()

    page.route("**/*", guard)
    return blocked


def _guard_file_only(page: Any) -> tuple[list[str], list[str]]:
    """Abort every non-file:// request; return (blocked, all requests seen) lists."""
    blocked: list[str] = []
    seen: list[str] = []

    def guard(route: Any) -> None:
        if route.request.url.startswith("file://"):
            route.continue_()
        else:
            blocked.append(route.request.url)
            route.abort()

    page.route("**/*", guard)
    page.on("request", lambda request: seen.append(request.url))
    page.add_init_script("window.__csp = []; document.addEventListener("
                         "'securitypolicyviolation', (e) => window.__csp.push(e.blockedURI));")
    return blocked, seen


def test_request_guard_catches_network_access(browser: Any, tmp_path: Path) -> None:
    """Control: a page that does reach for the network is caught by the guard."""
    leaky = tmp_path / "leaky.html"
    leaky.write_text('<!DOCTYPE html><img src="http://192.0.2.1/x.png">'
                     '<script src="https://192.0.2.1/x.js"></script>')
    page = browser.new_page()
    blocked, _ = _guard_file_only(page)
    try:
        page.goto(leaky.as_uri())
        page.wait_for_timeout(300)
    finally:
        page.close()
    assert sorted(blocked) == ["http://192.0.2.1/x.png", "https://192.0.2.1/x.js"]


@pytest.mark.slow
def test_offline_page_from_disk_makes_no_request(browser: Any, wall: Recording,
                                                 tmp_path: Path) -> None:
    """The exported page, opened from file:// with the network cut, shows the whole replay."""
    out = export_html(wall, tmp_path / "wall.html", fps=FPS)
    page = browser.new_page()
    blocked, seen = _guard_file_only(page)
    try:
        page.goto(out.as_uri())
        png = _check_page(page, wall)
        assert blocked == []
        assert all(url.startswith("file://") for url in seen), seen
        assert page.evaluate("window.__csp") == []  # nothing refused by the page's CSP either
        assert page.evaluate("window.planarCtrlReplay.frames") >= FPS * 3
    finally:
        page.close()
    target = os.environ.get("PLANAR_CTRL_SCREENSHOT")
    if target:
        Path(target).parent.mkdir(parents=True, exist_ok=True)
        Path(target).write_bytes(png)


@pytest.mark.slow
def test_served_page_shows_the_replay(browser: Any, wall: Recording) -> None:
    """The loopback server's page gets the scene over its websocket; nothing else is fetched."""
    with replay(wall, fps=FPS, port=0) as viewer:
        origin = viewer.url().split("/planar-ctrl/")[0]
        page = browser.new_page()
        blocked = _guard_origin(page, origin)
        try:
            page.goto(viewer.url())
            _check_page(page, wall)
            assert blocked == []
        finally:
            page.close()
