"""The default fitted actuation of each finger model, for the calibration's users.

The default fitted file of a model is named by the model itself
(:attr:`softgrip_env.mjcf.finger_models.base.FingerModel.default_fitted_file`), and
:func:`softgrip_env.mjcf.actuation.default_actuation` loads it; this module gives both under the
names the calibration has always used.
"""

from __future__ import annotations

from softgrip_env.mjcf.actuation import default_actuation
from softgrip_env.mjcf.finger_models import registry

DEFAULT_FITTED_FILES: dict[str, str | None] = registry.default_fitted_files()
"""Default fitted file (in ``calibration/fitted/``) per finger model; None: physical estimate."""

__all__ = ["DEFAULT_FITTED_FILES", "default_actuation"]
