"""The ball pulled upward out of a grasp, in MuJoCo, beside the FEM's pull-out record.

The FEM record (``calibration/fem_sweeps/validation/paper_pull_out_rs30_40kpa.csv``, written by
``python scripts/fem_pull_out.py``, :mod:`softgrip_env.fem.pull_out`) closes the fingers on the
bonded ball along a pressure ramp and then moves the ball up the gripper axis by prescribed steps,
reading the contact force on the finger at each. The MuJoCo fingers run the same load:

* the ``free_ball`` scene at the record's spacing, gravity off (the paper's load case), with the
  ball's motion prescribed: its free joint is set, before every step, to the prescribed position
  and velocity, and its mass and inertia are scaled by :data:`BALL_MASS_FACTOR` so that, within a
  step, the contact impulses barely move it (the fingers see a ball that moves as prescribed);
* the record's pressure ramp as a staircase, each pressure held :data:`HOLD_S` (as the fits read
  their equilibria), the ball still;
* then the lift at :data:`PULL_SPEED_M_S`, slow against the fingers' settling (their first mode
  is damped in tens of milliseconds), sampling finger 0's contact force (world frame from the
  builder's contact sensor, turned into the finger frame and onto the finger) as the ball passes
  each lift of the record.

This module reads the record as CSV and never imports the FEM.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from softgrip_env import units
from softgrip_env.geometry.gripper import GripperGeometry
from softgrip_env.mjcf import names
from softgrip_env.mjcf.actuation import ActuationParams
from softgrip_env.mjcf.builder import build_model
from softgrip_env.mjcf.control import SimulationUnstable, set_chamber_pressures
from softgrip_env.mjcf.queries import GripperQueries
from softgrip_env.sweep_format import PULL_OUT_FORMAT

HOLD_S = 0.15
"""Hold of each pressure of the ramp (s), as the fits hold theirs."""
PULL_SPEED_M_S = 1e-3
"""Speed of the prescribed lift (m/s): 1 mm/s, so each 0.1 mm takes ten of the fingers' 10 ms steps."""
BALL_MASS_FACTOR = 1e4
"""Factor on the ball's mass and inertia while its motion is prescribed (dimensionless)."""


@dataclass(frozen=True)
class PullOutRecord:
    """The FEM's pull-out, in SI.

    Attributes:
        path: the CSV.
        spacing_m: the radial spacing of its grasp (m).
        pressures_pa: its grasp's pressure ramp (Pa); the last is the grasp pressure.
        lift_m: the ball's lift of each row (m), the first 0 (the grasp).
        contact_force_n: contact force on the full finger, finger frame, per row (n, 3) (N).
        ball_diameter_m: the ball's diameter (m).
        ball_center_depth_m: its centre's depth below the mounting face (m).
    """

    path: Path
    spacing_m: float
    pressures_pa: np.ndarray
    lift_m: np.ndarray
    contact_force_n: np.ndarray
    ball_diameter_m: float
    ball_center_depth_m: float


def read_pull_out(path: str | Path) -> PullOutRecord:
    """Read a pull-out CSV and its sidecar.

    Raises:
        ValueError: the files are not a pull-out record; the message names the file.
    """
    path = Path(path)
    try:
        side = json.loads(path.with_suffix(".json").read_text())
        rows = list(csv.DictReader(path.read_text().splitlines()))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: not a pull-out record ({exc})") from None
    if side.get("format") != PULL_OUT_FORMAT or not rows:
        raise ValueError(f"{path}: format={side.get('format')!r} is not {PULL_OUT_FORMAT!r}, or no rows")
    grasp = side["config"]["grasp"]
    try:
        lift = np.array([float(r["lift_mm"]) for r in rows]) * units.MM
        force = np.array([[float(r["contact_fx_n"]), 0.0, float(r["contact_fz_n"])] for r in rows])
    except (KeyError, ValueError) as exc:
        raise ValueError(f"{path}: a row lacks a number ({exc})") from None
    return PullOutRecord(
        path=path,
        spacing_m=float(grasp["radial_spacing_m"]),
        pressures_pa=np.array(grasp["pressures_pa"], dtype=float),
        lift_m=lift,
        contact_force_n=force,
        ball_diameter_m=float(grasp["ball_diameter_m"]),
        ball_center_depth_m=float(grasp["ball_center_depth_m"]),
    )


def simulate_pull_out(record: PullOutRecord, params: ActuationParams) -> np.ndarray:
    """Finger 0's contact force (on the finger, its frame, N) at each of the record's lifts, (n, 3).

    Raises:
        SimulationUnstable: the simulation diverged (MuJoCo's warning counters are checked).
    """
    gripper = GripperGeometry(
        radial_spacing_m=record.spacing_m,
        ball_diameter_m=record.ball_diameter_m,
        ball_center_depth_m=record.ball_center_depth_m,
    )
    model = build_model(gripper, finger_model=params.finger_model, scene="free_ball", actuation=params)
    model.opt.gravity[:] = 0.0
    ball = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, names.BALL)
    model.body_mass[ball] *= BALL_MASS_FACTOR
    model.body_inertia[ball] *= BALL_MASS_FACTOR
    jnt = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, names.BALL_FREEJOINT)
    qadr, vadr = model.jnt_qposadr[jnt], model.jnt_dofadr[jnt]
    data = mujoco.MjData(model)
    q = GripperQueries(model)
    mujoco.mj_forward(model, data)
    rest_pose = data.qpos[qadr : qadr + 7].copy()
    R = gripper.finger_rotation(0)
    dt = model.opt.timestep

    def hold_ball(lift_m: float, speed_m_s: float) -> None:
        data.qpos[qadr : qadr + 7] = rest_pose
        data.qpos[qadr + 2] += lift_m
        data.qvel[vadr : vadr + 6] = 0.0
        data.qvel[vadr + 2] = speed_m_s

    def step() -> None:
        mujoco.mj_step(model, data)
        if not np.all(np.isfinite(data.qpos)) or data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number:
            raise SimulationUnstable(f"the {params.finger_model} pull-out simulation diverged at t = {data.time:.3f} s")

    def force_on_finger() -> np.ndarray:
        on_ball = q.net_contact_force_vectors_n(data.sensordata)[0]
        return -(on_ball @ R)

    for p in record.pressures_pa:
        set_chamber_pressures(model, data, float(p), q)
        for _ in range(int(round(HOLD_S / dt))):
            hold_ball(0.0, 0.0)
            step()
    out = [force_on_finger()]
    lift = 0.0
    for target in record.lift_m[1:]:
        while lift < target - 1e-12:
            dl = min(PULL_SPEED_M_S * dt, target - lift)
            hold_ball(lift, dl / dt)
            step()
            lift += dl
        hold_ball(lift, PULL_SPEED_M_S)  # the state at this lift, the ball still moving
        mujoco.mj_forward(model, data)
        out.append(force_on_finger())
    return np.array(out)
