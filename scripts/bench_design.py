"""Benchmark the small design study (``coarse_study()``: 2 designs x 2 spacings) on Ray with 1 and 2 worker
processes side by side, from an empty cache each time, with the per-stage breakdown; the sequential
engine in this process is measured in the same run for reference.

python scripts/bench_design.py --out outputs/bench_design.json
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

from softgrip_env.designs.cache import DiskCache
from softgrip_env.designs.engines import RayEngine, SequentialEngine
from softgrip_env.designs.study import coarse_study, run_study
from softgrip_env.io_utils import atomic_write_json


def _run(engine, label: str, reference_rows) -> dict:
    with tempfile.TemporaryDirectory() as cache_dir:
        result = run_study(coarse_study(), engine, DiskCache(cache_dir))
    stages = {k: round(v["wall_s"], 3) for k, v in result.stages.items()}
    same = reference_rows is None or result.rows == reference_rows
    print(f"{label}: {result.wall_s:.2f} s (stages {stages}); table as the sequential one: {same}")
    return {"wall_s": result.wall_s, "stages": result.stages, "engine": result.engine, "same_table": same}, result.rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("outputs/bench_design.json"))
    args = ap.parse_args()
    import ray

    out: dict = {"cpu_count": os.cpu_count(), "load_average_1_5_15": list(os.getloadavg()), "runs": {}}
    out["runs"]["sequential"], rows = _run(SequentialEngine(progress=False), "sequential", None)
    for workers in (1, 2):
        # a fresh local instance per size, so each run starts its worker processes anew
        ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
        try:
            out["runs"][f"ray_{workers}_workers"], _ = _run(
                RayEngine(progress=False), f"ray, {workers} worker(s)", rows
            )
        finally:
            ray.shutdown()
    out["load_average_after_1_5_15"] = list(os.getloadavg())
    atomic_write_json(args.out, out)
    print(args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
