"""Beyond the paper: which pressure lifts which ball at which spacing (the design question behind the study).

For every radial spacing and steel-ball diameter (30-60 mm) the scripted lifting run of
:mod:`softgrip_env.experiments.lifting_ball` (``LiftMapConfig.run``) is repeated at every
pressure, with that point's pressure and spacing; all pressures of one (spacing, diameter) pair
run together in one ``mujoco.batch.Batch``. The run's phases, success rule and gravity setting
apply to every point; the map's finger model and actuation file are the run's. The base plate
stays where it is in the paper's set-up, so a smaller ball sits lower. Success uses the lifting
task's rule (the ball at least 20 mm above the plate over the last second). A pair whose ball
does not fit between the fingers (ball radius >= RS) is reported as not applicable. Pressures
must lie in ``[0, max_pressure_pa]`` of the actuation; a point that diverges raises
:class:`~softgrip_env.mjcf.control.SimulationUnstable` naming it.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from mujoco import batch
from tqdm import tqdm

from softgrip_env import units
from softgrip_env.experiments.common import check_pressure_pa, max_pressure_pa
from softgrip_env.experiments.lifting_ball import LiftConfig
from softgrip_env.geometry import GripperGeometry
from softgrip_env.mjcf.builder import build_model
from softgrip_env.mjcf.finger_models import registry
from softgrip_env.mjcf.queries import GripperQueries
from softgrip_env.mjcf.staircase import check_batch_stable, raise_batch_error


@dataclass(frozen=True, kw_only=True)
class LiftMapConfig:
    """The grid (SI) and the scripted run used at each point.

    Attributes:
        finger_model: a registered finger model (``registry.names()``); every run uses it.
        actuation_file: fitted actuation file; None: the finger model's default. Every run uses it.
        pressures_pa: chamber pressures of the grid (Pa), each in ``[0, max_pressure_pa]`` of the actuation.
        spacings_m: radial spacings of the grid (m).
        ball_diameters_m: steel-ball diameters of the grid (m).
        run: the scripted run at each point (phases, success rule, gravity); its ``pressure_pa`` and
            ``spacing_m`` are set to each point's. None: ``LiftConfig(render=False)`` with this
            finger model and actuation file. Its finger model and actuation file must be these, and
            it must not render (the map films nothing).
        control_period_s: how often the commands are updated and the ball height sampled (s).
    """

    finger_model: str = registry.DEFAULT_FINGER_MODEL
    actuation_file: str | None = None
    pressures_pa: tuple[float, ...] = tuple(float(p) * units.KPA for p in range(5, 61, 5))
    spacings_m: tuple[float, ...] = (0.030, 0.035, 0.040)
    ball_diameters_m: tuple[float, ...] = (0.030, 0.040, 0.050, 0.060)
    run: LiftConfig | None = None
    control_period_s: float = 0.05

    def __post_init__(self) -> None:
        run = self.run
        if run is None:
            run = LiftConfig(render=False, finger_model=self.finger_model, actuation_file=self.actuation_file)
        for name in ("finger_model", "actuation_file"):
            if getattr(run, name) != getattr(self, name):
                raise ValueError(
                    f"run.{name}={getattr(run, name)!r} is invalid: every run of the map uses the map's "
                    f"{name}={getattr(self, name)!r}; valid value is {getattr(self, name)!r}"
                )
        if run.render:
            raise ValueError("run.render=True is invalid: the lift map writes no video; valid value is False")
        if not (math.isfinite(self.control_period_s) and self.control_period_s > 0):
            raise ValueError(f"control_period_s={self.control_period_s!r} is invalid: it must be a finite number > 0")
        if not self.pressures_pa:
            raise ValueError("pressures_pa=() is invalid: give at least one pressure (Pa)")
        limit = max_pressure_pa(self.actuation_file, self.finger_model)
        for k, p in enumerate(self.pressures_pa):
            check_pressure_pa(f"pressures_pa[{k}]", p, limit)
        object.__setattr__(self, "run", run)

    @property
    def lift_run(self) -> LiftConfig:
        """``run`` as set by the constructor (never None once built)."""
        if self.run is None:
            raise RuntimeError("LiftMapConfig.run is None: the constructor sets it")
        return self.run

    @classmethod
    def coarse(cls, **changes: Any) -> LiftMapConfig:
        """A small grid with the short run of :meth:`LiftConfig.coarse`, for tests."""
        model = {k: changes[k] for k in ("finger_model", "actuation_file") if k in changes}
        base: dict[str, Any] = dict(
            pressures_pa=(5e3, 20e3, 40e3),
            spacings_m=(0.030, 0.040),
            ball_diameters_m=(0.040, 0.050),
            run=LiftConfig.coarse(**model),
        )
        base.update(changes)
        return cls(**base)


def _point_label(labels: list[str], t_s: float, k: int) -> str:
    return f"{labels[k]} (t={t_s:.3f} s)"


@dataclass
class LiftMapResult:
    config: LiftMapConfig
    rows: list[dict[str, Any]]
    min_pressure_kpa: dict[tuple[float, float], float | None]
    wall_time_s: float


def run_lift_map(config: LiftMapConfig, *, progress: bool = True) -> LiftMapResult:
    """Run every (spacing, diameter, pressure) point of the map (module docstring)."""

    t0 = time.perf_counter()
    base = GripperGeometry()
    plate_depth = base.ball_center_depth_m + base.ball_radius_m
    rows: list[dict[str, Any]] = []
    mins: dict[tuple[float, float], float | None] = {}
    run = config.lift_run
    pairs = [(s, d) for s in config.spacings_m for d in config.ball_diameters_m]
    for s, d in tqdm(pairs, desc="lift map", unit="pair", disable=not progress):
        key = (round(s / units.MM, 6), round(d / units.MM, 6))
        if d / 2 >= s:
            mins[key] = None
            for p in config.pressures_pa:
                rows.append(
                    {
                        "spacing_mm": key[0],
                        "ball_diameter_mm": key[1],
                        "pressure_kpa": p / units.KPA,
                        "applicable": 0,
                        "lifted": None,
                        "ball_lift_mm": None,
                        "contact": None,
                    }
                )
            continue
        points = [replace(run, pressure_pa=float(p), spacing_m=s) for p in config.pressures_pa]
        g = GripperGeometry(radial_spacing_m=s, ball_diameter_m=d, ball_center_depth_m=plate_depth - d / 2)
        model = build_model(g, finger_model=config.finger_model, scene="lifting_ball", actuation=config.actuation_file)
        if not run.gravity:
            model.opt.gravity[:] = 0.0
        q = GripperQueries(model)
        n = len(points)
        labels = [
            f"lift-map case at {pt.pressure_pa / units.KPA:g} kPa, RS {key[0]:g} mm, ball {key[1]:g} mm"
            for pt in points
        ]
        b = batch.Batch(model, nsim=n)
        xpos, sensordata = b.bind("xpos"), b.bind("sensordata")
        qpos, qvel = b.bind("qpos"), b.bind("qvel")
        b.reset()
        z0 = np.array(xpos[:, q.ball_body_id, 2])
        dt = model.opt.timestep
        chunk = max(1, int(round(config.control_period_s / dt)))
        n_chunks = int(round(run.duration_s / (chunk * dt)))
        heights = np.zeros((n_chunks, n))
        touched = np.zeros(n, dtype=bool)
        ctrl = np.zeros((n, model.nu))
        for c in range(n_chunks):
            t = c * chunk * dt
            ctrl[:, q.pressure_actuator_ids] = np.array([pt.pressure_at(t) for pt in points])[:, None]
            ctrl[:, q.mount_lift_id] = run.lift_at(t)
            b.ctrl = ctrl

            case = functools.partial(_point_label, labels, t)
            try:
                b.step(nstep=chunk)
            except batch.SimulationError as exc:
                raise_batch_error(exc, case)
            check_batch_stable(b, qpos, qvel, case)
            heights[c] = np.array(xpos[:, q.ball_body_id, 2]) - z0
            touched |= q.contact_found(np.array(sensordata)).any(axis=1)
        times = (np.arange(n_chunks) + 1) * chunk * dt
        window = times >= times[-1] - run.success_hold_s
        # ball height above the plate = its rise (it starts resting on the plate)
        lifted = np.all(heights[window] >= run.success_height_m, axis=0)
        for k, pt in enumerate(points):
            rows.append(
                {
                    "spacing_mm": key[0],
                    "ball_diameter_mm": key[1],
                    "pressure_kpa": pt.pressure_pa / units.KPA,
                    "applicable": 1,
                    "lifted": int(lifted[k]),
                    "ball_lift_mm": float(heights[-1, k] / units.MM),
                    "contact": int(touched[k]),
                }
            )
        ok = np.array([pt.pressure_pa for pt in points])[lifted]
        mins[key] = float(ok.min() / units.KPA) if ok.size else None
    return LiftMapResult(config=config, rows=rows, min_pressure_kpa=mins, wall_time_s=time.perf_counter() - t0)
