"""The lifting-ball reproduction (Jo & Ngu 2024, lifting-ball case): close on the free steel ball, lift the mount.

The paper's lifting-ball case: at 20 kPa and RS 30 mm (CR 16.67 %), the first case that makes
contact, the fingers lift the 50 mm steel ball off the base plate; it reports the fingers'
maximum deformation, the ball's average displacement and the finger's maximum and average von
Mises stress. Here the scripted run is: chamber pressure ramps from 0 to ``pressure_pa`` over
``close_s``, is held for ``settle_s``, the mount then rises ``lift_m`` over ``lift_s`` and holds
for ``hold_s``. The ball counts as lifted when it stays at least ``success_height_m`` above the
base plate through the last ``success_hold_s`` of the run (the LiftingBall task's success rule,
:data:`softgrip_env.envs.lifting_ball.SUCCESS_HEIGHT_M` and ``SUCCESS_HOLD_S``). The pressure must lie
in ``[0, max_pressure_pa]`` of the run's actuation: MuJoCo would clamp a larger command silently.

Forces and stresses
-------------------
Each finger's contact with the ball is reported twice: the normal force (summed over its
contacts, ``contact_force_*_n``), which sets what friction can carry, and the magnitude of the net
contact force, normal and friction together (the builder's contact sensor,
``contact_net_force_*_n``). The stress surrogates were fitted on the FEM's net contact force, so
they are evaluated at the net force.

Two load cases
--------------
The paper's study is a static FEM analysis and states no gravity load; neither does the
embedded FEM the fingers are calibrated to. Under that load case (``gravity=False``) the ball is
carried by finger friction as soon as the fingers touch it, and the paper's result (lifted at
20 kPa and RS 30 mm, not at RS 40 mm where the fingers do not reach it) is reproduced. With
gravity (``gravity=True``) the calibrated fingers press the ball with at most about 0.6 N each
at 60 kPa, so friction carries at most 3 mu F, about 1.4 N, against the steel ball's 5.0 N
weight: the ball is not lifted at any pressure up to 60 kPa. :func:`reproduce` runs both and
reports both; the gravity run also gives the friction capacity, so the heaviest liftable ball
can be read off.

The run and its summary are here; the files it writes are in :mod:`softgrip_env.experiments.lift_outputs`
and the ``softgrip lift`` command in :mod:`softgrip_env.experiments.lift_command`.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from softgrip_env import units
from softgrip_env.calibration.surrogates import surrogates_for
from softgrip_env.envs.lifting_ball import SUCCESS_HEIGHT_M, SUCCESS_HOLD_S
from softgrip_env.experiments.common import check_pressure_pa, max_pressure_pa
from softgrip_env.experiments.scheduled_run import run_schedule, start_run
from softgrip_env.geometry import GripperGeometry
from softgrip_env.mjcf.builder import resolve_actuation
from softgrip_env.mjcf.control import (
    LiftSchedule,
    set_chamber_pressures,
    set_mount_lift,
)
from softgrip_env.mjcf.finger_models import registry


@dataclass(frozen=True, kw_only=True)
class LiftConfig:
    """The scripted lifting-ball run (SI).

    Attributes:
        pressure_pa: chamber pressure of all fingers (Pa), in ``[0, max_pressure_pa]`` of the actuation.
        spacing_m: radial spacing RS (m).
        finger_model: a registered finger model (``registry.names()``).
        actuation_file: fitted actuation file; None uses the finger model's default.
        close_s, settle_s, lift_s, hold_s: phase durations (s).
        lift_m: mount travel (m).
        success_height_m: lifted threshold above the base plate (m).
        success_hold_s: the threshold must hold over the last part of the run this long (s).
        sample_hz: rate of the time series and video frames (Hz).
        render: write the MP4/GIF (needs an offscreen GL backend).
        gravity: apply gravity (False: the paper's static load case, see the module docstring).
        ball_density_kg_m3: the ball's density (kg/m^3); the paper's solid steel by default.
        width, height: size of each camera view in the video (pixels).
        cameras: named cameras tiled side by side.
    """

    pressure_pa: float = 20e3
    spacing_m: float = 0.030
    finger_model: str = registry.DEFAULT_FINGER_MODEL
    actuation_file: str | None = None
    close_s: float = 1.0
    settle_s: float = 0.5
    lift_s: float = 1.5
    hold_s: float = 1.5
    lift_m: float = 0.030
    success_height_m: float = SUCCESS_HEIGHT_M
    success_hold_s: float = SUCCESS_HOLD_S
    sample_hz: float = 25.0
    render: bool = True
    gravity: bool = True
    ball_density_kg_m3: float = GripperGeometry().ball_density_kg_m3
    width: int = 640
    height: int = 480
    cameras: tuple[str, ...] = ("front", "closeup")

    def __post_init__(self) -> None:
        for name in ("close_s", "settle_s", "lift_s", "hold_s", "sample_hz", "success_hold_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name}={v!r} is invalid: it must be a finite number > 0")

        check_pressure_pa("pressure_pa", self.pressure_pa, max_pressure_pa(self.actuation_file, self.finger_model))
        if self.success_hold_s > self.hold_s + self.lift_s:
            raise ValueError(f"success_hold_s={self.success_hold_s} is longer than lift_s + hold_s")

    @property
    def duration_s(self) -> float:
        """The whole run (s)."""
        return self.schedule.duration_s

    @classmethod
    def coarse(cls, **changes: Any) -> LiftConfig:
        """A short, small run for tests (same phases, no video)."""
        base = cls(
            close_s=0.6, settle_s=0.3, lift_s=1.0, hold_s=1.2, sample_hz=20.0, render=False, width=160, height=128
        )
        return replace(base, **changes)

    @functools.cached_property
    def schedule(self) -> LiftSchedule:
        """The run's timeline: a cosine lift (:class:`~softgrip_env.mjcf.control.LiftSchedule`)."""
        return LiftSchedule(
            pressure_pa=self.pressure_pa,
            close_s=self.close_s,
            settle_s=self.settle_s,
            lift_m=self.lift_m,
            lift_s=self.lift_s,
            hold_s=self.hold_s,
            profile="cosine",
        )

    def pressure_at(self, t_s: float) -> float:
        """Commanded chamber pressure at time ``t_s`` (Pa), from :attr:`schedule`."""
        return self.schedule.pressure_at(t_s)

    def lift_at(self, t_s: float) -> float:
        """Commanded mount height above its start at time ``t_s`` (m), from :attr:`schedule`."""
        return self.schedule.lift_at(t_s)


@dataclass
class LiftResult:
    """Time series (SI) and summary of one run."""

    config: LiftConfig
    time_s: np.ndarray
    pressure_cmd_pa: np.ndarray
    pressure_pa: np.ndarray  # (n, 3) filtered chamber pressures
    contact_force_n: np.ndarray  # (n, 3) normal force of each finger on the ball
    contact_net_force_n: np.ndarray  # (n, 3) magnitude of each finger's net contact force (normal and friction)
    ball_height_m: np.ndarray  # above the base plate
    ball_disp_m: np.ndarray  # (n, 3) from the start
    mount_lift_m: np.ndarray
    finger_max_deformation_m: np.ndarray  # (n,) max over fingers of the max surface displacement
    finger_avg_deformation_m: np.ndarray  # (n,) mean over fingers of the average surface displacement
    summary: dict[str, Any] = field(default_factory=dict)
    frames: list[np.ndarray] = field(default_factory=list, repr=False)
    wall_time_s: float = 0.0
    ball_mass_kg: float = 0.0
    friction: float = 0.0
    gravity_m_s2: float = 0.0  # magnitude of the model's gravity in the run (0 in the paper's load case)


def run_lift(config: LiftConfig, *, progress: bool = True) -> LiftResult:
    """Run the scripted lift and measure it (renders frames when ``config.render``)."""

    t_wall = time.perf_counter()
    gripper = GripperGeometry(radial_spacing_m=config.spacing_m, ball_density_kg_m3=config.ball_density_kg_m3)
    model, data, q = start_run(gripper, "lifting_ball", config)
    ball0 = data.xpos[q.ball_body_id].copy()

    def controls(t_s: float) -> None:
        set_chamber_pressures(model, data, config.pressure_at(t_s), q)
        set_mount_lift(model, data, config.lift_at(t_s), q)

    def extra(rows: dict[str, list]) -> None:
        rows["h"].append(q.object_height_above_plate_m(data))
        rows["lift"].append(q.mount_lift_m(data))

    what = f"lifting run at {config.pressure_pa / units.KPA:g} kPa"
    arr, frames = run_schedule(
        model, data, q, config, duration_s=config.duration_s, t0_s=0.0, ball_ref_m=ball0, controls=controls,
        extra=extra, extra_keys=("h", "lift"), what=what, progress=progress,
    )  # fmt: skip
    res = LiftResult(
        config=config,
        time_s=arr["t"],
        pressure_cmd_pa=arr["pcmd"],
        pressure_pa=arr["p"],
        contact_force_n=arr["f"],
        contact_net_force_n=arr["fnet"],
        ball_height_m=arr["h"],
        ball_disp_m=arr["d"],
        mount_lift_m=arr["lift"],
        finger_max_deformation_m=arr["dmax"],
        finger_avg_deformation_m=arr["davg"],
        frames=frames,
    )
    res.ball_mass_kg = float(model.body_mass[q.ball_body_id])
    res.friction = resolve_actuation(config.actuation_file, config.finger_model).friction
    res.gravity_m_s2 = float(np.linalg.norm(model.opt.gravity))
    res.summary = summarise(res, surrogates_for(config.actuation_file, config.finger_model))
    res.wall_time_s = time.perf_counter() - t_wall
    return res


def summarise(res: LiftResult, surrogates=None) -> dict[str, Any]:
    """The paper's quantities for the run, in edge units (mm, kPa, N).

    ``surrogates`` (``calibration.surrogates.StressSurrogates``) give the stresses from the final
    chamber pressures and net contact forces; None reports them as not available.
    """
    cfg = res.config
    final_window = res.time_s >= res.time_s[-1] - cfg.success_hold_s
    lifted = bool(np.all(res.ball_height_m[final_window] >= cfg.success_height_m))
    f_final = res.contact_force_n[-1]
    out: dict[str, Any] = {
        "lifted": lifted,
        "ball_lift_mm": float(res.ball_disp_m[-1, 2] / units.MM),
        "ball_height_above_plate_mm": float(res.ball_height_m[-1] / units.MM),
        "ball_avg_displacement_mm": float(np.linalg.norm(res.ball_disp_m[-1]) / units.MM),
        "finger_max_deformation_mm": float(res.finger_max_deformation_m.max() / units.MM),
        "finger_avg_deformation_mm": float(res.finger_avg_deformation_m[-1] / units.MM),
        "contact_force_final_n": [float(v) for v in f_final],
        "contact_force_max_n": [float(v) for v in res.contact_force_n.max(axis=0)],
        "contact_net_force_final_n": [float(v) for v in res.contact_net_force_n[-1]],
        "mount_lift_mm": float(res.mount_lift_m[-1] / units.MM),
        "gravity": cfg.gravity,
        "load_case": f"with gravity ({res.gravity_m_s2:g} m/s^2)"
        if cfg.gravity
        else "the paper's static load case: no gravity load",
        "pressure_kpa": cfg.pressure_pa / units.KPA,
        "spacing_mm": cfg.spacing_m / units.MM,
        "finger_model": cfg.finger_model,
        "success_rule": f"ball >= {cfg.success_height_m / units.MM:g} mm above the base plate over the last "
        f"{cfg.success_hold_s:g} s",
    }
    if cfg.gravity:
        # what friction can carry, from the grip just before the mount starts to rise
        before = int(np.searchsorted(res.time_s, cfg.close_s + cfg.settle_s)) - 1
        grip_n = float(res.contact_force_n[max(before, 0)].sum())
        out["ball_weight_n"] = res.ball_mass_kg * res.gravity_m_s2
        out["grip_normal_force_n"] = grip_n
        out["friction_coefficient"] = res.friction
        out["grip_friction_capacity_n"] = res.friction * grip_n
        out["liftable_mass_by_friction_kg"] = res.friction * grip_n / res.gravity_m_s2
    if surrogates is not None:
        s = surrogates.evaluate(res.pressure_pa[-1], res.contact_net_force_n[-1])
        out["finger_vm_max_kpa"] = float(np.max(s["finger_vm_max_pa"]) / units.KPA)
        out["finger_vm_avg_kpa"] = float(np.mean(s["finger_vm_avg_pa"]) / units.KPA)
        out["ball_stress_max_kpa"] = float(np.max(s["ball_stress_max_pa"]) / units.KPA)
        out["stress_source"] = (
            "calibration surrogates fitted on the FEM sweeps, at the final pressure and net contact force "
            "(not computed by MuJoCo)"
        )
    else:
        out["finger_vm_max_kpa"] = None
        out["finger_vm_avg_kpa"] = None
        out["ball_stress_max_kpa"] = None
        out["stress_source"] = "not available: neither the actuation file nor the finger model's default has surrogates"
    return out


def reproduce(
    config: LiftConfig, *, progress: bool = True, render_gravity: bool = False
) -> tuple[LiftResult, LiftResult]:
    """Run the paper's load case (no gravity) and the same run with gravity (module docstring).

    The video is made of the paper's load case; ``render_gravity`` also films the gravity run.
    """
    paper = run_lift(replace(config, gravity=False), progress=progress)
    with_gravity = run_lift(replace(config, gravity=True, render=config.render and render_gravity), progress=progress)
    return paper, with_gravity
