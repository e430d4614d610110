"""The steel ball's von Mises stress, as the paper reports it, from the finger FEM's contact state.

    python scripts/fem_ball_stress.py                       # default mesh, both load cases
    python scripts/fem_ball_stress.py --mesh coarse --load-cases paper

For each case (the static ball bonded to the plate at RS 30/35/40 mm and 60 kPa; the free ball,
the paper's lifting case, at 20 kPa and RS 30 mm) the finger FEM is solved to the pressure, its
contact tractions are put on an elastic steel sphere (``softgrip_env.fem.ball_stress``) and the
ball's node-averaged maximum and node-average von Mises stress are written to
``outputs/fem_ball_stress.json`` (atomically), with a markdown table on stdout.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("MKL_NUM_THREADS", "2")
os.environ.setdefault("OMP_NUM_THREADS", "2")

import numpy as np  # noqa: E402

from softgrip_env import units  # noqa: E402
from softgrip_env.fem.ball_stress import ball_loads_from_contact, solve_ball_stress  # noqa: E402
from softgrip_env.fem.shipped import SweepSpec  # noqa: E402
from softgrip_env.fem.sweep_runner import run_pressure_sweep  # noqa: E402
from softgrip_env.io_utils import atomic_write_json  # noqa: E402

CASES = ((30.0, "bonded", 60.0), (35.0, "bonded", 60.0), (40.0, "bonded", 60.0), (30.0, "free", 20.0))
"""(RS in mm, ball, pressure in kPa)."""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--mesh", choices=("coarse", "default", "fine"), default="default")
    parser.add_argument("--load-cases", default="paper,physical")
    parser.add_argument("--ball-nrefs", type=int, default=4, help="refinements of the ball mesh (default 4)")
    parser.add_argument("--out", default=str(Path("outputs") / "fem_ball_stress.json"))
    args = parser.parse_args(argv)
    rows = []
    for load_case in [c.strip() for c in args.load_cases.split(",") if c.strip()]:
        for rs, ball, p_kpa in CASES:
            t0 = time.perf_counter()
            spec = SweepSpec(load_case, rs, ball, pressures_kpa=(p_kpa,), mesh=args.mesh)
            config = spec.config()
            result = run_pressure_sweep(config)
            ev = result.final_evaluation
            out = result.steps[-1].outputs
            gripper = config.gripper()
            if not out.in_contact:
                stress = None
            else:
                pts, frc = ball_loads_from_contact(gripper, result.mesh.outer, ev.contact, out.ball_rise_m)
                weight = gripper.ball_mass_kg * units.GRAVITY_M_S2 if config.gravity else 0.0
                stress = solve_ball_stress(
                    gripper.ball_radius_m,
                    pts,
                    frc,
                    support="bonded" if ball == "bonded" else "contact",
                    plate_force_n=out.ball_plate_force_n if ball == "free" else 0.0,
                    weight_n=weight if ball == "free" else 0.0,
                    nrefs=args.ball_nrefs,
                )
            row = {
                "load_case": load_case,
                "case": config.case,
                "spacing_mm": rs,
                "pressure_kpa": p_kpa,
                "mesh": args.mesh,
                "contact_force_n": float(np.linalg.norm(out.contact_force_n)),
                "ball_rise_mm": out.ball_rise_m / units.MM,
                "ball_vm_max_kpa": None if stress is None else stress.vm_max_pa / units.KPA,
                "ball_vm_node_avg_kpa": None if stress is None else stress.vm_node_avg_pa / units.KPA,
                "ball_vm_volume_avg_kpa": None if stress is None else stress.vm_volume_avg_pa / units.KPA,
                "ball_deformation_avg_um": None if stress is None else stress.disp_avg_m * 1e6,
                "ball_avg_displacement_mm": abs(out.ball_rise_m) / units.MM,
                "ball_nodes": None if stress is None else stress.n_nodes,
                "contact_proxy_max_kpa": out.ball_stress_max_pa / units.KPA,
                "wall_s": time.perf_counter() - t0,
            }
            rows.append(row)
            print(f"{load_case} {config.case} RS {rs:g} {p_kpa:g} kPa: {row}", file=sys.stderr)
    atomic_write_json(args.out, {"description": __doc__.split("\n\n")[0], "rows": rows})
    print("| load case | case | RS (mm) | p (kPa) | contact force (N) | ball vm max (kPa) | ball vm node avg (kPa) |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        vmx = "no contact" if r["ball_vm_max_kpa"] is None else f"{r['ball_vm_max_kpa']:.3g}"
        vma = "no contact" if r["ball_vm_node_avg_kpa"] is None else f"{r['ball_vm_node_avg_kpa']:.3g}"
        print(
            f"| {r['load_case']} | {r['case']} | {r['spacing_mm']:g} | {r['pressure_kpa']:g} | "
            f"{r['contact_force_n']:.3f} | {vmx} | {vma} |"
        )
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
