"""The ``softgrip`` command: one subcommand per job, each a thin front end over a package function.

Every subcommand lives in a module that exposes ``add_arguments(parser)`` and
``run_from_args(args) -> int``; this file only lists them, so ``softgrip --help`` stays fast
and imports nothing heavy. Before any subcommand runs, ``MUJOCO_GL`` is chosen (``osmesa`` when
its library is installed, else ``egl``) unless the user has set it: mujoco reads it at import.
"""

from __future__ import annotations

import argparse
import ctypes.util
import importlib
import importlib.util
import os
import sys

from softgrip_env._version import __version__

# name -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "build-assets": (
        "softgrip_env.commands.build_assets",
        "write the generated MJCF scenes and finger meshes",
    ),
    "render": ("softgrip_env.commands.render", "render the fingers closing on the ball to an MP4"),
    "lift": (
        "softgrip_env.experiments.paper_lift_command",
        "the paper's lifting-ball case: ball free on the plate, mount fixed, MuJoCo beside the FEM (video, report)",
    ),
    "pick-up": (
        "softgrip_env.experiments.lift_command",
        "a pick-up demonstration: close on the ball and raise the mount (video, plots, report)",
    ),
    "study": (
        "softgrip_env.experiments.study_command",
        "parametric studies: static-ball (36 cases), lift-map",
    ),
    "calibrate": ("softgrip_env.calibration.command", "fit ActuationParams to FEM sweep files"),
    "rebuild": (
        "softgrip_env.pipeline.command",
        "regenerate the data derived from the FEM (fits, assets, task constants, result pages) where stale",
    ),
    "fem-sweep": (
        "softgrip_env.fem.sweep_command",
        "run an FEM chamber-pressure sweep (needs the fem extra)",
    ),
    "material-curves": (
        "softgrip_env.fem.material_command",
        "plot the Yeoh material's nominal stress curves",
    ),
    "fingertip": ("softgrip_env.experiments.fingertip", "the fluid-filled fingertip model (paper Figs. 5-7)"),
    "fit-fingertip-pad": (
        "softgrip_env.calibration.fingertip_pad_command",
        "fit the fingertip pad's contact law to the analytic fluid-finger model",
    ),
    "fingertip-validation": (
        "softgrip_env.experiments.fingertip_validation",
        "the fingertip model checked against a plane-strain FEM",
    ),
}


def choose_gl_backend() -> str:
    """Set ``MUJOCO_GL`` for offscreen rendering if the user has not, and return it."""
    if not os.environ.get("MUJOCO_GL"):
        os.environ["MUJOCO_GL"] = "osmesa" if ctypes.util.find_library("OSMesa") else "egl"
    return os.environ["MUJOCO_GL"]


def _parser(available: dict[str, tuple[str, str]]) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="softgrip", description="Soft pneumatic gripper simulation (softgrip_env).")
    parser.add_argument("--version", action="version", version=f"softgrip_env {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (_module, help_text) in available.items():
        sub.add_parser(name, help=help_text, add_help=False)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``softgrip`` console script."""
    argv = list(sys.argv[1:] if argv is None else argv)
    available = {n: c for n, c in COMMANDS.items() if importlib.util.find_spec(c[0]) is not None}
    top = _parser(available)
    if not argv or argv[0] not in available:
        args = top.parse_args(argv)  # prints help/version or the unknown-command error
        top.print_help()
        return 0 if args.command is None and not argv else 2
    name = argv[0]
    choose_gl_backend()
    module = importlib.import_module(available[name][0])
    parser = argparse.ArgumentParser(prog=f"softgrip {name}", description=available[name][1])
    module.add_arguments(parser)
    args = parser.parse_args(argv[1:])
    return int(module.run_from_args(args) or 0)


if __name__ == "__main__":
    raise SystemExit(main())
