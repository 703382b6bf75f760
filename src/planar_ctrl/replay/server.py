"""A Meshcat server bound to loopback, run on a thread of the calling process.

meshcat-python 0.3.2's own server (``meshcat.servers.zmqserver``) listens for
HTTP and websockets on every interface (``app.listen(port)``), so anyone on the
network could watch, and it runs in a child process that outlives a crashed
caller.  This one serves the same viewer bundle and speaks the same websocket
protocol, but binds the address it is given (127.0.0.1 by default), rejects
requests whose ``Host`` is not that address (DNS rebinding), and runs on a
daemon thread that :meth:`ReplayServer.close` (or interpreter exit) stops:
there is never a child process to orphan.  Commands go to it in-process, no
ZeroMQ socket is opened.
"""

from __future__ import annotations

import asyncio
import atexit
import errno
import ipaddress
import json
import logging
import os
import socket
import threading
import warnings
import weakref
from collections.abc import Callable, Coroutine
from concurrent.futures import TimeoutError as FutureTimeout
from typing import Any, TypeVar

import tornado.httpserver
import tornado.netutil
import tornado.web
import tornado.websocket

from ..errors import PlanarCtrlWarning, PortInUseError, ReplayError
from .handlers import FRAME_SHOWN, PageHandler, SocketHandler, StaticHandler, viewer_root, write
from .log import SceneLog

__all__ = ["DEFAULT_HOST", "DEFAULT_PORT", "FRAME_SHOWN", "PORT_ATTEMPTS", "ReplayServer", "bind",
           "is_loopback"]

# tornado logs every refused or stray request ("404 GET /x", "host 'evil.com' not served")
# at WARNING; with no handler configured, Python's last-resort handler prints them on the
# user's terminal.  A NullHandler keeps them off it; a program (or `planar-ctrl --debug`)
# that configures logging still gets them.
logging.getLogger("tornado").addHandler(logging.NullHandler())

DEFAULT_HOST = "127.0.0.1"
#: First port tried when none is given (meshcat's own default).
DEFAULT_PORT = 7000
#: Ports tried from DEFAULT_PORT upwards before giving up.
PORT_ATTEMPTS = 100
_T = TypeVar("_T")
_FRAME_END = '{"frame":[]}'  # a live frame with no transforms of its own


def is_loopback(host: str) -> bool:
    """Whether ``host`` names only this machine."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _bind_one(host: str, port: int) -> list[socket.socket]:
    return tornado.netutil.bind_sockets(port, address=host, family=socket.AF_UNSPEC)


def bind(host: str, port: int | None) -> tuple[list[socket.socket], int]:
    """Listening sockets on ``host``: ``port``, or the first free one from DEFAULT_PORT.

    ``port=0`` lets the system pick a free port.

    Raises:
        ReplayError: An explicit port is busy, no port in the default range is
            free, or ``host`` cannot be bound here.
    """
    if not is_loopback(host):
        warnings.warn(f"replay: serving on {host}, not loopback: every machine that can reach "
                      "it can watch the replay", PlanarCtrlWarning, stacklevel=3)
    candidates = [port] if port is not None else list(range(DEFAULT_PORT,
                                                            DEFAULT_PORT + PORT_ATTEMPTS))
    for candidate in candidates:
        try:
            sockets = _bind_one(host, candidate)
        except OSError as err:
            if err.errno == errno.EADDRINUSE and port is None:
                continue
            if err.errno == errno.EADDRINUSE:
                raise PortInUseError(host, candidate) from err
            raise ReplayError(f"cannot listen on {host}:{candidate}: {err}") from err
        return sockets, int(sockets[0].getsockname()[1])
    last = DEFAULT_PORT + PORT_ATTEMPTS - 1
    raise ReplayError(f"no free port on {host} in {DEFAULT_PORT}..{last}")


class ReplayServer:
    """Serve meshcat's viewer and a scene on ``host``: ``port`` from a daemon thread.

    Args:
        host: Address to bind; anything but loopback warns (PlanarCtrlWarning).
        port: Port; None takes the first free one from DEFAULT_PORT, 0 any free one.

    Raises:
        ReplayError: See :func:`bind`.
    """

    def __init__(self, host: str = DEFAULT_HOST, port: int | None = None) -> None:
        sockets, self.port = bind(host, port)
        self.host = host
        url_host = "127.0.0.1" if host in ("0.0.0.0", "") else "[::1]" if host == "::" else host
        if ":" in url_host and not url_host.startswith("["):
            url_host = f"[{url_host}]"
        self.url = f"http://{url_host}:{self.port}/planar-ctrl/"
        self.title = "planar-ctrl replay"
        self._log = SceneLog()
        self._panel: str | None = None
        self._clients: set[SocketHandler] = set()
        self._connected = threading.Event()
        #: Set when a viewer is ready for a live frame: none in flight, or one just drawn.
        self.frame_shown = threading.Event()
        self._started = threading.Event()
        self._closed = False
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop: asyncio.Event | None = None
        self._error: BaseException | None = None
        hosts = None
        if is_loopback(host):
            hosts = {f"{name}:{self.port}" for name in ("127.0.0.1", "localhost", "[::1]", host)}
        self._thread = threading.Thread(target=self._run, args=(sockets, hosts), daemon=True,
                                        name=f"planar-ctrl-replay-{self.port}")
        self._thread.start()
        self._started.wait(10.0)
        if self._error is not None or self._loop is None:
            for sock in sockets:
                sock.close()
            raise ReplayError(f"the replay server did not start: {self._error}")
        ref = weakref.ref(self)  # atexit must not keep a closed server alive

        def stop_at_exit() -> None:
            server = ref()
            if server is not None:
                server.close()

        self._atexit: Callable[[], None] = stop_at_exit
        atexit.register(stop_at_exit)

    # ---------------------------------------------------------------- thread
    def _run(self, sockets: list[socket.socket], hosts: set[str] | None) -> None:
        try:
            asyncio.run(self._serve(sockets, hosts))
        except BaseException as err:  # reported to the starting thread
            self._error = err
            self._started.set()

    async def _serve(self, sockets: list[socket.socket], hosts: set[str] | None) -> None:
        app = tornado.web.Application(
            [(r"/static/(.*)", StaticHandler, {"path": viewer_root(),
                                                 "default_filename": "index.html"}),
             (r"/planar-ctrl/", PageHandler, {"server": self}),
             (r"/", SocketHandler, {"server": self})],
            allowed_hosts=hosts, websocket_ping_interval=20)
        http = tornado.httpserver.HTTPServer(app)
        http.add_sockets(sockets)
        self._loop = asyncio.get_running_loop()
        self._stop = asyncio.Event()
        self._started.set()
        await self._stop.wait()
        http.stop()  # closes the listening sockets: the port is free from here
        for client in list(self._clients):
            client.close()
        try:
            await asyncio.wait_for(http.close_all_connections(), 2.0)
        except TimeoutError:
            pass

    def _call(self, coro: Coroutine[Any, Any, _T], timeout: float = 10.0) -> _T:
        if self._loop is None or self._closed:
            coro.close()
            raise ReplayError("the replay server is closed")
        try:
            return asyncio.run_coroutine_threadsafe(coro, self._loop).result(timeout)
        except FutureTimeout as err:
            raise ReplayError("the replay server did not answer") from err

    async def _apply(self, kind: str, path: str, data: bytes) -> None:
        self._log.apply(kind, path, data)
        for client in list(self._clients):
            if not write(client, data, binary=True):
                self._clients.discard(client)

    async def _set_panel(self, text: str) -> None:
        self._panel = text
        for client in list(self._clients):
            if not write(client, text):
                self._clients.discard(client)

    async def _messages(self) -> list[bytes]:
        return self._log.messages()

    # ---------------------------------------------------------------- public
    def send(self, kind: str, path: str, data: bytes) -> None:
        """Apply one packed command to the scene and forward it to every open viewer."""
        self._call(self._apply(kind, path, data))

    def post(self, kind: str, path: str, data: bytes) -> None:
        """:meth:`send` without waiting for the server's thread (for a running simulation).

        Commands posted from one thread arrive in order; a closed server drops them.
        """
        loop = self._loop
        if loop is None or self._closed or loop.is_closed():
            return
        try:
            asyncio.run_coroutine_threadsafe(self._apply(kind, path, data), loop)
        except RuntimeError:
            pass  # the loop ended meanwhile

    async def _apply_frame(self, frame: list[tuple[str, str, bytes]], text: str) -> None:
        for kind, path, data in frame:
            await self._apply(kind, path, data)
        for client in list(self._clients):
            if not write(client, text):
                self._clients.discard(client)

    def post_frame(self, frame: list[tuple[str, str, bytes]], text: str = _FRAME_END) -> bool:
        """Post one live frame if a viewer is ready for it; never waits.

        ``frame``: packed commands (kept in the scene log); ``text``: one JSON text
        message ``{"frame": [{"path": ..., "matrix": [16 numbers]}, ...]}`` whose
        transforms the page applies at once (one message for the whole pose, not kept in
        the log: a page that connects later gets the next frame).

        A frame goes out only when a viewer has drawn the previous one (or just
        connected), so the stream follows the browser's own frame rate and nothing
        queues up behind a slow page.  Returns whether the frame was posted.
        """
        loop = self._loop
        if loop is None or self._closed or not self.frame_shown.is_set():
            return False
        self.frame_shown.clear()
        try:
            asyncio.run_coroutine_threadsafe(self._apply_frame(frame, text), loop)
        except RuntimeError:
            return False
        return True

    @property
    def viewers(self) -> int:
        """Open viewer connections."""
        return len(self._clients)

    def set_panel(self, panel: dict[str, Any], wait: bool = True) -> None:
        """Show ``panel`` (``{"info": ..., "panel": ...}``) under the scene of every viewer."""
        text = json.dumps(panel, separators=(",", ":"))
        if wait:
            self._call(self._set_panel(text))
        elif self._loop is not None and not self._closed:
            try:
                asyncio.run_coroutine_threadsafe(self._set_panel(text), self._loop)
            except RuntimeError:
                pass

    def messages(self) -> list[bytes]:
        """The commands rebuilding the current scene."""
        return self._call(self._messages())

    def wait_for_viewer(self, timeout: float | None = None) -> bool:
        """Block until a browser has connected (and received the scene); False on timeout."""
        return self._connected.wait(timeout)

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` ran."""
        return self._closed

    def close(self) -> None:
        """Stop serving and join the thread; the port is free when this returns. Idempotent."""
        if self._closed:
            return
        self._closed = True
        loop, stop = self._loop, self._stop
        if loop is not None and stop is not None and not loop.is_closed():
            try:
                loop.call_soon_threadsafe(stop.set)
            except RuntimeError:
                pass  # the loop already ended
        if threading.current_thread() is not self._thread:
            self._thread.join(10.0)
        atexit.unregister(self._atexit)

    def __repr__(self) -> str:
        state = "closed" if self._closed else "serving"
        return f"<ReplayServer {self.url} {state} pid={os.getpid()}>"
