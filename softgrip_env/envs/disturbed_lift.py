"""DisturbedLift-v0: lift an object drawn near the grip limit; have it held after impulses have jerked the mount."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, ClassVar

from softgrip_env.envs.base import OBSERVATION_TERMS
from softgrip_env.envs.lifting_ball import DEFAULT_REWARD_WEIGHTS, SUCCESS_HOLD_S
from softgrip_env.envs.near_limit import NearLimitGraspEnv, check_range
from softgrip_env.envs.task_docs import with_observation_table

DEFAULT_LOAD_FRACTION_RANGE = (0.3, 0.6)
"""Object weight over the grip's friction capacity at p_max (dimensionless): the open-loop
ramp-then-lift lifts about two thirds of these objects when nothing disturbs it (the lift's
acceleration loosens the heavier ones, ``NearLimitGraspEnv``), and the impulses loosen most of those."""
IMPULSE_HEIGHT_RANGE_M = (0.006, 0.012)
"""How far each impulse jerks the mount's servo target up, drawn uniformly per episode (m)."""
IMPULSE_RATE_RANGE_HZ = (2.0, 4.0)
"""Impulses per second during the disturbance, drawn uniformly per episode (Hz)."""
DISTURBANCE_START_RANGE_S = (2.0, 4.5)
"""When the disturbance begins, drawn uniformly per episode (s after reset): within the hold of a
lift that starts 1.5 s after reset (the open-loop ramp-then-lift holds from 2.25 s on)."""
DISTURBANCE_DURATION_S = 1.5
"""How long the disturbance lasts (s): 3-6 impulses."""


@with_observation_table(OBSERVATION_TERMS)
class DisturbedLiftEnv(NearLimitGraspEnv):
    """Lift an object drawn near the grip limit 20 mm and have it held there once the mount's impulses are over.

    ## Description
    `Grasp-v0`'s lift with `NearLimitGraspEnv`'s objects (their weight a drawn 30-60 % of the grip's
    friction capacity at p_max) and a disturbance, as an arm carrying the gripper would give it:
    for 1.5 s from a time drawn per episode (2-4.5 s after reset, within the hold of a lift that
    starts at 1.5 s), the mount's position servo is jerked up by impulses: at a rate of 2-4 per
    second, for one control step each, its target is raised by 6-12 mm (both drawn per episode).
    The mount follows within a few milliseconds, and an object held up near the grip limit slips
    out of the fingers under the accelerations: the open-loop ramp-then-lift, which holds the
    object up through the impulses, keeps 23 of 100 (`scripts/headroom.py`). The impulses show in
    the observation (`mount_height_m` jumps above `mount_target_m`), and a policy that waits them
    out with the object gripped on the plate and lifts afterwards keeps 69 of 100
    (`headroom_policies.WaitOutImpulses`).

    ## Action Space
    As `Grasp-v0`: `Box(-1, 1, (4,), float32)`.

    | Num | Action | Min | Max | Type (Unit) |
    |-----|--------|-----|-----|-------------|
    | 0-2 | chamber pressure command of finger i | -1 | 1 | pressure, linear over [0, p_max] (Pa) |
    | 3 | mount vertical speed command | -1 | 1 | velocity, linear over [-v, v] (m/s) |

    The impulses are added to the servo's target (kept in the slide's 0-60 mm range); the
    observation's `mount_target_m` stays the policy's own integrated command.

    ## Observation Space
    `Box(low, high, (26,), float64)` as `Grasp-v0`, all of one instant (the start of the step's last
    physics substep), relative to the gripper frame; bounds per part in `base.OBSERVATION_BOUNDS`.

    <observation table>

    ## Rewards
    As `Grasp-v0`: `grip` (0.5), `lift` (1.0), `held` (1.0) and the `pressure` cost (0.1), each in
    `info["reward_<term>"]`, summing to the reward; `held` follows this task's success rule.

    ## Starting State
    As `NearLimitGraspEnv` (Grasp-v0's objects at a drawn load fraction), then the disturbance:
    its start uniformly in 2-4.5 s, the impulse height uniformly in 6-12 mm, the impulse rate
    uniformly in 2-4 Hz (the first impulse at the start).

    ## Episode End
    Success (`info["is_success"]`) means the disturbance has ended at least 1 s ago and the
    object's lowest point has stayed at least 20 mm above the base plate for the last 1 s
    (`info["hold_time_s"]`): the object is held after the disturbance, whether it was up or on the
    plate during it. The episode does not end on success. Terminated when the object is lost (as
    `Grasp-v0`); truncated after 400 steps (8 s) or when the simulation diverges.

    ## Info
    `Grasp-v0`'s keys, `load_fraction`, and `impulse_height_m` (m), `impulse_rate_hz` (Hz),
    `disturbance_start_s`, `disturbance_end_s` (s after reset), `impulse` (bool: this step's servo
    target carries an impulse).

    ## Arguments
    Those of `Grasp-v0`, `load_fraction_range` ((0.3, 0.6), dimensionless), and:
    - `impulse_height_range_m` ((0.006, 0.012), m), `impulse_rate_range_hz` ((2, 4), Hz),
      `disturbance_start_range_s` ((2.0, 4.5), s).

    ## Version History
    - v0: initial version (issue 14: tasks with headroom).
    """

    DEFAULT_REWARD_WEIGHTS: ClassVar[Mapping[str, float]] = DEFAULT_REWARD_WEIGHTS
    EPISODE_FIELDS: ClassVar[tuple[str, ...]] = (
        *NearLimitGraspEnv.EPISODE_FIELDS,
        *"impulse_height_m impulse_rate_hz _start_step _step_count _impulse".split(),
    )
    LOAD_FRACTION_RANGE: ClassVar[tuple[float, float]] = DEFAULT_LOAD_FRACTION_RANGE

    def __init__(
        self,
        *,
        impulse_height_range_m: tuple[float, float] = IMPULSE_HEIGHT_RANGE_M,
        impulse_rate_range_hz: tuple[float, float] = IMPULSE_RATE_RANGE_HZ,
        disturbance_start_range_s: tuple[float, float] = DISTURBANCE_START_RANGE_S,
        **kwargs: Any,
    ) -> None:
        super().__init__(**kwargs)
        self.impulse_height_range_m = check_range("impulse_height_range_m", impulse_height_range_m, 0.0, 0.02, "m")
        self.impulse_rate_range_hz = check_range(
            "impulse_rate_range_hz", impulse_rate_range_hz, 0.0, 0.5 / self.ctrl_dt_s, "Hz"
        )
        self.disturbance_start_range_s = check_range(
            "disturbance_start_range_s", disturbance_start_range_s, 0.0, 60.0, "s"
        )
        self._needed_steps = math.ceil(SUCCESS_HOLD_S / self.ctrl_dt_s - 1e-9)
        self._duration_steps = round(DISTURBANCE_DURATION_S / self.ctrl_dt_s)
        self.impulse_height_m = 0.0
        self.impulse_rate_hz = 0.0
        self._start_step = 0
        self._step_count = 0  # control steps applied since reset
        self._impulse = False

    @property
    def disturbance_start_s(self) -> float:
        """When the episode's disturbance begins (s after reset)."""
        return self._start_step * self.ctrl_dt_s

    @property
    def disturbance_end_s(self) -> float:
        """When it ends (s after reset)."""
        return (self._start_step + self._duration_steps) * self.ctrl_dt_s

    # ------------------------------------------------------------------ hooks
    def _reset_task(self, options: dict[str, Any]) -> None:
        super()._reset_task(options)
        self.impulse_height_m = float(self.np_random.uniform(*self.impulse_height_range_m))
        self.impulse_rate_hz = float(self.np_random.uniform(*self.impulse_rate_range_hz))
        self._start_step = round(float(self.np_random.uniform(*self.disturbance_start_range_s)) / self.ctrl_dt_s)
        self._step_count = 0
        self._impulse = False

    def _apply_lift(self, a_lift: float) -> None:
        super()._apply_lift(a_lift)
        k = self._step_count - self._start_step  # control steps into the disturbance
        self._step_count += 1
        # an impulse on the step where the count of impulses (rate x time) passes an integer
        self._impulse = 0 <= k < self._duration_steps and (
            k == 0
            or math.floor(k * self.ctrl_dt_s * self.impulse_rate_hz)
            > math.floor((k - 1) * self.ctrl_dt_s * self.impulse_rate_hz)
        )
        if self._impulse:
            lo, hi = self._lift_range_m
            self._v_ctrl[self._lift_id] = min(max(self._mount_target_m + self.impulse_height_m, lo), hi)

    @property
    def is_success(self) -> bool:
        """Whether the disturbance ended >= 1 s ago and the object has been >= 20 mm up for the last 1 s."""
        ended = self._step_count >= self._start_step + self._duration_steps + self._needed_steps
        return ended and self._hold_steps >= self._needed_steps

    def _task_info(self, info: dict[str, Any]) -> None:
        super()._task_info(info)
        info["impulse_height_m"] = self.impulse_height_m
        info["impulse_rate_hz"] = self.impulse_rate_hz
        info["disturbance_start_s"] = self.disturbance_start_s
        info["disturbance_end_s"] = self.disturbance_end_s
        info["impulse"] = self._impulse


__all__ = ["DisturbedLiftEnv"]
