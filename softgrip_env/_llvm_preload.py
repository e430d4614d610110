"""Load triton's LLVM before Mesa's, so that torch and OpenGL rendering can share one process.

Why
---
Mesa's software renderers (llvmpipe, used by OSMesa and by EGL/GLX without a GPU) link the
system's ``libLLVM-<N>.so``, and the GL libraries are loaded with ``RTLD_GLOBAL``: PyOpenGL
opens ``libOSMesa`` that way when ``import mujoco`` runs under ``MUJOCO_GL=osmesa``, and Mesa's
loader opens its driver that way when the first EGL or GLX context is made. glibc then puts
``libLLVM-<N>.so`` and its exported C++ symbols in the process's global scope.

triton (a dependency of torch, loaded when ``torch._dynamo`` is imported, which
stable-baselines3 does when it builds its optimizer) ships ``libtriton.so`` with its own,
newer LLVM linked in and exported. A shared object's symbols are looked up in the global
scope before its own, so a ``libtriton.so`` loaded *after* Mesa binds about 12,000 of its LLVM
symbols to Mesa's LLVM 15 (``LD_DEBUG=bindings``), and its static initialisers then work on
another LLVM version's data structures: ``MUJOCO_GL=osmesa python -c "import mujoco; import
torch._dynamo"`` dies with SIGSEGV in ``llvm::DenseMap::grow`` called from
``_GLOBAL__sub_I_PassBuilder.cpp`` in ``libtriton.so`` (gdb).

Loaded *before* Mesa, ``libtriton.so`` binds to its own LLVM (Python opens extension modules
with ``RTLD_NOW``, so every symbol is bound at once), and Mesa's LLVM, loaded later, binds to
itself (``libtriton.so`` is not in the global scope). So :func:`preload_triton` opens
``libtriton.so`` (``RTLD_NOW | RTLD_LOCAL``, as Python's import does; the later ``import``
finds the same object and only runs its module init) before any GL library is loaded. It costs
about 0.1 s and 75 MB of resident memory, so it runs only where triton is installed and a GL
backend is about to load: when ``mujoco`` is imported under ``MUJOCO_GL=osmesa`` (a
``sys.meta_path`` hook installed by the package root, :func:`preload_before_mujoco_import`),
and before the first renderer is made (:mod:`softgrip_env.render`).

Where Mesa's LLVM is already in the process (``mujoco`` was imported under OSMesa before
``softgrip_env``, or something rendered earlier) and triton is not, nothing can be fixed any
more; :func:`preload_triton` then warns once with the remedy (import ``softgrip_env`` or torch
first).

This module imports nothing of the package and nothing heavy.
"""

from __future__ import annotations

import ctypes
import importlib.abc
import importlib.machinery
import importlib.util
import os
import sys
import types
import warnings
from collections.abc import Sequence
from pathlib import Path

_RENDERING_OFF = frozenset({"disable", "disabled", "off", "false", "0"})
"""``MUJOCO_GL`` values with which mujoco loads no GL library (mujoco's own list)."""

_MUJOCO = "mujoco"

_state: dict[str, str] = {}


def _mujoco_gl() -> str:
    return os.environ.get("MUJOCO_GL", "").lower().strip()


def _mapped(fragment: str) -> bool:
    """Whether a file whose path contains ``fragment`` is mapped into this process (Linux)."""
    try:
        with open("/proc/self/maps", encoding="utf-8", errors="replace") as maps:
            return any(fragment in line for line in maps)
    except OSError:
        return False


def _triton_library() -> Path | None:
    """``triton/_C/libtriton.so`` of the installed triton, found without importing triton."""
    try:
        spec = importlib.util.find_spec("triton")
    except (ImportError, ValueError):
        return None
    if spec is None or not spec.submodule_search_locations:
        return None
    for location in spec.submodule_search_locations:
        lib = Path(location) / "_C" / "libtriton.so"
        if lib.is_file():
            return lib
    return None


def preload_triton() -> str:
    """Open triton's ``libtriton.so`` before Mesa's LLVM is loaded (module docstring); idempotent.

    Returns:
        What happened: ``"loaded"``, ``"already loaded"``, ``"not installed"``, ``"not linux"``,
        ``"too late"`` (Mesa's LLVM was already mapped; a warning says what to do) or
        ``"failed: <reason>"`` (the library could not be opened; a warning says why).
    """
    if "result" in _state:
        return _state["result"]
    if not sys.platform.startswith("linux"):
        return _remember("not linux")
    lib = _triton_library()
    if lib is None:
        return _remember("not installed")
    if _mapped(str(lib)):
        return _remember("already loaded")
    if _mapped("libLLVM"):
        warnings.warn(
            "Mesa's LLVM (loaded by OpenGL rendering) is already in this process and triton is not: importing "
            "torch._dynamo (stable-baselines3 does) will crash with SIGSEGV. Import softgrip_env, or torch, before "
            "mujoco and before anything renders.",
            RuntimeWarning,
            stacklevel=3,
        )
        return _remember("too late")
    try:
        ctypes.CDLL(str(lib), mode=os.RTLD_NOW | os.RTLD_LOCAL)
    except OSError as exc:
        warnings.warn(f"could not open {lib.name} ahead of the GL libraries: {exc}", RuntimeWarning, stacklevel=3)
        return _remember(f"failed: {exc}")
    return _remember("loaded")


def _remember(result: str) -> str:
    if result not in ("not installed",):  # triton may still be installed later in the process; recheck then
        _state["result"] = result
    return result


def preload_for_rendering() -> None:
    """Before the first GL context (EGL and GLX load Mesa's driver, and its LLVM, there)."""
    if _mujoco_gl() not in _RENDERING_OFF:
        preload_triton()


class _PreloadingFinder(importlib.abc.MetaPathFinder):
    """On the first ``import mujoco``: preload triton if ``MUJOCO_GL`` is then ``osmesa``, then step aside."""

    def find_spec(
        self, fullname: str, path: Sequence[str] | None, target: types.ModuleType | None = None
    ) -> importlib.machinery.ModuleSpec | None:
        if fullname != _MUJOCO:
            return None
        sys.meta_path[:] = [f for f in sys.meta_path if not isinstance(f, _PreloadingFinder)]
        if _mujoco_gl() == "osmesa":  # mujoco's import loads libOSMesa, and with it Mesa's LLVM
            preload_triton()
        return None  # the normal finders import mujoco


def preload_before_mujoco_import() -> None:
    """Arrange :func:`preload_triton` for the moment mujoco is imported under OSMesa (idempotent).

    If mujoco is already imported, check at once (a warning if it is too late).
    """
    if _MUJOCO in sys.modules:
        if _mujoco_gl() == "osmesa":
            preload_triton()
    elif not any(isinstance(f, _PreloadingFinder) for f in sys.meta_path):
        sys.meta_path.insert(0, _PreloadingFinder())
