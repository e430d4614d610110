"""The shipped trained baselines (docs/baselines, scripts/train_baselines.py) do what their records say.

``baselines.json`` holds, for every shipped policy, its evaluation on the task pages' seeded episodes
(``docs/tasks.md`` prints it). Here each policy is loaded and evaluated again on the tasks as they are
now, so a change to a task's physics, observation or reward that changes what a trained policy
achieves fails until the records are renewed (``scripts/train_baselines.py --evaluate-only``, then
``scripts/task_pages.py``).
"""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import pytest

import softgrip_env  # noqa: F401  (registers the tasks)
from softgrip_env.envs.registration import ENV_IDS
from softgrip_env.experiments.task_pages import EPISODES, episode_return

sb3 = pytest.importorskip("stable_baselines3", reason="needs the rl extra")

BASELINES = Path(__file__).resolve().parents[1] / "docs" / "baselines"
RECORD = json.loads((BASELINES / "baselines.json").read_text())
RUNS = [(env_id, algo, run) for env_id, by_algo in RECORD["runs"].items() for algo, run in by_algo.items()]

RETURN_REL_TOL = 0.02
"""Relative tolerance on each evaluated return, where the return is insensitive. On the machine that wrote
the record the evaluation is deterministic (a rerun gives the same returns to the last bit); on another
CPU, PyTorch may round the policy's float32 arithmetic differently in the last bit, and contact
dynamics can amplify that. The record measures how much: every action perturbed by a relative 1e-6
(``evaluation.sensitivity``). The tolerance is the larger of 2 % and three times that measured spread
(for the chaotic tasks the spread dominates: a check that cannot see changes below the noise it
measured, and says so)."""
SPREAD_FACTOR = 3.0
"""Margin over the measured spread (three perturbation trials are a small sample of it)."""


def test_every_registered_task_has_a_shipped_ppo_baseline_with_its_curve():
    """Each task has a PPO policy, its learning curve (CSV and PNG) and a budget in the record."""
    for env_id in ENV_IDS:
        run = RECORD["runs"][env_id]["ppo"]
        name = run["model_file"].removesuffix(".zip")
        for suffix in (".zip", ".csv", ".png"):
            assert (BASELINES / f"{name}{suffix}").is_file(), f"{name}{suffix} is missing"
        assert run["timesteps"] >= 1 and run["hyperparameters"]


@pytest.mark.parametrize(("env_id", "algo", "run"), RUNS, ids=[f"{e}-{a}" for e, a, _ in RUNS])
def test_shipped_policy_achieves_its_recorded_returns(env_id, algo, run):
    """The shipped policy, evaluated deterministically on the same seeded episodes, reaches the
    recorded returns (within the tolerance above) and a number of successes inside the recorded range."""
    # the policy alone (a HER replay buffer, not saved with it, would need the training env)
    policy_only = {"replay_buffer_class": None, "replay_buffer_kwargs": {}}
    model = {"ppo": sb3.PPO, "sac": sb3.SAC}[algo].load(
        BASELINES / run["model_file"], device="cpu", custom_objects=policy_only
    )
    env = gym.make(env_id)
    try:
        runs = [
            episode_return(env, lambda obs, _step: model.predict(obs, deterministic=True)[0], seed)
            for seed in range(EPISODES)
        ]
    finally:
        env.close()
    recorded = run["evaluation"]
    spread = recorded["sensitivity"]
    assert recorded["seeds"] == list(range(EPISODES))
    lo, hi = spread["successes_range"]
    assert lo <= sum(s for _, s in runs) <= hi, (runs, spread)
    for (got, _), want in zip(runs, recorded["returns"], strict=True):
        tol = max(RETURN_REL_TOL * abs(want), SPREAD_FACTOR * spread["max_abs_return_change"])
        assert abs(got - want) <= tol + 1e-9, (got, want, tol)
