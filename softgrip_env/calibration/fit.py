"""Fit ``ActuationParams`` so the fast finger's quasi-static response matches pressure sweeps.

What is matched
---------------
For every sweep (free, or against the ball at a radial spacing) and every pressure in it, the
MuJoCo gripper is brought to equilibrium by a pressure staircase: starting from rest, each
pressure of the sweep is held for ``hold_s`` and the state at the end of the hold is compared
with the sweep's row. The residuals are

* the tip displacement of finger 0 in its finger frame, ``dx`` (towards the axis) and ``dz``
  (up), scaled by 2 % of the sweep's largest tip displacement, so a residual of 1 is the
  acceptance tolerance;
* for ball sweeps, the magnitude of the finger-ball contact force (the model's contact sensor
  against the FEM's ``contact_force_n``), scaled by ``force_scale_fraction`` of the largest FEM
  force, times ``force_weight``.

* with a self-weight target (:class:`~softgrip_env.calibration.data.SelfWeightTarget`: the FEM
  finger hanging under its own weight at zero pressure), the model's droop, ``dx`` and ``dz``
  after ``droop_hold_s`` at zero pressure with gravity on, scaled like the tip residuals, times
  ``droop_weight``. The sweeps leave gravity out; the droop is the only load in the fit that sees
  the finger's passive stiffness against its eccentric weight, and its two rows weigh against
  about a hundred tip and force rows, hence the weight (``droop_weight``).

Contact onset is not a residual of its own: it follows from matching the tip path and the force.

Friction is not fitted either: the fingers' Coulomb coefficient is the one the FEM used for the
ball sweeps (their sidecar's ``friction_coefficient``, :attr:`Sweep.friction_coefficient`), so the
FEM's contacts and the fitted MuJoCo fingers' share one value; the contact force matched above is
the net force, normal and friction together, so a different coefficient would bias the fitted
stiffness. Ball sweeps that record different coefficients are refused; sweeps without a sidecar keep
``initial.friction``.

How
---
``mujoco.minimize.least_squares`` (box-bounded Gauss-Newton/LM with finite differences) over
normalised parameters, in up to three stages (see :func:`fit_actuation`), each normalised by its
own start: the stiffness and ``moment_per_pressure_m3`` as multiples of their value at the
stage's start, the axis depth in mm, and ``moment_gain_per_rad_m3`` as a fraction of its pole
``EI / (L p_max)`` (:meth:`ActuationParams.moment_gain_limit_per_rad_m3`) at the stage start's
stiffness (a fixed scale, so the stiffness and the gain stay separate directions); a trial point
that softens the finger below its gain's pole holds the gain at 3/4 of that pole, so that every
point in the box, the softest finger with the largest gain included, has a finite bend. A stage's start that lies
outside its box is clipped into it with a ``RuntimeWarning``, and recorded in
:attr:`FitResult.start_clipped`.

Refusals
--------
:func:`fit_actuation` raises :class:`CalibrationRefused` (a ``ValueError``), before any file can
be written, for data it cannot fit honestly: a sweep whose pressures lie outside the actuation
range ``(0, max_pressure_pa]`` of the model being fitted (the commands would be clamped to the
maximum: a sweep written in Pa where kPa are meant does that), fewer pressure points than fitted
parameters, and a simulation that diverges at the start or at the end of the fit (MuJoCo resets a
diverged simulation to rest, which gives finite residuals that look like a fit).

Each residual evaluation runs all the needed simulations at once in one ``mujoco.batch.Batch``
whose simulations each get their own ``MjModel`` (``set_models``): the axis depth, and for the
rod the stiffness (its Young's modulus), change the model's structure and need a new build,
which is cached; the gains, and for the chain the stiffness (hinge stiffness and damping), are
written into copies of the built model.
"""

from __future__ import annotations

import copy
import functools
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from mujoco import minimize

from softgrip_env import units
from softgrip_env.calibration.data import SelfWeightTarget, Sweep
from softgrip_env.checks import InvalidTypeError, check_bool, check_int, check_real
from softgrip_env.geometry.gripper import GripperGeometry
from softgrip_env.mjcf import names
from softgrip_env.mjcf.actuation import ActuationParams, moment_gain_pole_per_rad_m3
from softgrip_env.mjcf.builder import build_model
from softgrip_env.mjcf.control import SimulationUnstable
from softgrip_env.mjcf.finger_models import registry
from softgrip_env.mjcf.queries import GripperQueries
from softgrip_env.mjcf.staircase import pressure_staircase

FIT_FIELDS = registry.get(registry.DEFAULT_FINGER_MODEL).fit_fields
"""ActuationParams fields fitted by default for the default finger model (each model names its own:
:attr:`~softgrip_env.mjcf.finger_models.base.FingerModel.fit_fields`)."""

CALIBRATION_DETECTION_GAP_M = 0.003
"""Force-free contact detection band on the ball during calibration (m)."""

CALIBRATION_PRESSURE_TIME_CONSTANT_S = 0.01
"""Pressure lag used while computing equilibria (s); the fitted files keep their own."""

_MOMENT_FIELDS = ("moment_per_pressure_m3", "moment_gain_per_rad_m3")
_GAIN_FIELDS = (*_MOMENT_FIELDS, "pressure_time_constant_s")
"""Fields that only change ``actuator_gainprm`` (no rebuild needed)."""

# Bounds of each least-squares stage on the normalised parameters: multiples of the value at the
# stage's start ("rel"), absolute SI values ("abs"), or fractions r of the gain's pole EI / (L p_max)
# ("pole", at the stage start's stiffness). At full pressure the gain scales the finger's bending
# stiffness by 1 - r: at the start's stiffness the box keeps that factor between 1/2 (the bend at
# most twice the linear one, well clear of the pole at r = 1) and 4; a softer trial stiffness is
# guarded in _from_x.
_BOUNDS = {
    "bending_stiffness_n_m2": ("rel", 0.05, 20.0),
    "moment_per_pressure_m3": ("rel", 0.05, 20.0),
    "moment_gain_per_rad_m3": ("pole", -3.0, 0.5),
    "neutral_axis_depth_m": ("abs", 0.0005, 0.0110),
}
_ABS_SCALE = {"neutral_axis_depth_m": 1e-3}
"""Unit of the normalised "abs" parameters (SI): the depth is fitted in mm."""


class CalibrationRefused(ValueError):
    """The sweeps cannot be fitted honestly (see the module docstring); nothing was written."""


@dataclass(frozen=True, kw_only=True)
class SweepCase:
    """What to simulate for one sweep: the ball's radial spacing (None: free), the pressures, and
    the ball's diameter and centre depth below the mounting face (m; None: the gripper's)."""

    spacing_m: float | None
    pressure_pa: np.ndarray
    ball_diameter_m: float | None = None
    ball_center_depth_m: float | None = None

    @classmethod
    def of(cls, sweep: Sweep) -> SweepCase:
        """The case of a sweep: its spacing, pressures and (where its sidecar records them) its ball."""
        return cls(
            spacing_m=sweep.spacing_m,
            pressure_pa=sweep.pressure_pa,
            ball_diameter_m=sweep.ball_diameter_m,
            ball_center_depth_m=sweep.ball_center_depth_m,
        )


@dataclass(frozen=True, kw_only=True)
class FitConfig:
    """Settings of :func:`fit_actuation`.

    Attributes:
        finger_model: a registered finger model (:mod:`softgrip_env.mjcf.finger_models.registry`).
        fit_fields: the ``ActuationParams`` fields to fit; empty: the finger model's ``fit_fields``.
        hold_s: time each pressure of the staircase is held before reading the state (s).
        force_weight: weight of contact-force residuals relative to tip residuals (dimensionless).
        force_scale_fraction: force residual scale as a fraction of the largest FEM force.
        free_tip_weight: weight of the free sweep's tip residuals relative to the ball sweeps'
            (the free path is what every contact case starts from).
        min_clearance_m: clearance the model must keep from the ball at pressures where the
            sweep has no contact (m).
        clearance_weight: weight of that clearance shortfall relative to tip residuals.
        max_iter: iteration limit of each least-squares solve (25: the shipped fits converge, by
            the step tolerance, within it; 8 stopped the chain's joint stage short, with 1.6x the
            converged force error).
        xtol: step-size tolerance of the solver on the normalised parameters (1e-5: far below
            the 1 % the parameters are needed to).
        fd_step: finite-difference step on the normalised parameters. The equilibria come from
            a contact solver and a finite settling time, so they carry noise far above machine
            precision; a step of 1e-4 keeps the Jacobian clear of it.
        gripper: layout for the simulations (the spacing is taken from each sweep); None: default.
        gravity: simulate with gravity, for sweeps of a load case that has it (the physical one);
            the paper's load case has none.
        droop_weight: weight of the self-weight droop residuals relative to tip residuals, where a
            fit is given a self-weight target. 10: measured on the chain (``chamber_midpoint``,
            fitted to the paper's sweeps), weights 0 / 8 / 10 / 15 / 30 gave droops of +24 / +19 /
            +17 / +13 / +6 % against the FEM's for largest contact-force errors of 0.010 /
            0.020 / 0.024 / 0.033 / 0.057 N; at 10 every validation case still passes, at 15 the
            40 mm ball's force does not (calibration/README.md).
        droop_hold_s: settling time of the droop simulation from rest (s).
    """

    finger_model: str = registry.DEFAULT_FINGER_MODEL
    fit_fields: tuple[str, ...] = ()
    hold_s: float = 0.15
    force_weight: float = 1.0
    force_scale_fraction: float = 0.05
    free_tip_weight: float = 2.0
    min_clearance_m: float = 0.05e-3
    clearance_weight: float = 50.0
    max_iter: int = 25
    xtol: float = 1e-5
    fd_step: float = 1e-4
    gripper: GripperGeometry | None = None
    gravity: bool = False
    droop_weight: float = 10.0
    droop_hold_s: float = 1.0

    def __post_init__(self) -> None:
        registry.check_name(self.finger_model)
        if isinstance(self.fit_fields, str) or not all(isinstance(f, str) for f in self.fit_fields):
            raise InvalidTypeError(f"fit_fields={self.fit_fields!r} is invalid: it must be a tuple of field names")
        if not self.fit_fields:
            object.__setattr__(self, "fit_fields", registry.get(self.finger_model).fit_fields)
        fields_ = tuple(self.fit_fields)
        unknown = [f for f in fields_ if f not in _BOUNDS]
        if unknown or len(set(fields_)) != len(fields_):
            raise ValueError(
                f"fit_fields={fields_!r} is invalid: valid values are distinct names among {sorted(_BOUNDS)}"
            )
        object.__setattr__(self, "fit_fields", fields_)

        def put(name: str, value: float | int) -> None:
            object.__setattr__(self, name, value)

        put("hold_s", check_real("hold_s", self.hold_s, 0.0, 10.0, lo_open=True, unit="s"))
        put("droop_hold_s", check_real("droop_hold_s", self.droop_hold_s, 0.0, 10.0, lo_open=True, unit="s"))
        for name in ("force_weight", "free_tip_weight", "clearance_weight", "droop_weight"):
            put(name, check_real(name, getattr(self, name), 0.0, 1e6))
        put(
            "force_scale_fraction",
            check_real("force_scale_fraction", self.force_scale_fraction, 0.0, 1.0, lo_open=True),
        )
        put("min_clearance_m", check_real("min_clearance_m", self.min_clearance_m, 0.0, 0.01, unit="m"))
        put("max_iter", check_int("max_iter", self.max_iter, 0, 10_000))
        put("xtol", check_real("xtol", self.xtol, 0.0, 1.0, lo_open=True))
        put("fd_step", check_real("fd_step", self.fd_step, 0.0, 0.1, lo_open=True))
        if self.gripper is not None and not isinstance(self.gripper, GripperGeometry):
            raise InvalidTypeError(f"gripper={self.gripper!r} is invalid: it must be a GripperGeometry or None")
        put("gravity", check_bool("gravity", self.gravity))


@dataclass
class SimulatedSweep:
    """The fast model's response on one sweep: tip displacement (n, 3) (m), contact force (n,) (N),
    and the clearance between finger and ball (n,) (m; inf beyond the detection band, < 0 when
    penetrating)."""

    tip_disp_m: np.ndarray
    contact_force_n: np.ndarray
    clearance_m: np.ndarray | None = None


@dataclass
class FitResult:
    """Outcome of a fit: parameters, per-pressure residuals, timing, solver trace.

    ``start_clipped`` lists every parameter whose value at the start of a least-squares stage lay
    outside that stage's box and was clipped into it: ``{"fields": stage fields, "field": name,
    "value": SI value, "clipped_to": SI value}``.
    """

    params: ActuationParams
    simulated: list[SimulatedSweep]
    fit_time_s: float
    iterations: int
    objective: float
    initial_objective: float
    trace: list[dict[str, Any]] = field(default_factory=list)
    start_clipped: list[dict[str, Any]] = field(default_factory=list)
    self_weight_tip_m: np.ndarray | None = None
    """The fitted model's droop (tip displacement at zero pressure, gravity on), (3,) (m), where
    the fit had a self-weight target; else None."""


class SweepSimulator:
    """Runs the pressure staircases of many sweeps for many parameter sets in one batch."""

    def __init__(
        self,
        finger_model: str,
        cases: list[SweepCase],
        *,
        hold_s: float = 0.15,
        gripper: GripperGeometry | None = None,
        nthread: int | None = None,
        gravity: bool = False,
    ):
        self.finger_model = finger_model
        self.finger = registry.get(finger_model)
        self.gravity = gravity
        self.cases = cases
        self.hold_s = hold_s
        self.gripper = GripperGeometry() if gripper is None else gripper
        self.nthread = nthread
        self._cache: dict[tuple, list[mujoco.MjModel]] = {}
        self._built_stiffness: dict[tuple, float] = {}
        self.n_builds = 0

    def _structural_key(self, p: ActuationParams) -> tuple:
        d = p.to_dict()
        for f in _GAIN_FIELDS:
            d.pop(f)
        if self.finger.stiffness_in_compiled_model:
            # the stiffness is written into the copies (e.g. the chain's hinge stiffness and damping)
            d.pop("bending_stiffness_n_m2")
        return tuple(sorted((k, round(v, 15) if isinstance(v, float) else v) for k, v in d.items()))

    def _models(self, p: ActuationParams) -> list[mujoco.MjModel]:
        key = self._structural_key(p)
        nf = self.gripper.n_fingers
        if key not in self._cache:
            models = []
            for case in self.cases:
                scene = "free" if case.spacing_m is None else "static_ball"
                g = self.gripper if case.spacing_m is None else _ball_layout(self.gripper, case)
                models.append(build_model(g, finger_model=self.finger_model, scene=scene, actuation=p))
                self.n_builds += 1
            if len(self._cache) > 64:
                self._cache.clear()
                self._built_stiffness.clear()
            self._cache[key] = models
            self._built_stiffness[key] = p.bending_stiffness_n_m2
        out = []
        for m in self._cache[key]:
            mc = copy.copy(m)
            ids = np.array(
                [mujoco.mj_name2id(mc, mujoco.mjtObj.mjOBJ_ACTUATOR, names.pressure_actuator(i)) for i in range(nf)]
            )
            self.finger.set_moment_gains(mc, ids, p.moment_per_pressure_m3, p.moment_gain_per_rad_m3)
            # Equilibria do not depend on the pressure lag; a short one lets each level settle
            # in a fraction of the hold time.
            self.finger.set_pressure_time_constant(mc, ids, CALIBRATION_PRESSURE_TIME_CONSTANT_S)
            if self.finger.stiffness_in_compiled_model:
                ratio = p.bending_stiffness_n_m2 / self._built_stiffness[key]
                for i in range(nf):
                    self.finger.scale_bending_stiffness(mc, i, ratio)
            if not self.gravity:
                mc.opt.gravity[:] = 0.0
            ball = mujoco.mj_name2id(mc, mujoco.mjtObj.mjOBJ_GEOM, names.BALL_GEOM)
            if ball >= 0:
                # force-free detection band, so the gap sensor reads the clearance before contact
                mc.geom_gap[ball] = CALIBRATION_DETECTION_GAP_M
            out.append(mc)
        return out

    def run(
        self, param_sets: list[ActuationParams], *, describe: Callable[[int, int, float], str] | None = None
    ) -> list[list[SimulatedSweep]]:
        """Simulate every case for every parameter set: ``result[k][c]`` for set k, case c.

        One batch per case (the models of a batch must share a layout); its simulations are the
        parameter sets.

        Args:
            param_sets: the parameter sets.
            describe: ``(set k, case c, pressure in Pa) -> text`` for the message of a diverged
                simulation, which then raises :class:`~softgrip_env.mjcf.control.SimulationUnstable`;
                None: a diverged simulation runs on (a fit's trial point gets large residuals).
        """
        per_set = [self._models(p) for p in param_sets]
        out: list[list[SimulatedSweep]] = [[] for _ in param_sets]
        for c, case in enumerate(self.cases):
            case_text = None if describe is None else functools.partial(_describe_case, describe, c)
            tips, forces, clear = self._run_case(
                [models[c] for models in per_set], np.asarray(case.pressure_pa, float), case_text
            )
            for k in range(len(param_sets)):
                out[k].append(SimulatedSweep(tip_disp_m=tips[k], contact_force_n=forces[k], clearance_m=clear[k]))
        return out

    def _run_case(
        self,
        models: list[mujoco.MjModel],
        pressures_pa: np.ndarray,
        describe: Callable[[int, float], str] | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q = GripperQueries(models[0])
        tip_id = q.tip_site_ids[0]
        has_object = bool((q.contact_sensor_adrs >= 0).all())
        R = self.gripper.finger_rotation(0)
        tips = np.zeros((len(models), len(pressures_pa), 3))
        forces = np.zeros((len(models), len(pressures_pa)))
        clearance = np.full((len(models), len(pressures_pa)), np.inf)
        rest: list[np.ndarray] = []
        steps = pressure_staircase(
            models,
            pressures_pa,
            hold_s=self.hold_s,
            nthread=self.nthread,
            describe=describe,
            on_rest=lambda state: rest.append(np.array(state.site_xpos[:, tip_id, :])),
        )
        for level in steps:
            j, state = level.index, level.state
            tips[:, j] = (np.array(state.site_xpos[:, tip_id, :]) - rest[0]) @ R
            if has_object:
                sd = np.array(state.sensordata)
                forces[:, j] = q.net_contact_forces_n(sd)[:, 0]
                clearance[:, j] = q.clearance_m(sd)[:, 0]
        return tips, forces, clearance


def _ball_layout(gripper: GripperGeometry, case: SweepCase) -> GripperGeometry:
    """``gripper`` with the case's radial spacing and, where the case names them, its ball."""
    if case.spacing_m is not None:
        gripper = replace(gripper, radial_spacing_m=case.spacing_m)
    if case.ball_diameter_m is not None:
        gripper = replace(gripper, ball_diameter_m=case.ball_diameter_m)
    if case.ball_center_depth_m is not None:
        gripper = replace(gripper, ball_center_depth_m=case.ball_center_depth_m)
    return gripper


def _describe_case(describe: Callable[[int, int, float], str], case: int, k: int, pressure_pa: float) -> str:
    return describe(k, case, pressure_pa)


def check_fittable(sweeps: list[Sweep], initial: ActuationParams, fit_fields: tuple[str, ...]) -> None:
    """Refuse sweeps that cannot be fitted honestly with ``initial``'s actuation range.

    Raises:
        CalibrationRefused: no sweep; a pressure outside ``(0, initial.max_pressure_pa]`` (the
            commands would be clamped: the usual cause is a sweep written in Pa where kPa are
            meant); fewer pressure points (rows above 0 Pa) than ``fit_fields``.
    """
    if not sweeps:
        raise CalibrationRefused("no sweep to fit: give at least one free or ball sweep")
    p_max = initial.max_pressure_pa
    for s in sweeps:
        top = float(np.max(s.pressure_pa))
        if top > p_max:
            hint = (
                f"; at {top / p_max:.3g} times the maximum, was the pressure_kpa column written in Pa?"
                if top > 100 * p_max
                else ""
            )
            raise CalibrationRefused(
                f"sweep {s.path.name}: pressures up to {top / units.KPA:g} kPa lie outside the actuation range "
                f"(0, {p_max / units.KPA:g}] kPa of the model fitted (max_pressure_pa={p_max!r}): every command "
                f"above it would be clamped to {p_max / units.KPA:g} kPa{hint}"
            )
    n_points = sum(int(np.count_nonzero(s.pressure_pa > 0)) for s in sweeps)
    if n_points < len(fit_fields):
        raise CalibrationRefused(
            f"{n_points} pressure point(s) above 0 kPa in {len(sweeps)} sweep(s) cannot fit {len(fit_fields)} "
            f"parameters {list(fit_fields)}: give at least {len(fit_fields)} points, or fit fewer fields"
        )


def sweep_friction_coefficient(sweeps: list[Sweep]) -> float | None:
    """The finger-ball friction coefficient that the FEM used for the ball sweeps (dimensionless),
    or None when none of them records one (see the module docstring).

    Raises:
        CalibrationRefused: ball sweeps that record different coefficients.
    """
    found = {
        s.path.name: s.friction_coefficient for s in sweeps if s.case == "ball" and s.friction_coefficient is not None
    }
    values = sorted(set(found.values()))
    if len(values) > 1:
        raise CalibrationRefused(
            f"the ball sweeps were solved with different friction coefficients {found}: one fit gives the "
            "fingers one coefficient, so fit sweeps of one friction together"
        )
    return values[0] if values else None


class _WithSelfWeight:
    """The sweeps' simulator and, after its cases, the droop: the free finger at zero pressure with
    gravity on, settled from rest for ``cfg.droop_hold_s`` (one more entry per parameter set)."""

    def __init__(self, sweeps_sim: SweepSimulator, cfg: FitConfig):
        self.sweeps_sim = sweeps_sim
        self.gripper = sweeps_sim.gripper
        self.droop_sim = SweepSimulator(
            cfg.finger_model,
            [SweepCase(spacing_m=None, pressure_pa=np.array([0.0]))],
            hold_s=cfg.droop_hold_s,
            gripper=cfg.gripper,
            gravity=True,
        )

    def run(
        self, param_sets: list[ActuationParams], *, describe: Callable[[int, int, float], str] | None = None
    ) -> list[list[SimulatedSweep]]:
        n = len(self.sweeps_sim.cases)
        droop_describe = None if describe is None else (lambda k, c, p: describe(k, n + c, p))
        droops = self.droop_sim.run(param_sets, describe=droop_describe)
        return [a + b for a, b in zip(self.sweeps_sim.run(param_sets, describe=describe), droops, strict=True)]


def _check_stable(sim: Any, sweeps: list[Sweep], params: ActuationParams, when: str) -> list[SimulatedSweep]:
    """``sim.run([params])[0]``, raising :class:`CalibrationRefused` if a simulation diverged."""

    def describe(k: int, c: int, pressure_pa: float) -> str:
        if c >= len(sweeps):
            return "the self-weight droop (zero pressure, gravity on)"
        return f"the sweep {sweeps[c].path.name} at {pressure_pa / units.KPA:g} kPa"

    try:
        return sim.run([params], describe=describe)[0]
    except SimulationUnstable as exc:
        raise CalibrationRefused(
            f"the {params.finger_model} model {when} does not give a usable fit: {exc}; nothing was written"
        ) from exc


def _residual_scales(sweeps: list[Sweep], cfg: FitConfig) -> tuple[float, float]:
    tip_ref = max(float(np.linalg.norm(s.tip_disp_m[:, [0, 2]], axis=1).max()) for s in sweeps)
    forces = [s.contact_force_n for s in sweeps if s.case == "ball" and s.contact_force_n is not None]
    f_ref = max([float(f.max()) for f in forces] + [0.0])
    return 0.02 * tip_ref, max(cfg.force_scale_fraction * f_ref, 1e-3)


def residual_vector(
    sweeps: list[Sweep],
    simulated: list[SimulatedSweep],
    cfg: FitConfig,
    *,
    precontact_only: bool = False,
    self_weight: SelfWeightTarget | None = None,
) -> np.ndarray:
    """Scaled residuals (see module docstring) of one parameter set.

    With ``precontact_only`` only the rows where the sweep has no contact count (tip and
    clearance): the part of the response that the stiffness does not change. With ``self_weight``,
    ``simulated`` holds one more entry after the sweeps' (the droop simulation), and its two droop
    rows come last; they count in every stage.
    """
    tip_scale, force_scale = _residual_scales(sweeps, cfg)
    parts = []
    sims = simulated if self_weight is None else simulated[: len(sweeps)]
    for s, sim in zip(sweeps, sims, strict=True):
        fem_force = s.contact_force_n if s.case == "ball" else None
        has_force = fem_force is not None
        free_rows = fem_force <= 0 if fem_force is not None else np.ones(len(s.pressure_pa), dtype=bool)
        rows = free_rows if precontact_only else np.ones_like(free_rows)
        weight = cfg.free_tip_weight if s.case == "free" else 1.0
        parts.append((weight * (sim.tip_disp_m - s.tip_disp_m)[rows][:, [0, 2]] / tip_scale).ravel())
        if fem_force is not None and not precontact_only:
            parts.append(cfg.force_weight * (sim.contact_force_n - fem_force) / force_scale)
        if has_force and sim.clearance_m is not None:
            # where the sweep has no contact the model must keep clear of the ball: a hinge on
            # the clearance, smooth in the parameters, keeps the contact onset in its bracket
            short = np.maximum(0.0, cfg.min_clearance_m - sim.clearance_m) * free_rows
            parts.append(cfg.clearance_weight * short / tip_scale)
    if self_weight is not None:
        droop = simulated[len(sweeps)].tip_disp_m[-1]
        parts.append(cfg.droop_weight * (droop - self_weight.tip_disp_m)[[0, 2]] / tip_scale)
    return np.concatenate(parts)


def _unit(f: str, stiffness_n_m2: float, p0: ActuationParams, length_m: float) -> float:
    """SI value of normalised parameter ``f`` = 1 in a stage started at ``p0``, for a parameter set
    whose bending stiffness is ``stiffness_n_m2``."""
    kind = _BOUNDS[f][0]
    if kind == "rel":
        return getattr(p0, f)
    if kind == "abs":
        return _ABS_SCALE[f]
    return moment_gain_pole_per_rad_m3(stiffness_n_m2, length_m, p0.max_pressure_pa)


def _to_x(p: ActuationParams, fields: tuple[str, ...], p0: ActuationParams, length_m: float) -> np.ndarray:
    return np.array([getattr(p, f) / _unit(f, p0.bending_stiffness_n_m2, p0, length_m) for f in fields])


_POLE_GUARD = 0.75
"""Largest fraction of its own pole a trial gain may reach (see :func:`_from_x`)."""


def _from_x(x: np.ndarray, fields: tuple[str, ...], p0: ActuationParams, length_m: float) -> ActuationParams:
    # every unit is fixed at the stage's start (the gain's pole at the start's stiffness): a linear
    # map, so the stiffness and the gain stay separate directions for the least squares
    ei = p0.bending_stiffness_n_m2
    values = {f: float(v) * _unit(f, ei, p0, length_m) for f, v in zip(fields, x, strict=True)}
    gain = "moment_gain_per_rad_m3"
    if gain in values:
        # a box cannot follow the pole, which moves with the trial stiffness: a trial that softens
        # the finger below its gain's pole is held at _POLE_GUARD of it, so that every point builds
        stiffness = values.get("bending_stiffness_n_m2", ei)
        limit = _POLE_GUARD * moment_gain_pole_per_rad_m3(stiffness, length_m, p0.max_pressure_pa)
        values[gain] = min(values[gain], limit)
    return p0.replace(**values)


def _bounds(fields: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = [], []
    for f in fields:
        kind, a, b = _BOUNDS[f]
        scale = _ABS_SCALE[f] if kind == "abs" else 1.0
        lo.append(a / scale)
        hi.append(b / scale)
    return np.array(lo), np.array(hi)


def fit_actuation(
    sweeps: list[Sweep],
    initial: ActuationParams,
    cfg: FitConfig,
    *,
    progress: bool = True,
    self_weight: SelfWeightTarget | None = None,
) -> FitResult:
    """Fit ``cfg.fit_fields`` of ``initial`` to ``sweeps`` (see module docstring).

    With free and ball sweeps and the stiffness among several fields, in three stages: (1) the
    other fields on the rows without contact, (2) one factor on the stiffness and both gains, set
    by least squares on the contact forces, (3) every field on every row. Otherwise stage 3 only.

    Args:
        sweeps: validated sweeps (at least one free sweep or one ball sweep).
        initial: starting parameters; their ``finger_model`` must be ``cfg.finger_model``.
        cfg: fit settings.
        progress: print one line per solver iteration.
        self_weight: the FEM finger's droop under its own weight, matched with ``cfg.droop_weight``
            (module docstring); None: no droop residual.

    Returns:
        A :class:`FitResult` (its ``simulated`` holds the sweeps' responses only).

    Raises:
        CalibrationRefused: sweeps that cannot be fitted honestly (:func:`check_fittable`), or a
            simulation that diverges at the initial or at the fitted parameters.
    """
    if initial.finger_model != cfg.finger_model:
        raise ValueError(
            f"initial.finger_model={initial.finger_model!r} differs from cfg.finger_model={cfg.finger_model!r}"
        )
    fields_ = tuple(cfg.fit_fields)
    check_fittable(sweeps, initial, fields_)
    mu = sweep_friction_coefficient(sweeps)
    if mu is not None and mu != initial.friction:
        initial = initial.replace(friction=mu)
    t0 = time.perf_counter()
    sweeps_sim = SweepSimulator(
        cfg.finger_model,
        [SweepCase.of(s) for s in sweeps],
        hold_s=cfg.hold_s,
        gripper=cfg.gripper,
        gravity=cfg.gravity,
    )
    sim: Any = sweeps_sim if self_weight is None else _WithSelfWeight(sweeps_sim, cfg)
    sw = self_weight
    r0 = residual_vector(sweeps, _check_stable(sim, sweeps, initial, "at the initial parameters"), cfg, self_weight=sw)
    current = initial
    trace: list[dict[str, Any]] = []
    clipped: list[dict[str, Any]] = []
    free = [k for k, s in enumerate(sweeps) if s.case == "free"]
    ball = [k for k, s in enumerate(sweeps) if s.case == "ball" and s.contact_force_n is not None]
    stiffness = "bending_stiffness_n_m2"
    if free and ball and stiffness in fields_ and len(fields_) > 1:
        # Stage 1: without gravity, the response before contact depends on the gains only
        # relative to the stiffness, so the other fields are fitted on the rows without contact
        # (tip path and clearance to the ball): cheap and well posed.
        current, t1, c1 = _least_squares(
            sweeps,
            sim,
            cfg,
            tuple(f for f in fields_ if f != stiffness),
            current,
            progress,
            precontact_only=True,
            self_weight=sw,
        )
        trace += t1
        clipped += c1
        # Stage 2: scaling the stiffness and both gains by one factor keeps that response and
        # scales the contact forces about in proportion: pick the factor by least squares. (It
        # leaves the gain's fraction of its pole, the normalised parameter, unchanged.)
        run = sim.run([current])[0]
        f_fem = np.concatenate([sweeps[k].contact_force_n for k in ball])
        f_mj = np.concatenate([run[k].contact_force_n for k in ball])
        if float(f_mj @ f_mj) > 0:
            scale = float(np.clip((f_fem @ f_mj) / (f_mj @ f_mj), 0.05, 20.0))
            current = current.replace(**{f: getattr(current, f) * scale for f in (stiffness, *_MOMENT_FIELDS)})
    # Stage 3 (or the only stage): every field on every sweep.
    if progress:
        r2 = residual_vector(sweeps, sim.run([current])[0], cfg, self_weight=sw)
        print(f"objective before the joint fit: {0.5 * r2 @ r2:.4g}")
    params, t3, c3 = _least_squares(sweeps, sim, cfg, fields_, current, progress, self_weight=sw)
    trace += t3
    clipped += c3
    final = _check_stable(sim, sweeps, params, "at the fitted parameters")
    r = residual_vector(sweeps, final, cfg, self_weight=sw)
    return FitResult(
        params=params,
        simulated=final[: len(sweeps)],
        self_weight_tip_m=None if sw is None else final[len(sweeps)].tip_disp_m[-1].copy(),
        fit_time_s=time.perf_counter() - t0,
        iterations=len(trace),
        objective=float(0.5 * r @ r),
        initial_objective=float(0.5 * r0 @ r0),
        trace=trace,
        start_clipped=clipped,
    )


def _least_squares(
    sweeps: list[Sweep],
    sim: Any,
    cfg: FitConfig,
    fields_: tuple[str, ...],
    start: ActuationParams,
    progress: bool,
    *,
    precontact_only: bool = False,
    self_weight: SelfWeightTarget | None = None,
) -> tuple[ActuationParams, list[dict[str, Any]], list[dict[str, Any]]]:
    """One ``mujoco.minimize.least_squares`` solve of ``fields_`` from ``start``.

    Returns:
        The solution, the solver trace, and the parameters whose start lay outside the box and
        were clipped into it (see :attr:`FitResult.start_clipped`; each also raises a
        ``RuntimeWarning``).
    """
    length_m = sim.gripper.finger.length_m

    def residual(X: np.ndarray) -> np.ndarray:
        params = [_from_x(X[:, k], fields_, start, length_m) for k in range(X.shape[1])]
        runs = sim.run(params)
        return np.stack(
            [residual_vector(sweeps, r, cfg, precontact_only=precontact_only, self_weight=self_weight) for r in runs],
            axis=1,
        )

    lo, hi = _bounds(fields_)
    x_start = _to_x(start, fields_, start, length_m)
    x0 = np.clip(x_start, lo, hi)
    clipped_start = _from_x(x0, fields_, start, length_m)
    clipped = []
    for k in np.flatnonzero(x0 != x_start):
        f = fields_[k]
        record = {
            "fields": list(fields_),
            "field": f,
            "value": getattr(start, f),
            "clipped_to": getattr(clipped_start, f),
        }
        warnings.warn(
            f"fit stage over {list(fields_)}: the start {f}={record['value']!r} lies outside the stage's box "
            f"(normalised {x_start[k]:.6g}, valid range [{lo[k]:.6g}, {hi[k]:.6g}]); it starts from "
            f"{record['clipped_to']!r} instead",
            RuntimeWarning,
            stacklevel=3,
        )
        clipped.append(record)
    x, log = minimize.least_squares(
        x0,
        residual,
        bounds=(lo, hi),
        max_iter=cfg.max_iter,
        xtol=cfg.xtol,
        eps=cfg.fd_step,
        mu_factor=10.0**0.5,
        x_scale="jac",
        verbose=minimize.Verbosity.ITER if progress else 0,
    )
    trace = [{"fields": list(fields_), "objective": float(t.objective)} for t in log]
    return _from_x(x, fields_, start, length_m), trace, clipped


def sweeps_from_simulation(
    params: ActuationParams, cases: list[SweepCase], *, hold_s: float = 0.15, gripper: GripperGeometry | None = None
) -> list[Sweep]:
    """Sweeps made by the fast model itself (for synthetic-recovery checks and comparisons)."""
    sim = SweepSimulator(params.finger_model, cases, hold_s=hold_s, gripper=gripper).run([params])[0]
    out = []
    for case, s in zip(cases, sim, strict=True):
        cols = {
            "pressure_pa": np.asarray(case.pressure_pa, dtype=float),
            "tip_dx_m": s.tip_disp_m[:, 0],
            "tip_dy_m": s.tip_disp_m[:, 1],
            "tip_dz_m": s.tip_disp_m[:, 2],
        }
        if case.spacing_m is not None:
            cols["contact_force_n"] = s.contact_force_n
            cols["in_contact"] = (s.contact_force_n > 0).astype(float)
        out.append(
            Sweep(
                path=Path(f"<simulated {params.finger_model}>"),
                case="free" if case.spacing_m is None else "ball",
                spacing_m=case.spacing_m,
                pressure_pa=cols["pressure_pa"],
                tip_disp_m=s.tip_disp_m.copy(),
                columns=cols,
            )
        )
    return out
