"""The tasks with headroom (PickPlace, StressAwareGrasp, DisturbedLift): what each adds to the grasp task
does what its docstring says, ``compute_reward`` serves hindsight relabelling, and the open-loop 60 kPa
ramp-then-lift fails on most episodes while a better scripted policy succeeds on more.

The generic task tests (checker, determinism, reward sums, copies, state, time consistency, vector envs)
run over these ids too: they are in ``ENV_IDS``.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from scipy import stats

import softgrip_env  # noqa: F401  (registers the tasks)
from softgrip_env.envs import disturbed_lift, lifting_ball, near_limit, pick_place, stress_aware_grasp
from softgrip_env.envs.registration import ENV_IDS
from softgrip_env.envs.scripted import run_episode
from softgrip_env.experiments.headroom import BETTER_POLICIES, HEADROOM_IDS, open_loop

EPISODES = 20
"""Seeded episodes per policy and task for the success rates. If the open loop's true success rate
were 50 %, at most ``MAX_OPEN_LOOP_SUCCESSES`` successes in 20 episodes would have a probability of
5.8 % (binomial), so seeing that few rejects "half or more" at that level; scripts/headroom.py measures
the rates over more episodes."""
MAX_OPEN_LOOP_SUCCESSES = 6


def _sample_actions(env: gym.Env, n: int, seed: int) -> np.ndarray:
    """``n`` actions with the pressures in the upper half (the fingers close and press) and random lifts."""
    a = np.random.default_rng(seed).uniform(-1.0, 1.0, size=(n, *env.action_space.shape)).astype(np.float32)
    a[:, :3] = np.abs(a[:, :3])
    return a


def test_the_tasks_with_headroom_are_registered_and_join_the_generic_task_tests():
    """The three new ids are registered from the task table, so the ENV_IDS-parametrised tests cover them."""
    assert set(HEADROOM_IDS) == {"SoftGrip/PickPlace-v0", "SoftGrip/StressAwareGrasp-v0", "SoftGrip/DisturbedLift-v0"}
    assert set(HEADROOM_IDS) <= set(ENV_IDS) and all(i in gym.registry for i in HEADROOM_IDS)


# ---------------------------------------------------------------------------------------- objects near the grip limit
@pytest.mark.parametrize("env_id", HEADROOM_IDS)
def test_objects_weigh_the_drawn_fraction_of_the_grip_friction_capacity(env_id):
    """At each reset the object's weight is ``load_fraction`` x the measured friction capacity, the
    fraction inside the task's range (to 1e-12 relative: one multiplication and division apart)."""
    env = gym.make(env_id)
    lo, hi = env.unwrapped.load_fraction_range
    for seed in range(3):
        _, info = env.reset(seed=seed)
        assert lo <= info["load_fraction"] <= hi
        assert info["object_weight_n"] == pytest.approx(info["load_fraction"] * info["grip_capacity_n"], rel=1e-12)
        assert info["object_weight_n"] > 0.0 and info["grip_capacity_n"] > 0.0


def test_load_fraction_range_is_validated_with_its_name_and_range():
    with pytest.raises(ValueError, match=r"load_fraction_range\[1\]=0\.2 is invalid: valid range is \[0\.5, 2\]"):
        near_limit.NearLimitGraspEnv(load_fraction_range=(0.5, 0.2))
    with pytest.raises(TypeError, match="load_fraction_range=0.5 must be a"):
        near_limit.NearLimitGraspEnv(load_fraction_range=0.5)


@pytest.mark.parametrize(
    ("env_id", "kwargs", "match"),
    [
        (
            "SoftGrip/PickPlace-v0",
            {"goal_lift_range_m": (0.01, 0.08)},
            r"goal_lift_range_m\[1\]=0\.08 .*\[0\.01, 0\.06\] m",
        ),
        (
            "SoftGrip/StressAwareGrasp-v0",
            {"finger_limit_pressure_range_pa": (30e3, 70e3)},
            r"finger_limit_pressure_range_pa\[1\]=70000\.0 .*\[30000, 60000\] Pa",
        ),
        (
            "SoftGrip/DisturbedLift-v0",
            {"impulse_height_range_m": (-0.001, 0.01)},
            r"impulse_height_range_m\[0\]=-0\.001",
        ),
    ],
)
def test_the_new_tasks_ranges_are_validated_naming_the_argument_value_and_range(env_id, kwargs, match):
    """A range past its physical bound (the slide's 60 mm, p_max, a negative height) is refused by name."""
    with pytest.raises(ValueError, match=match):
        gym.make(env_id, **kwargs)


# ---------------------------------------------------------------------------------------- PickPlace
def test_pick_place_passes_the_checker_with_a_sparse_reward():
    """The dict-observation task with its sparse-reward setting passes ``check_env`` without a warning."""
    env = gym.make("SoftGrip/PickPlace-v0", reward_weights={"distance": 0.0})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=True)
    assert [str(w.message) for w in caught] == []


def test_pick_place_goals_are_the_object_centre_and_a_point_drawn_above_its_start():
    """The achieved goal is the object's centre relative to the mount's start (``object_pos_m`` plus the
    mount height, to 1e-15 m: one addition); the desired goal is the starting centre raised by a height
    inside the goal range, and the goals are those the distance in ``info`` is measured between."""
    env = gym.make("SoftGrip/PickPlace-v0")
    obs, info = env.reset(seed=4)
    u = env.unwrapped
    lift_m = obs["desired_goal"][2] - obs["achieved_goal"][2]
    assert u.goal_lift_range_m[0] <= lift_m <= u.goal_lift_range_m[1]
    np.testing.assert_array_equal(obs["desired_goal"][:2], obs["achieved_goal"][:2])
    for a in _sample_actions(env, 15, seed=0):
        obs, _, _, _, info = env.step(a)
    parts = u.split_observation(obs)
    expected = parts["object_pos_m"] + np.array([0.0, 0.0, parts["mount_height_m"][0]])
    np.testing.assert_allclose(obs["achieved_goal"], expected, rtol=0, atol=1e-15)
    # rel 1e-6 (pytest's default) is ample: the env's square root of a sum against numpy's norm, same values
    assert info["goal_distance_m"] == pytest.approx(np.linalg.norm(obs["achieved_goal"] - obs["desired_goal"]))


def test_pick_place_compute_reward_gives_each_step_reward_exactly_from_the_goals():
    """``compute_reward(achieved, desired, info)`` with the step's own goals is the step's reward (``==``)
    over 30 steps, with the step's info or an empty one (HER passes empty dicts by default)."""
    env = gym.make("SoftGrip/PickPlace-v0")
    env.reset(seed=1)
    u = env.unwrapped
    for a in _sample_actions(env, 30, seed=2):
        obs, reward, _, _, info = env.step(a)
        assert u.compute_reward(obs["achieved_goal"], obs["desired_goal"], info) == reward
        assert u.compute_reward(obs["achieved_goal"], obs["desired_goal"], {}) == reward


def test_pick_place_compute_reward_on_a_batch_equals_it_on_each_transition():
    """HER relabels a batch at once: ``compute_reward`` on (batch, 3) goals (an array of info dicts, as
    stable-baselines3 passes them) gives, element by element and to the last bit, what it gives for
    each transition alone; goals within 5 mm get the ``reached`` reward, the rest do not."""
    env = gym.make("SoftGrip/PickPlace-v0")
    env.reset(seed=0)
    u = env.unwrapped
    achieved, infos = [], []
    for a in _sample_actions(env, 24, seed=3):
        obs, _, _, _, info = env.step(a)
        achieved.append(obs["achieved_goal"])
        infos.append(info)
    achieved = np.array(achieved)
    rng = np.random.default_rng(0)
    desired = achieved[rng.permutation(len(achieved))]  # other steps' achieved goals, as HER's "future"
    desired[:4] = achieved[:4] + [0.0, 0.0, 0.004]  # and some within the tolerance
    batch = u.compute_reward(achieved, desired, np.array(infos, dtype=object))
    single = np.array([u.compute_reward(g, d, i) for g, d, i in zip(achieved, desired, infos, strict=True)])
    assert batch.shape == (len(achieved),)
    np.testing.assert_array_equal(batch, single)
    distance = np.linalg.norm(achieved - desired, axis=-1)
    expected = -distance / pick_place.DISTANCE_SCALE_M + (distance < pick_place.GOAL_TOLERANCE_M)
    np.testing.assert_allclose(batch, expected, rtol=1e-12)  # the documented terms (another summation order)
    assert (distance[:4] < pick_place.GOAL_TOLERANCE_M).all()


HER_CHECK = """
import json
import gymnasium as gym
import numpy as np
from stable_baselines3 import HerReplayBuffer
from stable_baselines3.common.vec_env import DummyVecEnv
import softgrip_env

vec = DummyVecEnv([lambda: gym.make("SoftGrip/PickPlace-v0", max_episode_steps=30)])
buffer = HerReplayBuffer(200, vec.observation_space, vec.action_space, env=vec, n_sampled_goal=4)
vec.seed(0)
obs = vec.reset()
rng = np.random.default_rng(0)
for _ in range(60):
    action = np.abs(rng.uniform(-1, 1, size=(1, 4))).astype(np.float32)
    action[:, 3] = rng.uniform(-0.2, 1.0)
    next_obs, reward, done, infos = vec.step(action)
    stored = {k: v.copy() for k, v in next_obs.items()}
    if done[0]:
        stored = {k: v[None] for k, v in infos[0]["terminal_observation"].items()}
    buffer.add(obs, stored, action, reward, done, infos)
    obs = next_obs
s = buffer.sample(256)
got = s.rewards.numpy().ravel()
goals = s.next_observations["achieved_goal"].numpy(), s.observations["desired_goal"].numpy()
expected = vec.envs[0].unwrapped.compute_reward(*goals, [{}] * 256).astype(np.float32)
print(json.dumps({"n": int(got.size), "max_abs_diff": float(np.abs(got - expected).max()),
                  "n_reached": int((got > 0.5).sum())}))
"""
"""Two 30-step PickPlace episodes into stable-baselines3's HerReplayBuffer ("future" goals), then 256
samples: their rewards (stored step rewards and relabelled ones) against ``compute_reward``."""


def test_pick_place_rewards_sampled_by_stable_baselines3_her_equal_compute_reward():
    """stable-baselines3's ``HerReplayBuffer`` (default: empty info dicts) relabels PickPlace transitions
    through ``compute_reward``; every sampled reward, the stored step rewards included, equals
    ``compute_reward`` of its goals (to float32 rounding, 1e-6: the buffer stores rewards in float32),
    and some relabelled goals count as reached. In a subprocess without a GL backend, as the PPO test
    runs stable-baselines3 (torch's triton and OSMesa's LLVM clash in one process)."""
    proc = subprocess.run(
        [sys.executable, "-c", HER_CHECK],
        capture_output=True,
        text=True,
        timeout=300,
        env=dict(os.environ, MUJOCO_GL="disable"),
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["n"] == 256 and result["max_abs_diff"] <= 1e-6, result
    assert result["n_reached"] > 0, result


# ---------------------------------------------------------------------------------------- StressAwareGrasp
def test_stress_aware_grasp_reports_the_surrogate_stresses_of_each_finger_against_the_drawn_limits():
    """The stresses in ``info`` are the surrogates' at each finger's filtered pressure and net contact
    force (to 1e-12 relative: the same polynomial), the observation's fractions are them over the
    limits, and the limits come from the documented pressure and force ranges."""
    env = gym.make("SoftGrip/StressAwareGrasp-v0")
    u = env.unwrapped
    obs, info = env.reset(seed=2)
    s = u.surrogates
    lo = float(s.evaluate(stress_aware_grasp.FINGER_LIMIT_PRESSURE_RANGE_PA[0], 0.0)["finger_vm_max_pa"])
    hi = float(s.evaluate(stress_aware_grasp.FINGER_LIMIT_PRESSURE_RANGE_PA[1], 0.0)["finger_vm_max_pa"])
    assert lo <= info["finger_stress_limit_pa"] <= hi
    for a in _sample_actions(env, 40, seed=1):
        obs, _, _, _, info = env.step(a)
    force_n = u.queries.net_contact_forces_n(u.data.sensordata)
    assert force_n.max() > 0.0  # the fingers press on the object
    expected = s.evaluate(info["chamber_pressure_pa"], force_n)
    np.testing.assert_allclose(info["finger_stress_max_pa"], expected["finger_vm_max_pa"], rtol=1e-12)
    np.testing.assert_allclose(info["object_stress_max_pa"], expected["ball_stress_max_pa"], rtol=1e-12)
    fractions = u.split_observation(obs)["stress_limit_fraction"]
    # rtol 1e-7 (numpy's default): one division, against the env's same division of the same values
    np.testing.assert_allclose(fractions[:3], info["finger_stress_max_pa"] / info["finger_stress_limit_pa"])
    np.testing.assert_allclose(fractions[3:], info["object_stress_max_pa"] / info["object_stress_limit_pa"])
    assert info["within_stress_limits"] == bool(fractions.max() <= 1.0)


def test_stress_aware_grasp_hold_counts_only_steps_within_the_limits():
    """Full pressure and a full-speed lift raise the object past 20 mm, but full pressure breaks the
    finger limit (drawn at or below the free finger's stress at 60 kPa, and contact adds to it), so the
    hold never starts; the overstress cost is charged on those steps."""
    env = gym.make("SoftGrip/StressAwareGrasp-v0")
    env.reset(seed=0)
    a = np.ones(4, dtype=np.float32)
    highest_m = 0.0
    for _ in range(150):
        _, _, terminated, _, info = env.step(a)
        highest_m = max(highest_m, info["object_height_m"])
        assert info["within_stress_limits"] or (info["hold_time_s"] == 0.0 and info["reward_overstress"] < 0.0)
        if terminated:
            break
    assert highest_m >= lifting_ball.SUCCESS_HEIGHT_M  # lifted: the height alone would have started the hold
    assert not info["within_stress_limits"] and not info["is_success"]


def _first_success(env: gym.Env, policy, seeds: range) -> tuple[int, dict, list[dict]]:
    """The first seed on which ``policy`` succeeds, the info of its first successful step and all infos."""
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        infos = []
        for step in range(env.spec.max_episode_steps):
            obs, _, terminated, truncated, info = env.step(policy(obs, step))
            infos.append(info)
            if info["is_success"]:
                return seed, info, infos
            if terminated or truncated:
                break
    raise AssertionError(f"the policy reported is_success on none of the seeds {list(seeds)}")


def test_pick_place_success_is_a_one_second_stay_within_the_tolerance_of_the_goal():
    """At the first successful step of the goal-steered lift, the last 1 s (50 steps) all lay within
    5 mm of the goal and the step before them did not (the success comes as soon as the stay is long
    enough), and the reached reward was paid on each of those steps."""
    env = gym.make("SoftGrip/PickPlace-v0")
    _, info, infos = _first_success(env, BETTER_POLICIES["SoftGrip/PickPlace-v0"](env), range(5))
    steps = round(lifting_ball.SUCCESS_HOLD_S / env.unwrapped.ctrl_dt_s)
    assert all(i["goal_distance_m"] < pick_place.GOAL_TOLERANCE_M for i in infos[-steps:])
    assert all(i["reward_reached"] == 1.0 for i in infos[-steps:])
    assert infos[-steps - 1]["goal_distance_m"] >= pick_place.GOAL_TOLERANCE_M
    assert info["hold_time_s"] == pytest.approx(lifting_ball.SUCCESS_HOLD_S)  # 50 steps x 0.02 s, float rounding


# ---------------------------------------------------------------------------------------- DisturbedLift
def test_disturbed_lift_impulses_jerk_the_servo_target_only_inside_the_drawn_window():
    """The mount servo's control is the policy's target plus the impulse height on impulse steps, and
    the policy's target otherwise; impulses fall inside [start, end) at the drawn rate (one per
    1/rate, so ceil(1.5 s x rate) of them), and the mount, at the bottom of its slide, is jerked up."""
    env = gym.make("SoftGrip/DisturbedLift-v0")
    _, info = env.reset(seed=5)
    u = env.unwrapped
    a = np.array([1.0, 1.0, 1.0, -1.0], dtype=np.float32)  # grip, mount held at the bottom
    times, jump_m = [], 0.0
    for k in range(int(info["disturbance_end_s"] / u.ctrl_dt_s) + 10):
        _, _, _, _, info = env.step(a)
        ctrl_m = float(u.data.ctrl[u.queries.mount_lift_id])
        if info["impulse"]:
            times.append(k * u.ctrl_dt_s)
            # 1e-15 m: the same float64 addition (inside the slide's range, so no clipping)
            assert ctrl_m == pytest.approx(info["mount_target_m"] + info["impulse_height_m"], abs=1e-15)
        else:
            assert ctrl_m == info["mount_target_m"]
        jump_m = max(jump_m, info["mount_height_m"] - info["mount_target_m"])
    start, end = info["disturbance_start_s"], info["disturbance_end_s"]
    assert len(times) == math.ceil(disturbed_lift.DISTURBANCE_DURATION_S * info["impulse_rate_hz"] - 1e-9)
    assert start - 1e-9 <= min(times) and max(times) < end
    assert jump_m > 1e-3  # the impulses show in the observation: 1 mm is a fifth of the smallest


def test_disturbed_lift_success_comes_a_second_after_the_disturbance_with_the_object_up():
    """Waiting the impulses out and lifting afterwards succeeds no sooner than 1 s after the disturbance
    ends, with the object's lowest point at least 20 mm above the plate through that last second."""
    env = gym.make("SoftGrip/DisturbedLift-v0")
    _, info, infos = _first_success(env, BETTER_POLICIES["SoftGrip/DisturbedLift-v0"](env), range(5))
    dt_s = env.unwrapped.ctrl_dt_s
    assert len(infos) * dt_s >= info["disturbance_end_s"] + lifting_ball.SUCCESS_HOLD_S - 1e-9
    steps = round(lifting_ball.SUCCESS_HOLD_S / dt_s)
    assert min(i["object_height_m"] for i in infos[-steps:]) >= lifting_ball.SUCCESS_HEIGHT_M
    assert any(i["impulse"] for i in infos)  # the disturbance happened in this episode


# ---------------------------------------------------------------------------------------- headroom
@pytest.mark.parametrize("env_id", HEADROOM_IDS)
def test_open_loop_lift_fails_on_most_episodes_and_a_better_policy_succeeds_on_more(env_id):
    """Over 20 seeded episodes the open-loop 60 kPa ramp-then-lift succeeds at most 6 times (if its true
    rate were 50 %, that few would have a probability of 5.8 %), and the task's better scripted policy
    succeeds on more of the same episodes: the task can be solved better than open loop."""
    assert stats.binom.cdf(MAX_OPEN_LOOP_SUCCESSES, EPISODES, 0.5) < 0.06  # the level the docstring states
    env = gym.make(env_id)
    wins = {}
    for name, make in (("open_loop", open_loop), ("better", BETTER_POLICIES[env_id])):
        policy = make(env)
        wins[name] = sum(run_episode(env, policy, seed=s, stop_on_success=True)["success"] for s in range(EPISODES))
    assert wins["open_loop"] <= MAX_OPEN_LOOP_SUCCESSES, wins
    assert wins["better"] > wins["open_loop"], wins
