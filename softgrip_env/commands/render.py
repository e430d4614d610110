"""``softgrip render``: the fingers closing on the ball, rendered offscreen to an MP4 (or GIF)."""

from __future__ import annotations

import argparse
from pathlib import Path

import mujoco
import numpy as np
from tqdm import tqdm

from softgrip_env import units
from softgrip_env.cli_args import check_flag, number, spacing_range_m
from softgrip_env.geometry.gripper import GripperGeometry
from softgrip_env.io_utils import OutputFiles, check_writable_file
from softgrip_env.mjcf.actuation import MAX_PRESSURE_LIMIT_PA, default_actuation
from softgrip_env.mjcf.builder import build_model
from softgrip_env.mjcf.control import set_chamber_pressures, step_checked
from softgrip_env.mjcf.finger_models import registry
from softgrip_env.mjcf.queries import GripperQueries
from softgrip_env.render import FrameRenderer, write_video


def render_closing(
    out: Path,
    *,
    scene: str = "static_ball",
    finger_model: str = registry.DEFAULT_FINGER_MODEL,
    spacing_m: float = 0.030,
    pressure_pa: float = 60e3,
    duration_s: float = 2.0,
    fps: float = 30.0,
    cameras: tuple[str, ...] = ("front", "side"),
    width: int = 640,
    height: int = 480,
) -> Path:
    """Ramp every chamber from 0 to ``pressure_pa`` over the first half of the clip and record it."""

    model = build_model(GripperGeometry(radial_spacing_m=spacing_m), finger_model=finger_model, scene=scene)
    data = mujoco.MjData(model)
    q = GripperQueries(model)
    mujoco.mj_forward(model, data)
    n_frames = int(round(duration_s * fps))
    steps_per_frame = max(1, int(round(1.0 / (fps * model.opt.timestep))))
    frames = []
    with FrameRenderer(model, width, height) as r:
        for k in tqdm(range(n_frames), desc="render", unit="frame"):
            ramp = min(1.0, k / max(1, n_frames // 2))
            set_chamber_pressures(model, data, ramp * pressure_pa, q)
            step_checked(model, data, steps_per_frame)
            frames.append(r.rgb_tiled(data, cameras))
    return write_video(np.stack(frames), out, fps)


MAX_DURATION_S = 20.0
"""Longest clip (s): the frames are held in memory before encoding, 600 frames of two 640x480
views at 30 fps (about 1.1 GB)."""

VIDEO_SUFFIXES = (".mp4", ".gif")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    lo_m, hi_m = spacing_range_m()
    parser.add_argument("--scene", choices=("free", "static_ball", "lifting_ball"), default="static_ball")
    parser.add_argument("--finger-model", choices=registry.names(), default=registry.DEFAULT_FINGER_MODEL)
    parser.add_argument(
        "--spacing-mm",
        type=number(lo_m / units.MM, hi_m / units.MM, "mm", lo_open=True),
        default=30.0,
        help="radial spacing RS (mm)",
    )
    parser.add_argument(
        "--pressure-kpa",
        type=number(0.0, MAX_PRESSURE_LIMIT_PA / units.KPA, "kPa"),
        default=60.0,
        help="final chamber pressure (kPa), up to the finger model's max_pressure_pa",
    )
    parser.add_argument("--duration-s", type=number(0.1, MAX_DURATION_S, "s"), default=2.0, help="clip length (s)")
    parser.add_argument("--out", type=Path, default=Path("outputs/render/closing.mp4"), help="MP4 or GIF path")


def run_from_args(args: argparse.Namespace) -> int:
    limit_kpa = default_actuation(args.finger_model).max_pressure_pa / units.KPA
    check_flag(
        "--pressure-kpa", args.pressure_kpa, 0.0, limit_kpa, "kPa", why=f"max_pressure_pa of {args.finger_model}"
    )
    if args.out.suffix.lower() not in VIDEO_SUFFIXES:
        raise ValueError(f"--out={args.out} is invalid: the file must end in one of {VIDEO_SUFFIXES}")
    out = check_writable_file(args.out, "--out")
    with OutputFiles(out.parent, out.name) as stage:
        render_closing(
            stage / out.name,
            scene=args.scene,
            finger_model=args.finger_model,
            spacing_m=args.spacing_mm * units.MM,
            pressure_pa=args.pressure_kpa * units.KPA,
            duration_s=args.duration_s,
        )
    print(args.out)
    return 0
