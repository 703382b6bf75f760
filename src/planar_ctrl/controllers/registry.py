"""Controller names for the CLI and for scripts, and loading of user classes.

:func:`controller_class` takes three forms:

* a registry name (``pd``, ``proposed``, ...);
* ``path/to/file.py:ClassName``: a file, by a relative (to the current directory) or
  absolute path, loaded under its own module name (``planar_ctrl_file_<stem>_<hash of
  the path>``), so two files called ``my_pd.py`` never collide and the name is the
  same in every process.  While it loads, its folder is first on ``sys.path``, as for
  a script, so it imports its sibling modules.  The folder then stays on
  ``sys.path`` but moves to its end: a sibling imported later (inside ``reset``, say)
  is still found, and a file there named like an installed module (``h5py.py``)
  never shadows it for the rest of the process.  A file is loaded once per
  modification time: loading it twice gives the same class, editing it reloads it;
  sibling modules stay as first imported (``sys.modules``), as in any process;
* ``package.module:ClassName``: an import, with the current directory importable as
  ``python -m`` makes it.  Where it is not on ``sys.path`` yet (the ``planar-ctrl``
  script, a notebook elsewhere), it is appended, so that it never shadows an
  installed package for the rest of the process.

Every failure is one :class:`~planar_ctrl.errors.ConfigError` line naming the string,
the allowed forms and the reason, the cause chained (``planar-ctrl --debug`` prints it).
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import importlib
import importlib.util
import inspect
import os
import re
import sys
import traceback
from collections.abc import Mapping
from pathlib import Path
from types import ModuleType
from typing import Any

from ..errors import ConfigError, ControllerError, PlanarCtrlError
from ..overrides import apply_overrides
from .base import Controller

__all__ = ["REGISTRY", "controller_class", "controller_config", "controller_names",
           "make_controller", "register"]

#: Registry name -> controller class.
REGISTRY: dict[str, type[Controller]] = {}

#: Resolved file -> (st_mtime_ns, module) of files loaded by path.
_FILES: dict[Path, tuple[int, ModuleType]] = {}
_MISSING = object()
_BUILTIN_LOADED: list[bool] = []


def register(cls: type[Controller]) -> type[Controller]:
    """Add ``cls`` under ``cls.name`` (usable as a class decorator)."""
    REGISTRY[cls.name] = cls
    return cls


def controller_names() -> list[str]:
    """Registered names, sorted."""
    _load_builtin()
    return sorted(REGISTRY)


def _load_builtin() -> None:
    # Imported on first use, so importing the registry stays cheap; builtin only lists
    # the classes (it does not import this module), so the graph has no cycle.
    if _BUILTIN_LOADED:
        return
    from .builtin import BUILTIN

    for cls in BUILTIN:
        REGISTRY.setdefault(cls.name, cls)  # a user's register() of the same name wins
    _BUILTIN_LOADED.append(True)


def _error(name: str, detail: str = "") -> ConfigError:
    forms = (f"a registry name ({', '.join(sorted(REGISTRY))}), path/to/file.py:ClassName "
             "or package.module:ClassName")
    # One line whatever the cause's message held (a multi-line exception, a path).
    return ConfigError("controller", name, forms, detail=" ".join(detail.split()))


def controller_class(name: str) -> type[Controller]:
    """The class for a registry name, ``path/to/file.py:ClassName`` or
    ``package.module:ClassName`` (see the module's docstring).

    Raises:
        ConfigError: Unknown name, file not found or not a ``.py`` file, a syntax
            error or an exception while importing, module not importable, no such
            class (the Controller subclasses the module defines are listed), or not
            a concrete subclass of :class:`~planar_ctrl.controllers.base.Controller`.
    """
    _load_builtin()
    if name in REGISTRY:
        return REGISTRY[name]
    # The last colon: a Windows path (C:\\x\\my_pd.py:MyPD) has one of its own.
    target, sep, attr = name.rpartition(":")
    if not sep:
        raise _error(name, _unknown_name_hint(name))
    if not target:
        raise _error(name, "nothing before ':'")
    if not attr.isidentifier():
        raise _error(name, f"after the last ':' comes a class name, got {attr!r}")
    if _is_path(target):
        module, where = _load_file(name, target)
    else:
        module, where = _import_module(name, target), f"module {target}"
    return _pick_class(name, module, attr, where)


def _unknown_name_hint(name: str) -> str:
    parts = name.split("+")
    if len(parts) > 1 and all(p in REGISTRY for p in parts):
        made = " + ".join(f"make_controller({p!r})" for p in parts)
        return (f"'+' does not compose at the CLI: compose in Python, RunSpec(controller={made}), "
                "or declare a Composition class (docs/controllers.md) and pass "
                "path/to/file.py:ClassName")
    if name.endswith(".py") or "/" in name or "." in name:
        return f"no ':ClassName' after the file or module: {name}:ClassName"
    close = difflib.get_close_matches(name, list(REGISTRY), n=1)
    return f"did you mean {close[0]}?" if close else ""


def _is_path(target: str) -> bool:
    seps = {"/", os.sep, os.altsep or "/"}
    return target.endswith(".py") or any(s in target for s in seps) or Path(target).is_file()


def _module_name(path: Path) -> str:
    stem = re.sub(r"\W", "_", path.stem)
    digest = hashlib.sha1(str(path).encode()).hexdigest()[:10]
    return f"planar_ctrl_file_{stem}_{digest}"


def _load_file(name: str, target: str) -> tuple[ModuleType, str]:
    path = Path(target).expanduser()
    try:
        resolved = path.resolve(strict=True)
    except OSError as err:
        raise _error(name, f"file not found: {path.absolute()}") from err
    if not resolved.is_file():
        raise _error(name, f"not a file: {resolved}")
    if resolved.suffix != ".py":
        raise _error(name, f"not a .py file: {resolved}")
    mtime = resolved.stat().st_mtime_ns
    cached = _FILES.get(resolved)
    if cached is not None and cached[0] == mtime:
        return cached[1], str(resolved)
    module_name = _module_name(resolved)
    spec = importlib.util.spec_from_file_location(module_name, resolved)
    if spec is None or spec.loader is None:  # pragma: no cover - a .py file always has one
        raise _error(name, f"cannot load {resolved}")
    module = importlib.util.module_from_spec(spec)
    previous = sys.modules.get(module_name)
    # In sys.modules while it runs: dataclasses and get_type_hints look it up by name.
    sys.modules[module_name] = module
    folder = str(resolved.parent)
    sys.path.insert(0, folder)
    try:
        spec.loader.exec_module(module)
    except (Exception, SystemExit) as err:
        if previous is None:
            sys.modules.pop(module_name, None)
        else:  # the last good version, whose classes may still be in use
            sys.modules[module_name] = previous
        _drop_first(folder)
        raise _error(name, _import_failure(f"importing {resolved}", err, folder)) from err
    _drop_first(folder)
    if folder not in sys.path:
        sys.path.append(folder)
    _FILES[resolved] = (mtime, module)
    return module, str(resolved)


def _drop_first(folder: str) -> None:
    try:
        sys.path.remove(folder)  # the first occurrence: the one inserted at the front
    except ValueError:  # the file took it off itself
        pass


def _import_module(name: str, target: str) -> ModuleType:
    try:
        cwd = os.getcwd()
    except OSError:  # the current directory was deleted: nothing to add
        cwd = ""
    if cwd and not any(os.path.abspath(p or os.curdir) == cwd for p in sys.path):
        sys.path.append(cwd)
    # A package written since the last import (a notebook, a test) must be seen.
    importlib.invalidate_caches()
    try:
        module = importlib.import_module(target)
    except ModuleNotFoundError as err:
        missing = err.name or ""
        if missing and (target == missing or target.startswith(missing + ".")):
            raise _error(name, f"module {target} is not importable: no module named "
                         f"{missing!r} on sys.path (the current directory {cwd} "
                         "included)") from err
        raise _error(name, _import_failure(f"importing module {target}", err, cwd)) from err
    except (Exception, SystemExit) as err:
        raise _error(name, _import_failure(f"importing module {target}", err, cwd)) from err
    shadowed = _shadow_note(target.partition(".")[0], cwd)
    if shadowed:
        raise _error(name, f"module {target}: {shadowed}, or name the file by path "
                     f"(./{target.replace('.', '/')}.py:{name.rpartition(':')[2]})")
    return module


def _local_file(top: str, folder: str) -> Path | None:
    """``folder``'s own module or package ``top``, if it has one."""
    for candidate in (Path(folder, f"{top}.py"), Path(folder, top, "__init__.py")):
        if candidate.is_file():
            return candidate
    return None


def _shadow_note(top: str, folder: str) -> str:
    """Why the module ``top`` imported is not the one in ``folder`` (the standard library's
    ``random`` or ``calendar``, imported first or earlier on sys.path), or ``""``."""
    local = _local_file(top, folder) if folder else None
    module = sys.modules.get(top)
    found = getattr(module, "__file__", None)
    if local is None or module is None:
        return ""
    if found is not None and Path(found).resolve() == local.resolve():
        return ""
    where = found or "built into Python"
    return (f"the module named {top!r} is {where}, not your {local}: a module of the "
            "standard library or an installed package shadows it; rename your file")


def _import_failure(what: str, err: BaseException, folder: str) -> str:
    if isinstance(err, SyntaxError):
        return f"{what}: syntax error in {err.filename} line {err.lineno}: {err.msg}"
    if isinstance(err, ImportError) and err.name and folder:
        shadowed = _shadow_note(err.name.partition(".")[0], folder)
        if shadowed:  # `from random import helper` with a random.py beside the file
            return f"{what} raised {type(err).__name__}: {err}: {shadowed}"
    # The innermost line of the user's own code (in ``folder``), not of importlib's
    # machinery or of a library it called (numpy's __getattr__, say).
    frames = [f for f in traceback.extract_tb(err.__traceback__)
              if not f.filename.startswith("<frozen")]
    own = [f for f in frames if folder and f.filename.startswith(folder + os.sep)]
    pick = own or frames
    at = f" at {pick[-1].filename} line {pick[-1].lineno}" if pick else ""
    return f"{what} raised {type(err).__name__}{at}: {err}"


def _pick_class(name: str, module: ModuleType, attr: str, where: str) -> type[Controller]:
    obj = getattr(module, attr, _MISSING)
    if obj is _MISSING:
        defined = sorted(k for k, v in vars(module).items()
                         if isinstance(v, type) and issubclass(v, Controller)
                         and v.__module__ == module.__name__)
        raise _error(name, f"{where} has no class {attr}; the Controller subclasses it "
                     f"defines: {', '.join(defined) or 'none'}")
    if not (isinstance(obj, type) and issubclass(obj, Controller)):
        what = "a class" if isinstance(obj, type) else f"a {type(obj).__name__} object"
        hint = (" (an instance: name its class, or pass the instance to "
                "RunSpec(controller=...))" if isinstance(obj, Controller) else "")
        raise _error(name, f"{attr} in {where} is {what}, not a subclass of "
                     f"planar_ctrl.controllers.base.Controller{hint}")
    if inspect.isabstract(obj):
        missing = ", ".join(sorted(getattr(obj, "__abstractmethods__", ())))
        raise _error(name, f"{attr} in {where} is abstract: it does not define {missing}")
    cfg = obj.Config
    if cfg is not None:
        # Checked here, once: every caller (valid_keys, make_controller) builds Config().
        if not (isinstance(cfg, type) and dataclasses.is_dataclass(cfg)):
            raise _error(name, f"{attr}.Config must be a dataclass or None, got {cfg!r}")
        try:
            cfg()
        except Exception as err:
            raise _error(name, f"{attr}.Config() must build the defaults (a default for every "
                         f"field), but it raised {type(err).__name__}: {err}") from err
    return obj


def controller_config(name: str, overrides: Mapping[str, Any] | None = None, *,
                      cls: type[Controller] | None = None) -> Any:
    """A controller's default config with dotted-key ``overrides`` applied.

    ``None`` for a controller without parameters.  ``cls``: the class ``name`` names,
    when the caller has looked it up already (a run looks it up once).

    Raises:
        ConfigError: Unknown key, bad value, or keys for a controller without parameters.
    """
    cls = cls if cls is not None else controller_class(name)
    config = cls.Config() if cls.Config is not None else None
    if overrides:
        if config is None:
            key = next(iter(overrides))
            raise ConfigError(key, overrides[key],
                              f"no keys: controller {name!r} has no parameters")
        config = apply_overrides(config, overrides)
    return config


def make_controller(name: str, overrides: Mapping[str, Any] | None = None,
                    config: Any = None, *, cls: type[Controller] | None = None) -> Controller:
    """Instantiate a controller by name, from ``config`` or its defaults with ``overrides``;
    ``cls`` as in :func:`controller_config`.

    Raises:
        ConfigError: See :func:`controller_class` and :func:`controller_config`.
        ControllerError: The class's ``__init__`` raised (the cause is chained).
    """
    cls = cls if cls is not None else controller_class(name)
    if config is None:
        config = controller_config(name, overrides, cls=cls)
    try:
        return cls(config) if cls.Config is not None else cls()
    except PlanarCtrlError:
        raise  # already one clear line
    except Exception as err:  # a user's __init__: report it as its error, not a traceback
        raise ControllerError(f"{name}: cannot be constructed: {type(err).__name__}: "
                              f"{err}") from err
