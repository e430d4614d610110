"""The ``evaluate`` stage: a fitted design in MuJoCo, per spacing and object: contact onset, grip capacity, stresses.

For one design, radial spacing and object, on the fitted chain (or rod) fingers of the design's
geometry, in the lifting scene with gravity:

* **contact onset**: the lowest pressure at which a finger touches the object, from a
  quasi-static pressure staircase (:func:`softgrip_env.mjcf.staircase.pressure_staircase`) in
  steps of ``onset_step_pa`` up to the largest evaluation pressure, the object resting on the
  base plate; its resolution is that step. None when no pressure of the staircase touches.
* **grip capacity** at each pressure: the largest object mass the scripted pick-up lifts, by
  bisection. The run is the pick-up run of :mod:`softgrip_env.experiments.lifting_ball` (its
  :class:`~softgrip_env.mjcf.control.LiftSchedule` with the phases of ``LiftConfig.coarse()``:
  close, settle, raise the mount 30 mm, hold) and its success rule (the object at least 20 mm
  above the plate through the last second); that module's ``run_lift`` builds the paper's
  default finger and sphere, so the run is repeated here on the design's geometry and object,
  all pressures at once in one ``mujoco.batch.Batch`` per bisection step. The bisection is on
  the logarithm of the mass between ``min_mass_kg`` and ``max_mass_kg``: after ``n_bisection``
  halvings the capacity is known to a factor ``(max/min) ** (1 / 2 ** n_bisection)`` (1.03 with
  the defaults), and it is reported as the largest mass seen lifted. It assumes that a heavier
  object is never lifted where a lighter one is not. A capacity that reaches ``max_mass_kg`` is
  marked censored; one below ``min_mass_kg`` is 0.
* **stresses**: the peak finger von Mises stress and the object's peak contact stress from the
  stress surrogates fitted to the design's own FEM sweeps
  (:mod:`softgrip_env.calibration.surrogates`), at each pressure and the largest net finger
  contact force at the end of the settle phase of the lightest object's run. Where they do not
  exist for the design the values are None: with free sweeps only, the finger stress is the
  surrogate of free bending (it has no contact term, ``stress_source`` says so) and the object
  stress is None; the object stress is given only for the object the FEM ball stands for (the
  50 mm sphere).

The object's friction with the fingers and the plate is the fitted ``friction``; it stands on the
design's base plate (its top one ball radius below ``ball_center_depth_m``), centred on the axis.
"""

from __future__ import annotations

import copy
import functools
import math
from dataclasses import asdict, dataclass
from typing import Any

import mujoco
import numpy as np
from mujoco import batch

from softgrip_env import units
from softgrip_env.calibration.surrogates import StressSurrogates
from softgrip_env.checks import check_int, check_real
from softgrip_env.designs.design import DESIGN_BALL_DIAMETER_M, Design
from softgrip_env.envs.lifting_ball import SUCCESS_HEIGHT_M, SUCCESS_HOLD_S
from softgrip_env.envs.objects import SHAPES, ObjectSpec, apply_object
from softgrip_env.experiments.lifting_ball import LiftConfig
from softgrip_env.mjcf.actuation import ActuationParams
from softgrip_env.mjcf.builder import build_model
from softgrip_env.mjcf.control import LiftSchedule
from softgrip_env.mjcf.queries import GripperQueries
from softgrip_env.mjcf.staircase import check_batch_stable, pressure_staircase, raise_batch_error

_COARSE_RUN = LiftConfig.coarse()
"""The phases of the pick-up run (``LiftConfig.coarse()``: 0.6 s close, 0.3 s settle, 1.0 s lift, 1.2 s hold)."""

_OBJECT_SIZE_M = (0.005, 0.2)
"""Object extents (m): :class:`~softgrip_env.envs.objects.ObjectSpec` takes (0, 0.2] m; 5 mm is the
smallest object three fingers of a few mm reach around, and catches a size in m given for mm."""


@dataclass(frozen=True, kw_only=True)
class ObjectShape:
    """An object to grip: a sphere, an upright cylinder or an upright box, with its full extents (m).

    Attributes:
        shape: ``"sphere"``, ``"cylinder"`` or ``"box"``.
        size_m: (x, y, z) extents (m): a sphere's (d, d, d), a cylinder's (d, d, h), a box's sides.
    """

    shape: str
    size_m: tuple[float, float, float]

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise ValueError(f"shape={self.shape!r} is invalid: valid values are {SHAPES}")
        if isinstance(self.size_m, str) or len(self.size_m) != 3:
            raise ValueError(f"size_m={self.size_m!r} is invalid: three extents (m)")
        a, b, c = (
            check_real(f"size_m[{k}]", s, *_OBJECT_SIZE_M, unit="m", reason="a graspable object")
            for k, s in enumerate(self.size_m)
        )
        size = (a, b, c)
        # ObjectSpec checks that the extents fit the shape (a sphere's are equal...)
        ObjectSpec(shape=self.shape, size_m=size, density_kg_m3=1000.0, friction=1.0)
        object.__setattr__(self, "size_m", size)

    @classmethod
    def parse(cls, text: str) -> ObjectShape:
        """``sphere:50``, ``cylinder:40x60`` (diameter x height), ``box:35x35x50`` (sides), in mm.

        Raises:
            ValueError: naming the text and the valid forms.
        """
        forms = "sphere:D, cylinder:DxH or box:AxBxC in mm (e.g. sphere:50)"
        shape, _, dims = text.partition(":")
        try:
            mm = [float(v) for v in dims.lower().split("x")] if dims else []
        except ValueError:
            mm = []
        n = {"sphere": 1, "cylinder": 2, "box": 3}.get(shape)
        if n is None or len(mm) != n:
            raise ValueError(f"object {text!r} is invalid: valid forms are {forms}")
        m = [v * units.MM for v in mm]
        size = (m[0], m[0], m[0]) if n == 1 else (m[0], m[0], m[1]) if n == 2 else (m[0], m[1], m[2])
        try:
            return cls(shape=shape, size_m=size)
        except ValueError as exc:
            raise ValueError(f"object {text!r}: {exc} (the object is given in mm)") from exc

    @property
    def label(self) -> str:
        """``sphere 50 mm``, ``cylinder 40x60 mm``, ``box 35x35x50 mm``."""
        mm = [f"{s / units.MM:g}" for s in self.size_m]
        dims = mm[0] if self.shape == "sphere" else f"{mm[0]}x{mm[2]}" if self.shape == "cylinder" else "x".join(mm)
        return f"{self.shape} {dims} mm"

    @property
    def is_fem_ball(self) -> bool:
        """Whether this is the object of the FEM ball sweeps (the 50 mm sphere)."""
        return self.shape == "sphere" and math.isclose(self.size_m[0], DESIGN_BALL_DIAMETER_M, rel_tol=1e-9)

    def spec(self, friction: float) -> ObjectSpec:
        """The scene object with this friction, of water's density (the study sets its mass)."""
        return ObjectSpec(shape=self.shape, size_m=self.size_m, density_kg_m3=1000.0, friction=friction)


@dataclass(frozen=True, kw_only=True)
class EvaluationConfig:
    """Settings of the ``evaluate`` stage (SI).

    Attributes:
        pressures_pa: chamber pressures at which capacity and stresses are evaluated (Pa), ascending.
        onset_step_pa: pressure step of the contact-onset staircase (Pa): the onset's resolution.
        onset_hold_s: time each staircase level is held (s): the fitted fingers settle in 0.1 s.
        min_mass_kg: lower end of the capacity bisection (kg).
        max_mass_kg: upper end of the capacity bisection (kg).
        n_bisection: halvings of the log-mass bracket (dimensionless count).
    """

    pressures_pa: tuple[float, ...] = (20e3, 40e3, 60e3)
    onset_step_pa: float = 1e3
    onset_hold_s: float = 0.15
    min_mass_kg: float = 1e-3
    max_mass_kg: float = 2.0
    n_bisection: int = 8

    def __post_init__(self) -> None:
        if isinstance(self.pressures_pa, str) or not self.pressures_pa:
            raise ValueError(f"pressures_pa={self.pressures_pa!r} is invalid: at least one pressure (Pa)")
        p = tuple(
            check_real(f"pressures_pa[{k}]", v, 0.0, 100e3, unit="Pa", lo_open=True)
            for k, v in enumerate(self.pressures_pa)
        )
        if any(b <= a for a, b in zip(p, p[1:], strict=False)):
            raise ValueError(f"pressures_pa={self.pressures_pa!r} is invalid: strictly ascending")
        object.__setattr__(self, "pressures_pa", p)
        object.__setattr__(
            self, "onset_step_pa", check_real("onset_step_pa", self.onset_step_pa, 10.0, 10e3, unit="Pa")
        )
        object.__setattr__(self, "onset_hold_s", check_real("onset_hold_s", self.onset_hold_s, 0.01, 10.0, unit="s"))
        lo = check_real("min_mass_kg", self.min_mass_kg, 1e-6, 100.0, unit="kg")
        hi = check_real("max_mass_kg", self.max_mass_kg, lo, 100.0, unit="kg", lo_open=True, reason="above min_mass_kg")
        object.__setattr__(self, "min_mass_kg", lo)
        object.__setattr__(self, "max_mass_kg", hi)
        object.__setattr__(self, "n_bisection", check_int("n_bisection", self.n_bisection, 1, 30))

    def to_dict(self) -> dict[str, Any]:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    @property
    def schedule_phases(self) -> dict[str, float]:
        """The pick-up run's phases (s) and lift (m)."""
        c = _COARSE_RUN
        return {
            "close_s": c.close_s,
            "settle_s": c.settle_s,
            "lift_s": c.lift_s,
            "hold_s": c.hold_s,
            "lift_m": c.lift_m,
        }


def _scene(
    design: Design, spacing_m: float, obj: ObjectShape, params: ActuationParams, finger_model: str
) -> tuple[mujoco.MjModel, GripperQueries]:
    gripper = design.gripper(spacing_m)
    model = build_model(gripper, finger_model=finger_model, scene="lifting_ball", actuation=params)
    q = GripperQueries(model)
    spec = obj.spec(params.friction)
    apply_object(model, q.ball_geom_id, q.ball_body_id, spec)
    # the object stands on the design's base plate, centred on the axis
    z = gripper.base_plate_top_m + float(spec.half_extents_m[2])
    model.body_pos[q.ball_body_id] = (0.0, 0.0, z)
    adr = model.jnt_qposadr[model.body_jntadr[q.ball_body_id]]
    model.qpos0[adr : adr + 3] = (0.0, 0.0, z)
    mujoco.mj_setConst(model, mujoco.MjData(model))
    return model, q


def _with_mass(model: mujoco.MjModel, q: GripperQueries, obj: ObjectShape, friction: float, mass_kg: float):
    # the mass may lie beyond ObjectSpec's density range (a heavy test mass): scale its inertia instead
    m = copy.copy(model)
    spec = obj.spec(friction)
    m.body_mass[q.ball_body_id] = mass_kg
    m.body_inertia[q.ball_body_id] = spec.principal_inertia_kg_m2 * (mass_kg / spec.mass_kg)
    mujoco.mj_setConst(m, mujoco.MjData(m))
    return m


def contact_onset_pa(model: mujoco.MjModel, q: GripperQueries, cfg: EvaluationConfig, label: str) -> float | None:
    """First staircase pressure at which a finger touches the object (Pa), None if none does."""
    top = cfg.pressures_pa[-1]
    n = max(1, int(math.ceil(top / cfg.onset_step_pa - 1e-9)))
    levels = np.minimum(cfg.onset_step_pa * np.arange(1, n + 1), top)

    def describe(k: int, p: float) -> str:
        return f"contact-onset staircase of {label} at {p / units.KPA:g} kPa"

    for level in pressure_staircase([model], levels, hold_s=cfg.onset_hold_s, nthread=1, describe=describe):
        if bool(q.contact_found(np.array(level.state.sensordata))[0].any()):
            return level.pressure_pa
    return None


def _lift_runs(
    models: list[mujoco.MjModel], q: GripperQueries, pressures_pa: np.ndarray, labels: list[str]
) -> tuple[np.ndarray, np.ndarray]:
    """Run the pick-up schedule on every model at its pressure; returns (lifted (n,), grip net force (n,) N)."""
    c = _COARSE_RUN
    schedules = [
        LiftSchedule(
            pressure_pa=float(p),
            close_s=c.close_s,
            settle_s=c.settle_s,
            lift_m=c.lift_m,
            lift_s=c.lift_s,
            hold_s=c.hold_s,
        )
        for p in pressures_pa
    ]
    base = models[0]
    n = len(models)
    b = batch.Batch(base, nsim=n, nthread=1)
    b.set_models(models)
    xpos, sensordata = b.bind("xpos"), b.bind("sensordata")
    qpos, qvel = b.bind("qpos"), b.bind("qvel")
    b.reset()
    z0 = np.array(xpos[:, q.ball_body_id, 2])
    dt = base.opt.timestep
    n_steps = int(round(schedules[0].duration_s / dt))
    settle_end = int(round(schedules[0].lift_start_s / dt))
    ctrl = np.zeros((n, base.nu))
    heights = np.zeros((n_steps, n))
    grip = np.zeros(n)
    for k in range(n_steps):
        t = k * dt
        ctrl[:, q.pressure_actuator_ids] = np.array([s.pressure_at(t) for s in schedules])[:, None]
        ctrl[:, q.mount_lift_id] = schedules[0].lift_at(t)
        b.ctrl = ctrl
        case = functools.partial(_label, labels, t)
        try:
            b.step(nstep=1)
        except batch.SimulationError as exc:
            raise_batch_error(exc, case)
        heights[k] = np.array(xpos[:, q.ball_body_id, 2]) - z0
        if k + 1 == settle_end:
            check_batch_stable(b, qpos, qvel, case)
            grip = q.net_contact_forces_n(np.array(sensordata)).max(axis=1)
    check_batch_stable(b, qpos, qvel, functools.partial(_label, labels, n_steps * dt))
    times = (np.arange(n_steps) + 1) * dt
    window = times >= times[-1] - SUCCESS_HOLD_S
    lifted = np.all(heights[window] >= SUCCESS_HEIGHT_M, axis=0)
    return lifted, grip


def _label(labels: list[str], t_s: float, k: int) -> str:
    return f"{labels[k]} (t={t_s:.3f} s)"


def evaluate_case(
    design: Design,
    spacing_m: float,
    obj: ObjectShape,
    params: ActuationParams,
    surrogates: StressSurrogates | None,
    *,
    contact_surrogates: bool,
    cfg: EvaluationConfig,
) -> dict[str, Any]:
    """One design, spacing and object (module docstring); SI values, one entry per pressure.

    Args:
        design: the design.
        spacing_m: radial spacing (m).
        obj: the object.
        params: the fitted fingers.
        surrogates: stress surrogates fitted to the design's sweeps, or None.
        contact_surrogates: whether they were fitted on ball sweeps (have a contact term).
        cfg: the stage's settings.

    Returns:
        ``{"applicable": bool, "onset_pa": float | None, "pressures_pa": [...], "capacity_kg": [...],
        "capacity_censored": [...], "grip_force_n": [...], "finger_vm_max_pa": [...],
        "object_stress_max_pa": [...], "stress_source": str}``.
    """
    label = f"{design.name} RS {spacing_m / units.MM:g} mm, {obj.label}"
    n = len(cfg.pressures_pa)
    out: dict[str, Any] = {"pressures_pa": list(cfg.pressures_pa)}
    spec = obj.spec(params.friction)
    if not spec.max_horizontal_radius_m < spacing_m:
        # the open fingers' inner faces stand spacing_m from the axis: the object does not fit between them
        return {**out, "applicable": False, "onset_pa": None, "stress_source": "object wider than the spacing"}
    model, q = _scene(design, spacing_m, obj, params, params.finger_model)
    onset = contact_onset_pa(model, q, cfg, label)
    pressures = np.asarray(cfg.pressures_pa)
    labels = [f"pick-up of {label} at {p / units.KPA:g} kPa" for p in pressures]
    lo = np.full(n, cfg.min_mass_kg)
    hi = np.full(n, cfg.max_mass_kg)
    f = params.friction
    ends = [_with_mass(model, q, obj, f, m) for m in (*lo, *hi)]
    lifted_ends, grip_ends = _lift_runs(ends, q, np.concatenate([pressures, pressures]), labels + labels)
    lifted_lo, lifted_hi = lifted_ends[:n], lifted_ends[n:]
    grip = grip_ends[:n]
    for _ in range(cfg.n_bisection):
        mid = np.sqrt(lo * hi)
        runs = [_with_mass(model, q, obj, f, float(m)) for m in mid]
        ok, _grip = _lift_runs(runs, q, pressures, labels)
        lo = np.where(ok, mid, lo)
        hi = np.where(ok, hi, mid)
    capacity = np.where(lifted_hi, cfg.max_mass_kg, np.where(lifted_lo, lo, 0.0))
    vm: list[float | None] = [None] * n
    obj_stress: list[float | None] = [None] * n
    if surrogates is None:
        source = "none: the design's sweeps have no stress columns"
    else:
        s = surrogates.evaluate(pressures, grip)
        vm = [float(v) for v in s["finger_vm_max_pa"]]
        if contact_surrogates and obj.is_fem_ball:
            obj_stress = [float(v) for v in s["ball_stress_max_pa"]]
            source = "surrogates fitted to the design's free and ball FEM sweeps"
        elif contact_surrogates:
            source = "finger: surrogates of the design's FEM sweeps; object: none (the FEM ball is the 50 mm sphere)"
        else:
            source = "finger: free-bending surrogate (free sweeps only, no contact term); object: none"
    return {
        **out,
        "applicable": True,
        "onset_pa": onset,
        "capacity_kg": [float(c) for c in capacity],
        "capacity_censored": [bool(c) for c in lifted_hi],
        "grip_force_n": [float(g) for g in grip],
        "finger_vm_max_pa": vm,
        "object_stress_max_pa": obj_stress,
        "stress_source": source,
    }
