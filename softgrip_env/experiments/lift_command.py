"""``softgrip pick-up``: a pick-up demonstration: close on the ball, then raise the mount (video, plots, report).

With gravity on by default and the LiftingBall task's foam ball (``--ball-density-kg-m3 7850``
gives the paper's steel ball, which these soft fingers cannot carry against gravity), or with
``--no-gravity`` in the paper's static load case. The paper's own lifting-ball case, with the
mount fixed, is ``softgrip lift`` (:mod:`softgrip_env.experiments.paper_lift_command`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from softgrip_env import units
from softgrip_env.cli_args import check_flag, number, spacing_range_m, text_file_flag
from softgrip_env.envs.lifting_ball import DEFAULT_BALL_DENSITY_KG_M3
from softgrip_env.experiments.common import max_pressure_pa
from softgrip_env.experiments.lift_outputs import LIFT_FILES, write_lift_outputs
from softgrip_env.experiments.lifting_ball import LiftConfig, run_lift
from softgrip_env.io_utils import OutputFolder
from softgrip_env.mjcf.actuation import MAX_PRESSURE_LIMIT_PA
from softgrip_env.mjcf.finger_models import registry


def add_case_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags of a run's case, shared with ``softgrip lift``: pressure, spacing, finger model and
    actuation file (the paper's 20 kPa and RS 30 mm by default)."""
    lo_m, hi_m = spacing_range_m()
    parser.add_argument(
        "--pressure-kpa",
        type=number(0.0, MAX_PRESSURE_LIMIT_PA / units.KPA, "kPa"),
        default=20.0,
        help="chamber pressure (kPa; the paper's 20), up to the actuation's max_pressure_pa",
    )
    parser.add_argument(
        "--spacing-mm",
        type=number(lo_m / units.MM, hi_m / units.MM, "mm", lo_open=True),
        default=30.0,
        help="radial spacing RS (mm; the paper's 30)",
    )
    parser.add_argument("--finger-model", choices=registry.names(), default=registry.DEFAULT_FINGER_MODEL)
    parser.add_argument("--actuation-file", default=None, help="fitted actuation JSON (default: the model's default)")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_case_arguments(parser)
    parser.add_argument(
        "--ball-density-kg-m3",
        type=number(10.0, 25000.0, "kg/m^3"),
        default=DEFAULT_BALL_DENSITY_KG_M3,
        help="ball density (kg/m^3; default: the LiftingBall task's foam ball; 7850: the paper's steel)",
    )
    parser.add_argument("--no-gravity", action="store_true", help="the paper's static load case: no gravity load")
    parser.add_argument("--no-video", action="store_true", help="skip the MP4/GIF")
    parser.add_argument("--out", type=Path, default=Path("outputs/pick_up"), help="output folder")


def check_pressure_flag(flag: str, pressure_kpa: float, actuation_file: str | None, finger_model: str) -> None:
    """Refuse a pressure above the ``max_pressure_pa`` of the actuation a run builds (message in kPa).

    Reading the actuation file here also refuses a file that is not JSON text before anything runs.
    """
    with text_file_flag("--actuation-file", actuation_file):
        limit_kpa = max_pressure_pa(actuation_file, finger_model) / units.KPA
    source = actuation_file or f"the {finger_model} model's default actuation"
    check_flag(flag, pressure_kpa, 0.0, limit_kpa, "kPa", why=f"max_pressure_pa of {source}")


def run_from_args(args: argparse.Namespace) -> int:
    check_pressure_flag("--pressure-kpa", args.pressure_kpa, args.actuation_file, args.finger_model)
    cfg = LiftConfig(
        pressure_pa=args.pressure_kpa * units.KPA,
        spacing_m=args.spacing_mm * units.MM,
        finger_model=args.finger_model,
        actuation_file=args.actuation_file,
        render=not args.no_video,
        gravity=not args.no_gravity,
        ball_density_kg_m3=args.ball_density_kg_m3,
    )
    with OutputFolder(args.out, LIFT_FILES, command="softgrip pick-up") as stage:
        res = run_lift(cfg)
        names = [p.name for p in write_lift_outputs(res, stage)]
    for name in names:
        print(Path(args.out) / name)
    s = res.summary
    text = (
        f"{s['load_case']}: lifted={s['lifted']}, ball lift {s['ball_lift_mm']:.1f} mm, contact force "
        f"{np.round(s['contact_force_final_n'], 3).tolist()} N"
    )
    if cfg.gravity:
        text += (
            f", grip friction capacity {s['grip_friction_capacity_n']:.2f} N vs ball weight {s['ball_weight_n']:.2f} N"
        )
    print(f"{text}  ({res.wall_time_s:.1f} s)")
    return 0
