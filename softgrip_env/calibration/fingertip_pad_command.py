"""``softgrip fit-fingertip-pad``: fit the pad's contact law at one or more initial pressures, one file each."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from softgrip_env import paths, units
from softgrip_env.analytical.fluid_finger import DEFAULT_YOUNG_MODULUS_PA
from softgrip_env.calibration.fingertip_pad_files import SHIPPED_INITIAL_PRESSURES_PA, fitted_pad_name, write_fitted_pad
from softgrip_env.calibration.fingertip_pad_fit import (
    DEFAULT_MAX_LOAD_N,
    DEFAULT_N_LOADS,
    PadFitConfig,
    fit_fingertip_pad,
)
from softgrip_env.cli_args import ELASTOMER_YOUNG_MODULUS_RANGE_PA, integer, number
from softgrip_env.io_utils import OutputFiles
from softgrip_env.mjcf.actuation import MAX_PRESSURE_LIMIT_PA

MAX_LOAD_N = 1e3
"""Top of ``--max-load-n`` (N), the bound PadFitConfig puts on ``max_load_n``."""
N_LOADS_RANGE = (6, 200)
"""``--n-loads`` range (count), the bound PadFitConfig puts on ``n_loads``."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``softgrip fit-fingertip-pad``."""
    parser.add_argument(
        "--initial-pressure-kpa",
        type=number(0.0, MAX_PRESSURE_LIMIT_PA / units.KPA, "kPa"),
        action="append",
        default=None,
        help="initial fluid pressure (kPa), repeatable (default: the paper's 0, 5, 10 and 20)",
    )
    parser.add_argument(
        "--max-load-n",
        type=number(0.0, MAX_LOAD_N, "N", lo_open=True),
        default=DEFAULT_MAX_LOAD_N,
        help="top of the load range (N)",
    )
    parser.add_argument("--n-loads", type=integer(*N_LOADS_RANGE), default=DEFAULT_N_LOADS, help="loads in the fit")
    parser.add_argument(
        "--young-modulus-mpa",
        type=number(
            ELASTOMER_YOUNG_MODULUS_RANGE_PA[0] / units.MPA, ELASTOMER_YOUNG_MODULUS_RANGE_PA[1] / units.MPA, "MPa"
        ),
        default=DEFAULT_YOUNG_MODULUS_PA / units.MPA,
        help="wall Young's modulus of the analytic model (MPa)",
    )
    parser.add_argument(
        "--out-dir",
        type=Path,
        default=None,
        help="folder of the fitted files (default: calibration/fitted/); existing files are never overwritten",
    )


def run_from_args(args: argparse.Namespace) -> int:
    """Run ``softgrip fit-fingertip-pad``: one fitted file per initial pressure."""
    pressures_kpa = args.initial_pressure_kpa or [p / units.KPA for p in SHIPPED_INITIAL_PRESSURES_PA]
    out_dir = args.out_dir if args.out_dir is not None else paths.fitted_dir()
    configs = [
        PadFitConfig(
            initial_pressure_pa=p * units.KPA,
            max_load_n=args.max_load_n,
            n_loads=args.n_loads,
            young_modulus_pa=args.young_modulus_mpa * units.MPA,
        )
        for p in pressures_kpa
    ]
    targets = [out_dir / fitted_pad_name(c.initial_pressure_pa) for c in configs]
    existing = [str(t) for t in targets if t.exists()]
    if existing:
        raise ValueError(f"--out-dir: {existing} exist; fitted files never change, use another --out-dir")
    summary = []
    # all the pressures' files are one output set: a killed run leaves none of them, so a rerun
    # is not refused for files it wrote itself
    with OutputFiles(out_dir, "fingertip_pad", flag="--out-dir") as stage:
        results = [fit_fingertip_pad(cfg) for cfg in configs]
        for result, target in zip(results, targets, strict=True):
            write_fitted_pad(result, stage / target.name)
    for cfg, target, result in zip(configs, targets, results, strict=True):
        err = result.error_summary()
        summary.append(
            {
                "out": str(target),
                "initial_pressure_kpa": cfg.initial_pressure_pa / units.KPA,
                "fit_duration_s": round(result.fit_duration_s, 2),
                "max_abs_error_um": err["max_abs_m"] / 1e-6,
                "max_rel_error": err["max_rel"],
            }
        )
    print(json.dumps(summary, indent=2))
    return 0
