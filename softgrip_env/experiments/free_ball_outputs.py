"""The files of the paper's lifting-ball case (:mod:`softgrip_env.experiments.free_ball`), written atomically.

:func:`write_paper_lift_outputs` writes ``lift.json`` (per load case, the MuJoCo run's summary
beside the FEM sweep's numbers), ``lift_timeseries.csv`` (both MuJoCo runs), ``lift_plots.png``
(pressure, contact force and the ball's rise over time, the FEM's static values as dashed
lines), ``lift.mp4`` and ``lift.gif`` (the run without gravity, two cameras), ``report.md`` and
``manifest.json``.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any

from softgrip_env import units
from softgrip_env.experiments import run_outputs
from softgrip_env.experiments.free_ball import PaperLiftComparison

PAPER_LIFT_FILES = (
    "lift.json",
    "lift_timeseries.csv",
    "lift_plots.png",
    "lift.mp4",
    "lift.gif",
    "report.md",
    "manifest.json",
    "lift_with_gravity.mp4",
)
"""Every file :func:`write_paper_lift_outputs` may write (the command's output set), and
``lift_with_gravity.mp4``, which ``softgrip lift`` wrote when it was the mount-raising run: an old
output folder is replaced, not refused."""

CASE_LABELS = {"no_gravity": "no gravity (the paper's static analysis)", "gravity": "with gravity"}

REPORT_ROWS = (
    ("ball_rise_mm", "ball rise (mm, up positive)"),
    ("ball_avg_displacement_mm", "ball average displacement (mm), the paper's measure"),
    ("ball_plate_force_n", "base plate's force on the ball (N)"),
    ("lifted", "lifted (the plate carries none of the ball)"),
    ("finger_max_deformation_mm", "finger maximum deformation (mm)"),
    ("contact_force_per_finger_n", "contact normal force per finger (N)"),
    ("finger_vm_max_kpa", "finger von Mises, max (kPa)"),
    ("finger_vm_avg_kpa", "finger von Mises, average (kPa)"),
)


def _timeseries_csv(cmp: PaperLiftComparison) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    n_fingers = next(iter(cmp.runs.values())).pressure_pa.shape[1]
    w.writerow(
        [
            "load_case",
            *run_outputs.pressure_force_columns(n_fingers),
            "ball_dx_mm",
            "ball_dy_mm",
            "ball_dz_mm",
            "ball_plate_force_n",
            "finger_max_deformation_mm",
        ]
    )
    for case, res in cmp.runs.items():
        for k in range(len(res.time_s)):
            w.writerow(
                [
                    case,
                    *run_outputs.pressure_force_cells(res, k),
                    *(f"{v / units.MM:.6f}" for v in res.ball_disp_m[k]),
                    f"{res.ball_plate_force_n[k]:.5f}",
                    f"{res.finger_max_deformation_m[k] / units.MM:.4f}",
                ]
            )
    return buf.getvalue()


def plot_paper_lift(cmp: PaperLiftComparison, path: Path) -> Path:
    """Pressure, contact force and ball rise against time, both load cases, FEM values dashed."""
    base = next(iter(cmp.runs.values()))
    plt, fig, axes = run_outputs.start_figure(base)
    for (case, res), color in zip(cmp.runs.items(), ("tab:blue", "tab:orange"), strict=False):
        fem = cmp.fem[case]
        label = CASE_LABELS[case]
        axes[1].plot(res.time_s, res.contact_force_n.mean(axis=1), color=color, label=f"MuJoCo, {label}")
        axes[2].plot(res.time_s, res.ball_disp_m[:, 2] / units.MM, color=color, label=f"MuJoCo, {label}")
        if fem.get("available"):
            axes[1].axhline(fem["contact_force_per_finger_n"], color=color, ls="--", lw=1, label=f"FEM, {label}")
            axes[2].axhline(fem["ball_rise_mm"], color=color, ls="--", lw=1, label=f"FEM, {label}")
    axes[1].set_ylabel("contact force per finger (N)")
    axes[2].set_ylabel("ball rise (mm)")
    axes[2].set_xlabel("time from the start of the pressure ramp (s)")
    c = base.config
    title = (
        f"Lifting-ball case, mount fixed: {c.pressure_pa / units.KPA:g} kPa, RS {c.spacing_m / units.MM:g} mm, "
        f"{c.finger_model} finger"
    )
    return run_outputs.finish_figure(plt, fig, axes, title, path)


def _cell(v: Any) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def report_markdown(cmp: PaperLiftComparison, files: list[str]) -> str:
    """The side-by-side report."""
    c = next(iter(cmp.runs.values())).config
    lines = [
        "# The paper's lifting-ball case",
        "",
        f"Jo & Ngu (2024), lifting-ball case: {c.pressure_pa / units.KPA:g} kPa, RS {c.spacing_m / units.MM:g} mm. "
        "The ball is free on the base plate and the mount is fixed: only the fingers can move the ball. The "
        "paper reports that at 20 kPa and RS 30 mm the ball is lifted, with its average displacement, the "
        "fingers' maximum deformation and the finger's von Mises stresses.",
        "",
        f"MuJoCo: the {c.finger_model} finger (fitted to the FEM's paper load case), the ball seated on the plate "
        f"first, the pressure ramped over {c.ramp_s:g} s and held for {c.hold_s:g} s. FEM: the shipped free-ball "
        "sweep of the matching load case (the paper's without gravity; the physical one, with gravity, the rib "
        "walls' self-contact and the base plate, with gravity). MuJoCo's stresses come from the FEM-fitted "
        "surrogates.",
        "",
    ]
    header = "| quantity | " + " | ".join(f"MuJoCo, {CASE_LABELS[k]} | FEM, {CASE_LABELS[k]}" for k in cmp.runs) + " |"
    lines += [header, "| --- |" + " --- | --- |" * len(cmp.runs)]
    for key, label in REPORT_ROWS:
        cells = []
        for case in cmp.runs:
            cells += [_cell(cmp.runs[case].summary.get(key)), _cell(cmp.fem[case].get(key))]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines.append("")
    for case in cmp.runs:
        s, fem = cmp.runs[case].summary, cmp.fem[case]
        src = fem["source"] if fem.get("available") else fem.get("reason", "")
        lines.append(
            f"- {CASE_LABELS[case]}: {src}; MuJoCo ball seated {abs(s['seated_sink_mm']):.3f} mm into the plate "
            f"before the ramp, ball speed at the end {s['ball_speed_at_end_mm_s']:.2g} mm/s."
        )
    lines += ["", "![time series](lift_plots.png)", ""]
    if "lift.gif" in files:
        lines += ["![run without gravity](lift.gif)", ""]
    return "\n".join(lines) + "\n"


def write_paper_lift_outputs(cmp: PaperLiftComparison, out_dir: str | Path) -> list[Path]:
    """Write the comparison's files into ``out_dir`` atomically; returns their paths."""
    base = next(iter(cmp.runs.values()))
    doc = {
        "case": "the paper's lifting-ball case: ball free on the base plate, mount fixed",
        "pressure_kpa": base.config.pressure_pa / units.KPA,
        "spacing_mm": base.config.spacing_m / units.MM,
        "finger_model": base.config.finger_model,
        "load_cases": cmp.table(),
    }
    filmed = [r for r in cmp.runs.values() if r.frames]
    return run_outputs.write_run_files(
        out_dir,
        summary=doc,
        timeseries_csv=_timeseries_csv(cmp),
        plot=lambda path: plot_paper_lift(cmp, path),
        videos=run_outputs.two_camera_videos(filmed[0].frames, filmed[0].config.sample_hz) if filmed else [],
        report=lambda names: report_markdown(cmp, names),
        study="paper_lift",
        config=base.config,
        wall_time_s=sum(r.wall_time_s for r in cmp.runs.values()),
    )
