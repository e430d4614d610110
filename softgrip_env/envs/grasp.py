"""Grasp-v0: lift an object drawn at every reset (spheres, cylinders, boxes of varied size, density
and friction), optionally on fingers whose stiffness and actuation are randomised too.

The task (object placement, graspable-range decision, info) is here; the finger factors are
:mod:`softgrip_env.envs.finger_randomisation`, the graspable-range measurements
:mod:`softgrip_env.envs.grasp_range`, the object distribution :mod:`softgrip_env.envs.objects`.
"""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np

from softgrip_env import units
from softgrip_env.envs.base import CONTACT_SLOTS
from softgrip_env.envs.finger_randomisation import (
    MOMENT_GAIN_SCALE_RANGE,
    STIFFNESS_SCALE_RANGE,
    TIME_CONSTANT_SCALE_RANGE,
    FingerRandomisation,
)
from softgrip_env.envs.grasp_range import GraspRangeProbe
from softgrip_env.envs.lifting_ball import LiftingBallEnv
from softgrip_env.envs.objects import ObjectDistribution, ObjectSpec, apply_object
from softgrip_env.mjcf import names

DEFAULT_RADIAL_SPACING_M = 0.035
"""Grasp's default spacing (m): the 60 mm objects keep 5 mm of clearance to the open fingers."""

GRASPABLE_MIN_MEAN_OVERLAP_M = 0.001
"""Geometric half of the graspable range: the fingers, closed freely at p_max, would pass on
average at least this far into the object (m); see :meth:`GraspEnv.free_closure_overlap_m`."""
MIN_CLEARANCE_M = 0.002
"""The open fingers must clear the largest object by at least this much at reset (m)."""

BASE_PLATE_BODY = "base_plate_body"
"""Mocap body that carries the base plate in the Grasp scene, so the plate can follow the object."""

_REACH_GRID_POINTS = 5
"""Values per randomised finger factor (stiffness, moment gain; each over its range) at which the
construction closes the fingers to bound their reach over the randomisation (dimensionless count).
The reach is smooth in both factors, with its deepest point on a ridge inside the range (not at a
corner) for the default chain fingers, where the 5 x 5 grid's deepest reach is 1 um short of a
21 x 21 grid's; the default rod's reach grows with the gain, deepest at the range's end."""
_REACH_GRID_ALLOWANCE_M = 1e-5
"""Added to the grid's deepest reach for the factors between its points (m): ten times the 1 um by
which a finer grid goes deeper."""


class GraspEnv(LiftingBallEnv):
    """Lift an object drawn at every reset: a sphere, an upright cylinder or a box.

    ## Description
    The lifting task of `LiftingBall-v0` with a new object at each reset, drawn from the
    distribution below, and optionally with randomised finger stiffness and actuation. The
    object stands on the base plate at the height of the paper's lifting case (the plate's top
    71 mm below the mounting face: the 46 mm ball-centre depth plus the 50 mm ball's radius),
    lowered by up to 3 mm, as if an arm had brought the gripper over it; the base plate is
    moved to carry each object. The freely closed fingers reach 68.7-69.0 mm below the mounting
    face at p_max (chain or rod, nominal or randomised as below), so they never push on the
    plate. This is checked at construction, on the nominal fingers and, when the fingers are
    randomised, on a grid over the factors' ranges (the valid range of an object's
    `depth_offset_m` follows from the deepest of these reaches), and again on each reset's
    randomised fingers.

    ## Object distribution (at reset, all uniform and independent; `objects.ObjectDistribution`)
    | Quantity | Range | Unit |
    |----------|-------|------|
    | shape | sphere, upright cylinder, box (equally likely) | - |
    | sphere diameter | 30-60 | mm |
    | cylinder diameter, height | 30-60, 30-60 | mm |
    | box horizontal sides (each), height | 30-42, 30-60 | mm |
    | density | 50-300 (light foams, balsa, cork, light woods) | kg/m^3 |
    | finger-object friction coefficient | 0.5-1.0 (silicone on dry foam, wood, plastics) | dimensionless |
    | horizontal offset of the centre from the axis | uniform in a 2 mm disc | mm |
    | how far below the paper's plate height the object stands | 0-3 | mm |
    | yaw (matters for boxes) | 0-360 | degrees |

    Masses run from 0.7 g (a 30 mm sphere at 50 kg/m^3) to 51 g (a 60 x 60 mm cylinder at
    300 kg/m^3, weight 0.50 N). The density cap comes from the FEM-calibrated grip: at p_max and
    the default RS 35 mm the FEM presses the 50 mm ball with 0.36 N per finger
    (`calibration/fem_sweeps/ball_rs35.csv`), so on the most slippery fingers (friction 0.5)
    friction carries 3 x 0.5 x 0.36 N = 0.54 N, just above the heaviest object's weight
    (325 kg/m^3 would match it). The previous 100-1500 kg/m^3 range reached 0.25 kg (2.5 N),
    several times what these soft fingers' friction carries.

    ## Finger randomisation (optional)
    - `randomize_stiffness=True` (finger models whose stiffness lives in the compiled model: the
      chain): each finger's bending stiffness times a factor in [0.8, 1.2] (the chain's hinge
      stiffness, and the hinge damping by its square root, which keeps the damping ratio). The
      rod's bending stiffness is compiled into packed per-edge flex data, so the rod refuses
      this option.
    - `randomize_actuation=True`: each finger's pressure-to-moment gain times a factor in
      [0.85, 1.15]; the pressure time constant (shared) times a factor in [0.7, 1.4].

    The model is edited in place at each reset (geom type and size, bounding volumes, mass,
    inertia, friction, hinge stiffness and damping, actuator gain and time constant), then
    `mujoco.mj_setConst` recomputes the derived constants; nothing is recompiled.

    ## Graspable range
    `info["graspable"]` says whether the object lies in the gripper's graspable range, decided
    at reset from two measurements made with the fingers at p_max:
    1. Reach (geometric). Take the pose the fingers settle to when they close freely at p_max
       with no object (computed once, or at every reset when the fingers are randomised), and
       measure with MuJoCo's collision detection how far each finger would pass into the
       object as placed (`info["free_closure_overlap_m"]`, per finger, 0 where it does not
       reach). The mean of the three overlaps must be at least 1 mm. The mean, not the
       minimum, because closing fingers push an off-centre object towards the axis: for a
       round footprint the mean overlap does not change, to first order, when the object moves
       sideways (the fingers' directions sum to zero), so it is the overlap of the centred
       object; the 1 mm asks for a small interference past first touch.
    2. Weight. Close the fingers at p_max on the object held still where it stands (a 1 s
       scratch simulation, `blocked_closure_forces_n`; the forces are in
       `info["blocked_closure_force_n"]`): every finger must press on it, and the object's
       weight (`info["object_weight_n"]`) must be below the grip's friction capacity, friction
       coefficient x the sum of the three normal forces (`info["grip_capacity_n"]`).
    Friction alone is a conservative capacity: where the fingertips curl under the object they
    also carry part of its weight, so objects outside the range can still be lifted. The test
    does not look at tipping: a tall object gripped low could rotate out of a grip if it were
    heavy, which the density cap keeps away.

    ## Action Space
    As `LiftingBall-v0`: `Box(-1, 1, (4,), float32)`, three pressure commands linear over
    [0, p_max] (Pa) (one with `shared_pressure=True`) and the mount's vertical speed command,
    linear over [-v, v] (m/s) with v = `lift_speed_m_s`. Values outside [-1, 1] are clipped;
    NaN, infinity or a wrong shape raise `ValueError`.

    ## Observation Space
    `Box(low, high, (26,), float64)` as in `LiftingBall-v0`; the `object_*` parts describe the
    object's centre. Relative to the gripper frame (origin at the centre of the mounting
    plate's lower face, world axes); bounds per part in `base.OBSERVATION_BOUNDS`.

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
    As `LiftingBall-v0`: `grip` (0.5), `lift` (1.0), `held` (1.0) and the `pressure` cost (0.1),
    each in `info["reward_<term>"]`, summing to the reward. Unless `target_force_n` is given,
    the grip target is set at each reset from the object: the normal force per finger whose
    friction carries twice its weight, 2 m g / (3 mu).

    ## Episode End
    As `LiftingBall-v0`: success (`info["is_success"]`) once the object's lowest point has stayed
    at least 20 mm above the base plate for 1 s; terminated when the object is lost; truncated
    after 400 steps or when the simulation diverges (`info["sim_unstable"]`).

    ## Starting State
    Zero pressure, straight fingers, the mount at the bottom of its slide, the object drawn as
    above resting on the plate (`reset(options={"object": ObjectSpec(...)})` places a given
    object instead).

    ## Info
    `LiftingBall-v0`'s keys, and `object_shape`, `object_size_m` (3-tuple), `object_mass_kg`,
    `object_weight_n` (N), `object_friction`, `blocked_closure_force_n` (3,) (N),
    `grip_capacity_n` (N), `graspable`, `free_closure_overlap_m` (3,) (m), all fixed for the
    episode (see Graspable range).

    ## Arguments
    Those of `LiftingBall-v0` except `ball_density_kg_m3` (`radial_spacing_m` defaults to
    0.035 m here), and:
    - `object_shapes` (tuple of str, all three): the shapes to draw from.
    - `randomize_stiffness` (bool, False), `randomize_actuation` (bool, False): see above.

    ## Version History
    - v0: initial version, on the FEM-calibrated fingers (`chain_v2.json`, `rod_v2.json`, since refitted as
      `chain_v3.json`, `rod_v3.json` to the regenerated sweeps: fitted parameters within 1 %, stress surrogates on
      the volume-average von Mises; 10 ms physics steps for both):
      densities 50-300 kg/m^3 (they were 100-1500 kg/m^3 for the uncalibrated physical-estimate
      fingers), objects standing at the paper's plate height (they stood with their centre at
      the ball-centre depth, which with the FEM's 46 mm put the plate under the fingertips),
      and a graspable range that checks the weight against the grip's friction capacity.
      Observations made time-consistent since: every part (and the `info` values and reward terms
      from the physics) is of the start of the step's last physics substep, where MuJoCo computes
      positions, contacts and sensors; the chamber pressures, the object velocity and the mount
      height were read one substep later, after the integration (positions, bends, contact forces
      and every reward are unchanged to the last bit; `scripts/env_reference.py`).
    """

    def __init__(
        self,
        *,
        radial_spacing_m: float = DEFAULT_RADIAL_SPACING_M,
        object_shapes: tuple[str, ...] | list[str] = ("sphere", "cylinder", "box"),
        randomize_stiffness: bool = False,
        randomize_actuation: bool = False,
        **kwargs: Any,
    ) -> None:
        if isinstance(object_shapes, str):
            raise TypeError(f"object_shapes={object_shapes!r} must be a tuple of shape names, e.g. ('box',)")
        if "ball_density_kg_m3" in kwargs:
            raise TypeError(
                "GraspEnv got ball_density_kg_m3: its object's density is drawn at reset (ObjectDistribution)"
            )
        self.distribution = ObjectDistribution(shapes=tuple(object_shapes))
        super().__init__(radial_spacing_m=radial_spacing_m, **kwargs)
        for label, value in (
            ("randomize_stiffness", randomize_stiffness),
            ("randomize_actuation", randomize_actuation),
        ):
            if not isinstance(value, bool):
                raise TypeError(f"{label}={value!r} must be a bool")
        self._fingers = FingerRandomisation(
            self.model, self.finger_model, self._p_ids, stiffness=randomize_stiffness, actuation=randomize_actuation
        )
        clearance = self.gripper.radial_spacing_m - self.distribution.max_horizontal_radius_m
        if clearance < MIN_CLEARANCE_M:
            lowest = self.distribution.max_horizontal_radius_m + MIN_CLEARANCE_M
            raise ValueError(
                f"radial_spacing_m={self.gripper.radial_spacing_m} leaves {clearance / units.MM:.1f} mm between the "
                f"open fingers and the largest object: valid range is [{lowest:.4g}, inf) m"
            )
        self.randomize_stiffness = randomize_stiffness
        self.randomize_actuation = randomize_actuation
        m = self.model
        self._plate_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, BASE_PLATE_BODY)
        self._plate_mocap = int(m.body_mocapid[self._plate_body])
        self._finger_geoms = np.flatnonzero(self.queries.geom_finger >= 0)
        self._probe = GraspRangeProbe(
            m,
            self.queries,
            object_qpos_adr=self._obj_qpos,
            object_dof_adr=self._obj_dof,
            max_pressure_pa=self.max_pressure_pa,
            normal_force_slice=self._force_slice,
            contact_slots=CONTACT_SLOTS,
        )
        self._scratch = self._probe.scratch
        self._max_reach_depth_m = self._deepest_randomised_reach_m()
        self._closed_qpos = self._free_closure_qpos()  # after the grid: the nominal fingers' pose
        self._reach_depth_m = self._closed_reach_depth_m()
        self._max_reach_depth_m = max(self._max_reach_depth_m, self._reach_depth_m)
        nominal_plate_depth_m = self.gripper.mount_height_m - self.gripper.base_plate_top_m
        self._plate_margin_m = nominal_plate_depth_m - self._max_reach_depth_m
        if self._plate_margin_m <= 0.0:
            raise ValueError(
                f"the fingers closed at p_max reach up to {self._max_reach_depth_m / units.MM:.2f} mm below the "
                f"mounting face (over the finger randomisation, if any), past the base plate "
                f"({nominal_plate_depth_m / units.MM:.2f} mm): they would push on the plate; the reach must stay "
                f"below {nominal_plate_depth_m / units.MM:.2f} mm (choose other fingers or randomisation)"
            )
        self.object: ObjectSpec | None = None
        self._overlap_m = np.zeros(self.n_fingers)
        self._blocked_force_n = np.zeros(self.n_fingers)
        self._graspable = False
        self._object_info: dict[str, Any] = {}

    @classmethod
    def valid_kwargs(cls) -> set[str]:
        """Keyword arguments accepted by ``GraspEnv``: those of ``LiftingBallEnv`` but ``ball_density_kg_m3``."""
        return super().valid_kwargs() - {"ball_density_kg_m3"}

    # ------------------------------------------------------------------ model set-up
    def _edit_spec(self, spec: mujoco.MjSpec) -> None:
        # The builder's plate is a world geom; move it onto a mocap body so that a reset can
        # set its height (a static world geom must not move after compilation).
        plate = spec.geom(names.BASE_PLATE)
        size, pos, material = list(plate.size), list(plate.pos), plate.material
        contype, conaffinity = plate.contype, plate.conaffinity
        plate.name = "base_plate_unused"
        plate.contype, plate.conaffinity, plate.group = 0, 0, 5
        plate.rgba = [0.0, 0.0, 0.0, 0.0]
        body = spec.worldbody.add_body(name=BASE_PLATE_BODY, mocap=True, pos=pos)
        body.add_geom(
            name=names.BASE_PLATE,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=size,
            material=material,
            contype=contype,
            conaffinity=conaffinity,
        )
        spec.add_material(name="grasp_object", rgba=[0.85, 0.45, 0.20, 1.0], specular=0.3)
        spec.geom(names.BALL_GEOM).material = "grasp_object"

    # ------------------------------------------------------------------ reset
    def _reset_task(self, options: dict[str, Any]) -> None:
        unknown = set(options) - {"object"}
        if unknown:
            raise ValueError(f"GraspEnv.reset options {sorted(unknown)} are unknown: the only option is 'object'")
        obj = options.get("object")
        if obj is None:
            obj = self.distribution.sample(self.np_random)
        elif not isinstance(obj, ObjectSpec):
            raise TypeError(f"options['object']={obj!r} must be an ObjectSpec")
        footprint_m = obj.max_horizontal_radius_m + math.hypot(*obj.offset_m)
        largest_m = self.gripper.radial_spacing_m - MIN_CLEARANCE_M
        if footprint_m > largest_m:
            raise ValueError(
                f"object {obj} does not fit between the open fingers at RS {self.gripper.radial_spacing_m} m: its "
                f"footprint reaches {footprint_m:.4g} m from the axis (largest radius plus offset); valid range is "
                f"(0, {largest_m:.4g}] m ({MIN_CLEARANCE_M / units.MM:g} mm clearance to the fingers)"
            )
        if obj.depth_offset_m <= -self._plate_margin_m:
            raise ValueError(
                f"depth_offset_m={obj.depth_offset_m!r} raises the base plate into the closing fingers: valid range is "
                f"({-self._plate_margin_m:.4g}, inf) m"
            )
        fingers_changed = self._randomize_fingers()
        self._apply_object(obj)
        self._place(self.data, obj)
        if fingers_changed:
            self._closed_qpos = self._free_closure_qpos()
            self._reach_depth_m = self._closed_reach_depth_m()
            plate_depth_m = self.gripper.mount_height_m - self._plate_top_m
            if self._reach_depth_m >= plate_depth_m:  # the construction's grid bound was not a bound
                raise RuntimeError(
                    f"the randomised fingers closed at p_max reach {self._reach_depth_m / units.MM:.3f} mm below the "
                    f"mounting face, past the base plate ({plate_depth_m / units.MM:.3f} mm); the bound measured at "
                    f"construction was {self._max_reach_depth_m / units.MM:.3f} mm"
                )
        self._overlap_m = self.free_closure_overlap_m()
        weight_n = obj.mass_kg * self.gravity_m_s2
        if self._overlap_m.mean() >= GRASPABLE_MIN_MEAN_OVERLAP_M:
            self._blocked_force_n = self.blocked_closure_forces_n()
        else:  # out of reach: no blocked closure needed
            self._blocked_force_n = np.zeros(self.n_fingers)
        capacity_n = obj.friction * float(self._blocked_force_n.sum())
        self._graspable = bool(
            self._overlap_m.mean() >= GRASPABLE_MIN_MEAN_OVERLAP_M
            and self._blocked_force_n.min() > 0.0
            and weight_n < capacity_n
        )
        self.target_force_n = self._grip_target(obj.mass_kg, obj.friction)
        self._object_info = {
            "object_shape": obj.shape,
            "object_size_m": obj.size_m,
            "object_mass_kg": obj.mass_kg,
            "object_weight_n": weight_n,
            "object_friction": obj.friction,
            "grip_capacity_n": capacity_n,
            "graspable": self._graspable,
        }

    def _apply_object(self, obj: ObjectSpec) -> None:
        """Write the object (and its friction on the fingers) into the model and recompute its constants."""
        m = self.model
        apply_object(m, self._obj_geom, self._obj_body, obj)
        m.geom_friction[self._finger_geoms, 0] = obj.friction
        if m.nflex:
            m.flex_friction[:, 0] = obj.friction
        mujoco.mj_setConst(m, self._scratch)  # scratch data: it leaves the episode's state alone
        self.object = obj
        self._cache_object_shape()

    def _task_state(self) -> dict[str, Any]:
        state = super()._task_state()
        state.update(
            object=self.object,
            finger_factors=self._fingers.factors,
            plate_top_m=self._plate_top_m,
            closed_qpos=self._closed_qpos,
            reach_depth_m=self._reach_depth_m,
            overlap_m=self._overlap_m,
            blocked_force_n=self._blocked_force_n,
            graspable=self._graspable,
            object_info=self._object_info,
        )
        return state

    def _set_task_state(self, task: dict[str, Any]) -> None:
        super()._set_task_state(task)
        self._fingers.set_factors(*task["finger_factors"])  # the model edits of that episode, from nominal
        if task["object"] is not None:
            self._apply_object(task["object"])
        self.object = task["object"]
        self._plate_top_m = task["plate_top_m"]
        self._closed_qpos, self._reach_depth_m = task["closed_qpos"], task["reach_depth_m"]
        self._overlap_m, self._blocked_force_n = task["overlap_m"], task["blocked_force_n"]
        self._graspable, self._object_info = task["graspable"], task["object_info"]

    def _place(self, d: mujoco.MjData, obj: ObjectSpec) -> None:
        """Stand the object on the plate, the plate at the paper's height lowered by ``depth_offset_m``."""
        self._plate_top_m = self.gripper.base_plate_top_m - obj.depth_offset_m
        d.mocap_pos[self._plate_mocap] = (0.0, 0.0, self._plate_top_m - self.gripper.base_plate_thickness_m / 2)
        q = self._obj_qpos
        d.qpos[q : q + 3] = (obj.offset_m[0], obj.offset_m[1], self._plate_top_m + obj.half_extents_m[2])
        half = obj.yaw_rad / 2
        d.qpos[q + 3 : q + 7] = (math.cos(half), 0.0, 0.0, math.sin(half))

    def _randomize_fingers(self) -> bool:
        """Draw the fingers' stiffness and actuation factors (if enabled); True when the model changed."""
        return self._fingers.draw(self.np_random)

    def _deepest_randomised_reach_m(self) -> float:
        """Deepest reach of the freely closed fingers below the mounting face over the randomisation
        (m): the fingers closed at p_max on a ``_REACH_GRID_POINTS`` grid over each randomised
        factor's range, plus ``_REACH_GRID_ALLOWANCE_M``; 0 without randomisation. The settled pose
        does not depend on the time constant, which stays nominal. The model is left nominal."""
        if not self._fingers.enabled:
            return 0.0
        deepest = 0.0
        # the fingers do not touch each other closing freely: all three get the same factors
        for _ in self._fingers.grid(_REACH_GRID_POINTS):
            self._closed_qpos = self._free_closure_qpos()
            deepest = max(deepest, self._closed_reach_depth_m())
        return deepest + _REACH_GRID_ALLOWANCE_M

    # ------------------------------------------------------------------ graspable range
    def _free_closure_qpos(self) -> np.ndarray:
        return self._probe.free_closure_qpos()

    def _closed_reach_depth_m(self) -> float:
        return self._probe.reach_depth_m(self._closed_qpos, self.gripper.mount_height_m)

    def blocked_closure_forces_n(self) -> np.ndarray:
        """Normal force of each finger on the object where it stands now (at reset: as placed), the
        fingers closed at p_max on it from straight while the object is held still (N, per finger;
        :meth:`GraspRangeProbe.blocked_closure_forces_n`, a scratch simulation)."""
        return self._probe.blocked_closure_forces_n(self.data)

    def free_closure_overlap_m(self) -> np.ndarray:
        """How far each finger, in its free closed pose at p_max, would pass into the object as
        placed (m, per finger; 0 where it does not reach it; :meth:`GraspRangeProbe.overlap_m`)."""
        return self._probe.overlap_m(self._closed_qpos, self.data)

    @property
    def reach_depth_m(self) -> float:
        """How far below the mounting face the current fingers, closed freely at p_max, reach (m)."""
        return self._reach_depth_m

    @property
    def max_reach_depth_m(self) -> float:
        """The bound on that reach over the finger randomisation, measured at construction (m)."""
        return self._max_reach_depth_m

    @property
    def graspable(self) -> bool:
        """Whether the current object is in the graspable range (see the class docstring)."""
        return self._graspable

    def _task_info(self, info: dict[str, Any]) -> None:
        super()._task_info(info)
        info.update(self._object_info)  # fixed for the episode: built at reset
        info["free_closure_overlap_m"] = self._overlap_m.copy()
        info["blocked_closure_force_n"] = self._blocked_force_n.copy()


__all__ = [
    "MOMENT_GAIN_SCALE_RANGE",
    "STIFFNESS_SCALE_RANGE",
    "TIME_CONSTANT_SCALE_RANGE",
    "GraspEnv",
]
