"""One self-contained, offline HTML page of a Meshcat scene.

The page inlines meshcat's viewer bundle (``viewer/dist/main.min.js`` of the
installed meshcat package) and the scene as base64 msgpack commands decoded
in the page itself (meshcat's own static export fetches ``data:`` URLs; this
one makes no request at all).  It is written to a temporary file next to the
target and linked into place (:func:`planar_ctrl.files.write_new`), so an
existing file is never replaced without ``force`` and an interrupted export
leaves nothing under the target name.  Under the scene, a panel
(``panel.js``) shows the legend, a scrub bar and the plots.
"""

from __future__ import annotations

import base64
import json
import os
from collections.abc import Callable, Mapping, Sequence
from functools import cache
from html import escape
from pathlib import Path
from typing import Any

from ..errors import ReplayError
from ..files import write_new

__all__ = ["CSP", "PANEL_PX", "check_target", "panel_js", "render_html", "served_csp", "viewer_js",
           "write_file", "write_html"]

_TEMPLATE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta http-equiv="Content-Security-Policy" content="{csp}">
<title>{title}</title>
<style>
body {{ margin: 0; font: 13px system-ui, sans-serif; }}
#meshcat-pane {{ width: 100vw; height: calc(100vh - {panel_px}px); overflow: hidden; }}
#planar-ctrl-panel {{ height: {panel_px}px; box-sizing: border-box; padding: 4px 8px;
  overflow: auto; border-top: 1px solid #ccc; background: #fafafa; }}
.pc-legend {{ margin: 0; padding: 0; list-style: none; display: flex; flex-wrap: wrap;
  gap: 2px 16px; }}
.pc-run {{ opacity: 0.75; }} .pc-highlight {{ opacity: 1; font-weight: 600; }}
.pc-swatch {{ display: inline-block; width: 12px; height: 12px; margin-right: 4px;
  vertical-align: middle; border-radius: 2px; }}
.pc-bar {{ display: flex; align-items: center; gap: 8px; margin: 3px 0; }}
.pc-scrub {{ flex: 1; }} .pc-clock {{ min-width: 7em; font-variant-numeric: tabular-nums; }}
.pc-plots {{ display: flex; gap: 8px; }}
.pc-holder {{ flex: 1; position: relative; min-width: 0; }}
.pc-plot {{ display: block; width: 100%; height: 150px; }}
.pc-frame {{ fill: #fff; stroke: #bbb; }} .pc-title, .pc-tick {{ font-size: 11px; fill: #333; }}
.pc-cursor {{ position: absolute; left: 0; top: 0; width: 1.5px; background: #d00;
  will-change: transform; pointer-events: none; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="planar-ctrl-panel"></div>
<script>
{viewer_js}
</script>
<script>
{panel_js}
</script>
<script id="planar-ctrl-info" type="application/json">{info}</script>
<script id="planar-ctrl-scene" type="application/json">{commands}</script>
<script id="planar-ctrl-panel-data" type="application/json">{panel}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function (pane) {{
  // meshcat sizes its canvas to the window's height; the panel takes part of it.
  var resize = viewer.set_3d_pane_size.bind(viewer);
  viewer.set_3d_pane_size = function (w, h) {{
    resize(w === undefined ? pane.offsetWidth : w, h === undefined ? pane.offsetHeight : h);
  }};
  viewer.set_3d_pane_size();
}})(document.getElementById("meshcat-pane"));
if (window.planarCtrlOnCommand) {{  // a test's (or a notebook's) spy on every command
  var handle = viewer.handle_command.bind(viewer);
  viewer.handle_command = function (cmd) {{ window.planarCtrlOnCommand(cmd); handle(cmd); }};
}}
window.planarCtrlPanel = new PlanarCtrlPanel(document.getElementById("planar-ctrl-panel"));
planarCtrlPanel.start();
(function () {{
  var decode = function (text) {{
    var raw = atob(text);
    var bytes = new Uint8Array(raw.length);
    for (var k = 0; k < raw.length; k++) {{ bytes[k] = raw.charCodeAt(k); }}
    return bytes;
  }};
  var commands = JSON.parse(document.getElementById("planar-ctrl-scene").textContent);
  for (var i = 0; i < commands.length; i++) {{
    viewer.handle_command_bytearray(decode(commands[i]));
  }}
  window.planarCtrlReplay = JSON.parse(document.getElementById("planar-ctrl-info").textContent);
  var panel = JSON.parse(document.getElementById("planar-ctrl-panel-data").textContent);
  if (panel) {{ planarCtrlPanel.load(panel); }}
  {connect}
}})();
</script>
</body>
</html>
"""

#: Height of the legend, scrub bar and plots under the scene [CSS px].
PANEL_PX = 240

# The served page: scene and panel come over the websocket (text frames: panel JSON).
_CONNECT = """var ws = new WebSocket("ws://" + location.host + "/");
  ws.binaryType = "arraybuffer";
  viewer.connection = ws;
  window.planarCtrlMessages = 0;
  ws.onmessage = function (msg) {
    window.planarCtrlMessages++;
    if (typeof msg.data === "string") {
      var data = JSON.parse(msg.data);
      if (data.frame) {  // a live frame: its transforms, then say so once it is drawn
        for (var f = 0; f < data.frame.length; f++) {
          viewer.handle_command({type: "set_transform", path: data.frame[f].path,
                                 matrix: data.frame[f].matrix});
        }
        requestAnimationFrame(function () {
          requestAnimationFrame(function () { ws.send("planar-ctrl:frame-shown"); });
        });
        return;
      }
      if (data.info) { window.planarCtrlReplay = data.info; }
      planarCtrlPanel.load(data.panel);
    } else {
      viewer.handle_command_bytearray(new Uint8Array(msg.data));
    }
  };"""

#: The page may run its own inline code and nothing from anywhere else: no fetch, no socket.
CSP = ("default-src 'none'; script-src 'unsafe-inline' 'unsafe-eval'; "
       "style-src 'unsafe-inline'; img-src data: blob:; worker-src blob:")


@cache
def viewer_js() -> str:
    """meshcat's viewer bundle, checked to be safe to inline in a ``<script>``."""
    import meshcat

    path = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise ReplayError(f"meshcat's viewer bundle {path} cannot be read: {err}") from err
    lowered = text.lower()
    if "</script" in lowered or "<!--" in lowered:
        # Either would end or confuse the inline <script>; no known meshcat release has them.
        raise ReplayError(f"meshcat's viewer bundle {path} cannot be inlined safely")
    return text


def _json_in_script(obj: Any) -> str:
    # "<" escaped so no value can close the <script> element early.
    return json.dumps(obj, separators=(",", ":")).replace("<", "\\u003c")


@cache
def panel_js() -> str:
    """The panel's script (``panel.js``, shipped with the package)."""
    text = (Path(__file__).parent / "panel.js").read_text(encoding="utf-8")
    if "</script" in text.lower():
        raise ReplayError("panel.js cannot be inlined safely")  # a packaging mistake
    return text


def served_csp(host: str) -> str:
    """The served page's policy: :data:`CSP` plus its own websocket, and nothing else."""
    return f"{CSP}; connect-src ws://{host}"


def render_html(messages: Sequence[bytes], info: Mapping[str, Any], title: str,
                panel: Mapping[str, Any] | None = None, *, served_host: str | None = None
                ) -> str:
    """The page: viewer, scene commands, ``info`` (``window.planarCtrlReplay``) and the panel.

    With ``served_host`` (``host:port``) the page connects to that server's websocket for
    the scene and the panel instead of carrying them.
    """
    commands = [base64.b64encode(m).decode("ascii") for m in messages]
    csp = CSP if served_host is None else served_csp(served_host)
    return _TEMPLATE.format(title=escape(title), csp=csp, viewer_js=viewer_js(),
                            panel_js=panel_js(), info=_json_in_script(dict(info)),
                            commands=_json_in_script(commands),
                            panel=_json_in_script(dict(panel) if panel is not None else None),
                            panel_px=PANEL_PX,
                            connect="" if served_host is None else _CONNECT)


def check_target(path: str | Path, force: bool = False) -> Path:
    """``path`` if a new file may be written there (before any work is done).

    Raises:
        ReplayError: It exists and ``force`` is off, it is a folder, or its folder is
            missing or not writable.
    """
    target = Path(path)
    if target.is_dir():
        raise ReplayError(f"{target}: is a folder; give a file name")
    if (target.exists() or target.is_symlink()) and not force:
        raise ReplayError(f"{target}: exists; refusing to overwrite it (choose another path, "
                          "or --force)")
    folder = target.parent
    if not folder.is_dir():
        raise ReplayError(f"{target}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ReplayError(f"{target}: folder {folder} is not writable")
    return target


def write_file(path: str | Path, write: Callable[[Path], None], *, force: bool = False,
               suffix: str = ".tmp") -> Path:
    """``write(tmp)`` then ``tmp`` put in place atomically (:func:`planar_ctrl.files.write_new`).

    Raises:
        ReplayError: ``path`` exists (without ``force``), or the folder or the write fails;
            nothing is left under ``path`` then.
    """
    target = check_target(path, force)
    try:
        write_new(target, write, force=force, suffix=suffix)
    except FileExistsError as err:
        raise ReplayError(f"{target}: exists; refusing to overwrite it (choose another path, "
                          "or --force)") from err
    except OSError as err:
        raise ReplayError(f"{target}: write failed: {err.strerror or err}") from err
    return target


def write_html(text: str, path: str | Path, *, force: bool = False) -> Path:
    """Write ``text`` to ``path`` atomically; never over an existing file without ``force``.

    Raises:
        ReplayError: See :func:`write_file`.
    """
    def write(tmp: Path) -> None:
        tmp.write_text(text, encoding="utf-8")

    return write_file(path, write, force=force, suffix=".html")
