"""Controller names for the CLI and for scripts, and loading of user classes."""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from typing import Any

from ..config import apply_overrides
from ..errors import ConfigError, ControllerError
from .base import Controller

__all__ = ["REGISTRY", "controller_class", "controller_config", "controller_names",
           "make_controller", "register"]

#: Registry name -> controller class.
REGISTRY: dict[str, type[Controller]] = {}


def register(cls: type[Controller]) -> type[Controller]:
    """Add ``cls`` under ``cls.name`` (usable as a class decorator)."""
    REGISTRY[cls.name] = cls
    return cls


def controller_names() -> list[str]:
    """Registered names, sorted."""
    _load_builtin()
    return sorted(REGISTRY)


def _load_builtin() -> None:
    # Imported lazily so that importing the registry stays cheap and cycle-free.
    from . import builtin  # noqa: F401


def controller_class(name: str) -> type[Controller]:
    """The class for a registry name or a ``package.module:ClassName`` path.

    Raises:
        ConfigError: Unknown name (lists the valid ones) or unloadable path.
    """
    _load_builtin()
    if name in REGISTRY:
        return REGISTRY[name]
    if ":" in name:
        module_name, _, attr = name.partition(":")
        try:
            module = importlib.import_module(module_name)
            cls = getattr(module, attr)
        except (ImportError, AttributeError) as err:
            raise ConfigError("controller", name, "an importable package.module:ClassName",
                              detail=str(err)) from err
        if not (isinstance(cls, type) and issubclass(cls, Controller)):
            raise ConfigError("controller", name, "a subclass of planar_ctrl.Controller")
        return cls
    raise ConfigError("controller", name,
                      "one of " + ", ".join(sorted(REGISTRY)) + " or package.module:ClassName")


def controller_config(name: str, overrides: Mapping[str, Any] | None = None) -> Any:
    """A controller's default config with dotted-key ``overrides`` applied.

    ``None`` for a controller without parameters.

    Raises:
        ConfigError: Unknown key, bad value, or keys for a controller without parameters.
    """
    cls = controller_class(name)
    config = cls.Config() if cls.Config is not None else None
    if overrides:
        if config is None:
            key = next(iter(overrides))
            raise ConfigError(key, overrides[key],
                              f"no keys: controller {name!r} has no parameters")
        config = apply_overrides(config, overrides)
    return config


def make_controller(name: str, overrides: Mapping[str, Any] | None = None,
                    config: Any = None) -> Controller:
    """Instantiate a controller by name, from ``config`` or its defaults with ``overrides``."""
    cls = controller_class(name)
    if config is None:
        config = controller_config(name, overrides)
    try:
        return cls(config) if cls.Config is not None else cls()
    except TypeError as err:
        raise ControllerError(f"{name}: cannot be constructed: {err}") from err
