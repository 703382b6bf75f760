"""The current state of a Meshcat scene as the shortest list of commands that rebuilds it.

A viewer that connects late (a browser tab opened after the scene was sent)
or a page exported to disk replays this log.  Per path it keeps the last
object, the properties set since, and the last transform, as meshcat's own
server does; the (single, global) animation is replayed last so that every
node it targets exists by then.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import umsgpack

__all__ = ["SceneLog", "pack"]


def pack(command: Any) -> tuple[str, str, bytes]:
    """``(type, path, msgpack bytes)`` of a meshcat command object.

    Floats go out as float32: the viewer stores every transform, vertex and
    keyframe in float32 anyway, and the page gets markedly smaller.
    """
    lowered = command.lower()
    return (str(lowered["type"]), str(lowered.get("path", "")),
            umsgpack.packb(lowered, force_float_precision="single"))


@dataclass
class _Node:
    object: bytes | None = None
    properties: list[bytes] = field(default_factory=list)
    transform: bytes | None = None


class SceneLog:
    """Ordered scene state, fed with packed commands."""

    def __init__(self) -> None:
        self._nodes: dict[tuple[str, ...], _Node] = {}
        # Replayed first: they matter for nodes the log never held (meshcat's defaults).
        self._deletes: dict[tuple[str, ...], bytes] = {}
        self._animation: bytes | None = None

    @staticmethod
    def _key(path: str) -> tuple[str, ...]:
        return tuple(p for p in path.split("/") if p)

    def apply(self, kind: str, path: str, data: bytes) -> None:
        """Record one command (unknown kinds, e.g. ``capture_image``, are not state)."""
        key = self._key(path)
        if kind == "delete":
            doomed = [k for k in self._nodes if k[:len(key)] == key]
            for k in doomed:
                del self._nodes[k]
            if not key:
                self._animation = None
            self._deletes.pop(key, None)  # keep the latest in order, once per path
            self._deletes[key] = data
            return
        if kind == "set_animation":
            self._animation = data
            return
        if kind not in ("set_object", "set_property", "set_transform"):
            return
        node = self._nodes.setdefault(key, _Node())
        if kind == "set_object":
            node.object, node.properties = data, []
        elif kind == "set_property":
            node.properties.append(data)
        else:
            node.transform = data

    def messages(self) -> list[bytes]:
        """Commands that rebuild the scene in a fresh viewer, in order."""
        out = list(self._deletes.values())
        for node in self._nodes.values():
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
        if self._animation is not None:
            out.append(self._animation)
        return out
