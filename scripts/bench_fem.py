"""Benchmark the FEM sweeps: wall time, dofs, Newton iterations per step, peak memory, solver.

    python scripts/bench_fem.py                      # free + RS 30/35/40 at the default mesh
    python scripts/bench_fem.py --mesh coarse --cases free,40 --out outputs/bench_fem_coarse.json
    python scripts/bench_fem.py --load-cases paper,physical --cases free,30,fb30 --baseline ../old

Cases: ``free``, a spacing in mm (the static ball) or ``fb<RS>`` (the free ball). With
``--baseline DIR`` (another checkout of the project) each paper-case sweep is also run with that
tree's code, in the same invocation, so that the speed of two versions is compared side by side
on one machine state.

Each sweep runs in its own Python process, so that its peak resident memory
(``resource.getrusage``) is its own. The JSON (default ``outputs/bench_fem.json``) holds per
sweep: total and set-up wall time, assembly and linear-solve time, dofs, Newton iterations and
wall time per pressure, peak RSS and the linear solver backend; and the machine (cores, load
average before and after, thread settings) and the speed targets (free sweep
<= 180 s, each ball sweep <= 300 s on 2 cores).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

os.environ.setdefault("MKL_NUM_THREADS", "2")
os.environ.setdefault("OMP_NUM_THREADS", "2")

TARGET_S = {"free": 180.0, "ball": 300.0}


def _worker(case: str, mesh: str, load_case: str = "paper") -> dict:
    from softgrip_env import units
    from softgrip_env.fem.sweep_config import SweepConfig
    from softgrip_env.fem.sweep_runner import run_pressure_sweep

    ball = "free" if case.startswith("fb") else "bonded"
    rs = case[2:] if case.startswith("fb") else case
    spacing = None if rs == "free" else float(rs) * units.MM
    t0 = time.perf_counter()
    result = run_pressure_sweep(SweepConfig.for_load_case(load_case, radial_spacing_m=spacing, mesh=mesh, ball=ball))
    wall = time.perf_counter() - t0
    rows = result.csv_rows()
    return {
        "case": case,
        "load_case": load_case,
        "mesh": mesh,
        "wall_s": wall,
        "setup_s": result.setup_s,
        "assembly_s": result.assembly_s,
        "linear_solve_s": result.linear_solve_s,
        "solver_backend": result.solver_backend,
        "n_dofs": result.mesh_info["n_dofs"],
        "n_free_dofs": result.mesh_info["n_free_dofs"],
        "n_elements": result.mesh_info["n_elements"],
        "tangent_nonzeros": result.mesh_info["tangent_nonzeros"],
        "newton_iterations_total": sum(st.newton_iterations for st in result.steps),
        "steps": [
            {
                "pressure_kpa": r["pressure_kpa"],
                "newton_iterations": st.newton_iterations,
                "increments": st.increments,
                "wall_s": st.wall_s,
                "in_contact": r["in_contact"],
            }
            for r, st in zip(rows, result.steps, strict=True)
        ],
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--mesh", choices=("coarse", "default", "fine"), default="default")
    parser.add_argument("--cases", default="free,30,35,40", help="comma list of free and spacings in mm")
    parser.add_argument("--out", default=str(Path("outputs") / "bench_fem.json"))
    parser.add_argument("--load-cases", default="paper", help="comma list of paper, physical")
    parser.add_argument("--baseline", default=None, help="another checkout whose code also runs the paper cases")
    parser.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    parser.add_argument("--worker-load-case", default="paper", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker is not None:
        print(json.dumps(_worker(args.worker, args.mesh, args.worker_load_case)))
        return 0

    from softgrip_env.fem.sweep_files import FEM_DISTRIBUTIONS
    from softgrip_env.io_utils import atomic_write_json
    from softgrip_env.provenance import machine, provenance

    load_before = os.getloadavg()
    runs = []
    jobs = []
    for load_case in [c.strip() for c in args.load_cases.split(",") if c.strip()]:
        for case in [c.strip() for c in args.cases.split(",") if c.strip()]:
            jobs.append((load_case, case, None))
            if args.baseline and load_case == "paper" and not case.startswith("fb"):
                jobs.append((load_case, case, str(Path(args.baseline).resolve())))
    for load_case, case, tree in jobs:
        script = __file__ if tree is None else str(Path(tree) / "scripts" / "bench_fem.py")
        cmd = [sys.executable, script, "--worker", case, "--mesh", args.mesh]
        if tree is None:
            cmd += ["--worker-load-case", load_case]
        env = dict(os.environ)
        if tree is not None:
            env["PYTHONPATH"] = tree
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False, env=env)
        if proc.returncode != 0:
            print(proc.stderr, file=sys.stderr)
            return proc.returncode
        run = json.loads(proc.stdout.strip().splitlines()[-1])
        run["code"] = "this checkout" if tree is None else f"baseline ({Path(tree).name})"
        run["load_case"] = load_case
        kind = "free" if case == "free" else "ball"
        run["target_s"] = TARGET_S[kind] if args.mesh == "default" else None
        run["meets_target"] = None if run["target_s"] is None else run["wall_s"] <= run["target_s"]
        runs.append(run)
        print(
            f"{load_case:>8} {case:>5} [{run['code']}]: {run['wall_s']:6.1f} s  ({run['n_dofs']} dofs, "
            f"{run['newton_iterations_total']} Newton "
            f"iterations, assembly {run['assembly_s']:.1f} s, linear solves {run['linear_solve_s']:.1f} s, "
            f"peak {run['peak_rss_mb']:.0f} MB, {run['solver_backend']})"
        )
    report = {
        "description": "FEM sweep benchmark (scripts/bench_fem.py)",
        **provenance(distributions=FEM_DISTRIBUTIONS),
        "machine": {
            **machine(),
            "load_average_before": load_before,
            "load_average_after": os.getloadavg(),
            "MKL_NUM_THREADS": os.environ.get("MKL_NUM_THREADS"),
            "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS"),
        },
        "runs": runs,
    }
    atomic_write_json(args.out, report)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
