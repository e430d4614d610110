"""Benchmark the 36-case static-ball study on the MuJoCo backend (target: <= 10 s on 2 cores).

python scripts/bench_study.py --out outputs/bench_study.json
"""

from __future__ import annotations

import argparse
import os
import statistics
from pathlib import Path

from softgrip_env.experiments.parametric_study import StaticBallStudyConfig, run_static_ball_study
from softgrip_env.io_utils import atomic_write_json
from softgrip_env.mjcf.finger_models import registry
from softgrip_env.provenance import machine, provenance


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("outputs/bench_study.json"))
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    result = {**provenance(), "machine": machine(), "load_average_1_5_15": list(os.getloadavg()), "models": {}}
    for fm in registry.names():
        walls, onsets = [], None
        for _ in range(args.repeats):
            r = run_static_ball_study(StaticBallStudyConfig(finger_model=fm), progress=False)
            walls.append(r.wall_time_s)
            onsets = r.onset_kpa
        result["models"][fm] = {
            "cases": len(r.rows),
            "wall_s_median": statistics.median(walls),
            "wall_s_all": walls,
            "contact_onset_kpa": onsets,
        }
        print(f"{fm}: 36 cases in {statistics.median(walls):.2f} s (median of {args.repeats}); onset {onsets}")
    atomic_write_json(args.out, result)
    print(args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
