"""Meshcat replay of recorded runs: serve one to a browser or export one offline page.

>>> from planar_ctrl.replay import replay, export_html
>>> viewer = replay("runs/wall-pd.h5")          # doctest: +SKIP
>>> print(viewer.url()); viewer.close()         # doctest: +SKIP
>>> export_html("runs/wall-pd.h5", "wall.html")  # doctest: +SKIP
>>> export_html(["a.h5", "b.h5"], "ab.html")     # doctest: +SKIP  (compared)

The server listens on 127.0.0.1 only unless told otherwise; see
:mod:`planar_ctrl.replay.server`.  The scene layout is described in
:mod:`planar_ctrl.replay.scene`.
"""

from __future__ import annotations

from ..errors import require_extra

require_extra("replay", "the Meshcat replay")

from . import _meshcat  # noqa: E402, F401  (first: silences meshcat's import-time warning)
from .api import build_page, export_html, load, load_all, replay  # noqa: E402
from .clip import ClipInfo, write_clip  # noqa: E402
from .scene import ROOT, Scene, SceneInfo, build_scene  # noqa: E402
from .server import DEFAULT_HOST, DEFAULT_PORT, ReplayServer  # noqa: E402
from .timing import MAX_FPS, MAX_FRAMES, ReplayOptions, frame_rows  # noqa: E402
from .viewer import ReplayViewer, ServerWindow  # noqa: E402

__all__ = [
    "DEFAULT_HOST",
    "DEFAULT_PORT",
    "MAX_FPS",
    "MAX_FRAMES",
    "ROOT",
    "ClipInfo",
    "ReplayOptions",
    "ReplayServer",
    "ReplayViewer",
    "Scene",
    "SceneInfo",
    "ServerWindow",
    "build_page",
    "build_scene",
    "export_html",
    "frame_rows",
    "load",
    "load_all",
    "replay",
    "write_clip",
]
