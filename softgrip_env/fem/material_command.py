"""``softgrip material-curves``: plot the Yeoh silicone's nominal stress in the three standard tests.

Writes ``material_curves.png`` (uniaxial, equibiaxial and planar nominal stress against stretch,
incompressible limit, with the Drucker-stable range marked) and ``material_curves.csv`` (the
plotted values) into ``--out`` (default ``outputs/material``) as one output set
(:class:`~softgrip_env.io_utils.OutputFolder`). matplotlib is imported only when the command runs.

``--max-stretch`` lies in ``(1, 10]``: silicone rubbers break below 900 % elongation (stretch 10;
KE-575-U and its kind well below), and the Yeoh constants are fitted to far smaller stretches,
so curves beyond it would be extrapolation of a polynomial energy (``1e9`` gave -1e46 kPa).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from softgrip_env import units
from softgrip_env.cli_args import number
from softgrip_env.io_utils import OutputFolder, atomic_save_png, atomic_write_text
from softgrip_env.materials import KE_575_U, MODES, drucker_stability, nominal_stress_pa

DEFAULT_OUT_DIR = Path("outputs") / "material"
MAX_STRETCH = 10.0
"""Largest stretch plotted (dimensionless); see the module docstring."""
FILES = ("material_curves.png", "material_curves.csv")
"""The command's output set."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``material-curves`` options to ``parser``."""
    parser.add_argument("--out", default=str(DEFAULT_OUT_DIR), help="output folder (default: outputs/material)")
    parser.add_argument(
        "--max-stretch",
        type=number(1.0, MAX_STRETCH, lo_open=True),
        default=3.0,
        help=f"largest stretch to plot (dimensionless, in (1, {MAX_STRETCH:g}]; default: 3)",
    )


def curves(max_stretch: float, n: int = 201):
    """Stretches and nominal stresses (Pa) of the shipped KE-575-U set in the three modes."""

    lam = np.linspace(1.0, max_stretch, n)
    return lam, {mode: nominal_stress_pa(KE_575_U, mode, lam) for mode in MODES}


def run_from_args(args: argparse.Namespace) -> int:
    """Write the plot and the table; returns the exit status."""

    with OutputFolder(args.out, FILES, command="softgrip material-curves") as stage:
        # matplotlib is the optional plot extra: a missing one is reported by the CLI with the hint to install it
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt  # matplotlib: the plot extra

        _write(stage, args.max_stretch, plt)
    out = Path(args.out)
    print(f"material-curves: wrote {out / 'material_curves.png'} and {out / 'material_curves.csv'}")
    return 0


def _write(out: Path, max_stretch: float, plt) -> None:
    """The plot and the table of the curves up to ``max_stretch`` (dimensionless) into ``out``."""

    lam, stress = curves(max_stretch)
    report = drucker_stability(KE_575_U, stretch_range=(0.1, max(10.0, max_stretch)))
    fig, ax = plt.subplots(figsize=(6.0, 4.2))
    for mode in MODES:
        ax.plot(lam, stress[mode] / units.KPA, label=mode)
        hi = report.stable_range[mode][1]
        if hi < max_stretch:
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
