"""The batched vector envs (``softgrip_env/envs/vector.py``): the same trajectories as single envs in a
``SyncVectorEnv``, Gymnasium's vector API and autoreset semantics, and refusals of bad input."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import softgrip_env  # noqa: F401  (registers the tasks)
from softgrip_env.envs.registration import BATCHED_ENV_IDS
from softgrip_env.envs.vector import GraspVectorEnv, LiftingBallVectorEnv, SoftGripVectorEnv
from softgrip_env.mjcf import names

FLAT_TASK_IDS = ("SoftGrip/StaticBall-v0", "SoftGrip/LiftingBall-v0", "SoftGrip/Grasp-v0")
"""The tasks whose batched envs are in ``vector.py``; those of the tasks with headroom (a dict observation
among them) follow single envs in ``tests/test_envs_vector_headroom.py``."""
N_WORLDS = 3
EPISODE_STEPS = 40
"""A short time limit (steps), so that a run of a few hundred steps crosses several autoresets."""
N_STEPS = 130


def _actions(space: gym.spaces.Box, n: int, seed: int) -> np.ndarray:
    """Uniform random actions, the pressures in the upper half: the fingers close, touch and press."""
    a = np.random.default_rng(seed).uniform(-1.0, 1.0, size=(n, *space.shape)).astype(np.float32)
    a[..., :3] = np.abs(a[..., :3])
    return a


def _pair(env_id: str, n: int = N_WORLDS, **kwargs):
    single = gym.vector.SyncVectorEnv(
        [lambda: gym.make(env_id, max_episode_steps=EPISODE_STEPS, **kwargs) for _ in range(n)]
    )
    batched = gym.make_vec(
        env_id, num_envs=n, vectorization_mode="vector_entry_point", max_episode_steps=EPISODE_STEPS, **kwargs
    )
    return single, batched


def _assert_infos_identical(expected: dict, got: dict, where: str) -> None:
    assert sorted(got) == sorted(expected), f"{where}: info keys differ: {sorted(set(got) ^ set(expected))}"
    for key, want in expected.items():
        have = got[key]
        if isinstance(want, dict):  # a nested info (MuJoCo's warnings by name), stacked the same way
            _assert_infos_identical(want, have, f"{where}: info[{key!r}]")
        elif want.dtype == object:  # per-episode values Gymnasium stacks as objects (shape names, size tuples)
            assert list(have) == list(want), f"{where}: info[{key!r}]"
        else:
            assert have.dtype == want.dtype, f"{where}: info[{key!r}] dtype {have.dtype}, expected {want.dtype}"
            assert np.array_equal(have, want), f"{where}: info[{key!r}] differs"


def _run_both(single, batched, actions, inject=None):
    """Step both with the same actions; compare every output; return the number of episode ends and the
    largest contact force seen (to show that the run was not trivial)."""
    obs_s, info_s = single.reset(seed=7)
    obs_b, info_b = batched.reset(seed=7)
    assert np.array_equal(obs_b, obs_s)
    _assert_infos_identical(info_s, info_b, "reset")
    ends, force = 0, 0.0
    for k, a in enumerate(actions):
        if inject is not None:
            inject(k)
        out_s, out_b = single.step(a), batched.step(a)
        for name, want, have in zip(("obs", "reward", "terminated", "truncated"), out_s[:4], out_b[:4], strict=True):
            assert have.dtype == want.dtype and np.array_equal(have, want), f"step {k}: {name} differs"
        _assert_infos_identical(out_s[4], out_b[4], f"step {k}")
        ends += int((out_s[2] | out_s[3]).sum())
        force = max(force, float(out_s[4]["contact_force_n"].max()))
    return ends, force


@pytest.mark.parametrize("env_id", FLAT_TASK_IDS)
def test_batched_vector_env_follows_single_envs_bit_for_bit_across_autoresets(env_id):
    """World i of the batched env is a single env seeded ``seed + i`` in a SyncVectorEnv: observations,
    rewards, flags and infos agree to the last bit (no tolerance: the batch runs ``mj_step`` on the
    same integration state, and the step logic uses the single env's floating-point order) over 130
    steps with 40-step episodes, so each world crosses three autoresets (Grasp: a new object each)."""
    single, batched = _pair(env_id)
    ends, force = _run_both(single, batched, _actions(single.action_space, N_STEPS, seed=3))
    assert ends == N_WORLDS * (N_STEPS // EPISODE_STEPS)  # the time limit ended every episode: autoresets ran
    assert force > 0.05  # the fingers pressed on the object (N): contact forces were compared, not zeros
    single.close()
    batched.close()


@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    [
        # per-world finger factors, drawn at each reset into each world's own model
        ("SoftGrip/Grasp-v0", {"randomize_stiffness": True, "randomize_actuation": True}),
        # one physics substep per control step: the observed state is the step's starting state
        ("SoftGrip/StaticBall-v0", {"ctrl_dt_s": 0.01}),
    ],
)
def test_batched_variants_follow_single_envs_bit_for_bit(env_id, kwargs):
    """The same identity (no tolerance, as above) for randomised Grasp fingers and for a control period of
    one physics step, over 90 steps (two autoresets per world)."""
    single, batched = _pair(env_id, **kwargs)
    ends, force = _run_both(single, batched, _actions(single.action_space, 90, seed=4))
    assert ends == N_WORLDS * (90 // EPISODE_STEPS)
    assert force > 0.05  # N: the fingers pressed on the object
    single.close()
    batched.close()


def test_grasp_worlds_run_their_own_objects():
    """Each Grasp world draws its own object at reset and steps on its own model: the shapes or sizes of
    the three worlds' first objects differ, and each world's model holds its own object's size."""
    batched = gym.make_vec("SoftGrip/Grasp-v0", num_envs=N_WORLDS, vectorization_mode="vector_entry_point")
    _, info = batched.reset(seed=11)
    sizes = [tuple(s) for s in info["object_size_m"]]
    assert len(set(sizes)) == N_WORLDS
    u = batched.unwrapped
    assert isinstance(u, GraspVectorEnv)
    for world, size in zip(u.worlds, sizes, strict=True):
        assert world.object is not None and world.object.size_m == size
    batched.close()


def test_divergence_stays_in_its_world_and_matches_the_single_env():
    """A world whose state turns NaN (MuJoCo warns and resets it) ends its episode with ``truncated``,
    ``sim_unstable``, zero reward and its last finite observation, exactly as the single env does, and
    is reset at the next step; the other worlds are untouched (all compared bit for bit)."""
    single, batched = _pair("SoftGrip/LiftingBall-v0")
    u = batched.unwrapped
    assert isinstance(u, LiftingBallVectorEnv)
    dof = single.envs[1].unwrapped.model.joint(names.BALL_FREEJOINT).dofadr[0]  # the object's first dof
    actions = _actions(single.action_space, 12, seed=5)
    _run_both(single, batched, actions[:10])
    single.envs[1].unwrapped.data.qvel[dof] = np.nan  # the object's velocity of world 1, in both
    u._batch.bind("qvel")[1, dof] = np.nan
    expected, out = single.step(actions[10]), batched.step(actions[10])
    assert expected[3][1] and expected[4]["sim_unstable"][1] and expected[1][1] == 0.0  # what the single env does
    assert not expected[3][0] and not expected[3][2]
    for want, have in zip(expected[:4], out[:4], strict=True):
        assert have.dtype == want.dtype and np.array_equal(have, want)
    _assert_infos_identical(expected[4], out[4], "diverged step")
    expected, out = single.step(actions[11]), batched.step(actions[11])  # world 1's autoreset
    assert not expected[4]["_reward_grip"][1]  # a reset, not a step, in world 1
    for want, have in zip(expected[:4], out[:4], strict=True):
        assert have.dtype == want.dtype and np.array_equal(have, want)
    _assert_infos_identical(expected[4], out[4], "autoreset step")
    single.close()
    batched.close()


@pytest.mark.parametrize("env_id", ["SoftGrip/LiftingBall-v0", "SoftGrip/Grasp-v0"])
def test_a_lost_object_terminates_its_world_as_in_the_single_env(env_id):
    """An object moved 0.2 m sideways (off the base plate's footprint) terminates that world's episode at
    the next step, as the single env does (compared bit for bit), and the world is reset the step after;
    random actions alone rarely lose the object, so the termination rule is exercised here."""
    single, batched = _pair(env_id)
    u = batched.unwrapped
    assert isinstance(u, LiftingBallVectorEnv)
    q = single.envs[2].unwrapped.model.joint(names.BALL_FREEJOINT).qposadr[0]  # the object's x position
    actions = _actions(single.action_space, 8, seed=6)
    _run_both(single, batched, actions[:5])
    single.envs[2].unwrapped.data.qpos[q] += 0.2
    u._batch.bind("qpos")[2, q] += 0.2
    for k in (5, 6):
        expected, out = single.step(actions[k]), batched.step(actions[k])
        for want, have in zip(expected[:4], out[:4], strict=True):
            assert have.dtype == want.dtype and np.array_equal(have, want)
        _assert_infos_identical(expected[4], out[4], f"step {k}")
        if k == 5:
            assert expected[2][2] and not expected[2][:2].any()  # world 2 alone lost its object
    single.close()
    batched.close()


def test_the_exact_fallback_step_reproduces_the_batch_step():
    """A world whose warning counters rise in a step (where the batch's rollout would stop it) is stepped
    again with ``mj_step`` on its task's own ``MjData`` from the step's starting state; that path gives
    the batch's result bit for bit (the same computation), checked here on Grasp, whose worlds each run
    their own model."""
    envs = gym.make_vec("SoftGrip/Grasp-v0", num_envs=N_WORLDS, vectorization_mode="vector_entry_point")
    u = envs.unwrapped
    assert isinstance(u, GraspVectorEnv)
    b = u._batch
    actions = _actions(envs.action_space, 12, seed=8)
    envs.reset(seed=2)
    for a in actions[:10]:
        envs.step(a)
    start, warnings = b.state.copy(), b.warning.copy()
    envs.step(actions[10])
    ctrl = b.bind("ctrl")
    offset = (ctrl.ctypes.data - b.state.ctypes.data) // ctrl.itemsize
    start[:, offset : offset + ctrl.shape[1]] = ctrl  # the step's starting state with the controls it applied
    batched = {item: value.copy() for item, value in u._cur.items()}
    after = b.state.copy()
    for i in range(N_WORLDS):
        u._step_world_exactly(i, start[i], warnings[i])
    for item, value in batched.items():
        assert np.array_equal(u._cur[item], value), item
    assert np.array_equal(b.state, after)
    envs.close()


def test_results_do_not_depend_on_the_thread_count():
    """MuJoCo's batch API is bit-identical to a serial loop at any thread count: 1 and 2 threads give the
    same observations over 60 steps (exact: the same mj_step on the same states, in another order)."""
    a = _actions(gym.make("SoftGrip/LiftingBall-v0").action_space, 60, seed=2)
    runs = []
    for n_threads in (1, 2):
        envs = gym.make_vec(
            "SoftGrip/LiftingBall-v0", num_envs=4, vectorization_mode="vector_entry_point", n_threads=n_threads
        )
        obs, _ = envs.reset(seed=1)
        trace = [obs]
        for row in np.broadcast_to(a[:, None, :], (60, 4, a.shape[-1])):
            trace.append(envs.step(row)[0])
        runs.append(np.array(trace))
        envs.close()
    assert np.array_equal(runs[0], runs[1])
    assert np.ptp(runs[0][:, :, 3]) > 0.0  # the worlds moved (bend angles changed)


# ---------------------------------------------------------------------------------------- Gymnasium's API
@pytest.mark.parametrize("env_id", BATCHED_ENV_IDS)
def test_vector_api_spaces_metadata_and_determinism(env_id):
    """What Gymnasium asks of a vector env (it has no ``check_env`` for vector envs; these are its
    checks' vector counterparts): batched spaces of the single env's, ``autoreset_mode`` NEXT_STEP in
    the metadata (which Gymnasium's vector observation wrappers check), reset and step outputs of the
    declared shapes and dtypes inside the observation space, the same seed giving the same reset,
    fresh arrays on every call, and make_vec's default mode being this native env (the spec carries it)."""
    single = gym.make(env_id)
    envs = gym.make_vec(env_id, num_envs=2)
    assert isinstance(envs.unwrapped, SoftGripVectorEnv)
    assert envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert envs.single_observation_space == single.observation_space
    assert envs.single_action_space == single.action_space
    assert envs.observation_space == gym.vector.utils.batch_space(single.observation_space, 2)
    assert envs.action_space == gym.vector.utils.batch_space(single.action_space, 2)
    assert envs.spec is not None and envs.spec.id == env_id
    obs, _ = envs.reset(seed=4)
    again, _ = envs.reset(seed=4)
    assert obs in envs.observation_space
    out = envs.step(envs.action_space.sample())
    obs2, reward, terminated, truncated, info = out
    assert obs2 in envs.observation_space
    for name, (part, part_again, part2) in _parts(obs, again, obs2).items():  # a dict observation part by part
        assert np.array_equal(part, part_again), name
        assert part is not part_again and part2 is not part, name
    assert reward.shape == (2,) and reward.dtype == np.float64
    assert terminated.dtype == np.bool_ and truncated.dtype == np.bool_
    assert all(info[f"_{k}"].all() for k in info if not k.startswith("_"))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # Gymnasium's observation wrappers warn without autoreset_mode
        wrapped = gym.wrappers.vector.TransformObservation(envs, _doubled, envs.observation_space)
    for name, (part, part_wrapped) in _parts(obs, wrapped.reset(seed=4)[0]).items():
        assert np.array_equal(part_wrapped, 2.0 * part), name
    single.close()
    envs.close()


def _doubled(observation):
    """Twice the observation (each part of a dict one)."""
    if isinstance(observation, dict):
        return {key: 2.0 * value for key, value in observation.items()}
    return 2.0 * observation


def _parts(*observations) -> dict[str, tuple[np.ndarray, ...]]:
    """The parts of each observation, by name: a flat one is its one part."""
    if isinstance(observations[0], dict):
        return {key: tuple(o[key] for o in observations) for key in observations[0]}
    return {"observation": observations}


def test_episode_statistics_wrapper_sees_the_time_limit():
    """Gymnasium's ``RecordEpisodeStatistics`` vector wrapper, which relies on NEXT_STEP autoreset, reports
    every world's episode as ``max_episode_steps`` long, and the wrapper's return equals the sum of the
    rewards the worlds gave."""
    envs = gym.wrappers.vector.RecordEpisodeStatistics(
        gym.make_vec("SoftGrip/StaticBall-v0", num_envs=2, max_episode_steps=15)
    )
    envs.reset(seed=0)
    total = np.zeros(2)
    for _ in range(15):
        _, reward, _, truncated, info = envs.step(np.full((2, 3), 0.5, dtype=np.float32))
        total += reward
    assert truncated.all()
    assert np.array_equal(info["episode"]["l"], [15, 15])
    assert np.array_equal(info["episode"]["r"], total)  # exact: float64 sums of the same rewards in the same order
    envs.close()


def test_reset_mask_resets_only_the_chosen_worlds():
    """``options["reset_mask"]`` resets the chosen worlds (back to their reset observation) and leaves the
    others where they were."""
    envs = gym.make_vec("SoftGrip/LiftingBall-v0", num_envs=2, vectorization_mode="vector_entry_point")
    start, _ = envs.reset(seed=3)
    for _ in range(10):
        moved, *_ = envs.step(np.tile(np.array([1.0, 1.0, 1.0, 0.0], dtype=np.float32), (2, 1)))
    obs, _ = envs.reset(seed=3, options={"reset_mask": np.array([True, False])})
    assert np.array_equal(obs[0], start[0])
    assert np.array_equal(obs[1], moved[1]) and not np.array_equal(moved[1], start[1])
    envs.close()


# ---------------------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        ({"num_envs": 0}, ValueError, r"num_envs=0 is invalid: valid range is integers 1\.\.65536"),
        ({"num_envs": 2, "n_threads": 0}, ValueError, r"n_threads=0 is invalid: valid range is integers 1\.\.1024"),
        ({"num_envs": 2, "n_threads": -1}, ValueError, r"n_threads=-1 is invalid"),
        ({"num_envs": True}, TypeError, r"num_envs=True must be an integer"),
        ({"num_envs": 2, "n_threads": 1.5}, TypeError, r"n_threads=1\.5 must be an integer"),
        ({"num_envs": 2, "render_mode": "rgb_array"}, ValueError, r"render_mode='rgb_array' is invalid"),
    ],
)
def test_bad_construction_arguments_are_refused(kwargs, exc, match):
    """A world count or thread count below 1 (or not an integer), or a render mode, is refused naming the
    argument, its value and the valid range."""
    with pytest.raises(exc, match=match):
        LiftingBallVectorEnv(**kwargs)


def test_bad_task_arguments_and_actions_are_refused():
    """StaticBall's per-world surface measure is refused; a task argument goes through the single task's
    own checks; actions of the wrong shape or with NaN are refused, as is a step before reset."""
    with pytest.raises(ValueError, match=r"deformation_info=True is invalid for the batched vector env"):
        gym.make_vec("SoftGrip/StaticBall-v0", num_envs=2, deformation_info=True)
    with pytest.raises(ValueError, match=r"lift_speed_m_s=-1"):
        gym.make_vec("SoftGrip/LiftingBall-v0", num_envs=2, lift_speed_m_s=-1.0)
    envs = gym.make_vec("SoftGrip/LiftingBall-v0", num_envs=2)
    with pytest.raises(gym.error.ResetNeeded):
        envs.step(np.zeros((2, 4), dtype=np.float32))
    envs.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions have shape \(2, 3\): expected \(2, 4\)"):
        envs.step(np.zeros((2, 3), dtype=np.float32))
    with pytest.raises(ValueError, match=r"NaN or infinity"):
        envs.step(np.full((2, 4), np.nan, dtype=np.float32))
    envs.close()


# ---------------------------------------------------------------------------------------- reward threshold
def test_reward_threshold_is_the_largest_return_without_success():
    """The lifting tasks' ``reward_threshold`` is the most an episode can return without ever succeeding:
    the ``held`` term is then 0 and grip and lift add at most their weights per step (each term is in
    [0, 1], the pressure term a cost), over the registered time limit. StaticBall defines no success
    and has no threshold."""
    from softgrip_env.envs.lifting_ball import DEFAULT_REWARD_WEIGHTS

    assert gym.spec("SoftGrip/StaticBall-v0").reward_threshold is None
    for env_id in ("SoftGrip/LiftingBall-v0", "SoftGrip/Grasp-v0"):
        spec = gym.spec(env_id)
        single = gym.make(env_id)
        assert single.unwrapped.reward_weights == dict(DEFAULT_REWARD_WEIGHTS)  # Grasp keeps LiftingBall's terms
        bound = spec.max_episode_steps * (DEFAULT_REWARD_WEIGHTS["grip"] + DEFAULT_REWARD_WEIGHTS["lift"])
        assert spec.reward_threshold == bound
        single.close()


def test_scripted_lift_beats_the_threshold_in_every_world():
    """The scripted ramp-then-lift at 60 kPa, run in two batched LiftingBall worlds over the registered
    400 steps, succeeds in both and returns more than ``reward_threshold`` (so the threshold is
    reachable, by a policy that does hold the ball)."""
    from softgrip_env.envs.scripted import RampThenLift

    env_id = "SoftGrip/LiftingBall-v0"
    envs = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point")
    single = gym.make(env_id)
    policy = RampThenLift(single, 60e3)
    obs, _ = envs.reset(seed=0)
    returns, succeeded = np.zeros(2), np.zeros(2, dtype=bool)
    for k in range(gym.spec(env_id).max_episode_steps):
        obs, reward, terminated, truncated, info = envs.step(np.stack([policy(o, k) for o in obs]))
        returns += reward
        succeeded |= info["is_success"]
        assert not terminated.any()
    assert truncated.all() and succeeded.all()
    assert (returns > gym.spec(env_id).reward_threshold).all()
    envs.close()
    single.close()
