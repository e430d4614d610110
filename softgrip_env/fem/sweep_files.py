"""The files of an FEM pressure sweep: the sweep CSV and its JSON sidecar, written atomically.

Sweep CSV (the format agreed with the calibration code, documented in calibration/README.md),
one row per converged pressure, ascending; lengths in mm, stresses in kPa, forces in N: the
columns of :data:`softgrip_env.sweep_format.SWEEP_COLUMNS` first, then the extras of
:data:`CSV_COLUMNS` (each described in the sidecar's ``columns``). The JSON sidecar (same name,
``.json``) holds the configuration, geometry, material, mesh and dof counts, solver, timings and
the provenance record of :mod:`softgrip_env.provenance` (versions, with the numerical stack's
under ``versions``, the commit and whether the FEM's sources had uncommitted changes, the time).
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from softgrip_env import units
from softgrip_env.io_utils import atomic_write_json, atomic_write_text
from softgrip_env.provenance import SourceState, provenance, source_state
from softgrip_env.sweep_format import SWEEP_COLUMNS

if TYPE_CHECKING:
    from softgrip_env.fem.sweep_result import SweepResult

__all__ = [
    "CSV_COLUMNS",
    "FEM_DISTRIBUTIONS",
    "FEM_SOURCES",
    "FORMAT_VERSION",
    "csv_rows",
    "csv_text",
    "fem_source_state",
    "sidecar_document",
    "write_sweep_files",
]

CSV_COLUMNS = SWEEP_COLUMNS + (
    "contact_fx_n",
    "contact_fz_n",
    "avg_surface_deformation_mm",
    "contact_pressure_max_kpa",
    "min_j",
    "newton_iterations",
    "wall_s",
    "min_rib_gap_mm",
    "finger_vm_p99_kpa",
    "finger_vm_node_mean_kpa",
    "self_contact_overlap_max_mm",
    "self_contact_pressure_max_kpa",
    "self_contact_force_n",
    "ball_rise_mm",
    "ball_avg_displacement_mm",
    "ball_plate_force_n",
    "plate_contact_force_n",
)
"""Sweep CSV header: the agreed columns first, extras after."""

FORMAT_VERSION = "softgrip-fem-sweep/2"
"""Identifier of the CSV + JSON format, stored in the sidecar. ``/2``: the sidecar's provenance is
the package's one record (:mod:`softgrip_env.provenance`) at its top level, where ``/1`` had
``versions`` (Python and this package among the libraries), ``git`` and ``created_utc``; the CSV
is the same. :func:`~softgrip_env.provenance.read_provenance` reads both."""


def csv_rows(result: SweepResult) -> list[dict]:
    """The CSV rows of ``result`` as dictionaries (edge units: mm, kPa, N)."""
    rows = []
    config = result.config
    spacing = "" if config.radial_spacing_m is None else config.radial_spacing_m / units.MM
    for st in result.steps:
        o = st.outputs
        tip = o.tip_displacement_m / units.MM
        rows.append(
            {
                "case": config.case,
                "spacing_mm": spacing,
                "pressure_kpa": o.pressure_pa / units.KPA,
                "tip_dx_mm": tip[0],
                "tip_dy_mm": tip[1],
                "tip_dz_mm": tip[2],
                "avg_total_deformation_mm": o.avg_total_deformation_m / units.MM,
                "max_total_deformation_mm": o.max_total_deformation_m / units.MM,
                "finger_vm_avg_kpa": o.vm_avg_pa / units.KPA,
                "finger_vm_max_kpa": o.vm_max_pa / units.KPA,
                "contact_force_n": float(np.linalg.norm(o.contact_force_n)),
                "ball_stress_avg_kpa": o.ball_stress_avg_pa / units.KPA,
                "ball_stress_max_kpa": o.ball_stress_max_pa / units.KPA,
                "in_contact": int(o.in_contact),
                "contact_fx_n": o.contact_force_n[0],
                "contact_fz_n": o.contact_force_n[2],
                "avg_surface_deformation_mm": o.avg_surface_deformation_m / units.MM,
                "contact_pressure_max_kpa": o.contact_pressure_max_pa / units.KPA,
                "min_j": o.min_j,
                "newton_iterations": st.newton_iterations,
                "wall_s": st.wall_s,
                "min_rib_gap_mm": o.min_rib_gap_m / units.MM,
                "finger_vm_p99_kpa": o.vm_p99_pa / units.KPA,
                "finger_vm_node_mean_kpa": o.vm_node_mean_pa / units.KPA,
                "self_contact_overlap_max_mm": o.self_contact_overlap_max_m / units.MM,
                "self_contact_pressure_max_kpa": o.self_contact_pressure_max_pa / units.KPA,
                "self_contact_force_n": o.self_contact_force_n,
                "ball_rise_mm": o.ball_rise_m / units.MM,
                "ball_avg_displacement_mm": abs(o.ball_rise_m) / units.MM,
                "ball_plate_force_n": o.ball_plate_force_n,
                "plate_contact_force_n": o.plate_contact_force_n,
            }
        )
    return rows


def csv_text(result: SweepResult) -> str:
    """The sweep CSV of ``result`` as text."""
    out = [",".join(CSV_COLUMNS)]
    for row in csv_rows(result):
        cells = []
        for col in CSV_COLUMNS:
            v = row[col]
            if isinstance(v, str):
                cells.append(v)
            elif col in ("in_contact", "newton_iterations"):
                cells.append(str(int(v)))
            elif col == "wall_s":
                cells.append(f"{v:.3f}")
            else:
                cells.append(_fmt(v))
        out.append(",".join(cells))
    return "\n".join(out) + "\n"


def sidecar_document(result: SweepResult) -> dict:
    """The JSON sidecar of ``result`` (relative paths only)."""
    config = result.config
    return {
        "format": FORMAT_VERSION,
        "description": "FEM pressure sweep of one ribbed pneumatic finger (half model, full-model outputs)",
        "config": config.to_dict(),
        "fingerprint": config.fingerprint(),
        "material_derived": {
            "initial_shear_modulus_pa": config.material.initial_shear_modulus_pa,
            "initial_bulk_modulus_pa": config.material.initial_bulk_modulus_pa,
            "initial_youngs_modulus_pa": config.material.initial_youngs_modulus_pa,
            "initial_poisson_ratio": config.material.initial_poisson_ratio,
        },
        "mesh": result.mesh_info,
        "solver": {"linear": result.solver_backend, "newton": dataclasses.asdict(config.newton)},
        "timings": {
            "setup_s": result.setup_s,
            "total_s": result.total_s,
            "assembly_s": result.assembly_s,
            "linear_solve_s": result.linear_solve_s,
            "resumed_from_pa": result.resumed_from_pa,
            "steps": [
                {
                    "pressure_pa": st.outputs.pressure_pa,
                    "wall_s": st.wall_s,
                    "newton_iterations": st.newton_iterations,
                    "increments": st.increments,
                    "residual_ratios": st.residual_ratios,
                }
                for st in result.steps
            ],
        },
        **provenance(
            source=fem_source_state() if result.source is None else result.source, distributions=FEM_DISTRIBUTIONS
        ),
        "columns": {c: _COLUMN_DOC[c] for c in CSV_COLUMNS},
    }


def write_sweep_files(result: SweepResult, csv_path: str | os.PathLike) -> tuple[Path, Path]:
    """Write the CSV of ``result`` and its JSON sidecar atomically (sidecar first, then the CSV).

    Returns:
        ``(csv_path, json_path)``.
    """
    csv_path = Path(csv_path)
    json_path = csv_path.with_suffix(".json")
    atomic_write_json(json_path, sidecar_document(result))
    atomic_write_text(csv_path, csv_text(result))
    return csv_path, json_path


_COLUMN_DOC = {
    "case": "free (no ball), ball (static ball, bonded to the plate) or free_ball (lifting case, ball unbonded)",
    "spacing_mm": "radial spacing RS (mm), empty for free bending",
    "pressure_kpa": "chamber gauge pressure (kPa)",
    "tip_dx_mm": "tip material point displacement, finger frame x (towards the gripper axis) (mm)",
    "tip_dy_mm": "tip displacement, finger frame y (mm); zero by symmetry",
    "tip_dz_mm": "tip displacement, finger frame z (up) (mm)",
    "avg_total_deformation_mm": "mean |u| over all nodes of the full finger (mm)",
    "max_total_deformation_mm": "max |u| over all nodes (mm)",
    "finger_vm_avg_kpa": "volume average of the von Mises stress over the integration points (kPa)",
    "finger_vm_max_kpa": "max of the node-averaged von Mises stress (Gauss points extrapolated, element-averaged; "
    "Ansys style) (kPa)",
    "contact_force_n": "magnitude of the finger-ball contact force on one full finger (N)",
    "ball_stress_avg_kpa": "3 fingers' normal load spread over the ball surface (kPa)",
    "ball_stress_max_kpa": "0.62 x peak contact pressure, Hertz estimate of the ball's peak von Mises (kPa)",
    "in_contact": "1 when the finger touches the ball",
    "contact_fx_n": "contact force on the finger, finger frame x (N)",
    "contact_fz_n": "contact force on the finger, finger frame z (N)",
    "avg_surface_deformation_mm": "mean |u| over the outer-skin nodes (mm)",
    "contact_pressure_max_kpa": "peak contact pressure (kPa)",
    "min_j": "smallest det F over the Gauss points",
    "newton_iterations": "Newton iterations from the previous pressure",
    "wall_s": "wall time of the step (s)",
    "min_rib_gap_mm": "smallest signed gap between facing rib walls at paired nodes (mm); negative = the walls "
    "overlap (without self-contact) or press into each other by the penalty overlap (with it)",
    "finger_vm_p99_kpa": "99th percentile by volume of the integration-point von Mises stress (kPa)",
    "finger_vm_node_mean_kpa": "mean of the node-averaged von Mises stress over all nodes (kPa)",
    "self_contact_overlap_max_mm": "largest remaining overlap of the facing rib walls (penalty) (mm)",
    "self_contact_pressure_max_kpa": "largest contact pressure between facing rib walls (kPa)",
    "self_contact_force_n": "normal load between facing rib walls, summed over the gaps, one full finger (N)",
    "ball_rise_mm": "vertical displacement of the free ball's centre, up positive (mm); 0 for a bonded ball",
    "ball_avg_displacement_mm": "mean displacement of the ball's material points (mm): its rise, for the rigid ball",
    "ball_plate_force_n": "force of the base plate on the free ball, whole gripper (N)",
    "plate_contact_force_n": "vertical force of the base plate on one full finger (N)",
}


def _fmt(v: float) -> str:
    v = float(v)
    if v == 0.0:
        return "0"
    return f"{v:.7g}"


FEM_DISTRIBUTIONS = ("numpy", "scipy", "scikit-fem", "meshio", "pypardiso", "mkl")
"""The numerical stack whose versions a sweep's sidecar records (under ``versions``)."""

FEM_SOURCES = ("softgrip_env/fem", "softgrip_env/materials.py", "softgrip_env/geometry", "softgrip_env/units.py")
"""The source paths that determine a sweep's numbers (checked for uncommitted changes)."""


_SOURCE: SourceState | None = None


def fem_source_state() -> SourceState:
    """The source tree at this process's first sweep (:func:`~softgrip_env.provenance.source_state`
    of :data:`FEM_SOURCES`), close to when the FEM code was imported: the code that runs, even if
    the source tree changes while a long series of sweeps goes on."""
    global _SOURCE
    if _SOURCE is None:
        _SOURCE = source_state(FEM_SOURCES)
    return _SOURCE
