"""``softgrip study static-ball | lift-map``: run a study and write its folder (CSV, JSON, plots, report, manifest).

Every option given is used or refused: an option that does not apply to the chosen study or
backend (``--backend``, ``--fem-mesh`` or ``--fem-sweeps`` for the lift map, ``--fem-*`` for the
MuJoCo backend, ``--gravity``, ``--finger-model`` or ``--actuation-file`` for the FEM backend)
ends the command with status 2 and a message naming it.
"""

from __future__ import annotations

import argparse
import csv
import io
from dataclasses import replace
from pathlib import Path

import numpy as np

from softgrip_env import units
from softgrip_env.cli_args import text_file_flag
from softgrip_env.experiments.common import max_pressure_pa
from softgrip_env.experiments.lift_map import LiftMapConfig, run_lift_map
from softgrip_env.experiments.manifest import write_manifest
from softgrip_env.experiments.parametric_study import StaticBallStudyConfig, run_static_ball_study
from softgrip_env.experiments.study_outputs import FEM_WORK_DIR, STUDY_FILES, write_study_outputs
from softgrip_env.io_utils import OutputFolder, atomic_save_png, atomic_write_text
from softgrip_env.mjcf.finger_models import registry

LIFT_MAP_FILES = ("lift_map.csv", "min_lift_pressure.csv", "lift_map.png", "manifest.json")
"""The output set of the lift map."""


def write_lift_map_outputs(result, out_dir: str | Path) -> list[Path]:
    """lift_map.csv, min_lift_pressure.csv, lift_map.png (heat map), manifest.json."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cols = ["spacing_mm", "ball_diameter_mm", "pressure_kpa", "applicable", "lifted", "ball_lift_mm", "contact"]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in result.rows:
        w.writerow(["" if r[c] is None else (f"{r[c]:.6g}" if isinstance(r[c], float) else r[c]) for c in cols])
    written = [atomic_write_text(out / "lift_map.csv", buf.getvalue())]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["spacing_mm", "ball_diameter_mm", "min_lift_pressure_kpa"])
    for (s, d), p in sorted(result.min_pressure_kpa.items()):
        w.writerow([f"{s:g}", f"{d:g}", "" if p is None else f"{p:g}"])
    written.append(atomic_write_text(out / "min_lift_pressure.csv", buf.getvalue()))
    written.append(_plot_lift_map(result, out / "lift_map.png"))
    files = [p.name for p in written] + ["manifest.json"]
    written.append(write_manifest(out, "lift_map", result.config, result.wall_time_s, files))
    return written


def _plot_lift_map(result, path: Path) -> Path:
    # matplotlib is the optional plot extra: imported only when a plot is drawn
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # matplotlib: the plot extra

    cfg = result.config
    s_mm = [s / units.MM for s in cfg.spacings_m]
    d_mm = [d / units.MM for d in cfg.ball_diameters_m]
    grid = np.full((len(d_mm), len(s_mm)), np.nan)
    for (s, d), p in result.min_pressure_kpa.items():
        if p is not None:
            grid[d_mm.index(d), s_mm.index(s)] = p
    not_applicable = {(r["spacing_mm"], r["ball_diameter_mm"]) for r in result.rows if not r["applicable"]}
    fig, ax = plt.subplots(figsize=(6, 4.5))
    im = ax.imshow(grid, origin="lower", cmap="viridis", aspect="auto")
    ax.set_xticks(range(len(s_mm)), [f"{s:g}" for s in s_mm])
    ax.set_yticks(range(len(d_mm)), [f"{d:g}" for d in d_mm])
    ax.set_xlabel("radial spacing RS (mm)")
    ax.set_ylabel("steel ball diameter (mm)")
    for i in range(len(d_mm)):
        for j in range(len(s_mm)):
            pair = (round(s_mm[j], 6), round(d_mm[i], 6))
            txt = "n/a" if pair in not_applicable else ("no lift" if np.isnan(grid[i, j]) else f"{grid[i, j]:g}")
            ax.text(j, i, txt, ha="center", va="center", color="w" if not np.isnan(grid[i, j]) else "k", fontsize=9)
    fig.colorbar(im, ax=ax, label="minimum lifting pressure (kPa)")
    ax.set_title(f"Minimum pressure that lifts the ball ({cfg.finger_model} finger)", fontsize=10)
    fig.tight_layout()
    atomic_save_png(fig, path, dpi=110)
    plt.close(fig)
    return path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("which", choices=("static-ball", "lift-map"), help="the study to run")
    parser.add_argument(
        "--finger-model",
        choices=registry.names(),
        default=None,
        help=f"MuJoCo finger model (default: {registry.DEFAULT_FINGER_MODEL})",
    )
    parser.add_argument("--backend", choices=("mujoco", "fem"), default=None, help="static-ball only (default: mujoco)")
    parser.add_argument(
        "--fem-mesh", choices=("coarse", "default", "fine"), default=None, help="FEM backend (default: default)"
    )
    parser.add_argument(
        "--fem-sweeps",
        type=Path,
        default=None,
        help="FEM backend: read ball_rs<RS>.csv sweeps from this folder instead of solving",
    )
    parser.add_argument(
        "--gravity",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="include gravity (MuJoCo only; static-ball default: off, as in the paper's study; lift-map default: on)",
    )
    parser.add_argument(
        "--actuation-file", default=None, help="fitted actuation JSON, MuJoCo only (default: the model's default)"
    )
    parser.add_argument(
        "--out", type=Path, default=None, help="output folder (default: outputs/study/<study>_<backend>)"
    )


_FLAGS = {
    "backend": "--backend",
    "fem_mesh": "--fem-mesh",
    "fem_sweeps": "--fem-sweeps",
    "gravity": "--gravity/--no-gravity",
    "finger_model": "--finger-model",
    "actuation_file": "--actuation-file",
}
_NOT_FOR = {
    ("lift-map", None): ("the lift map", ("backend", "fem_mesh", "fem_sweeps")),
    ("static-ball", "mujoco"): ("the static-ball study with the MuJoCo backend", ("fem_mesh", "fem_sweeps")),
    ("static-ball", "fem"): (
        "the static-ball study with the FEM backend",
        ("gravity", "finger_model", "actuation_file"),
    ),
}


def _refused_option(args: argparse.Namespace) -> str | None:
    """The message for the first option given that does not apply, or None."""
    key = ("lift-map", None) if args.which == "lift-map" else ("static-ball", args.backend or "mujoco")
    what, dests = _NOT_FOR[key]
    for dest in dests:
        if getattr(args, dest) is not None:
            return f"{_FLAGS[dest]} does not apply to {what}"
    return None


def run_from_args(args: argparse.Namespace) -> int:
    """Run the study; bad options raise ``ValueError`` (status 2 at the CLI boundary)."""
    refused = _refused_option(args)
    if refused is not None:
        raise ValueError(refused)
    finger_model = args.finger_model or registry.DEFAULT_FINGER_MODEL
    if args.actuation_file is not None:
        with text_file_flag("--actuation-file", args.actuation_file):
            max_pressure_pa(args.actuation_file, finger_model)
    if args.fem_sweeps is not None and not args.fem_sweeps.is_dir():
        raise ValueError(f"--fem-sweeps={args.fem_sweeps} is not a folder: give the folder holding ball_rs<RS>.csv")
    if args.which == "static-ball":
        backend = args.backend or "mujoco"
        cfg = StaticBallStudyConfig(
            backend=backend,
            finger_model=finger_model,
            actuation_file=args.actuation_file,
            fem_mesh=args.fem_mesh or "default",
            fem_sweeps_dir=None if args.fem_sweeps is None else str(args.fem_sweeps),
            gravity=bool(args.gravity),
        )
        tag = finger_model if backend == "mujoco" else "fem"
        out = args.out or Path("outputs/study") / f"static_ball_{tag}"
        # The FEM backend solves its sweeps into the target's fem_sweeps/ folder, in place, so that
        # their checkpoints survive a kill; the folder is carried into the new output set.
        keep = (FEM_WORK_DIR,) if backend == "fem" and args.fem_sweeps is None else ()
        folder = OutputFolder(out, STUDY_FILES, keep=keep, command="softgrip study static-ball")
        with folder as stage:
            work_dir = folder.target / FEM_WORK_DIR if keep else None
            result = run_static_ball_study(cfg, work_dir=work_dir)
            names = [p.name for p in write_study_outputs(result, stage, report_dir=folder.target)]
        for name in names:
            print(out / name)
        print(f"contact onset (kPa): {result.onset_kpa}  ({result.wall_time_s:.2f} s)")
        return 0

    map_cfg = LiftMapConfig(finger_model=finger_model, actuation_file=args.actuation_file)
    if args.gravity is not None:
        map_cfg = replace(map_cfg, run=replace(map_cfg.lift_run, gravity=args.gravity))
    out = args.out or Path("outputs/study") / f"lift_map_{finger_model}"
    with OutputFolder(out, LIFT_MAP_FILES, command="softgrip study lift-map") as stage:
        map_result = run_lift_map(map_cfg)
        names = [p.name for p in write_lift_map_outputs(map_result, stage)]
    for name in names:
        print(out / name)
    return 0
