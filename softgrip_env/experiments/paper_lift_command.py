"""``softgrip lift``: the paper's lifting-ball case (ball free on the plate, mount fixed), MuJoCo beside the FEM.

Runs the case without gravity (the paper's static analysis, filmed) and with gravity, each beside
the shipped FEM free-ball sweep of the matching load case, and writes ``lift.json``,
``lift_timeseries.csv``, ``lift_plots.png``, ``lift.mp4``/``lift.gif``, ``report.md`` and
``manifest.json`` (:mod:`softgrip_env.experiments.free_ball_outputs`) as one output set. The
mount-raising run is ``softgrip pick-up`` (:mod:`softgrip_env.experiments.lift_command`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from softgrip_env import units
from softgrip_env.experiments.free_ball import FreeBallConfig, reproduce_paper_lift
from softgrip_env.experiments.free_ball_outputs import CASE_LABELS, PAPER_LIFT_FILES, write_paper_lift_outputs
from softgrip_env.experiments.lift_command import add_case_arguments, check_pressure_flag
from softgrip_env.io_utils import OutputFolder


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_case_arguments(parser)
    parser.add_argument("--no-video", action="store_true", help="skip the MP4/GIF")
    parser.add_argument("--out", type=Path, default=Path("outputs/lift"), help="output folder")


def run_from_args(args: argparse.Namespace) -> int:
    check_pressure_flag("--pressure-kpa", args.pressure_kpa, args.actuation_file, args.finger_model)
    cfg = FreeBallConfig(
        pressure_pa=args.pressure_kpa * units.KPA,
        spacing_m=args.spacing_mm * units.MM,
        finger_model=args.finger_model,
        actuation_file=args.actuation_file,
        render=not args.no_video,
    )
    with OutputFolder(args.out, PAPER_LIFT_FILES, command="softgrip lift") as stage:
        cmp = reproduce_paper_lift(cfg)
        names = [p.name for p in write_paper_lift_outputs(cmp, stage)]
    for name in names:
        print(Path(args.out) / name)
    for case, row in cmp.table().items():
        m, f = row["mujoco"], row["fem"]
        if f.get("available"):
            fem_text = f"FEM rise {f['ball_rise_mm']:.4f} mm, lifted={f['lifted']}"
        else:
            fem_text = f"FEM: {f['reason']}"
        print(f"{CASE_LABELS[case]}: MuJoCo rise {m['ball_rise_mm']:.4f} mm, lifted={m['lifted']}; {fem_text}")
    return 0
