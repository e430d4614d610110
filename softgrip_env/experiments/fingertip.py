"""Fluid-filled fingertip study: contact width, deflection and wall stress against load (paper Figs. 5-7).

Reproduces the analytical curves of Subramaniam and Marappan (2014), Figs. 5 (semi contact width),
6 (vertical deflection) and 7 (wall tensile stress) against the applied normal load, one curve per
initial fluid pressure, with :mod:`softgrip_env.analytical.fluid_finger`. :func:`run_fingertip_study`
computes and never plots; :func:`write_fingertip_outputs` writes ``fingertip.csv``, the three figures
and ``manifest.json``; :func:`add_arguments` and :func:`run_from_args` are the ``softgrip fingertip``
command. Everything is SI inside; mm, MPa and N/mm appear only in the files written for people.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import os
import time
from pathlib import Path

import numpy as np

from softgrip_env.analytical.fluid_finger import (
    FluidFinger,
    FluidFingerSolveError,
    ForceBalance,
    solve_load_sweep,
)
from softgrip_env.cli_args import ELASTOMER_YOUNG_MODULUS_RANGE_PA, integer, number
from softgrip_env.experiments.manifest import write_manifest
from softgrip_env.io_utils import OutputFolder, atomic_save_png, atomic_write_text
from softgrip_env.units import MM, MPA

PAPER_INITIAL_PRESSURES_PA = (0.0, 0.005 * MPA, 0.01 * MPA, 0.02 * MPA)
"""Initial gauge pressures of the paper's tests: atmospheric, 0.005, 0.01 and 0.02 N/mm^2 (Pa)."""

DEFAULT_MAX_LOAD_N_PER_M = 0.5 / MM
"""Top of the default load range, 0.5 N/mm = 15 N on the 30 mm finger (N/m); see the model docstring."""

DEFAULT_OUT_DIR = Path("outputs") / "fingertip"
"""Default output folder of ``softgrip fingertip``, relative to the working directory."""

CSV_NAME = "fingertip.csv"
CSV_COLUMNS = (
    "initial_pressure_mpa",
    "load_n_per_mm",
    "semi_contact_width_mm",
    "vertical_deflection_mm",
    "wall_stress_mpa",
)
FIGURE_NAMES = {
    "semi_contact_width": "fig5_semi_contact_width.png",
    "vertical_deflection": "fig6_vertical_deflection.png",
    "wall_stress": "fig7_wall_stress.png",
}
MANIFEST_NAME = "manifest.json"
OUTPUT_FILES = (CSV_NAME, *FIGURE_NAMES.values(), MANIFEST_NAME)
"""The output set of ``softgrip fingertip``."""
MAX_LOAD_N_PER_MM = 5.0
"""Largest ``--max-load-n-per-mm`` (N/mm): ten times the paper's range, 150 N on the 30 mm finger."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class FingertipStudyConfig:
    """What the fingertip study computes.

    Attributes:
        finger: geometry and wall material (SI); defaults R = 10 mm, t = 2 mm, L = 30 mm, E = 1 MPa.
        initial_pressures_pa: initial gauge pressures, one curve each (Pa), each >= 0.
        max_load_n_per_m: largest applied normal load per unit length (N/m), > 0.
        n_loads: number of loads, evenly spaced from 0 to ``max_load_n_per_m`` (count), >= 2.
        force_balance: vertical balance of the model (dimensionless choice; the paper's by default).
    """

    finger: FluidFinger = dataclasses.field(default_factory=FluidFinger)
    initial_pressures_pa: tuple[float, ...] = PAPER_INITIAL_PRESSURES_PA
    max_load_n_per_m: float = DEFAULT_MAX_LOAD_N_PER_M
    n_loads: int = 51
    force_balance: ForceBalance = ForceBalance.PAPER

    def __post_init__(self) -> None:
        pressures = tuple(float(p) for p in self.initial_pressures_pa)
        object.__setattr__(self, "initial_pressures_pa", pressures)
        object.__setattr__(self, "force_balance", ForceBalance(self.force_balance))
        if not pressures:
            raise ValueError("initial_pressures_pa=() is empty; give at least one pressure (Pa) in [0, inf)")
        for p in pressures:
            if not (np.isfinite(p) and p >= 0.0):
                raise ValueError(f"initial_pressures_pa contains {p!r}, outside the valid range [0, inf) (Pa)")
        if not (np.isfinite(self.max_load_n_per_m) and self.max_load_n_per_m > 0.0):
            raise ValueError(f"max_load_n_per_m={self.max_load_n_per_m!r} is outside the valid range (0, inf)")
        if isinstance(self.n_loads, bool) or not isinstance(self.n_loads, int) or self.n_loads < 2:
            raise ValueError(f"n_loads={self.n_loads!r} is outside the valid range: an integer >= 2")

    @classmethod
    def coarse(cls) -> FingertipStudyConfig:
        """The paper's four pressures on six loads: a quick configuration for tests."""
        return cls(n_loads=6)

    @property
    def loads_n_per_m(self) -> np.ndarray:
        """The applied loads, evenly spaced from 0 to ``max_load_n_per_m`` (N/m)."""
        return np.linspace(0.0, self.max_load_n_per_m, self.n_loads)


@dataclasses.dataclass(frozen=True, kw_only=True, eq=False)
class FingertipStudy:
    """Result of :func:`run_fingertip_study`; 2D arrays are indexed ``[pressure, load]``.

    Attributes:
        config: the configuration that produced it.
        initial_pressures_pa: initial gauge pressures, shape ``(P,)`` (Pa).
        loads_n_per_m: applied normal loads per unit length, shape ``(N,)`` (N/m).
        semi_contact_width_m: semi contact width ``w``, shape ``(P, N)`` (m).
        vertical_deflection_m: vertical deflection ``b``, shape ``(P, N)`` (m).
        wall_stress_pa: wall tensile stress ``Ft / t2``, shape ``(P, N)`` (Pa).
        fluid_pressure_pa: gauge fluid pressure ``p_r`` under load, shape ``(P, N)`` (Pa).
        wall_time_s: wall-clock time of the computation (s).
    """

    config: FingertipStudyConfig
    initial_pressures_pa: np.ndarray
    loads_n_per_m: np.ndarray
    semi_contact_width_m: np.ndarray
    vertical_deflection_m: np.ndarray
    wall_stress_pa: np.ndarray
    fluid_pressure_pa: np.ndarray
    wall_time_s: float


def run_fingertip_study(config: FingertipStudyConfig) -> FingertipStudy:
    """Solve the loaded fingertip for every initial pressure and load (paper Figs. 5-7). Never plots.

    Args:
        config: pressures (Pa), loads (N/m), finger and force balance of the study.

    Returns:
        The study arrays, in SI.

    Raises:
        ValueError: if a pressure or load is outside the model's range for this finger.
        FluidFingerSolveError: if a root finder of the model fails.
    """
    start = time.perf_counter()
    loads = config.loads_n_per_m
    shape = (len(config.initial_pressures_pa), loads.size)
    fields = {
        name: np.empty(shape)
        for name in ("semi_contact_width_m", "vertical_deflection_m", "wall_stress_pa", "fluid_pressure_pa")
    }
    for i, pressure_pa in enumerate(config.initial_pressures_pa):
        states = solve_load_sweep(
            config.finger,
            initial_pressure_pa=pressure_pa,
            loads_n_per_m=loads,
            force_balance=config.force_balance,
        )
        for name, values in fields.items():
            values[i] = [getattr(state, name) for state in states]
    return FingertipStudy(
        config=config,
        initial_pressures_pa=np.array(config.initial_pressures_pa),
        loads_n_per_m=loads,
        wall_time_s=time.perf_counter() - start,
        **fields,
    )


def _csv_text(study: FingertipStudy) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for i, pressure_pa in enumerate(study.initial_pressures_pa):
        for j, load_n_per_m in enumerate(study.loads_n_per_m):
            row = (
                pressure_pa / MPA,
                load_n_per_m * MM,
                study.semi_contact_width_m[i, j] / MM,
                study.vertical_deflection_m[i, j] / MM,
                study.wall_stress_pa[i, j] / MPA,
            )
            writer.writerow(f"{value:.12g}" for value in row)
    return buffer.getvalue()


def plot_fingertip_figures(study: FingertipStudy, out_dir: str | os.PathLike) -> dict[str, Path]:
    """Draw the paper's Figs. 5-7 from a study: one PNG per quantity against load, a curve per pressure.

    Args:
        study: the computed study (SI arrays).
        out_dir: folder to write the PNGs into (path); created if missing.

    Returns:
        The written files, keyed ``semi_contact_width``, ``vertical_deflection``, ``wall_stress``.
    """
    from matplotlib.figure import Figure  # optional dependency ([plot] extra)

    out_dir = Path(out_dir)
    load_n_per_mm = study.loads_n_per_m * MM
    panels = {
        "semi_contact_width": (study.semi_contact_width_m / MM, "Semi contact width (mm)", "Fig. 5"),
        "vertical_deflection": (study.vertical_deflection_m / MM, "Vertical deflection (mm)", "Fig. 6"),
        "wall_stress": (study.wall_stress_pa / MPA, "Wall tensile stress (MPa)", "Fig. 7"),
    }
    finger = study.config.finger
    paths = {}
    for key, (values, ylabel, figure_label) in panels.items():
        fig = Figure(figsize=(5.5, 4.0), layout="constrained")
        ax = fig.add_subplot()
        for pressure_pa, row in zip(study.initial_pressures_pa, values, strict=True):
            ax.plot(load_n_per_mm, row, marker="o", markersize=3, label=f"{pressure_pa / MPA:g} N/mm$^2$")
        ax.set_xlabel("Applied normal load (N/mm of finger length)")
        ax.set_ylabel(ylabel)
        ax.set_title(
            f"{figure_label}: R = {finger.radius_m / MM:g} mm, t = {finger.wall_thickness_m / MM:g} mm, "
            f"E = {finger.young_modulus_pa / MPA:g} MPa",
            fontsize=9,
        )
        ax.set_xlim(left=0.0)
        ax.set_ylim(bottom=0.0)
        ax.grid(True, alpha=0.3)
        ax.legend(title="initial pressure", fontsize=8, title_fontsize=8)
        path = out_dir / FIGURE_NAMES[key]
        atomic_save_png(fig, path, dpi=150)
        paths[key] = path
    return paths


def write_fingertip_outputs(
    study: FingertipStudy, out_dir: str | os.PathLike, *, plots: bool = True
) -> dict[str, Path]:
    """Write ``fingertip.csv``, the Figs. 5-7 PNGs and ``manifest.json``, each atomically.

    The CSV has one row per (initial pressure, load) with the columns ``CSV_COLUMNS`` in MPa, N/mm
    and mm. The manifest (:func:`softgrip_env.experiments.manifest.write_manifest`) records the
    configuration (SI), package version, git commit, wall time and the files this call wrote.

    Args:
        study: the computed study (SI arrays).
        out_dir: output folder (path); created if missing.
        plots: whether to draw the PNGs (needs matplotlib) (flag).

    Returns:
        The written files, keyed ``csv``, ``manifest`` and the figure keys.
    """
    out_dir = Path(out_dir)
    paths = {"csv": atomic_write_text(out_dir / CSV_NAME, _csv_text(study))}
    if plots:
        paths.update(plot_fingertip_figures(study, out_dir))
    files = [p.name for p in paths.values()] + [MANIFEST_NAME]
    paths["manifest"] = write_manifest(
        out_dir,
        "fingertip",
        study.config,
        study.wall_time_s,
        files,
        reproduces="Subramaniam & Marappan (2014), Figs. 5-7 (analytical curves)",
    )
    return paths


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``softgrip fingertip`` options to a parser (edge units: mm, MPa, N/mm).

    Args:
        parser: the sub-command parser to extend.
    """
    finger = FluidFinger()
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT_DIR, help=f"output folder (default: {DEFAULT_OUT_DIR})")
    parser.add_argument("--coarse", action="store_true", help="six loads only (quick check)")
    parser.add_argument(
        "--young-modulus-mpa",
        type=number(ELASTOMER_YOUNG_MODULUS_RANGE_PA[0] / MPA, ELASTOMER_YOUNG_MODULUS_RANGE_PA[1] / MPA, "MPa"),
        default=finger.young_modulus_pa / MPA,
        help="wall Young's modulus in MPa (default: %(default)g)",
    )
    parser.add_argument(
        "--max-load-n-per-mm",
        type=number(0.0, MAX_LOAD_N_PER_MM, "N/mm", lo_open=True),
        default=DEFAULT_MAX_LOAD_N_PER_M * MM,
        help="largest normal load in N per mm of finger length (default: %(default)g)",
    )
    parser.add_argument(
        "--n-loads", type=integer(2, 1001), default=None, help="number of loads (default: 51, 6 with --coarse)"
    )
    parser.add_argument(
        "--force-balance",
        choices=[b.value for b in ForceBalance],
        default=ForceBalance.PAPER.value,
        help="vertical force balance of the model (default: %(default)s)",
    )
    parser.add_argument("--no-plots", action="store_true", help="write the CSV and manifest only")


def run_from_args(args: argparse.Namespace) -> int:
    """Run the study from parsed ``softgrip fingertip`` arguments and write its outputs.

    Args:
        args: namespace filled by a parser extended with :func:`add_arguments`.

    Returns:
        Process exit status: 0 on success, 2 for invalid options or a failed solve.
    """
    base = FingertipStudyConfig.coarse() if args.coarse else FingertipStudyConfig()
    config = dataclasses.replace(
        base,
        finger=dataclasses.replace(base.finger, young_modulus_pa=args.young_modulus_mpa * MPA),
        max_load_n_per_m=args.max_load_n_per_mm / MM,
        n_loads=base.n_loads if args.n_loads is None else args.n_loads,
        force_balance=ForceBalance(args.force_balance),
    )
    with OutputFolder(args.out, OUTPUT_FILES, command="softgrip fingertip") as stage:
        try:
            study = run_fingertip_study(config)
        except FluidFingerSolveError as exc:
            raise ValueError(f"the fingertip model has no solution for these options: {exc}") from exc
        paths = write_fingertip_outputs(study, stage, plots=not args.no_plots)
    print(f"fingertip study: {study.loads_n_per_m.size} loads x {study.initial_pressures_pa.size} pressures")
    for path in paths.values():
        print(f"  wrote {Path(args.out) / path.name}")
    return 0
