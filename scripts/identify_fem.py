"""Identify the silicone's stiffness scale and the ball's height from the paper's stated results.

    python scripts/identify_fem.py --mesh default --out outputs/identification

1. One free sweep of the base material (the shipped KE-575-U constants divided by their scale,
   i.e. any reference set with the chosen C20/C10 and C30/C10) at fine pressure steps, nodal
   fields kept.
2. For a grid of ball depths, the first-contact pressure of each spacing from the free fields
   (:mod:`softgrip_env.fem.identification`), and the interval of stiffness scales ``k`` that puts
   all three onsets in the paper's brackets.
3. For each feasible depth, the free finger's maximum total deformation at the RS 40 onset: the
   paper's 21.4 mm at 60 kPa (in contact) can only be met where this is below about 23 mm,
   because contact at the finger's distal end stops it from growing much further.

Writes ``onset_map.json`` and ``onset_map.md`` (the table for calibration/README.md) into
``--out``. Contact sweeps to confirm a candidate are run with ``scripts/run_fem_sweep.py``.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from pathlib import Path

import numpy as np

os.environ.setdefault("MKL_NUM_THREADS", "2")
os.environ.setdefault("OMP_NUM_THREADS", "2")


def main(argv: list[str] | None = None) -> int:
    from softgrip_env import units
    from softgrip_env.fem.identification import ONSET_BRACKETS_PA, onset_map
    from softgrip_env.fem.sweep_config import SweepConfig
    from softgrip_env.fem.sweep_runner import run_pressure_sweep
    from softgrip_env.io_utils import atomic_write_json, atomic_write_text
    from softgrip_env.materials import KE_575_U

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--mesh", choices=("coarse", "default", "fine"), default="default")
    parser.add_argument("--base-c10-mpa", type=float, default=1.65, help="C10 of the base material (MPa)")
    parser.add_argument("--max-base-kpa", type=float, default=100.0, help="highest base-material pressure (kPa)")
    parser.add_argument("--step-kpa", type=float, default=2.0, help="base-material pressure step (kPa)")
    parser.add_argument("--depths-mm", default="36:50:0.5", help="ball depths start:stop:step (mm)")
    parser.add_argument("--out", default=str(Path("outputs") / "identification"))
    args = parser.parse_args(argv)

    base = KE_575_U.scaled(args.base_c10_mpa * units.MPA / KE_575_U.c10_pa)
    pressures = tuple(np.arange(args.step_kpa, args.max_base_kpa + 1e-9, args.step_kpa) * units.KPA)
    res = run_pressure_sweep(
        SweepConfig(material=base, mesh=args.mesh, pressures_pa=pressures), keep_fields=True, progress=True
    )
    lo, hi, st = (float(v) for v in args.depths_mm.split(":"))
    depths = np.arange(lo, hi + 1e-9, st) * units.MM
    om = onset_map(res.mesh, np.array(pressures), res.fields, depths)
    p_kpa = np.array([r["pressure_kpa"] for r in res.csv_rows()])
    umax_mm = np.array([r["max_total_deformation_mm"] for r in res.csv_rows()])
    table = []
    for i, d in enumerate(depths):
        k_lo, k_hi = om.scale_interval(i)
        onsets = {int(round(rs / units.MM)): om.onset_base_pa[rs][i] / units.KPA for rs in ONSET_BRACKETS_PA}
        row = {"depth_mm": d / units.MM, "onset_base_kpa": onsets, "k_lo": k_lo, "k_hi": k_hi}
        if k_lo < k_hi:
            k = 0.5 * (k_lo + k_hi)
            row["k_mid"] = k
            row["onset_margin"] = om.margin(i, k)
            row["free_umax_at_rs40_onset_mm"] = float(np.interp(onsets[40], p_kpa, umax_mm))
        table.append(row)
    out = Path(args.out)
    atomic_write_json(
        out / "onset_map.json",
        {"mesh": args.mesh, "base_c10_pa": base.c10_pa, "base_material": dataclasses.asdict(base), "rows": table},
    )
    lines = [
        "| depth (mm) | base onset RS30 / 35 / 40 (kPa) | feasible k | k mid | C10 (MPa) | margin "
        "| free u_max at RS40 onset (mm) |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in table:
        o = r["onset_base_kpa"]
        ons = " / ".join(f"{o[s]:.1f}" for s in (30, 35, 40))
        if "k_mid" in r:
            lines.append(
                f"| {r['depth_mm']:.1f} | {ons} | ({r['k_lo']:.3f}, {r['k_hi']:.3f}] | {r['k_mid']:.3f} | "
                f"{r['k_mid'] * base.c10_pa / units.MPA:.3f} | {r['onset_margin']:.2f} | "
                f"{r['free_umax_at_rs40_onset_mm']:.1f} |"
            )
        else:
            lines.append(f"| {r['depth_mm']:.1f} | {ons} | none | | | | |")
    atomic_write_text(out / "onset_map.md", "\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
