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
from softgrip_env.experiments.lifting_ball import LiftResult
from softgrip_env.experiments.manifest import write_manifest
from softgrip_env.io_utils import atomic_save_png, atomic_write_json, atomic_write_text
from softgrip_env.render import write_video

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
    w.writerow(
        [
            "time_s",
            "pressure_cmd_kpa",
            "pressure0_kpa",
            "pressure1_kpa",
            "pressure2_kpa",
            "contact_force0_n",
            "contact_force1_n",
            "contact_force2_n",
            "contact_net_force0_n",
            "contact_net_force1_n",
            "contact_net_force2_n",
            "ball_height_above_plate_mm",
            "ball_dz_mm",
            "mount_lift_mm",
            "finger_max_deformation_mm",
        ]
    )
    for k in range(len(res.time_s)):
        w.writerow(
            [
                f"{res.time_s[k]:.4f}",
                f"{res.pressure_cmd_pa[k] / units.KPA:.4f}",
                *(f"{v / units.KPA:.4f}" for v in res.pressure_pa[k]),
                *(f"{v:.5f}" for v in res.contact_force_n[k]),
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
    # matplotlib is the optional plot extra: imported only when a plot is drawn
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(7.5, 8.5), sharex=True)
    base = results[0]
    axes[0].plot(base.time_s, base.pressure_cmd_pa / units.KPA, "k--", label="command")
    for i in range(base.pressure_pa.shape[1]):
        axes[0].plot(base.time_s, base.pressure_pa[:, i] / units.KPA, label=f"finger {i}")
    axes[0].set_ylabel("chamber pressure (kPa)")
    for res, style in zip(results, ("-", ":"), strict=False):
        case = "with gravity" if res.config.gravity else "paper load case (no gravity)"
        axes[1].plot(res.time_s, res.contact_force_n.sum(axis=1), style, label=f"sum of 3 fingers, {case}")
        axes[2].plot(res.time_s, res.ball_height_m / units.MM, style, label=f"ball above plate, {case}")
    axes[1].set_ylabel("contact normal force (N)")
    axes[2].plot(base.time_s, base.mount_lift_m / units.MM, "--", color="grey", label="mount lift")
    axes[2].axhline(base.config.success_height_m / units.MM, color="grey", lw=0.8, ls=":", label="lifted threshold")
    axes[2].set_ylabel("height (mm)")
    axes[2].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    c = base.config
    fig.suptitle(f"Lifting ball: {c.pressure_pa / units.KPA:g} kPa, RS {c.spacing_m / units.MM:g} mm, {c.finger_model}")
    fig.tight_layout()
    atomic_save_png(fig, path, dpi=110)
    plt.close(fig)
    return path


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
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary = dict(res.summary)
    if with_gravity is not None:
        summary["with_gravity"] = with_gravity.summary
    written = [
        atomic_write_json(out / "lift.json", summary),
        atomic_write_text(out / "lift_timeseries.csv", _timeseries_csv(res)),
    ]
    runs = [res] + ([with_gravity] if with_gravity is not None else [])
    try:
        written.append(plot_lift(runs, out / "lift_plots.png"))
    except ImportError as exc:
        raise RuntimeError("the lift plots need matplotlib: pip install 'softgrip-env[plot]'") from exc
    if res.frames or (with_gravity is not None and with_gravity.frames):
        fps = res.config.sample_hz
        if res.frames:
            frames = np.stack(res.frames)
            written.append(write_video(frames, out / "lift.mp4", fps))
            written.append(write_video(frames[:, ::2, ::2], out / "lift.gif", fps))
        if with_gravity is not None and with_gravity.frames:
            written.append(write_video(np.stack(with_gravity.frames), out / "lift_with_gravity.mp4", fps))
    names_ = [p.name for p in written] + ["report.md", "manifest.json"]
    written.append(atomic_write_text(out / "report.md", _report(summary, names_)))
    wall = res.wall_time_s + (with_gravity.wall_time_s if with_gravity is not None else 0.0)
    written.append(write_manifest(out, "lifting_ball", res.config, wall, names_))
    return written
