"""Helpers shared by sub-commands: typed argparse values, progress, JSON output."""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Callable
from typing import Any

__all__ = ["Progress", "bounded_float", "finite_float", "nonneg_float", "nonneg_int", "port_number",
           "positive_float", "positive_int", "print_json"]


def _number(text: str, ok: Callable[[float], bool], what: str) -> float:
    try:
        value = float(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number ({what})") from err
    if not (math.isfinite(value) and ok(value)):
        raise argparse.ArgumentTypeError(f"{text!r} must be {what}")
    return value


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    return _number(text, lambda v: v > 0, "a finite number > 0")


def nonneg_float(text: str) -> float:
    """argparse type: a finite number >= 0."""
    return _number(text, lambda v: v >= 0, "a finite number >= 0")


def bounded_float(lo: float, hi: float, unit: str = "") -> Callable[[str], float]:
    """argparse type: a number in [lo, hi] (``unit`` shown after the bounds)."""
    what = f"a number in {lo:g}..{hi:g}{' ' + unit if unit else ''}"

    def parse(text: str) -> float:
        return _number(text, lambda v: lo <= v <= hi, what)

    parse.__name__ = "number"  # argparse names the type in its messages
    return parse


def finite_float(text: str) -> float:
    """argparse type: any finite number."""
    return _number(text, lambda v: True, "finite")


def _integer(text: str, lo: int, hi: int | None, what: str) -> int:
    try:
        value = int(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(f"{text!r} is not {what}") from err
    if value < lo or (hi is not None and value > hi):
        bound = f">= {lo}" if hi is None else f"in {lo}..{hi}"
        raise argparse.ArgumentTypeError(f"{text!r} must be {what} {bound}")
    return value


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    return _integer(text, 1, None, "an integer")


def nonneg_int(text: str) -> int:
    """argparse type: an integer >= 0."""
    return _integer(text, 0, None, "an integer")


def port_number(text: str) -> int:
    """argparse type: a TCP port, 0 (any free port) to 65535."""
    return _integer(text, 0, 65535, "a port number")


class Progress:
    """A one-line progress indication on stderr, shown only once a run passes ``after`` s."""

    def __init__(self, label: str, *, quiet: bool = False, after: float = 1.0) -> None:
        self.label = label
        self.quiet = quiet or not sys.stderr
        self.after = after
        self.start = time.perf_counter()
        self.shown = False
        self._last = 0.0

    def __call__(self, done: int, total: int) -> None:
        if self.quiet:
            return
        now = time.perf_counter()
        if now - self.start < self.after or now - self._last < 0.25:
            return
        self._last = now
        self.shown = True
        pct = 100.0 * done / max(total, 1)
        print(f"\r{self.label}: {pct:5.1f}% ({done}/{total})", end="", file=sys.stderr,
              flush=True)

    def close(self) -> None:
        """End the line if anything was shown."""
        if self.shown:
            print(f"\r{self.label}: done{' ' * 24}", file=sys.stderr, flush=True)


def print_json(obj: Any) -> None:
    """Print ``obj`` as JSON (NaN as null) on stdout."""
    print(json.dumps(_clean(obj), indent=2))


def _clean(obj: Any) -> Any:
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    return obj
