"""Stepping helpers that validate commands and detect blow-ups, and the scripted lift's timeline.

MuJoCo clamps an out-of-range control silently and lets a NaN command poison the state; these
helpers refuse both with a ``ValueError`` that names the value and the valid range, and turn a
diverged state into :class:`SimulationUnstable`, so numbers that come out are numbers.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from softgrip_env import ranges
from softgrip_env.checks import check_real
from softgrip_env.mjcf.queries import DIVERGENCE_WARNINGS, GripperQueries


class SimulationUnstable(RuntimeError):
    """MuJoCo reported a divergence (NaN/Inf state or a warning counter) during stepping."""


LIFT_PROFILES = ("cosine", "linear")
"""Mount height profiles of a :class:`LiftSchedule`: a smooth rise, or one at constant speed."""


MAX_PHASE_S = 600.0
"""Longest phase of a lift schedule (s): a grasp takes seconds, so ten minutes is a unit slip."""


@dataclass(frozen=True, kw_only=True)
class LiftSchedule:
    """The scripted grasp-and-lift timeline of the lifting scene (SI): the one schedule behind the
    lifting-ball reproduction, the tasks' scripted policy and the lift benchmarks.

    The chamber pressure of every finger ramps linearly from 0 to ``pressure_pa`` over ``close_s`` and
    stays there; ``settle_s`` after the ramp the mount rises ``lift_m`` over ``lift_s`` (``profile``:
    ``"cosine"``, a smooth start and stop, or ``"linear"``, at ``lift_m / lift_s``) and then holds for
    ``hold_s``.
    """

    pressure_pa: float
    close_s: float = 1.0
    settle_s: float = 0.5
    lift_m: float = 0.030
    lift_s: float = 1.5
    hold_s: float = 1.5
    profile: str = "cosine"

    def __post_init__(self) -> None:
        # durations of a grasp are seconds; 10 minutes is far beyond any and catches a value in ms
        for name, lo_open in (("close_s", True), ("settle_s", False), ("lift_s", True), ("hold_s", True)):
            value = check_real(name, getattr(self, name), 0.0, MAX_PHASE_S, unit="s", lo_open=lo_open)
            object.__setattr__(self, name, value)
        lift = check_real(
            "lift_m", self.lift_m, 0.0, ranges.GRIPPER_SIZE_M.hi, unit="m", reason="a lift of the gripper"
        )
        object.__setattr__(self, "lift_m", lift)
        pressure = check_real("pressure_pa", self.pressure_pa, 0.0, ranges.GAUGE_PRESSURE_PA.hi, unit="Pa")
        object.__setattr__(self, "pressure_pa", pressure)
        if self.profile not in LIFT_PROFILES:
            raise ValueError(f"profile={self.profile!r} is invalid: valid values are {LIFT_PROFILES}")

    @property
    def lift_start_s(self) -> float:
        """When the mount starts to rise (s)."""
        return self.close_s + self.settle_s

    @property
    def duration_s(self) -> float:
        """The whole run: close, settle, lift, hold (s)."""
        return self.close_s + self.settle_s + self.lift_s + self.hold_s

    def pressure_at(self, t_s: float) -> float:
        """Commanded chamber pressure at time ``t_s`` (Pa)."""
        return self.pressure_pa * min(1.0, t_s / self.close_s)

    def lift_at(self, t_s: float) -> float:
        """Commanded mount height above its start at time ``t_s`` (m)."""
        u = min(1.0, max(0.0, (t_s - self.lift_start_s) / self.lift_s))
        if self.profile == "linear":
            return self.lift_m * u
        return self.lift_m * 0.5 * (1.0 - math.cos(math.pi * u))


def check_pressures_pa(
    pressures_pa: float | Sequence[float] | np.ndarray, n_fingers: int, max_pressure_pa: float
) -> np.ndarray:
    """Validate chamber pressure commands (Pa) and broadcast a scalar to all fingers.

    Raises:
        ValueError: a value is NaN, infinite or outside ``[0, max_pressure_pa]``, or the
            number of values is neither 1 nor ``n_fingers``.
    """
    p = np.atleast_1d(np.asarray(pressures_pa, dtype=float))
    if p.ndim != 1 or p.size not in (1, n_fingers):
        raise ValueError(f"pressures_pa has shape {np.shape(pressures_pa)}: expected a scalar or ({n_fingers},)")
    for k, v in enumerate(p):
        if not math.isfinite(v) or v < 0.0 or v > max_pressure_pa:
            raise ValueError(f"pressures_pa[{k}]={v!r} Pa is invalid: valid range is [0, {max_pressure_pa}] Pa")
    return np.broadcast_to(p, (n_fingers,)).copy()


def set_chamber_pressures(
    model: mujoco.MjModel, data: mujoco.MjData, pressures_pa, queries: GripperQueries | None = None
) -> None:
    """Command the chamber pressure of every finger (Pa), validated against the actuator range."""
    q = GripperQueries(model) if queries is None else queries
    hi = float(model.actuator_ctrlrange[q.pressure_actuator_ids[0], 1])
    data.ctrl[q.pressure_actuator_ids] = check_pressures_pa(pressures_pa, q.n_fingers, hi)


def set_mount_lift(
    model: mujoco.MjModel, data: mujoco.MjData, lift_m: float, queries: GripperQueries | None = None
) -> None:
    """Command the mount height above its start (m) in the lifting scene."""
    q = GripperQueries(model) if queries is None else queries
    if q.mount_lift_id < 0:
        raise ValueError("this scene has no mount_lift actuator: build it with scene='lifting_ball'")
    lo, hi = model.actuator_ctrlrange[q.mount_lift_id]
    v = float(lift_m)
    if not math.isfinite(v) or v < lo or v > hi:
        raise ValueError(f"lift_m={lift_m!r} m is invalid: valid range is [{lo}, {hi}] m")
    data.ctrl[q.mount_lift_id] = v


def step_checked(model: mujoco.MjModel, data: mujoco.MjData, n_steps: int = 1) -> None:
    """Advance ``n_steps`` physics steps; raise :class:`SimulationUnstable` on divergence."""
    for _ in range(int(n_steps)):
        mujoco.mj_step(model, data)
    check_stable(model, data)


def check_stable(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """Raise :class:`SimulationUnstable` if MuJoCo flagged a divergence or the state is not finite."""
    bad = [w.name for w in DIVERGENCE_WARNINGS if data.warning[w].number > 0]
    if bad or not (np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all() and np.isfinite(data.act).all()):
        raise SimulationUnstable(
            f"simulation diverged at t={data.time:.4f} s (warnings: {bad or 'none'}; non-finite state: "
            f"{not np.isfinite(data.qpos).all() or not np.isfinite(data.qvel).all()})"
        )


def warning_counts(data: mujoco.MjData) -> dict[str, int]:
    """Every MuJoCo warning raised so far, by name."""
    return {mujoco.mjtWarning(i).name: int(w.number) for i, w in enumerate(data.warning) if w.number}
