"""``softgrip material-curves``: plot the Yeoh silicone's nominal stress in the three standard tests.

Writes ``material_curves.png`` (uniaxial, equibiaxial and planar nominal stress against stretch,
incompressible limit, with the Drucker-stable range marked) and ``material_curves.csv`` (the
plotted values) into ``--out`` (default ``outputs/material``). matplotlib is imported only when
the command runs.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from softgrip_env import units

DEFAULT_OUT_DIR = Path("outputs") / "material"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``material-curves`` options to ``parser``."""
    parser.add_argument("--out", default=str(DEFAULT_OUT_DIR), help="output folder (default: outputs/material)")
    parser.add_argument(
        "--max-stretch", type=float, default=3.0, help="largest stretch to plot (dimensionless, default: 3)"
    )


def curves(max_stretch: float, n: int = 201):
    """Stretches and nominal stresses (Pa) of the shipped KE-575-U set in the three modes."""
    from softgrip_env.materials import KE_575_U, MODES, nominal_stress_pa

    lam = np.linspace(1.0, max_stretch, n)
    return lam, {mode: nominal_stress_pa(KE_575_U, mode, lam) for mode in MODES}


def run_from_args(args: argparse.Namespace) -> int:
    """Write the plot and the table; returns the exit status."""
    from softgrip_env.io_utils import atomic_save_png, atomic_write_text
    from softgrip_env.materials import KE_575_U, MODES, drucker_stability

    if not (np.isfinite(args.max_stretch) and args.max_stretch > 1.0):
        print(
            f"material-curves: --max-stretch={args.max_stretch!r} is invalid: valid range is (1, inf)", file=sys.stderr
        )
        return 2
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("material-curves: matplotlib is needed (pip install softgrip-env[plot])", file=sys.stderr)
        return 2
    out = Path(args.out)
    lam, stress = curves(args.max_stretch)
    report = drucker_stability(KE_575_U, stretch_range=(0.1, max(10.0, args.max_stretch)))
    fig, ax = plt.subplots(figsize=(6.0, 4.2))
    for mode in MODES:
        ax.plot(lam, stress[mode] / units.KPA, label=mode)
        hi = report.stable_range[mode][1]
        if hi < args.max_stretch:
            ax.axvline(hi, ls=":", lw=0.8, color=ax.lines[-1].get_color())
    m = KE_575_U
    ax.set_xlabel("stretch (-)")
    ax.set_ylabel("nominal stress (kPa)")
    ax.set_title(
        f"KE-575-U Yeoh: C10={m.c10_pa / units.MPA:.3g}, C20={m.c20_pa / units.MPA:.3g}, "
        f"C30={m.c30_pa / units.MPA:.3g} MPa",
        fontsize=9,
    )
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    atomic_save_png(fig, out / "material_curves.png", dpi=150)
    plt.close(fig)
    rows = ["stretch," + ",".join(f"{mode}_nominal_stress_kpa" for mode in MODES)]
    for i, s in enumerate(lam):
        rows.append(f"{s:.6g}," + ",".join(f"{stress[mode][i] / units.KPA:.6g}" for mode in MODES))
    atomic_write_text(out / "material_curves.csv", "\n".join(rows) + "\n")
    print(f"material-curves: wrote {out / 'material_curves.png'} and {out / 'material_curves.csv'}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Stand-alone entry point: ``python -m softgrip_env.fem.material_command``."""
    parser = argparse.ArgumentParser(prog="softgrip material-curves", description=__doc__.split("\n\n")[0])
    add_arguments(parser)
    return run_from_args(parser.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
