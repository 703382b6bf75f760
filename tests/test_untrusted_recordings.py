"""A recording is data, never an instruction: hostile, malformed and extreme recordings."""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pytest
from helpers import cli

from planar_ctrl.errors import RecordingError, ReplayDataError, mathtext_safe, terminal_safe
from planar_ctrl.results.recording import read_recording
from planar_ctrl.runs.run import RunSpec, run

ESC = "\x1b[2J\x1b]0;pwned\x07"


@pytest.fixture(scope="module")
def good(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A short wall recording to break copies of."""
    path = tmp_path_factory.mktemp("rec") / "good.h5"
    run(RunSpec("wall", "pd", duration=0.05), out=path)
    return path


def _copy(good: Path, tmp_path: Path, edit: Callable[[h5py.File], None],
          name: str = "bad.h5") -> Path:
    bad = tmp_path / name
    shutil.copy(good, bad)
    with h5py.File(bad, "r+") as h5:
        edit(h5)
    return bad


def _scenario(**changes: Any) -> Callable[[h5py.File], None]:
    def edit(h5: h5py.File) -> None:
        scenario = json.loads(h5.attrs["scenario"])
        scenario.update(changes)
        h5.attrs["scenario"] = json.dumps(scenario)
    return edit


def _huge(h5: h5py.File) -> None:
    data = h5["f_n"][()]
    del h5["f_n"]
    ds = h5.create_dataset("f_n", data=data, maxshape=(None,), chunks=(1024,))
    ds.resize((10**11,))


def _huge_compressed(h5: h5py.File) -> None:
    data = h5["f_n"][()]
    del h5["f_n"]
    ds = h5.create_dataset("f_n", data=data, maxshape=(None,), chunks=(1 << 16,),
                           compression="gzip")
    ds.resize((10**11,))


def _external(h5: h5py.File) -> None:
    data = h5["f_n"][()]
    del h5["f_n"]
    side = Path(h5.filename).with_name("side.bin")
    side.write_bytes(data.tobytes())
    h5.create_dataset("f_n", shape=data.shape, dtype="f8",
                      external=[(str(side), 0, data.nbytes)])


def _linked(h5: h5py.File) -> None:
    other = Path(h5.filename).with_name("other.h5")
    with h5py.File(other, "w") as o:
        o["q"] = h5["q"][()]
    del h5["q"]
    h5["q"] = h5py.ExternalLink(str(other), "/q")


def _bad_utf8(h5: h5py.File) -> None:
    h5.attrs.create("tip_frame", np.array(b"\xff\xfe", dtype=h5py.string_dtype("utf-8")))


MALFORMED: list[tuple[str, Callable[[h5py.File], None], str]] = [
    ("10^11 rows declared", _huge, r"dataset 'f_n' declares shape \(100000000000,\) "
                                    r"\(800000000000 bytes\): the file holds \d+ bytes"),
    ("10^11 rows compressed", _huge_compressed, r"'f_n' declares .* at most \d+ bytes "
                                                r"compressed"),
    ("external storage", _external, r"'f_n' keeps its data in other files"),
    ("link to another file", _linked, r"'q' is a link to another file"),
    ("invalid UTF-8", _bad_utf8, r"attribute 'tip_frame' is not valid UTF-8"),
    ("environment a list", _scenario(environment=[1]), r"scenario key 'environment' is "
                                                       r"JSON list: an object"),
    ("controller_config a string", _scenario(controller_config="x"),
     r"'controller_config' is JSON str: an object or null"),
    ("controller a number", _scenario(controller=3), r"'controller' is JSON int"),
    ("events not numbers", _scenario(events={"start": "soon"}), r"'events' must map names"),
    ("metrics not JSON", lambda h5: h5.attrs.__setitem__("metrics", "{"), r"'metrics' is not "
                                                                          r"JSON"),
    ("urdf an array", lambda h5: h5.attrs.__setitem__("urdf", np.zeros(3)),
     r"attribute 'urdf' is a ndarray, not text"),
]


@pytest.mark.parametrize("label,edit,match", MALFORMED, ids=[m[0] for m in MALFORMED])
def test_malformed_recordings_are_refused_before_reading(
        good: Path, tmp_path: Path, label: str, edit: Callable[[h5py.File], None],
        match: str) -> None:
    """Huge declared shapes, other files' data, bad text or JSON types: one RecordingError."""
    bad = _copy(good, tmp_path, edit)
    with pytest.raises(RecordingError, match=match):
        read_recording(bad)


def test_external_data_is_never_read(good: Path, tmp_path: Path,
                                     monkeypatch: pytest.MonkeyPatch) -> None:
    """The side file of an external dataset is refused before it is opened."""
    bad = _copy(good, tmp_path, _external)
    (tmp_path / "side.bin").unlink()  # reading it would now fail inside h5py instead
    with pytest.raises(RecordingError, match="other files"):
        read_recording(bad)


def test_a_damaged_header_is_one_error(good: Path, tmp_path: Path) -> None:
    """Flipped bytes in the object headers: a RecordingError, not an h5py traceback."""
    raw = bytearray(good.read_bytes())
    for i in range(800, 1400):
        raw[i] ^= 0xFF
    bad = tmp_path / "bad.h5"
    bad.write_bytes(bytes(raw))
    with pytest.raises(RecordingError, match=r"bad.h5: (corrupt content|not a readable)"):
        read_recording(bad)


@pytest.mark.parametrize("kind,match", [("dir", "is a directory"),
                                        ("fifo", r"is not a regular file \(a FIFO\)"),
                                        ("zero", r"is not a regular file \(a device\)")])
def test_a_folder_fifo_or_device_is_named_and_not_opened(tmp_path: Path, kind: str,
                                                        match: str) -> None:
    """A folder, a FIFO (opening it would block) or /dev/zero: said what it is."""
    if kind == "zero":
        path = Path("/dev/zero")
    else:
        path = tmp_path / "x.h5"
        path.mkdir() if kind == "dir" else os.mkfifo(path)
    with pytest.raises(RecordingError, match=match):
        read_recording(path)


def test_the_cli_refuses_a_huge_recording_in_one_line(good: Path, tmp_path: Path,
                                                     capfd: pytest.CaptureFixture[str]) -> None:
    """`report` on a 10^11-row dataset: one line, exit 2, nothing allocated."""
    bad = _copy(good, tmp_path, _huge)
    res = cli(capfd, "report", bad, "--no-figures")
    assert res.code == 2 and "Traceback" not in res.err
    assert res.err.strip().splitlines() == [res.err.strip()] and "declares shape" in res.err


@pytest.mark.parametrize("key", ["x", "q", "t", "force"])
def test_values_near_1e308_are_refused_before_packing(good: Path, tmp_path: Path,
                                                      key: str) -> None:
    """A position, angle, time or force of 1e308: refused, naming it, not an OverflowError."""
    from planar_ctrl.replay import build_page

    def edit(h5: h5py.File) -> None:
        arr = h5[key][()]
        arr.flat[arr.size - 1] = 1e308
        del h5[key]
        h5[key] = arr
    bad = _copy(good, tmp_path, edit)
    with pytest.raises(ReplayDataError, match=rf"dataset '{key}' holds 1e\+308"):
        build_page(bad)


@pytest.mark.parametrize("speed", ["1e-300", "1e300", "0", "nan", "inf"])
def test_replay_speed_is_range_checked_up_front(good: Path, tmp_path: Path, speed: str,
                                                capfd: pytest.CaptureFixture[str]) -> None:
    """`--speed 1e-300` (infinite keyframe times before): refused in one line, exit 2."""
    res = cli(capfd, "replay", good, "--html", tmp_path / "p.html", "--speed", speed)
    assert res.code == 2 and "--speed" in res.err and len(res.err.strip().splitlines()) == 1
    assert not (tmp_path / "p.html").exists()


def test_replay_options_refuse_an_extreme_speed() -> None:
    """The API refuses what the CLI refuses."""
    from planar_ctrl.errors import ConfigError
    from planar_ctrl.replay.timing import ReplayOptions

    with pytest.raises(ConfigError, match=r"speed.*0\.001\.\.1000"):
        ReplayOptions(speed=1e-300)


def _with_mesh(filename: str) -> Callable[[h5py.File], None]:
    """link1's visuals replaced by one mesh named ``filename``."""
    from lxml import etree

    def edit(h5: h5py.File) -> None:
        urdf = h5.attrs["urdf"]
        robot = etree.fromstring((urdf.decode() if isinstance(urdf, bytes) else urdf).encode())
        link = robot.find("link[@name='link1']")
        for vis in link.findall("visual"):
            link.remove(vis)
        etree.SubElement(etree.SubElement(etree.SubElement(link, "visual"), "geometry"),
                         "mesh", filename=filename)
        h5.attrs["urdf"] = etree.tostring(robot).decode()
    return edit


def _secret(tmp_path: Path) -> Path:
    secret = tmp_path / "secret.obj"
    secret.write_text("# SECRET\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    return secret


@pytest.mark.parametrize("style", ["absolute", "file", "relative", "package"])
def test_replay_reads_no_mesh_a_recording_names(good: Path, tmp_path: Path, style: str,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    """Meshes named in the URDF are not read without load_meshes: a stand-in and one note."""
    import meshcat.geometry as mg

    from planar_ctrl.replay import visuals
    from planar_ctrl.replay.scene import build_scene

    secret = _secret(tmp_path)
    name = {"absolute": str(secret), "file": f"file://{secret}", "relative": "secret.obj",
            "package": f"package://{tmp_path.name}/secret.obj"}[style]
    edits = [_with_mesh(name), _scenario(urdf_path=str(tmp_path / "arm.urdf"))]
    bad = _copy(good, tmp_path, lambda h5: [e(h5) for e in edits])
    read: list[str] = []
    monkeypatch.setattr(mg.ObjMeshGeometry, "from_file",
                        classmethod(lambda cls, path: read.append(path)))
    rec = read_recording(bad)
    with pytest.warns(UserWarning, match=r"meshes skipped.*secret\.obj.*--load-meshes"):
        scene = build_scene(rec)
    assert read == []
    with pytest.warns(UserWarning, match="meshes skipped"):
        tree = visuals.parse_urdf(rec.urdf, source="t", load_meshes=False)
    assert any(v.link == "link1" and isinstance(v.geometry, mg.Cylinder) for v in tree.visuals)
    assert scene.info.frames > 0


def test_load_meshes_reads_and_names_each_file(good: Path, tmp_path: Path) -> None:
    """With load_meshes the mesh is read, and the file named in a warning."""
    from planar_ctrl.replay.scene import build_scene
    from planar_ctrl.replay.timing import ReplayOptions

    secret = _secret(tmp_path)
    bad = _copy(good, tmp_path, _with_mesh(str(secret)))
    with pytest.warns(UserWarning, match=rf"reading mesh file '{secret}'"):
        build_scene(read_recording(bad), ReplayOptions(load_meshes=True))


def test_the_cli_page_holds_no_mesh_bytes_without_the_flag(
        good: Path, tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    """`replay --html` warns in one line that meshes were skipped; --load-meshes names it."""
    secret = _secret(tmp_path)
    bad = _copy(good, tmp_path, _with_mesh(str(secret)))
    res = cli(capfd, "replay", bad, "--html", tmp_path / "a.html")
    assert res.code == 0 and "meshes skipped" in res.err and "reading mesh" not in res.err
    res = cli(capfd, "replay", bad, "--html", tmp_path / "b.html", "--load-meshes")
    assert res.code == 0 and f"reading mesh file '{secret}'" in res.err


@pytest.mark.parametrize("command", [["report", "--no-figures"], ["replay", "--html"]])
def test_escape_sequences_in_names_never_reach_the_terminal(
        good: Path, tmp_path: Path, command: list[str],
        capfd: pytest.CaptureFixture[str]) -> None:
    """A controller, scenario or override with ESC, BEL or a new line: written out."""
    bad = _copy(good, tmp_path, _scenario(
        controller=f"{ESC}evil\nplanar-ctrl: error: fake", name=f"wa{ESC}ll",
        overrides={f"k{ESC}": f"v{ESC}"}), name=f"r{ESC[:4]}.h5")
    args = [command[0], bad, *command[1:]]
    if command[0] == "replay":
        args.append(tmp_path / "p.html")
    res = cli(capfd, *args)
    assert res.code == 0, res.err
    for text in (res.out, res.err):
        assert "\x1b" not in text and "\x07" not in text
    assert "\nplanar-ctrl: error: fake" not in res.out
    if command[0] == "report":
        assert "\\x1b[2J" in res.out


def test_an_error_quoting_a_recording_is_escaped(good: Path, tmp_path: Path,
                                                capfd: pytest.CaptureFixture[str]) -> None:
    """An error message that quotes a recording's tip frame: one line, no escape sequence."""
    bad = _copy(good, tmp_path, lambda h5: h5.attrs.__setitem__(
        "tip_frame", f"tip{ESC}\nplanar-ctrl: error: fake"))
    res = cli(capfd, "replay", bad, "--html", tmp_path / "p.html")
    assert res.code == 2 and "\x1b" not in res.err and len(res.err.strip().splitlines()) == 1


@pytest.mark.parametrize("name", ["$\\frac{$", "$x", "a$b$c\\", "$\\undefined$"])
def test_mathtext_in_a_controller_name_draws_literally(good: Path, tmp_path: Path,
                                                       name: str) -> None:
    """`report --figures` and a clip with a name such as $\\frac{$: drawn, not parsed."""
    pytest.importorskip("matplotlib")
    from planar_ctrl.figures.plots import render_figures
    from planar_ctrl.replay.clip import write_clip

    rec = read_recording(_copy(good, tmp_path, _scenario(controller=name,
                                                         events={name: 0.01})))
    files = render_figures(rec, tmp_path / "figs", keys=["joint1", "path"])
    assert all(f.path.is_file() for f in files)
    info = write_clip([rec], tmp_path / "c.gif", fps=15)
    assert info.path.is_file()


def test_the_page_escapes_a_script_in_a_name(good: Path, tmp_path: Path) -> None:
    """A controller named with a closing script tag cannot end the page's script early."""
    from planar_ctrl.replay import build_page

    evil = "</script><script>alert(1)</script>"
    bad = _copy(good, tmp_path, _scenario(controller=evil, name=evil))
    text, _ = build_page(bad)
    assert evil not in text and "<script>alert(1)" not in text


@pytest.mark.parametrize("text,terminal,math", [
    ("a\x1bb", "a\\x1bb", "a\\x1bb"), ("x\ny", "x\\x0ay", "x\\x0ay"),
    ("$\\frac{$", "$\\frac{$", "\\$\\frac{\\$"), ("\x9b\u2028", "\\x9b\\u2028", "\\x9b\\u2028")])
def test_the_escaping_helpers(text: str, terminal: str, math: str) -> None:
    """terminal_safe writes every control character out; mathtext_safe escapes $ too."""
    assert terminal_safe(text) == terminal
    assert mathtext_safe(text) == math
    assert terminal_safe("a\nb", keep_lines=True) == "a\nb"


def test_comparison_figures_draw_mathtext_names_literally(tmp_path: Path) -> None:
    """figures.compare draws a run named like mathtext (``$\\frac{$``) without crashing."""
    from planar_ctrl import RunSpec, run
    from planar_ctrl.figures.compare import ablation_figure, controllers_figure

    rec = run(RunSpec("wall", "pd", overrides={"sim.duration": "0.2"})).recording
    recs = {r"$\frac{$": rec, "a$b": rec}
    assert controllers_figure(recs, "wall", "force", tmp_path / "f.png").is_file()
    assert ablation_figure(recs, tmp_path / "a.png").is_file()
