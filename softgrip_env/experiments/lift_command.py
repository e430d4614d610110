"""``softgrip lift``: the lifting-ball reproduction from the command line (both load cases, video, plots, report)."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from softgrip_env import units
from softgrip_env.experiments.lift_outputs import write_lift_outputs
from softgrip_env.experiments.lifting_ball import LiftConfig, reproduce
from softgrip_env.mjcf.finger_models import registry


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--pressure-kpa", type=float, default=20.0, help="chamber pressure (kPa)")
    parser.add_argument("--spacing-mm", type=float, default=30.0, help="radial spacing RS (mm)")
    parser.add_argument("--finger-model", choices=registry.names(), default=registry.DEFAULT_FINGER_MODEL)
    parser.add_argument("--actuation-file", default=None, help="fitted actuation JSON (default: the model's default)")
    parser.add_argument("--no-video", action="store_true", help="skip the MP4/GIF")
    parser.add_argument("--gravity-video", action="store_true", help="also film the run with gravity")
    parser.add_argument("--out", type=Path, default=Path("outputs/lift"), help="output folder")


def run_from_args(args: argparse.Namespace) -> int:
    cfg = LiftConfig(
        pressure_pa=args.pressure_kpa * units.KPA,
        spacing_m=args.spacing_mm * units.MM,
        finger_model=args.finger_model,
        actuation_file=args.actuation_file,
        render=not args.no_video,
    )
    paper, with_gravity = reproduce(cfg, render_gravity=args.gravity_video)
    for p in write_lift_outputs(paper, args.out, with_gravity):
        print(p)
    s, g = paper.summary, with_gravity.summary
    print(
        f"paper load case (no gravity): lifted={s['lifted']}, ball lift {s['ball_lift_mm']:.1f} mm, contact force "
        f"{np.round(s['contact_force_final_n'], 3).tolist()} N\n"
        f"with gravity: lifted={g['lifted']}, grip friction capacity {g['grip_friction_capacity_n']:.2f} N vs ball "
        f"weight {g['ball_weight_n']:.2f} N  ({paper.wall_time_s + with_gravity.wall_time_s:.1f} s)"
    )
    return 0
