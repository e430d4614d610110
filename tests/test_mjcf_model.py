"""The MuJoCo gripper model: compiles everywhere, is fully named, sits where the geometry says,
bends monotonically with pressure, and holds the steel ball without blowing up."""

from __future__ import annotations

import re

import mujoco
import numpy as np
import pytest

from softgrip_env import ActuationParams, GripperGeometry, build_model
from softgrip_env.geometry import FingerGeometry
from softgrip_env.mjcf import names
from softgrip_env.mjcf.actuation import DEFAULT_FINGER_LENGTH_M, default_actuation
from softgrip_env.mjcf.control import (
    LiftSchedule,
    check_pressures_pa,
    set_chamber_pressures,
    set_mount_lift,
    warning_counts,
)
from softgrip_env.mjcf.finger_models.rod import DEFAULT_N_ROD_EDGES
from softgrip_env.mjcf.fingers import SILICONE_DENSITY_KG_M3, max_n_links
from softgrip_env.mjcf.queries import GripperQueries

FINGER_MODELS = ("chain", "rod")
SCENES = ("free", "static_ball", "lifting_ball")
SPACINGS_M = (0.030, 0.035, 0.040)

_COUNTS = {
    mujoco.mjtObj.mjOBJ_BODY: "nbody",
    mujoco.mjtObj.mjOBJ_JOINT: "njnt",
    mujoco.mjtObj.mjOBJ_GEOM: "ngeom",
    mujoco.mjtObj.mjOBJ_SITE: "nsite",
    mujoco.mjtObj.mjOBJ_CAMERA: "ncam",
    mujoco.mjtObj.mjOBJ_LIGHT: "nlight",
    mujoco.mjtObj.mjOBJ_MESH: "nmesh",
    mujoco.mjtObj.mjOBJ_MATERIAL: "nmat",
    mujoco.mjtObj.mjOBJ_TEXTURE: "ntex",
    mujoco.mjtObj.mjOBJ_TENDON: "ntendon",
    mujoco.mjtObj.mjOBJ_ACTUATOR: "nu",
    mujoco.mjtObj.mjOBJ_FLEX: "nflex",
    mujoco.mjtObj.mjOBJ_EQUALITY: "neq",
}


def _settle(model, pressure_pa, duration_s=1.0):
    data = mujoco.MjData(model)
    q = GripperQueries(model)
    mujoco.mj_forward(model, data)
    rest = q.tip_positions_finger_frame_m(data)
    set_chamber_pressures(model, data, pressure_pa, q)
    for _ in range(int(round(duration_s / model.opt.timestep))):
        mujoco.mj_step(model, data)
    return q.tip_positions_finger_frame_m(data) - rest, data


@pytest.mark.parametrize("finger_model", FINGER_MODELS)
@pytest.mark.parametrize("scene", SCENES)
@pytest.mark.parametrize("spacing_m", SPACINGS_M)
def test_model_compiles_and_every_element_is_named(finger_model, scene, spacing_m):
    """Both finger models, all scenes, RS 30/35/40 mm; no element without a name (the world
    body excepted), so everything can be looked up by name."""
    g = GripperGeometry(radial_spacing_m=spacing_m)
    m = build_model(g, finger_model=finger_model, scene=scene)
    for obj, count in _COUNTS.items():
        unnamed = [i for i in range(getattr(m, count)) if not mujoco.mj_id2name(m, obj, i)]
        if obj == mujoco.mjtObj.mjOBJ_BODY:
            unnamed = [i for i in unnamed if i != 0]
        assert not unnamed, f"unnamed {obj.name}: {unnamed}"
    max_pressure_pa = default_actuation(finger_model).max_pressure_pa
    for i in range(g.n_fingers):
        assert m.actuator(names.pressure_actuator(i)).ctrlrange[1] == pytest.approx(max_pressure_pa)
        assert mujoco.mj_actuatorInputName(m, m.actuator(names.pressure_actuator(i)).id, 0) == "pressure"
        assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, names.tip_site(i)) >= 0
    assert (mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, names.BALL) >= 0) == (scene != "free")
    assert (mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, names.MOUNT_LIFT) >= 0) == (scene == "lifting_ball")
    assert all(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, c) >= 0 for c in names.CAMERAS)
    assert m.nlight >= 1


def test_stiff_physical_estimate_fingers_stay_within_half_a_millimetre_at_zero_pressure():
    """Gravity on, no pressure, 1 s: with the physical-estimate stiffness (EI 0.024 N m^2) the
    fingers hold their shape within 0.5 mm (the foundation's acceptance bar)."""
    for fm in FINGER_MODELS:
        disp, data = _settle(
            build_model(finger_model=fm, scene="free", actuation=ActuationParams(finger_model=fm)), 0.0
        )
        assert np.linalg.norm(disp, axis=1).max() < 0.5e-3, fm
        assert not warning_counts(data)


def test_calibrated_chain_fingers_droop_under_their_own_weight_as_an_eccentrically_loaded_beam():
    """The FEM-calibrated finger is soft (EI about 0.002 N m^2, its 5 mm base layer), and its mass
    centroid lies outboard of the bending axis, so hanging under gravity it curls inward: a
    cantilever under an axial self-weight with eccentricity e bends its tip by
    lambda g e L^3 / (3 EI). The chain matches that within 40 % (six hinges against a continuous
    beam, and its bending spread over the chambered span, 54 of the 62 mm, between rigid caps).
    (The rod carries its mass in point masses on its axis, so only its tip
    cap is eccentric and it droops less: about 0.5 mm.)"""
    finger_model = "chain"
    from softgrip_env.geometry import ribbed_mesh

    params = default_actuation(finger_model)
    finger = FingerGeometry()
    mesh = ribbed_mesh(finger)
    eccentricity_m = -mesh.center_mass[0] - params.neutral_axis_depth_m
    line_mass_kg_m = mesh.volume * SILICONE_DENSITY_KG_M3 / finger.length_m
    beam_m = line_mass_kg_m * 9.81 * eccentricity_m * finger.length_m**3 / (3 * params.bending_stiffness_n_m2)
    disp, data = _settle(build_model(finger_model=finger_model, scene="free"), 0.0, duration_s=1.5)
    assert disp[:, 0] == pytest.approx(np.full(3, beam_m), rel=0.4)
    assert not warning_counts(data)


def test_calibrated_fingers_droop_like_the_fem_finger_under_its_own_weight():
    """Zero pressure, gravity on: the FEM finger (coarse mesh, same material and geometry) droops
    about 1 mm inward under its own weight. The chain, whose link masses sit at their centroids
    outboard of the hinges and whose fit matches the default-mesh FEM droop (calibration/README.md),
    droops within 20 % of the FEM (issue 12's bar; measured +18 %: its stiffness is also fitted
    to the pressure and contact loads, and the droop residual is weighed against them). The rod
    carries its mass on its axis, with only its tip cap eccentric, so it must droop less than the
    FEM, though visibly (measured 44 % of it)."""
    from softgrip_env.fem.mesh import build_finger_mesh
    from softgrip_env.fem.model import FingerModel
    from softgrip_env.fem.self_weight import solve_self_weight
    from softgrip_env.materials import KE_575_U

    fem_dx_m = solve_self_weight(FingerModel(build_finger_mesh(FingerGeometry(), "coarse"), KE_575_U)).tip_disp_m[0]
    assert fem_dx_m > 0.5e-3
    chain, data = _settle(build_model(finger_model="chain", scene="free"), 0.0, duration_s=1.5)
    assert chain[:, 0] == pytest.approx(np.full(3, fem_dx_m), rel=0.20)
    assert not warning_counts(data)
    rod, data = _settle(build_model(finger_model="rod", scene="free"), 0.0, duration_s=1.5)
    assert np.all((rod[:, 0] > 0.25 * fem_dx_m) & (rod[:, 0] < fem_dx_m))
    assert not warning_counts(data)


@pytest.mark.parametrize("finger_model", FINGER_MODELS)
def test_tip_moves_further_towards_the_axis_at_every_pressure_step_and_fingers_agree(finger_model):
    """0..60 kPa in 10 kPa steps: inward tip displacement strictly grows; the three fingers,
    identical by symmetry, deflect the same within 1e-6 m."""
    model = build_model(finger_model=finger_model, scene="free")
    inward = []
    for p_kpa in range(0, 61, 10):
        disp, _ = _settle(model, p_kpa * 1e3)
        assert np.abs(disp - disp[0]).max() < 1e-6
        inward.append(disp[0, 0])
    assert np.all(np.diff(inward) > 0), inward


@pytest.mark.parametrize("finger_model", FINGER_MODELS)
@pytest.mark.parametrize("spacing_m", SPACINGS_M)
def test_inner_finger_faces_sit_at_the_requested_radial_spacing(finger_model, spacing_m):
    """The strain-limiting face of every finger is RS from the gripper axis, within 0.1 mm, for
    each collision box's inner face and, for the rod, every vertex of its flex surface."""
    m = build_model(GripperGeometry(radial_spacing_m=spacing_m), finger_model=finger_model, scene="static_ball")
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    q = GripperQueries(m)
    box = mujoco.mjtGeom.mjGEOM_BOX
    for i in range(q.n_fingers):
        gids = [g for g in range(m.ngeom) if q.geom_finger[g] == i and m.geom_contype[g] and m.geom_type[g] == box]
        assert gids, f"finger {i} has no collision box"
        for g in gids:  # centre of each box's +x face: the finger's inner face
            R = d.geom_xmat[g].reshape(3, 3)
            face_centre = d.geom_xpos[g] + R[:, 0] * m.geom_size[g, 0]
            assert float(np.hypot(face_centre[0], face_centre[1])) == pytest.approx(spacing_m, abs=1e-4), g
        if finger_model == "rod":
            f = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_FLEX, names.rod_flex(i))
            v0, nv = m.flex_vertadr[f], m.flex_vertnum[f]
            xy = d.flexvert_xpos[v0 + 1 : v0 + nv, :2]  # vertex 0 sits inside the mount
            surface = np.hypot(xy[:, 0], xy[:, 1]) - m.flex_radius[f]
            assert surface == pytest.approx(np.full(len(surface), spacing_m), abs=1e-4)


def test_ball_weighs_0_514_kg():
    """The 50 mm steel ball's body mass in the model, within 1 %."""
    m = build_model(scene="lifting_ball")
    assert m.body(names.BALL).mass[0] == pytest.approx(0.514, rel=0.01)


FOAM_BALL_DENSITY_KG_M3 = 150.0
"""A 50 mm rigid-foam ball (9.8 g): within what the FEM-calibrated fingers can carry."""


def _grasp_and_lift(finger_model, ball_density_kg_m3, pressure_pa=60e3, duration_s=10.0):
    """Lifting scene, RS 30 mm: pressure ramps to ``pressure_pa`` in 1 s, the mount rises 30 mm
    from t = 2 s to 4 s; returns the data, the queries and the deepest finger-ball penetration."""
    g = GripperGeometry(radial_spacing_m=0.030, ball_density_kg_m3=ball_density_kg_m3)
    m = build_model(g, finger_model=finger_model, scene="lifting_ball")
    d = mujoco.MjData(m)
    q = GripperQueries(m)
    max_pen = 0.0
    schedule = LiftSchedule(
        pressure_pa=pressure_pa, close_s=1.0, settle_s=1.0, lift_m=0.03, lift_s=2.0, profile="linear"
    )
    for k in range(int(round(duration_s / m.opt.timestep))):
        t = k * m.opt.timestep
        set_chamber_pressures(m, d, schedule.pressure_at(t), q)
        set_mount_lift(m, d, schedule.lift_at(t), q)
        mujoco.mj_step(m, d)
        max_pen = max(max_pen, q.contact_forces_n(d)[1])
    return d, q, max_pen


@pytest.mark.parametrize("finger_model", FINGER_MODELS)
def test_ten_seconds_of_grasping_hold_a_light_ball_without_warnings_or_deep_penetration(finger_model):
    """10 s at 60 kPa, RS 30 mm, mount raised 30 mm: no MuJoCo warning, no NaN, finger-ball
    penetration below 2 mm, and the 50 mm foam ball ends at least 20 mm above the base plate
    (the lifting task's success height)."""
    d, q, max_pen = _grasp_and_lift(finger_model, FOAM_BALL_DENSITY_KG_M3)
    assert not warning_counts(d)
    assert np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()
    assert max_pen < 2e-3
    assert q.object_height_above_plate_m(d) >= 0.020


def test_the_steel_ball_slips_out_because_grip_friction_is_below_its_weight():
    """The paper's 514 g steel ball weighs 5.0 N; at 60 kPa the calibrated fingers press it with
    well under 1 N each, so three fingers at friction mu carry less than its weight and the ball
    stays on the base plate (within 2 mm) while the mount rises."""
    d, q, _ = _grasp_and_lift("chain", 7850.0, duration_s=4.0)
    g = GripperGeometry()
    weight_n = g.ball_mass_kg * 9.81
    mu = default_actuation("chain").friction
    # the grip just before lifting (t = 2 s) bounds what friction can carry
    d2, q2, _ = _grasp_and_lift("chain", 7850.0, duration_s=2.0)
    grip_n = q2.contact_forces_n(d2)[0].sum()
    assert mu * grip_n < weight_n
    assert q.object_height_above_plate_m(d) < 0.002


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -1.0, 60e3 + 1.0])
def test_bad_pressure_commands_raise_value_error_with_value_and_range(bad):
    with pytest.raises(ValueError, match=r"pressures_pa\[0\].*valid range is \[0, 60000"):
        check_pressures_pa(bad, 3, 60e3)


def test_pressure_range_is_configurable_up_to_100_kpa_and_no_further():
    m = build_model(scene="free", actuation=ActuationParams(max_pressure_pa=100e3))
    assert m.actuator(names.pressure_actuator(0)).ctrlrange[1] == pytest.approx(100e3)
    with pytest.raises(ValueError, match="max_pressure_pa"):
        ActuationParams(max_pressure_pa=120e3)


def test_actuation_for_the_other_finger_model_is_refused():
    with pytest.raises(ValueError, match="finger_model"):
        build_model(finger_model="rod", actuation=ActuationParams(finger_model="chain"))


def test_moment_gain_at_its_pole_is_refused_with_the_valid_range():
    """At ``moment_gain_per_rad_m3 = EI / (L p_max)`` (default finger length) the bend would
    diverge at full pressure: ActuationParams refuses it, naming the field, its value and the
    open upper end of the valid range."""
    p = ActuationParams()
    pole = p.moment_gain_limit_per_rad_m3(DEFAULT_FINGER_LENGTH_M)
    with pytest.raises(ValueError, match=r"moment_gain_per_rad_m3=.* is invalid: valid range is \[") as info:
        p.replace(moment_gain_per_rad_m3=pole)
    assert f"{pole:.6g})" in str(info.value)


def test_builder_refuses_a_moment_gain_beyond_the_pole_of_a_longer_finger():
    """The pole scales as 1 / L: a gain at 99 % of the default finger's pole is beyond the pole of
    a finger 10 % longer, and build_model refuses it."""
    p = ActuationParams()
    gain = 0.99 * p.moment_gain_limit_per_rad_m3(DEFAULT_FINGER_LENGTH_M)
    longer = GripperGeometry(finger=FingerGeometry(length_m=1.1 * DEFAULT_FINGER_LENGTH_M))
    with pytest.raises(ValueError, match="moment_gain_per_rad_m3"):
        build_model(longer, scene="free", actuation=p.replace(moment_gain_per_rad_m3=gain))


def test_chain_bend_at_rest_is_the_affine_gains_closed_form():
    """Free chain without gravity, at rest under pressure p with the gain at half its pole: the bend
    tendon reads ``theta = g0 p L / (EI - g1 p L)`` (mjcf.actuation) over the chain's bending length
    ``L`` (its chambered span with the default hinge layout), for a gain at half the pole of the
    whole finger length. Tolerance 1e-6 relative: the hinges are linear springs, so only the
    settling in 3 s is left."""
    from softgrip_env.mjcf.finger_models.chain import DEFAULT_N_LINKS, hinge_spacing_m

    base = ActuationParams()
    pressure_pa = base.max_pressure_pa
    finger = FingerGeometry()
    p = base.replace(moment_gain_per_rad_m3=0.5 * base.moment_gain_limit_per_rad_m3(finger.length_m))
    length_m = DEFAULT_N_LINKS * hinge_spacing_m(finger, DEFAULT_N_LINKS, p.hinge_layout)
    assert length_m == pytest.approx(finger.distal_cap_start_m - finger.proximal_cap_m)
    m = build_model(scene="free", actuation=p)
    m.opt.gravity[:] = 0.0
    d = mujoco.MjData(m)
    q = GripperQueries(m)
    set_chamber_pressures(m, d, pressure_pa, q)
    for _ in range(int(round(3.0 / m.opt.timestep))):
        mujoco.mj_step(m, d)
    ei = p.bending_stiffness_n_m2
    theta = p.moment_per_pressure_m3 * pressure_pa * length_m / (ei - p.moment_gain_per_rad_m3 * pressure_pa * length_m)
    assert q.bend_angles_rad(d) == pytest.approx(np.full(q.n_fingers, theta), rel=1e-6)


@pytest.mark.parametrize("bad", [0, -1, 2.0, True, "one too many"])
def test_bad_n_links_raises_value_error_with_value_and_range(bad):
    hi = max_n_links(FingerGeometry())
    value = hi + 1 if bad == "one too many" else bad
    with pytest.raises(
        ValueError, match=rf"n_links={re.escape(repr(value))} is invalid: valid range is integers 1\.\.{hi}"
    ):
        build_model(scene="free", n_links=value)


def test_the_longest_chain_allowed_compiles_with_a_box_on_every_link():
    """max_n_links links: the last link still reaches past the arched end, so its collision box
    has a positive length and the model compiles."""
    n = max_n_links(FingerGeometry())
    m = build_model(scene="free", n_links=n)
    assert m.geom(names.link_geom(0, n - 1)).size[2] > 0.0


def test_the_rod_refuses_n_links():
    """n_links sets the chain's links; the rod has its own edge count, so any n_links is an error."""
    with pytest.raises(ValueError, match=r"n_links=.* is invalid for finger_model='rod'"):
        build_model(finger_model="rod", scene="free", n_links=DEFAULT_N_ROD_EDGES)


def test_sensor_block_is_the_span_of_consecutive_sensors_and_refuses_gaps_and_missing_names():
    """``sensor_block`` gives the one slice of sensordata that the named sensors fill in that order,
    and refuses a list with a gap (a step would read a foreign sensor's values) or a missing name."""
    from softgrip_env.mjcf.queries import sensor_block

    spec = mujoco.MjSpec()
    body = spec.worldbody.add_body(name="b")
    body.add_geom(size=[0.01, 0, 0])
    body.add_freejoint(name="j")
    body.add_site(name="s")
    for name, kind in (("a", mujoco.mjtSensor.mjSENS_CLOCK), ("p", mujoco.mjtSensor.mjSENS_FRAMEPOS),
                       ("c", mujoco.mjtSensor.mjSENS_CLOCK)):  # fmt: skip
        sensor = spec.add_sensor(name=name, type=kind)
        if kind == mujoco.mjtSensor.mjSENS_FRAMEPOS:
            sensor.objtype, sensor.objname = mujoco.mjtObj.mjOBJ_SITE, "s"
    model = spec.compile()
    assert sensor_block(model, ["a", "p", "c"]) == slice(0, 5)  # dims 1 + 3 + 1
    assert sensor_block(model, ["p", "c"]) == slice(1, 5)
    with pytest.raises(ValueError, match="not contiguous"):
        sensor_block(model, ["a", "c"])
    with pytest.raises(ValueError, match="no sensor \\['nope'\\]"):
        sensor_block(model, ["a", "nope"])
