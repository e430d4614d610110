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

With ``free_ball_sweeps`` the study also writes ``design_free_ball.csv``, the FEM's lifting case (the
50 mm ball resting unbonded on the base plate, the paper's case), one row per design x spacing x FEM
pressure:

==========================  =============================================================
design, design_hash         the design's name and content hash
spacing_mm, pressure_kpa    radial spacing RS (mm), chamber pressure (kPa)
load_case                   the FEM load case (``paper``: no gravity, no base plate)
in_contact                  1 where a finger touches the ball
contact_force_n             net finger contact force on the ball (N)
ball_rise_mm                the ball centre's rise from where it rests (mm)
ball_avg_displacement_mm    the ball's average total displacement, as the paper defines it (mm)
ball_plate_force_n          force of the plate's support on the ball (N)
lifted                      1 where the ball has left the plate (no support force, risen)
finger_vm_max_kpa           the FEM's peak finger von Mises stress (kPa)
==========================  =============================================================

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


FREE_BALL_COLUMNS = (
    "design",
    "design_hash",
    "spacing_mm",
    "pressure_kpa",
    "load_case",
    "in_contact",
    "contact_force_n",
    "ball_rise_mm",
    "ball_avg_displacement_mm",
    "ball_plate_force_n",
    "lifted",
    "finger_vm_max_kpa",
)
"""Columns of the free-ball table (``design_free_ball.csv``)."""

LIFTED_RISE_MM = 1e-3
"""The ball counts as lifted when the plate carries nothing and its centre has risen more than this
(mm, 1 um: far below any rise that matters, far above the solver's tolerance on a resting ball)."""


def free_ball_rows(cases: list[tuple[Design, float, str]]) -> list[dict[str, Any]]:
    """Rows of the free-ball table from ``(design, spacing_m, free-ball sweep CSV text)`` per case, in that
    order, one per FEM pressure of the sweep (the sweep CSV's columns, :mod:`softgrip_env.sweep_format`)."""
    rows = []
    for design, spacing_m, text in cases:
        for rec in csv.DictReader(io.StringIO(text)):
            rise_mm = float(rec["ball_rise_mm"])
            plate_n = float(rec["ball_plate_force_n"])
            rows.append(
                {
                    "design": design.name,
                    "design_hash": design.content_hash,
                    "spacing_mm": spacing_m / units.MM,
                    "pressure_kpa": float(rec["pressure_kpa"]),
                    "load_case": design.load_case,
                    "in_contact": int(float(rec["in_contact"])),
                    "contact_force_n": float(rec["contact_force_n"]),
                    "ball_rise_mm": rise_mm,
                    "ball_avg_displacement_mm": float(rec["ball_avg_displacement_mm"]),
                    "ball_plate_force_n": plate_n,
                    "lifted": int(plate_n == 0.0 and rise_mm > LIFTED_RISE_MM),
                    "finger_vm_max_kpa": float(rec["finger_vm_max_kpa"]),
                }
            )
    return rows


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


def table_text(rows: list[dict[str, Any]], columns: tuple[str, ...] = COLUMNS) -> str:
    """The CSV text of ``rows`` (the study table's ``columns`` unless given)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for row in rows:
        w.writerow([_cell(row[c]) for c in columns])
    return buf.getvalue()


def write_table(path: Path, rows: list[dict[str, Any]], columns: tuple[str, ...] = COLUMNS) -> Path:
    """Write the CSV atomically."""
    return atomic_write_text(path, table_text(rows, columns))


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
        "free_ball_sweeps": config.free_ball_sweeps,
        "evaluation": config.evaluation.to_dict(),
        "pickup_run": config.evaluation.schedule_phases,
        "engine": result.engine,
        "stages": result.stages,
        "wall_s": result.wall_s,
        "columns": list(COLUMNS),
    }
    return atomic_write_json(path, doc)
