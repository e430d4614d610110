"""The ball pulled upward out of a grasp: contact force against the ball's displacement.

A load the fits never see. The fingers close on the bonded ball along a pressure ramp
(a static-ball :class:`~softgrip_env.fem.sweep_config.SweepConfig`, whose last pressure is the
grasp pressure); then, at that pressure, the ball is moved up along the gripper axis by prescribed
steps (:attr:`softgrip_env.fem.model.FingerModel.ball_offset_m`, displacement control, so the curve
is followed past its peak), each converged by Newton with the friction history carried from the
last (:meth:`softgrip_env.fem.solver.NewtonSolver.advance_parameter`). Each step reports the
contact force on the finger (full finger, finger frame: its z component is what holds the ball
against the pull) and the finger's tip.

Why upward only: the half model's symmetry plane and the gripper's 3-fold symmetry hold for a
pull along the axis (each finger sees the same load); a sideways pull breaks both and needs the
whole gripper meshed.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from softgrip_env import units
from softgrip_env.fem.linear_solvers import make_linear_solver
from softgrip_env.fem.outputs import step_outputs
from softgrip_env.fem.solver import NewtonSolver
from softgrip_env.fem.sweep_config import SweepConfig
from softgrip_env.fem.sweep_runner import finger_problem
from softgrip_env.sweep_format import PULL_OUT_FORMAT

MAX_LIFT_M = 0.01
"""Largest ball lift a pull-out solves (m): 10 mm is far past where a 50 mm ball leaves a grasp of
soft fingers whose contact patch is a few millimetres long."""


@dataclass(frozen=True)
class PullOutConfig:
    """What to solve.

    Attributes:
        grasp: the static-ball case whose pressure ramp closes the grasp; its last pressure is the
            grasp pressure.
        lifts_m: the ball's upward displacements to report (m), ascending, in (0, MAX_LIFT_M].
        initial_step_m: first lift step of the adaptive stepping (m).
        min_step_m: smallest lift step before the solve gives up (m).
    """

    grasp: SweepConfig
    lifts_m: tuple[float, ...]
    initial_step_m: float = 0.05e-3
    min_step_m: float = 1e-7

    def __post_init__(self) -> None:
        if self.grasp.radial_spacing_m is None or self.grasp.free_ball() is not None:
            raise ValueError("grasp is invalid: a pull-out needs a bonded ball (a static-ball SweepConfig)")
        lifts = tuple(float(v) for v in self.lifts_m)
        if not lifts or any(not (0.0 < v <= MAX_LIFT_M) for v in lifts) or any(np.diff(lifts) <= 0):
            raise ValueError(
                f"lifts_m={self.lifts_m!r} is invalid: valid values are ascending lifts in (0, {MAX_LIFT_M}] m"
            )
        object.__setattr__(self, "lifts_m", lifts)
        for name in ("initial_step_m", "min_step_m"):
            v = getattr(self, name)
            if not (np.isfinite(v) and 0.0 < v <= MAX_LIFT_M):
                raise ValueError(f"{name}={v!r} is invalid: valid range is (0, {MAX_LIFT_M}] m")

    @property
    def grasp_pressure_pa(self) -> float:
        return float(self.grasp.pressures_pa[-1])

    def to_dict(self) -> dict[str, Any]:
        return {
            "grasp": self.grasp.to_dict(),
            "grasp_fingerprint": self.grasp.fingerprint(),
            "lifts_m": list(self.lifts_m),
            "initial_step_m": self.initial_step_m,
            "min_step_m": self.min_step_m,
        }


@dataclass(frozen=True)
class PullOutRow:
    """One converged lift.

    Attributes:
        lift_m: the ball's upward displacement from the grasp (m); 0: the grasp itself.
        contact_force_n: contact force on the full finger, finger frame (3,) (N).
        tip_disp_m: the finger's tip displacement from rest, finger frame (3,) (m).
        in_contact: whether the finger still touches the ball.
        newton_iterations: iterations to reach this lift from the last (dimensionless count).
        wall_s: wall time of that (s).
    """

    lift_m: float
    contact_force_n: np.ndarray
    tip_disp_m: np.ndarray
    in_contact: bool
    newton_iterations: int
    wall_s: float


def solve_pull_out(config: PullOutConfig, *, progress: bool = False) -> list[PullOutRow]:
    """The grasp (first row, lift 0) and every lift of ``config``.

    Raises:
        NonConvergenceError: the grasp or a lift did not converge (the message names how far it got).
    """
    from tqdm.auto import tqdm

    model = finger_problem(config.grasp)
    linear = make_linear_solver(config.grasp.solver)
    solver = NewtonSolver(model, linear, config.grasp.newton)
    ball_radius_m = config.grasp.ball_diameter_m / 2
    rows: list[PullOutRow] = []

    def row(state, lift_m: float, iterations: int, wall_s: float) -> PullOutRow:
        ev = state.evaluation
        out = step_outputs(
            model.mesh,
            model.material,
            model.kernel,
            model.nodal(state.u_free),
            ev.min_j,
            state.pressure_pa,
            ev.contact,
            ball_radius_m=ball_radius_m,
            evaluation=ev,
        )
        return PullOutRow(
            lift_m, out.contact_force_n.copy(), out.tip_displacement_m.copy(), out.in_contact, iterations, wall_s
        )

    def set_lift(value_m: float) -> None:
        model.ball_offset_m = np.array([0.0, 0.0, value_m])

    bar = tqdm(
        total=len(config.grasp.pressures_pa) + len(config.lifts_m),
        desc=f"fem pull-out RS {config.grasp.radial_spacing_m / units.MM:g} mm",
        unit="step",
        disable=not progress,
        file=sys.stderr,
    )
    try:
        state = solver.initial_state()
        iterations, t0 = 0, time.perf_counter()
        for p in config.grasp.pressures_pa:
            state, logs = solver.advance(state, p)
            iterations += sum(lg.iterations for lg in logs)
            bar.update(1)
        rows.append(row(state, 0.0, iterations, time.perf_counter() - t0))
        lift = 0.0
        for target in config.lifts_m:
            t0 = time.perf_counter()
            state, logs = solver.advance_parameter(
                state,
                set_lift,
                lift,
                target,
                initial_step=min(config.initial_step_m, target - lift),
                min_step=config.min_step_m,
            )
            lift = target
            rows.append(row(state, lift, sum(lg.iterations for lg in logs), time.perf_counter() - t0))
            bar.set_postfix_str(f"lift {lift / units.MM:.2f} mm: Fz {rows[-1].contact_force_n[2]:.3f} N")
            bar.update(1)
    finally:
        bar.close()
        linear.release()
    return rows


COLUMN_DOCS = {
    "lift_mm": "upward displacement of the ball from the grasp (mm)",
    "pressure_kpa": "chamber pressure, the grasp's (kPa)",
    "contact_fx_n": "contact force on the full finger, towards the gripper axis (N)",
    "contact_fz_n": "contact force on the full finger, up (N): what holds the ball against the pull",
    "contact_force_n": "magnitude of the contact force on the full finger (N)",
    "tip_dx_mm": "tip displacement from rest towards the axis (mm)",
    "tip_dz_mm": "tip displacement from rest, up (mm)",
    "in_contact": "1 when the finger touches the ball",
    "newton_iterations": "Newton iterations from the previous row",
    "wall_s": "wall time from the previous row (s)",
}
"""The columns of a pull-out CSV, in order, and what each holds."""

CSV_COLUMNS = tuple(COLUMN_DOCS)


def pull_out_csv(config: PullOutConfig, rows: list[PullOutRow]) -> str:
    p_kpa = config.grasp_pressure_pa / units.KPA
    lines = [",".join(CSV_COLUMNS)]
    for r in rows:
        cells = [
            f"{r.lift_m / units.MM:.6g}",
            f"{p_kpa:.6g}",
            f"{r.contact_force_n[0]:.9g}",
            f"{r.contact_force_n[2]:.9g}",
            f"{float(np.linalg.norm(r.contact_force_n)):.9g}",
            f"{r.tip_disp_m[0] / units.MM:.9g}",
            f"{r.tip_disp_m[2] / units.MM:.9g}",
            str(int(r.in_contact)),
            str(r.newton_iterations),
            f"{r.wall_s:.3f}",
        ]
        lines.append(",".join(cells))
    return "\n".join(lines) + "\n"


def write_pull_out_file(config: PullOutConfig, csv_path: str | Path, *, progress: bool = False) -> Path:
    """Solve ``config`` and write the CSV and its JSON sidecar (same name, ``.json``) atomically."""
    from softgrip_env.fem.sweep_files import FEM_DISTRIBUTIONS, fem_source_state
    from softgrip_env.io_utils import atomic_write_json, atomic_write_text
    from softgrip_env.provenance import provenance

    source = fem_source_state()
    t0 = time.perf_counter()
    rows = solve_pull_out(config, progress=progress)
    csv_path = Path(csv_path)
    sidecar = {
        "format": PULL_OUT_FORMAT,
        "description": (
            "FEM half model: the fingers close on the bonded ball along the grasp's pressure ramp, then the ball "
            "is moved up the gripper axis by prescribed steps at the grasp pressure (softgrip_env.fem.pull_out)"
        ),
        "config": config.to_dict(),
        "total_s": time.perf_counter() - t0,
        **provenance(source=source, distributions=FEM_DISTRIBUTIONS),
        "columns": COLUMN_DOCS,
    }
    atomic_write_json(csv_path.with_suffix(".json"), sidecar)
    atomic_write_text(csv_path, pull_out_csv(config, rows))
    return csv_path


SHIPPED_GRASP_KPA = tuple(float(p) for p in range(5, 41, 5))
"""The shipped record's pressure ramp (kPa): the static-ball sweep's 5 kPa steps up to the 40 kPa grasp."""

SHIPPED_LIFTS_MM = tuple(round(0.1 * k, 1) for k in range(1, 21))
"""The shipped record's lifts (mm): every 0.1 mm up to 2 mm."""


def shipped_pull_out_config(mesh: str = "default") -> PullOutConfig:
    """The shipped record's configuration: the paper's load case, RS 30 mm, the 50 mm ball, a 40 kPa
    grasp (on ``mesh``; the shipped record's is the default)."""
    from softgrip_env.fem.shipped import SweepSpec

    grasp = SweepSpec("paper", 30.0, pressures_kpa=SHIPPED_GRASP_KPA, mesh=mesh).config()
    return PullOutConfig(grasp, lifts_m=tuple(v * units.MM for v in SHIPPED_LIFTS_MM))
