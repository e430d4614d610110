"""Register the Gymnasium tasks when gymnasium is imported, without importing it.

Registering needs ``gymnasium.registry``, so registering on ``import softgrip_env`` would load
gymnasium for every user of the package, those of :mod:`softgrip_env.fem` included, who need no
Gymnasium. Gymnasium 1.x has no plugin entry points either. Instead :func:`register_when_gymnasium_loads`
(called by the package root):

* registers the tasks at once when gymnasium is already imported;
* otherwise puts a finder at the front of ``sys.meta_path`` that, when ``gymnasium`` is imported,
  lets the normal finders locate it, runs its module as usual and then registers the tasks
  (:func:`softgrip_env.envs.registration.register_all`), and removes itself.

``gym.make`` needs gymnasium imported, so by the time anyone can call it the tasks are there,
whichever of ``softgrip_env`` and ``gymnasium`` was imported first. This module imports nothing
of the package, and the task modules are imported later by ``gym.make`` (entry point strings).
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import importlib.util
import sys
import types
from collections.abc import Sequence

_GYMNASIUM = "gymnasium"


_REGISTRATION = "softgrip_env.envs.registration"


def _register() -> None:
    table = sys.modules.get(_REGISTRATION)
    if table is not None and not hasattr(table, "register_all"):
        # the table itself is being imported (its ``import gymnasium`` brought us here): it
        # registers the tasks at its end
        return
    # imported here, not at the top: importing the table imports gymnasium, which is what this
    # module exists to defer
    importlib.import_module(_REGISTRATION).register_all()


class _RegisteringLoader(importlib.abc.Loader):
    """Wraps gymnasium's own loader: runs its module, then registers the tasks."""

    def __init__(self, loader: importlib.abc.Loader) -> None:
        self._loader = loader

    def __getattr__(self, name: str) -> object:
        # everything else (is_package, get_resource_reader, ...) is the wrapped loader's
        return getattr(self._loader, name)

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> types.ModuleType | None:
        return self._loader.create_module(spec)

    def exec_module(self, module: types.ModuleType) -> None:
        self._loader.exec_module(module)
        _register()


class _GymnasiumFinder(importlib.abc.MetaPathFinder):
    """Finds ``gymnasium`` through the other finders and hands back its spec with a registering loader."""

    def find_spec(
        self, fullname: str, path: Sequence[str] | None, target: types.ModuleType | None = None
    ) -> importlib.machinery.ModuleSpec | None:
        if fullname != _GYMNASIUM:
            return None
        _remove_finder()
        spec = importlib.util.find_spec(fullname)
        if spec is None or spec.loader is None:
            return spec
        spec.loader = _RegisteringLoader(spec.loader)
        return spec


def _remove_finder() -> None:
    sys.meta_path[:] = [f for f in sys.meta_path if not isinstance(f, _GymnasiumFinder)]


def register_when_gymnasium_loads() -> None:
    """Register the tasks now if gymnasium is imported, else as soon as it is (idempotent)."""
    if _GYMNASIUM in sys.modules:
        _register()
    elif not any(isinstance(f, _GymnasiumFinder) for f in sys.meta_path):
        sys.meta_path.insert(0, _GymnasiumFinder())
