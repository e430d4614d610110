"""LiftingBall-v0: close the fingers on a free ball and lift it off the base plate."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace
from typing import Any, ClassVar

import mujoco

from softgrip_env.checks import is_real
from softgrip_env.envs import rewards
from softgrip_env.envs.base import RewardTerm, SoftGripEnv
from softgrip_env.envs.objects import SPHERE_GEOM_TYPE, lowest_point_below_centre_m
from softgrip_env.geometry.gripper import GripperGeometry
from softgrip_env.mjcf import names

DEFAULT_REWARD_WEIGHTS: Mapping[str, float] = {"grip": 0.5, "lift": 1.0, "held": 1.0, "pressure": 0.1}
"""Weights of the lifting reward terms (dimensionless)."""

SUCCESS_HEIGHT_M = 0.020
"""The object's lowest point must be at least this far above the base plate (m)."""
SUCCESS_HOLD_S = 1.0
"""... continuously for this long (s)."""
LOST_DROP_M = 0.010
"""The episode ends when the object's lowest point falls this far below the plate's top (m)."""

DEFAULT_LIFT_SPEED_M_S = 0.04
"""Mount speed at a full lift command (m/s): the 60 mm range in 1.5 s."""
DEFAULT_BALL_DENSITY_KG_M3 = 100.0
"""Density of the default ball (kg/m^3): rigid polyurethane foam. The FEM-calibrated fingers press
the 50 mm ball at 20 kPa and RS 30 mm with 0.058 N each (``calibration/fem_sweeps/ball_rs30.csv``);
with friction 0.8 the three fingers' friction carries 3 x 0.8 x 0.058 = 0.14 N, twice the weight
of a 50 mm ball of 108 kg/m^3 (the rule in ``calibration/derived/task_constants.json``). At
100 kg/m^3 the ball weighs 6.5 g (0.064 N), so the paper's 20 kPa lift holds with a safety factor
of 2 on friction alone."""
GRIP_SAFETY_FACTOR = 2.0
"""The default grip target is the normal force per finger whose friction carries this many times the
object's weight (dimensionless)."""
FOAM_LOOK_MAX_DENSITY_KG_M3 = 1000.0
"""Balls lighter than this are drawn in the foam material instead of steel (kg/m^3; looks only)."""
DEFAULT_BALL_POSITION_NOISE_M = 0.001
"""Half-width of the uniform horizontal offset of the ball at reset (m)."""


def grip_target_force_n(weight_n: float, friction: float, n_fingers: int) -> float:
    """Normal force per finger whose friction carries ``GRIP_SAFETY_FACTOR`` times the object's weight (N).

    Args:
        weight_n: object weight (N).
        friction: finger-object friction coefficient (dimensionless, > 0).
        n_fingers: number of fingers pressing (dimensionless count).

    Returns:
        ``GRIP_SAFETY_FACTOR * weight / (n_fingers * friction)`` (N).
    """
    return GRIP_SAFETY_FACTOR * weight_n / (n_fingers * friction)


class LiftingBallEnv(SoftGripEnv):
    """Close three soft fingers on a free 50 mm foam ball and lift it 20 mm off the base plate.

    ## Description
    The lifting-ball case of Jo & Ngu (2024) with the paper's geometry: a 50 mm ball rests, free,
    on the base plate under the gripper (RS 30 mm, CR 16.67 %); the mounting plate rides a
    vertical slide. The policy commands the chamber pressures and the mount's vertical speed:
    close on the ball, then lift it. The paper reports its ball lifted at 20 kPa and RS 30 mm.

    The ball is rigid foam of 100 kg/m^3 by default (6.5 g, weight 0.064 N), not the paper's
    solid steel (7850 kg/m^3, 0.514 kg, 5.0 N). The paper's lifting result is a static FEM case
    with no stated gravity load; here gravity acts, and the FEM-calibrated fingers are soft
    (bending stiffness about 0.002 N m^2): at RS 30 mm the FEM presses the ball with 0.058 N per
    finger at 20 kPa and 0.60 N at 60 kPa (`calibration/fem_sweeps/ball_rs30.csv`), so friction
    carries at most 3 x 0.8 x 0.60 N = 1.4 N at p_max, far below the steel ball's 5.0 N, and
    the steel ball cannot be lifted at any pressure up to 60 kPa (the fingers' curl below the
    ball's equator adds some support, well short of the factor 3.5 the steel ball would need).
    The foam ball's density is chosen from the 20 kPa grip: friction carries 3 x 0.8 x 0.058 N
    = 0.14 N, twice its weight (`DEFAULT_BALL_DENSITY_KG_M3`). `ball_density_kg_m3=7850` gives
    the paper's steel ball back.

    ## Action Space
    `Box(-1, 1, (4,), float32)` (`(2,)` with `shared_pressure=True`). Values outside [-1, 1] are
    clipped; NaN, infinity or a wrong shape raise `ValueError`.

    | Num | Action | Min | Max | Type (Unit) |
    |-----|--------|-----|-----|-------------|
    | 0-2 | chamber pressure command of finger i | -1 | 1 | pressure, linear over [0, p_max] (Pa) |
    | 3 | mount vertical speed command | -1 | 1 | velocity, linear over [-v, v] (m/s) |

    With `shared_pressure=True` action 0 is the pressure of all fingers and action 1 the mount
    command. `v` is `lift_speed_m_s` (0.04 m/s by default).

    The mount command is a speed: it moves the mount's target height, which the mount's
    position servo follows, and the target stays within the slide's range (0-60 mm above the
    start). A zero command holds the mount where it is. The commands in SI are in `info`
    (`chamber_pressure_cmd_pa`, `mount_target_m`).

    ## Observation Space
    `Box(low, high, (26,), float64)`, in this order (`env.observation_structure`), all of one instant (the start of
    the step's last physics substep); the bounds of
    each part are in `base.OBSERVATION_BOUNDS` and the observation is clipped to them. Positions and
    velocities are relative to the gripper frame: origin at the centre of the mounting plate's
    lower face (it moves with the mount), axes parallel to the world's (z up, finger 0 on +x).

    | Part | Size | Observation | Type (Unit) |
    |------|------|-------------|-------------|
    | `chamber_pressure_fraction` | 3 | filtered chamber pressure of each finger over p_max | dimensionless (0-1) |
    | `bend_angle_rad` | 3 | bend of each finger (its bend tendon's length) | angle (rad) |
    | `tip_pos_m` | 9 | tip material point of each finger (x, y, z per finger) | position (m) |
    | `object_pos_m` | 3 | ball centre | position (m) |
    | `object_vel_m_s` | 3 | ball velocity relative to the mount | velocity (m/s) |
    | `contact_force_n` | 3 | normal contact force of each finger on the ball | force (N) |
    | `mount_height_m` | 1 | mount height above its start | position (m) |
    | `mount_target_m` | 1 | the mount's target height (the integrated speed command) | position (m) |

    ## Rewards
    `reward = reward_grip + reward_pressure + reward_lift + reward_held` (signed, weighted, in
    `info`):
    - `grip` (0.5): the weakest finger's normal force over `target_force_n`, capped at 1. By
      default the target is the normal force per finger whose friction carries twice the ball's
      weight, 2 m g / (3 mu): 0.054 N for the default foam ball (about the FEM's force at
      20 kPa), 4.2 N for the steel ball (out of reach: the term then never saturates).
    - `lift` (1.0): the object's lowest point above the base plate over 20 mm, in [0, 1].
    - `held` (1.0): 1 while the success condition holds (lifted 20 mm for at least 1 s), else 0.
    - `pressure` (cost, 0.1): mean pressure command over p_max.

    ## Starting State
    Zero chamber pressure, straight fingers at rest, the mount at the bottom of its slide, the
    ball resting on the base plate (its centre 46 mm below the mounting face, the FEM's ball
    depth) with its centre offset horizontally by a uniform draw in
    [-`ball_position_noise_m`, `ball_position_noise_m`] (1 mm) along x and y.

    ## Episode End
    Success (`info["is_success"]`) means the object's lowest point has stayed at least 20 mm
    above the base plate for the last 1 s (`info["hold_time_s"]`); the episode does not end
    on success, so a policy is rewarded for keeping the object up. Terminates when the object
    is lost: its lowest point is 10 mm below the plate's top (it fell off) or its centre is
    outside the plate's footprint. Truncated after 400 steps (8 s at 50 Hz) by the registered
    time limit, or at once when the simulation diverges (`info["sim_unstable"] = True`).

    ## Info
    Each step: `chamber_pressure_cmd_pa`, `chamber_pressure_pa` (3,) (Pa), `contact_force_n`
    (3,) (N), `finger_contact` (3,) bool, `mount_target_m`, `mount_height_m`,
    `object_height_m` (lowest point above the base plate), `hold_time_s`, `is_success`,
    `sim_unstable`, and the `reward_<term>` values.

    ## Arguments
    Those of `SoftGripEnv` (`finger_model`, `radial_spacing_m` (0.030 m), `ctrl_dt_s` (0.02 s),
    `sim_dt_s`, `actuation_file`, `reward_weights`, `shared_pressure`, `render_mode`, `width`,
    `height`, `camera`), and:
    - `ball_density_kg_m3` (float, 100.0): density of the 50 mm ball (kg/m^3). The default is
      rigid foam (6.5 g) that the calibrated fingers lift from 20 kPa on; 7850 is the paper's
      structural-steel ball (0.514 kg, 5.0 N), which they cannot lift at any pressure up to
      60 kPa (friction carries at most 3 x 0.8 x 0.60 N = 1.4 N, see the Description).
    - `lift_speed_m_s` (float, 0.04): mount speed at a full command (m/s).
    - `target_force_n` (float or None, None): force per finger at which the grip term saturates
      (N); None derives it from the ball's weight as above.
    - `ball_position_noise_m` (float, 0.001): half-width of the ball's reset offset (m).

    ## Version History
    - v0: initial version, on the FEM-calibrated fingers
      (`chain_v2.json`, `rod_v2.json`, since refitted as `chain_v3.json`, `rod_v3.json` to the regenerated sweeps:
      fitted parameters within 1 %, stress surrogates on the volume-average von Mises; 10 ms physics steps for both):
      a 100 kg/m^3 foam ball by default (the paper's steel ball, which these fingers cannot lift
      under gravity, with `ball_density_kg_m3=7850`), the ball 46 mm below the mounting face,
      the grip target derived from the ball's weight (it was a fixed 2 N, set for the steel ball
      and the uncalibrated physical-estimate fingers).
      Observations made time-consistent since: every part (and the `info` values and reward terms
      from the physics) is of the start of the step's last physics substep, where MuJoCo computes
      positions, contacts and sensors; the chamber pressures, the object velocity and the mount
      height were read one substep later, after the integration (positions, bends, contact forces
      and every reward are unchanged to the last bit; `scripts/env_reference.py`).
    """

    DEFINES_SUCCESS: ClassVar[bool] = True

    SCENE: ClassVar[str] = "lifting_ball"
    HAS_LIFT: ClassVar[bool] = True
    DEFAULT_REWARD_WEIGHTS: ClassVar[Mapping[str, float]] = DEFAULT_REWARD_WEIGHTS

    def __init__(
        self,
        *,
        ball_density_kg_m3: float = DEFAULT_BALL_DENSITY_KG_M3,
        lift_speed_m_s: float = DEFAULT_LIFT_SPEED_M_S,
        target_force_n: float | None = None,
        ball_position_noise_m: float = DEFAULT_BALL_POSITION_NOISE_M,
        **kwargs: Any,
    ) -> None:
        _check_number("ball_density_kg_m3", ball_density_kg_m3, "kg/m^3")
        if not 1.0 <= ball_density_kg_m3 <= 25000.0:
            raise ValueError(f"ball_density_kg_m3={ball_density_kg_m3!r} is invalid: valid range is [1, 25000] kg/m^3")
        self.ball_density_kg_m3 = float(ball_density_kg_m3)
        super().__init__(**kwargs)
        checks = [("lift_speed_m_s", lift_speed_m_s, 0.0, 1.0, "m/s")]
        if target_force_n is not None:
            checks.append(("target_force_n", target_force_n, 0.0, 1000.0, "N"))
        for label, value, lo, hi, unit in checks:
            _check_number(label, value, unit)
            if not lo < value <= hi:
                raise ValueError(f"{label}={value!r} is invalid: valid range is ({lo}, {hi}] {unit}")
        _check_number("ball_position_noise_m", ball_position_noise_m, "m")
        if not 0.0 <= ball_position_noise_m <= 0.005:
            raise ValueError(f"ball_position_noise_m={ball_position_noise_m!r} is invalid: valid range is [0, 0.005] m")
        self.lift_speed_m_s = float(lift_speed_m_s)
        self._fixed_target_force_n = None if target_force_n is None else float(target_force_n)
        self.gravity_m_s2 = float(-self.model.opt.gravity[2])
        self.target_force_n = self._grip_target(self.gripper.ball_mass_kg, self.actuation.friction)
        self.ball_position_noise_m = float(ball_position_noise_m)
        self._hold_steps_needed = math.ceil(SUCCESS_HOLD_S / self.ctrl_dt_s - 1e-9)
        self._lift_step_m = self.lift_speed_m_s * self.ctrl_dt_s
        self._plate_top_m = self.gripper.base_plate_top_m
        self._plate_half_size_m = self.gripper.base_plate_half_size_m
        self._height_m = 0.0
        self._hold_steps = 0
        self._cache_object_shape()

    def _make_gripper(self, radial_spacing_m: float) -> GripperGeometry:
        return replace(super()._make_gripper(radial_spacing_m), ball_density_kg_m3=self.ball_density_kg_m3)

    def _edit_spec(self, spec: mujoco.MjSpec) -> None:
        if self.ball_density_kg_m3 < FOAM_LOOK_MAX_DENSITY_KG_M3:
            spec.add_material(name="foam_ball", rgba=[0.93, 0.90, 0.80, 1.0], specular=0.05, shininess=0.1)
            spec.geom(names.BALL_GEOM).material = "foam_ball"

    def _grip_target(self, mass_kg: float, friction: float) -> float:
        """``target_force_n`` if given, else the force derived from the object's weight (N)."""
        if self._fixed_target_force_n is not None:
            return self._fixed_target_force_n
        return grip_target_force_n(mass_kg * self.gravity_m_s2, friction, self.n_fingers)

    # ------------------------------------------------------------------ hooks
    def _reset_task(self, options: dict[str, Any]) -> None:
        if options:
            raise ValueError(f"{type(self).__name__}.reset takes no options, got {sorted(options)}")
        dx, dy = self.np_random.uniform(-self.ball_position_noise_m, self.ball_position_noise_m, size=2)
        q = self._obj_qpos
        self.data.qpos[q] += dx
        self.data.qpos[q + 1] += dy

    def _apply_lift(self, a_lift: float) -> None:
        lo, hi = self._lift_range_m
        self._mount_target_m = min(max(self._mount_target_m + a_lift * self._lift_step_m, lo), hi)
        self._v_ctrl[self._lift_id] = self._mount_target_m

    def _after_physics(self, reset: bool) -> None:
        super()._after_physics(reset)
        self._height_m = self.object_height_m()
        if reset:
            self._hold_steps = 0
        elif self._height_m >= SUCCESS_HEIGHT_M:
            self._hold_steps += 1
        else:
            self._hold_steps = 0

    def _task_info(self, info: dict[str, Any]) -> None:
        info["mount_target_m"] = self._mount_target_m
        info["mount_height_m"] = self._mount_height_m()
        info["object_height_m"] = self._height_m
        info["hold_time_s"] = self._hold_steps * self.ctrl_dt_s
        info["is_success"] = self.is_success

    def _task_state(self) -> dict[str, Any]:
        state = super()._task_state()
        state.update(height_m=self._height_m, hold_steps=self._hold_steps, target_force_n=self.target_force_n)
        return state

    def _set_task_state(self, task: dict[str, Any]) -> None:
        super()._set_task_state(task)
        self._height_m, self._hold_steps = task["height_m"], task["hold_steps"]
        self.target_force_n = task["target_force_n"]

    def _cache_object_shape(self) -> None:
        """Remember the object geom's type and size (Python values), read every step; rerun after the
        model's object changes."""
        g = self._obj_geom
        self._obj_shape: tuple[int, list[float]] = (int(self.model.geom_type[g]), self.model.geom_size[g].tolist())
        kind, size = self._obj_shape
        # a sphere's lowest point lies its radius below its centre in any pose: no per-step work
        self._sphere_below_m: float | None = size[0] if kind == SPHERE_GEOM_TYPE else None

    def _make_views(self) -> None:
        super()._make_views()
        d, g = self.data, self._obj_geom
        self._v_obj_xpos = d.xpos[self._obj_body]
        self._v_obj_geom_xpos, self._v_obj_geom_xmat = d.geom_xpos[g], d.geom_xmat[g]

    def _terminated(self) -> bool:
        if self._height_m < -LOST_DROP_M:
            return True
        x, y, _ = self._v_obj_xpos.tolist()
        return max(abs(x), abs(y)) > self._plate_half_size_m

    # ------------------------------------------------------------------ task quantities
    @property
    def is_success(self) -> bool:
        """Whether the object has stayed >= 20 mm above the base plate for the last 1 s."""
        return self._hold_steps >= self._hold_steps_needed

    def object_height_m(self) -> float:
        """Height of the object's lowest point above the base plate's upper face (m)."""
        below = self._sphere_below_m
        if below is None:
            kind, size = self._obj_shape
            below = lowest_point_below_centre_m(kind, size, self._v_obj_geom_xmat.tolist())
        return self._v_obj_geom_xpos.item(2) - below - self._plate_top_m

    # ------------------------------------------------------------------ reward terms (unweighted)
    def _reward_grip(self) -> float:
        return rewards.balanced_grip(self._force_values, self.target_force_n)

    def _reward_lift(self) -> float:
        return rewards.saturating_ramp(self._height_m, SUCCESS_HEIGHT_M)

    def _reward_held(self) -> float:
        return 1.0 if self.is_success else 0.0

    def _cost_pressure(self) -> float:
        return rewards.mean_pressure_fraction(self._p_cmd_values, self.max_pressure_pa)

    REWARD_TERMS: ClassVar[Mapping[str, RewardTerm]] = {
        "grip": RewardTerm.reward(_reward_grip),
        "lift": RewardTerm.reward(_reward_lift),
        "held": RewardTerm.reward(_reward_held),
        "pressure": RewardTerm.cost(_cost_pressure),
    }


def _check_number(label: str, value: Any, unit: str) -> None:
    """Raise TypeError unless ``value`` is a real number, numpy scalars included (a bool is not a number here)."""
    if not is_real(value):
        raise TypeError(f"{label}={value!r} must be a number ({unit})")
