"""Scripted policies that do better than the open-loop ramp-then-lift on the tasks with headroom: a
paced lift, a lift to the goal, and a grip kept under the stress limits."""

from __future__ import annotations

from dataclasses import replace
from typing import Any, cast

import gymnasium as gym
import numpy as np

from softgrip_env.envs.lifting_ball import LiftingBallEnv
from softgrip_env.envs.scripted import RampThenLift


def flat_observation(observation: Any) -> np.ndarray:
    """The flat observation of a task: itself, or the ``"observation"`` entry of a goal-conditioned one."""
    return observation["observation"] if isinstance(observation, dict) else observation


def lifting_task(env: gym.Env) -> LiftingBallEnv:
    """The lifting task under ``env``'s wrappers (:class:`RampThenLift` has checked that it is one)."""
    return cast(LiftingBallEnv, env.unwrapped)


def part_slice(env: gym.Env, name: str) -> slice:
    """Where the observation part ``name`` lies in the flat observation of ``env``."""
    offset = 0
    for part, size in lifting_task(env).observation_structure.items():
        if part == name:
            return slice(offset, offset + size)
        offset += size
    raise ValueError(f"{env.unwrapped.spec.id if env.unwrapped.spec else env} has no observation part {name!r}")


class PacedRampThenLift(RampThenLift):
    """:class:`RampThenLift` with its own mount speed and travel, for any lifting task (dict observations too).

    Args:
        env: the (possibly wrapped) lifting env.
        pressure_pa: final chamber pressure (Pa), within [0, p_max].
        lift_speed_m_s: mount speed of the lift (m/s), at most the task's full speed.
        lift_m: mount travel (m).
        ramp_s: duration of the pressure ramp (s).
        settle_s: wait between the end of the ramp and the lift (s).
    """

    def __init__(
        self,
        env: gym.Env,
        pressure_pa: float,
        *,
        lift_speed_m_s: float,
        lift_m: float = 0.030,
        ramp_s: float = 1.0,
        settle_s: float = 0.5,
    ) -> None:
        super().__init__(env, pressure_pa, ramp_s=ramp_s, settle_s=settle_s, lift_m=lift_m)
        full_m_s = float(lifting_task(env).lift_speed_m_s)
        if not 0.0 < lift_speed_m_s <= full_m_s:
            raise ValueError(f"lift_speed_m_s={lift_speed_m_s!r} is invalid: valid range is (0, {full_m_s}] m/s")
        self.schedule = replace(self.schedule, lift_s=max(lift_m, 1e-12) / lift_speed_m_s)

    def __call__(self, observation: Any, step: int) -> np.ndarray:
        """The action at control step ``step`` (dimensionless)."""
        return super().__call__(flat_observation(observation), step)


class GoalLift(PacedRampThenLift):
    """For PickPlace: the ramp-then-lift's grip, then the mount steered so that the achieved goal meets
    the desired one (a proportional law on their height difference, at most ``lift_speed_m_s``).

    Args:
        env: the PickPlace env.
        pressure_pa: final chamber pressure (Pa).
        lift_speed_m_s: largest mount speed (m/s).
        gain: the command is ``gain x`` the height error over one full-speed control step, clipped
            (dimensionless, > 0).
    """

    def __init__(self, env: gym.Env, pressure_pa: float, *, lift_speed_m_s: float, gain: float = 0.5) -> None:
        super().__init__(env, pressure_pa, lift_speed_m_s=lift_speed_m_s)
        self.gain = float(gain)
        self._most = lift_speed_m_s / float(lifting_task(env).lift_speed_m_s)

    def __call__(self, observation: Any, step: int) -> np.ndarray:
        a = super().__call__(observation, step)
        if step >= self.lift_step:
            error_m = float(observation["desired_goal"][2] - observation["achieved_goal"][2])
            a[self._n_pressure] = min(self._most, max(-self._most, self.gain * error_m / self._lift_step_m))
        return a


class StressLimitedLift(PacedRampThenLift):
    """For StressAwareGrasp: the pressure rises at ``rate_pa_s`` while every stress is below ``margin`` of
    its limit and falls at that rate above it (the observation's ``stress_limit_fraction``), so the grip
    settles just under the limits; the mount follows the paced lift.

    Args:
        env: the StressAwareGrasp env.
        lift_speed_m_s: mount speed of the lift (m/s).
        margin: fraction of the limits the grip aims at (dimensionless, in (0, 1]).
        rate_pa_s: pressure change per second (Pa/s).
    """

    def __init__(self, env: gym.Env, *, lift_speed_m_s: float, margin: float = 0.95, rate_pa_s: float = 40e3) -> None:
        u = lifting_task(env)
        super().__init__(env, u.max_pressure_pa, lift_speed_m_s=lift_speed_m_s)
        self.margin = float(margin)
        self._dp_pa = float(rate_pa_s) * u.ctrl_dt_s
        self._stress_slice = part_slice(env, "stress_limit_fraction")
        self._p_pa = 0.0

    def __call__(self, observation: Any, step: int) -> np.ndarray:
        a = super().__call__(observation, step)
        if step == 0:
            self._p_pa = 0.0
        ratio = float(np.max(flat_observation(observation)[self._stress_slice]))
        step_pa = self._dp_pa if ratio < self.margin else -self._dp_pa
        self._p_pa = min(self._max_pressure_pa, max(0.0, self._p_pa + step_pa))
        a[: self._n_pressure] = 2.0 * self._p_pa / self._max_pressure_pa - 1.0
        return a


class WaitOutImpulses(PacedRampThenLift):
    """For DisturbedLift: grip as the ramp-then-lift does but keep the object on the plate until the
    mount's impulses have come and gone, then lift at the task's full speed.

    An impulse shows as the mount standing more than ``threshold_m`` above its own target; the
    disturbance lasts ``duration_s`` from the first one (the task's documented 1.5 s).

    Args:
        env: the DisturbedLift env.
        pressure_pa: final chamber pressure (Pa).
        duration_s: how long the disturbance lasts after its first impulse (s).
        threshold_m: mount height over its target that counts as an impulse (m).
    """

    def __init__(self, env: gym.Env, pressure_pa: float, *, duration_s: float, threshold_m: float = 5e-4) -> None:
        super().__init__(env, pressure_pa, lift_speed_m_s=float(lifting_task(env).lift_speed_m_s))
        self._duration_steps = round(duration_s / lifting_task(env).ctrl_dt_s)
        self.threshold_m = float(threshold_m)
        self._height_index = part_slice(env, "mount_height_m").start
        self._first_seen: int | None = None

    def __call__(self, observation: Any, step: int) -> np.ndarray:
        flat = flat_observation(observation)
        a = super().__call__(flat, step)
        if step == 0:
            self._first_seen = None
        target_m = float(flat[self._target_index])
        if self._first_seen is None and float(flat[self._height_index]) - target_m > self.threshold_m:
            self._first_seen = step
        if self._first_seen is None or step < self._first_seen + self._duration_steps:
            a[self._n_pressure] = -1.0  # the mount stays at the bottom of its slide
        else:
            a[self._n_pressure] = min(1.0, max(-1.0, (self.lift_m - target_m) / self._lift_step_m))
        return a


__all__ = [
    "GoalLift",
    "PacedRampThenLift",
    "StressLimitedLift",
    "WaitOutImpulses",
    "flat_observation",
    "lifting_task",
    "part_slice",
]
