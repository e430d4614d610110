"""The batched vector envs of the tasks with headroom (``softgrip_env/envs/vector_headroom.py``): the same
trajectories as single envs in a ``SyncVectorEnv`` (PickPlace's dict observation, StressAwareGrasp's
stress limits, DisturbedLift's impulses), Gymnasium's autoreset semantics, the batched
``compute_reward``, and refusals of bad input."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import softgrip_env  # noqa: F401  (registers the tasks)
from softgrip_env.envs.lifting_ball import SUCCESS_HEIGHT_M, SUCCESS_HOLD_S
from softgrip_env.envs.pick_place import PickPlaceEnv
from softgrip_env.envs.registration import BATCHED_ENV_IDS, ENV_IDS
from softgrip_env.envs.vector_headroom import (
    DisturbedLiftVectorEnv,
    PickPlaceVectorEnv,
    StressAwareGraspVectorEnv,
)
from softgrip_env.experiments.headroom import BETTER_POLICIES, HEADROOM_IDS, open_loop
from softgrip_env.mjcf import names

N_WORLDS = 3
SHORT_EPISODE_STEPS = 25
"""A short time limit (steps): 80 random steps cross three autoresets per world."""
SHORT_KWARGS = {"SoftGrip/DisturbedLift-v0": {"disturbance_start_range_s": (0.0, 0.2)}}
"""DisturbedLift's disturbance starts 0-0.2 s after reset here, so that impulses fall inside the short
episodes (by default it starts after 2 s, past their end)."""

VECTOR_CLASSES = {
    "SoftGrip/PickPlace-v0": PickPlaceVectorEnv,
    "SoftGrip/StressAwareGrasp-v0": StressAwareGraspVectorEnv,
    "SoftGrip/DisturbedLift-v0": DisturbedLiftVectorEnv,
}


def _pair(env_id: str, episode_steps: int, **kwargs):
    single = gym.vector.SyncVectorEnv(
        [lambda: gym.make(env_id, max_episode_steps=episode_steps, **kwargs) for _ in range(N_WORLDS)]
    )
    batched = gym.make_vec(
        env_id, num_envs=N_WORLDS, vectorization_mode="vector_entry_point", max_episode_steps=episode_steps, **kwargs
    )
    return single, batched


def _assert_identical(expected, got, where: str) -> None:
    """The same keys, dtypes and values, to the last bit (dicts compared key by key)."""
    if isinstance(expected, dict):
        assert isinstance(got, dict), f"{where}: a {type(got).__name__}, expected a dict"
        assert sorted(got) == sorted(expected), f"{where}: keys differ: {sorted(set(got) ^ set(expected))}"
        for key, want in expected.items():
            _assert_identical(want, got[key], f"{where}[{key!r}]")
    elif expected.dtype == object:  # per-episode values Gymnasium stacks as objects (shape names, size tuples)
        assert list(got) == list(expected), where
    else:
        assert got.dtype == expected.dtype, f"{where}: dtype {got.dtype}, expected {expected.dtype}"
        assert np.array_equal(got, expected), f"{where} differs"


def _step_both(single, batched, actions, k: int):
    out_s, out_b = single.step(actions), batched.step(actions)
    for name, want, have in zip(("obs", "reward", "terminated", "truncated", "info"), out_s, out_b, strict=True):
        _assert_identical(want, have, f"step {k}: {name}")
    return out_s


def _random_actions(space: gym.spaces.Box, n: int, seed: int) -> np.ndarray:
    """Uniform random actions, the pressures in the upper half: the fingers close, touch and press."""
    a = np.random.default_rng(seed).uniform(-1.0, 1.0, size=(n, *space.shape)).astype(np.float32)
    a[..., :3] = np.abs(a[..., :3])
    return a


def _world(obs, i: int):
    return {k: v[i] for k, v in obs.items()} if isinstance(obs, dict) else obs[i]


def test_every_registered_task_has_a_batched_env():
    """``gym.make_vec(id, vectorization_mode="vector_entry_point")`` works for every registered id: each
    carries a vector entry point, and the tasks with headroom get their own classes."""
    assert BATCHED_ENV_IDS == ENV_IDS
    for env_id, cls in VECTOR_CLASSES.items():
        assert gym.spec(env_id).vector_entry_point == f"{cls.__module__}:{cls.__name__}"


@pytest.mark.parametrize("env_id", HEADROOM_IDS)
def test_random_actions_follow_single_envs_bit_for_bit_across_autoresets(env_id):
    """World i of the batched env is a single env seeded ``seed + i`` in a SyncVectorEnv: observations
    (PickPlace's dict), rewards, flags and infos agree to the last bit (no tolerance: the batch runs
    ``mj_step`` on the same states, the step logic uses the single env's floating-point order, and each
    world's task draws its objects, goals, limits and impulses from its own RNG as the single env does)
    over 80 random steps of 25-step episodes. World 0 is reset alone at step 10 (``reset_mask``), so its
    episodes end at other steps than the others': autoresets of some worlds while the others step."""
    single, batched = _pair(env_id, SHORT_EPISODE_STEPS, **SHORT_KWARGS.get(env_id, {}))
    obs_s, info_s = single.reset(seed=7)
    obs_b, info_b = batched.reset(seed=7)
    _assert_identical(obs_s, obs_b, "reset: obs")
    _assert_identical(info_s, info_b, "reset: info")
    actions = _random_actions(single.action_space, 80, seed=3)
    ends, force, impulses = 0, 0.0, 0
    partial_autoreset = False
    ended = np.zeros(N_WORLDS, dtype=bool)  # Gymnasium's NEXT_STEP autoreset resets these worlds on the next step
    for k, a in enumerate(actions):
        if k == 10:
            mask = np.array([True, False, False])
            out_s, out_b = single.reset(options={"reset_mask": mask}), batched.reset(options={"reset_mask": mask})
            _assert_identical(out_s[0], out_b[0], "masked reset: obs")
            _assert_identical(out_s[1], out_b[1], "masked reset: info")
            ended[mask] = False  # already reset
        resetting = ended.copy()
        _, reward, terminated, truncated, info = _step_both(single, batched, a, k)
        assert np.all(reward[resetting] == 0.0)  # a reset step, not a step of the episode
        partial_autoreset |= bool(resetting.any() and not resetting.all())
        ended = terminated | truncated
        ends += int((terminated | truncated).sum())
        force = max(force, float(info["contact_force_n"].max()))
        impulses += int(info.get("impulse", np.zeros(1, dtype=bool)).sum())
    assert ends >= 2 * N_WORLDS  # the time limit ended episodes in every world: autoresets ran
    assert partial_autoreset  # some worlds reset while the others stepped
    assert force > 0.05  # N: the fingers pressed on the objects, so contact forces were compared, not zeros
    if env_id == "SoftGrip/DisturbedLift-v0":
        assert impulses > 0  # the impulse schedule ran and was compared
    single.close()
    batched.close()


@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    [
        # the rod fingers, with per-world actuation factors drawn at each reset into each world's model
        ("SoftGrip/StressAwareGrasp-v0", {"finger_model": "rod", "randomize_actuation": True}),
        # one pressure action for all fingers, and one physics substep per control step (the observed
        # state is then the step's starting state)
        (
            "SoftGrip/DisturbedLift-v0",
            {"shared_pressure": True, "ctrl_dt_s": 0.01, **SHORT_KWARGS["SoftGrip/DisturbedLift-v0"]},
        ),
    ],
)
def test_batched_variants_follow_single_envs_bit_for_bit(env_id, kwargs):
    """The same identity (no tolerance, as above) for other fingers and action layouts, over 60 random
    steps of 25-step episodes (two autoresets per world)."""
    single, batched = _pair(env_id, SHORT_EPISODE_STEPS, **kwargs)
    for name, want, have in zip(("obs", "info"), single.reset(seed=3), batched.reset(seed=3), strict=True):
        _assert_identical(want, have, f"reset: {name}")
    ends, force = 0, 0.0
    for k, a in enumerate(_random_actions(single.action_space, 60, seed=4)):
        a[..., :-1] = np.abs(a[..., :-1])  # every pressure action in the upper half (shared_pressure: one)
        _, _, _, truncated, info = _step_both(single, batched, a, k)
        ends += int(truncated.sum())
        force = max(force, float(info["contact_force_n"].max()))
    assert ends == 2 * N_WORLDS  # two time limits per world: autoresets ran
    assert force > 0.05  # N: the fingers pressed on the objects
    single.close()
    batched.close()


EPISODE_STEPS_SCRIPTED = {
    "SoftGrip/PickPlace-v0": 400,
    "SoftGrip/StressAwareGrasp-v0": 300,
    "SoftGrip/DisturbedLift-v0": 300,
}
"""Episode lengths (steps) in which each task's better scripted policy succeeds in some world."""
SCRIPTED_KWARGS = {
    "SoftGrip/DisturbedLift-v0": {"disturbance_start_range_s": (1.5, 2.5), "load_fraction_range": (0.1, 0.3)}
}
"""DisturbedLift's disturbance 1.5-2.5 s after reset (2-4.5 s by default), so that it comes, goes and is
waited out inside 300 steps, on objects light enough (10-30 % of the grip's capacity) for the open-loop
lift to hold them up through it."""


@pytest.mark.parametrize("env_id", HEADROOM_IDS)
def test_scripted_episodes_follow_single_envs_bit_for_bit(env_id):
    """With scripted policies that lift (world 0 the open-loop 60 kPa ramp-then-lift, the others the task's
    better policy of ``experiments.headroom.BETTER_POLICIES``: a lift steered to the goal, a grip held
    under the stress limits, a lift once the impulses are over), the batched env and the single envs
    agree to the last bit over a whole episode and into the next (autoreset), and the run reaches the
    cases each task's own success rule decides, so that they were compared: a success in some world, a
    goal reached (PickPlace), an object up while a stress is over its limit, which restarts the hold
    (StressAwareGrasp), an object held up for 1 s before the disturbance has been over for 1 s, which
    is not yet a success (DisturbedLift)."""
    steps = EPISODE_STEPS_SCRIPTED[env_id]
    kwargs = SCRIPTED_KWARGS.get(env_id, {})
    single, batched = _pair(env_id, steps, **kwargs)
    # world 0 runs the open-loop 60 kPa ramp-then-lift (it breaks the stress limits while lifting, and holds
    # the object up through the impulses), the others the better policy
    policies = [open_loop(single.envs[0])] + [BETTER_POLICIES[env_id](single.envs[i]) for i in range(1, N_WORLDS)]
    obs, info = single.reset(seed=7)
    out_b = batched.reset(seed=7)
    _assert_identical(obs, out_b[0], "reset: obs")
    _assert_identical(info, out_b[1], "reset: info")
    k = np.zeros(N_WORLDS, dtype=np.int64)  # each world's step in its episode
    first_term = "_reward_" + next(iter(batched.unwrapped.reward_weights))
    seen: dict[str, bool] = {
        "success": False,
        "reached": False,
        "over": False,
        "within": False,
        "impulse": False,
        "lifted_over": False,
        "held_early": False,
    }
    for step in range(steps + 10):
        a = np.stack([policies[i](_world(obs, i), int(k[i])) for i in range(N_WORLDS)])
        obs, _, terminated, truncated, info = _step_both(single, batched, a, step)
        stepped = info.get(first_term, np.zeros(N_WORLDS, dtype=bool))  # False in a world reset by this step
        seen["success"] |= bool((info["is_success"] & stepped).any())
        seen["reached"] |= bool((info.get("reward_reached", np.zeros(1)) > 0).any())
        lifted = (info["object_height_m"] >= SUCCESS_HEIGHT_M) & stepped
        if "within_stress_limits" in info:
            over = ~info["within_stress_limits"] & stepped
            seen["over"] |= bool(over.any())
            seen["within"] |= bool((info["within_stress_limits"] & stepped).any())
            seen["lifted_over"] |= bool((lifted & over).any())  # up, but over a limit: the hold restarts
        seen["impulse"] |= bool(info.get("impulse", np.zeros(1, dtype=bool)).any())
        # held up for the hold time, but not yet a success: the disturbance ended less than 1 s ago
        seen["held_early"] |= bool((stepped & (info["hold_time_s"] >= SUCCESS_HOLD_S) & ~info["is_success"]).any())
        k = np.where(terminated | truncated, 0, k + 1)  # the next step resets the world; its policy starts over
        k[~stepped] = 0
    assert seen["success"]
    if env_id == "SoftGrip/PickPlace-v0":
        assert seen["reached"]
    if env_id == "SoftGrip/StressAwareGrasp-v0":
        assert seen["over"] and seen["within"] and seen["lifted_over"]
    if env_id == "SoftGrip/DisturbedLift-v0":
        assert seen["impulse"] and seen["held_early"]
    single.close()
    batched.close()


@pytest.mark.parametrize("env_id", ["SoftGrip/PickPlace-v0", "SoftGrip/StressAwareGrasp-v0"])
def test_a_diverged_world_repeats_its_last_observation_as_the_single_env_does(env_id):
    """A world whose state turns NaN ends its episode with ``truncated``, ``sim_unstable``, zero reward and
    its last finite observation (PickPlace: the whole dict, the achieved goal included), exactly as the
    single env does (bit for bit), and is reset at the next step; the other worlds step on."""
    single, batched = _pair(env_id, 400)
    u = batched.unwrapped
    dof = single.envs[1].unwrapped.model.joint(names.BALL_FREEJOINT).dofadr[0]  # the object's first dof
    single.reset(seed=2)
    batched.reset(seed=2)
    actions = _random_actions(single.action_space, 8, seed=5)
    for k, a in enumerate(actions[:6]):
        before = _step_both(single, batched, a, k)[0]
    single.envs[1].unwrapped.data.qvel[dof] = np.nan  # world 1's object velocity, in both
    u._batch.bind("qvel")[1, dof] = np.nan
    obs, reward, terminated, truncated, info = _step_both(single, batched, actions[6], 6)
    assert truncated[1] and info["sim_unstable"][1] and reward[1] == 0.0 and not terminated[1]
    assert not truncated[[0, 2]].any()
    for name, (now, then) in _parts(obs, before).items():
        assert np.array_equal(now[1], then[1]), name  # the last finite observation
    _, reward, *_ = _step_both(single, batched, actions[7], 7)  # world 1's autoreset
    assert reward[1] == 0.0
    single.close()
    batched.close()


def _parts(*observations) -> dict[str, tuple[np.ndarray, ...]]:
    if isinstance(observations[0], dict):
        return {key: tuple(o[key] for o in observations) for key in observations[0]}
    return {"observation": observations}


@pytest.mark.parametrize("env_id", HEADROOM_IDS)
def test_autoreset_is_next_step_and_draws_a_new_episode(env_id):
    """Gymnasium's NEXT_STEP autoreset: the step after an episode's last ignores the world's action and
    returns its reset observation, reward 0 and both flags False, with the reward keys masked out of
    that world's info; its new episode has new draws (a new object load fraction, and PickPlace's goal,
    StressAwareGrasp's limits, DisturbedLift's impulse height) from the world's RNG."""
    envs = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point", max_episode_steps=3)
    start, first = envs.reset(seed=5)
    a = np.zeros((2, 4), dtype=np.float32)
    for _ in range(3):
        _, reward, terminated, truncated, info = envs.step(a)
    assert truncated.all() and not terminated.any()
    obs, reward, terminated, truncated, info = envs.step(np.ones((2, 4), dtype=np.float32))
    assert np.array_equal(reward, np.zeros(2)) and not terminated.any() and not truncated.any()
    for key in (k for k in info if k.startswith("reward_")):
        assert not info[f"_{key}"].any()  # a reset, not a step
    flat = obs["observation"] if isinstance(obs, dict) else obs
    offsets = np.cumsum([0, *envs.unwrapped.observation_structure.values()])
    parts = dict(zip(envs.unwrapped.observation_structure, zip(offsets[:-1], offsets[1:], strict=True), strict=True))
    lo, hi = parts["chamber_pressure_fraction"]
    assert np.array_equal(flat[:, lo:hi], np.zeros((2, 3)))  # the full-pressure action was ignored
    per_episode = {
        "SoftGrip/PickPlace-v0": "load_fraction",
        "SoftGrip/StressAwareGrasp-v0": "finger_stress_limit_pa",
        "SoftGrip/DisturbedLift-v0": "impulse_height_m",
    }[env_id]
    assert info[f"_{per_episode}"].all()
    assert (info["load_fraction"] != first["load_fraction"]).all()
    assert (info[per_episode] != first[per_episode]).all()
    if env_id == "SoftGrip/PickPlace-v0":  # a new goal in each world
        assert (obs["desired_goal"] != start["desired_goal"]).any(axis=1).all()
    envs.close()


def test_compute_reward_gives_the_steps_rewards_and_takes_replay_batches():
    """PickPlace's batched ``compute_reward`` gives every world's step reward to the last bit from the
    returned goals alone (its ``info`` is not read), and relabels a replay batch of any leading shape
    ((steps, worlds, 3) here) exactly as the single env relabels the same goals as one flat batch; the
    achieved goal itself as the desired goal scores the most a step can (distance 0: reached, no cost)."""
    envs = gym.make_vec("SoftGrip/PickPlace-v0", num_envs=N_WORLDS, vectorization_mode="vector_entry_point")
    u = envs.unwrapped
    assert isinstance(u, PickPlaceVectorEnv)
    envs.reset(seed=1)
    achieved, desired = [], []
    for a in _random_actions(envs.action_space, 20, seed=9):
        obs, reward, *_ = envs.step(a)
        assert np.array_equal(u.compute_reward(obs["achieved_goal"], obs["desired_goal"], None), reward)
        achieved.append(obs["achieved_goal"])
        desired.append(obs["desired_goal"])
    batch_a, batch_d = np.array(achieved), np.array(desired)[::-1]  # (20, worlds, 3), goals of other steps
    single = gym.make("SoftGrip/PickPlace-v0").unwrapped
    assert isinstance(single, PickPlaceEnv)
    relabelled = u.compute_reward(batch_a, batch_d, [{}] * 20)
    assert relabelled.shape == (20, N_WORLDS)
    assert np.array_equal(
        relabelled, single.compute_reward(batch_a.reshape(-1, 3), batch_d.reshape(-1, 3), {}).reshape(20, N_WORLDS)
    )
    best = u.compute_reward(batch_a, batch_a, {})
    assert np.array_equal(best, np.full((20, N_WORLDS), u.reward_weights["reached"]))
    envs.close()
    single.close()


# ---------------------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("env_id", "kwargs", "exc", "match"),
    [
        ("SoftGrip/PickPlace-v0", {"num_envs": 0}, ValueError, r"num_envs=0 is invalid: valid range is integers 1\.\."),
        ("SoftGrip/PickPlace-v0", {"obs_mode": "dict"}, ValueError, r"obs_mode='dict' is invalid for PickPlaceEnv"),
        (
            "SoftGrip/PickPlace-v0",
            {"goal_lift_range_m": (0.01, 0.5)},
            ValueError,
            r"goal_lift_range_m\[1\]=0\.5 is invalid: valid range is \[0\.01, 0\.06\] m",
        ),
        (
            "SoftGrip/StressAwareGrasp-v0",
            {"finger_limit_pressure_range_pa": (35e3, 90e3)},
            ValueError,
            r"finger_limit_pressure_range_pa\[1\]=90000\.0 is invalid: valid range is \[35000, 60000\] Pa",
        ),
        (
            "SoftGrip/StressAwareGrasp-v0",
            {"load_fraction_range": (0.5, 0.2)},
            ValueError,
            r"load_fraction_range\[1\]=0\.2 is invalid: valid range is \[0\.5, 2\]",
        ),
        (
            "SoftGrip/DisturbedLift-v0",
            {"impulse_rate_range_hz": (2.0, 40.0)},
            ValueError,
            r"impulse_rate_range_hz\[1\]=40\.0 is invalid: valid range is \[2, 25\] Hz",
        ),
        ("SoftGrip/DisturbedLift-v0", {"reward_mode": "sparse"}, ValueError, r"reward_mode='sparse' is invalid"),
        ("SoftGrip/DisturbedLift-v0", {"render_mode": "rgb_array"}, ValueError, r"render_mode='rgb_array' is invalid"),
        ("SoftGrip/DisturbedLift-v0", {"bogus_m": 1.0}, TypeError, r"unknown keyword argument\(s\) \['bogus_m'\]"),
    ],
)
def test_bad_arguments_are_refused(env_id, kwargs, exc, match):
    """A bad world count, an observation or reward mode the batched env does not offer, a render mode, an
    unknown argument, or a task range outside its valid range is refused naming the argument, its value
    and the valid range (the task's own checks run on the batched env's arguments)."""
    num_envs = kwargs.pop("num_envs", 2)
    with pytest.raises(exc, match=match):
        gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", **kwargs)


def test_bad_actions_are_refused_on_the_dict_observation_env():
    """On PickPlace's batched env a step before reset, actions of the wrong shape and NaN actions are
    refused, naming the expected shape or the valid range."""
    envs = gym.make_vec("SoftGrip/PickPlace-v0", num_envs=2, vectorization_mode="vector_entry_point")
    with pytest.raises(gym.error.ResetNeeded):
        envs.step(np.zeros((2, 4), dtype=np.float32))
    envs.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions have shape \(3, 4\): expected \(2, 4\)"):
        envs.step(np.zeros((3, 4), dtype=np.float32))
    with pytest.raises(ValueError, match=r"NaN or infinity: valid range is \[-1, 1\]"):
        envs.step(np.full((2, 4), np.nan, dtype=np.float32))
    envs.close()
