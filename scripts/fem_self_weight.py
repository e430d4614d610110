"""The hanging finger under its own weight at zero pressure: FEM against both MuJoCo fingers.

    python scripts/fem_self_weight.py [--levels coarse,default] [--ship]

Solves the FEM half model under gravity alone (``softgrip_env.fem.self_weight``) on each mesh
level, settles the MuJoCo fingers (every model, shipped calibration, free scene, gravity on,
zero pressure) for 1.5 s, and writes the tip displacements to ``outputs/fem_self_weight.json``
and ``.md``. With ``--ship`` it first writes the default-mesh record that the chain fit matches,
``calibration/fem_sweeps/self_weight.json`` (a fitted file that used it is then stale).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

os.environ.setdefault("MKL_NUM_THREADS", "2")
os.environ.setdefault("OMP_NUM_THREADS", "2")


def mujoco_droop_m(finger_model: str, duration_s: float = 1.5) -> np.ndarray:
    """Tip displacement of finger 0 in its finger frame after settling at zero pressure (m)."""
    import mujoco

    from softgrip_env import build_model
    from softgrip_env.mjcf.queries import GripperQueries

    model = build_model(finger_model=finger_model, scene="free")
    data = mujoco.MjData(model)
    q = GripperQueries(model)
    mujoco.mj_forward(model, data)
    rest = q.tip_positions_finger_frame_m(data)
    for _ in range(int(round(duration_s / model.opt.timestep))):
        mujoco.mj_step(model, data)
    return (q.tip_positions_finger_frame_m(data) - rest)[0]


def main(argv: list[str] | None = None) -> int:
    from softgrip_env.fem.mesh import build_finger_mesh
    from softgrip_env.fem.model import FingerModel
    from softgrip_env.fem.self_weight import solve_self_weight
    from softgrip_env.geometry import FingerGeometry
    from softgrip_env.io_utils import atomic_write_json, atomic_write_text
    from softgrip_env.materials import KE_575_U
    from softgrip_env.mjcf.finger_models import registry

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--levels", default="coarse,default")
    parser.add_argument("--out", default=str(Path("outputs") / "fem_self_weight"))
    parser.add_argument("--ship", action="store_true", help="write calibration/fem_sweeps/self_weight.json first")
    args = parser.parse_args(argv)
    if args.ship:
        from softgrip_env import paths
        from softgrip_env.fem.self_weight import write_self_weight_file
        from softgrip_env.sweep_format import SELF_WEIGHT_FILE

        target = paths.sweeps_dir() / SELF_WEIGHT_FILE
        doc = write_self_weight_file(target, geometry=FingerGeometry(), material=KE_575_U, mesh_level="default")
        print(f"wrote {target.name}: tip {[round(1e3 * v, 4) for v in doc['tip_disp_m']]} mm", flush=True)
    rows = []
    for level in args.levels.split(","):
        mesh = build_finger_mesh(FingerGeometry(), level)
        res = solve_self_weight(FingerModel(mesh, KE_575_U))
        rows.append(
            {
                "model": f"FEM {level}",
                "tip_dx_mm": 1e3 * float(res.tip_disp_m[0]),
                "tip_dz_mm": 1e3 * float(res.tip_disp_m[2]),
                "tip_abs_mm": 1e3 * float(np.linalg.norm(res.tip_disp_m)),
                "weight_n": res.weight_n,
                "n_dofs": res.n_dofs,
                "newton_iterations": res.newton_iterations,
                "wall_s": res.wall_s,
            }
        )
        print(rows[-1], flush=True)
    for fm in registry.names():
        d = mujoco_droop_m(fm)
        rows.append(
            {
                "model": f"MuJoCo {fm}",
                "tip_dx_mm": 1e3 * float(d[0]),
                "tip_dz_mm": 1e3 * float(d[2]),
                "tip_abs_mm": 1e3 * float(np.linalg.norm(d)),
            }
        )
        print(rows[-1], flush=True)
    out = Path(args.out)
    atomic_write_json(out.with_suffix(".json"), {"description": __doc__.split("\n\n")[0], "rows": rows})
    lines = ["| model | tip dx (mm) | tip dz (mm) | abs tip (mm) |", "| --- | --- | --- | --- |"]
    lines += [f"| {r['model']} | {r['tip_dx_mm']:.3f} | {r['tip_dz_mm']:.3f} | {r['tip_abs_mm']:.3f} |" for r in rows]
    atomic_write_text(out.with_suffix(".md"), "\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
