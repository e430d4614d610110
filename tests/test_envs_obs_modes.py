"""Observation and reward modes of the tasks (``obs_mode``, ``reward_mode``): each mode shows the same
state as the default flat observation, in its own form, and bad values are refused by name."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import softgrip_env  # noqa: F401  (registers the tasks)

ACTIONS = 12
"""Steps compared per mode: enough for the fingers to close on the ball (the state moves)."""


def _run(env_id: str, seed: int = 3, **kwargs):
    env = gym.make(env_id, **kwargs)
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    out = [obs]
    rewards = []
    for _ in range(ACTIONS):
        obs, reward, *_ = env.step(rng.uniform(-1.0, 1.0, env.action_space.shape).astype(np.float32))
        out.append(obs)
        rewards.append(reward)
    env.close()
    return out, rewards, env


def test_the_dict_mode_carries_the_flat_observation_part_by_part():
    """``obs_mode="dict"``: each step's observation is a Dict with one entry per part of
    ``observation_structure``, whose concatenation equals the default flat observation of the same
    run to the last bit (same seed, same actions)."""
    flat, r_flat, env = _run("SoftGrip/LiftingBall-v0")
    parts, r_dict, _ = _run("SoftGrip/LiftingBall-v0", obs_mode="dict")
    names = list(env.unwrapped.observation_structure)
    for f, d in zip(flat, parts, strict=True):
        assert list(d) == names
        assert np.array_equal(np.concatenate([d[n] for n in names]), f)
    assert r_flat == r_dict


@pytest.mark.rendering
def test_the_pixel_modes_render_the_scene_at_the_observed_instant():
    """``obs_mode="state+pixels"``: the state part equals the default observation to the last bit,
    and the pixels are the scene from the task's camera, uint8 (84, 84, 3), and change as the
    fingers close (a frame that never changes would be a stale buffer)."""
    flat, _, _ = _run("SoftGrip/StaticBall-v0")
    both, _, env = _run("SoftGrip/StaticBall-v0", obs_mode="state+pixels")
    assert env.observation_space["pixels"].shape == (84, 84, 3)
    for f, b in zip(flat, both, strict=True):
        assert np.array_equal(b["state"], f)
        assert b["pixels"].dtype == np.uint8 and b["pixels"].shape == (84, 84, 3)
    assert not np.array_equal(both[0]["pixels"], both[-1]["pixels"])
    assert both[0]["pixels"].std() > 5.0  # a rendered scene, not a blank frame (8-bit levels)


@pytest.mark.rendering
@pytest.mark.parametrize("obs_mode", ["dict", "pixels", "state+pixels"])
def test_each_mode_passes_gymnasiums_env_checker(obs_mode):
    """Gymnasium's ``check_env`` accepts the task in every mode (spaces, dtypes, determinism)."""
    env = gym.make("SoftGrip/StaticBall-v0", obs_mode=obs_mode, pixel_size=32)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def test_the_sparse_reward_is_one_exactly_on_success_steps():
    """``reward_mode="sparse"``: the reward is 1 on the steps where ``info["is_success"]`` holds and 0
    elsewhere, along a scripted run that succeeds (ramp to 60 kPa, then lift), while the dense
    terms are still reported in ``info``."""
    env = gym.make("SoftGrip/LiftingBall-v0", reward_mode="sparse")
    env.reset(seed=0)
    successes, rewards = [], []
    for k in range(300):
        lift = 1.0 if k >= 60 else 0.0  # 1.2 s of closing at full pressure, then lift at full speed
        _, reward, terminated, truncated, info = env.step(np.array([1.0, 1.0, 1.0, lift], dtype=np.float32))
        successes.append(bool(info["is_success"]))
        rewards.append(reward)
        assert "reward_grip" in info
        if terminated or truncated:
            break
    env.close()
    assert any(successes)
    assert rewards == [1.0 if s else 0.0 for s in successes]


@pytest.mark.parametrize(
    ("env_id", "kwargs", "name"),
    [
        ("SoftGrip/StaticBall-v0", {"obs_mode": "image"}, "obs_mode"),
        ("SoftGrip/StaticBall-v0", {"reward_mode": "sparse"}, "reward_mode"),
        ("SoftGrip/LiftingBall-v0", {"reward_mode": "shaped"}, "reward_mode"),
        ("SoftGrip/LiftingBall-v0", {"obs_mode": "pixels", "pixel_size": 8}, "pixel_size"),
        ("SoftGrip/PickPlace-v0", {"obs_mode": "dict"}, "obs_mode"),
    ],
)
def test_bad_modes_are_refused_by_name(env_id, kwargs, name):
    """An unknown mode, a sparse reward on a task without success, a pixel size below 16 and a
    mode on the goal-conditioned task (its observation is already its own Dict) are refused with
    the parameter's name and the valid values."""
    with pytest.raises(ValueError, match=name):
        gym.make(env_id, **kwargs)


def test_the_batched_vector_env_refuses_other_modes_by_name():
    """The batched vector env computes the flat state observation and the dense reward itself, so
    it refuses the other modes (naming the way to get them) rather than ignoring them."""
    for kwargs in ({"obs_mode": "dict"}, {"reward_mode": "sparse"}):
        with pytest.raises(ValueError, match=next(iter(kwargs))):
            gym.make_vec("SoftGrip/LiftingBall-v0", num_envs=2, vectorization_mode="vector_entry_point", **kwargs)


def test_the_human_viewer_without_a_display_is_refused_when_the_env_is_made(monkeypatch):
    """``render_mode="human"`` opens MuJoCo's viewer, which needs a display: without DISPLAY or
    WAYLAND_DISPLAY the env is refused at construction with the reason and the offscreen modes,
    instead of failing at the first render. (Through ``gym.make`` Gymnasium itself turns a
    "human" request that the metadata does not list into its own HumanRendering wrapper over
    "rgb_array", so the class is made directly here.)"""
    from softgrip_env.envs.static_ball import StaticBallEnv

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(ValueError, match="render_mode='human'.*display"):
        StaticBallEnv(render_mode="human")
