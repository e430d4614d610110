"""The study's results table (one row per design x spacing x object x pressure), its CSV, manifest and Pareto front.

Columns (edge units, as the other tables of the package):

========================  ===============================================================
design, design_hash       the design's name and content hash
finger_model              the fitted fast finger model
spacing_mm                radial spacing RS (mm)
object                    ``sphere 50 mm``, ``cylinder 40x60 mm``, ``box 35x35x50 mm``
pressure_kpa              chamber pressure (kPa)
applicable                1, or 0 where the object is wider than the spacing (the rest empty)
contact_onset_kpa         first pressure touching the object (kPa), empty for none
capacity_kg               largest mass lifted at this pressure (kg), 0 for none
capacity_censored         1 where the bisection's upper end was lifted (the capacity is more)
grip_force_n              largest net finger contact force before the lift (N)
finger_vm_max_kpa         peak finger von Mises stress from the surrogates (kPa), empty for none
object_stress_max_kpa     peak object contact stress from the surrogates (kPa), empty for none
stiffness_fitted          1 when ball sweeps fixed the bending stiffness, 0 for free sweeps only
fit_objective             the fit's final objective (dimensionless; 1 per residual at tolerance)
stress_source             where the stresses come from
========================  ===============================================================

Reals are written with Python's shortest round-trip form (``repr``), so a table read back is the
same numbers.
"""

from __future__ import annotations

import csv
import io
import platform
from pathlib import Path
from typing import TYPE_CHECKING, Any

from softgrip_env import units
from softgrip_env._version import __version__
from softgrip_env.io_utils import atomic_write_json, atomic_write_text

if TYPE_CHECKING:
    from softgrip_env.designs.design import Design
    from softgrip_env.designs.evaluate import ObjectShape
    from softgrip_env.designs.study import StudyConfig, StudyResult

COLUMNS = (
    "design",
    "design_hash",
    "finger_model",
    "spacing_mm",
    "object",
    "pressure_kpa",
    "applicable",
    "contact_onset_kpa",
    "capacity_kg",
    "capacity_censored",
    "grip_force_n",
    "finger_vm_max_kpa",
    "object_stress_max_kpa",
    "stiffness_fitted",
    "fit_objective",
    "stress_source",
)


def _scaled(v: float | None, unit: float) -> float | None:
    return None if v is None else v / unit


def study_rows(
    cases: list[tuple[Design, float, ObjectShape, dict[str, Any], dict[str, Any]]], *, finger_model: str
) -> list[dict[str, Any]]:
    """Rows from ``(design, spacing_m, object, fit result, evaluate result)`` per case, in that order."""
    rows = []
    for design, spacing_m, obj, fit, ev in cases:
        base = {
            "design": design.name,
            "design_hash": design.content_hash,
            "finger_model": finger_model,
            "spacing_mm": spacing_m / units.MM,
            "object": obj.label,
        }
        for k, p in enumerate(ev["pressures_pa"]):
            row: dict[str, Any] = {**base, "pressure_kpa": p / units.KPA, "applicable": int(ev["applicable"])}
            if ev["applicable"]:
                row.update(
                    {
                        "contact_onset_kpa": _scaled(ev["onset_pa"], units.KPA),
                        "capacity_kg": ev["capacity_kg"][k],
                        "capacity_censored": int(ev["capacity_censored"][k]),
                        "grip_force_n": ev["grip_force_n"][k],
                        "finger_vm_max_kpa": _scaled(ev["finger_vm_max_pa"][k], units.KPA),
                        "object_stress_max_kpa": _scaled(ev["object_stress_max_pa"][k], units.KPA),
                    }
                )
            row["stiffness_fitted"] = int(fit["stiffness_fitted"])
            row["fit_objective"] = fit["objective"]
            row["stress_source"] = ev["stress_source"]
            rows.append({c: row.get(c) for c in COLUMNS})
    return rows


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    return str(v)


def table_text(rows: list[dict[str, Any]]) -> str:
    """The CSV text of ``rows``."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for row in rows:
        w.writerow([_cell(row[c]) for c in COLUMNS])
    return buf.getvalue()


def write_table(path: Path, rows: list[dict[str, Any]]) -> Path:
    """Write the CSV atomically."""
    return atomic_write_text(path, table_text(rows))


def pareto_front(points: list[tuple[float, float]]) -> list[int]:
    """Indices of the points no other point beats: higher capacity (first) at no more stress (second).

    Ties count as not beaten; the result is sorted by stress.
    """
    front = []
    for i, (c, s) in enumerate(points):
        beaten = any((c2 >= c and s2 <= s) and (c2 > c or s2 < s) for j, (c2, s2) in enumerate(points) if j != i)
        if not beaten:
            front.append(i)
    return sorted(front, key=lambda i: (points[i][1], -points[i][0]))


def write_manifest(path: Path, result: StudyResult, config: StudyConfig) -> Path:
    """The study's configuration, engine, per-stage costs and versions (JSON)."""
    doc = {
        "format": "softgrip-design-study/1",
        "package_version": __version__,
        "python_version": platform.python_version(),
        "designs": [{"name": d.name, "hash": d.content_hash, "design": d.to_file_dict()} for d in config.designs],
        "objects": [o.label for o in config.objects],
        "finger_model": config.finger_model,
        "fem_pressures_kpa": [p / units.KPA for p in config.fem_pressures_pa],
        "ball_sweeps": config.ball_sweeps,
        "evaluation": config.evaluation.to_dict(),
        "pickup_run": config.evaluation.schedule_phases,
        "engine": result.engine,
        "stages": result.stages,
        "wall_s": result.wall_s,
        "columns": list(COLUMNS),
    }
    return atomic_write_json(path, doc)
