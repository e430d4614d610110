"""Mesh convergence of the free finger at one pressure: coarse, default and fine meshes.

    python scripts/fem_mesh_convergence.py --pressure-kpa 30

Prints and writes (``outputs/fem_mesh_convergence.json`` and ``.md``) the tip displacement,
maximum and average total deformation, maximum nodal von Mises stress, dofs and wall time per
mesh level, and the change of each quantity relative to the finest mesh. The convergence criterion is
a tip displacement change below 2 % between the default and the fine mesh at 30 kPa.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("MKL_NUM_THREADS", "2")
os.environ.setdefault("OMP_NUM_THREADS", "2")


def main(argv: list[str] | None = None) -> int:
    from softgrip_env import units
    from softgrip_env.fem.sweep_config import SweepConfig
    from softgrip_env.fem.sweep_runner import run_pressure_sweep
    from softgrip_env.io_utils import atomic_write_json, atomic_write_text

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--pressure-kpa", type=float, default=30.0)
    parser.add_argument("--levels", default="coarse,default,fine")
    parser.add_argument("--element", choices=("hex27", "hex20", "hex8"), default="hex27")
    parser.add_argument("--out", default=str(Path("outputs") / "fem_mesh_convergence"))
    args = parser.parse_args(argv)
    rows = []
    for level in args.levels.split(","):
        t0 = time.perf_counter()
        cfg = SweepConfig(mesh=level, element=args.element, pressures_pa=(args.pressure_kpa * units.KPA,))
        res = run_pressure_sweep(cfg, progress=False)
        o = res.steps[-1].outputs
        rows.append(
            {
                "level": level,
                "element": args.element,
                "n_elements": res.mesh_info["n_elements"],
                "n_dofs": res.mesh_info["n_dofs"],
                "tip_dx_mm": o.tip_displacement_m[0] / units.MM,
                "tip_dz_mm": o.tip_displacement_m[2] / units.MM,
                "tip_mm": float(np.linalg.norm(o.tip_displacement_m)) / units.MM,
                "max_total_deformation_mm": o.max_total_deformation_m / units.MM,
                "avg_total_deformation_mm": o.avg_total_deformation_m / units.MM,
                "finger_vm_max_kpa": o.vm_max_pa / units.KPA,
                "finger_vm_avg_kpa": o.vm_avg_pa / units.KPA,
                "newton_iterations": res.steps[-1].newton_iterations,
                "wall_s": time.perf_counter() - t0,
            }
        )
        print(rows[-1], flush=True)
    ref = rows[-1]
    for r in rows:
        r["tip_change_vs_finest"] = r["tip_mm"] / ref["tip_mm"] - 1.0
    lines = [
        f"| mesh | elements | dofs | tip dx (mm) | tip dz (mm) | abs tip (mm) | change vs {ref['level']} | "
        "max def (mm) | avg def (mm) | vm max (kPa) | vm avg (kPa) | wall (s) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        lines.append(
            f"| {r['level']} | {r['n_elements']} | {r['n_dofs']} | {r['tip_dx_mm']:.3f} | {r['tip_dz_mm']:.3f} | "
            f"{r['tip_mm']:.3f} | {100 * r['tip_change_vs_finest']:+.2f} % | {r['max_total_deformation_mm']:.3f} | "
            f"{r['avg_total_deformation_mm']:.3f} | {r['finger_vm_max_kpa']:.0f} | {r['finger_vm_avg_kpa']:.1f} | "
            f"{r['wall_s']:.0f} |"
        )
    out = Path(args.out)
    atomic_write_json(out.with_suffix(".json"), {"pressure_kpa": args.pressure_kpa, "rows": rows})
    atomic_write_text(out.with_suffix(".md"), "\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
