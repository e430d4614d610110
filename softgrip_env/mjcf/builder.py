"""Build the gripper scenes with ``mujoco.MjSpec``: a pure function of geometry, finger model and actuation.

Scenes
------
``free``
    The mounting plate and three fingers, no ball and no base plate.
``static_ball``
    The paper's static-ball experiment: the ball is welded to the base plate (a body without
    joints), so the fingers close on an immovable ball.
``lifting_ball``
    The ball is free on the base plate, and the mounting plate rides a vertical slide driven by
    the position actuator ``mount_lift`` (ctrl: height above the start, m).
``free_ball``
    The paper's lifting-ball case as its FEM ran it: the ball is free on the base plate and the
    mounting plate is fixed (no joint, no servo), so only the fingers can move the ball.

Every element is named (see :mod:`softgrip_env.mjcf.names`). The world frame and finger
frames are those of :mod:`softgrip_env.geometry.gripper`.
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np

from softgrip_env.geometry.gripper import GripperGeometry
from softgrip_env.mjcf import names
from softgrip_env.mjcf.actuation import ActuationParams, default_actuation, load_actuation_file
from softgrip_env.mjcf.finger_models import registry
from softgrip_env.mjcf.fingertip_pad import FingertipPad, add_fingertip_pads
from softgrip_env.mjcf.queries import CONFIG_TEXT, config_to_json

SCENES = ("free", "static_ball", "lifting_ball", "free_ball")

DEFAULT_TIMESTEP_S: dict[str, float] = {name: registry.get(name).default_timestep_s for name in registry.names()}
"""Physics timestep of each finger model (s), from the models
(:attr:`~softgrip_env.mjcf.finger_models.base.FingerModel.default_timestep_s`)."""

OBJECT_CONTYPE = 1
OBJECT_CONAFFINITY = 3  # touches plates (bit 1) and fingers (bit 2)
PLATE_CONTYPE = 1
PLATE_CONAFFINITY = 3

STIFF_PLATE_SOLIMP = (0.995, 0.995, 0.001, 0.5, 2.0)
"""``solimp`` of the base plate in the ``free_ball`` scene (it takes precedence over the other geom's
by ``priority``). MuJoCo's soft contact lets a body at rest sink until ``(1 - d) g = d k x``, with
``d`` the impedance and ``k`` the reference stiffness, about 1 / timeconst^2 at the finger models'
0.02 s (the smallest ``refsafe`` allows at a 10 ms step): the default impedance (0.9-0.95) sinks
the resting steel ball 0.37 mm into the plate, more than the fingers lift it in the paper's case;
d = 0.995 gives 0.020 mm (measured, chain and rod). The task scenes keep the default."""

MOUNT_KP_N_M = 3000.0
"""Stiffness of the mount's position servo (N/m)."""
MOUNT_MASS_KG = 0.3
"""Mass of the mounting plate and its carriage (kg)."""
MOUNT_LIFT_RANGE_M = (0.0, 0.06)
"""Range of the mount height command above its start (m)."""


def resolve_actuation(actuation: ActuationParams | str | Path | None, finger_model: str) -> ActuationParams:
    """Turn the ``actuation`` argument of :func:`build_model` into ``ActuationParams``.

    None gives the default fitted file for ``finger_model`` when one is shipped
    (:func:`softgrip_env.mjcf.actuation.default_actuation`), otherwise the physical estimate.
    """
    if actuation is None:
        params = default_actuation(finger_model)
    elif isinstance(actuation, ActuationParams):
        params = actuation
    elif isinstance(actuation, str | Path):
        params = load_actuation_file(actuation)
    else:
        raise TypeError(f"actuation={actuation!r} must be ActuationParams, a path to a fitted JSON file, or None")
    if params.finger_model != finger_model:
        raise ValueError(
            f"actuation is for finger_model={params.finger_model!r} but finger_model={finger_model!r} was requested"
        )
    return params


def build_spec(
    gripper: GripperGeometry | None = None,
    *,
    finger_model: str = registry.DEFAULT_FINGER_MODEL,
    scene: str = "static_ball",
    actuation: ActuationParams | str | Path | None = None,
    timestep_s: float | None = None,
    n_links: int | None = None,
    fingertip_pad: FingertipPad | None = None,
) -> mujoco.MjSpec:
    """The gripper scene as an ``MjSpec`` (see :func:`build_model` for the arguments)."""
    gripper = GripperGeometry() if gripper is None else gripper
    if not isinstance(gripper, GripperGeometry):
        raise TypeError(f"gripper={gripper!r} must be a GripperGeometry or None")
    model = registry.get(finger_model)
    if scene not in SCENES:
        raise ValueError(f"scene={scene!r} is invalid: valid values are {SCENES}")
    n_segments = model.n_segments(n_links, gripper.finger)
    params = resolve_actuation(actuation, finger_model)
    params.check_moment_gain(gripper.finger.length_m)
    dt = model.default_timestep_s if timestep_s is None else float(timestep_s)
    if not (math.isfinite(dt) and 1e-4 <= dt <= 0.02):
        raise ValueError(f"timestep_s={timestep_s!r} is invalid: valid range is [0.0001, 0.02]")

    spec = mujoco.MjSpec()
    spec.modelname = f"softgrip_{finger_model}_{scene}"
    spec.compiler.degree = False
    spec.compiler.autolimits = True
    opt = spec.option
    opt.timestep = dt
    opt.integrator = mujoco.mjtIntegrator.mjINT_DISCRETE
    opt.solver = mujoco.mjtSolver.mjSOL_NEWTON
    opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    # a high friction-to-normal impedance ratio stops the soft-friction creep of a held ball
    # (slip 0.17 -> 0.015 mm/s for the chain, 1.3 -> 0.07 mm/s for the rod, 60 kPa, RS 30)
    opt.impratio = 100.0
    opt.tolerance = model.solver_tolerance
    opt.iterations = 50
    opt.gravity = [0.0, 0.0, -9.81]
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 720
    spec.visual.quality.shadowsize = 2048
    spec.stat.center = [0.0, 0.0, gripper.mount_height_m - 0.05]
    spec.stat.extent = 0.25

    _add_assets(spec)
    world = spec.worldbody
    _add_lights_and_cameras(spec, gripper, scene)
    # the floor catches dropped objects; fingers never reach it, so it skips finger collisions
    world.add_geom(
        name=names.FLOOR,
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[0.4, 0.4, 0.05],
        material="floor",
        contype=PLATE_CONTYPE,
        conaffinity=1,
    )

    if scene != "free":
        hp = gripper.base_plate_thickness_m / 2
        world.add_geom(
            name=names.BASE_PLATE,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[gripper.base_plate_half_size_m, gripper.base_plate_half_size_m, hp],
            pos=[0, 0, gripper.base_plate_top_m - hp],
            material="plate",
            contype=PLATE_CONTYPE,
            conaffinity=PLATE_CONAFFINITY,
            **({"solimp": list(STIFF_PLATE_SOLIMP), "priority": 1} if scene == "free_ball" else {}),
        )
        ball = world.add_body(name=names.BALL, pos=gripper.ball_center_m)
        if scene in ("lifting_ball", "free_ball"):
            ball.add_freejoint(name=names.BALL_FREEJOINT)
        ball.add_geom(
            name=names.BALL_GEOM,
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[gripper.ball_radius_m, 0, 0],
            mass=gripper.ball_mass_kg,
            material="steel",
            contype=OBJECT_CONTYPE,
            conaffinity=OBJECT_CONAFFINITY,
            condim=4,
            friction=[params.friction, 0.005, 0.0001],
        )

    mount = world.add_body(name=names.MOUNT, pos=[0.0, 0.0, gripper.mount_height_m])
    r_plate = gripper.radial_spacing_m + gripper.finger.height_m + 0.01
    mount.add_geom(
        name=names.MOUNT_GEOM,
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[r_plate, gripper.mount_thickness_m / 2, 0],
        pos=[0, 0, gripper.mount_thickness_m / 2],
        mass=MOUNT_MASS_KG,
        material="mount",
        contype=0,
        conaffinity=1,
    )
    if scene == "lifting_ball":
        mount.add_joint(
            name=names.MOUNT_SLIDE,
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=[0, 0, 1],
            range=list(MOUNT_LIFT_RANGE_M),
            damping=5.0,
        )
        lift = spec.add_actuator(name=names.MOUNT_LIFT, target=names.MOUNT_SLIDE)
        lift.trntype = mujoco.mjtTrn.mjTRN_JOINT
        lift.set_to_position(kp=MOUNT_KP_N_M, dampratio=1.0)
        lift.ctrllimited = 1
        lift.ctrlrange = list(MOUNT_LIFT_RANGE_M)

    model.add_assets(spec, gripper.finger, n_segments)
    for i in range(gripper.n_fingers):
        root = gripper.finger_root_m(i) - np.array([0.0, 0.0, gripper.mount_height_m])
        fb = mount.add_body(name=names.finger_body(i), pos=root, quat=gripper.finger_quat(i))
        fb.add_site(name=names.root_site(i), size=[0.001, 0, 0], rgba=[0.2, 0.2, 0.9, 1])
        model.add_finger(spec, fb, i, gripper, params, n_segments)
    if fingertip_pad is not None:
        add_fingertip_pads(spec, gripper, fingertip_pad, finger_model=finger_model)
    if scene != "free":
        for i in range(gripper.n_fingers):
            # net contact force of finger i's subtree on the object, world frame (N)
            sensor = spec.add_sensor(name=names.contact_sensor(i), type=mujoco.mjtSensor.mjSENS_CONTACT)
            sensor.objtype = mujoco.mjtObj.mjOBJ_XBODY
            sensor.objname = names.finger_body(i)
            sensor.reftype = mujoco.mjtObj.mjOBJ_BODY
            sensor.refname = names.BALL
            sensor.intprm = [1 | 2, 3, 1] + [0] * (len(sensor.intprm) - 3)
            # distance of finger i's closest contact with the object (m; < 0: penetration). With
            # a detection margin on the object (geom margin = gap) it reads the clearance before
            # touching, force-free; the calibration uses that to keep the contact onset.
            gap = spec.add_sensor(name=names.gap_sensor(i), type=mujoco.mjtSensor.mjSENS_CONTACT)
            gap.objtype = mujoco.mjtObj.mjOBJ_XBODY
            gap.objname = names.finger_body(i)
            gap.reftype = mujoco.mjtObj.mjOBJ_BODY
            gap.refname = names.BALL
            gap.intprm = [1 | 8, 1, 1] + [0] * (len(gap.intprm) - 3)
    bounds_m = model.slice_bounds_m(gripper.finger, n_segments, params)
    spec.add_text(name=CONFIG_TEXT, data=config_to_json(gripper, finger_model, scene, n_segments, bounds_m))
    return spec


def build_model(
    gripper: GripperGeometry | None = None,
    *,
    finger_model: str = registry.DEFAULT_FINGER_MODEL,
    scene: str = "static_ball",
    actuation: ActuationParams | str | Path | None = None,
    timestep_s: float | None = None,
    n_links: int | None = None,
    fingertip_pad: FingertipPad | None = None,
) -> mujoco.MjModel:
    """Compile the three-finger gripper scene.

    Args:
        gripper: layout and ball; None uses the paper's default at RS 30 mm.
        finger_model: a registered finger model (:func:`~softgrip_env.mjcf.finger_models.registry.names`;
            the default first).
        scene: ``"free"``, ``"static_ball"`` or ``"lifting_ball"``.
        actuation: ``ActuationParams``, a path to a fitted JSON file, or None for the default
            fitted file of ``finger_model``.
        timestep_s: physics timestep (s); None uses the finger model's default.
        n_links: segments per finger where the model takes it (the chain's links: integers
            1..``fingers.max_n_links(finger)``); None: the model's default. A model with a fixed
            layout (the rod) refuses any other value than None.
        fingertip_pad: optional fluid-filled fingertip pad on every finger
            (:class:`softgrip_env.mjcf.fingertip_pad.FingertipPad`), None for none.

    Returns:
        The compiled ``mujoco.MjModel``. Actuators ``finger<i>_pressure`` take the chamber
        pressure in Pa; sites ``finger<i>_tip`` sit on the tip material point.

    Raises:
        ValueError: an unknown finger model or scene, a timestep out of range, ``n_links`` out of
            range or given for the rod, actuation for the other finger model, or a
            ``moment_gain_per_rad_m3`` at or beyond the gain's pole for this finger's length
            (:meth:`ActuationParams.check_moment_gain`).
    """
    spec = build_spec(
        gripper,
        finger_model=finger_model,
        scene=scene,
        actuation=actuation,
        timestep_s=timestep_s,
        n_links=n_links,
        fingertip_pad=fingertip_pad,
    )
    return spec.compile()


def _add_assets(spec: mujoco.MjSpec) -> None:
    spec.add_texture(
        name="grid",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.82, 0.84, 0.86],
        rgb2=[0.72, 0.74, 0.77],
        width=512,
        height=512,
    )
    spec.add_texture(
        name="sky",
        type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
        rgb1=[0.93, 0.95, 0.98],
        rgb2=[0.55, 0.62, 0.70],
        width=256,
        height=1536,
    )
    spec.add_material(name="floor", textures=["", "grid"], texrepeat=[8, 8], reflectance=0.05)
    spec.add_material(name="silicone", rgba=[0.93, 0.93, 0.88, 1.0], specular=0.3, shininess=0.4)
    spec.add_material(name="steel", rgba=[0.62, 0.64, 0.68, 1.0], specular=0.9, shininess=0.9, reflectance=0.2)
    spec.add_material(name="plate", rgba=[0.35, 0.38, 0.42, 1.0])
    spec.add_material(name="mount", rgba=[0.25, 0.45, 0.70, 1.0])


def _add_lights_and_cameras(spec: mujoco.MjSpec, gripper: GripperGeometry, scene: str) -> None:
    world = spec.worldbody
    # look at the middle of the gap between the base plate and the mount, a little above it so
    # that a lifted ball stays in view
    zc = gripper.mount_height_m - 0.5 * gripper.ball_center_depth_m
    world.add_light(name="key", pos=[0.3, -0.4, 0.6], dir=[-0.4, 0.55, -0.75], diffuse=[0.8, 0.8, 0.8], castshadow=True)
    world.add_light(name="fill", pos=[-0.3, 0.3, 0.5], dir=[0.4, -0.4, -0.8], diffuse=[0.4, 0.4, 0.4], castshadow=False)
    d = 0.30
    # front: horizontal, along +y; side: a three-quarter view from above
    world.add_camera(name="front", pos=[0.0, -d, zc], xyaxes=[1, 0, 0, 0, 0.05, 1], fovy=35)
    world.add_camera(
        name="side",
        pos=[d * 0.6, -d * 0.6, zc + 0.07],
        xyaxes=[0.7071, 0.7071, 0, -0.16, 0.16, 0.974],
        fovy=35,
    )
    # closeup: from a fixed point near the ball's start, turns to follow the object (or the
    # mount when there is none)
    target = names.BALL if scene != "free" else names.MOUNT
    pos = gripper.ball_center_m + np.array([0.07, -0.10, 0.03])
    cam = world.add_camera(name="closeup", pos=pos, fovy=45)
    cam.mode = mujoco.mjtCamLight.mjCAMLIGHT_TARGETBODYCOM
    cam.targetbody = target
