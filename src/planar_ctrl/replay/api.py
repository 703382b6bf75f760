"""``replay`` (serve recordings to a browser) and ``export_html`` (one offline page).

Each takes one recording or several (a comparison on one timeline, see
:mod:`planar_ctrl.replay.scene`), as :class:`~planar_ctrl.results.recording.Recording`
objects or paths.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..results.recording import Recording, read_recording
from .html import check_target, render_html, write_html
from .log import SceneLog, pack
from .runs import check_count, panel_data
from .scene import ROOT, Scene, build_scene
from .server import DEFAULT_HOST
from .timing import ReplayOptions
from .viewer import ReplayViewer, ServerWindow, can_open_browser

__all__ = ["Recordings", "build_page", "export_html", "load", "load_all", "replay", "title"]

#: One recording or path, or several.
Recordings = Recording | str | Path | Sequence[Recording | str | Path]


def load(recording_or_path: Recording | str | Path) -> Recording:
    """The recording itself, or the one read from a path (with :func:`read_recording`'s errors)."""
    if isinstance(recording_or_path, Recording):
        return recording_or_path
    return read_recording(recording_or_path)


def load_all(recordings: Recordings) -> list[Recording]:
    """Every recording of ``recordings`` (one, or a sequence), read in order.

    Raises:
        ConfigError: None, or more than :data:`~planar_ctrl.replay.runs.MAX_RUNS`
            (checked before any file is read).
        RecordingNotFoundError, RecordingError: As :func:`load`, naming the file.
    """
    if isinstance(recordings, (Recording, str, Path)):
        return [load(recordings)]
    items = list(recordings)
    check_count(len(items))
    return [load(item) for item in items]


def title(recs: Sequence[Recording]) -> str:
    """The page title: the run, or how many are compared."""
    rec = recs[0]
    if len(recs) > 1:
        return f"planar-ctrl replay: {len(recs)} runs compared"
    name = rec.scenario.get("name", "run")
    controller = rec.scenario.get("controller", "")  # escaped by the page (html.escape)
    source = Path(rec.path).name if rec.path else "recording"
    return f"planar-ctrl replay: {name} ({controller}) - {source}"


def _panel(recs: Sequence[Recording], scene: Scene) -> dict[str, Any]:
    return panel_data(recs, scene.info.runs, scene.info.speed)


def replay(recordings: Recordings, viewer: Any = None, *, fps: int = 30, speed: float = 1.0,
           host: str = DEFAULT_HOST, port: int | None = None, open_browser: bool = False,
           highlight: int | None = None, load_meshes: bool = False) -> Any:
    """Draw and animate one recording, or several on one timeline, in a Meshcat viewer.

    Args:
        recordings: A :class:`~planar_ctrl.results.recording.Recording` or its file, or several.
        viewer: A ``meshcat.Visualizer`` to draw into (its server is the caller's);
            None starts a loopback server owned by the returned viewer.
        fps: Keyframes per second of playback.
        speed: Playback speed (2: twice as fast as recorded).
        host: Address the new server binds (ignored with ``viewer``); anything
            but loopback warns.
        port: Its port; None takes the first free one from 7000, 0 any free one.
        open_browser: Open the page in the default browser (skipped without a display).
        highlight: The run drawn opaque, from 0 (default the first).
        load_meshes: Read the mesh files the recordings' URDFs name, each named in a
            warning (by default none is read: a recording is data; see
            :mod:`planar_ctrl.replay.visuals`).

    Returns:
        The viewer: a :class:`~planar_ctrl.replay.viewer.ReplayViewer` (a
        ``meshcat.Visualizer``; ``close()`` or ``with`` stops its server) when
        ``viewer`` is None, else ``viewer``.  ``viewer.jupyter_cell()`` shows it
        in a notebook.

    Raises:
        RecordingNotFoundError, RecordingError: A file is missing or not a usable recording.
        URDFError: Its URDF cannot be loaded.
        ConfigError: ``fps``, ``speed``, ``highlight`` or the number of runs is invalid.
        PlaneMismatchError: The recordings move in different planes.
        ReplayError: The server cannot listen (busy ``port``) or the data do not fit.
    """
    options = ReplayOptions(fps=fps, speed=speed, load_meshes=load_meshes)
    recs = load_all(recordings)
    scene = build_scene(recs, options, highlight=highlight,
                        root=ROOT if viewer is None else (*viewer.path.entries, ROOT[-1]))
    owned = viewer is None
    if owned:
        viewer = ReplayViewer(window=ServerWindow(host, port))
    try:
        show(viewer, recs, scene)
        if open_browser and can_open_browser():
            viewer.open()
    except BaseException:
        if owned:
            viewer.close()
        raise
    return viewer


def show(viewer: Any, recs: Sequence[Recording], scene: Scene) -> None:
    """Send ``scene`` (built from ``recs``) to ``viewer``, and its panel to our own server."""
    for command in scene.commands:
        viewer.window.send(command)
    if isinstance(viewer.window, ServerWindow):
        viewer.window.info = scene.info
        viewer.window.server.title = title(recs)
        viewer.window.server.set_panel({"info": scene.info.to_json(),
                                        "panel": _panel(recs, scene)})


def build_page(recordings: Recordings, *, fps: int = 30, speed: float = 1.0,
               highlight: int | None = None, load_meshes: bool = False) -> tuple[str, Scene]:
    """The offline HTML page of one or several recordings and its scene (nothing written)."""
    options = ReplayOptions(fps=fps, speed=speed, load_meshes=load_meshes)
    recs = load_all(recordings)
    scene = build_scene(recs, options, highlight=highlight)
    log = SceneLog()
    for command in scene.commands:
        log.apply(*pack(command))
    return render_html(log.messages(), scene.info.to_json(), title(recs),
                       _panel(recs, scene)), scene


def export_html(recordings: Recordings, path: str | Path, *, fps: int = 30, speed: float = 1.0,
                highlight: int | None = None, force: bool = False,
                load_meshes: bool = False) -> Path:
    """Write one self-contained, offline HTML page replaying one or several recordings.

    The page inlines meshcat's viewer, the animated scene and the panel (legend,
    scrub bar, plots); opened from disk it makes no network request.  An
    existing ``path`` is never replaced without ``force``.  ``load_meshes`` as in
    :func:`replay`.

    Raises:
        ReplayError: ``path`` exists (without ``force``), its folder is missing or not
            writable (checked before the page is built), or the write fails.
        RecordingNotFoundError, RecordingError, URDFError, ConfigError,
            PlaneMismatchError: As :func:`replay`.
    """
    target = check_target(path, force)  # fail before the build; the write re-checks
    text, _ = build_page(recordings, fps=fps, speed=speed, highlight=highlight,
                         load_meshes=load_meshes)
    return write_html(text, target, force=force)
