"""The ``softgrip`` command: one subcommand per job, each a thin front end over a package function.

Every subcommand lives in a module that exposes ``add_arguments(parser)`` and
``run_from_args(args) -> int``; this file only lists them, so ``softgrip --help`` stays fast
and imports nothing heavy. Before any subcommand runs, ``MUJOCO_GL`` is chosen (``osmesa`` when
its library is installed, else ``egl``) unless the user has set it: mujoco reads it at import.

:func:`main` is the one error boundary of every subcommand; whatever goes wrong ends in one
line on stderr, ``softgrip CMD: ...``, and an exit status:

====  =====================================================================================
0     success
1     an I/O failure (the line names the path and the cause), a diverged simulation, or an
      unexpected error (its type and message, with a hint to rerun with ``--debug``)
2     bad input: a flag's value (named, in the flag's unit, with the valid range), a file's
      content, or options that do not go together
3     ``fem-sweep`` only: Newton did not converge (the checkpoint keeps the progress)
130   interrupted (Ctrl-C); the output of the run is not left half written
====  =====================================================================================

``--debug`` (before or after the subcommand) or ``SOFTGRIP_DEBUG=1`` shows the traceback instead.
"""

from __future__ import annotations

import argparse
import ctypes.util
import importlib
import importlib.util
import os
import sys
from collections.abc import Callable
from typing import NoReturn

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
    "validate": (
        "softgrip_env.experiments.validate_command",
        "the fitted fingers against FEM cases no fit used (report, plot, JSON)",
    ),
    "rebuild": (
        "softgrip_env.pipeline.command",
        "regenerate the data derived from the FEM (fits, assets, task constants, result pages) where stale",
    ),
    "design-study": (
        "softgrip_env.designs.command",
        "designs through FEM sweeps, fit and grasp evaluation, sequentially or on Ray (table, plots)",
    ),
    "design-optimize": (
        "softgrip_env.designs.optimize_command",
        "search finger designs with Optuna for grip capacity under a stress limit, confirmed on the default mesh",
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


DEBUG_ENV = "SOFTGRIP_DEBUG"
"""Set to 1 to see the traceback of a failure instead of its one-line report."""


class UsageError(Exception):
    """A command line that does not parse; the message is argparse's."""


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors reach :func:`main` as :class:`UsageError` (one line, status 2)."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(message)


def _parser(available: dict[str, tuple[str, str]]) -> argparse.ArgumentParser:
    parser = _Parser(prog="softgrip", description="Soft pneumatic gripper simulation (softgrip_env).")
    parser.add_argument("--version", action="version", version=f"softgrip_env {__version__}")
    parser.add_argument("--debug", action="store_true", help=f"show tracebacks (or set {DEBUG_ENV}=1)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (_module, help_text) in available.items():
        sub.add_parser(name, help=help_text, add_help=False)
    return parser


def describe_failure(exc: BaseException) -> tuple[str, int]:
    """The one-line report and the exit status of an exception that ended a command."""
    try:
        from softgrip_env.mjcf.control import SimulationUnstable  # mujoco loads only when a command runs
    except ImportError:  # mujoco itself failed to load: that is the failure reported below
        SimulationUnstable = None  # type: ignore[assignment,misc]

    if isinstance(exc, KeyboardInterrupt):
        return "interrupted; nothing of this run was put in place of earlier output", 130
    if isinstance(exc, UsageError):
        return f"error: {exc}", 2
    if isinstance(exc, OSError):
        where = exc.filename if exc.filename is not None else None
        cause = exc.strerror or str(exc)
        if where is None:
            return f"error: {cause}", 1
        also = f" -> {exc.filename2}" if exc.filename2 is not None else ""
        return f"error: {where}{also}: {cause}", 1
    if SimulationUnstable is not None and isinstance(exc, SimulationUnstable):
        return f"error: the simulation diverged: {exc}", 1
    if isinstance(exc, ValueError):
        return f"error: {exc}", 2
    if isinstance(exc, ModuleNotFoundError):
        return f"error: {exc}; install the optional extra that provides it (see the README)", 1
    return f"error: {type(exc).__name__}: {exc} (rerun with --debug for the traceback)", 1


def _one_line(text: str) -> str:
    return " ".join(text.split())


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``softgrip`` console script; returns the exit status (module docstring)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = debug_requested()
    while argv and argv[0] == "--debug":
        debug = True
        argv = argv[1:]
    available = {n: c for n, c in COMMANDS.items() if importlib.util.find_spec(c[0]) is not None}
    top = _parser(available)
    if not argv or argv[0] not in available:
        try:
            args = top.parse_args(argv)  # prints help/version or reports the unknown command
        except UsageError as exc:
            print(f"softgrip: error: {_one_line(str(exc))} (softgrip --help lists them)", file=sys.stderr)
            return 2
        top.print_help()
        return 0 if args.command is None and not argv else 2
    name = argv[0]
    prog = f"softgrip {name}"

    def run() -> int:
        nonlocal debug
        choose_gl_backend()
        module = importlib.import_module(available[name][0])
        parser = _Parser(prog=prog, description=available[name][1])
        module.add_arguments(parser)
        parser.add_argument("--debug", action="store_true", help=f"show tracebacks (or set {DEBUG_ENV}=1)")
        try:
            args = parser.parse_args(argv[1:])
        except UsageError as exc:
            print(f"{prog}: error: {_one_line(str(exc))} (see {prog} --help)", file=sys.stderr)
            return 2
        debug = debug or args.debug
        return int(module.run_from_args(args) or 0)

    return run_guarded(prog, run, debug=lambda: debug)


def debug_requested() -> bool:
    """True when ``SOFTGRIP_DEBUG`` asks for tracebacks."""
    return os.environ.get(DEBUG_ENV, "") not in ("", "0")


def run_guarded(prog: str, func: Callable[[], int], *, debug: Callable[[], bool] = debug_requested) -> int:
    """Run ``func`` inside the error boundary: its status, or the one-line report's (module docstring).

    ``debug`` is asked after a failure whether to let the exception through instead (its
    traceback); scripts that front a command use this with the default, the environment variable.
    """
    try:
        return func()
    except (Exception, KeyboardInterrupt) as exc:
        if debug():
            raise
        line, status = describe_failure(exc)
        print(f"{prog}: {_one_line(line)}", file=sys.stderr)
        return status


if __name__ == "__main__":
    raise SystemExit(main())
