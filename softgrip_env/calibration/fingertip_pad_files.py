"""The fitted fingertip-pad files: their JSON document, names, shipped set, loading and writing.

A fitted pad file (``calibration/fitted/fingertip_pad_<p>kpa.json``) is written once, by
:func:`write_fitted_pad` from a :class:`~softgrip_env.calibration.fingertip_pad_fit.PadFitResult`,
and never replaced; :func:`load_fitted_pad` reads a shipped one.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from softgrip_env import paths, units
from softgrip_env.analytical.fluid_finger import ForceBalance, solve_initial_state
from softgrip_env.calibration.fingertip_pad_fit import PadFitResult
from softgrip_env.io_utils import atomic_write_json
from softgrip_env.mjcf.fingertip_pad import FILE_FORMAT, FingertipPad, load_fingertip_pad
from softgrip_env.provenance import provenance

SHIPPED_INITIAL_PRESSURES_PA = (0.0, 5.0 * units.KPA, 10.0 * units.KPA, 20.0 * units.KPA)
"""Initial pressures of the shipped fitted pads: the paper's 0, 0.005, 0.01 and 0.02 N/mm^2 (Pa)."""


def fitted_document(result: PadFitResult) -> dict[str, Any]:
    """The fitted pad JSON document (SI values, unit-suffixed keys)."""
    cfg = result.config
    initial = solve_initial_state(cfg.finger(), cfg.initial_pressure_pa)
    rel = result.error_m / result.analytic_m
    return {
        "format": FILE_FORMAT,
        **provenance(),
        "fit_duration_s": result.fit_duration_s,
        "pad": result.pad.to_dict(),
        "analytic_model": {
            "model": "Subramaniam & Marappan 2014, softgrip_env.analytical.fluid_finger",
            "force_balance": ForceBalance.PAPER.value,
            "radius_m": cfg.radius_m,
            "wall_thickness_m": cfg.wall_thickness_m,
            "length_m": cfg.length_m,
            "young_modulus_pa": cfg.young_modulus_pa,
            "initial_pressure_pa": cfg.initial_pressure_pa,
            "initial_state": {
                "phi_rad": initial.phi_rad,
                "radius_m": initial.radius_m,
                "centre_shift_m": initial.centre_shift_m,
                "depth_m": initial.depth_m,
                "quarter_area_m2": initial.quarter_area_m2,
                "wall_thickness_m": initial.wall_thickness_m,
            },
        },
        "load_range_n": [0.0, cfg.max_load_n],
        "loads": "max_load_n * (k / n_loads)^2, k = 1..n_loads",
        "n_loads": cfg.n_loads,
        "rig": result.rig,
        "fit": result.fit,
        "error": result.error_summary(),
        "table": [
            {
                "load_n": float(f),
                "analytic_deflection_m": float(a),
                "mujoco_deflection_m": float(m),
                "error_m": float(m - a),
                "relative_error": float(r),
            }
            for f, a, m, r in zip(result.loads_n, result.analytic_m, result.mujoco_m, rel, strict=True)
        ],
    }


def fitted_pad_name(initial_pressure_pa: float) -> str:
    """File name of the fitted pad at an initial pressure: ``fingertip_pad_<p>kpa.json``."""
    return f"fingertip_pad_{initial_pressure_pa / units.KPA:g}kpa.json"


def fitted_pad_path(initial_pressure_pa: float) -> Path:
    """Path of the shipped fitted pad at an initial pressure (Pa), in ``calibration/fitted/``."""
    return paths.fitted_dir() / fitted_pad_name(initial_pressure_pa)


def load_fitted_pad(initial_pressure_pa: float = 10.0 * units.KPA) -> FingertipPad:
    """The shipped fitted pad at an initial pressure (Pa); see :data:`SHIPPED_INITIAL_PRESSURES_PA`.

    Raises:
        ValueError: no fitted file for that pressure, or the file is invalid.
    """
    path = fitted_pad_path(initial_pressure_pa)
    if not path.is_file():
        shipped = [p / units.KPA for p in SHIPPED_INITIAL_PRESSURES_PA]
        raise ValueError(
            f"initial_pressure_pa={initial_pressure_pa!r} has no fitted pad ({path.name}); shipped: {shipped} kPa"
        )
    return load_fingertip_pad(path)


def write_fitted_pad(result: PadFitResult, path: str | Path) -> Path:
    """Write the fitted pad document atomically; an existing file is never replaced.

    Raises:
        FileExistsError: ``path`` exists.
    """
    path = Path(path)
    if path.exists():
        raise FileExistsError(f"{path} exists; fitted files never change, write the new fit to a new file")
    named = dataclasses.replace(result, pad=dataclasses.replace(result.pad, source=f"fitted: {path.name}"))
    return atomic_write_json(path, fitted_document(named))
