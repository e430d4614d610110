"""Grasp-v0: the object distribution, the in-place model edits, the graspable range and the scripted
policy's success rate on objects in that range."""

from __future__ import annotations

import math

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import softgrip_env  # noqa: F401  (registers the tasks)
from softgrip_env import paths
from softgrip_env.calibration.data import read_sweep
from softgrip_env.envs import grasp
from softgrip_env.envs.objects import ObjectDistribution, ObjectSpec, lowest_point_below_centre_m
from softgrip_env.envs.scripted import RampThenLift, run_episode
from softgrip_env.geometry.gripper import STEEL_DENSITY_KG_M3, GripperGeometry
from softgrip_env.mjcf import names
from softgrip_env.mjcf.finger_models.chain import hinge_joint_ids

GRASP = "SoftGrip/Grasp-v0"


def _sphere(diameter_m: float, density_kg_m3: float = 200.0, **kw) -> ObjectSpec:
    return ObjectSpec(shape="sphere", size_m=(diameter_m,) * 3, density_kg_m3=density_kg_m3, friction=0.8, **kw)


# ---------------------------------------------------------------------------------------- distribution
def test_drawn_objects_stay_in_the_documented_ranges_and_shapes_are_equally_likely():
    """3000 draws: every size, density, friction, offset and depth offset inside its stated range;
    each shape drawn 1/3 of the time within 0.03 (about 4 binomial standard deviations)."""
    dist = ObjectDistribution()
    rng = np.random.default_rng(0)
    objs = [dist.sample(rng) for _ in range(3000)]
    for shape in ("sphere", "cylinder", "box"):
        assert sum(o.shape == shape for o in objs) / len(objs) == pytest.approx(1 / 3, abs=0.03)
    for o in objs:
        a, b, c = o.size_m
        if o.shape == "sphere":
            assert 0.030 <= a <= 0.060
        elif o.shape == "cylinder":
            assert 0.030 <= a <= 0.060 and 0.030 <= c <= 0.060
        else:
            assert 0.030 <= a <= 0.042 and 0.030 <= b <= 0.042 and 0.030 <= c <= 0.060
        assert 50.0 <= o.density_kg_m3 <= 300.0 and 0.5 <= o.friction <= 1.0
        assert math.hypot(*o.offset_m) <= 0.002 and 0.0 <= o.depth_offset_m <= 0.003
        assert o.max_horizontal_radius_m <= 0.030 + 1e-12  # every footprint fits the 60 mm circle


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("offset_m", (math.nan, 0.0)),
        ("offset_m", (0.0, math.inf)),
        ("depth_offset_m", math.nan),
        ("yaw_rad", -math.inf),
    ],
)
def test_object_placement_must_be_finite(field, value):
    """NaN or infinity in the placement would pass the env's fit and plate checks (comparisons with NaN
    are false): the object itself refuses it, naming the field."""
    with pytest.raises(ValueError, match=f"{field}=.* is invalid"):
        _sphere(0.040, **{field: value})


def test_object_mass_and_inertia_follow_the_solid_formulas():
    """50 mm steel sphere: 0.514 kg (as the paper's ball) and 2/5 m r^2; a cube's moments m a^2 / 6."""
    ball = ObjectSpec(shape="sphere", size_m=(0.05,) * 3, density_kg_m3=7850.0, friction=0.8)
    assert ball.mass_kg == pytest.approx(0.5138, rel=1e-3)
    np.testing.assert_allclose(ball.principal_inertia_kg_m2, 0.4 * ball.mass_kg * 0.025**2, rtol=1e-12)
    cube = ObjectSpec(shape="box", size_m=(0.04,) * 3, density_kg_m3=1000.0, friction=0.8)
    np.testing.assert_allclose(cube.principal_inertia_kg_m2, cube.mass_kg * 0.04**2 / 6, rtol=1e-12)


@pytest.mark.parametrize("shape", ["cylinder", "box"])
def test_lowest_point_formula_matches_the_surface_of_a_tilted_object(shape):
    """Against brute force: the lowest of many surface points of a cylinder (rim circles) or a box
    (corners), tilted 0.4 rad about x then 0.3 rad about y; agreement to 1 um (rim sampling)."""
    size = np.array([0.02, 0.015, 0.0]) if shape == "cylinder" else np.array([0.02, 0.015, 0.025])
    quat = np.zeros(4)
    mujoco.mju_euler2Quat(quat, [0.4, 0.3, 0.0], "xyz")
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, quat)
    R = rot.reshape(3, 3)
    if shape == "cylinder":
        t = np.linspace(0, 2 * np.pi, 20001)
        pts = [np.stack([size[0] * np.cos(t), size[0] * np.sin(t), np.full_like(t, z)], 1) for z in (-size[1], size[1])]
        local = np.concatenate(pts)
        gtype = mujoco.mjtGeom.mjGEOM_CYLINDER
    else:
        local = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * size
        gtype = mujoco.mjtGeom.mjGEOM_BOX
    brute = -(local @ R.T)[:, 2].min()
    assert lowest_point_below_centre_m(gtype, size, rot) == pytest.approx(brute, abs=1e-6)


# ---------------------------------------------------------------------------------------- model edits
@pytest.mark.parametrize(
    "obj",
    [
        _sphere(0.045),
        ObjectSpec(shape="cylinder", size_m=(0.04, 0.04, 0.05), density_kg_m3=150.0, friction=0.7),
        ObjectSpec(shape="box", size_m=(0.035, 0.03, 0.045), density_kg_m3=280.0, friction=0.9, yaw_rad=0.5),
    ],
    ids=lambda o: o.shape,
)
def test_reset_writes_the_object_into_the_model_and_it_rests_on_the_plate(obj):
    """The compiled model takes the object's shape, size and mass; with the fingers open it stays on
    the plate: after 0.5 s its lowest point is within 1 mm of the plate's top and it moved < 1 mm.
    The plate stands where the paper's lifting case has it (``GripperGeometry().base_plate_top_m``)."""
    env = gym.make(GRASP)
    _, info = env.reset(seed=0, options={"object": obj})
    m = env.unwrapped.model
    gid, bid = m.geom(names.BALL_GEOM).id, m.body(names.BALL).id
    assert m.geom_type[gid] == {"sphere": 2, "cylinder": 5, "box": 6}[obj.shape]
    np.testing.assert_allclose(m.geom_size[gid], obj.geom_size_m)
    assert m.body_mass[bid] == pytest.approx(obj.mass_kg) and info["object_mass_kg"] == obj.mass_kg
    plate_top_m = env.unwrapped.data.geom(names.BASE_PLATE).xpos[2] + GripperGeometry().base_plate_thickness_m / 2
    assert plate_top_m == pytest.approx(GripperGeometry().base_plate_top_m - obj.depth_offset_m, abs=1e-12)
    start = env.unwrapped.data.xpos[bid].copy()
    for _ in range(25):
        info = env.step(np.array([-1, -1, -1, 0], dtype=np.float32))[4]
    assert abs(info["object_height_m"]) < 1e-3
    assert np.linalg.norm(env.unwrapped.data.xpos[bid] - start) < 1e-3
    assert not info["finger_contact"].any()


def test_an_object_that_does_not_fit_between_the_open_fingers_is_refused():
    env = gym.make(GRASP)
    with pytest.raises(ValueError, match=r"does not fit .* valid range is \(0, 0.033\] m"):
        env.reset(seed=0, options={"object": _sphere(0.068)})
    with pytest.raises(ValueError, match="radial_spacing_m=0.03 leaves"):
        gym.make(GRASP, radial_spacing_m=0.030)


def test_reset_options_other_than_object_are_refused():
    env = gym.make(GRASP)
    with pytest.raises(ValueError, match=r"\['shape'\] are unknown"):
        env.reset(seed=0, options={"shape": "box"})
    with pytest.raises(TypeError, match="must be an ObjectSpec"):
        env.reset(seed=0, options={"object": "box"})


def test_finger_randomisation_stays_within_the_stated_bounds_and_restarts_from_nominal():
    """Over 20 resets each finger's hinge stiffness / nominal lies in [0.8, 1.2] (one factor per finger),
    the damping follows its square root, the gain factor in [0.85, 1.15] and the time constant factor
    in [0.7, 1.4]; without randomisation the fields equal the compiled ones."""
    plain = gym.make(GRASP).unwrapped
    env = gym.make(GRASP, randomize_stiffness=True, randomize_actuation=True).unwrapped
    nominal_k, nominal_c = plain.model.jnt_stiffness.copy(), plain.model.dof_damping.copy()
    nominal_gain, nominal_tau = plain.model.actuator_gainprm.copy(), plain.model.actuator_dynprm.copy()
    p_ids = env.queries.pressure_actuator_ids
    factors = []
    for seed in range(20):
        env.reset(seed=seed)
        plain.reset(seed=seed)
        m = env.model
        for i in range(env.n_fingers):
            joints = hinge_joint_ids(m, i)
            dofs = m.jnt_dofadr[joints]
            k = m.jnt_stiffness[joints] / nominal_k[joints]
            assert np.allclose(k, k[0]) and 0.8 <= k[0] <= 1.2
            np.testing.assert_allclose(m.dof_damping[dofs] / nominal_c[dofs], np.sqrt(k[0]), rtol=1e-12)
            factors.append(k[0])
        gain = m.actuator_gainprm[p_ids, 0] / nominal_gain[p_ids, 0]
        assert np.all((0.85 <= gain) & (gain <= 1.15))
        tau = m.actuator_dynprm[p_ids, 0] / nominal_tau[p_ids, 0]
        assert np.allclose(tau, tau[0]) and 0.7 <= tau[0] <= 1.4
        np.testing.assert_array_equal(plain.model.jnt_stiffness, nominal_k)
        np.testing.assert_array_equal(plain.model.actuator_gainprm, nominal_gain)
    assert np.std(factors) > 0.05  # the factors really vary


def test_the_rod_refuses_stiffness_randomisation():
    with pytest.raises(ValueError, match="randomize_stiffness=True is invalid for finger_model='rod'"):
        gym.make(GRASP, finger_model="rod", randomize_stiffness=True)


# ---------------------------------------------------------------------------------------- graspable range
def test_the_closed_fingers_stay_above_the_plate_and_a_plate_raised_into_them_is_refused():
    """The freely closed fingers' lowest point lies above the plate at the paper's height (so the plate
    never blocks the closure); an object whose plate would be raised past that point is refused."""
    env = gym.make(GRASP).unwrapped
    plate_depth_m = GripperGeometry().mount_height_m - GripperGeometry().base_plate_top_m
    assert 0.0 < env.reach_depth_m < plate_depth_m
    raised = plate_depth_m - env.reach_depth_m + 1e-4
    with pytest.raises(ValueError, match="raises the base plate into the closing fingers"):
        env.reset(seed=0, options={"object": _sphere(0.050, depth_offset_m=-raised)})


@pytest.mark.parametrize("finger_model", ["chain", "rod"])
def test_randomised_fingers_stay_above_the_plate_within_the_reach_bound_measured_at_construction(finger_model):
    """With the fingers randomised, construction bounds the closed fingers' reach over the factors' ranges
    (a grid) and that bound sets the valid plate height; over 30 resets every randomised closure stays
    within it (the bound includes a 10 um allowance for the factors between grid points), and the bound
    lies above the plate at the paper's height."""
    kwargs = {"randomize_actuation": True, "randomize_stiffness": finger_model == "chain"}
    env = gym.make(GRASP, finger_model=finger_model, **kwargs).unwrapped
    plate_depth_m = GripperGeometry().mount_height_m - GripperGeometry().base_plate_top_m
    bound_m = env.max_reach_depth_m
    assert env.reach_depth_m < bound_m < plate_depth_m
    reaches = []
    for seed in range(30):
        env.reset(seed=seed)
        reaches.append(env.reach_depth_m)
    assert max(reaches) < bound_m
    margin_m = plate_depth_m - bound_m  # how far the plate may rise before it meets the closing fingers
    env.reset(seed=0, options={"object": _sphere(0.050, depth_offset_m=-(margin_m - 1e-4))})  # 0.1 mm short: accepted
    with pytest.raises(ValueError, match="raises the base plate into the closing fingers"):
        env.reset(seed=0, options={"object": _sphere(0.050, depth_offset_m=-(margin_m + 1e-4))})


def test_graspable_range_excludes_a_sphere_that_the_closed_fingers_do_not_reach_and_it_is_not_lifted():
    """A 26 mm sphere (smaller than the distribution's) standing centred on the plate: the fingers closed
    freely at p_max do not touch it (overlap 0 for every finger), so it is outside the range, and the
    scripted policy does not lift it."""
    env = gym.make(GRASP)
    result = run_episode(env, RampThenLift(env, 60e3), seed=0, options={"object": _sphere(0.026)})
    info = result["reset_info"]
    assert not info["free_closure_overlap_m"].any() and not info["graspable"]
    assert info["grip_capacity_n"] == 0.0
    assert not result["success"]


def test_graspable_range_excludes_an_object_heavier_than_the_grips_friction_capacity_and_it_is_not_lifted():
    """The paper's 50 mm steel ball (0.514 kg) within reach: all three fingers press on it in the blocked
    closure, but its 5.0 N weight exceeds the friction capacity (friction x the sum of the normal
    forces), so it is outside the range; the scripted policy leaves it on the plate."""
    env = gym.make(GRASP)
    steel = _sphere(0.050, density_kg_m3=STEEL_DENSITY_KG_M3)
    result = run_episode(env, RampThenLift(env, 60e3), seed=0, options={"object": steel})
    info = result["reset_info"]
    forces = info["blocked_closure_force_n"]
    assert info["free_closure_overlap_m"].mean() >= grasp.GRASPABLE_MIN_MEAN_OVERLAP_M and forces.min() > 0.0
    assert info["grip_capacity_n"] == pytest.approx(steel.friction * forces.sum(), rel=1e-12)
    assert info["object_weight_n"] > info["grip_capacity_n"] and not info["graspable"]
    assert not result["success"] and result["max_height_m"] < 0.002


def test_a_centred_sphere_overlaps_the_three_closed_fingers_equally():
    """By symmetry, each finger's free-closure overlap with a centred 50 mm sphere is the same (1 um), and
    so is each finger's normal force in the blocked closure (1e-6 N)."""
    env = gym.make(GRASP)
    _, info = env.reset(seed=0, options={"object": _sphere(0.050)})
    overlap = info["free_closure_overlap_m"]
    assert info["graspable"] and overlap.min() > 0.005
    np.testing.assert_allclose(overlap, overlap[0], atol=1e-6)
    forces = info["blocked_closure_force_n"]
    np.testing.assert_allclose(forces, forces[0], atol=1e-6)


def test_the_density_cap_keeps_the_heaviest_object_within_the_fems_friction_capacity_at_p_max():
    """The distribution's heaviest object (its largest cylinder at its top density) weighs less than the
    friction the FEM's p_max grip at the default RS 35 mm carries on the most slippery fingers:
    3 x the lowest friction x the FEM's contact force on the 50 mm ball at 60 kPa."""
    dist = ObjectDistribution()
    d, h = dist.cylinder_diameter_m[1], dist.cylinder_height_m[1]
    heaviest = ObjectSpec(shape="cylinder", size_m=(d, d, h), density_kg_m3=dist.density_kg_m3[1], friction=0.5)
    sweep = read_sweep(paths.sweeps_dir() / "ball_rs35.csv")
    fem_force_n = float(sweep.contact_force_n[np.argmax(sweep.pressure_pa)])
    assert grasp.DEFAULT_RADIAL_SPACING_M == sweep.spacing_m and sweep.pressure_pa.max() == 60e3
    gravity_m_s2 = -gym.make(GRASP).unwrapped.model.opt.gravity[2]
    assert heaviest.mass_kg * gravity_m_s2 < 3 * dist.friction[0] * fem_force_n


@pytest.mark.parametrize(
    "obj",
    [
        _sphere(0.060, density_kg_m3=300.0, offset_m=(0.0015, -0.001)),
        ObjectSpec(shape="cylinder", size_m=(0.060, 0.060, 0.060), density_kg_m3=300.0, friction=0.5),
        ObjectSpec(shape="box", size_m=(0.042, 0.042, 0.060), density_kg_m3=300.0, friction=0.5, yaw_rad=1.0),
    ],
    ids=lambda o: o.shape,
)
def test_scripted_policy_lifts_heavy_slippery_objects_in_the_graspable_range(obj):
    """One object of each shape at the heavy corner of the distribution (its largest sizes at 300 kg/m^3,
    friction 0.5 where the shape allows), inside the graspable range: lifted 20 mm for 1 s at 60 kPa."""
    env = gym.make(GRASP)
    result = run_episode(env, RampThenLift(env, 60e3), seed=0, options={"object": obj}, stop_on_success=True)
    assert result["reset_info"]["graspable"] and result["success"]


def _graspable_episodes(env: gym.Env, policy: RampThenLift, *, wanted: int, max_seeds: int) -> list[dict]:
    """Episodes of seeds 0, 1, ... whose object is graspable, until ``wanted`` of them, from at most
    ``max_seeds`` seeds. The cap has a margin over the measured share: 119 of the first 120 objects
    are graspable with nominal fingers, 116 of 120 with randomised ones."""
    results = []
    for seed in range(max_seeds):
        result = run_episode(env, policy, seed=seed, stop_on_success=True)
        if result["reset_info"]["graspable"]:
            results.append(result)
            if len(results) == wanted:
                return results
    raise AssertionError(f"only {len(results)} of {max_seeds} seeded objects were graspable; {wanted} wanted")


def test_scripted_policy_succeeds_on_at_least_80_percent_of_50_seeded_graspable_episodes():
    """Seeds 0, 1, ... (at most 60) until 50 objects fall in the graspable range; the scripted policy (60 kPa ramp
    over 1 s, lift 30 mm at 0.04 m/s) lifts at least 40 of them, with no divergence. The range is
    measured (reach and friction capacity at p_max), not tuned to the policy."""
    env = gym.make(GRASP)
    policy = RampThenLift(env, 60e3)
    results = _graspable_episodes(env, policy, wanted=50, max_seeds=60)
    successes = sum(r["success"] for r in results)
    assert successes >= 40, f"{successes}/50 graspable objects lifted"
    assert not any(r["sim_unstable"] for r in results)


def test_scripted_policy_succeeds_on_at_least_80_percent_of_graspable_episodes_with_randomised_fingers():
    """As above with finger stiffness and actuation randomised within their stated bounds (the range is
    measured on each reset's fingers), on 30 graspable episodes: at least 24 lifted."""
    env = gym.make(GRASP, randomize_stiffness=True, randomize_actuation=True)
    policy = RampThenLift(env, 60e3)
    results = _graspable_episodes(env, policy, wanted=30, max_seeds=36)
    assert sum(r["success"] for r in results) >= 24
    assert not any(r["sim_unstable"] for r in results)
