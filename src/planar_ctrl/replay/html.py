"""One self-contained, offline HTML page of a Meshcat scene.

The page inlines meshcat's viewer bundle (``viewer/dist/main.min.js`` of the
installed meshcat package) and the scene as base64 msgpack commands decoded
in the page itself (meshcat's own static export fetches ``data:`` URLs; this
one makes no request at all).  It is written to a temporary file next to the
target and hard-linked into place, so an existing file is never replaced and
an interrupted export leaves nothing under the target name.
"""

from __future__ import annotations

import base64
import json
import os
import tempfile
from collections.abc import Mapping, Sequence
from functools import cache
from html import escape
from pathlib import Path
from typing import Any

from ..errors import ReplayError

__all__ = ["CSP", "check_target", "render_html", "viewer_js", "write_html"]

_TEMPLATE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta http-equiv="Content-Security-Policy" content="{csp}">
<title>{title}</title>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<script>
{viewer_js}
</script>
<script id="planar-ctrl-info" type="application/json">{info}</script>
<script id="planar-ctrl-scene" type="application/json">{commands}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function () {{
  var commands = JSON.parse(document.getElementById("planar-ctrl-scene").textContent);
  for (var i = 0; i < commands.length; i++) {{
    var text = atob(commands[i]);
    var bytes = new Uint8Array(text.length);
    for (var k = 0; k < text.length; k++) {{ bytes[k] = text.charCodeAt(k); }}
    viewer.handle_command_bytearray(bytes);
  }}
  window.planarCtrlReplay = JSON.parse(document.getElementById("planar-ctrl-info").textContent);
}})();
</script>
</body>
</html>
"""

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


def render_html(messages: Sequence[bytes], info: Mapping[str, Any], title: str) -> str:
    """The page: viewer, scene commands and ``info`` (exposed as ``window.planarCtrlReplay``)."""
    commands = [base64.b64encode(m).decode("ascii") for m in messages]
    return _TEMPLATE.format(title=escape(title), csp=CSP, viewer_js=viewer_js(),
                            info=_json_in_script(dict(info)), commands=_json_in_script(commands))


def check_target(path: str | Path) -> Path:
    """``path`` if a new page may be written there.

    Raises:
        ReplayError: It exists (pages are never overwritten) or its folder does not.
    """
    target = Path(path)
    if target.exists() or target.is_symlink():
        raise ReplayError(f"{target}: exists; refusing to overwrite it (choose another path)")
    if not target.parent.is_dir():
        raise ReplayError(f"{target}: folder {target.parent} does not exist")
    return target


def write_html(text: str, path: str | Path) -> Path:
    """Write ``text`` to a new file ``path`` atomically.

    Raises:
        ReplayError: ``path`` exists (it is never overwritten), its folder does
            not exist, or the write fails.
    """
    target = check_target(path)
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp",
                                        dir=target.parent)
    except OSError as err:
        raise ReplayError(f"{target}: cannot write in {target.parent}: {err}") from err
    tmp = Path(tmp_name)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)  # mkstemp makes it private; a page is meant to be shared
        os.link(tmp, target)  # fails if the target appeared meanwhile: never overwrite
    except FileExistsError as err:
        raise ReplayError(f"{target}: exists; refusing to overwrite it (choose another path)"
                          ) from err
    except OSError as err:
        raise ReplayError(f"{target}: write failed: {err}") from err
    finally:
        tmp.unlink(missing_ok=True)
    return target
