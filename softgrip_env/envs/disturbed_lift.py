"""DisturbedLift-v0: lift an object drawn near the grip limit and keep it up while the mount is shaken."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, ClassVar

from softgrip_env.envs.lifting_ball import DEFAULT_REWARD_WEIGHTS, SUCCESS_HEIGHT_M, SUCCESS_HOLD_S
from softgrip_env.envs.near_limit import NearLimitGraspEnv, check_range

SHAKE_AMPLITUDE_RANGE_M = (0.002, 0.006)
"""Amplitude of the mount's vertical shaking, drawn uniformly per episode (m)."""
SHAKE_FREQUENCY_RANGE_HZ = (3.0, 6.0)
"""Its frequency, drawn uniformly per episode (Hz): peak accelerations of 0.07-0.87 g over the ranges."""
SHAKE_DURATION_S = 2.0
"""How long the mount shakes (s), from the first step the object is 20 mm up."""


class DisturbedLiftEnv(NearLimitGraspEnv):
    """Lift an object drawn near the grip limit 20 mm and keep it up while the mount is shaken vertically.

    ## Description
    `Grasp-v0`'s lift with `NearLimitGraspEnv`'s objects (their weight a drawn 30-80 % of the grip's
    friction capacity at p_max) and a disturbance during the hold: from the first step the object's
    lowest point is 20 mm above the base plate, the mount's position servo is driven for 2 s with
    the policy's target plus a vertical sine of an amplitude (2-6 mm) and frequency (3-6 Hz) drawn
    per episode, as an arm carrying the gripper would shake it. The shaking's accelerations add
    to gravity, so the grip slips at its peaks; a grip that holds the object still can lose it, and
    a policy needs margin (a higher lift, a lift that does not already load the grip to its limit).

    ## Action Space
    As `Grasp-v0`: `Box(-1, 1, (4,), float32)`.

    | Num | Action | Min | Max | Type (Unit) |
    |-----|--------|-----|-----|-------------|
    | 0-2 | chamber pressure command of finger i | -1 | 1 | pressure, linear over [0, p_max] (Pa) |
    | 3 | mount vertical speed command | -1 | 1 | velocity, linear over [-v, v] (m/s) |

    The shaking is added to the servo's target (and kept in the slide's 0-60 mm range); the
    observation's `mount_target_m` stays the policy's own integrated command, and `mount_height_m`
    shows the shaking.

    ## Observation Space
    `Box(low, high, (26,), float64)` as `Grasp-v0`, all of one instant (the start of the step's last
    physics substep), relative to the gripper frame; bounds per part in `base.OBSERVATION_BOUNDS`.

    | Part | Size | Observation | Type (Unit) |
    |------|------|-------------|-------------|
    | `chamber_pressure_fraction` | 3 | filtered chamber pressure of each finger over p_max | dimensionless (0-1) |
    | `bend_angle_rad` | 3 | bend of each finger (its bend tendon's length) | angle (rad) |
    | `tip_pos_m` | 9 | tip material point of each finger (x, y, z per finger) | position (m) |
    | `object_pos_m` | 3 | object centre | position (m) |
    | `object_vel_m_s` | 3 | object velocity relative to the mount | velocity (m/s) |
    | `contact_force_n` | 3 | normal contact force of each finger on the object | force (N) |
    | `mount_height_m` | 1 | mount height above its start | position (m) |
    | `mount_target_m` | 1 | the mount's target height (the integrated speed command) | position (m) |

    ## Rewards
    As `Grasp-v0`: `grip` (0.5), `lift` (1.0), `held` (1.0) and the `pressure` cost (0.1), each in
    `info["reward_<term>"]`, summing to the reward; `held` follows this task's success rule.

    ## Starting State
    As `NearLimitGraspEnv` (Grasp-v0's objects at a drawn load fraction), then the shaking's
    amplitude and frequency, uniformly in 2-6 mm and 3-6 Hz, and its phase, uniformly in [0, 2 pi).

    ## Episode End
    Success (`info["is_success"]`) means the object's lowest point has stayed at least 20 mm above
    the base plate from the start of the shaking through its 2 s and 1 s beyond
    (`info["hold_time_s"]` >= 3 s): a drop below 20 mm during the shaking cannot be made good. The
    episode does not end on success. Terminated when the object is lost (as `Grasp-v0`); truncated
    after 400 steps (8 s) or when the simulation diverges.

    ## Info
    `Grasp-v0`'s keys, `load_fraction`, and `shake_amplitude_m` (m), `shake_frequency_hz` (Hz),
    `shaking` (bool: the mount is being shaken this step), `shake_time_s` (s since the shaking
    began; 0 before).

    ## Arguments
    Those of `Grasp-v0`, `load_fraction_range` ((0.3, 0.8), dimensionless), and:
    - `shake_amplitude_range_m` ((0.002, 0.006), m), `shake_frequency_range_hz` ((3, 6), Hz).

    ## Version History
    - v0: initial version (issue 14: tasks with headroom).
    """

    DEFAULT_REWARD_WEIGHTS: ClassVar[Mapping[str, float]] = DEFAULT_REWARD_WEIGHTS

    def __init__(
        self,
        *,
        shake_amplitude_range_m: tuple[float, float] = SHAKE_AMPLITUDE_RANGE_M,
        shake_frequency_range_hz: tuple[float, float] = SHAKE_FREQUENCY_RANGE_HZ,
        **kwargs: Any,
    ) -> None:
        super().__init__(**kwargs)
        self.shake_amplitude_range_m = check_range("shake_amplitude_range_m", shake_amplitude_range_m, 0.0, 0.02, "m")
        nyquist_hz = 0.5 / self.ctrl_dt_s
        self.shake_frequency_range_hz = check_range(
            "shake_frequency_range_hz", shake_frequency_range_hz, 0.0, 0.5 * nyquist_hz, "Hz"
        )
        self._shake_steps = round(SHAKE_DURATION_S / self.ctrl_dt_s)
        self._success_steps = self._shake_steps + math.ceil(SUCCESS_HOLD_S / self.ctrl_dt_s - 1e-9)
        self.shake_amplitude_m = 0.0
        self.shake_frequency_hz = 0.0
        self._shake_phase_rad = 0.0
        self._shake_step = -1  # control steps since the shaking began; -1 before it begins

    # ------------------------------------------------------------------ hooks
    def _reset_task(self, options: dict[str, Any]) -> None:
        super()._reset_task(options)
        self.shake_amplitude_m = float(self.np_random.uniform(*self.shake_amplitude_range_m))
        self.shake_frequency_hz = float(self.np_random.uniform(*self.shake_frequency_range_hz))
        self._shake_phase_rad = float(self.np_random.uniform(0.0, 2.0 * math.pi))
        self._shake_step = -1

    def _apply_lift(self, a_lift: float) -> None:
        super()._apply_lift(a_lift)
        if 0 <= self._shake_step < self._shake_steps:
            self._shake_step += 1
            # the servo target over this control step: the sine at the step's end time
            angle = 2.0 * math.pi * self.shake_frequency_hz * self._shake_step * self.ctrl_dt_s + self._shake_phase_rad
            offset = self.shake_amplitude_m * (math.sin(angle) - math.sin(self._shake_phase_rad))
            lo, hi = self._lift_range_m
            self._v_ctrl[self._lift_id] = min(max(self._mount_target_m + offset, lo), hi)
        elif self._shake_step >= self._shake_steps:
            self._shake_step += 1

    def _after_physics(self, reset: bool) -> None:
        super()._after_physics(reset)
        if self._shake_step < 0 and not reset and self._height_m >= SUCCESS_HEIGHT_M:
            self._shake_step = 0  # the next step's servo target starts shaking

    @property
    def is_success(self) -> bool:
        """Whether the object has stayed >= 20 mm above the plate through the shaking and 1 s beyond."""
        return self._hold_steps >= self._success_steps

    def _task_info(self, info: dict[str, Any]) -> None:
        super()._task_info(info)
        info["shake_amplitude_m"] = self.shake_amplitude_m
        info["shake_frequency_hz"] = self.shake_frequency_hz
        info["shaking"] = 0 < self._shake_step <= self._shake_steps
        info["shake_time_s"] = max(self._shake_step, 0) * self.ctrl_dt_s

    def _task_state(self) -> dict[str, Any]:
        state = super()._task_state()
        state.update(
            shake_amplitude_m=self.shake_amplitude_m,
            shake_frequency_hz=self.shake_frequency_hz,
            shake_phase_rad=self._shake_phase_rad,
            shake_step=self._shake_step,
        )
        return state

    def _set_task_state(self, task: dict[str, Any]) -> None:
        super()._set_task_state(task)
        self.shake_amplitude_m, self.shake_frequency_hz = task["shake_amplitude_m"], task["shake_frequency_hz"]
        self._shake_phase_rad, self._shake_step = task["shake_phase_rad"], task["shake_step"]


__all__ = ["DisturbedLiftEnv"]
