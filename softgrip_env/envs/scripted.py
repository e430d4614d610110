"""A scripted grasp-and-lift policy for the lifting tasks: ramp the pressure, wait, lift the mount, hold."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np

from softgrip_env.envs.base import SoftGripEnv
from softgrip_env.envs.lifting_ball import LiftingBallEnv
from softgrip_env.mjcf.control import LiftSchedule


class RampThenLift:
    """Open-loop policy for ``LiftingBall-v0`` and ``Grasp-v0``: close, settle, lift, hold.

    It follows a :class:`~softgrip_env.mjcf.control.LiftSchedule` (the lifting-ball reproduction's
    timeline) with a linear lift at the task's full mount speed: all fingers get the same pressure,
    ramped linearly from 0 to ``pressure_pa`` over ``ramp_s``; after a further ``settle_s`` the mount
    target (read from the observation's ``mount_target_m`` part) rises at ``lift_speed_m_s`` until it
    reaches ``lift_m``, then holds. The action at control step ``k`` commands the schedule's state at
    the end of that step, ``t = (k + 1) ctrl_dt_s``.

    Args:
        env: the (possibly wrapped) lifting env; its action layout is read from ``unwrapped``.
        pressure_pa: final chamber pressure (Pa), within [0, p_max].
        ramp_s: duration of the pressure ramp (s).
        settle_s: wait between the end of the ramp and the lift (s).
        lift_m: mount travel (m).
    """

    def __init__(
        self, env: gym.Env, pressure_pa: float, *, ramp_s: float = 1.0, settle_s: float = 0.5, lift_m: float = 0.030
    ) -> None:
        u = env.unwrapped
        if not isinstance(u, SoftGripEnv):
            raise TypeError(f"env={env!r} is not a SoftGrip task: RampThenLift needs one")
        if not isinstance(u, LiftingBallEnv):
            raise ValueError(f"{type(u).__name__} has no mount command: RampThenLift needs a lifting task")
        if not (math.isfinite(pressure_pa) and 0.0 <= pressure_pa <= u.max_pressure_pa):
            raise ValueError(f"pressure_pa={pressure_pa!r} is invalid: valid range is [0, {u.max_pressure_pa}] Pa")
        speed_m_s = float(u.lift_speed_m_s)
        self.schedule = LiftSchedule(
            pressure_pa=float(pressure_pa),
            close_s=ramp_s,
            settle_s=settle_s,
            lift_m=lift_m,
            lift_s=max(lift_m, 1e-12) / speed_m_s,
            profile="linear",
        )
        self.pressure_pa = float(pressure_pa)
        self.lift_m = float(lift_m)
        self._dt_s = u.ctrl_dt_s
        self.lift_step = round(self.schedule.lift_start_s / u.ctrl_dt_s)
        """First control step whose action raises the mount."""
        self._lift_step_m = speed_m_s * u.ctrl_dt_s
        self._max_pressure_pa = u.max_pressure_pa
        self._n_pressure = u.action_structure["chamber_pressure"]
        offset = 0
        for name, size in u.observation_structure.items():
            if name == "mount_target_m":
                break
            offset += size
        self._target_index = offset
        assert u.action_space.shape is not None  # a Box
        self._shape: tuple[int, ...] = u.action_space.shape

    def __call__(self, observation: np.ndarray, step: int) -> np.ndarray:
        """The action at control step ``step`` (0 = the first step after reset), dimensionless."""
        t_s = (step + 1) * self._dt_s
        a = np.empty(self._shape, dtype=np.float32)
        a[: self._n_pressure] = 2.0 * self.schedule.pressure_at(t_s) / self._max_pressure_pa - 1.0
        to_go_m = self.schedule.lift_at(t_s) - float(observation[self._target_index])
        a[self._n_pressure] = min(1.0, max(-1.0, to_go_m / self._lift_step_m))
        return a


def run_episode(
    env: gym.Env,
    policy: RampThenLift,
    *,
    seed: int | None = None,
    options: dict | None = None,
    stop_on_success: bool = False,
) -> dict:
    """Run one episode of ``policy`` on ``env``.

    Args:
        env: a lifting env (with its time limit, as ``gym.make`` returns it).
        policy: the scripted policy.
        seed: reset seed.
        options: reset options (``Grasp-v0`` takes ``{"object": ObjectSpec}``).
        stop_on_success: end the episode at the first step where ``info["is_success"]`` holds.

    Returns:
        ``success`` (bool: success reached at some step), ``steps`` (count), ``max_height_m`` (m),
        ``sim_unstable`` (bool), ``reset_info`` and ``final_info`` (the info dicts).
    """
    obs, reset_info = env.reset(seed=seed, options=options)
    success, max_height, unstable, info, step = False, -math.inf, False, reset_info, 0
    while True:
        obs, _, terminated, truncated, info = env.step(policy(obs, step))
        step += 1
        success = success or bool(info["is_success"])
        max_height = max(max_height, float(info["object_height_m"]))
        unstable = unstable or bool(info["sim_unstable"])
        if terminated or truncated or (stop_on_success and success):
            break
    return {
        "success": success,
        "steps": step,
        "max_height_m": max_height,
        "sim_unstable": unstable,
        "reset_info": reset_info,
        "final_info": info,
    }
