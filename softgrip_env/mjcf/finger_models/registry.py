"""The finger-model registry: the one table of finger models, by name.

A finger model is one module in this package that defines ``MODEL``, an instance of
:class:`~softgrip_env.mjcf.finger_models.base.FingerModel`, plus one entry in ``_MODULES`` below.
Everything else (the builder, the model queries, the fit, the tasks, the CLI choices) asks this
registry; no other module compares model names.

The table holds module names and :func:`get` imports a model's module on first use. That is a
plugin table, not a hidden import: it lets :class:`~softgrip_env.mjcf.actuation.ActuationParams`
check a model name (it is the first thing every model module imports) without importing the
models, so the graph stays acyclic.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from softgrip_env.mjcf.finger_models.base import FingerModel

_MODULES: dict[str, str] = {
    "chain": "softgrip_env.mjcf.finger_models.chain",
    "rod": "softgrip_env.mjcf.finger_models.rod",
    "flex": "softgrip_env.mjcf.finger_models.flex",
}
"""Model name -> module defining ``MODEL``. The first entry is the default model."""

DEFAULT_FINGER_MODEL: str = next(iter(_MODULES))
"""The finger model used when none is named."""

_LOADED: dict[str, FingerModel] = {}


def names() -> tuple[str, ...]:
    """Names of the registered finger models, the default first."""
    return tuple(_MODULES)


def check_name(finger_model: object, label: str = "finger_model") -> str:
    """Return ``finger_model`` if it names a registered model, else raise ``ValueError`` naming ``label``."""
    if not isinstance(finger_model, str) or finger_model not in _MODULES:
        raise ValueError(f"{label}={finger_model!r} is invalid: valid values are {names()}")
    return finger_model


def get(finger_model: str) -> FingerModel:
    """The registered model called ``finger_model``.

    Raises:
        ValueError: no model has that name (the message lists the valid ones).
    """
    name = check_name(finger_model)
    if name not in _LOADED:
        model = importlib.import_module(_MODULES[name]).MODEL
        if model.name != name:
            raise RuntimeError(f"{_MODULES[name]}.MODEL is called {model.name!r}, registered as {name!r}")
        _LOADED[name] = model
    return _LOADED[name]


def default_fitted_files() -> dict[str, str | None]:
    """Default fitted actuation file (in ``calibration/fitted/``) of each model; None: physical estimate."""
    return {name: get(name).default_fitted_file for name in names()}
