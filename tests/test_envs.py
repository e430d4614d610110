"""The Gymnasium tasks: registered from one table, pass Gymnasium's checker, are deterministic, add up
their rewards, map actions to pressures, survive divergence, run vectorised, and lift what they should."""

from __future__ import annotations

import json
import math
import re
import warnings
from functools import cache

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import softgrip_env  # noqa: F401  (registers the tasks)
from softgrip_env import paths
from softgrip_env.calibration.data import Sweep, read_sweep
from softgrip_env.calibration.params import DEFAULT_FITTED_FILES
from softgrip_env.calibration.surrogates import QUANTITIES, StressSurrogates, default_surrogates
from softgrip_env.envs import lifting_ball, static_ball
from softgrip_env.envs.base import OBSERVATION_BOUNDS
from softgrip_env.envs.registration import ENV_IDS
from softgrip_env.envs.scripted import RampThenLift, run_episode
from softgrip_env.geometry.gripper import STEEL_DENSITY_KG_M3, GripperGeometry
from softgrip_env.mjcf import names
from softgrip_env.mjcf.queries import GripperQueries

LIFTING_IDS = tuple(env_id for env_id in ENV_IDS if env_id != "SoftGrip/StaticBall-v0")
"""The tasks with a mount command (all but StaticBall)."""
BALL_VOLUME_M3 = math.pi / 6.0 * GripperGeometry().ball_diameter_m ** 3
"""Volume of the paper's 50 mm ball (m^3)."""


@cache
def _fem_sweep(name: str) -> Sweep:
    """A shipped FEM sweep (``calibration/fem_sweeps/<name>.csv``), in SI units."""
    return read_sweep(paths.sweeps_dir() / f"{name}.csv")


def _fem_row(name: str, pressure_pa: float) -> dict[str, float]:
    """The FEM sweep's row at ``pressure_pa`` (SI columns)."""
    sweep = _fem_sweep(name)
    (k,) = np.flatnonzero(np.isclose(sweep.pressure_pa, pressure_pa))
    return {key: float(values[k]) for key, values in sweep.columns.items()}


def _pressure_action(env: gym.Env, pressure_pa: float, lift: float | None = None) -> np.ndarray:
    """``env``'s normalised action commanding ``pressure_pa`` on every finger (and a mount command if given)."""
    u = env.unwrapped
    n = u.action_structure["chamber_pressure"]
    a = [2.0 * pressure_pa / u.max_pressure_pa - 1.0] * n + ([] if lift is None else [lift])
    return np.array(a, dtype=np.float32)


@cache
def _gravity_m_s2() -> float:
    """Magnitude of the gravity in the tasks' compiled model (m/s^2)."""
    return float(-gym.make("SoftGrip/LiftingBall-v0").unwrapped.model.opt.gravity[2])


def _flat(observation) -> np.ndarray:
    """The flat observation: itself, or the ``"observation"`` entry of a goal-conditioned (dict) one."""
    return observation["observation"] if isinstance(observation, dict) else observation


def _flat_space(space: gym.Space) -> gym.spaces.Box:
    """The flat observation's Box: the space itself, or the ``"observation"`` entry of a Dict space."""
    return space["observation"] if isinstance(space, gym.spaces.Dict) else space


def _obs_bytes(observation) -> bytes:
    """Every value of an observation (all entries of a dict one, in order), as bytes."""
    if isinstance(observation, dict):
        return b"".join(np.asarray(v).tobytes() for v in observation.values())
    return observation.tobytes()


def _actions(env: gym.Env, n: int, seed: int = 0) -> np.ndarray:
    """A fixed sequence of actions drawn uniformly from the action space."""
    rng = np.random.default_rng(seed)
    return rng.uniform(-1.0, 1.0, size=(n, *env.action_space.shape)).astype(np.float32)


# ---------------------------------------------------------------------------------------- registration
def test_the_tasks_are_registered_under_the_softgrip_namespace():
    """One table registers exactly these ids on ``import softgrip_env``: the three v0 tasks and the
    three tasks with headroom."""
    assert ENV_IDS == (
        "SoftGrip/StaticBall-v0",
        "SoftGrip/LiftingBall-v0",
        "SoftGrip/Grasp-v0",
        "SoftGrip/PickPlace-v0",
        "SoftGrip/StressAwareGrasp-v0",
        "SoftGrip/DisturbedLift-v0",
    )
    assert all(env_id in gym.registry for env_id in ENV_IDS)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_observation_structure_adds_up_to_the_observation_box_and_is_documented(env_id):
    """``observation_structure`` sums to the Box's size, each part's name and size appear as a row of
    the class docstring's table, and the Box's bounds are the documented part bounds."""
    env = gym.make(env_id)
    u = env.unwrapped
    box = _flat_space(env.observation_space)
    assert sum(u.observation_structure.values()) == box.shape[0]
    assert box.dtype == np.float64
    doc = type(u).__doc__
    offset = 0
    for name, size in u.observation_structure.items():
        assert f"| `{name}` | {size} |" in doc
        lo, hi = OBSERVATION_BOUNDS[name]
        assert np.all(box.low[offset : offset + size] == lo)
        assert np.all(box.high[offset : offset + size] == hi)
        offset += size
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_reward_terms_are_documented_with_their_default_weights_and_signs(env_id):
    """The class docstring's Rewards section names every term of ``DEFAULT_REWARD_WEIGHTS`` with its
    weight, and marks exactly the terms that ``REWARD_TERMS`` declares as costs."""
    u = gym.make(env_id).unwrapped
    doc = type(u).__doc__
    section = doc.split("## Rewards", 1)[1].split("\n    ## ", 1)[0]
    for term, weight in type(u).DEFAULT_REWARD_WEIGHTS.items():
        cost = type(u).REWARD_TERMS[term].sign < 0
        w = f"(?:{re.escape(repr(weight))}|{weight:g})"
        pattern = rf"`{term}` \((cost, )?(weight )?{w}\)"
        match = re.search(pattern, section) or re.search(rf"the `{term}` cost \({w}\)", section)
        assert match, (term, weight, section)
        assert cost == ("cost" in match.group(0)), (term, match.group(0))


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_gymnasium_env_checker_passes_without_any_warning(env_id):
    """``check_env`` (render check apart, tested with a GL backend below) raises nothing and warns nothing."""
    env = gym.make(env_id)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=True)
    assert [str(w.message) for w in caught] == []
    env.close()


@pytest.mark.rendering
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_gymnasium_env_checker_render_check_passes_without_any_warning(env_id):
    """With the render check: ``check_env`` makes the env in each render mode and renders it."""
    env = gym.make(env_id, width=64, height=64)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert [str(w.message) for w in caught] == []
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_unknown_make_keyword_arguments_raise_type_error_naming_all_of_them(env_id):
    """A typo in a ``gym.make`` keyword must not pass silently."""
    with pytest.raises(TypeError, match=r"\['radial_spacing', 'timestep'\]"):
        gym.make(env_id, radial_spacing=0.03, timestep=0.01)


def test_control_period_must_be_an_integer_multiple_of_the_physics_step():
    """0.02 s over 0.008 s is 2.5 steps: refused with both values in the message."""
    with pytest.raises(ValueError, match=r"ctrl_dt_s=0.02 is not an integer multiple of sim_dt_s=0.008"):
        gym.make("SoftGrip/StaticBall-v0", ctrl_dt_s=0.02, sim_dt_s=0.008)


def test_default_physics_step_divides_the_control_period_for_both_finger_models():
    """None picks the largest step no longer than the model's default (10 ms for both): 2 x 10 ms at
    the default 20 ms control period, 3 x 8.33 ms at 25 ms."""
    for fm in ("chain", "rod"):
        env = gym.make("SoftGrip/StaticBall-v0", finger_model=fm).unwrapped
        assert (env.n_substeps, env.sim_dt_s) == (2, 0.01)
        env = gym.make("SoftGrip/StaticBall-v0", finger_model=fm, ctrl_dt_s=0.025).unwrapped
        assert env.n_substeps == 3 and env.sim_dt_s == pytest.approx(0.025 / 3, rel=1e-12)
        assert env.model.opt.timestep == pytest.approx(0.025 / 3, rel=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"finger_model": "beam"}, "finger_model"),
        ({"camera": "top"}, "camera"),
        ({"width": 4000}, "width"),
        ({"reward_weights": {"grip": -1.0}}, r"reward_weights\['grip'\]"),
        ({"reward_weights": {"speed": 1.0}}, r"unknown term\(s\) \['speed'\]"),
        ({"radial_spacing_m": 0.02}, "radial_spacing_m"),
    ],
)
def test_invalid_arguments_raise_value_error_naming_the_argument(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make("SoftGrip/StaticBall-v0", **kwargs)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"ctrl_dt_s": "0.02"}, "ctrl_dt_s='0.02' must be a number of seconds"),
        ({"sim_dt_s": True}, "sim_dt_s=True must be a number of seconds"),
        ({"width": 64.0}, r"width=64.0 must be an integer"),
    ],
)
def test_wrongly_typed_arguments_raise_type_error_naming_the_argument(kwargs, match):
    """As the base class documents: a wrong type is a TypeError, a wrong value a ValueError."""
    with pytest.raises(TypeError, match=match):
        gym.make("SoftGrip/StaticBall-v0", **kwargs)


def test_lifting_arguments_out_of_range_name_their_range_and_unit():
    with pytest.raises(ValueError, match=r"lift_speed_m_s=2.0 is invalid: valid range is \(0.0, 1.0\] m/s"):
        gym.make("SoftGrip/LiftingBall-v0", lift_speed_m_s=2.0)
    with pytest.raises(ValueError, match=r"target_force_n=-1.0 is invalid: valid range is \(0.0, 1000.0\] N"):
        gym.make("SoftGrip/LiftingBall-v0", target_force_n=-1.0)


def test_ball_density_is_validated_and_grasp_refuses_it():
    """LiftingBall's ``ball_density_kg_m3`` must lie in [1, 25000] kg/m^3; Grasp draws its object's density,
    so it refuses the argument with a TypeError that says why."""
    with pytest.raises(ValueError, match="ball_density_kg_m3=0"):
        gym.make("SoftGrip/LiftingBall-v0", ball_density_kg_m3=0)
    with pytest.raises(TypeError, match="density is drawn at reset"):
        gym.make("SoftGrip/Grasp-v0", ball_density_kg_m3=100.0)
    steel = gym.make("SoftGrip/LiftingBall-v0", ball_density_kg_m3=STEEL_DENSITY_KG_M3).unwrapped
    ball = steel.model.body(names.BALL)
    assert ball.mass[0] == pytest.approx(STEEL_DENSITY_KG_M3 * BALL_VOLUME_M3, rel=1e-9)


def test_render_modes_other_than_rgb_and_depth_arrays_are_refused():
    """The class itself refuses "human" (``gym.make`` would wrap it in HumanRendering instead)."""
    from softgrip_env.envs.static_ball import StaticBallEnv

    with pytest.raises(ValueError, match="render_mode='human' is invalid"):
        StaticBallEnv(render_mode="human")


# ---------------------------------------------------------------------------------------- determinism
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_same_seed_and_actions_give_bitwise_identical_observations(env_id):
    """Two envs, ``reset(seed=7)`` and the same 40 actions: every observation identical to the bit."""
    runs = []
    for _ in range(2):
        env = gym.make(env_id)
        obs, _ = env.reset(seed=7)
        trace = [_obs_bytes(obs)]
        for a in _actions(env, 40, seed=1):
            trace.append(_obs_bytes(env.step(a)[0]))
        runs.append(trace)
        env.close()
    assert runs[0] == runs[1]


@pytest.mark.parametrize("env_id", LIFTING_IDS)
def test_different_seeds_give_different_starting_states(env_id):
    """The reset distribution draws from ``np_random``: seeds 0 and 1 place the object differently."""
    env = gym.make(env_id)
    a, _ = env.reset(seed=0)
    b, _ = env.reset(seed=1)
    assert _obs_bytes(a) != _obs_bytes(b)


def test_observations_do_not_share_memory_between_steps():
    """A stored observation must not change when the env steps on."""
    env = gym.make("SoftGrip/StaticBall-v0")
    first, _ = env.reset(seed=0)
    kept = first.copy()
    env.step(np.ones(3, dtype=np.float32))
    assert np.array_equal(first, kept)


# ---------------------------------------------------------------------------------------- rewards
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_reward_equals_the_sum_of_its_signed_weighted_terms_exactly(env_id):
    """``reward == sum(info["reward_<term>"])`` with ``==``, over 30 random steps, and the terms are
    exactly those of ``reward_weights``."""
    env = gym.make(env_id)
    env.reset(seed=0)
    terms = {f"reward_{t}" for t in env.unwrapped.reward_weights}
    for a in _actions(env, 30):
        _, reward, _, _, info = env.step(a)
        assert {k for k in info if k.startswith("reward_")} == terms
        assert reward == sum(v for k, v in info.items() if k.startswith("reward_"))


def test_reward_weights_change_only_the_named_terms_and_costs_are_negative():
    """Setting ``pressure`` to 2 (default 0.5) makes its contribution 4 times larger and leaves ``grip`` at 1."""
    base = gym.make("SoftGrip/StaticBall-v0")
    heavy = gym.make("SoftGrip/StaticBall-v0", reward_weights={"pressure": 2.0})
    assert heavy.unwrapped.reward_weights == {"grip": 1.0, "pressure": 2.0}
    base.reset(seed=0)
    heavy.reset(seed=0)
    a = np.full(3, 0.5, dtype=np.float32)
    info_base = base.step(a)[4]
    info_heavy = heavy.step(a)[4]
    assert info_base["reward_pressure"] < 0.0
    assert info_heavy["reward_pressure"] == pytest.approx(4.0 * info_base["reward_pressure"], rel=1e-12)
    assert info_heavy["reward_grip"] == info_base["reward_grip"]


def test_static_ball_grip_term_needs_all_three_fingers_and_saturates_inside_the_calibrated_force_range():
    """The grip target (0.30 N) sits inside the FEM's contact force range at RS 30 mm: at 5 kPa the FEM
    has no contact and no finger touches (grip 0); at 25 kPa the FEM presses with less than half the
    target, so the term is graded (strictly between 0 and 1: the gravity sag of the simulated fingers
    changes the force by far less than a factor 2); at 60 kPa the FEM presses with more than
    1.5 times the target and all three fingers saturate it (grip 1)."""
    target = static_ball.DEFAULT_TARGET_FORCE_N
    assert _fem_row("ball_rs30", 5e3)["contact_force_n"] == 0.0
    assert 0.0 < _fem_row("ball_rs30", 25e3)["contact_force_n"] < 0.5 * target
    assert _fem_row("ball_rs30", 60e3)["contact_force_n"] > 1.5 * target
    env = gym.make("SoftGrip/StaticBall-v0")
    env.reset(seed=0)
    for _ in range(50):
        info = env.step(_pressure_action(env, 5e3))[4]
    assert info["reward_grip"] == 0.0 and not info["finger_contact"].any()
    for _ in range(50):
        info = env.step(_pressure_action(env, 25e3))[4]
    assert 0.0 < info["reward_grip"] < 1.0 and info["finger_contact"].all()
    for _ in range(50):
        info = env.step(np.ones(3, dtype=np.float32))[4]
    assert info["reward_grip"] == 1.0 and info["finger_contact"].all()
    assert info["reward_pressure"] == pytest.approx(-0.5, rel=1e-12)  # weight 0.5 x full pressure


# ---------------------------------------------------------------------------------------- actions
def test_actions_map_linearly_onto_zero_to_max_pressure_in_pascal():
    """-1 -> 0 Pa, 0 -> p_max / 2, 1 -> p_max (60 kPa), per finger, reported in ``info``."""
    env = gym.make("SoftGrip/StaticBall-v0")
    env.reset(seed=0)
    info = env.step(np.array([-1.0, 0.0, 1.0], dtype=np.float32))[4]
    np.testing.assert_array_equal(info["chamber_pressure_cmd_pa"], [0.0, 30e3, 60e3])
    np.testing.assert_array_equal(env.unwrapped.data.ctrl[env.unwrapped.queries.pressure_actuator_ids], [0, 30e3, 60e3])


def test_out_of_range_actions_are_clipped_to_the_pressure_range():
    """Documented choice: values beyond [-1, 1] (e.g. an unclipped Gaussian policy) are clipped."""
    env = gym.make("SoftGrip/StaticBall-v0")
    env.reset(seed=0)
    info = env.step(np.array([3.0, -7.0, 1.0], dtype=np.float32))[4]
    np.testing.assert_array_equal(info["chamber_pressure_cmd_pa"], [60e3, 0.0, 60e3])


@pytest.mark.parametrize(
    ("action", "match"),
    [
        (np.array([np.nan, 0.0, 0.0]), "NaN or infinity"),
        (np.array([0.0, np.inf, 0.0]), "NaN or infinity"),
        (np.zeros(4), r"shape \(4,\): expected \(3,\)"),
        (np.zeros((1, 3)), r"shape \(1, 3\)"),
        ("open", "not numeric"),
    ],
)
def test_bad_actions_raise_a_clear_value_error(action, match):
    env = gym.make("SoftGrip/StaticBall-v0").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        env.step(action)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_shared_pressure_gives_one_action_for_all_fingers(env_id):
    """With ``shared_pressure=True`` the pressure part of the action has one element."""
    env = gym.make(env_id, shared_pressure=True)
    lift = 1 if env_id in LIFTING_IDS else 0
    assert env.action_space.shape == (1 + lift,)
    env.reset(seed=0)
    info = env.step(np.full(1 + lift, 0.5, dtype=np.float32))[4]
    np.testing.assert_array_equal(info["chamber_pressure_cmd_pa"], [45e3, 45e3, 45e3])


def test_mount_command_is_a_speed_integrated_into_the_target_height():
    """A full command moves the target by ``lift_speed_m_s * ctrl_dt_s`` per step, saturating at the
    60 mm slide range; zero holds it; the servo follows within 2 mm after 0.5 s (its lag)."""
    env = gym.make("SoftGrip/LiftingBall-v0", lift_speed_m_s=0.05)
    env.reset(seed=0)
    up = np.array([-1.0, -1.0, -1.0, 1.0], dtype=np.float32)
    info = env.step(up)[4]
    assert info["mount_target_m"] == pytest.approx(0.05 * 0.02, rel=1e-12)
    for _ in range(99):
        info = env.step(up)[4]
    assert info["mount_target_m"] == 0.06
    hold = up.copy()
    hold[3] = 0.0
    for _ in range(25):
        info = env.step(hold)[4]
    assert info["mount_target_m"] == 0.06
    assert info["mount_height_m"] == pytest.approx(0.06, abs=2e-3)


# ---------------------------------------------------------------------------------------- observations
def test_contact_forces_in_the_observation_match_the_queries_contact_loop():
    """The env reads normal forces from MuJoCo contact sensors; they agree with
    ``GripperQueries.contact_forces_n`` (a loop over ``mj_contactForce``) to 1e-9 N while gripping."""
    env = gym.make("SoftGrip/StaticBall-v0")
    u = env.unwrapped
    env.reset(seed=0)
    q = GripperQueries(u.model)
    start = sum(size for name, size in list(u.observation_structure.items())[:5])
    for k, a in enumerate(_actions(env, 40, seed=3)):
        obs = env.step(np.maximum(a, 0.3) if k > 10 else a)[0]
        np.testing.assert_allclose(obs[start : start + 3], q.contact_forces_n(u.data)[0], atol=1e-9)
    assert obs[start : start + 3].min() > 0.0  # the comparison covered a grip by all three fingers


@pytest.mark.parametrize("env_id", LIFTING_IDS)
def test_each_observation_part_is_the_quantity_it_names(env_id):
    """While lifting, each named part of the observation that MjData's derived fields describe (positions,
    bends, contact forces: the start of the last substep) equals its quantity read independently from
    MjData through GripperQueries (to 1e-12 in its unit: the same arithmetic), so the declared order and
    sizes agree. The pressures and the mount height are of the same instant, not of the integrated
    state MjData holds after the step: tests/test_envs_time_consistency.py checks every part there."""
    env = gym.make(env_id)
    u = env.unwrapped
    env.reset(seed=0)
    q = GripperQueries(u.model)
    for k, a in enumerate(_actions(env, 30, seed=5)):
        a = np.maximum(a, 0.3) if k > 10 else a  # close, then lift
        parts = u.split_observation(env.step(a)[0])
    d = u.data
    mount = d.xpos[q.mount_body_id]
    expected = {
        "bend_angle_rad": q.bend_angles_rad(d),
        "tip_pos_m": (q.tip_positions_m(d) - mount).ravel(),
        "object_pos_m": d.xpos[q.ball_body_id] - mount,
        "contact_force_n": q.contact_forces_n(d)[0],
    }
    assert q.mount_lift_m(d) > 0.0 and parts["contact_force_n"].max() > 0.0  # in contact, lifting
    for name, value in expected.items():
        np.testing.assert_allclose(parts[name], value, atol=1e-9 if name == "contact_force_n" else 1e-12, err_msg=name)


def test_reset_observation_places_the_ball_below_the_mounting_face_at_the_paper_depth():
    """StaticBall: the ball's centre lies ``ball_center_depth_m`` (the FEM-identified 46 mm) below the
    mounting face's centre, on the axis, at rest; the chamber pressures and contact forces are zero."""
    env = gym.make("SoftGrip/StaticBall-v0")
    obs, _ = env.reset(seed=0)
    parts = env.unwrapped.split_observation(obs)
    depth_m = GripperGeometry().ball_center_depth_m
    np.testing.assert_allclose(parts["object_pos_m"], [0.0, 0.0, -depth_m], atol=1e-12)
    assert not parts["object_vel_m_s"].any() and not parts["contact_force_n"].any()
    assert not parts["chamber_pressure_fraction"].any()


def test_chamber_pressure_observation_follows_the_command_with_its_lag():
    """Filtered pressure over p_max: after 10 time constants (0.5 s) of a 30 kPa command it reads 0.5."""
    env = gym.make("SoftGrip/StaticBall-v0")
    env.reset(seed=0)
    for _ in range(25):
        obs, *_ = env.step(np.zeros(3, dtype=np.float32))
    np.testing.assert_allclose(obs[:3], 0.5, atol=1e-3)


# ---------------------------------------------------------------------------------------- StaticBall info
def test_static_ball_reports_deformation_when_asked_zero_at_reset_and_growing_as_the_fem_before_contact():
    """With ``deformation_info=True``: zero at reset; average below maximum; before contact, from 5 to
    10 kPa, the average and the maximum grow by the FEM free sweep's increments within 15 % (the fit
    matches the tip displacement, not the surface field, and the sample points are not the FEM's
    nodes; the difference of two pressures cancels the gravity sag the FEM does not have); the
    maximum keeps growing after contact (60 kPa, all fingers on the ball)."""
    env = gym.make("SoftGrip/StaticBall-v0", deformation_info=True)
    _, info = env.reset(seed=0)
    assert info["total_deformation_avg_m"] == 0.0 and info["total_deformation_max_m"] == 0.0
    values = {}
    for p in (5e3, 10e3, 60e3):
        for _ in range(40):
            info = env.step(_pressure_action(env, p))[4]
        values[p] = (info["total_deformation_avg_m"], info["total_deformation_max_m"])
        assert info["finger_deformation_avg_m"].shape == (3,)
        assert 0.0 < values[p][0] < values[p][1]
    lo, hi = _fem_row("free", 5e3), _fem_row("free", 10e3)
    fem_avg = hi["avg_total_deformation_m"] - lo["avg_total_deformation_m"]
    fem_max = hi["max_total_deformation_m"] - lo["max_total_deformation_m"]
    assert values[10e3][0] - values[5e3][0] == pytest.approx(fem_avg, rel=0.15)
    assert values[10e3][1] - values[5e3][1] == pytest.approx(fem_max, rel=0.15)
    assert values[60e3][1] > values[10e3][1]
    assert info["finger_contact"].all()


def test_static_ball_reports_the_default_stress_surrogates_finite_from_pressure_and_net_contact_force():
    """The default fitted file ships stress surrogates, so all four per-finger stresses (Pa) are in every
    info, finite and >= 0, and equal ``StressSurrogates.evaluate`` of the filtered pressure and the net
    contact force magnitude (the inputs they were fitted on) to 1e-9 relative (the same polynomial
    summed in another order); the ball stresses are positive once the fingers touch (60 kPa)."""
    surrogates = default_surrogates("chain")
    assert DEFAULT_FITTED_FILES["chain"] is not None and surrogates is not None
    env = gym.make("SoftGrip/StaticBall-v0")
    _, info = env.reset(seed=0)
    assert set(QUANTITIES) <= set(info)
    for a in [*_actions(env, 20, seed=5), *[np.ones(3, dtype=np.float32)] * 40]:
        info = env.step(a)[4]
        expected = surrogates.evaluate(info["chamber_pressure_pa"], info["contact_force_net_n"])
        for q in QUANTITIES:
            assert info[q].shape == (3,) and np.isfinite(info[q]).all() and np.all(info[q] >= 0.0)
            np.testing.assert_allclose(info[q], expected[q], rtol=1e-9, atol=1e-9)
    assert np.all(info["ball_stress_max_pa"] > 0.0) and np.all(info["ball_stress_avg_pa"] > 0.0)


def test_static_ball_leaves_the_stresses_out_with_stress_info_false_and_changes_nothing_else():
    """``stress_info=False``: no stress key in any info, and the observations and rewards of 20 random steps
    are bitwise those of the default env (the stresses are reported, not fed back)."""
    envs = [gym.make("SoftGrip/StaticBall-v0"), gym.make("SoftGrip/StaticBall-v0", stress_info=False)]
    outs = []
    for env in envs:
        obs, info = env.reset(seed=0)
        trace = [obs.tobytes()]
        for a in _actions(env, 20, seed=4):
            obs, reward, _, _, info = env.step(a)
            trace.append((obs.tobytes(), reward))
        outs.append((trace, info))
    assert outs[0][0] == outs[1][0]
    assert set(QUANTITIES) <= set(outs[0][1]) and not set(QUANTITIES) & set(outs[1][1])
    with pytest.raises(TypeError, match="stress_info"):
        gym.make("SoftGrip/StaticBall-v0", stress_info=1)


def test_static_ball_net_contact_force_is_the_calibrated_quantity_and_lies_in_the_friction_cone():
    """``contact_force_net_n`` is the magnitude of the builder's world-frame net contact force of each finger
    on the ball (the quantity the calibration fits to the FEM's ``contact_force_n``, to 1e-12 N), and
    with friction mu it is at most sqrt(1 + mu^2) times the normal force (Coulomb's cone, contact by
    contact), over random commands and a full-pressure grip."""
    env = gym.make("SoftGrip/StaticBall-v0")
    u = env.unwrapped
    adr = [int(u.model.sensor_adr[u.model.sensor(names.contact_sensor(i)).id]) for i in range(3)]
    mu = u.actuation.friction
    env.reset(seed=0)
    for a in [*_actions(env, 30, seed=2), *[np.ones(3, dtype=np.float32)] * 30]:
        info = env.step(a)[4]
        net = [np.linalg.norm(u.data.sensordata[k + 1 : k + 4]) for k in adr]
        np.testing.assert_allclose(info["contact_force_net_n"], net, rtol=0, atol=1e-12)
        assert np.all(info["contact_force_net_n"] <= math.sqrt(1.0 + mu * mu) * info["contact_force_n"] + 1e-9)
    assert info["contact_force_net_n"].min() > 0.0


def test_static_ball_takes_stress_surrogates_from_an_actuation_file_that_has_them(tmp_path):
    """An actuation file with its own ``"surrogates"`` object replaces the default ones."""
    surrogates = StressSurrogates(coefficients={q: (1.0,) * (4 if q.startswith("finger") else 2) for q in QUANTITIES})
    params = json.loads((paths.fitted_dir() / DEFAULT_FITTED_FILES["chain"]).read_text())["params"]
    path = tmp_path / "fit.json"
    path.write_text(json.dumps({"params": params, "surrogates": surrogates.to_dict()}))
    env = gym.make("SoftGrip/StaticBall-v0", actuation_file=str(path))
    env.reset(seed=0)
    for _ in range(40):
        info = env.step(np.ones(3, dtype=np.float32))[4]
    p, f = info["chamber_pressure_pa"], info["contact_force_net_n"]
    np.testing.assert_allclose(info["finger_vm_avg_pa"], p + p * p + f + f * p, rtol=1e-12)
    np.testing.assert_allclose(info["ball_stress_max_pa"], f + f * p, rtol=1e-12)


# ---------------------------------------------------------------------------------------- failures
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_divergence_truncates_with_sim_unstable_and_a_finite_observation(env_id):
    """A NaN velocity (as a blow-up leaves) makes MuJoCo raise BADQVEL: the step returns
    ``truncated=True``, ``info["sim_unstable"]``, zero reward and the last finite observation, and
    a further step does the same instead of raising; ``reset`` recovers."""
    env = gym.make(env_id)
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape, dtype=np.float32)
    before = env.step(a)[0]
    env.unwrapped.data.qvel[:] = np.nan
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for _ in range(2):
            obs, reward, terminated, truncated, info = env.step(a)
            assert truncated and not terminated and info["sim_unstable"] and reward == 0.0
            assert np.isfinite(_flat(obs)).all() and _obs_bytes(obs) == _obs_bytes(before)
            assert info["mujoco_warnings"]
    obs, info = env.reset(seed=0)
    assert not info["sim_unstable"] and np.isfinite(_flat(obs)).all()
    assert not env.step(a)[3]


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_an_infinite_observation_value_truncates_with_sim_unstable_instead_of_being_clipped(env_id, monkeypatch):
    """A contact force of +inf (its bound is 500 N) after the physics: the step reports the simulation
    unstable and returns the last finite observation, rather than the force clipped to its bound."""
    env = gym.make(env_id)
    u = env.unwrapped
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape, dtype=np.float32)
    before = env.step(a)[0]
    after_physics = u._after_physics

    def infinite_force(reset: bool) -> None:
        after_physics(reset)
        u._forces_n[0] = np.inf

    monkeypatch.setattr(u, "_after_physics", infinite_force)
    obs, reward, terminated, truncated, info = env.step(a)
    assert truncated and not terminated and info["sim_unstable"] and reward == 0.0
    assert _obs_bytes(obs) == _obs_bytes(before)


# ---------------------------------------------------------------------------------------- vector envs
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_sync_vector_env_of_four_copies_steps(env_id):
    envs = gym.vector.SyncVectorEnv([lambda: gym.make(env_id) for _ in range(4)])
    obs, _ = envs.reset(seed=0)
    for _ in range(5):
        obs, reward, *_ = envs.step(envs.action_space.sample())
    assert _flat(obs).shape == (4, *_flat_space(envs.single_observation_space).shape) and reward.shape == (4,)
    assert np.isfinite(_flat(obs)).all()
    envs.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_async_vector_env_of_four_copies_steps(env_id):
    """Four worker processes (forked, so they start in a fraction of a second)."""
    envs = gym.vector.AsyncVectorEnv([lambda: gym.make(env_id) for _ in range(4)], context="fork")
    try:
        obs, _ = envs.reset(seed=0)
        for _ in range(5):
            obs, reward, *_ = envs.step(envs.action_space.sample())
        assert _flat(obs).shape == (4, *_flat_space(envs.single_observation_space).shape)
        assert np.isfinite(_flat(obs)).all()
    finally:
        envs.close()


# ---------------------------------------------------------------------------------------- scripted lifting
def _lift(pressure_pa: float, **kwargs) -> dict:
    env = gym.make("SoftGrip/LiftingBall-v0", radial_spacing_m=0.030, **kwargs)
    return run_episode(env, RampThenLift(env, pressure_pa), seed=0)


def _settled_normal_forces_n(pressure_pa: float, **kwargs) -> tuple[np.ndarray, gym.Env]:
    """Normal force of each finger on the ball resting on the plate, 1 s after a step to ``pressure_pa``."""
    env = gym.make("SoftGrip/LiftingBall-v0", **kwargs)
    env.reset(seed=0)
    for _ in range(50):
        info = env.step(_pressure_action(env, pressure_pa, lift=0.0))[4]
    return info["contact_force_n"], env


def test_default_ball_weighs_at_most_half_what_friction_carries_at_the_fems_20_kpa_grip():
    """The default foam ball's density follows from the FEM: at 20 kPa and RS 30 mm three fingers with the
    FEM's contact force and friction 0.8 carry at least twice its weight (the documented safety factor)."""
    env = gym.make("SoftGrip/LiftingBall-v0")
    u = env.unwrapped
    weight_n = u.gripper.ball_mass_kg * u.gravity_m_s2
    assert u.ball_density_kg_m3 == lifting_ball.DEFAULT_BALL_DENSITY_KG_M3
    carried_n = 3 * u.actuation.friction * _fem_row("ball_rs30", 20e3)["contact_force_n"]
    assert carried_n >= lifting_ball.GRIP_SAFETY_FACTOR * weight_n
    assert u.target_force_n == pytest.approx(2.0 * weight_n / (3 * u.actuation.friction), rel=1e-12)


def test_scripted_policy_fails_to_lift_the_ball_at_5_kpa():
    """At 5 kPa the fingers do not reach the ball (the FEM's first contact at RS 30 mm is at 20 kPa), so the
    ball stays on the plate and success is never reported: the success check can fail."""
    assert _fem_row("ball_rs30", 5e3)["contact_force_n"] == 0.0
    result = _lift(5e3)
    assert not result["success"] and result["max_height_m"] < 0.002
    assert not result["final_info"]["finger_contact"].any()
    assert not result["sim_unstable"]


def test_scripted_policy_lifts_the_default_ball_at_20_kpa_rs_30_mm():
    """The paper's lifting-ball case on the calibrated fingers: at 20 kPa and RS 30 mm the default foam ball
    is lifted (>= 20 mm for 1 s)."""
    result = _lift(20e3)
    assert result["success"] and not result["sim_unstable"]


def test_scripted_policy_lifts_the_default_ball_at_60_kpa_and_it_slips_less_than_5_mm():
    """At the top of the pressure range the grip holds the foam ball: lifted >= 20 mm for 1 s, and the
    mount's 30 mm lift brings its lowest point more than 25 mm up (it slips less than 5 mm)."""
    result = _lift(60e3)
    assert result["success"] and result["max_height_m"] > 0.025
    assert not result["final_info"]["sim_unstable"]


def test_the_papers_steel_ball_is_not_lifted_at_p_max_because_friction_carries_less_than_its_weight():
    """``ball_density_kg_m3=7850``: the paper's 0.514 kg steel ball. At 60 kPa the settled grip's friction
    (friction coefficient x the sum of the measured normal forces) is below half its 5.0 N weight, and
    the scripted lift leaves it on the plate."""
    forces, env = _settled_normal_forces_n(60e3, ball_density_kg_m3=STEEL_DENSITY_KG_M3)
    u = env.unwrapped
    weight_n = u.gripper.ball_mass_kg * u.gravity_m_s2
    assert u.gripper.ball_mass_kg == pytest.approx(0.514, rel=1e-3)
    assert forces.min() > 0.0 and u.actuation.friction * forces.sum() < 0.5 * weight_n
    result = run_episode(env, RampThenLift(env, 60e3), seed=0)
    assert not result["success"] and result["max_height_m"] < 0.002


def _holding_capacity_n(pressure_pa: float) -> float:
    """The largest vertical load (ball weight plus a downward pull) the grip at ``pressure_pa`` carries
    with the ball still counted as lifted (N).

    The scripted policy lifts the default ball; a downward force on the ball then grows at 0.5 N/s
    (quasi-static: 0.01 N per 20 ms step, while the chamber pressure settles in 0.05 s). The load is
    read from the builder's world-frame contact sensors of the three fingers (their vertical force on
    the ball), step by step until the ball's lowest point falls below the success height.
    """
    env = gym.make("SoftGrip/LiftingBall-v0", max_episode_steps=2000)
    u = env.unwrapped
    m, d = u.model, u.data
    adr = [int(m.sensor_adr[m.sensor(names.contact_sensor(i)).id]) for i in range(3)]
    policy = RampThenLift(env, pressure_pa)
    obs, _ = env.reset(seed=0)
    step = 0
    while step < policy.lift_step + 60:  # the 30 mm lift takes 38 steps; 22 more to settle
        obs, *_ = env.step(policy(obs, step))
        step += 1
    pull_n, capacity_n = 0.0, 0.0
    # bounded by the episode: 2000 steps in all, so the pull reaches about 19 N, over ten times the
    # 1.4 N the FEM's 60 kPa grip carries by friction (3 x 0.8 x 0.60 N)
    for _ in range(env.spec.max_episode_steps - step):
        pull_n += 0.5 * u.ctrl_dt_s
        d.xfrc_applied[u.queries.ball_body_id, 2] = -pull_n
        obs, _, terminated, _, info = env.step(policy(obs, step))
        step += 1
        if info["object_height_m"] < lifting_ball.SUCCESS_HEIGHT_M or terminated:
            return capacity_n
        capacity_n = max(capacity_n, float(sum(d.sensordata[a + 3] for a in adr)))
    raise AssertionError(
        f"the ball was still lifted under a {pull_n:.2f} N downward pull at {pressure_pa / 1e3:g} kPa "
        f"after {step} steps: the pull does not reach the ball, or the grip holds more than any load tried"
    )


def _lift_ball_of_weight(pressure_pa: float, weight_n: float) -> bool:
    """Whether the scripted policy lifts a 50 mm ball of ``weight_n`` (N) at ``pressure_pa``."""
    density = weight_n / (_gravity_m_s2() * BALL_VOLUME_M3)
    env = gym.make("SoftGrip/LiftingBall-v0", ball_density_kg_m3=density)
    return run_episode(env, RampThenLift(env, pressure_pa), seed=0, stop_on_success=True)["success"]


def test_scripted_lift_succeeds_where_grip_friction_clearly_carries_the_weight_and_fails_where_the_grip_cannot():
    """Physics rather than numbers, at 20, 40 and 60 kPa. Two loads are measured from contact forces: the
    settled grip's friction (friction coefficient x the sum of the three normal forces, ball on the
    plate) and the holding capacity (the largest vertical contact force the three fingers give the
    lifted ball under a slowly growing downward pull). The capacity is at least the friction: the
    fingertips curl below the ball's equator and carry weight with their normal force too. A ball 15 %
    lighter than the friction is lifted; a ball 15 % heavier than the holding capacity is not."""
    for p in (20e3, 40e3, 60e3):
        forces, env = _settled_normal_forces_n(p)
        friction_n = env.unwrapped.actuation.friction * float(forces.sum())
        capacity_n = _holding_capacity_n(p)
        assert friction_n > 0.0 and capacity_n >= friction_n, (p, friction_n, capacity_n)
        assert _lift_ball_of_weight(p, friction_n / 1.15), (p, friction_n)
        assert not _lift_ball_of_weight(p, 1.15 * capacity_n), (p, capacity_n)


def test_mujoco_model_of_an_env_is_the_builders_scene_plus_the_env_sensors():
    """The env compiles the builder's scene and adds only its sensors: three contact sensors (normal forces)
    and seven of the observation's kinematics (three bends, three tips, the object)."""
    from softgrip_env.envs.base import task_fitted_file
    from softgrip_env.mjcf.actuation import load_actuation_file
    from softgrip_env.mjcf.builder import build_model

    u = gym.make("SoftGrip/LiftingBall-v0").unwrapped
    ref = build_model(
        finger_model="chain", scene="lifting_ball", actuation=load_actuation_file(task_fitted_file("chain"))
    )
    assert (u.model.nbody, u.model.ngeom, u.model.nu) == (ref.nbody, ref.ngeom, ref.nu)
    assert u.model.nsensor == ref.nsensor + 3 + 7
    assert u.model.opt.timestep == ref.opt.timestep
    assert mujoco.mj_name2id(u.model, mujoco.mjtObj.mjOBJ_SENSOR, "finger0_object_normal") >= 0


# ---------------------------------------------------------------------------------------- rod fingers
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_gymnasium_env_checker_passes_for_the_rod_finger_model(env_id):
    """The same checks with the 1D flex rod fingers (2 physics steps of 10 ms per control step)."""
    env = gym.make(env_id, finger_model="rod")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=True)
    assert [str(w.message) for w in caught] == []


def test_scripted_policy_lifts_the_default_ball_with_rod_fingers_at_20_kpa_and_not_at_5_kpa():
    """The rod fingers lift the foam ball at 20 kPa and RS 30 mm (>= 20 mm for 1 s, no divergence) and
    leave it on the plate at 5 kPa, where the FEM's fingers do not reach it."""
    result = _lift(20e3, finger_model="rod")
    assert result["success"] and not result["sim_unstable"]
    result = _lift(5e3, finger_model="rod")
    assert not result["success"] and result["max_height_m"] < 0.002


def test_object_height_of_the_lifting_task_agrees_with_the_queries_for_the_ball():
    """The env's shape-generic lowest-point height equals ``GripperQueries.object_height_above_plate_m``
    for the sphere (to 1e-12 m) while the ball is lifted."""
    env = gym.make("SoftGrip/LiftingBall-v0")
    u = env.unwrapped
    policy = RampThenLift(env, 60e3)
    obs, _ = env.reset(seed=0)
    for k in range(150):
        obs, _, _, _, info = env.step(policy(obs, k))
        assert info["object_height_m"] == pytest.approx(u.queries.object_height_above_plate_m(u.data), abs=1e-12)
    assert info["object_height_m"] > 0.01


def test_a_task_whose_reward_terms_and_default_weights_disagree_is_refused_when_defined():
    """``REWARD_TERMS`` and ``DEFAULT_REWARD_WEIGHTS`` must name the same terms: a class that adds a
    weight without a term (or the reverse) fails as it is defined, naming both sets."""
    from softgrip_env.envs.static_ball import StaticBallEnv

    with pytest.raises(TypeError, match=r"REWARD_TERMS \['grip', 'pressure'\] and DEFAULT_REWARD_WEIGHTS"):

        class _Extra(StaticBallEnv):
            DEFAULT_REWARD_WEIGHTS = {**StaticBallEnv.DEFAULT_REWARD_WEIGHTS, "spin": 1.0}
