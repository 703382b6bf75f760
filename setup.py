"""Build of the optional compiled step loop, ``planar_ctrl.native._core``.

Everything else is declared in pyproject.toml.  The extension is compiled
against Pinocchio's C++ headers, which the ``pin`` wheel ships under
``cmeel.prefix/include`` (Eigen from ``cmeel-eigen``); both are build
requirements, so ``pip install .`` needs only a C++17 compiler.  It uses
Pinocchio header-only (no template instantiation library), so the built
module does not depend on the ``pin`` version installed at run time.

The extension is optional: without a compiler the install still succeeds and
the simulator runs the pure-Python loop (``planar_ctrl.native.available()``
says which; ``tests/test_plants.py::test_extension_is_built`` fails unless it is built, so
CI notices).
"""

from __future__ import annotations

import os
import site
import sys
from pathlib import Path

from pybind11.setup_helpers import Pybind11Extension
from setuptools import setup


def _cmeel_include() -> list[str]:
    """Include folders of the cmeel prefix that holds Pinocchio's headers (and Eigen's)."""
    roots = [*sys.path, *site.getsitepackages(), site.getusersitepackages()]
    for root in roots:
        inc = Path(root) / "cmeel.prefix" / "include"
        if (inc / "pinocchio" / "multibody.hpp").is_file():
            dirs = [str(inc)]
            if (inc / "eigen3").is_dir():
                dirs.append(str(inc / "eigen3"))
            return dirs
    return []


_SRC = Path("src") / "planar_ctrl" / "native" / "src"
_REQUIRE = os.environ.get("PLANAR_CTRL_REQUIRE_NATIVE", "") == "1"
_INCLUDE = _cmeel_include()
if not _INCLUDE:
    if _REQUIRE:
        raise SystemExit("planar-ctrl: Pinocchio's C++ headers not found (the pin wheel's "
                         "cmeel.prefix/include) and PLANAR_CTRL_REQUIRE_NATIVE=1")
    print("planar-ctrl: Pinocchio's C++ headers not found; the compiled loop is skipped",
          file=sys.stderr)

ext_modules = [
    Pybind11Extension(
        "planar_ctrl.native._core",
        # Each kernel in a file of its own registers itself (native/src/kernel_base.hpp).
        [str(_SRC / "core.cpp"), *(str(p) for p in sorted((_SRC / "kernels").glob("*.cpp")))],
        depends=[str(p) for p in sorted(_SRC.glob("*.hpp"))],
        include_dirs=[str(_SRC), *_INCLUDE],
        define_macros=[
            # What pinocchio::pinocchio_headers asks of its users (pinocchioTargets.cmake).
            ("BOOST_MPL_LIMIT_LIST_SIZE", "30"),
            ("BOOST_MPL_LIMIT_VECTOR_SIZE", "30"),
            ("BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", None),
            ("BOOST_FUSION_INVOKE_MAX_ARITY", "12"),
            ("NDEBUG", None),
        ],
        # No contraction into FMAs: the loop mirrors the Python one operation by operation.
        extra_compile_args=["-O3", "-ffp-contract=off", "-fno-math-errno",
                            "-Wno-deprecated-declarations"],
        cxx_std=17,
        optional=not _REQUIRE,
    )
] if _INCLUDE else []

setup(ext_modules=ext_modules)
