"""Dotted-key access to nested frozen dataclass configs (``--set KEY=VALUE``).

``flatten`` lists every leaf key with its current value; ``apply_overrides``
parses string values by the field's annotated type and returns new configs
(``dataclasses.replace``), so every validation in ``__post_init__`` runs again.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping
from typing import Any

from .errors import ConfigError

__all__ = ["apply_overrides", "flatten", "parse_assignments", "parse_value", "to_jsonable"]

_TRUE = {"1", "true", "yes", "on"}
_FALSE = {"0", "false", "no", "off"}


def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def flatten(obj: Any, prefix: str = "") -> dict[str, Any]:
    """Every leaf field of a (nested) dataclass as ``{"a.b": value}``."""
    out: dict[str, Any] = {}
    if obj is None or not dataclasses.is_dataclass(obj):
        return out
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        key = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            out.update(flatten(value, key + "."))
        else:
            out[key] = value
    return out


def parse_value(key: str, text: str, hint: Any) -> Any:
    """Parse ``text`` as type ``hint`` (float, int, bool, str, tuple, optional)."""
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        members = [a for a in typing.get_args(hint) if a is not type(None)]
        if text.strip().lower() in ("none", "null", ""):
            return None
        return parse_value(key, text, members[0])
    if origin is tuple:
        args = typing.get_args(hint)
        item = args[0] if args else float
        items = [p for p in text.replace(";", ",").split(",") if p.strip()]
        values = tuple(parse_value(key, p.strip(), item) for p in items)
        if args and args[-1] is not Ellipsis and len(values) != len(args):
            raise ConfigError(key, text, f"{len(args)} comma-separated values")
        return values
    if hint is bool:
        low = text.strip().lower()
        if low in _TRUE:
            return True
        if low in _FALSE:
            return False
        raise ConfigError(key, text, "true or false")
    if hint is int:
        try:
            return int(text)
        except ValueError as err:
            raise ConfigError(key, text, "an integer") from err
    if hint is float:
        try:
            value = float(text)
        except ValueError as err:
            raise ConfigError(key, text, "a number") from err
        if math.isnan(value):
            raise ConfigError(key, text, "a number, not NaN")
        return value
    if hint is str:
        return text
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        raise ConfigError(key, text, "a sub-key (this is a group of parameters)")
    return text


def apply_overrides(obj: Any, overrides: Mapping[str, Any], prefix: str = "") -> Any:
    """A copy of dataclass ``obj`` with dotted-key ``overrides`` applied.

    Values that are strings are parsed by the field type; others are used as
    they are.  Unknown keys raise :class:`ConfigError` listing the valid ones.
    """
    if not overrides:
        return obj
    valid = flatten(obj)
    unknown = [k for k in overrides if k not in valid]
    if unknown:
        raise ConfigError(prefix + unknown[0], overrides[unknown[0]],
                          "a known key: " + ", ".join(prefix + k for k in sorted(valid)))
    hints = _hints(type(obj))
    changes: dict[str, Any] = {}
    nested: dict[str, dict[str, Any]] = {}
    for key, value in overrides.items():
        head, _, rest = key.partition(".")
        if rest:
            nested.setdefault(head, {})[rest] = value
        else:
            changes[head] = (parse_value(prefix + key, value, hints[head])
                             if isinstance(value, str) else value)
    for head, sub in nested.items():
        changes[head] = apply_overrides(getattr(obj, head), sub, prefix + head + ".")
    try:
        return dataclasses.replace(obj, **changes)
    except ConfigError as err:
        if not err.key.startswith(prefix):
            raise ConfigError(prefix + err.key.split(".")[-1], err.value, err.allowed) from err
        raise
    except (TypeError, ValueError) as err:
        raise ConfigError(prefix + ",".join(changes), list(changes.values()),
                          "values of the right type", detail=str(err)) from err


def parse_assignments(items: list[str] | None) -> dict[str, str]:
    """``["a.b=1", "c=x,y"]`` -> ``{"a.b": "1", "c": "x,y"}``."""
    out: dict[str, str] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError("--set", item, "KEY=VALUE")
        out[key.strip()] = value.strip()
    return out


def to_jsonable(obj: Any) -> Any:
    """Dataclasses, tuples and numpy scalars as plain JSON types."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if hasattr(obj, "tolist"):
        return obj.tolist()
    return obj
