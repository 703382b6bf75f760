"""``replay`` (serve a recording to a browser) and ``export_html`` (one offline page)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..recording import Recording, read_recording
from .html import check_target, render_html, write_html
from .log import SceneLog, pack
from .scene import ROOT, Scene, build_scene
from .server import DEFAULT_HOST
from .timing import ReplayOptions
from .viewer import ReplayViewer, ServerWindow, can_open_browser

__all__ = ["build_page", "export_html", "load", "replay"]


def load(recording_or_path: Recording | str | Path) -> Recording:
    """The recording itself, or the one read from a path (with :func:`read_recording`'s errors)."""
    if isinstance(recording_or_path, Recording):
        return recording_or_path
    return read_recording(recording_or_path)


def _title(rec: Recording) -> str:
    name = rec.scenario.get("name", "run")
    controller = rec.scenario.get("controller", "")
    source = Path(rec.path).name if rec.path else "recording"
    return f"planar-ctrl replay: {name} ({controller}) - {source}"


def replay(recording_or_path: Recording | str | Path, viewer: Any = None, *, fps: int = 30,
           speed: float = 1.0, host: str = DEFAULT_HOST, port: int | None = None,
           open_browser: bool = False) -> Any:
    """Draw and animate a recording in a Meshcat viewer.

    Args:
        recording_or_path: A :class:`~planar_ctrl.recording.Recording` or its file.
        viewer: A ``meshcat.Visualizer`` to draw into (its server is the caller's);
            None starts a loopback server owned by the returned viewer.
        fps: Keyframes per second of playback.
        speed: Playback speed (2: twice as fast as recorded).
        host: Address the new server binds (ignored with ``viewer``); anything
            but loopback warns.
        port: Its port; None takes the first free one from 7000, 0 any free one.
        open_browser: Open the page in the default browser (skipped without a display).

    Returns:
        The viewer: a :class:`~planar_ctrl.replay.viewer.ReplayViewer` (a
        ``meshcat.Visualizer``; ``close()`` or ``with`` stops its server) when
        ``viewer`` is None, else ``viewer``.  ``viewer.jupyter_cell()`` shows it
        in a notebook.

    Raises:
        RecordingNotFoundError, RecordingError: The file is missing or not a
            usable recording.
        URDFError: Its URDF cannot be loaded.
        ConfigError: ``fps`` or ``speed`` is invalid.
        ReplayError: The server cannot listen (busy ``port``) or the data do not fit.
    """
    options = ReplayOptions(fps=fps, speed=speed)
    scene = build_scene(load(recording_or_path), options,
                        root=ROOT if viewer is None else (*viewer.path.entries, ROOT[-1]))
    owned = viewer is None
    if owned:
        viewer = ReplayViewer(window=ServerWindow(host, port))
    try:
        for command in scene.commands:
            viewer.window.send(command)
        if isinstance(viewer.window, ServerWindow):
            viewer.window.info = scene.info
        if open_browser and can_open_browser():
            viewer.open()
    except BaseException:
        if owned:
            viewer.close()
        raise
    return viewer


def build_page(recording_or_path: Recording | str | Path, *, fps: int = 30,
               speed: float = 1.0) -> tuple[str, Scene]:
    """The offline HTML page of a recording and the scene it holds (nothing written)."""
    rec = load(recording_or_path)
    scene = build_scene(rec, ReplayOptions(fps=fps, speed=speed))
    log = SceneLog()
    for command in scene.commands:
        log.apply(*pack(command))
    return render_html(log.messages(), scene.info.to_json(), _title(rec)), scene


def export_html(recording_or_path: Recording | str | Path, path: str | Path, *, fps: int = 30,
                speed: float = 1.0) -> Path:
    """Write one self-contained, offline HTML page replaying a recording.

    The page inlines meshcat's viewer and the animated scene; opened from
    disk it makes no network request.  An existing ``path`` is never replaced.

    Raises:
        ReplayError: ``path`` exists or cannot be written.
        RecordingNotFoundError, RecordingError, URDFError, ConfigError: As :func:`replay`.
    """
    target = check_target(path)  # fail before the build; write_html re-checks atomically
    text, _ = build_page(recording_or_path, fps=fps, speed=speed)
    return write_html(text, target)
