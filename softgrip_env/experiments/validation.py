"""Validation of the fitted fingers on FEM cases that no fit used.

For each validation sweep (:data:`softgrip_env.fem.shipped.VALIDATION`, in
``calibration/fem_sweeps/validation/``) and each finger model with a default fitted file, the
fitted MuJoCo fingers run the sweep's pressure staircase in the same scene and are compared with
the FEM on three measures, each with its threshold:

* **tip**: the tip displacement (dx, dz in the finger frame) within :data:`TIP_TOL_FRACTION`
  (3 %) of the sweep's own 60 kPa tip displacement, at every pressure >= 15 kPa (below, the
  response is small and the fits are scaled to the large one);
* **contact force**: the finger-ball contact force within :data:`FORCE_TOL_FRACTION` (10 %) or
  :data:`FORCE_TOL_FLOOR_N` (0.01 N), whichever is larger, from 5 kPa past the FEM's first
  contact (the onset's own bracket is left to the next measure);
* **onset**: the contact onset within :data:`ONSET_TOL_PA` (2.5 kPa). The FEM's onset is bracketed
  by its 5 kPa steps; it is estimated by extending the line through the contact force at the
  first two pressures with contact to zero force, and clipped to the bracket. The model's onset
  is the first pressure with contact on a 0.5 kPa staircase.

The same comparison on the sweeps the fits did use is available (``in_sample=True``): it is what
the fits were made to meet, a check of the machinery rather than of the fits.

**Pull-out** (:mod:`softgrip_env.experiments.pull_out`): the ball pulled up the gripper axis out of
a 40 kPa grasp at RS 30 mm, a load no fit sees. The vertical contact force on the finger (what holds
the ball) at every lift is held to the contact-force threshold (10 % or 0.01 N) wherever the FEM
finger touches the ball, and the peak of that force, the grip's pull-out force, is reported beside.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from softgrip_env import paths, units
from softgrip_env.calibration.data import read_sweep
from softgrip_env.calibration.fit import SweepCase, SweepSimulator
from softgrip_env.experiments import measured_actuator
from softgrip_env.experiments.pull_out import PULL_SPEED_M_S, read_pull_out, simulate_pull_out
from softgrip_env.io_utils import atomic_save_png
from softgrip_env.mjcf.actuation import default_actuation
from softgrip_env.mjcf.finger_models import registry
from softgrip_env.sweep_format import PULL_OUT_FILE

TIP_TOL_FRACTION = 0.03
"""Tip tolerance as a fraction of the sweep's 60 kPa tip displacement magnitude."""
TIP_FROM_PA = 15e3
"""The tip is compared from this pressure up (Pa)."""
FORCE_TOL_FRACTION = 0.10
"""Contact force tolerance, relative to the FEM's force."""
FORCE_TOL_FLOOR_N = 0.01
"""Contact force tolerance floor (N): the FEM's force resolution near the onset is about this."""
FORCE_FROM_ONSET_PA = 5e3
"""The contact force is compared from this far past the FEM's first contact (Pa)."""
ONSET_TOL_PA = 2.5e3
"""Contact onset tolerance (Pa)."""
ONSET_STEP_PA = 0.5e3
"""Pressure step of the model's onset staircase (Pa)."""


@dataclass(frozen=True)
class ValidationCase:
    """One FEM sweep to validate against.

    Attributes:
        path: the sweep CSV.
        label: how reports name it.
        in_sample: whether a shipped fit used it.
    """

    path: Path
    label: str
    in_sample: bool = False


def validation_cases(*, in_sample: bool = False) -> list[ValidationCase]:
    """The shipped validation sweeps that exist (and, with ``in_sample``, the fitted static-ball sweeps)."""
    # the FEM (the fem extra) loads only for a FEM run
    from softgrip_env.fem.shipped import DEFAULT_BALL_DIAMETER_MM, VALIDATION

    folder = paths.sweeps_dir() / "validation"
    cases = [
        ValidationCase(
            folder / s.golden_name,
            _label(
                s.load_case,
                s.spacing_mm,
                None if s.ball_diameter_mm == DEFAULT_BALL_DIAMETER_MM else s.ball_diameter_mm,
            ),
        )
        for s in VALIDATION
        if (folder / s.golden_name).exists()
    ]
    if in_sample:
        cases += [
            ValidationCase(paths.sweeps_dir() / f"ball_rs{rs}.csv", f"paper load case, RS {rs} mm (fitted)", True)
            for rs in (30, 35, 40)
        ]
    return cases


def _label(load_case: str, spacing_mm: float | None, other_ball_diameter_mm: float | None) -> str:
    """How reports name a case; ``other_ball_diameter_mm``: a ball other than the paper's (mm)."""
    ball = "" if other_ball_diameter_mm is None else f", {other_ball_diameter_mm:g} mm ball"
    return (
        f"{load_case} load case, RS {spacing_mm:g} mm{ball}"
        if spacing_mm is not None
        else f"{load_case} load case, free"
    )


def missing_validation_sweeps() -> list[str]:
    """Validation sweeps declared but not shipped (their file names)."""
    from softgrip_env.fem.shipped import VALIDATION  # the FEM (the fem extra) loads only for a FEM run

    folder = paths.sweeps_dir() / "validation"
    return [s.golden_name for s in VALIDATION if not (folder / s.golden_name).exists()]


def fem_onset_pa(pressure_pa: np.ndarray, force_n: np.ndarray) -> float | None:
    """The FEM's onset, estimated inside its bracket (module docstring); None without contact."""
    on = np.flatnonzero(force_n > 0)
    if len(on) == 0:
        return None
    k = int(on[0])
    lo = float(pressure_pa[k - 1]) if k > 0 else 0.0
    hi = float(pressure_pa[k])
    if k + 1 < len(pressure_pa) and force_n[k + 1] > force_n[k]:
        slope = (force_n[k + 1] - force_n[k]) / (pressure_pa[k + 1] - pressure_pa[k])
        est = float(pressure_pa[k] - force_n[k] / slope)
        return min(max(est, lo), hi)
    return 0.5 * (lo + hi)


def _model_onset_pa(sim: SweepSimulator, params, case: SweepCase, p_max: float) -> float | None:
    fine = np.arange(ONSET_STEP_PA, p_max + 0.5 * ONSET_STEP_PA, ONSET_STEP_PA)
    onset_sim = SweepSimulator(sim.finger_model, [replace(case, pressure_pa=fine)], hold_s=sim.hold_s)
    (out,) = onset_sim.run([params])[0:1]
    force = out[0].contact_force_n
    on = np.flatnonzero(force > 0)
    return float(fine[on[0]]) if len(on) else None


def _pair(fem: np.ndarray, model: np.ndarray) -> dict[str, list[float]]:
    return {"fem": fem.tolist(), "model": model.tolist()}


def validate_case(case: ValidationCase, finger_model: str) -> dict[str, Any]:
    """Compare one finger model's default fit with one FEM sweep; a JSON-ready record (edge units)."""
    sweep = read_sweep(case.path)
    if sweep.spacing_m is None or sweep.contact_force_n is None:
        raise ValueError(f"{case.path.name}: a validation sweep must be a ball case with contact forces")
    params = default_actuation(finger_model)
    sim_case = SweepCase.of(sweep)  # its spacing, pressures and ball (diameter, centre depth)
    sim = SweepSimulator(finger_model, [sim_case])
    (simulated,) = sim.run([params])[0]
    p = sweep.pressure_pa
    tip_ref = float(np.linalg.norm(sweep.tip_disp_m[np.argmin(np.abs(p - 60e3))]))
    tip_err = np.abs(simulated.tip_disp_m - sweep.tip_disp_m)[:, [0, 2]].max(axis=1)
    tip_rows = p >= TIP_FROM_PA
    f_fem, f_mod = sweep.contact_force_n, simulated.contact_force_n
    onset_fem = fem_onset_pa(p, f_fem)
    first_contact = float(p[np.argmax(f_fem > 0)]) if (f_fem > 0).any() else None
    force_rows = p >= first_contact + FORCE_FROM_ONSET_PA if first_contact is not None else np.zeros_like(p, dtype=bool)
    force_tol = np.maximum(FORCE_TOL_FRACTION * f_fem, FORCE_TOL_FLOOR_N)
    force_err = np.abs(f_mod - f_fem)
    onset_mod = _model_onset_pa(sim, params, sim_case, float(p.max()))
    onset_ok = (onset_fem is None and onset_mod is None) or (
        onset_fem is not None and onset_mod is not None and abs(onset_mod - onset_fem) <= ONSET_TOL_PA
    )
    tip_ok = bool(np.all(tip_err[tip_rows] <= TIP_TOL_FRACTION * tip_ref))
    force_ok = bool(np.all(force_err[force_rows] <= force_tol[force_rows]))
    return {
        "case": case.label,
        "sweep": case.path.name,
        "in_sample": case.in_sample,
        "finger_model": finger_model,
        "fitted_file": registry.get(finger_model).default_fitted_file,
        "pressure_kpa": (p / units.KPA).tolist(),
        "tip_dx_mm": {
            "fem": (sweep.tip_disp_m[:, 0] / units.MM).tolist(),
            "model": (simulated.tip_disp_m[:, 0] / units.MM).tolist(),
        },
        "tip_dz_mm": {
            "fem": (sweep.tip_disp_m[:, 2] / units.MM).tolist(),
            "model": (simulated.tip_disp_m[:, 2] / units.MM).tolist(),
        },
        "contact_force_n": {"fem": f_fem.tolist(), "model": f_mod.tolist()},
        "tip": {
            "pass": tip_ok,
            "largest_error_mm": float(tip_err[tip_rows].max() / units.MM) if tip_rows.any() else None,
            "tolerance_mm": TIP_TOL_FRACTION * tip_ref / units.MM,
        },
        "contact_force": {
            "pass": force_ok,
            "largest_error_over_tolerance": float((force_err / force_tol)[force_rows].max())
            if force_rows.any()
            else None,
            "rows_compared": int(force_rows.sum()),
        },
        "onset": {
            "pass": bool(onset_ok),
            "fem_kpa": None if onset_fem is None else onset_fem / units.KPA,
            "model_kpa": None if onset_mod is None else onset_mod / units.KPA,
            "tolerance_kpa": ONSET_TOL_PA / units.KPA,
        },
    }


def pull_out_path() -> Path:
    """The FEM's pull-out record (it may not be shipped yet)."""
    return paths.sweeps_dir() / "validation" / PULL_OUT_FILE


def validate_pull_out(path: Path, finger_model: str) -> dict[str, Any]:
    """Compare one finger model's default fit with the FEM's pull-out record; a JSON-ready record."""
    record = read_pull_out(path)
    params = default_actuation(finger_model)
    model_f = simulate_pull_out(record, params)
    fem_fz, mod_fz = record.contact_force_n[:, 2], model_f[:, 2]
    touching = np.linalg.norm(record.contact_force_n, axis=1) > 0
    tol = np.maximum(FORCE_TOL_FRACTION * np.abs(fem_fz), FORCE_TOL_FLOOR_N)
    err = np.abs(mod_fz - fem_fz)
    return {
        "case": f"paper load case, RS {record.spacing_m / units.MM:g} mm, ball pulled up out of a "
        f"{record.pressures_pa[-1] / units.KPA:g} kPa grasp",
        "sweep": path.name,
        "finger_model": finger_model,
        "fitted_file": registry.get(finger_model).default_fitted_file,
        "lift_mm": (record.lift_m / units.MM).tolist(),
        "contact_fz_n": {"fem": fem_fz.tolist(), "model": mod_fz.tolist()},
        "contact_fx_n": {"fem": record.contact_force_n[:, 0].tolist(), "model": model_f[:, 0].tolist()},
        "contact_force": {
            "pass": bool(np.all(err[touching] <= tol[touching])),
            "largest_error_over_tolerance": float((err / tol)[touching].max()) if touching.any() else None,
            "rows_compared": int(touching.sum()),
        },
        "peak_pull_force_n": {"fem": float(fem_fz.max()), "model": float(mod_fz.max())},
    }


def run_validation(*, in_sample: bool = False, finger_models: tuple[str, ...] | None = None) -> dict[str, Any]:
    """Every validation case for every finger model with a default fit."""
    models = finger_models or tuple(n for n in registry.names() if registry.get(n).default_fitted_file)
    records = [validate_case(c, fm) for c in validation_cases(in_sample=in_sample) for fm in models]
    pull = pull_out_path()
    pull_records = [validate_pull_out(pull, fm) for fm in models] if pull.exists() else []
    return {
        "thresholds": {
            "tip": f"within {TIP_TOL_FRACTION:.0%} of the sweep's 60 kPa tip displacement at every pressure >= "
            f"{TIP_FROM_PA / units.KPA:g} kPa",
            "contact_force": f"within {FORCE_TOL_FRACTION:.0%} or {FORCE_TOL_FLOOR_N:g} N, whichever is larger, from "
            f"{FORCE_FROM_ONSET_PA / units.KPA:g} kPa past the FEM's first contact",
            "onset": f"within {ONSET_TOL_PA / units.KPA:g} kPa",
        },
        "cases": records,
        "pull_out": pull_records,
        "missing_sweeps": missing_validation_sweeps() + ([] if pull.exists() else [pull.name]),
        "not_yet_validated": ["the physical load case"],
    }


def report_markdown(result: dict[str, Any]) -> str:
    """The validation report."""
    lines = [
        "# Validation of the fitted fingers on FEM cases no fit used",
        "",
        "Thresholds: " + "; ".join(f"{k}: {v}" for k, v in result["thresholds"].items()) + ".",
        "",
        "| case | finger model | tip (largest error / tolerance, mm) | contact force (largest error / tolerance) "
        "| onset FEM / model (kPa) |",
        "| --- | --- | --- | --- | --- |",
    ]

    def mark(ok: bool) -> str:
        return "pass" if ok else "FAIL"

    for r in result["cases"]:
        t, f, o = r["tip"], r["contact_force"], r["onset"]
        tip = f"{mark(t['pass'])}: {t['largest_error_mm']:.3f} / {t['tolerance_mm']:.3f}"
        force = (
            f"{mark(f['pass'])}: {f['largest_error_over_tolerance']:.2f}"
            if f["largest_error_over_tolerance"] is not None
            else f"{mark(f['pass'])}: no rows"
        )
        fem_on = "none" if o["fem_kpa"] is None else f"{o['fem_kpa']:.1f}"
        mod_on = "none" if o["model_kpa"] is None else f"{o['model_kpa']:.1f}"
        lines.append(
            f"| {r['case']} | {r['finger_model']} (`{r['fitted_file']}`) | {tip} | {force} | "
            f"{mark(o['pass'])}: {fem_on} / {mod_on} |"
        )
    if result.get("pull_out"):
        lines += [
            "",
            "The ball pulled up out of the grasp (vertical contact force on the finger at every lift where the FEM "
            "finger touches the ball, the grasp itself at lift 0 included, against the contact-force threshold; the "
            "peak is the grasp's pull-out force per finger). The FEM's finger holds the ball by Coulomb friction at "
            "its sliding limit; MuJoCo's soft contacts let a sticking contact slip slowly (MuJoCo's documented slow "
            f"slippage), so its fingers hold by a drag that grows with the pull speed ({PULL_SPEED_M_S * 1e3:g} mm/s "
            "here), and after the closing the grasp's friction has relaxed:",
            "",
            "| case | finger model | contact force (largest error / tolerance) | peak pull force FEM / model (N) |",
            "| --- | --- | --- | --- |",
        ]
        for r in result["pull_out"]:
            f, peak = r["contact_force"], r["peak_pull_force_n"]
            ratio = (
                "no rows" if f["largest_error_over_tolerance"] is None else f"{f['largest_error_over_tolerance']:.2f}"
            )
            lines.append(
                f"| {r['case']} | {r['finger_model']} (`{r['fitted_file']}`) | {mark(f['pass'])}: {ratio} | "
                f"{peak['fem']:.3f} / {peak['model']:.3f} |"
            )
    if result["missing_sweeps"]:
        lines += ["", "Declared but not shipped yet: " + ", ".join(f"`{m}`" for m in result["missing_sweeps"]) + "."]
    lines += ["", "Not validated yet (no FEM case): " + "; ".join(result["not_yet_validated"]) + ".", ""]
    # the comparison with a measured actuator (calibration/measured_actuator/), whatever its outcome
    return "\n".join(lines) + "\n" + measured_actuator.report_markdown()


def validation_csv(result: dict[str, Any]) -> str:
    """One row per case, model and pressure (edge units)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(
        [
            "case",
            "finger_model",
            "pressure_kpa",
            "tip_dx_fem_mm",
            "tip_dx_model_mm",
            "tip_dz_fem_mm",
            "tip_dz_model_mm",
            "contact_force_fem_n",
            "contact_force_model_n",
        ]
    )
    for r in result["cases"]:
        for k, p in enumerate(r["pressure_kpa"]):
            w.writerow(
                [
                    r["case"],
                    r["finger_model"],
                    f"{p:g}",
                    *(f"{r[q][side][k]:.6g}" for q in ("tip_dx_mm", "tip_dz_mm") for side in ("fem", "model")),
                    *(f"{r['contact_force_n'][side][k]:.6g}" for side in ("fem", "model")),
                ]
            )
    return buf.getvalue()


def pull_out_csv(result: dict[str, Any]) -> str:
    """One row per finger model and lift of the pull-out (edge units)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(
        [
            "case",
            "finger_model",
            "lift_mm",
            "contact_fz_fem_n",
            "contact_fz_model_n",
            "contact_fx_fem_n",
            "contact_fx_model_n",
        ]
    )
    for r in result.get("pull_out", []):
        for k, lift in enumerate(r["lift_mm"]):
            w.writerow(
                [
                    r["case"],
                    r["finger_model"],
                    f"{lift:g}",
                    *(f"{r[q][side][k]:.6g}" for q in ("contact_fz_n", "contact_fx_n") for side in ("fem", "model")),
                ]
            )
    return buf.getvalue()


def plot_pull_out(result: dict[str, Any], path: Path) -> Path:
    """The pull-out: vertical and inward contact force on the finger against the ball's lift."""
    import matplotlib  # matplotlib: the plot extra

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # matplotlib: the plot extra

    recs = result["pull_out"]
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.6))
    titles = ("force on the finger, up: holds the ball", "force on the finger, towards the axis")
    for ax, q, title in zip(axes, ("contact_fz_n", "contact_fx_n"), titles, strict=True):
        ax.plot(recs[0]["lift_mm"], recs[0][q]["fem"], "ko", label="FEM")
        for r in recs:
            ax.plot(r["lift_mm"], r[q]["model"], "-", label=r["finger_model"])
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("ball lift (mm)")
        ax.set_ylabel("contact force (N)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(recs[0]["case"] + " (markers: FEM, lines: MuJoCo)", fontsize=10)
    fig.tight_layout()
    atomic_save_png(fig, path, dpi=100)
    plt.close(fig)
    return path


def plot_validation(result: dict[str, Any], path: Path) -> Path:
    """Per case: tip dx and contact force against pressure, FEM markers and model lines."""
    import matplotlib  # matplotlib: the plot extra

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # matplotlib: the plot extra

    labels = list(dict.fromkeys(r["case"] for r in result["cases"]))
    fig, axes = plt.subplots(len(labels), 2, figsize=(11, 3.2 * max(len(labels), 1)), squeeze=False)
    for row, label in enumerate(labels):
        recs = [r for r in result["cases"] if r["case"] == label]
        p = recs[0]["pressure_kpa"]
        axes[row, 0].plot(p, recs[0]["tip_dx_mm"]["fem"], "ko", label="FEM")
        axes[row, 1].plot(p, recs[0]["contact_force_n"]["fem"], "ko", label="FEM")
        for r in recs:
            axes[row, 0].plot(p, r["tip_dx_mm"]["model"], "-", label=r["finger_model"])
            axes[row, 1].plot(p, r["contact_force_n"]["model"], "-", label=r["finger_model"])
        axes[row, 0].set_ylabel(f"{label}\ntip dx (mm)")
        axes[row, 1].set_ylabel("contact force (N)")
        for ax in axes[row]:
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("chamber pressure (kPa)")
    fig.suptitle("Fitted fingers against FEM cases (markers: FEM, lines: MuJoCo)")
    fig.tight_layout()
    atomic_save_png(fig, path, dpi=100)
    plt.close(fig)
    return path
