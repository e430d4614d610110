"""The files of a pick-up run (:mod:`softgrip_env.experiments.lifting_ball`), written atomically.

:func:`write_lift_outputs` writes ``lift.json`` (the summary of the paper's load case, with the gravity
run under ``"with_gravity"``), ``lift_timeseries.csv``, ``lift.mp4`` and ``lift.gif`` (two cameras side
by side), ``lift_with_gravity.mp4``, ``lift_plots.png`` (pressure, contact force and ball height over
time, both load cases), ``report.md`` and ``manifest.json``.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any

import numpy as np

from softgrip_env import units
from softgrip_env.experiments import run_outputs
from softgrip_env.experiments.lifting_ball import LiftResult

LIFT_FILES = (
    "lift.json",
    "lift_timeseries.csv",
    "lift.mp4",
    "lift.gif",
    "lift_with_gravity.mp4",
    "lift_plots.png",
    "report.md",
    "manifest.json",
)
"""Every file a lifting-ball run may write (the videos only when rendered): its output set."""


def _timeseries_csv(res: LiftResult) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    n_fingers = res.pressure_pa.shape[1]
    w.writerow(
        [
            *run_outputs.pressure_force_columns(n_fingers),
            *(f"contact_net_force{i}_n" for i in range(n_fingers)),
            "ball_height_above_plate_mm",
            "ball_dz_mm",
            "mount_lift_mm",
            "finger_max_deformation_mm",
        ]
    )
    for k in range(len(res.time_s)):
        w.writerow(
            [
                *run_outputs.pressure_force_cells(res, k),
                *(f"{v:.5f}" for v in res.contact_net_force_n[k]),
                f"{res.ball_height_m[k] / units.MM:.4f}",
                f"{res.ball_disp_m[k, 2] / units.MM:.4f}",
                f"{res.mount_lift_m[k] / units.MM:.4f}",
                f"{res.finger_max_deformation_m[k] / units.MM:.4f}",
            ]
        )
    return buf.getvalue()


def plot_lift(results: list[LiftResult], path: Path) -> Path:
    """Pressure, contact force and ball height against time, one line style per load case."""
    base = results[0]
    plt, fig, axes = run_outputs.start_figure(base)
    for res, style in zip(results, ("-", ":"), strict=False):
        case = "with gravity" if res.config.gravity else "paper load case (no gravity)"
        axes[1].plot(res.time_s, res.contact_force_n.sum(axis=1), style, label=f"sum of 3 fingers, {case}")
        axes[2].plot(res.time_s, res.ball_height_m / units.MM, style, label=f"ball above plate, {case}")
    axes[1].set_ylabel("contact normal force (N)")
    axes[2].plot(base.time_s, base.mount_lift_m / units.MM, "--", color="grey", label="mount lift")
    axes[2].axhline(base.config.success_height_m / units.MM, color="grey", lw=0.8, ls=":", label="lifted threshold")
    axes[2].set_ylabel("height (mm)")
    axes[2].set_xlabel("time (s)")
    c = base.config
    title = f"Lifting ball: {c.pressure_pa / units.KPA:g} kPa, RS {c.spacing_m / units.MM:g} mm, {c.finger_model}"
    return run_outputs.finish_figure(plt, fig, axes, title, path)


def _fmt(v: Any) -> Any:
    if isinstance(v, float):
        return round(v, 4)
    if isinstance(v, list):
        return [_fmt(x) for x in v]
    return v


def _report(summary: dict[str, Any], files: list[str]) -> str:
    g = summary.get("with_gravity")
    lines = [
        "# Pick-up demonstration",
        "",
        f"The fingers close on the ball at {summary['pressure_kpa']:g} kPa, RS {summary['spacing_mm']:g} mm "
        f"({summary['finger_model']} finger model), then the mount rises. The paper's own lifting-ball case, with "
        "the mount fixed, is `softgrip lift`.",
        "",
    ]
    if g is None:
        lines += [f"| quantity | {summary['load_case']} |", "| --- | --- |"]
        lines += [f"| {k} | {_fmt(v)} |" for k, v in summary.items()]
    else:
        lines += [f"| quantity | {summary['load_case']} | {g['load_case']} |", "| --- | --- | --- |"]
        for k, v in summary.items():
            if k != "with_gravity":
                lines.append(f"| {k} | {_fmt(v)} | {_fmt(g.get(k, ''))} |")
        for k in sorted(set(g) - set(summary)):
            lines.append(f"| {k} | | {_fmt(g[k])} |")
    lines += ["", "![time series](lift_plots.png)", ""]
    if "lift.gif" in files:
        lines += ["![run](lift.gif)", ""]
    return "\n".join(lines) + "\n"


def write_lift_outputs(res: LiftResult, out_dir: str | Path, with_gravity: LiftResult | None = None) -> list[Path]:
    """Write the run's files into ``out_dir`` atomically; returns their paths.

    ``res`` is the main run (the paper's load case in :func:`reproduce`); ``with_gravity``, when
    given, is reported beside it under ``"with_gravity"``.
    """
    summary = dict(res.summary)
    if with_gravity is not None:
        summary["with_gravity"] = with_gravity.summary
    runs = [res] + ([with_gravity] if with_gravity is not None else [])
    fps = res.config.sample_hz
    videos = run_outputs.two_camera_videos(res.frames, fps) if res.frames else []
    if with_gravity is not None and with_gravity.frames:
        videos.append(run_outputs.Video("lift_with_gravity.mp4", np.stack(with_gravity.frames), fps))
    wall = res.wall_time_s + (with_gravity.wall_time_s if with_gravity is not None else 0.0)
    return run_outputs.write_run_files(
        out_dir,
        summary=summary,
        timeseries_csv=_timeseries_csv(res),
        plot=lambda path: plot_lift(runs, path),
        videos=videos,
        report=lambda names: _report(summary, names),
        study="lifting_ball",
        config=res.config,
        wall_time_s=wall,
    )
