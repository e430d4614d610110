"""Analytical fingertip model against the plane-strain FEM: semi contact width, deflection, fluid pressure.

For each initial pressure the FEM (:mod:`softgrip_env.fem.plane_strain_fingertip`) is
pressed up to the largest comparison load; its curves are interpolated at the comparison loads and set
against :func:`~softgrip_env.analytical.fluid_finger.solve_loaded_state` for the same finger. The FEM
wall is a neo-Hookean Yeoh solid whose plane-strain modulus equals the analytical ``E``, so that both
models stretch the wall alike. :func:`run_fingertip_validation` computes and never plots;
:func:`write_validation_outputs` writes ``fingertip_validation.csv``, ``fingertip_validation.png`` and
``manifest.json``. SI inside; mm, MPa and N/mm only in the files.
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
from softgrip_env.experiments.fingertip import PAPER_INITIAL_PRESSURES_PA
from softgrip_env.experiments.manifest import write_manifest
from softgrip_env.fem.plane_strain_fingertip import (
    FEMConvergenceError,
    PlaneStrainFingertipConfig,
    solve_fingertip_fem,
    yeoh_with_plane_strain_modulus,
)
from softgrip_env.io_utils import OutputFolder, atomic_save_png, atomic_write_text
from softgrip_env.units import MM, MPA

DEFAULT_OUT_DIR = Path("outputs") / "fingertip_validation"
"""Default output folder, relative to the working directory."""

CSV_NAME = "fingertip_validation.csv"
CSV_COLUMNS = (
    "initial_pressure_mpa",
    "load_n_per_mm",
    "analytic_semi_contact_width_mm",
    "fem_semi_contact_width_mm",
    "relative_difference",
    "analytic_vertical_deflection_mm",
    "fem_vertical_deflection_mm",
    "analytic_fluid_pressure_mpa",
    "fem_fluid_pressure_mpa",
)
FIGURE_NAME = "fingertip_validation.png"
MANIFEST_NAME = "manifest.json"

_DEFAULT_LOADS_N_PER_M = tuple(float(w) / MM for w in np.linspace(0.02, 0.5, 25))


@dataclasses.dataclass(frozen=True, kw_only=True)
class FingertipValidationConfig:
    """What the comparison computes.

    Attributes:
        finger: the analytical finger (SI); the FEM takes its R, t and E (as plane-strain modulus).
        initial_pressures_pa: initial gauge pressures compared (Pa), each >= 0.
        loads_n_per_m: comparison loads per unit length (N/m), increasing, each > 0.
        n_theta: FEM elements along the quarter arc (count).
        n_radial: FEM elements across the wall (count).
        force_balance: vertical balance of the analytical model (dimensionless choice).
        tolerance: relative width difference counted as agreement (dimensionless), > 0.
    """

    finger: FluidFinger = dataclasses.field(default_factory=FluidFinger)
    initial_pressures_pa: tuple[float, ...] = PAPER_INITIAL_PRESSURES_PA
    loads_n_per_m: tuple[float, ...] = _DEFAULT_LOADS_N_PER_M
    n_theta: int = 48
    n_radial: int = 2
    force_balance: ForceBalance = ForceBalance.PAPER
    tolerance: float = 0.15

    def __post_init__(self) -> None:
        object.__setattr__(self, "initial_pressures_pa", tuple(float(p) for p in self.initial_pressures_pa))
        object.__setattr__(self, "loads_n_per_m", tuple(float(w) for w in self.loads_n_per_m))
        object.__setattr__(self, "force_balance", ForceBalance(self.force_balance))
        if not self.initial_pressures_pa or any(not (p >= 0.0 and np.isfinite(p)) for p in self.initial_pressures_pa):
            raise ValueError(
                f"initial_pressures_pa={self.initial_pressures_pa!r} must be a non-empty list of values in [0, inf)"
            )
        loads = np.array(self.loads_n_per_m)
        if loads.size == 0 or not (np.all(np.isfinite(loads)) and np.all(loads > 0.0) and np.all(np.diff(loads) > 0)):
            raise ValueError(
                f"loads_n_per_m={self.loads_n_per_m!r} must be a non-empty, increasing list of values in (0, inf)"
            )
        if not (np.isfinite(self.tolerance) and self.tolerance > 0.0):
            raise ValueError(f"tolerance={self.tolerance!r} is outside the valid range (0, inf)")
        self.fem_config  # validates the mesh settings  # noqa: B018

    @classmethod
    def coarse(cls) -> FingertipValidationConfig:
        """Two pressures, five loads and a 16 x 1 mesh: a quick configuration for tests."""
        return cls(
            initial_pressures_pa=(0.0, 0.02 * MPA),
            loads_n_per_m=tuple(float(w) / MM for w in (0.05, 0.1, 0.15, 0.2, 0.25)),
            n_theta=16,
            n_radial=1,
        )

    @property
    def fem_config(self) -> PlaneStrainFingertipConfig:
        """The FEM settings for this finger: same R and t, wall with plane-strain modulus E."""
        return PlaneStrainFingertipConfig(
            radius_m=self.finger.radius_m,
            wall_thickness_m=self.finger.wall_thickness_m,
            material=yeoh_with_plane_strain_modulus(self.finger.young_modulus_pa),
            n_theta=self.n_theta,
            n_radial=self.n_radial,
        )


@dataclasses.dataclass(frozen=True, kw_only=True, eq=False)
class FingertipValidation:
    """Result of :func:`run_fingertip_validation`; 2D arrays are indexed ``[pressure, load]``.

    Attributes:
        config: the configuration that produced it.
        initial_pressures_pa: shape ``(P,)`` (Pa).
        loads_n_per_m: shape ``(N,)`` (N/m).
        analytic_semi_contact_width_m: analytical ``w`` (m).
        fem_semi_contact_width_m: FEM ``w`` interpolated at the loads (m).
        relative_difference: ``analytic / fem - 1`` of the semi contact width (dimensionless).
        analytic_vertical_deflection_m: analytical ``b`` (m).
        fem_vertical_deflection_m: FEM ``b`` (m).
        analytic_fluid_pressure_pa: analytical ``p_r`` (Pa).
        fem_fluid_pressure_pa: FEM fluid pressure (Pa).
        agreement_from_load_n_per_m: per pressure, the smallest comparison load from which the widths
            agree within the tolerance at every larger load, NaN if they never do, shape ``(P,)`` (N/m).
        fem_steps: converged FEM steps per pressure, shape ``(P,)`` (count).
        wall_time_s: wall-clock time of the comparison (s).
    """

    config: FingertipValidationConfig
    initial_pressures_pa: np.ndarray
    loads_n_per_m: np.ndarray
    analytic_semi_contact_width_m: np.ndarray
    fem_semi_contact_width_m: np.ndarray
    relative_difference: np.ndarray
    analytic_vertical_deflection_m: np.ndarray
    fem_vertical_deflection_m: np.ndarray
    analytic_fluid_pressure_pa: np.ndarray
    fem_fluid_pressure_pa: np.ndarray
    agreement_from_load_n_per_m: np.ndarray
    fem_steps: np.ndarray
    wall_time_s: float


def agreement_onset(loads: np.ndarray, relative_difference: np.ndarray, tolerance: float) -> float:
    """Smallest load from which ``|relative_difference| <= tolerance`` holds at that and every larger load.

    Args:
        loads: increasing loads (N/m).
        relative_difference: relative differences at those loads (dimensionless).
        tolerance: agreement bound (dimensionless).

    Returns:
        The load (N/m), or NaN when the last load already disagrees.
    """
    ok = np.abs(relative_difference) <= tolerance
    if not ok[-1]:
        return float("nan")
    bad = np.flatnonzero(~ok)
    return float(loads[0] if bad.size == 0 else loads[bad[-1] + 1])


def run_fingertip_validation(config: FingertipValidationConfig) -> FingertipValidation:
    """Compare the analytical fingertip with the plane-strain FEM at the configured loads. Never plots.

    Args:
        config: finger, pressures (Pa), loads (N/m), FEM mesh and tolerance.

    Returns:
        The comparison arrays, in SI.

    Raises:
        ValueError: if a load is outside the analytical model's range.
        FluidFingerSolveError: if the analytical solve fails.
        FEMConvergenceError: if the FEM fails to converge.
    """
    start = time.perf_counter()
    loads = np.array(config.loads_n_per_m)
    shape = (len(config.initial_pressures_pa), loads.size)
    out = {
        name: np.empty(shape)
        for name in (
            "analytic_semi_contact_width_m",
            "fem_semi_contact_width_m",
            "analytic_vertical_deflection_m",
            "fem_vertical_deflection_m",
            "analytic_fluid_pressure_pa",
            "fem_fluid_pressure_pa",
        )
    }
    steps = np.empty(shape[0], dtype=int)
    fem_config = config.fem_config
    for i, pressure_pa in enumerate(config.initial_pressures_pa):
        states = solve_load_sweep(
            config.finger, initial_pressure_pa=pressure_pa, loads_n_per_m=loads, force_balance=config.force_balance
        )
        out["analytic_semi_contact_width_m"][i] = [s.semi_contact_width_m for s in states]
        out["analytic_vertical_deflection_m"][i] = [s.vertical_deflection_m for s in states]
        out["analytic_fluid_pressure_pa"][i] = [s.fluid_pressure_pa for s in states]
        fem = solve_fingertip_fem(fem_config, initial_pressure_pa=pressure_pa, max_load_n_per_m=float(loads[-1]))
        if fem.load_n_per_m[-1] < loads[-1]:
            raise FEMConvergenceError(
                f"FEM stopped at {fem.load_n_per_m[-1]!r} N/m, below the largest comparison load {loads[-1]!r} N/m"
            )
        out["fem_semi_contact_width_m"][i] = np.interp(loads, fem.load_n_per_m, fem.semi_contact_width_m)
        out["fem_vertical_deflection_m"][i] = np.interp(loads, fem.load_n_per_m, fem.vertical_deflection_m)
        out["fem_fluid_pressure_pa"][i] = np.interp(loads, fem.load_n_per_m, fem.fluid_pressure_pa)
        steps[i] = fem.load_n_per_m.size
    rel = out["analytic_semi_contact_width_m"] / out["fem_semi_contact_width_m"] - 1.0
    onset = np.array([agreement_onset(loads, row, config.tolerance) for row in rel])
    return FingertipValidation(
        config=config,
        initial_pressures_pa=np.array(config.initial_pressures_pa),
        loads_n_per_m=loads,
        relative_difference=rel,
        agreement_from_load_n_per_m=onset,
        fem_steps=steps,
        wall_time_s=time.perf_counter() - start,
        **out,
    )


def _csv_text(v: FingertipValidation) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for i, pressure_pa in enumerate(v.initial_pressures_pa):
        for j, load in enumerate(v.loads_n_per_m):
            row = (
                pressure_pa / MPA,
                load * MM,
                v.analytic_semi_contact_width_m[i, j] / MM,
                v.fem_semi_contact_width_m[i, j] / MM,
                v.relative_difference[i, j],
                v.analytic_vertical_deflection_m[i, j] / MM,
                v.fem_vertical_deflection_m[i, j] / MM,
                v.analytic_fluid_pressure_pa[i, j] / MPA,
                v.fem_fluid_pressure_pa[i, j] / MPA,
            )
            writer.writerow(f"{value:.12g}" for value in row)
    return buffer.getvalue()


def plot_validation(v: FingertipValidation, path: str | os.PathLike) -> Path:
    """Semi contact width against load (analytical lines, FEM markers) and their relative difference.

    Args:
        v: the comparison (SI arrays).
        path: PNG file to write (path).

    Returns:
        The written file.
    """
    from matplotlib.figure import Figure  # optional dependency ([plot] extra)

    load_n_per_mm = v.loads_n_per_m * MM
    fig = Figure(figsize=(10.0, 4.0), layout="constrained")
    ax_w, ax_d = fig.subplots(1, 2)
    for i, pressure_pa in enumerate(v.initial_pressures_pa):
        label = f"{pressure_pa / MPA:g} N/mm$^2$"
        (line,) = ax_w.plot(load_n_per_mm, v.analytic_semi_contact_width_m[i] / MM, label=f"analytic, {label}")
        ax_w.plot(load_n_per_mm, v.fem_semi_contact_width_m[i] / MM, "o", color=line.get_color(), markersize=4)
        ax_d.plot(load_n_per_mm, 100.0 * v.relative_difference[i], "o-", color=line.get_color(), label=label)
    tol = 100.0 * v.config.tolerance
    ax_d.axhspan(-tol, tol, color="0.9", zorder=0, label=f"+/-{tol:g} %")
    ax_w.set_xlabel("Applied normal load (N/mm of finger length)")
    ax_w.set_ylabel("Semi contact width (mm)")
    ax_w.set_title("Analytical (lines) vs plane-strain FEM (markers)", fontsize=9)
    ax_w.legend(fontsize=7)
    ax_d.set_xlabel("Applied normal load (N/mm of finger length)")
    ax_d.set_ylabel("Analytical / FEM - 1 (%)")
    ax_d.set_title("Semi contact width difference", fontsize=9)
    ax_d.legend(fontsize=7, title="initial pressure", title_fontsize=7)
    for ax in (ax_w, ax_d):
        ax.grid(True, alpha=0.3)
        ax.set_xlim(left=0.0)
    path = Path(path)
    atomic_save_png(fig, path, dpi=150)
    return path


def write_validation_outputs(
    v: FingertipValidation, out_dir: str | os.PathLike, *, plots: bool = True
) -> dict[str, Path]:
    """Write ``fingertip_validation.csv``, its PNG and ``manifest.json`` into a folder, each atomically.

    Args:
        v: the comparison (SI arrays).
        out_dir: output folder (path); created if missing.
        plots: whether to draw the PNG (needs matplotlib) (flag).

    Returns:
        The written files, keyed ``csv``, ``figure`` and ``manifest``.
    """
    out_dir = Path(out_dir)
    paths = {"csv": atomic_write_text(out_dir / CSV_NAME, _csv_text(v))}
    if plots:
        paths["figure"] = plot_validation(v, out_dir / FIGURE_NAME)
    paths["manifest"] = write_manifest(
        out_dir,
        "fingertip_validation",
        v.config,
        v.wall_time_s,
        [p.name for p in paths.values()] + [MANIFEST_NAME],
        compares="analytical fluid-filled fingertip vs plane-strain FEM",
        agreement_from_load_n_per_mm={
            f"{p / MPA:g}": (None if np.isnan(w) else float(w * MM))
            for p, w in zip(v.initial_pressures_pa, v.agreement_from_load_n_per_m, strict=True)
        },
        max_abs_relative_difference=float(np.max(np.abs(v.relative_difference))),
        fem_steps=v.fem_steps.tolist(),
    )
    return paths


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the comparison's command-line options to a parser.

    Args:
        parser: the sub-command parser to extend.
    """
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT_DIR, help=f"output folder (default: {DEFAULT_OUT_DIR})")
    parser.add_argument("--coarse", action="store_true", help="two pressures, five loads, 16 x 1 mesh")
    parser.add_argument("--no-plots", action="store_true", help="write the CSV and manifest only")


def run_from_args(args: argparse.Namespace) -> int:
    """Run the comparison from parsed arguments and write its outputs.

    Args:
        args: namespace filled by a parser extended with :func:`add_arguments`.

    Returns:
        Process exit status: 0 on success, 2 when a solve fails.
    """
    config = FingertipValidationConfig.coarse() if args.coarse else FingertipValidationConfig()
    files = (CSV_NAME, FIGURE_NAME, "manifest.json")
    with OutputFolder(args.out, files, command="softgrip fingertip-validation") as stage:
        try:
            v = run_fingertip_validation(config)
        except (FluidFingerSolveError, FEMConvergenceError) as exc:
            raise ValueError(f"a solve of the comparison failed: {exc}") from exc
        paths = write_validation_outputs(v, stage, plots=not args.no_plots)
        paths = {k: Path(args.out) / p.name for k, p in paths.items()}
    for p, w in zip(v.initial_pressures_pa, v.agreement_from_load_n_per_m, strict=True):
        print(f"p1 = {p / MPA:g} MPa: widths within {100 * config.tolerance:g} % from {w * MM:.3g} N/mm")
    for path in paths.values():
        print(f"  wrote {path}")
    return 0
