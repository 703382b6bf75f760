"""The replay server's tornado handlers: the viewer bundle, the planar-ctrl page, the websocket.

Every handler refuses (403) a ``Host`` header outside the server's allowed set
(DNS rebinding).  The websocket sends a new viewer the whole scene, then the
panel; it takes one message from a page, :data:`FRAME_SHOWN`, the answer to a
live frame once it is drawn.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import tornado.web
import tornado.websocket

if TYPE_CHECKING:
    from .server import ReplayServer

__all__ = ["FRAME_SHOWN", "HostCheck", "PageHandler", "SocketHandler", "StaticHandler",
           "viewer_root", "write"]

#: What a page sends back once it has drawn a live frame (``ReplayServer.post_frame``).
FRAME_SHOWN = "planar-ctrl:frame-shown"


def write(client: tornado.websocket.WebSocketHandler, message: str | bytes,
           binary: bool = False) -> bool:
    """Send to one client; False if it is gone (a page closed meanwhile is not an error)."""
    try:
        future = client.write_message(message, binary=binary)
    except tornado.websocket.WebSocketClosedError:
        return False
    future.add_done_callback(lambda f: f.exception())  # consumed: no "never retrieved"
    return True


class HostCheck:
    """Mixin: 403 for a ``Host`` header not in the allowed set (None: any)."""

    def prepare(self) -> None:
        allowed = self.application.settings.get("allowed_hosts")  # type: ignore[attr-defined]
        host = self.request.host  # type: ignore[attr-defined]
        if allowed is not None and host not in allowed:
            raise tornado.web.HTTPError(403, f"host {host!r} not served")


class StaticHandler(HostCheck, tornado.web.StaticFileHandler):
    def set_extra_headers(self, path: str) -> None:
        self.set_header("Cache-Control", "no-store")  # a re-served bundle must not go stale


class SocketHandler(HostCheck, tornado.websocket.WebSocketHandler):
    def initialize(self, server: ReplayServer) -> None:
        self.server = server

    def open(self, *args: str, **kwargs: str) -> None:
        self.server._clients.add(self)
        for message in self.server._log.messages():
            write(self, message, binary=True)
        if self.server._panel is not None:
            write(self, self.server._panel)
        self.server._connected.set()
        self.server.frame_shown.set()  # a new viewer is ready for the next live frame

    def on_message(self, message: str | bytes) -> None:
        # The page's answer to a live frame, once it has drawn it (image captures are
        # not supported).
        if message == FRAME_SHOWN:
            self.server.frame_shown.set()

    def on_close(self) -> None:
        self.server._clients.discard(self)


class PageHandler(HostCheck, tornado.web.RequestHandler):
    """The planar-ctrl page: meshcat's viewer and the panel, fed over the websocket."""

    def initialize(self, server: ReplayServer) -> None:
        self.server = server

    def get(self) -> None:
        from .html import render_html

        self.set_header("Cache-Control", "no-store")
        self.set_header("Content-Type", "text/html; charset=utf-8")
        self.write(render_html([], {}, self.server.title, None, served_host=self.request.host))


def viewer_root() -> str:
    import meshcat

    return str(Path(meshcat.__file__).parent / "viewer" / "dist")
