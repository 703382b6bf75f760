"""Meshcat replay without a browser: scene, decimation, offline page, server, CLI."""

from __future__ import annotations

import asyncio
import dataclasses
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import urllib.error
import urllib.request
import warnings
from pathlib import Path

import h5py
import numpy as np
import pytest
import umsgpack

from planar_ctrl.arm.model import bundled_urdf_path
from planar_ctrl.cli import main
from planar_ctrl.errors import (
    ConfigError,
    PlanarCtrlWarning,
    RecordingError,
    RecordingNotFoundError,
    ReplayError,
)
from planar_ctrl.replay import (
    MAX_FRAMES,
    ReplayOptions,
    ReplayServer,
    build_page,
    build_scene,
    export_html,
    frame_rows,
    replay,
)
from planar_ctrl.replay import server as server_mod
from planar_ctrl.replay._meshcat import meshcat
from planar_ctrl.replay.animation import CompactAnimation, Track, prune_constant
from planar_ctrl.replay.arrow import HEAD_LENGTH
from planar_ctrl.replay.log import SceneLog, pack
from planar_ctrl.results.recording import Recording, read_recording
from planar_ctrl.runs.run import RunSpec, run


# ---------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory, quick_wall: Path) -> dict[str, Path]:
    """Short recordings: a wall run with contact (the session's, tests/conftest.py), a circle
    run, a free run, a boxy user URDF."""
    folder = tmp_path_factory.mktemp("replay-runs")
    urdf = bundled_urdf_path().read_text().replace(
        '<cylinder radius="0.03" length="1"/>', '<box size="0.05 0.05 1"/>', 1)
    (folder / "boxy.urdf").write_text(urdf)
    specs = {
        "circle": RunSpec(scenario="circle", controller="pd-gravity", duration=0.5),
        "free": RunSpec(scenario="free", controller="pd-gravity", duration=0.5, payload=0.0),
        "boxy": RunSpec(scenario="free", controller="pd-gravity", duration=0.5,
                        urdf=str(folder / "boxy.urdf")),
    }
    out = {"wall": quick_wall}
    for name, spec in specs.items():
        out[name] = folder / f"{name}.h5"
        run(spec, out=out[name])
    return out


def _synthetic(rec: Recording, duration: float, dt: float) -> Recording:
    """``rec``'s rows repeated over ``duration`` with a slow joint motion (no simulation)."""
    t = np.arange(round(duration / dt) + 1) * dt
    idx = np.arange(len(t)) % rec.samples
    data = {k: (t if k == "t" else v[idx]) for k, v in rec.data.items()}
    data["q"] = np.column_stack([0.3 * np.sin(t / 7), -0.8 + 0.2 * np.sin(t / 5), np.cos(t / 3)])
    return dataclasses.replace(rec, data=data, path=None)


def _paths(commands: list) -> set[str]:
    return {c.lower().get("path", "") for c in commands}


def _animation(commands: list) -> CompactAnimation:
    return next(c for c in commands if isinstance(c, CompactAnimation))


def _track(anim: CompactAnimation, path: str, prop: str) -> Track:
    return next(t for t in anim.tracks if t.path == path and t.prop == prop)


def _quat_matrix(q: np.ndarray) -> np.ndarray:
    x, y, z, w = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _listening(port: int) -> set[str]:
    """Local addresses with a LISTEN socket on ``port`` (from /proc/net/tcp*)."""
    found = set()
    for name, width in (("/proc/net/tcp", 8), ("/proc/net/tcp6", 32)):
        if not os.path.exists(name):
            pytest.skip("needs Linux /proc/net/tcp")
        for line in Path(name).read_text().splitlines()[1:]:
            fields = line.split()
            address, hexport = fields[1].split(":")
            if fields[3] == "0A" and int(hexport, 16) == port:  # 0A: LISTEN
                raw = bytes.fromhex(address)
                if width == 8:
                    found.add(socket.inet_ntop(socket.AF_INET, raw[::-1]))
                else:
                    words = b"".join(raw[i:i + 4][::-1] for i in range(0, 16, 4))
                    found.add(socket.inet_ntop(socket.AF_INET6, words))
    return found


def _port_free(port: int, host: str = "127.0.0.1") -> bool:
    with socket.socket() as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind((host, port))
        except OSError:
            return False
    return True


def _children() -> list[int]:
    """Pids of this process's children (from /proc)."""
    me, out = os.getpid(), []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == me:
                out.append(int(entry.name))
    return out


def _server_threads() -> list[str]:
    return [t.name for t in threading.enumerate() if t.name.startswith("planar-ctrl-replay")]


# ---------------------------------------------------------------- timing
@pytest.mark.parametrize("duration", [2.0, 20.0, 200.0])
@pytest.mark.parametrize("fps", [10, 30, 60])
def test_frame_rows_bounded_by_fps_times_duration(duration: float, fps: int) -> None:
    """Keyframes: first and last rows kept, increasing, at most fps * duration + 2."""
    t = np.arange(round(duration / 1e-3) + 1) * 1e-3
    rows, used = frame_rows(t, ReplayOptions(fps=fps))
    assert rows[0] == 0 and rows[-1] == len(t) - 1
    assert np.all(np.diff(rows) > 0)
    assert len(rows) <= fps * duration + 2
    assert len(rows) >= fps * duration
    assert used == fps


def test_frame_rows_cap_lowers_fps() -> None:
    """Past MAX_FRAMES the count is capped and the frame rate lowered, ends kept."""
    t = np.linspace(0.0, 3600.0, 360_001)
    rows, used = frame_rows(t, ReplayOptions(fps=30))
    assert len(rows) <= MAX_FRAMES
    assert used < 30
    assert rows[0] == 0 and rows[-1] == len(t) - 1


@pytest.mark.parametrize("speed", [0.5, 1.0, 4.0])
def test_frame_rows_speed_scales_playback(speed: float) -> None:
    """Faster playback needs proportionally fewer keyframes."""
    t = np.arange(10_001) * 1e-3
    rows, _ = frame_rows(t, ReplayOptions(fps=30, speed=speed))
    assert abs(len(rows) - 30 * 10 / speed) <= 2


@pytest.mark.parametrize(("kwargs", "key"), [
    ({"fps": 0}, "fps"), ({"fps": 241}, "fps"), ({"fps": 2.5}, "fps"), ({"fps": True}, "fps"),
    ({"speed": 0.0}, "speed"), ({"speed": -1.0}, "speed"), ({"speed": float("nan")}, "speed"),
    ({"max_frames": 1}, "max_frames"), ({"arrow_length": 0.0}, "arrow_length"),
])
def test_options_reject_bad_values(kwargs: dict, key: str) -> None:
    """Invalid options raise ConfigError naming the key."""
    with pytest.raises(ConfigError, match=rf"invalid {key}="):
        ReplayOptions(**kwargs)


def test_prune_constant_keeps_run_ends() -> None:
    """Interior keys of constant runs go, so interpolation is unchanged."""
    times = np.arange(6.0)
    values = np.array([[0.0], [1.0], [1.0], [1.0], [1.0], [2.0]])
    kept_t, kept_v = prune_constant(times, values)
    assert kept_t.tolist() == [0.0, 1.0, 4.0, 5.0]
    assert np.allclose(np.interp(times, kept_t, kept_v[:, 0]), values[:, 0])


# ---------------------------------------------------------------- scene
@pytest.mark.parametrize(("name", "env"), [("wall", "wall"), ("circle", "bore"), ("free", "none")])
def test_scene_holds_arm_environment_paths_and_arrow(runs: dict[str, Path], name: str,
                                                     env: str) -> None:
    """Every part of the scene is drawn under /meshcat/planar_ctrl."""
    rec = read_recording(runs[name])
    scene = build_scene(rec)
    paths = _paths(scene.commands)
    root = "/meshcat/planar_ctrl"
    for link in ("link1", "link2", "link3"):
        assert f"{root}/arm/{link}/visuals/{link}/0" in paths
    assert f"{root}/arm/link3/tip" in paths
    assert (f"{root}/arm/link3/tip/payload" in paths) == (rec.payload_mass > 0)
    for part in ("paths/desired", "paths/actual", "force/shaft", "force/head"):
        assert f"{root}/{part}" in paths
    assert (f"{root}/environment/{env}" in paths) == (env != "none")
    assert scene.info.environment == env
    assert scene.info.bodies == ("base_link", "link1", "link2", "link3")
    assert abs(scene.info.duration - (rec.t[-1] - rec.t[0])) < 1e-9


def test_scene_uses_the_recordings_own_urdf(runs: dict[str, Path]) -> None:
    """A run made with a user's URDF replays that URDF (a box where the bundled arm has a rod)."""
    types = [c.lower()["object"]["geometries"][0]["type"]
             for c in build_scene(read_recording(runs["boxy"])).commands
             if c.lower()["type"] == "set_object"
             and "/arm/link1/visuals/link1/0" in c.lower()["path"]]
    assert types == ["BoxGeometry"]


def test_animation_ends_with_tip_on_last_recorded_x(runs: dict[str, Path]) -> None:
    """Composing the last link3 keyframe with the static tip placement gives x[-1]."""
    rec = read_recording(runs["wall"])
    scene = build_scene(rec)
    anim = _animation(scene.commands)
    body = "/meshcat/planar_ctrl/arm/link3"
    pos = _track(anim, body, "position").values[-1]
    rot = _quat_matrix(_track(anim, body, "quaternion").values[-1])
    tip = next(c for c in scene.commands if c.lower()["type"] == "set_transform"
               and c.lower()["path"] == f"{body}/tip").matrix
    world = rot @ tip[:3, 3] + pos
    assert np.allclose(world[:2], rec.x[-1, :2], atol=1e-9)
    assert abs(anim.duration - rec.t[-1]) < 1e-9


def test_force_arrow_points_along_minus_force(runs: dict[str, Path]) -> None:
    """At the largest force the arrow points along -force and is arrow_length long."""
    rec = read_recording(runs["wall"])
    options = ReplayOptions(arrow_length=0.25)
    scene = build_scene(rec, options)
    anim = _animation(scene.commands)
    rows, _ = frame_rows(rec.t, options)
    k = int(np.argmax(np.linalg.norm(rec.force[rows], axis=1)))
    f = rec.force[rows[k]]
    quat = _track(anim, "/meshcat/planar_ctrl/force", "quaternion").values[k]
    direction = _quat_matrix(quat) @ np.array([0.0, 1.0, 0.0])
    assert np.allclose(direction[:2], -f / np.linalg.norm(f), atol=1e-9)
    shaft = _track(anim, "/meshcat/planar_ctrl/force/shaft", "scale").values[k, 1]
    head = _track(anim, "/meshcat/planar_ctrl/force/head", "scale").values[k, 0]
    length = shaft + head * HEAD_LENGTH
    expected = np.linalg.norm(f) * scene.info.arrow_scale
    assert abs(length - expected) < 1e-9
    assert expected <= options.arrow_length + 1e-12
    hidden = _track(anim, "/meshcat/planar_ctrl/force/head", "scale").values[0]
    assert np.all(hidden < 1e-5)  # no contact at t = 0: no arrow


def test_scene_rejects_q_that_does_not_fit_the_urdf(runs: dict[str, Path]) -> None:
    """A recording whose q has the wrong width is a ReplayError, not a crash."""
    rec = read_recording(runs["free"])
    bad = dataclasses.replace(rec, data={**rec.data, "q": rec.q[:, :2]})
    with pytest.raises(ReplayError, match=r"q has shape .* nq=3"):
        build_scene(bad)


def test_replay_into_a_callers_viewer(runs: dict[str, Path]) -> None:
    """With viewer=..., commands go to that viewer's window under its path."""
    sent: list = []

    class Window:
        web_url = "http://127.0.0.1:1/static/"

        def send(self, command: object) -> None:
            sent.append(command)

    viewer = meshcat.Visualizer(window=Window())
    assert replay(runs["free"], viewer["mine"]).path.entries == ("meshcat", "mine")
    assert "/meshcat/mine/planar_ctrl/arm/link1" in _paths(sent)


def test_scene_log_keeps_latest_state() -> None:
    """Replay order: deletes, then per node object, properties, transform; animation last."""
    log = SceneLog()
    log.apply("set_object", "/a/b", b"obj1")
    log.apply("set_property", "/a/b", b"prop")
    log.apply("set_object", "/a/b", b"obj2")  # a new object drops the old properties
    log.apply("set_transform", "/a/b", b"tf")
    log.apply("set_animation", "", b"anim")
    log.apply("set_object", "/a/c", b"gone")
    log.apply("delete", "/a/c", b"del")
    assert log.messages() == [b"del", b"obj2", b"tf", b"anim"]


# ---------------------------------------------------------------- offline page
def test_html_is_self_contained(runs: dict[str, Path]) -> None:
    """No script, link or image is loaded from anywhere: everything is inline."""
    text, scene = build_page(runs["wall"])
    assert not re.search(r"<script[^>]*\bsrc\s*=", text, re.I)
    assert not re.search(r"<link\b", text, re.I)
    assert not re.search(r"""\b(?:src|href)\s*=\s*["']?\s*(?:https?:)?//""", text, re.I)
    assert "default-src 'none'" in text  # CSP: the page may not fetch anything either
    assert "MeshCat" in text and "planar-ctrl-scene" in text
    assert scene.info.frames == len(frame_rows(read_recording(runs["wall"]).t,
                                               ReplayOptions())[0])


def test_html_size_bounded_for_long_runs(runs: dict[str, Path]) -> None:
    """Page growth is per keyframe, not per recorded row; the frame cap bounds it."""
    rec = read_recording(runs["free"])
    sizes, frames = {}, {}
    for duration, dt in ((20.0, 0.01), (200.0, 0.01), (3600.0, 0.1)):
        text, scene = build_page(_synthetic(rec, duration, dt))
        sizes[duration], frames[duration] = len(text), scene.info.frames
    assert frames[20.0] <= 30 * 20 + 2 and frames[200.0] <= 30 * 200 + 2
    assert frames[3600.0] <= MAX_FRAMES
    per_frame = (sizes[200.0] - sizes[20.0]) / (frames[200.0] - frames[20.0])
    assert per_frame < 200  # bytes per keyframe (float32 typed arrays, base64)
    assert sizes[3600.0] < 8e6


def test_export_refuses_to_overwrite(runs: dict[str, Path], tmp_path: Path) -> None:
    """An existing target is left alone and no temporary file remains."""
    target = tmp_path / "page.html"
    target.write_text("keep me")
    with pytest.raises(ReplayError, match="exists; refusing to overwrite"):
        export_html(runs["free"], target)
    assert target.read_text() == "keep me"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["page.html"]


def test_export_writes_atomically(runs: dict[str, Path], tmp_path: Path) -> None:
    """The page appears complete under its name, readable by others, nothing else left."""
    out = export_html(runs["free"], tmp_path / "page.html")
    assert out.read_text().rstrip().endswith("</html>")
    assert out.stat().st_mode & 0o044 == 0o044
    assert sorted(p.name for p in tmp_path.iterdir()) == ["page.html"]
    with pytest.raises(ReplayError, match="does not exist"):
        export_html(runs["free"], tmp_path / "missing" / "page.html")


# ---------------------------------------------------------------- bad input
def _corrupt(kind: str, folder: Path, good: Path) -> Path:
    path = folder / f"{kind}.h5"
    if kind == "garbage":
        path.write_bytes(b"not hdf5 at all")
    elif kind == "foreign":
        with h5py.File(path, "w") as h5:
            h5["t"] = np.zeros(3)
    elif kind == "no-x":
        path.write_bytes(good.read_bytes())
        with h5py.File(path, "a") as h5:
            del h5["x"]
    return path


@pytest.mark.parametrize(("kind", "error", "match"), [
    ("missing", RecordingNotFoundError, "no such recording"),
    ("garbage", RecordingError, "not a readable HDF5"),
    ("foreign", RecordingError, "not a planar-ctrl recording"),
    ("no-x", RecordingError, r"missing dataset\(s\) \['x'\]"),
])
def test_bad_recordings_raise_typed_errors_and_exit_2(
        runs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str], kind: str,
        error: type[Exception], match: str) -> None:
    """Missing, corrupt, foreign or incomplete files: the core's typed error; CLI exit 2."""
    path = _corrupt(kind, tmp_path, runs["free"])
    with pytest.raises(error, match=match):
        export_html(path, tmp_path / "out.html")
    assert main(["replay", str(path), "--html", str(tmp_path / "out.html")]) == 2
    assert re.search(match, capsys.readouterr().err)
    assert not (tmp_path / "out.html").exists()


def test_cli_html_prints_size_and_refuses_overwrite(
        runs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """--html writes the page and prints its size; a second run exits 2."""
    out = tmp_path / "wall.html"
    assert main(["replay", str(runs["wall"]), "--html", str(out), "--fps", "20"]) == 0
    printed = capsys.readouterr().out
    assert re.search(rf"wrote .*wall\.html: {out.stat().st_size} bytes \(\d+\.\d\d MB\)", printed)
    assert main(["replay", str(runs["wall"]), "--html", str(out)]) == 2
    assert "refusing to overwrite" in capsys.readouterr().err


@pytest.mark.parametrize("argv", [["--fps", "0"], ["--speed", "-1"], ["--port", "70000"]])
def test_cli_rejects_bad_numbers(runs: dict[str, Path], argv: list[str]) -> None:
    """Out-of-range numbers are argparse errors (exit 2)."""
    with pytest.raises(SystemExit) as info:
        main(["replay", str(runs["free"]), *argv])
    assert info.value.code == 2


# ---------------------------------------------------------------- server
def test_server_listens_on_loopback_only(runs: dict[str, Path]) -> None:
    """The default bind is 127.0.0.1: nothing listens on other interfaces."""
    with replay(runs["free"], port=0) as viewer:
        port = viewer.window.server.port
        assert _listening(port) == {"127.0.0.1"}
        assert viewer.url() == f"http://127.0.0.1:{port}/planar-ctrl/"
        with urllib.request.urlopen(viewer.url(), timeout=10) as page:
            body = page.read()
            assert b"MeshCat" in body and b"planar-ctrl-panel" in body
        request = urllib.request.Request(viewer.url(), headers={"Host": f"evil.example:{port}"})
        with pytest.raises(urllib.error.HTTPError, match="403"):
            urllib.request.urlopen(request, timeout=10)


def test_close_frees_port_and_leaves_no_thread_or_child(runs: dict[str, Path]) -> None:
    """After the context manager exits the port binds again; no server thread or child remains."""
    children = set(_children())
    with replay(runs["free"], port=0) as viewer:
        port = viewer.window.server.port
        assert _server_threads()
        assert set(_children()) == children  # served from a thread, not a subprocess
    assert _port_free(port)
    assert not _server_threads()
    assert set(_children()) == children
    viewer.close()  # idempotent


def test_busy_default_port_moves_to_next(monkeypatch: pytest.MonkeyPatch) -> None:
    """Without --port a busy first port is skipped."""
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        taken = busy.getsockname()[1]
        monkeypatch.setattr(server_mod, "DEFAULT_PORT", taken)
        server = ReplayServer()
        try:
            assert server.port != taken and taken < server.port < taken + server_mod.PORT_ATTEMPTS
        finally:
            server.close()


def test_busy_explicit_port_is_an_error(runs: dict[str, Path],
                                        capsys: pytest.CaptureFixture[str]) -> None:
    """An explicit busy --port: ReplayError, CLI exit 2 with one line."""
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        taken = busy.getsockname()[1]
        with pytest.raises(ReplayError, match=f"port {taken} on 127.0.0.1 is already in use"):
            ReplayServer(port=taken)
        assert main(["replay", str(runs["free"]), "--no-open", "--port", str(taken)]) == 2
    assert "already in use" in capsys.readouterr().err
    assert not _server_threads()


@pytest.mark.parametrize(("host", "loopback"), [
    ("127.0.0.1", True), ("127.3.0.1", True), ("::1", True), ("localhost", True),
    ("0.0.0.0", False), ("192.168.1.4", False), ("example.org", False),
])
def test_is_loopback(host: str, loopback: bool) -> None:
    """Only loopback names count as private."""
    assert server_mod.is_loopback(host) is loopback


def test_non_loopback_host_warns(monkeypatch: pytest.MonkeyPatch) -> None:
    """--host 0.0.0.0 warns (the socket is swapped for a loopback one: the test exposes nothing)."""
    real = server_mod._bind_one
    monkeypatch.setattr(server_mod, "_bind_one", lambda host, port: real("127.0.0.1", 0))
    with pytest.warns(PlanarCtrlWarning, match="not loopback"):
        server = ReplayServer(host="0.0.0.0", port=0)
    server.close()


def test_websocket_sends_scene_to_late_viewer(runs: dict[str, Path]) -> None:
    """A viewer connecting after the replay started receives the whole scene, animation last."""
    import tornado.websocket

    with replay(runs["wall"], port=0) as viewer:
        expected = viewer.window.server.messages()

        async def receive() -> list[bytes]:
            url = f"ws://127.0.0.1:{viewer.window.server.port}/"
            conn = await tornado.websocket.websocket_connect(url)
            got = [await conn.read_message() for _ in expected]
            conn.close()
            return [m for m in got if isinstance(m, bytes)]  # binary frames only

        got = asyncio.run(receive())
    assert got == expected
    assert umsgpack.unpackb(got[-1])["type"] == "set_animation"


def test_viewer_is_a_meshcat_visualizer(runs: dict[str, Path]) -> None:
    """The returned viewer works as meshcat's: jupyter_cell, static_html, item access, send."""
    with replay(runs["free"], port=0) as viewer:
        assert isinstance(viewer, meshcat.Visualizer)
        assert viewer.url() in viewer.jupyter_cell().data
        viewer["extra"].set_object(meshcat.geometry.Box([0.1, 0.1, 0.1]))
        assert any(umsgpack.unpackb(m)["path"] == "/meshcat/extra"
                   for m in viewer.window.server.messages())
        assert "planar-ctrl-scene" in viewer.static_html()
        with pytest.raises(ReplayError, match="not supported"):
            viewer.get_image()


def test_pack_is_float32() -> None:
    """Packed commands carry float32 numbers (what the viewer stores anyway)."""
    from meshcat.commands import SetTransform
    from meshcat.path import Path as McPath

    kind, path, data = pack(SetTransform(np.eye(4) * 0.1, McPath(("a",))))
    assert (kind, path) == ("set_transform", "/a")
    assert b"\xca" in data and b"\xcb" not in data  # msgpack float32 / float64 markers


@pytest.mark.slow
def test_cli_serves_until_ctrl_c(runs: dict[str, Path]) -> None:
    """`planar-ctrl replay` prints the URL, serves until SIGINT, exits 0, frees the port."""
    proc = subprocess.Popen([sys.executable, "-m", "planar_ctrl", "replay", str(runs["free"]),
                             "--no-open", "--port", "0"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        url = ""
        assert proc.stdout is not None
        for line in proc.stdout:
            if "Meshcat viewer:" in line:
                url = line.split("Meshcat viewer:", 1)[1].strip()
                break
        assert url.startswith("http://127.0.0.1:"), proc.stderr.read() if proc.stderr else ""
        with urllib.request.urlopen(url, timeout=10) as page:
            body = page.read()
            assert b"MeshCat" in body and b"planar-ctrl-panel" in body
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    port = int(url.rsplit(":", 1)[1].split("/")[0])
    assert _port_free(port)


def test_no_warnings_for_bundled_arm(runs: dict[str, Path]) -> None:
    """The bundled arm's visuals are all drawable (no PlanarCtrlWarning)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", PlanarCtrlWarning)
        build_scene(read_recording(runs["circle"]))


_STL = """solid t
facet normal 0 0 1
outer loop
vertex 0 0 0
vertex 1 0 0
vertex 0 1 0
endloop
endfacet
endsolid t
"""


def test_urdf_visuals_meshes_and_materials(tmp_path: Path) -> None:
    """Meshes load (if asked) relative to the URDF's folder; a missing one warns; colours too."""
    from planar_ctrl.replay.visuals import parse_urdf

    (tmp_path / "part.stl").write_text(_STL)
    urdf = """<robot name="r">
      <material name="red"><color rgba="1 0 0 1"/></material>
      <link name="a">
        <visual><geometry><mesh filename="part.stl" scale="2 2 2"/></geometry>
          <material name="red"/></visual>
        <visual><geometry><mesh filename="package://gone/part.stl"/></geometry></visual>
        <visual><geometry><sphere radius="0.1"/></geometry>
          <material name="x"><color rgba="0 0 1 0.5"/></material></visual>
      </link>
      <link name="b"/>
      <joint name="j" type="revolute"><parent link="a"/><child link="b"/></joint>
    </robot>"""
    with pytest.warns(PlanarCtrlWarning, match="package://gone/part.stl"):
        tree = parse_urdf(urdf, base_dir=tmp_path, load_meshes=True)
    assert tree.root == "a" and tree.child_of_joint == {"j": "b"}
    assert [type(v.geometry).__name__ for v in tree.visuals] == ["MeshGeometry", "Sphere"]
    assert np.allclose(np.diag(tree.visuals[0].origin)[:3], 2.0)
    assert [v.rgba for v in tree.visuals] == [(1.0, 0.0, 0.0, 1.0), (0.0, 0.0, 1.0, 0.5)]


def test_stray_requests_leave_the_terminal_quiet(capfd: pytest.CaptureFixture[str],
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    """A 404, a path outside the bundle and a foreign Host: refused, and tornado says nothing."""
    import http.client
    import logging

    from planar_ctrl.replay.server import ReplayServer

    monkeypatch.setattr(logging.root, "handlers", [])  # as in a user's process: no handler
    server = ReplayServer("127.0.0.1", 0)
    capfd.readouterr()
    try:
        for path, host in (("/nope", None), ("/static/../../etc/passwd", None),
                           ("/planar-ctrl/", "evil.example")):
            conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=5)
            conn.request("GET", path, headers={"Host": host} if host else {})
            assert conn.getresponse().status in (403, 404)
            conn.close()
    finally:
        server.close()
    assert capfd.readouterr().err == ""
