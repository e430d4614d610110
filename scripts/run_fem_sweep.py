"""Run FEM pressure sweeps of the finger: one sweep (the ``softgrip fem-sweep`` options), the
shipped sets, or the coarse golden set that the tests re-run.

    python scripts/run_fem_sweep.py --spacing-mm 40 --mesh coarse --out outputs/fem_sweeps/rs40.csv
    python scripts/run_fem_sweep.py --shipped paper      # free, ball and free ball at RS 30/35/40
    python scripts/run_fem_sweep.py --shipped physical   # the same in calibration/fem_sweeps/physical
    python scripts/run_fem_sweep.py --golden             # tests/golden/fem (coarse mesh)

The paper's load case lives in ``calibration/fem_sweeps/`` (the files the fits and the study
read), the physical one in ``calibration/fem_sweeps/physical/``.

Each sweep writes its CSV and JSON sidecar atomically; a killed sweep resumes from its
checkpoint when started again with the same options.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("MKL_NUM_THREADS", "2")
os.environ.setdefault("OMP_NUM_THREADS", "2")

from softgrip_env.fem import sweep_command  # noqa: E402

SHIPPED_DIR = Path(__file__).resolve().parents[1] / "calibration" / "fem_sweeps"
GOLDEN_DIR = Path(__file__).resolve().parents[1] / "tests" / "golden" / "fem"
SHIPPED = (
    ("free", "bonded"),
    ("30", "bonded"),
    ("35", "bonded"),
    ("40", "bonded"),
    ("30", "free"),
    ("35", "free"),
    ("40", "free"),
)
"""The shipped sweeps of each load case: free bending, static ball and free ball per spacing."""

GOLDEN = (
    ("paper", "free", "bonded", "10,30"),
    ("paper", "30", "bonded", "30"),
    ("paper", "30", "free", "20,30"),
    ("physical", "free", "bonded", "10,30,60"),
    ("physical", "30", "free", "25"),
)
"""The coarse golden set: (load case, spacing, ball, pressures in kPa)."""


def shipped_dir(load_case: str) -> Path:
    """Where a load case's shipped sweeps live."""
    return SHIPPED_DIR if load_case == "paper" else SHIPPED_DIR / load_case


def golden_name(load_case: str, spacing: str, ball: str) -> str:
    """File name of one golden sweep."""
    kind = "free" if spacing == "free" else ("free_ball" if ball == "free" else "ball") + f"_rs{spacing}"
    return f"{load_case}_{kind}.csv"


def _run(args, load_case, spacing, ball, pressures, mesh, out) -> int:
    args.load_case, args.spacing_mm, args.ball = load_case, spacing, ball
    args.pressures_kpa, args.mesh, args.out = pressures, mesh, str(out)
    args.self_contact = args.gravity = args.base_plate = None
    return sweep_command.run_from_args(args)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sweep_command.add_arguments(parser)
    parser.add_argument(
        "--shipped",
        choices=("paper", "physical"),
        default=None,
        help="run one load case's seven shipped sweeps (5..60 kPa, default mesh) into calibration/fem_sweeps",
    )
    parser.add_argument("--golden", action="store_true", help="run the coarse golden set into tests/golden/fem")
    parser.add_argument("--only", default=None, help="with --shipped: a comma list of file names to run")
    args = parser.parse_args(argv)
    status = 0
    if args.golden:
        for load_case, spacing, ball, pressures in GOLDEN:
            out = GOLDEN_DIR / golden_name(load_case, spacing, ball)
            status = max(status, _run(args, load_case, spacing, ball, pressures, "coarse", out))
        return status
    if args.shipped is None:
        return sweep_command.run_from_args(args)
    only = None if args.only is None else set(args.only.split(","))
    for spacing, ball in SHIPPED:
        name = golden_name(args.shipped, spacing, ball).split("_", 1)[1]
        if only is not None and name not in only:
            continue
        out = shipped_dir(args.shipped) / name
        status = max(status, _run(args, args.shipped, spacing, ball, "5:60:5", "default", out))
    return status


if __name__ == "__main__":
    sys.exit(main())
