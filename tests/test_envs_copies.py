"""Copies of a task (pickle, deepcopy, cloudpickle) and its get_state / set_state continue exactly like the original."""

from __future__ import annotations

import copy
import pickle

import cloudpickle
import gymnasium as gym
import numpy as np
import pytest

import softgrip_env  # noqa: F401  (registers the tasks)
from softgrip_env.envs.registration import ENV_IDS

COPIERS = {
    "pickle": lambda env: pickle.loads(pickle.dumps(env)),
    "deepcopy": copy.deepcopy,
    "cloudpickle": lambda env: cloudpickle.loads(cloudpickle.dumps(env)),
}


def _actions(env: gym.Env, n: int, seed: int) -> np.ndarray:
    a = np.random.default_rng(seed).uniform(-1.0, 1.0, size=(n, *env.action_space.shape)).astype(np.float32)
    n_p = env.unwrapped.action_structure["chamber_pressure"]
    a[:, :n_p] = np.abs(a[:, :n_p])  # pressures in the upper half: the fingers close, touch and press
    return a


def _run(env: gym.Env, actions: np.ndarray, reset_after: int | None = None) -> list:
    """Each step's (obs, reward, terminated, truncated, info); with ``reset_after`` a seedless reset (which
    draws from the env's RNG) after that many steps."""
    out = []
    for k, a in enumerate(actions):
        if k == reset_after:
            out.append(env.reset())
        out.append(env.step(a))
    return out


def _assert_identical(run_a: list, run_b: list) -> None:
    """Bit-for-bit equal: every array with np.array_equal, every other value with ==."""
    assert len(run_a) == len(run_b)
    for k, (a, b) in enumerate(zip(run_a, run_b, strict=True)):
        for x, y in zip(a, b, strict=True):
            if isinstance(x, dict):
                assert x.keys() == y.keys(), k
                for key in x:
                    same = np.array_equal(x[key], y[key]) if isinstance(x[key], np.ndarray) else x[key] == y[key]
                    assert same, (k, key, x[key], y[key])
            else:
                assert np.array_equal(x, y), (k, x, y)


@pytest.fixture(scope="module", params=ENV_IDS)
def stepped_env(request):
    """Each task after a seeded reset and 8 closing steps (in contact for the ball tasks)."""
    env = gym.make(request.param)
    env.reset(seed=3)
    _run(env, _actions(env, 8, seed=1))
    yield env
    env.close()


@pytest.mark.parametrize("how", list(COPIERS))
def test_a_copied_env_continues_exactly_like_the_original_and_independently(stepped_env, how):
    """The copy, stepped alternately with the original with the same actions (and a seedless reset in
    the middle, which draws from the RNG), gives identical observations, rewards, flags and info to the
    last bit. Alternating steps would expose any buffer the two still shared, and a copy that ignored
    its actions or froze its observation would show as a difference: the observations change."""
    original = copy.deepcopy(stepped_env)  # leave the fixture as it was
    clone = COPIERS[how](original)
    actions = _actions(original, 12, seed=2)
    run_o, run_c = [], []
    for k, a in enumerate(actions):
        if k == 6:
            run_o.append(original.reset())
            run_c.append(clone.reset())
        run_o.append(original.step(a))
        run_c.append(clone.step(a))
    _assert_identical(run_o, run_c)
    obs = np.array([r[0]["observation"] if isinstance(r[0], dict) else r[0] for r in run_c])
    assert np.ptp(obs[:6], axis=0).max() > 0.0  # the copy's observation moves with its actions
    assert clone.unwrapped.data is not original.unwrapped.data


@pytest.mark.rendering
@pytest.mark.parametrize("how", list(COPIERS))
def test_an_env_that_has_rendered_copies_and_both_render_the_same_frame(how):
    """After render() (which makes a GL context, itself not copyable) each copier gives an env that
    continues like the original and renders a frame identical to the original's (same physics, same
    camera, a renderer of its own)."""
    env = gym.make("SoftGrip/LiftingBall-v0", render_mode="rgb_array", width=64, height=48)
    env.reset(seed=0)
    _run(env, _actions(env, 5, seed=4))
    env.render()
    clone = COPIERS[how](env)
    actions = _actions(env, 5, seed=5)
    _assert_identical(_run(env, actions), _run(clone, actions))
    frame, frame_clone = env.render(), clone.render()
    assert frame.shape == (48, 64, 3) and frame.max() > 0
    assert np.array_equal(frame, frame_clone)
    assert clone.unwrapped._renderer is not env.unwrapped._renderer
    env.close()
    clone.close()


def test_get_state_then_set_state_replays_the_continuation_bit_for_bit(stepped_env):
    """After set_state, the env repeats exactly what it did after get_state: 10 steps with a seedless reset
    in the middle (physics, the task's own state and the RNG all restored), in the same env and in a
    fresh one that was reset with another seed first (for Grasp: another object and model edits)."""
    env = stepped_env
    state = env.unwrapped.get_state()
    pickle.loads(pickle.dumps(state))  # a state can be stored
    actions = _actions(env, 10, seed=6)
    first = _run(env, actions, reset_after=5)
    env.unwrapped.set_state(state)
    _assert_identical(first, _run(env, actions, reset_after=5))
    fresh = gym.make(env.spec.id)
    fresh.reset(seed=99)
    fresh.unwrapped.set_state(state)
    _assert_identical(first, _run(fresh, actions, reset_after=5))
    fresh.close()


def test_set_state_refuses_another_tasks_state():
    """A state names its task; giving it to another task is a ValueError naming both."""
    static = gym.make("SoftGrip/StaticBall-v0")
    static.reset(seed=0)
    lifting = gym.make("SoftGrip/LiftingBall-v0").unwrapped
    with pytest.raises(ValueError, match="StaticBallEnv.*LiftingBallEnv"):
        lifting.set_state(static.unwrapped.get_state())
