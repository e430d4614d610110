"""``softgrip calibrate``: fit a finger model's actuation to sweep files and write a fitted-parameter file.

    softgrip calibrate --sweep calibration/fem_sweeps/free.csv --sweep calibration/fem_sweeps/ball_rs30.csv \\
        --finger-model chain --out my_fit/chain.json

The fitted file holds the parameters (SI), the residual at every pressure of every sweep, the
fit time, the sweep files' SHA-256 and the package version, and the stress surrogates fitted on
the sweeps that carry stresses; a PNG of sweep vs MuJoCo curves is written beside it. An
existing fitted file is never overwritten: a new fit is a new file. The JSON and the PNG are one
output set (:class:`~softgrip_env.io_utils.OutputFiles`): staged beside the target and put in
place at the end, the JSON last, so a killed fit leaves no fitted file.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from softgrip_env import paths, units
from softgrip_env.calibration.data import SelfWeightTarget, Sweep, SweepFormatError, read_self_weight, read_sweep
from softgrip_env.calibration.fit import FitConfig, FitResult, fit_actuation
from softgrip_env.calibration.surrogates import QUANTITIES, fit_stress_surrogates
from softgrip_env.cli_args import text_file_flag
from softgrip_env.io_utils import OutputFiles, atomic_save_png, atomic_write_json, check_writable_file
from softgrip_env.mjcf.actuation import ActuationParams, load_actuation_file
from softgrip_env.mjcf.finger_models import registry
from softgrip_env.provenance import provenance


def residual_table(sweeps: list[Sweep], result: FitResult) -> list[dict[str, Any]]:
    """Per sweep and pressure: sweep vs model tip displacement (mm) and contact force (N)."""
    rows = []
    for s, sim in zip(sweeps, result.simulated, strict=True):
        for k, p in enumerate(s.pressure_pa):
            row = {
                "sweep": s.path.name,
                "case": s.case,
                "spacing_mm": None if s.spacing_m is None else round(s.spacing_m / units.MM, 6),
                "pressure_kpa": p / units.KPA,
                "tip_dx_mm": {"sweep": s.tip_disp_m[k, 0] / units.MM, "model": sim.tip_disp_m[k, 0] / units.MM},
                "tip_dz_mm": {"sweep": s.tip_disp_m[k, 2] / units.MM, "model": sim.tip_disp_m[k, 2] / units.MM},
            }
            if s.contact_force_n is not None:
                row["contact_force_n"] = {"sweep": float(s.contact_force_n[k]), "model": float(sim.contact_force_n[k])}
            rows.append(row)
    return rows


def onset_table(sweeps: list[Sweep], result: FitResult) -> dict[str, dict[str, float | None]]:
    """First pressure with contact (kPa) per ball sweep: sweep vs model."""
    out = {}
    for s, sim in zip(sweeps, result.simulated, strict=True):
        if s.case != "ball" or s.spacing_m is None:
            continue
        model_on = sim.contact_force_n > 0
        onset = s.onset_pressure_pa()
        out[f"{s.spacing_m / units.MM:g}"] = {
            "sweep_kpa": None if onset is None else onset / units.KPA,
            "model_kpa": float(s.pressure_pa[np.argmax(model_on)] / units.KPA) if model_on.any() else None,
        }
    return out


def stress_surrogates_from(sweeps: list[Sweep]):
    """Fit the stress surrogates on the sweeps that carry all stress columns (None if none do)."""
    needed = ("finger_vm_avg_pa", "finger_vm_max_pa", "ball_stress_avg_pa", "ball_stress_max_pa", "contact_force_n")
    usable = [s for s in sweeps if all(k in s.columns for k in needed)]
    if not usable:
        return None
    p = np.concatenate([s.pressure_pa for s in usable])
    f = np.concatenate([s.columns["contact_force_n"] for s in usable])
    targets = {q: np.concatenate([s.columns[q] for s in usable]) for q in QUANTITIES}
    return fit_stress_surrogates(p, f, targets)


def plot_fit(sweeps: list[Sweep], result: FitResult, path: Path, finger_model: str) -> Path:
    """Sweep (markers) vs model (lines): tip dx and dz per sweep, and contact force for ball sweeps."""
    # matplotlib is the optional plot extra: imported only when a plot is drawn
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # matplotlib: the plot extra

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    for s, sim in zip(sweeps, result.simulated, strict=True):
        label = "free" if s.case == "free" or s.spacing_m is None else f"RS {s.spacing_m / units.MM:g} mm"
        p = s.pressure_pa / units.KPA
        for ax, k, name in ((axes[0], 0, "dx"), (axes[1], 2, "dz")):
            line = ax.plot(p, sim.tip_disp_m[:, k] / units.MM, "-", label=f"{label} model")[0]
            ax.plot(p, s.tip_disp_m[:, k] / units.MM, "o", color=line.get_color(), label=f"{label} sweep")
            ax.set_title(f"tip {name} (finger frame)")
            ax.set_ylabel(f"tip {name} (mm)")
        if s.contact_force_n is not None:
            line = axes[2].plot(p, sim.contact_force_n, "-", label=f"{label} model")[0]
            axes[2].plot(p, s.contact_force_n, "o", color=line.get_color(), label=f"{label} sweep")
    axes[2].set_title("finger-ball contact force")
    axes[2].set_ylabel("force (N)")
    for ax in axes:
        ax.set_xlabel("chamber pressure (kPa)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    axes[2].legend(fontsize=7)
    fig.suptitle(f"{finger_model} finger fitted to sweeps (markers: sweep, lines: MuJoCo)")
    fig.tight_layout()
    atomic_save_png(fig, path, dpi=110)
    plt.close(fig)
    return path


def fitted_document(
    sweeps: list[Sweep], result: FitResult, cfg: FitConfig, self_weight: SelfWeightTarget | None = None
) -> dict[str, Any]:
    """The fitted-parameter JSON document (with the self-weight target the fit matched, if any)."""
    surrogates = stress_surrogates_from(sweeps)
    doc: dict[str, Any] = {
        "format": "softgrip_env fitted actuation v1",
        **provenance(),
        "finger_model": cfg.finger_model,
        "params": result.params.to_dict(),
        "fit": {
            "fields": list(cfg.fit_fields),
            "fit_time_s": result.fit_time_s,
            "iterations": result.iterations,
            "objective": result.objective,
            "initial_objective": result.initial_objective,
            "start_clipped": result.start_clipped,
            "hold_s": cfg.hold_s,
            "force_weight": cfg.force_weight,
            "max_iter": cfg.max_iter,
            **({"gravity": True} if cfg.gravity else {}),
            **({"droop_weight": cfg.droop_weight, "droop_hold_s": cfg.droop_hold_s} if self_weight else {}),
        },
        "sweeps": [
            {
                "file": s.path.name,
                "sha256": s.sha256,
                "case": s.case,
                "spacing_mm": None if s.spacing_m is None else s.spacing_m / units.MM,
            }
            for s in sweeps
        ],
        "contact_onset_kpa": onset_table(sweeps, result),
        "residuals": residual_table(sweeps, result),
    }
    if self_weight is not None and result.self_weight_tip_m is not None:
        doc["self_weight"] = {
            "file": self_weight.path.name,
            "sha256": self_weight.sha256,
            "fem_tip_mm": {
                "dx": float(self_weight.tip_disp_m[0] / units.MM),
                "dz": float(self_weight.tip_disp_m[2] / units.MM),
            },
            "model_tip_mm": {
                "dx": float(result.self_weight_tip_m[0] / units.MM),
                "dz": float(result.self_weight_tip_m[2] / units.MM),
            },
        }
    if surrogates is not None:
        doc["surrogates"] = surrogates.to_dict()
    return doc


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--sweep", type=Path, action="append", required=True, help="sweep CSV (repeatable)")
    parser.add_argument("--finger-model", choices=registry.names(), default=registry.DEFAULT_FINGER_MODEL)
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="fitted JSON to write (default: calibration/fitted/<finger-model>_fit.json); never overwritten",
    )
    parser.add_argument(
        "--fields", default="", help="comma-separated ActuationParams fields to fit (default: the finger model's)"
    )
    parser.add_argument(
        "--initial", type=Path, default=None, help="fitted JSON to start from (default: physical estimate)"
    )
    parser.add_argument(
        "--self-weight",
        type=Path,
        default=None,
        help="FEM self-weight record (JSON, e.g. calibration/fem_sweeps/self_weight.json) whose droop the fit "
        "also matches (default: none)",
    )


def _fields(text: str) -> tuple[str, ...]:
    """The ``--fields`` list, each an ActuationParams field."""
    names = tuple(f.strip() for f in text.split(",") if f.strip())
    valid = [f.name for f in dataclasses.fields(ActuationParams)]
    unknown = [n for n in names if n not in valid]
    if unknown:
        raise ValueError(f"--fields={text!r} is invalid: {unknown} are not ActuationParams fields; valid: {valid}")
    return names


def run_from_args(args: argparse.Namespace) -> int:
    """Fit and write; bad input raises ``ValueError`` (status 2), I/O failures ``OSError`` (status 1)."""
    out = args.out if args.out is not None else paths.fitted_dir() / f"{args.finger_model}_fit.json"
    if out.exists():
        raise ValueError(f"--out={out} exists; fitted files never change, write the new fit to a new file")
    out = check_writable_file(out, "--out")
    fields = _fields(args.fields)
    # matplotlib is the optional plot extra: a missing one is reported by the CLI before the fit starts
    import matplotlib  # noqa: F401

    sweeps = []
    for path in args.sweep:
        try:
            sweeps.append(read_sweep(path))
        except SweepFormatError as exc:
            raise ValueError(f"{exc}; no fitted file was written") from exc
        except UnicodeDecodeError as exc:
            raise ValueError(
                f"--sweep={path}: not a UTF-8 text CSV ({exc.reason}); no fitted file was written"
            ) from None
    with text_file_flag("--initial", args.initial):
        initial = load_actuation_file(args.initial) if args.initial else ActuationParams(finger_model=args.finger_model)
    self_weight = None
    if args.self_weight is not None:
        try:
            self_weight = read_self_weight(args.self_weight)
        except SweepFormatError as exc:
            raise ValueError(f"--self-weight: {exc}; no fitted file was written") from exc
    cfg = FitConfig(finger_model=args.finger_model, fit_fields=fields)
    t0 = time.perf_counter()
    with OutputFiles(out.parent, out.name, last=(out.name,)) as stage:
        result = fit_actuation(sweeps, initial.replace(source=f"fitted: {out.name}"), cfg, self_weight=self_weight)
        doc = fitted_document(sweeps, result, cfg, self_weight)
        plot_fit(sweeps, result, stage / out.with_suffix(".png").name, args.finger_model)
        atomic_write_json(stage / out.name, doc)
    print(
        json.dumps(
            {
                "out": str(out),
                "fit_time_s": round(time.perf_counter() - t0, 2),
                "params": result.params.to_dict(),
                "contact_onset_kpa": doc["contact_onset_kpa"],
            },
            indent=2,
        )
    )
    return 0
