"""The shape of the package's code: short functions, modules that read in one sitting."""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "src" / "planar_ctrl"

#: A function or method this long (def line to last line) has more than one job.
MAX_FUNCTION_LINES = 60
#: Most lines in one module.
MAX_MODULE_LINES = 400

#: Functions allowed to be longer, each with the reason; none may be added lightly.
LONG_FUNCTIONS: dict[str, str] = {}
#: Modules allowed to be longer, each with the reason.
LONG_MODULES: dict[str, str] = {}


def _module_name(path: Path) -> str:
    parts = ["planar_ctrl", *path.relative_to(PKG).with_suffix("").parts]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in sorted(PKG.rglob("*.py"))}


def _functions(node: ast.AST, prefix: str) -> Iterator[tuple[str, int]]:
    """Qualified name and length of every function under ``node``, nested ones too."""
    for child in ast.iter_child_nodes(node):
        if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef):
            name = f"{prefix}.{child.name}"
            yield name, (child.end_lineno or child.lineno) - child.lineno + 1
            yield from _functions(child, name)
        elif isinstance(child, ast.ClassDef):
            yield from _functions(child, f"{prefix}.{child.name}")
        else:
            yield from _functions(child, prefix)


def _function_lengths() -> dict[str, int]:
    return {name: length for module, path in MODULES.items()
            for name, length in _functions(ast.parse(path.read_text()), module)}


def test_functions_are_shorter_than_60_lines() -> None:
    """No function or method is 60 lines or longer, outside the named allow-list."""
    lengths = _function_lengths()
    long = {name: n for name, n in lengths.items()
            if n >= MAX_FUNCTION_LINES and name not in LONG_FUNCTIONS}
    for name, n in sorted(long.items(), key=lambda item: -item[1]):
        print(f"{name}: {n} lines")
    assert not long, f"functions of {MAX_FUNCTION_LINES}+ lines: {sorted(long)}"
    # An entry outlives its reason once the function is short (or gone): remove it then.
    stale = sorted(n for n in LONG_FUNCTIONS if lengths.get(n, 0) < MAX_FUNCTION_LINES)
    assert not stale, f"allow-listed but no longer long, remove from LONG_FUNCTIONS: {stale}"


def test_modules_are_at_most_400_lines() -> None:
    """Every module is at most 400 lines, outside the named allow-list."""
    sizes = {name: len(path.read_text().splitlines()) for name, path in MODULES.items()}
    long = {name: n for name, n in sizes.items()
            if n > MAX_MODULE_LINES and name not in LONG_MODULES}
    for name, n in sorted(long.items(), key=lambda item: -item[1]):
        print(f"{name}: {n} lines")
    assert not long, f"modules over {MAX_MODULE_LINES} lines: {sorted(long)}"
    stale = sorted(n for n in LONG_MODULES if sizes.get(n, 0) <= MAX_MODULE_LINES)
    assert not stale, f"allow-listed but no longer long, remove from LONG_MODULES: {stale}"
