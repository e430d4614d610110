"""The paper's lifting-ball case as the paper ran it: the ball free on the base plate, the mount fixed.

Jo & Ngu (2024): "the only difference between the static ball experiment and lifting ball
experiment is that the ball is not bonded to the base plate and therefore is allowed to move as
a result of physical contacts with the fingers"; at 20 kPa and RS 30 mm they report the ball's
average displacement, the fingers' maximum deformation and the finger's von Mises stresses.
Nothing raises the mount. Here (scene ``free_ball``: no mount joint, no servo) the steel ball is
first seated on the plate at zero pressure, then the chamber pressure ramps to ``pressure_pa``
over ``ramp_s`` and is held for ``hold_s``; the ball's displacement is measured from its seated
position, so its sinking into the plate under its own weight is not counted as motion (it is
reported: 0.020 mm with the scene's stiff plate contact, see
:data:`softgrip_env.mjcf.builder.STIFF_PLATE_SOLIMP`).

Two load cases, each beside the FEM free-ball sweep of the same load case:

* ``gravity=False``: the paper's static analysis (no gravity load stated), against the shipped
  sweep of the ``paper`` load case (``calibration/fem_sweeps/free_ball_rs<RS>.csv``);
* ``gravity=True``: the ball's weight on the plate, against the ``physical`` load case
  (``calibration/fem_sweeps/physical/``: gravity, the rib walls' self-contact and the base
  plate). The fingers are fitted to the paper's load case, so this comparison also shows what
  the fit does not carry.

Reported (edge units): the ball's rise (vertical displacement, up positive) and its average
displacement as the paper defines it, the mean displacement of the ball's points, which for a
rigid ball is the magnitude of its displacement; the plate's force on the ball; whether the ball
is lifted (the plate carries none of it at the end of the hold: in the FEM the same rule reads
``ball_plate_force_n = 0`` with a positive rise); the fingers' maximum deformation; the finger and
ball stresses from the FEM-fitted surrogates (MuJoCo computes none) and, in the FEM columns, the
FEM's own.
"""

from __future__ import annotations

import csv
import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from softgrip_env import paths, units
from softgrip_env.calibration.data import file_sha256
from softgrip_env.calibration.surrogates import surrogates_for
from softgrip_env.experiments.common import check_pressure_pa, max_pressure_pa
from softgrip_env.experiments.scheduled_run import run_schedule, start_run
from softgrip_env.geometry import GripperGeometry
from softgrip_env.mjcf.control import SimulationUnstable, check_stable, set_chamber_pressures
from softgrip_env.mjcf.finger_models import registry

SEAT_SPEED_TOL_M_S = 1e-6
"""The ball counts as seated on the plate when its speed is below this (m/s)."""


@dataclass(frozen=True, kw_only=True)
class FreeBallConfig:
    """One free-ball run (SI).

    Attributes:
        pressure_pa: chamber pressure of all fingers (Pa), in ``[0, max_pressure_pa]`` of the actuation.
        spacing_m: radial spacing RS (m).
        finger_model: a registered finger model.
        actuation_file: fitted actuation file; None: the finger model's default.
        gravity: apply gravity (False: the paper's static load case).
        seat_s: longest time the ball is given to come to rest on the plate at zero pressure (s).
        ramp_s: pressure ramp from 0 to ``pressure_pa`` (s).
        hold_s: time the pressure is held (s).
        sample_hz: rate of the time series and video frames (Hz).
        render: film the run (needs an offscreen GL backend).
        width, height: size of each camera view (pixels).
        cameras: named cameras tiled side by side.
    """

    pressure_pa: float = 20e3
    spacing_m: float = 0.030
    finger_model: str = registry.DEFAULT_FINGER_MODEL
    actuation_file: str | None = None
    gravity: bool = False
    seat_s: float = 1.0
    ramp_s: float = 1.0
    hold_s: float = 2.0
    sample_hz: float = 25.0
    render: bool = True
    width: int = 640
    height: int = 480
    cameras: tuple[str, ...] = ("front", "closeup")

    def __post_init__(self) -> None:
        for name in ("seat_s", "ramp_s", "hold_s", "sample_hz"):
            v = getattr(self, name)
            if isinstance(v, bool) or not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name}={v!r} is invalid: it must be a finite number > 0")
        check_pressure_pa("pressure_pa", self.pressure_pa, max_pressure_pa(self.actuation_file, self.finger_model))
        GripperGeometry(radial_spacing_m=self.spacing_m)  # validates the spacing

    def pressure_at(self, t_s: float) -> float:
        """Commanded chamber pressure ``t_s`` after the ramp starts (Pa)."""
        return self.pressure_pa * min(max(t_s / self.ramp_s, 0.0), 1.0)


@dataclass
class FreeBallResult:
    """Time series (SI, from the end of seating) and summary of one run."""

    config: FreeBallConfig
    time_s: np.ndarray
    pressure_cmd_pa: np.ndarray
    pressure_pa: np.ndarray  # (n, 3) chamber pressures
    contact_force_n: np.ndarray  # (n, 3) normal force of each finger on the ball
    contact_net_force_n: np.ndarray  # (n, 3) magnitude of each finger's net contact force
    ball_disp_m: np.ndarray  # (n, 3) from the seated position
    ball_plate_force_n: np.ndarray  # (n,) normal force between ball and plate
    fingers_lift_force_n: np.ndarray  # (n,) sum of the fingers' vertical contact forces on the ball (up +)
    finger_max_deformation_m: np.ndarray  # (n,) max over fingers of the max surface displacement
    seated_sink_m: float = 0.0
    final_ball_speed_m_s: float = 0.0
    summary: dict[str, Any] = field(default_factory=dict)
    frames: list[np.ndarray] = field(default_factory=list, repr=False)
    wall_time_s: float = 0.0


def run_free_ball(config: FreeBallConfig, *, progress: bool = True) -> FreeBallResult:
    """Seat the ball, ramp and hold the pressure, and measure (renders frames when ``config.render``)."""
    t_wall = time.perf_counter()
    gripper = GripperGeometry(radial_spacing_m=config.spacing_m)
    model, data, q = start_run(gripper, "free_ball", config)
    dt = model.opt.timestep
    ball_dof = model.jnt_dofadr[model.body_jntadr[q.ball_body_id]]
    try:
        for _ in range(int(round(config.seat_s / dt))):
            mujoco.mj_step(model, data)
            if np.linalg.norm(data.qvel[ball_dof : ball_dof + 3]) < SEAT_SPEED_TOL_M_S and data.time > 10 * dt:
                break
        check_stable(model, data)
    except SimulationUnstable as exc:
        raise SimulationUnstable(f"free-ball run, seating the ball: {exc}") from exc
    seated = data.xpos[q.ball_body_id].copy()
    seated_sink = -q.object_height_above_plate_m(data)
    t0 = data.time

    def controls(t_s: float) -> None:
        set_chamber_pressures(model, data, config.pressure_at(t_s), q)

    def extra(rows: dict[str, list]) -> None:
        rows["fz"].append(float(q.net_contact_force_vectors_n(data.sensordata)[:, 2].sum()))
        rows["plate"].append(q.object_plate_force_n(data))

    what = f"free-ball run at {config.pressure_pa / units.KPA:g} kPa"
    duration_s = config.ramp_s + config.hold_s
    arr, frames = run_schedule(
        model, data, q, config, duration_s=duration_s, t0_s=t0, ball_ref_m=seated, controls=controls,
        extra=extra, extra_keys=("fz", "plate"), what=what, progress=progress,
    )  # fmt: skip
    res = FreeBallResult(
        config=config,
        time_s=arr["t"],
        pressure_cmd_pa=arr["pcmd"],
        pressure_pa=arr["p"],
        contact_force_n=arr["f"],
        contact_net_force_n=arr["fnet"],
        ball_disp_m=arr["d"],
        ball_plate_force_n=arr["plate"],
        fingers_lift_force_n=arr["fz"],
        finger_max_deformation_m=arr["dmax"],
        seated_sink_m=float(seated_sink),
        final_ball_speed_m_s=float(np.linalg.norm(data.qvel[ball_dof : ball_dof + 3])),
        frames=frames,
    )
    res.summary = summarise(res, surrogates_for(config.actuation_file, config.finger_model))
    res.wall_time_s = time.perf_counter() - t_wall
    return res


def summarise(res: FreeBallResult, surrogates=None) -> dict[str, Any]:
    """The paper's quantities of a MuJoCo run, in edge units (mm, kPa, N)."""
    cfg = res.config
    d = res.ball_disp_m[-1]
    plate = float(res.ball_plate_force_n[-1])
    out: dict[str, Any] = {
        "source": f"MuJoCo, {cfg.finger_model} finger",
        "ball_rise_mm": float(d[2] / units.MM),
        "ball_avg_displacement_mm": float(np.linalg.norm(d) / units.MM),
        "ball_plate_force_n": plate,
        "fingers_lift_force_n": float(res.fingers_lift_force_n[-1]),
        "lifted": bool(plate == 0.0 and d[2] > 0.0),
        "finger_max_deformation_mm": float(res.finger_max_deformation_m.max() / units.MM),
        "contact_force_per_finger_n": float(np.mean(res.contact_force_n[-1])),
        "ball_speed_at_end_mm_s": res.final_ball_speed_m_s / units.MM,
        "seated_sink_mm": res.seated_sink_m / units.MM,
    }
    if surrogates is not None:
        s = surrogates.evaluate(res.pressure_pa[-1], res.contact_net_force_n[-1])
        out["finger_vm_max_kpa"] = float(np.max(s["finger_vm_max_pa"]) / units.KPA)
        out["finger_vm_avg_kpa"] = float(np.mean(s["finger_vm_avg_pa"]) / units.KPA)
        out["stress_source"] = "FEM-fitted surrogates at the final pressure and net contact force"
    return out


def fem_sweep_path(spacing_m: float, gravity: bool) -> Path:
    """The shipped FEM free-ball sweep of the load case that matches ``gravity``."""
    folder = paths.sweeps_dir() / ("physical" if gravity else "")
    return folder / f"free_ball_rs{spacing_m / units.MM:g}.csv"


def fem_reference(config: FreeBallConfig) -> dict[str, Any]:
    """The FEM free-ball sweep's numbers at the run's pressure, in the summary's keys.

    The sweeps have 5 kPa steps; a pressure between two rows is interpolated linearly (said in
    ``"pressure_note"``). A missing sweep gives ``{"available": False, "reason": ...}``.
    """
    path = fem_sweep_path(config.spacing_m, config.gravity)
    load_case = "physical" if config.gravity else "paper"
    if not path.exists():
        return {"available": False, "reason": f"no shipped FEM sweep {path.name} of the {load_case} load case"}
    with path.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    cols = {k: np.array([float(r[k] or "nan") for r in rows]) for k in rows[0] if k != "case"}
    p = cols["pressure_kpa"] * units.KPA
    if not p[0] <= config.pressure_pa <= p[-1] and config.pressure_pa != 0.0:
        return {"available": False, "reason": f"{path.name} covers {p[0] / units.KPA:g}-{p[-1] / units.KPA:g} kPa"}

    def at(key: str) -> float:
        return float(np.interp(config.pressure_pa, np.concatenate([[0.0], p]), np.concatenate([[0.0], cols[key]])))

    exact = bool(np.any(np.isclose(p, config.pressure_pa)))
    rise_mm = at("ball_rise_mm")
    plate = at("ball_plate_force_n")
    out = {
        "available": True,
        "source": f"FEM, {load_case} load case ({path.name}, SHA-256 {file_sha256(path)[:12]})",
        "ball_rise_mm": rise_mm,
        "ball_avg_displacement_mm": at("ball_avg_displacement_mm"),
        "ball_plate_force_n": plate,
        "lifted": bool(plate == 0.0 and rise_mm > 0.0),
        "finger_max_deformation_mm": at("max_total_deformation_mm"),
        "contact_force_per_finger_n": at("contact_force_n"),
        "finger_vm_max_kpa": at("finger_vm_max_kpa"),
        "finger_vm_avg_kpa": at("finger_vm_avg_kpa"),
        "pressure_note": "a sweep row" if exact else "interpolated linearly between sweep rows",
    }
    return out


@dataclass
class PaperLiftComparison:
    """Both load cases, MuJoCo and FEM side by side."""

    runs: dict[str, FreeBallResult]  # "no_gravity", "gravity"
    fem: dict[str, dict[str, Any]]

    def table(self) -> dict[str, dict[str, Any]]:
        """``{case: {"mujoco": summary, "fem": reference}}``."""
        return {case: {"mujoco": self.runs[case].summary, "fem": self.fem[case]} for case in self.runs}


def reproduce_paper_lift(
    config: FreeBallConfig, *, progress: bool = True, render_gravity: bool = False
) -> PaperLiftComparison:
    """Run the paper's case without gravity (filmed) and with gravity, each beside its FEM sweep."""
    runs, fem = {}, {}
    for case, gravity in (("no_gravity", False), ("gravity", True)):
        cfg = replace(config, gravity=gravity, render=config.render and (not gravity or render_gravity))
        runs[case] = run_free_ball(cfg, progress=progress)
        fem[case] = fem_reference(cfg)
    return PaperLiftComparison(runs, fem)
