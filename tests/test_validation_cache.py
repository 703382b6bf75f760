"""Tests of arm.validation_cache and model_check.checked_model: validated once, reused."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

import planar_ctrl
from planar_ctrl.arm import model_check, validation_cache
from planar_ctrl.arm.model import ArmModel, bundled_urdf_path
from planar_ctrl.arm.validation_cache import (
    ENV_VAR,
    FORMAT,
    CachedValidation,
    cache_dir,
    load_validation,
    store_validation,
    validation_key,
)
from planar_ctrl.errors import URDFError

GOOD = bundled_urdf_path().read_text()
SRC = str(Path(planar_ctrl.__file__).resolve().parents[1])


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A fresh cache folder for this test (the validation files go under it)."""
    monkeypatch.setenv(ENV_VAR, str(tmp_path / "cache"))
    return tmp_path / "cache" / "urdf-validation"


@pytest.fixture
def validations(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """Records the source of every full validation checked_model runs."""
    seen: list[str] = []
    real: Callable[..., Any] = model_check.validate_urdf

    def counted(text: str, source: str = "<urdf>", tip_frame: str | None = None) -> Any:
        seen.append(source)
        return real(text, source, tip_frame=tip_frame)

    monkeypatch.setattr(model_check, "validate_urdf", counted)
    return seen


def _file(cache: Path, text: str = GOOD, tip: str | None = "tip") -> Path:
    return cache / f"{validation_key(text, tip)}.json"


def test_miss_validates_and_stores_then_hit_skips_validation(cache: Path,
                                                              validations: list[str]) -> None:
    """The first load validates and writes the file; the second reuses it, same summary."""
    first, model_a = model_check.checked_model(GOOD, "a.urdf", "tip")
    assert validations == ["a.urdf"] and _file(cache).is_file()
    second, model_b = model_check.checked_model(GOOD, "b.urdf", "tip")
    assert validations == ["a.urdf"]  # no second parse
    assert second == first and second.robot is None
    assert (second.robot_name, second.moving_joints) == ("planar_3dof", ("joint1", "joint2",
                                                                          "joint3"))
    assert model_check.model_digest(model_a) == model_check.model_digest(model_b)


def test_hit_gives_the_identical_arm(cache: Path, validations: list[str]) -> None:
    """ArmModel.from_urdf on a hit equals the one validated in full, number for number."""
    cold = ArmModel.from_urdf(urdf_text=GOOD, payload=0.3)
    warm = ArmModel.from_urdf(urdf_text=GOOD, payload=0.3)
    assert len(validations) == 1
    assert model_check.model_digest(cold.model) == model_check.model_digest(warm.model)
    assert cold.geometry == warm.geometry and cold.tip_id == warm.tip_id
    assert (cold.gravity == warm.gravity).all()


_PROBE = """
import hashlib, json, sys
from planar_ctrl.arm.model import ArmModel
from planar_ctrl.arm.model_check import model_digest
arm = ArmModel.from_urdf()
print(json.dumps({"digest": model_digest(arm.model), "geometry": repr(arm.geometry),
                  "modules": sorted(m for m in sys.modules
                                    if m.split(".")[0] in ("yourdfpy", "trimesh", "lxml"))}))
"""


def _probe(cache_root: Path) -> dict[str, Any]:
    env = {**os.environ, ENV_VAR: str(cache_root),
           "PYTHONPATH": os.pathsep.join(p for p in (SRC, os.environ.get("PYTHONPATH")) if p)}
    res = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True,
                         timeout=300, env=env)
    assert res.returncode == 0, res.stderr
    return dict(json.loads(res.stdout.strip().splitlines()[-1]))


def test_hit_in_a_fresh_process_imports_no_yourdfpy(tmp_path: Path) -> None:
    """A second process loading the same URDF imports neither yourdfpy nor trimesh."""
    cold = _probe(tmp_path)
    assert "yourdfpy" in cold["modules"]  # the first one did validate
    warm = _probe(tmp_path)
    assert warm["modules"] == []
    assert (warm["digest"], warm["geometry"]) == (cold["digest"], cold["geometry"])


@pytest.mark.parametrize("content", [b"", b"{not json", b"\xff\xfe\x00", b"[1, 2]",
                                     b'{"format": 1}', b"x" * (2 << 20)],
                         ids=["empty", "bad-json", "bad-utf8", "list", "partial", "huge"])
def test_corrupt_file_is_revalidated_and_rewritten(cache: Path, validations: list[str],
                                                   content: bytes) -> None:
    """A corrupt cache file is a miss: validated again, and the file replaced by a good one."""
    model_check.checked_model(GOOD, "a.urdf", "tip")
    _file(cache).write_bytes(content)
    model_check.checked_model(GOOD, "a.urdf", "tip")
    assert len(validations) == 2
    assert load_validation(validation_key(GOOD, "tip")) is not None
    model_check.checked_model(GOOD, "a.urdf", "tip")
    assert len(validations) == 2


@pytest.mark.parametrize("field,value", [("format", FORMAT + 1), ("key", "0" * 64),
                                         ("model_digest", "0" * 64),
                                         ("moving_joints", "joint1")])
def test_file_of_another_format_key_or_model_is_a_miss(cache: Path, validations: list[str],
                                                       field: str, value: object) -> None:
    """Another format version, another key, a model digest Pinocchio does not build now, or a
    mistyped field: validated again and rewritten."""
    model_check.checked_model(GOOD, "a.urdf", "tip")
    data = json.loads(_file(cache).read_text())
    data[field] = value
    _file(cache).write_text(json.dumps(data))
    model_check.checked_model(GOOD, "a.urdf", "tip")
    assert len(validations) == 2
    assert json.loads(_file(cache).read_text())[field] != value


def test_unwritable_cache_folder_still_loads(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                             validations: list[str]) -> None:
    """A cache folder that cannot be made (a file stands in its way) costs a validation, no
    error."""
    blocker = tmp_path / "blocker"
    blocker.write_text("a file, not a folder")
    monkeypatch.setenv(ENV_VAR, str(blocker / "cache"))
    for _ in range(2):
        assert ArmModel.from_urdf(urdf_text=GOOD).nv == 3
    assert len(validations) == 2 and blocker.read_text() == "a file, not a folder"


def test_unreadable_cache_file_is_a_miss(cache: Path, validations: list[str]) -> None:
    """A cache path that is a folder (not a file) is a miss, and the load goes on."""
    _file(cache).mkdir(parents=True)
    model_check.checked_model(GOOD, "a.urdf", "tip")
    assert len(validations) == 1 and _file(cache).is_dir()


@pytest.mark.parametrize("word", ["off", "OFF", " none ", "0", "false", "no"])
def test_cache_off_writes_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                  validations: list[str], word: str) -> None:
    """PLANAR_CTRL_CACHE_DIR=off (and its synonyms) validates every time and writes no file."""
    monkeypatch.setenv(ENV_VAR, word)
    monkeypatch.chdir(tmp_path)
    assert cache_dir() is None
    for _ in range(2):
        model_check.checked_model(GOOD, "a.urdf", "tip")
    assert len(validations) == 2 and list(tmp_path.iterdir()) == []


def test_default_folder_is_the_user_cache(monkeypatch: pytest.MonkeyPatch) -> None:
    """Without the variable (or with it empty), the cache is platformdirs' user cache."""
    import platformdirs

    expected = Path(platformdirs.user_cache_dir("planar-ctrl")) / "urdf-validation"
    monkeypatch.delenv(ENV_VAR, raising=False)
    assert cache_dir() == expected
    monkeypatch.setenv(ENV_VAR, "")
    assert cache_dir() == expected


def test_errors_are_not_cached(cache: Path, validations: list[str]) -> None:
    """A failed validation writes nothing; the same error is derived afresh each time."""
    bad = GOOD.replace('<mass value="1"/>', '<mass value="-1"/>')
    for source in ("one.urdf", "two.urdf"):
        with pytest.raises(URDFError, match=rf"{source}.*link1.*mass -1.0 must be > 0"):
            model_check.checked_model(bad, source, "tip")
    assert validations == ["one.urdf", "two.urdf"]
    assert not cache.exists() or list(cache.iterdir()) == []


def test_different_text_or_tip_frame_is_a_miss(cache: Path, validations: list[str]) -> None:
    """Another text (even a comment more) or another tip frame argument is another key."""
    model_check.checked_model(GOOD, "a.urdf", "tip")
    model_check.checked_model(GOOD.replace("</robot>", "<!-- x --></robot>"), "b.urdf", "tip")
    model_check.checked_model(GOOD, "c.urdf", None)
    model_check.checked_model(GOOD, "d.urdf", "link3")
    assert validations == ["a.urdf", "b.urdf", "c.urdf", "d.urdf"]
    assert len(list(cache.glob("*.json"))) == 4


def test_a_cached_tip_frame_still_needs_to_exist(cache: Path) -> None:
    """A hit under one tip frame never excuses another one that is missing."""
    model_check.checked_model(GOOD, "a.urdf", "tip")
    with pytest.raises(URDFError, match="no link or joint named 'nowhere'"):
        model_check.checked_model(GOOD, "a.urdf", "nowhere")


def test_versions_are_in_the_key(monkeypatch: pytest.MonkeyPatch) -> None:
    """planar-ctrl's version, Pinocchio's, yourdfpy's and the checks' source change the key."""
    base = validation_key(GOOD, "tip")
    monkeypatch.setattr(validation_cache, "__version__", "99.0")
    assert validation_key(GOOD, "tip") != base
    monkeypatch.undo()
    real = validation_cache.metadata.version
    for dist in ("pin", "yourdfpy"):
        monkeypatch.setattr(validation_cache.metadata, "version",
                            lambda name, d=dist: "0.0.0-other" if name == d else real(name))
        assert validation_key(GOOD, "tip") != base, dist
        monkeypatch.undo()
    monkeypatch.setattr(validation_cache, "_checks_digest", lambda: "edited")
    assert validation_key(GOOD, "tip") != base
    monkeypatch.undo()
    assert validation_key(GOOD, "tip") == base


_WRITER = """
import sys, time
from planar_ctrl.arm.validation_cache import CachedValidation, load_validation, store_validation
key, start, n = sys.argv[1], float(sys.argv[2]), int(sys.argv[3])
entry = CachedValidation("r", ("j1", "j2"), ("a", "b", "c"), "d" * 64)
while time.time() < start:
    time.sleep(0.001)
for _ in range(n):
    store_validation(key, entry)
    assert load_validation(key) == entry, "a reader saw a partial or missing file"
"""


def test_concurrent_writers_do_not_corrupt_the_file(cache: Path) -> None:
    """Processes storing the same key at once leave one whole file and no temporary twins."""
    import time

    key = "k" * 64
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        p for p in (SRC, os.environ.get("PYTHONPATH")) if p)}
    start = time.time() + 3.0  # every writer started by then, so they overlap
    procs = [subprocess.Popen([sys.executable, "-c", _WRITER, key, str(start), "150"], env=env,
                              stderr=subprocess.PIPE, text=True) for _ in range(3)]
    errors = [p.communicate(timeout=300)[1] for p in procs]
    assert [p.returncode for p in procs] == [0, 0, 0], errors
    assert load_validation(key) == CachedValidation("r", ("j1", "j2"), ("a", "b", "c"),
                                                    "d" * 64)
    assert sorted(p.name for p in cache.iterdir()) == [f"{key}.json"]


def test_store_and_load_round_trip(cache: Path) -> None:
    """What is stored is what is loaded, under its own key only."""
    entry = CachedValidation("arm", ("j",), ("base", "l1"), "e" * 64)
    store_validation("a" * 64, entry)
    assert load_validation("a" * 64) == entry
    assert load_validation("b" * 64) is None
