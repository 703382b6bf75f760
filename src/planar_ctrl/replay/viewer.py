"""A ``meshcat.Visualizer`` backed by :class:`~planar_ctrl.replay.server.ReplayServer`.

meshcat's ``Visualizer`` only needs its ``window`` to provide ``web_url``,
``send(command)``, ``open()``, ``wait()``, ``get_scene()``, ``get_image()`` and
``close()``; :class:`ServerWindow` provides them over the in-process server,
so everything written for meshcat (``viewer["x"].set_object(...)``,
``viewer.jupyter_cell()``, Pinocchio's ``MeshcatVisualizer(viewer=...)``) works
unchanged.
"""

from __future__ import annotations

import os
import sys
import webbrowser
from types import TracebackType
from typing import Any

import meshcat

from ..errors import ReplayError
from .html import render_html
from .log import pack
from .server import DEFAULT_HOST, ReplayServer

__all__ = ["ReplayViewer", "ServerWindow", "can_open_browser"]


def can_open_browser() -> bool:
    """False on a Linux/BSD machine without a graphical session (no DISPLAY/WAYLAND_DISPLAY)."""
    if sys.platform.startswith(("linux", "freebsd", "openbsd", "netbsd")):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


class ServerWindow:
    """The ``window`` of a :class:`ReplayViewer`.

    Attributes:
        server: The server it drives.
        info: Facts about the last replayed scene (a ``SceneInfo``), if any.
    """

    def __init__(self, host: str = DEFAULT_HOST, port: int | None = None) -> None:
        self.server = ReplayServer(host, port)
        self.info: Any = None

    @property
    def web_url(self) -> str:
        """URL of the viewer page."""
        return self.server.url

    @property
    def zmq_url(self) -> None:
        """No ZeroMQ socket: commands travel in-process."""
        return None

    def send(self, command: Any) -> None:
        """Send one meshcat command object (SetObject, SetTransform, ...)."""
        self.server.send(*pack(command))

    def open(self) -> ServerWindow:
        """Open the viewer in the default web browser."""
        webbrowser.open(self.web_url, new=2)
        return self

    def wait(self, timeout: float | None = None) -> str:
        """Block until a browser is connected (meshcat's ``Visualizer.wait``)."""
        if not self.server.wait_for_viewer(timeout):
            raise ReplayError(f"no browser connected to {self.web_url} within {timeout} s")
        return "ok"

    def get_scene(self) -> str:
        """The current scene as one offline HTML page (meshcat's ``static_html``)."""
        import json

        info = self.info.to_json() if self.info is not None else {}
        shown = json.loads(self.server._panel) if self.server._panel else {}
        return render_html(self.server.messages(), info, self.server.title, shown.get("panel"))

    def get_image(self) -> Any:
        """Not supported (meshcat's image capture needs its ZeroMQ round trip)."""
        raise ReplayError("image capture is not supported by the planar-ctrl replay server; "
                          "take a screenshot of the browser tab instead")

    def close(self) -> None:
        """Stop the server (idempotent)."""
        self.server.close()

    def __repr__(self) -> str:
        return f"<ServerWindow {self.server!r}>"


class ReplayViewer(meshcat.Visualizer):
    """A ``meshcat.Visualizer`` that owns its server: ``close()`` or ``with`` stops it."""

    __slots__ = ()

    @property
    def info(self) -> Any:
        """The replayed scene's ``SceneInfo`` (None before a replay)."""
        return getattr(self.window, "info", None)

    def __enter__(self) -> ReplayViewer:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"<ReplayViewer {self.url()}>"
