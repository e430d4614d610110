"""Benchmark the calibration of each finger model on the shipped FEM sweeps (target: <= 30 s on 2 cores).

python scripts/bench_calibration.py --out outputs/bench_calibration.json

Each model is fitted as its shipped fit is: to the four paper-case sweeps, and for a model that fits
the droop (``fits_self_weight``, the chain) also to the FEM self-weight record.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from softgrip_env import paths
from softgrip_env.calibration.data import read_self_weight, read_sweep
from softgrip_env.calibration.fit import FitConfig, fit_actuation
from softgrip_env.io_utils import atomic_write_json
from softgrip_env.mjcf.actuation import ActuationParams
from softgrip_env.mjcf.finger_models import registry
from softgrip_env.provenance import machine, provenance
from softgrip_env.sweep_format import SELF_WEIGHT_FILE

SWEEPS = ("free.csv", "ball_rs30.csv", "ball_rs35.csv", "ball_rs40.csv")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("outputs/bench_calibration.json"))
    args = ap.parse_args()
    sweeps = [read_sweep(paths.sweeps_dir() / name) for name in SWEEPS]
    result = {
        **provenance(),
        "machine": machine(),
        "load_average_1_5_15_before": list(os.getloadavg()),
        "models": {},
    }
    self_weight = read_self_weight(paths.sweeps_dir() / SELF_WEIGHT_FILE)
    for fm in registry.names():
        sw = self_weight if registry.get(fm).fits_self_weight else None
        cfg = FitConfig(finger_model=fm)
        r = fit_actuation(sweeps, ActuationParams(finger_model=fm), cfg, progress=False, self_weight=sw)
        result["models"][fm] = {
            "fit_time_s": r.fit_time_s,
            "iterations": r.iterations,
            "objective": r.objective,
            "self_weight": sw is not None,
        }
        print(f"{fm}: {r.fit_time_s:.1f} s, {r.iterations} iterations, objective {r.objective:.3g}")
    result["load_average_1_5_15_after"] = list(os.getloadavg())
    atomic_write_json(args.out, result)
    print(args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
