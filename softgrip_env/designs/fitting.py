"""The ``fit`` stage: the chosen finger model fitted to one design's FEM sweeps, with its stress surrogates.

The package's calibration (:func:`softgrip_env.calibration.fit.fit_actuation`) on the design's
geometry and layout, starting from the finger model's shipped fit (its moment gain held below the
gain's pole for the design's finger length). Which fields are fitted depends on the sweeps:

* with ball sweeps, the finger model's own fit fields (stiffness, gains, axis depth): the
  contact forces fix the bending stiffness;
* with free sweeps only, the two moment gains: free bending fixes only the moment relative to
  the stiffness, so the stiffness stays at the start's value and the contact forces, and with
  them the grip capacity, are those of that stiffness. The result says so (``stiffness_fitted``).

The stress surrogates are fitted on the same sweeps (:func:`~softgrip_env.calibration.command.stress_surrogates_from`).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Any

from softgrip_env.calibration.command import stress_surrogates_from
from softgrip_env.calibration.data import read_sweep
from softgrip_env.calibration.fit import FitConfig, fit_actuation
from softgrip_env.designs.design import Design
from softgrip_env.mjcf.actuation import default_actuation
from softgrip_env.mjcf.finger_models import registry

FREE_ONLY_FIT_FIELDS = ("moment_per_pressure_m3", "moment_gain_per_rad_m3")
"""Fields fitted when a design has free sweeps only (module docstring)."""

_GAIN_START_FRACTION_OF_POLE = 0.5
"""A start gain at or beyond the pole for the design's length is set to this fraction of the pole."""


def fit_design(design: Design, sweep_csvs: list[str], finger_model: str) -> dict[str, Any]:
    """Fit ``finger_model`` to the design's sweeps (CSV texts, the free sweep first).

    Returns:
        ``{"params": ActuationParams dict, "surrogates": dict or None, "contact_surrogates": bool,
        "fit_fields": [...], "stiffness_fitted": bool, "objective": float, "fit_time_s": float}``.

    Raises:
        CalibrationRefused: sweeps the calibration cannot fit honestly (too few pressures...).
    """
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        sweeps = []
        for k, text in enumerate(sweep_csvs):
            path = Path(tmp) / f"{design.content_hash}_{k}.csv"
            path.write_text(text)
            sweeps.append(read_sweep(path))
    has_ball = any(s.case == "ball" for s in sweeps)
    fields = registry.get(finger_model).fit_fields if has_ball else FREE_ONLY_FIT_FIELDS
    initial = default_actuation(finger_model)
    pole = initial.moment_gain_limit_per_rad_m3(design.finger.length_m)
    if not initial.moment_gain_per_rad_m3 < pole:
        initial = initial.replace(moment_gain_per_rad_m3=_GAIN_START_FRACTION_OF_POLE * pole)
    initial = initial.replace(source=f"design study fit of design {design.content_hash}")
    cfg = FitConfig(
        finger_model=finger_model,
        fit_fields=tuple(fields),
        gripper=design.gripper(design.spacings_m[0]),
        gravity=design.load_case == "physical",
    )
    result = fit_actuation(sweeps, initial, cfg, progress=False)
    surrogates = stress_surrogates_from(sweeps)
    return {
        "params": result.params.to_dict(),
        "surrogates": None if surrogates is None else surrogates.to_dict(),
        "contact_surrogates": has_ball and surrogates is not None,
        "fit_fields": list(fields),
        "stiffness_fitted": "bending_stiffness_n_m2" in fields,
        "objective": result.objective,
        "fit_time_s": time.perf_counter() - t0,
    }
