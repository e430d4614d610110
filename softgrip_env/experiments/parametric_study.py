"""The static-ball parametric study of Jo & Ngu (2024): 12 pressures x 3 radial spacings, MuJoCo or FEM.

36 cases: chamber pressure 5..60 kPa in 5 kPa steps at RS 30, 35 and 40 mm, the ball welded
to the base plate. Per case: contact, tip displacement, average and maximum total deformation,
finger von Mises (average, maximum), ball stress (average, maximum) and contact force. The paper
plots average total deformation (Fig. 9), average finger von Mises (Fig. 11) and ball stress
(Fig. 13) against pressure, one curve per clearance ratio, and states the first contact at
20, 35 and 45 kPa for RS 30, 35 and 40 mm.

Backends
--------
``mujoco``
    The three spacings run together in one ``mujoco.batch.Batch``, each as a pressure staircase
    held ``hold_s`` per level (the equilibrium at each pressure; the same procedure the
    calibration uses). Average and maximum total deformation are the mean and maximum
    displacement of the finger's surface sample points in its own frame (the analogue of the
    FEM's node average); stresses come from the calibration surrogates (those of
    ``actuation_file`` when it has them, else the finger model's default ones), evaluated at the
    chamber pressure and the magnitude of the net finger-ball contact force, and are marked as
    such. Pressures must lie in ``(0, max_pressure_pa]`` of the actuation (MuJoCo would clamp a
    larger command silently); a case that diverges raises
    :class:`~softgrip_env.mjcf.control.SimulationUnstable` naming its pressure and spacing.
``fem``
    The embedded hyperelastic FEM (``softgrip_env.fem``): one sweep per spacing, or the CSV
    sweeps in ``fem_sweeps_dir`` when given (e.g. the shipped ``calibration/fem_sweeps``).
    Pressures up to ``MAX_PRESSURE_LIMIT_PA``; the FEM has no gravity load and no actuation file.
"""

from __future__ import annotations

import math
import tempfile
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from softgrip_env import units
from softgrip_env.calibration.data import read_sweep
from softgrip_env.calibration.fit import CALIBRATION_PRESSURE_TIME_CONSTANT_S
from softgrip_env.calibration.surrogates import surrogates_for
from softgrip_env.experiments.common import check_pressure_pa, max_pressure_pa
from softgrip_env.geometry import GripperGeometry
from softgrip_env.mjcf.actuation import MAX_PRESSURE_LIMIT_PA
from softgrip_env.mjcf.builder import build_model
from softgrip_env.mjcf.finger_models import registry
from softgrip_env.mjcf.queries import GripperQueries
from softgrip_env.mjcf.staircase import BatchState, pressure_staircase

PAPER_ONSET_KPA = {"30": 20.0, "35": 35.0, "40": 45.0}
"""First pressure with contact stated by Jo & Ngu (2024) for RS 30, 35, 40 mm (5 kPa steps)."""

COLUMNS = (
    "spacing_mm",
    "clearance_ratio",
    "pressure_kpa",
    "in_contact",
    "tip_disp_mm",
    "avg_total_deformation_mm",
    "max_total_deformation_mm",
    "finger_vm_avg_kpa",
    "finger_vm_max_kpa",
    "ball_stress_avg_kpa",
    "ball_stress_max_kpa",
    "contact_force_n",
)
"""Columns of ``results.csv``, in order."""


@dataclass(frozen=True, kw_only=True)
class StaticBallStudyConfig:
    """The 36-case study (SI).

    Attributes:
        backend: ``"mujoco"`` or ``"fem"``.
        finger_model: a registered finger model (``registry.names()``) (MuJoCo backend).
        actuation_file: fitted actuation file; None: the finger model's default (MuJoCo backend only).
        pressures_pa: chamber pressures (Pa), ascending, in ``(0, max_pressure_pa]`` of the actuation
            (MuJoCo backend) or ``(0, MAX_PRESSURE_LIMIT_PA]`` (FEM backend).
        spacings_m: radial spacings (m).
        hold_s: time each pressure level is held (s, MuJoCo backend).
        fem_mesh: FEM mesh level (``coarse``, ``default``, ``fine``).
        fem_sweeps_dir: read FEM sweeps from this folder instead of solving (FEM backend only).
        gravity: MuJoCo backend only: include the fingers' own weight. The paper's study and the
            FEM carry no gravity load, so the default leaves it out for a like-for-like study; with
            it the soft calibrated fingers droop about 1 mm inward and touch the ball earlier.
    """

    backend: str = "mujoco"
    finger_model: str = registry.DEFAULT_FINGER_MODEL
    actuation_file: str | None = None
    pressures_pa: tuple[float, ...] = tuple(float(p) * units.KPA for p in range(5, 61, 5))
    spacings_m: tuple[float, ...] = (0.030, 0.035, 0.040)
    hold_s: float = 0.3
    fem_mesh: str = "default"
    fem_sweeps_dir: str | None = None
    gravity: bool = False

    def __post_init__(self) -> None:
        if self.backend not in ("mujoco", "fem"):
            raise ValueError(f"backend={self.backend!r} is invalid: valid values are ('mujoco', 'fem')")

        if self.backend == "fem":
            for name, value, none in (
                ("gravity", self.gravity, False),
                ("actuation_file", self.actuation_file, None),
            ):
                if value != none:
                    raise ValueError(
                        f"{name}={value!r} is invalid with backend='fem' (the FEM study has none): "
                        f"valid value is {none!r}"
                    )
        elif self.fem_sweeps_dir is not None:
            raise ValueError(
                f"fem_sweeps_dir={self.fem_sweeps_dir!r} is invalid with backend='mujoco': valid value is None"
            )
        p = np.asarray(self.pressures_pa, dtype=float)
        if p.ndim != 1 or p.size == 0 or np.any(np.diff(p) <= 0):
            raise ValueError(f"pressures_pa={self.pressures_pa!r} is invalid: one or more ascending values (Pa)")
        limit = (
            max_pressure_pa(self.actuation_file, self.finger_model)
            if self.backend == "mujoco"
            else MAX_PRESSURE_LIMIT_PA
        )
        for k, v in enumerate(self.pressures_pa):
            check_pressure_pa(f"pressures_pa[{k}]", v, limit, allow_zero=False)
        if not (math.isfinite(self.hold_s) and self.hold_s > 0):
            raise ValueError(f"hold_s={self.hold_s!r} is invalid: it must be > 0")

    @classmethod
    def coarse(cls, **changes: Any) -> StaticBallStudyConfig:
        """Fewer pressures (every 10 kPa) and shorter holds, for tests."""
        return replace(cls(pressures_pa=tuple(float(p) * units.KPA for p in range(10, 61, 10)), hold_s=0.2), **changes)


@dataclass
class StudyResult:
    """One row per case (edge units, as in ``results.csv``), the onsets, and provenance."""

    config: StaticBallStudyConfig
    rows: list[dict[str, Any]]
    onset_kpa: dict[str, float | None]
    wall_time_s: float
    stress_source: str
    extra: dict[str, Any] = field(default_factory=dict)

    def column(self, name: str, spacing_mm: float) -> np.ndarray:
        return np.array(
            [r[name] if r[name] is not None else np.nan for r in self.rows if r["spacing_mm"] == spacing_mm],
            dtype=float,
        )


class _DataView:
    """The kinematic fields :class:`GripperQueries` reads, for one simulation of a batch."""

    def __init__(self, xpos: np.ndarray, xmat: np.ndarray):
        self.xpos = xpos
        self.xmat = xmat


def _onsets(rows: list[dict[str, Any]], spacings_mm: list[float]) -> dict[str, float | None]:
    out = {}
    for s in spacings_mm:
        hits = [r["pressure_kpa"] for r in rows if r["spacing_mm"] == s and r["in_contact"]]
        out[f"{s:g}"] = float(min(hits)) if hits else None
    return out


def run_static_ball_study(
    config: StaticBallStudyConfig, *, progress: bool = True, work_dir: str | Path | None = None
) -> StudyResult:
    """Run the 36 cases with the configured backend.

    Args:
        config: the study.
        progress: show a progress bar.
        work_dir: FEM backend only: where the solved sweeps (and their checkpoints) go.
    """
    if config.backend == "mujoco":
        return _run_mujoco(config, progress=progress)
    return _run_fem(config, progress=progress, work_dir=work_dir)


def _run_mujoco(config: StaticBallStudyConfig, *, progress: bool) -> StudyResult:

    t0 = time.perf_counter()
    grippers = [GripperGeometry(radial_spacing_m=s) for s in config.spacings_m]
    models = [
        build_model(g, finger_model=config.finger_model, scene="static_ball", actuation=config.actuation_file)
        for g in grippers
    ]
    queries = [GripperQueries(m) for m in models]
    finger = registry.get(config.finger_model)
    for m, q in zip(models, queries, strict=True):
        # equilibria do not depend on the pressure lag; a short one settles each level sooner
        finger.set_pressure_time_constant(m, q.pressure_actuator_ids, CALIBRATION_PRESSURE_TIME_CONSTANT_S)
        if not config.gravity:
            m.opt.gravity[:] = 0.0
    surrogates = surrogates_for(config.actuation_file, config.finger_model)
    base = models[0]
    q0 = queries[0]
    tip = q0.tip_site_ids[0]
    R = grippers[0].finger_rotation(0)
    rest: list[np.ndarray] = []

    def at_rest(state: BatchState) -> None:
        rest.append(np.array(state.site_xpos[:, tip, :]))
        for k, q in enumerate(queries):
            q.set_reference_surface(_DataView(np.array(state.xpos[k]), np.array(state.xmat[k])))

    def case(k: int, p: float) -> str:
        return f"static-ball case at {p / units.KPA:g} kPa, RS {config.spacings_m[k] / units.MM:g} mm"

    # the three fingers are the same mechanism at the same pressure: finger 0 stands for them, as in the FEM
    rows = []
    levels = pressure_staircase(models, config.pressures_pa, hold_s=config.hold_s, describe=case, on_rest=at_rest)
    for level in tqdm(
        levels, total=len(config.pressures_pa), desc="static-ball study (mujoco)", unit="level", disable=not progress
    ):
        p, state = level.pressure_pa, level.state
        for k, (g, q) in enumerate(zip(grippers, queries, strict=True)):
            sd = np.array(state.sensordata[k])
            found = bool(q.contact_found(sd)[0])
            force = float(q.net_contact_forces_n(sd)[0])
            disp = (np.array(state.site_xpos[k, tip]) - rest[0][k]) @ R
            avg, mx = q.surface_deformation_m(_DataView(np.array(state.xpos[k]), np.array(state.xmat[k])))
            row = {
                "spacing_mm": round(g.radial_spacing_m / units.MM, 6),
                "clearance_ratio": round(g.clearance_ratio, 6),
                "pressure_kpa": round(p / units.KPA, 6),
                "in_contact": int(found),
                "tip_disp_mm": float(np.hypot(disp[0], disp[2]) / units.MM),
                "avg_total_deformation_mm": float(avg[0] / units.MM),
                "max_total_deformation_mm": float(mx[0] / units.MM),
                "contact_force_n": force,
            }
            if surrogates is not None:
                s = surrogates.evaluate(p, force)
                for key in ("finger_vm_avg", "finger_vm_max", "ball_stress_avg", "ball_stress_max"):
                    row[f"{key}_kpa"] = float(s[f"{key}_pa"] / units.KPA)
            else:
                for key in ("finger_vm_avg", "finger_vm_max", "ball_stress_avg", "ball_stress_max"):
                    row[f"{key}_kpa"] = None
            rows.append({c: row[c] for c in COLUMNS})
    rows.sort(key=lambda r: (r["spacing_mm"], r["pressure_kpa"]))
    source = (
        "calibration surrogates fitted on the FEM sweeps (pressure, net contact force)"
        if surrogates is not None
        else "not available: neither the actuation file nor the finger model's default fitted file has surrogates"
    )
    return StudyResult(
        config=config,
        rows=rows,
        onset_kpa=_onsets(rows, [r / units.MM for r in config.spacings_m]),
        wall_time_s=time.perf_counter() - t0,
        stress_source=source,
        extra={"finger_model": config.finger_model, "timestep_s": base.opt.timestep, "gravity": config.gravity},
    )


def _run_fem(config: StaticBallStudyConfig, *, progress: bool, work_dir: str | Path | None) -> StudyResult:
    t0 = time.perf_counter()
    sweeps = []
    if config.fem_sweeps_dir is not None:
        folder = Path(config.fem_sweeps_dir)
        for s in config.spacings_m:
            path = folder / f"ball_rs{s / units.MM:g}.csv"
            if not path.is_file():
                raise FileNotFoundError(f"fem_sweeps_dir={folder}: no sweep {path.name} for RS {s / units.MM:g} mm")
            sweeps.append(read_sweep(path))
    else:
        # the solver needs the optional fem extra (scikit-fem, meshio): imported only when it solves
        from softgrip_env.fem.sweep_config import SweepConfig
        from softgrip_env.fem.sweep_runner import run_and_write  # the FEM (the fem extra) loads only for a FEM run

        folder = Path(work_dir) if work_dir is not None else Path(tempfile.mkdtemp(prefix="softgrip_fem_"))
        for s in config.spacings_m:
            path = folder / f"ball_rs{s / units.MM:g}.csv"
            fem_cfg = SweepConfig(radial_spacing_m=s, pressures_pa=config.pressures_pa, mesh=config.fem_mesh)
            run_and_write(fem_cfg, path, progress=progress)  # resumes from its checkpoint if interrupted
            sweeps.append(read_sweep(path))
    rows = []

    for sweep in sweeps:
        if sweep.spacing_m is None:
            raise ValueError(f"{sweep.path}: a free sweep has no place in the static-ball study")
        spacing_m = sweep.spacing_m
        cr = GripperGeometry(radial_spacing_m=spacing_m).clearance_ratio  # the FEM's ball is the paper's 50 mm
        cols = sweep.columns
        for k, p in enumerate(sweep.pressure_pa):
            if not any(abs(p - q) < 1.0 for q in config.pressures_pa):
                continue
            d = sweep.tip_disp_m[k]
            row = {
                "spacing_mm": round(spacing_m / units.MM, 6),
                "clearance_ratio": round(cr, 6),
                "pressure_kpa": round(p / units.KPA, 6),
                "in_contact": int(cols["in_contact"][k])
                if "in_contact" in cols
                else int(cols["contact_force_n"][k] > 0),
                "tip_disp_mm": float(np.hypot(d[0], d[2]) / units.MM),
                "avg_total_deformation_mm": float(cols["avg_total_deformation_m"][k] / units.MM),
                "max_total_deformation_mm": float(cols["max_total_deformation_m"][k] / units.MM),
                "finger_vm_avg_kpa": float(cols["finger_vm_avg_pa"][k] / units.KPA),
                "finger_vm_max_kpa": float(cols["finger_vm_max_pa"][k] / units.KPA),
                "ball_stress_avg_kpa": float(cols["ball_stress_avg_pa"][k] / units.KPA),
                "ball_stress_max_kpa": float(cols["ball_stress_max_pa"][k] / units.KPA),
                "contact_force_n": float(cols["contact_force_n"][k]),
            }
            rows.append({c: row[c] for c in COLUMNS})
    rows.sort(key=lambda r: (r["spacing_mm"], r["pressure_kpa"]))
    return StudyResult(
        config=config,
        rows=rows,
        onset_kpa=_onsets(rows, [r / units.MM for r in config.spacings_m]),
        wall_time_s=time.perf_counter() - t0,
        stress_source="FEM (computed)",
        extra={"sweeps": [str(s.path.name) for s in sweeps]},
    )
