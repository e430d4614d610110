"""Fit the fingertip pad's MuJoCo contact law to the analytic fluid-finger load-deflection curve.

The fitted files (document, names, loading, writing) are :mod:`softgrip_env.calibration.fingertip_pad_files`;
the ``softgrip fit-fingertip-pad`` command is :mod:`softgrip_env.calibration.fingertip_pad_command`.

    softgrip fit-fingertip-pad --initial-pressure-kpa 10

Target
------
The analytic model of Subramaniam and Marappan (2014) (:mod:`softgrip_env.analytical.fluid_finger`,
the paper's force balance) gives the vertical deflection ``b`` of the pad pressed on a flat plate by
a total normal load ``F = W2 L`` (load per length times the pad's length), at a chosen initial fluid
pressure. The fitted loads are ``F_k = F_max (k / n)^2``, ``k = 1..n`` (denser at small loads, where
the curve bends most), with ``F_max = 20 N`` and ``n = 24`` by default. The static-ball grasp presses
each pad with about 0.5-6 N (10-60 kPa chamber pressure), but the range goes on to 20 N, 75-80 % of the
load at which the default pad's contact covers its whole width (25-27 N, the end of the analytic
model): fitted only up to 6 N, the sigmoid impedance saturates just past the range and the law
softens there (slope ``K / (1 - dmax)``) while the analytic pad stiffens, so a harder squeeze would
sink in too far. At 20 N the analytic wall strain is 22-30 % (0-20 kPa), beyond the 15 % up to which
the model's linear wall law is adequate; the fit follows the model as it stands.

MuJoCo side
-----------
A small standalone ``MjSpec`` (:class:`PlateRig`): ``n`` copies of the pad's ellipsoid, each on its own
body on a vertical slide pushed down by a motor with force ``F_k`` onto a plane, without gravity,
with the gripper scenes' solver options (``discrete`` integrator, Newton, elliptic cones, impratio
100, the chain's 10 ms timestep). Each pad starts at the analytic deflection and is stepped until its
contact force balances its load within ``EQUILIBRIUM_RTOL`` (else :class:`PadFitError`); the
penetration there is the MuJoCo deflection. The contact law is written in force terms,
``F = K d(r)^2 r / (dmax^2 (1 - d(r)))`` (:class:`softgrip_env.mjcf.fingertip_pad.FingertipPad`), and the
rig's ``solref`` is ``K`` times the rig's measured inverse weight, exactly as the gripper builder does.

Fit
---
Six parameters, ``x = (log10 K, d0, dmax, log10 width, midpoint, power)``, box-bounded, with
``mujoco.minimize.least_squares`` in two stages: first on the closed-form static law (force residuals
divided by the analytic stiffness, ``(F(b_k) - F_k) / (dF/db)_k / b_n``, which are the deflection
residuals to first order; several starting points, the best kept), then on the simulated rig
(deflection residuals ``(r_k - b_k) / b_n``) from the first stage's optimum. The error reported is
that of the simulated rig against the analytic model: RMS and max of the absolute (m) and relative
deflection error over the loads, and the per-load table, in the fitted file.

Output
------
``calibration/fitted/fingertip_pad_<p>kpa.json`` (never overwritten): the pad (SI), the analytic
model's parameters and initial state, the load range, the rig, the fit (parameters, bounds,
iterations, objectives), the error summary and table, the package version and the fit time.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import mujoco
import numpy as np
from mujoco import minimize
from scipy.optimize import brentq

from softgrip_env import units
from softgrip_env.analytical.fluid_finger import (
    DEFAULT_YOUNG_MODULUS_PA,
    FluidFinger,
    ForceBalance,
    max_deflection_m,
    solve_initial_state,
    solve_load_sweep,
    state_at_deflection,
)
from softgrip_env.mjcf.finger_models import registry
from softgrip_env.mjcf.fingers import FINGER_CONAFFINITY, FINGER_CONTYPE
from softgrip_env.mjcf.fingertip_pad import (
    DEFAULT_LENGTH_M,
    DEFAULT_RADIUS_M,
    DEFAULT_WALL_THICKNESS_M,
    FingertipPad,
    contact_inverse_weight,
)

DEFAULT_MAX_LOAD_N = 20.0
"""Top of the fitted load range (N): 75-80 % of the default pad's full-contact load (module docstring)."""

DEFAULT_N_LOADS = 24
"""Loads in the fit (dimensionless count)."""

EQUILIBRIUM_RTOL = 1e-9
"""A rig pad is at rest when its contact force matches the load to this fraction (dimensionless)."""

_PARAMETERS = ("log10_stiffness_n_per_m", "impedance_min", "impedance_max", "log10_width_m", "midpoint", "power")
_LOWER = np.array([-2.0, 1e-4, 0.5, -6.0, 0.02, 1.0])
_UPPER = np.array([8.0, 0.9999, 0.9999, -2.0, 0.98, 8.0])
_RIG_OMEGA_RAD_S = 30.0  # target contact-mode frequency of the rig pads (sets their mass; not the result)
_RIG_MAX_STEPS = 20000
_RIG_CHUNK_STEPS = 50
_RIG_SPACING_M = 0.05
_IMPRATIO = 100.0  # as the gripper scenes (softgrip_env.mjcf.builder)
_FD_EPS = 1e-6  # finite-difference step of the simulated stage (relative); equilibria are converged far below it


class PadFitError(RuntimeError):
    """The rig did not reach equilibrium, or the fit could not run."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class PadFitConfig:
    """What to fit: the pad geometry, the analytic model's material and pressure, the load range.

    Attributes:
        initial_pressure_pa: initial gauge fluid pressure ``p1`` (Pa).
        radius_m: pad radius ``R`` (m).
        wall_thickness_m: wall thickness ``t`` (m).
        length_m: pad length (m); the load per length times it is the total force.
        young_modulus_pa: wall Young's modulus of the analytic model (Pa).
        max_load_n: top of the load range (N).
        n_loads: number of loads (dimensionless count, >= 6: one per parameter).
        timestep_s: rig timestep (s).
        damping_ratio: pad contact damping ratio (dimensionless).
        max_iter: iterations of each least-squares stage (dimensionless count).
    """

    initial_pressure_pa: float = 10.0 * units.KPA
    radius_m: float = DEFAULT_RADIUS_M
    wall_thickness_m: float = DEFAULT_WALL_THICKNESS_M
    length_m: float = DEFAULT_LENGTH_M
    young_modulus_pa: float = DEFAULT_YOUNG_MODULUS_PA
    max_load_n: float = DEFAULT_MAX_LOAD_N
    n_loads: int = DEFAULT_N_LOADS
    timestep_s: float = registry.get(registry.DEFAULT_FINGER_MODEL).default_timestep_s
    damping_ratio: float = 1.0
    max_iter: int = 100

    def __post_init__(self) -> None:
        # the geometry, modulus and pressure are checked by FluidFinger / solve_initial_state
        self.finger()
        solve_initial_state(self.finger(), self.initial_pressure_pa)
        checks = (
            ("max_load_n", self.max_load_n, 0.0, 1e3),
            ("timestep_s", self.timestep_s, 1e-5, 0.05),
            ("damping_ratio", self.damping_ratio, 0.0, 10.0),
        )
        for name, value, lo, hi in checks:
            if not (isinstance(value, int | float) and math.isfinite(value) and lo < value <= hi):
                raise ValueError(f"{name}={value!r} is invalid: valid range is ({lo}, {hi}]")
        for name, value, lo, hi in (("n_loads", self.n_loads, 6, 200), ("max_iter", self.max_iter, 1, 10000)):
            if not (isinstance(value, int) and not isinstance(value, bool) and lo <= value <= hi):
                raise ValueError(f"{name}={value!r} is invalid: valid range is integers {lo}..{hi}")
        capacity = self.full_contact_load_n()
        if self.max_load_n >= capacity:
            raise ValueError(
                f"max_load_n={self.max_load_n!r} is invalid: valid range is (0, {capacity!r}) N, below the load at "
                "which the analytic contact covers the pad's whole width"
            )

    def full_contact_load_n(self) -> float:
        """Total load at which the analytic contact covers the whole width, the model's end (N)."""
        finger = self.finger()
        b_end = max_deflection_m(finger, self.initial_pressure_pa) * (1.0 - 1e-9)
        state = state_at_deflection(finger, initial_pressure_pa=self.initial_pressure_pa, vertical_deflection_m=b_end)
        return finger.total_force_n(state.load_n_per_m)

    def finger(self) -> FluidFinger:
        """The analytic model's finger (SI)."""
        return FluidFinger(
            radius_m=self.radius_m,
            wall_thickness_m=self.wall_thickness_m,
            length_m=self.length_m,
            young_modulus_pa=self.young_modulus_pa,
        )

    def loads_n(self) -> np.ndarray:
        """The fitted loads ``F_max (k / n)^2``, ``k = 1..n`` (N)."""
        k = np.arange(1, self.n_loads + 1)
        return self.max_load_n * (k / self.n_loads) ** 2


def analytic_deflections_m(cfg: PadFitConfig, loads_n: np.ndarray) -> np.ndarray:
    """Vertical deflection of the analytic model under total loads (m).

    Args:
        cfg: pad and model parameters.
        loads_n: total normal loads on the pad (N).

    Returns:
        ``b`` for each load (m), from the paper's force balance.
    """
    finger = cfg.finger()
    states = solve_load_sweep(
        finger,
        initial_pressure_pa=cfg.initial_pressure_pa,
        loads_n_per_m=[float(f) / finger.length_m for f in loads_n],
        force_balance=ForceBalance.PAPER,
    )
    return np.array([s.vertical_deflection_m for s in states])


def _pad_from_x(x: np.ndarray, template: FingertipPad) -> FingertipPad:
    x = np.clip(x, _LOWER, _UPPER)  # the solver's trial points can round past a bound
    return dataclasses.replace(
        template,
        contact_stiffness_n_per_m=float(10.0 ** x[0]),
        impedance_min=float(x[1]),
        impedance_max=float(x[2]),
        impedance_width_m=float(10.0 ** x[3]),
        impedance_midpoint=float(x[4]),
        impedance_power=float(x[5]),
    )


def _x_from_pad(pad: FingertipPad) -> np.ndarray:
    return np.array(
        [
            math.log10(pad.contact_stiffness_n_per_m),
            pad.impedance_min,
            pad.impedance_max,
            math.log10(pad.impedance_width_m),
            pad.impedance_midpoint,
            pad.impedance_power,
        ]
    )


def unfitted_pad(cfg: PadFitConfig, *, source: str = "unfitted") -> FingertipPad:
    """The pad of ``cfg`` with its analytic initial state and a placeholder contact law.

    Args:
        cfg: pad and model parameters.
        source: the pad's ``source`` text.

    Returns:
        A :class:`FingertipPad` whose geometry, pressure and mass are final and whose contact law
        is a starting point (``K`` from the secant stiffness at the top load).
    """
    initial = solve_initial_state(cfg.finger(), cfg.initial_pressure_pa)
    b_top = analytic_deflections_m(cfg, np.array([cfg.max_load_n]))[0]
    return FingertipPad(
        radius_m=cfg.radius_m,
        wall_thickness_m=cfg.wall_thickness_m,
        length_m=cfg.length_m,
        initial_pressure_pa=cfg.initial_pressure_pa,
        young_modulus_pa=cfg.young_modulus_pa,
        inflated_depth_m=initial.depth_m,
        fluid_area_m2=2.0 * initial.quarter_area_m2,
        contact_stiffness_n_per_m=0.05 * cfg.max_load_n / b_top,
        impedance_min=0.5,
        impedance_max=0.95,
        impedance_width_m=b_top,
        impedance_midpoint=0.5,
        impedance_power=2.0,
        damping_ratio=cfg.damping_ratio,
        source=source,
    )


def static_penetration_m(pad: FingertipPad, load_n: float) -> float:
    """Penetration at which the closed-form static law holds a load (m), by root finding.

    Args:
        pad: the pad and its law.
        load_n: normal load (N), > 0.

    Returns:
        ``r`` with ``pad.static_force_n(r) = load_n`` (m).
    """
    hi = 1e-3 * pad.radius_m
    while float(pad.static_force_n(hi)) < load_n:
        hi *= 2.0
        if hi > 1.0:
            raise PadFitError(f"the pad's law cannot hold {load_n!r} N within 1 m of penetration")
    return float(brentq(lambda r: float(pad.static_force_n(r)) - load_n, 0.0, hi, xtol=1e-16, rtol=1e-14))


class PlateRig:
    """Pads on vertical slides pressed onto a flat plate by known loads, one pad per load.

    Args:
        pad: the pad (geometry and damping ratio; its law is set per run).
        loads_n: the loads (N), one rig pad each.
        timestep_s: physics timestep (s).
    """

    def __init__(self, pad: FingertipPad, loads_n: np.ndarray, *, timestep_s: float):
        self.loads_n = np.asarray(loads_n, dtype=float)
        n = len(self.loads_n)
        # Pad mass: sets only how fast the rig settles (the law is written per inverse weight).
        stiffness_guess = 3.0 * float(self.loads_n.max()) / pad.inflated_depth_m
        self.pad_mass_kg = stiffness_guess / _RIG_OMEGA_RAD_S**2
        spec = mujoco.MjSpec()
        spec.modelname = "fingertip_pad_plate_rig"
        opt = spec.option
        opt.timestep = timestep_s
        opt.integrator = mujoco.mjtIntegrator.mjINT_DISCRETE
        opt.solver = mujoco.mjtSolver.mjSOL_NEWTON
        opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
        opt.impratio = _IMPRATIO
        opt.tolerance = 1e-14
        opt.iterations = 100
        opt.gravity = [0.0, 0.0, 0.0]
        spec.worldbody.add_geom(
            name="plate",
            type=mujoco.mjtGeom.mjGEOM_PLANE,
            size=[n * _RIG_SPACING_M + 1.0, 1.0, 0.1],
            contype=1,
            conaffinity=1 | FINGER_CONTYPE,
        )
        for k in range(n):
            body = spec.worldbody.add_body(
                name=f"pad{k}",
                pos=[k * _RIG_SPACING_M, 0.0, pad.inflated_depth_m],
                mass=self.pad_mass_kg,
                inertia=[1e-3, 1e-3, 1e-3],
                explicitinertial=True,
            )
            body.add_joint(name=f"slide{k}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1])
            # the pad's depth points down (-z), its radius along x, its length along y
            body.add_geom(
                name=f"pad{k}_geom",
                type=mujoco.mjtGeom.mjGEOM_ELLIPSOID,
                size=[pad.radius_m, pad.length_m / 2, pad.inflated_depth_m],
                contype=FINGER_CONTYPE,
                conaffinity=FINGER_CONAFFINITY,
                condim=4,
                priority=1,
                solimp=list(pad.solimp),
                solref=[-1.0, -2.0],
                density=0,
            )
            act = spec.add_actuator(name=f"load{k}", target=f"slide{k}")
            act.trntype = mujoco.mjtTrn.mjTRN_JOINT
            act.gainprm = [1.0] + [0.0] * 9
            act.ctrllimited = 0
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self.geom_ids = np.array(
            [mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, f"pad{k}_geom") for k in range(n)]
        )
        self._pad_of_geom = {int(g): k for k, g in enumerate(self.geom_ids)}
        self.inverse_weight_per_kg = self._measure_inverse_weight(pad)

    def _measure_inverse_weight(self, pad: FingertipPad) -> float:
        self._set_law(pad, 1.0)
        self._reset(np.full(len(self.loads_n), 0.25 * pad.inflated_depth_m))
        mujoco.mj_forward(self.model, self.data)
        weights = [contact_inverse_weight(self.model, self.data, k) for k in range(self.data.ncon)]
        if len(weights) != len(self.loads_n):
            raise PadFitError(f"rig: {len(weights)} contacts for {len(self.loads_n)} pads")
        return float(np.mean(weights))

    def _set_law(self, pad: FingertipPad, inverse_weight_per_kg: float) -> None:
        self.model.geom_solref[self.geom_ids] = pad.solref(inverse_weight_per_kg)
        self.model.geom_solimp[self.geom_ids] = pad.solimp

    def _reset(self, penetrations_m: np.ndarray) -> None:
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = -np.asarray(penetrations_m, dtype=float)
        self.data.qvel[:] = 0.0
        self.data.ctrl[:] = -self.loads_n

    def equilibrium_penetrations_m(self, pad: FingertipPad, start_m: np.ndarray) -> np.ndarray:
        """Simulate the rig with ``pad``'s law to rest and return each pad's penetration (m).

        Args:
            pad: the law to simulate (its geometry must be the rig's).
            start_m: starting penetrations, one per load (m).

        Returns:
            The equilibrium penetrations (m), one per load.

        Raises:
            PadFitError: a pad is not at rest after the step limit.
        """
        m, d = self.model, self.data
        self._set_law(pad, self.inverse_weight_per_kg)
        self._reset(start_m)
        forces = np.zeros(len(self.loads_n))
        f6 = np.zeros(6)
        for _ in range(_RIG_MAX_STEPS // _RIG_CHUNK_STEPS):
            for _ in range(_RIG_CHUNK_STEPS):
                mujoco.mj_step(m, d)
            if not np.all(np.isfinite(d.qpos)):
                raise PadFitError("rig: the state diverged")
            forces[:] = 0.0
            pen = np.full(len(self.loads_n), np.nan)
            for c in range(d.ncon):
                con = d.contact[c]
                pads = [self._pad_of_geom[int(g)] for g in con.geom if int(g) in self._pad_of_geom]
                if len(pads) != 1:
                    raise PadFitError(
                        f"rig: contact {c} between geoms {tuple(con.geom)} is not between one pad and the plate"
                    )
                k = pads[0]
                mujoco.mj_contactForce(m, d, c, f6)
                forces[k] += f6[0]
                pen[k] = -con.dist
            balanced = np.all(np.abs(forces - self.loads_n) <= EQUILIBRIUM_RTOL * self.loads_n)
            if balanced and np.all(np.isfinite(pen)):
                return pen
        worst = float(np.max(np.abs(forces - self.loads_n) / self.loads_n))
        raise PadFitError(f"rig: not at rest after {_RIG_MAX_STEPS} steps (force balance off by {worst:.3e})")

    def describe(self) -> dict[str, Any]:
        """The rig's settings, for the fitted file."""
        o = self.model.opt
        return {
            "timestep_s": float(o.timestep),
            "integrator": "discrete",
            "solver": "Newton",
            "cone": "elliptic",
            "impratio": float(o.impratio),
            "tolerance": float(o.tolerance),
            "pad_mass_kg": self.pad_mass_kg,
            "inverse_weight_per_kg": self.inverse_weight_per_kg,
            "equilibrium_rtol": EQUILIBRIUM_RTOL,
        }


@dataclasses.dataclass(frozen=True)
class PadFitResult:
    """A fitted pad, its errors against the analytic model and the fit's record."""

    pad: FingertipPad
    config: PadFitConfig
    loads_n: np.ndarray
    analytic_m: np.ndarray
    mujoco_m: np.ndarray
    closed_form_m: np.ndarray
    rig: dict[str, Any]
    fit: dict[str, Any]
    fit_duration_s: float

    @property
    def error_m(self) -> np.ndarray:
        """MuJoCo minus analytic deflection, per load (m)."""
        return self.mujoco_m - self.analytic_m

    def error_summary(self) -> dict[str, float]:
        """RMS and max of the absolute (m) and relative deflection error over the loads."""
        e = self.error_m
        rel = e / self.analytic_m
        return {
            "rms_abs_m": float(np.sqrt(np.mean(e * e))),
            "max_abs_m": float(np.max(np.abs(e))),
            "rms_rel": float(np.sqrt(np.mean(rel * rel))),
            "max_rel": float(np.max(np.abs(rel))),
            "closed_form_vs_simulation_max_rel": float(
                np.max(np.abs(self.closed_form_m - self.mujoco_m) / self.mujoco_m)
            ),
        }


def _least_squares(x0: np.ndarray, residual, max_iter: int, eps: float | None = None):
    kwargs = {} if eps is None else {"eps": eps}
    x, trace = minimize.least_squares(
        x0, residual, bounds=(_LOWER, _UPPER), max_iter=max_iter, verbose=minimize.Verbosity.SILENT, **kwargs
    )
    return np.asarray(x).ravel(), trace


def fit_fingertip_pad(cfg: PadFitConfig) -> PadFitResult:
    """Fit the pad's contact law to the analytic curve (module docstring).

    Args:
        cfg: pad, model and load range.

    Returns:
        The fitted pad and its errors.

    Raises:
        PadFitError: the rig does not settle.
        ValueError, FluidFingerSolveError: from the analytic model for bad parameters.
    """
    t0 = time.perf_counter()
    loads = cfg.loads_n()
    b = analytic_deflections_m(cfg, loads)
    template = unfitted_pad(cfg, source="fitted by softgrip_env.calibration.fingertip_pad_fit")

    # stage 1: closed-form static law; force residuals divided by the analytic stiffness dF/db,
    # i.e. deflection errors to first order, so the small loads weigh as much as in stage 2
    compliance_m_per_n = 1.0 / np.gradient(loads, b)

    def force_residual(X: np.ndarray) -> np.ndarray:
        X = X.reshape(len(_PARAMETERS), -1)
        out = np.empty((len(loads), X.shape[1]))
        for j in range(X.shape[1]):
            force_error = _pad_from_x(X[:, j], template).static_force_n(b) - loads
            out[:, j] = force_error * compliance_m_per_n / b[-1]
        return out

    base = _x_from_pad(template)
    starts = []
    for dmax in (0.95, 0.999):
        for width_factor in (0.5, 1.0, 2.0, 3.0):
            for d0, power in ((0.3, 1.5), (0.5, 3.0), (0.8, 2.0), (0.3, 4.0)):
                x = base.copy()
                x[1], x[2], x[3], x[5] = d0, dmax, base[3] + math.log10(width_factor), power
                starts.append(np.clip(x, _LOWER, _UPPER))
    best_x, best_cost, stage1_iters = None, math.inf, 0
    for x0 in starts:
        x, trace = _least_squares(x0, force_residual, cfg.max_iter)
        r = force_residual(x[:, None])[:, 0]
        cost = float(0.5 * r @ r)
        stage1_iters += len(trace)
        if cost < best_cost:
            best_x, best_cost = x, cost
    if best_x is None:
        raise RuntimeError("the closed-form stage of the pad fit found no start with a finite cost")
    stage1_pad = _pad_from_x(best_x, template)

    # stage 2: the simulated rig, deflection residuals
    rig = PlateRig(template, loads, timestep_s=cfg.timestep_s)

    def deflection_residual(X: np.ndarray) -> np.ndarray:
        X = X.reshape(len(_PARAMETERS), -1)
        out = np.empty((len(loads), X.shape[1]))
        for j in range(X.shape[1]):
            pen = rig.equilibrium_penetrations_m(_pad_from_x(X[:, j], template), b)
            out[:, j] = (pen - b) / b[-1]
        return out

    r_initial = deflection_residual(best_x[:, None])[:, 0]
    x, trace = _least_squares(best_x, deflection_residual, cfg.max_iter, eps=_FD_EPS)
    pad = _pad_from_x(x, template)
    mj = rig.equilibrium_penetrations_m(pad, b)
    r_final = (mj - b) / b[-1]
    closed = np.array([static_penetration_m(pad, float(f)) for f in loads])
    fit = {
        "parameters": list(_PARAMETERS),
        "lower_bounds": _LOWER.tolist(),
        "upper_bounds": _UPPER.tolist(),
        "stage1_closed_form": {
            "starts": len(starts),
            "iterations": stage1_iters,
            "objective": best_cost,
            "x": best_x.tolist(),
            "pad_law": {k: v for k, v in stage1_pad.to_dict().items() if k.startswith(("contact_", "impedance_"))},
        },
        "stage2_simulated": {
            "iterations": len(trace),
            "initial_objective": float(0.5 * r_initial @ r_initial),
            "objective": float(0.5 * r_final @ r_final),
            "x": x.tolist(),
        },
    }
    return PadFitResult(
        pad=pad,
        config=cfg,
        loads_n=loads,
        analytic_m=b,
        mujoco_m=mj,
        closed_form_m=closed,
        rig=rig.describe(),
        fit=fit,
        fit_duration_s=time.perf_counter() - t0,
    )
