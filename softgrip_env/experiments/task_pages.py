"""``docs/tasks.md``: one section per registered task, made from the task itself so it cannot go stale.

Each section holds the task's registration (id, class, time limit, ``reward_threshold``), its spaces as
``gym.make`` builds them, its reward terms and weights, and its class docstring's sections in the
Gymnasium page format (action and observation tables with units, rewards, starting state, episode
end, info, arguments, version history), followed by the returns of two reference policies over
:data:`EPISODES` seeded episodes:

* **random**: actions drawn uniformly from the action box, ``numpy.random.default_rng(seed)``;
* **scripted**: the open-loop 60 kPa ramp-then-lift of the lifting tasks
  (:func:`softgrip_env.experiments.headroom.open_loop`), or a constant full-pressure command where the
  task has no mount (StaticBall).

Where a trained baseline ships (``docs/baselines/baselines.json``, written by
``scripts/train_baselines.py``), its row follows: the deterministic trained policy's returns on the same
seeded episodes, with its algorithm, budget and learning curve. Those rows are read from the file (this
module does not load policies); ``tests/test_baselines.py`` evaluates the shipped policies again and
compares them with it.

``python scripts/task_pages.py`` writes the page; ``tests/test_task_pages.py`` makes it again and
compares, so a change to a task's docstring, spaces, rewards or physics that is not written to the page
fails the tests.
"""

from __future__ import annotations

import inspect
import statistics
from collections.abc import Callable, Mapping
from typing import Any

import gymnasium as gym
import numpy as np

import softgrip_env  # noqa: F401  (registers the tasks)
from softgrip_env.envs.lifting_ball import LiftingBallEnv
from softgrip_env.envs.registration import ENV_IDS
from softgrip_env.experiments.headroom import open_loop

EPISODES = 3
"""Seeded episodes (seeds 0, 1, 2) per reference policy: enough to show the spread of a return, few
enough for the page's test to run in seconds."""

Policy = Callable[[Any, int], np.ndarray]


def _random_policy(env: gym.Env, seed: int) -> Policy:
    rng = np.random.default_rng(seed)
    low, high = env.action_space.low, env.action_space.high  # type: ignore[attr-defined]
    return lambda _obs, _step: rng.uniform(low, high).astype(np.float32)


def _scripted_policy(env: gym.Env, _seed: int) -> Policy:
    if isinstance(env.unwrapped, LiftingBallEnv):
        return open_loop(env)
    full = np.ones(env.action_space.shape or (), dtype=np.float32)
    return lambda _obs, _step: full


def episode_return(env: gym.Env, policy: Policy, seed: int) -> tuple[float, bool]:
    """Return and success of one episode of ``policy`` (``(observation, step) -> action``) on ``env``, reset
    with ``seed``, to its end (termination or the time limit); the protocol of every row of the page."""
    obs, _ = env.reset(seed=seed)
    total, success, step = 0.0, False, 0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs, step))
        total += float(reward)
        success = success or bool(info.get("is_success", False))
        step += 1
        if terminated or truncated:
            return total, success


def reference_returns(env: gym.Env, episodes: int = EPISODES) -> dict[str, dict[str, Any]]:
    """Returns (and successes, where the task defines them) of the random and scripted policies on
    ``env`` (as ``gym.make`` returns it, with its time limit)."""
    out = {}
    for name, make in (("random", _random_policy), ("scripted", _scripted_policy)):
        runs = [episode_return(env, make(env, seed), seed) for seed in range(episodes)]
        out[name] = {"returns": [r for r, _ in runs], "successes": sum(s for _, s in runs)}
    return out


def _summary(env_id: str) -> str:
    """The first line of the task class's docstring (read from its entry point: no env is made)."""
    entry = gym.spec(env_id).entry_point
    cls = gym.envs.registration.load_env_creator(entry) if isinstance(entry, str) else entry
    return (inspect.getdoc(cls) or "").partition("\n")[0].strip()


def _space_text(space: gym.Space) -> str:
    if isinstance(space, gym.spaces.Dict):
        return "Dict(" + ", ".join(f"{k}: {_space_text(v)}" for k, v in space.spaces.items()) + ")"
    if isinstance(space, gym.spaces.Box):
        return f"Box({space.shape}, {space.dtype})"
    return str(space)


def task_section(env_id: str, episodes: int = EPISODES, trained: Mapping[str, Any] | None = None) -> str:
    """The page's section of one task; ``trained``: its runs of ``baselines.json`` by algorithm (or None)."""
    spec = gym.spec(env_id)
    env = gym.make(env_id)
    u: Any = env.unwrapped  # a SoftGripEnv (its ctrl_dt_s, reward_weights, DEFINES_SUCCESS)
    cls = type(u)
    doc = inspect.getdoc(cls) or ""
    title, _, body = doc.partition("\n")
    weights = getattr(u, "reward_weights", {})
    lines = [
        f"## `{env_id}`",
        "",
        title.strip(),
        "",
        "| | |",
        "| --- | --- |",
        f"| class | `{cls.__module__}.{cls.__name__}` |",
        f"| time limit | {spec.max_episode_steps} steps of {u.ctrl_dt_s * 1e3:g} ms |",
        f"| reward_threshold | {spec.reward_threshold if spec.reward_threshold is not None else 'none'} |",
        f"| action space | {_space_text(env.action_space)} |",
        f"| observation space | {_space_text(env.observation_space)} |",
        f"| reward terms (weight) | {', '.join(f'`{k}` ({v:g})' for k, v in weights.items())} |",
        f"| batched vector env | {'yes' if spec.vector_entry_point is not None else 'no'} |",
        "",
    ]
    ref = reference_returns(env, episodes)
    env.close()
    lines += [
        f"Returns over {episodes} seeded episodes (seeds 0-{episodes - 1}), each run to its end:",
        "",
        "| policy | mean return | min | max | successes |",
        "| --- | --- | --- | --- | --- |",
    ]
    for name, r in ref.items():
        rets = r["returns"]
        successes = f"{r['successes']} / {episodes}" if getattr(u, "DEFINES_SUCCESS", False) else "no success rule"
        lines.append(f"| {name} | {statistics.fmean(rets):.2f} | {min(rets):.2f} | {max(rets):.2f} | {successes} |")
    for algo, run in (trained or {}).items():
        rets, n = run["evaluation"]["returns"], len(run["evaluation"]["returns"])
        successes = (
            f"{run['evaluation']['successes']} / {n}" if getattr(u, "DEFINES_SUCCESS", False) else "no success rule"
        )
        curve = run["model_file"].removesuffix(".zip") + ".png"
        name = algo.upper() + ("+HER" if "her_future_goals" in run["hyperparameters"] else "")
        label = f"trained: {name}, {run['timesteps']} steps, seed {run['seed']} ([curve](baselines/{curve}))"
        lines.append(f"| {label} | {statistics.fmean(rets):.2f} | {min(rets):.2f} | {max(rets):.2f} | {successes} |")
    if not trained:
        lines += ["", "No trained baseline ships for this task yet (`scripts/train_baselines.py` trains one)."]
    # the docstring's own sections, one heading level down
    body_lines = [("#" + ln) if ln.startswith("## ") else ln for ln in body.strip("\n").splitlines()]
    lines += ["", *body_lines, ""]
    return "\n".join(lines)


def task_page(episodes: int = EPISODES, baselines: Mapping[str, Any] | None = None) -> str:
    """The whole page: every registered task (:data:`softgrip_env.envs.registration.ENV_IDS`);
    ``baselines``: the contents of ``docs/baselines/baselines.json`` (or None: no trained rows)."""
    runs = (baselines or {}).get("runs", {})
    head = [
        "# Tasks",
        "",
        "Generated by `python scripts/task_pages.py` from the registered tasks (their registration,",
        "spaces, reward weights and class docstrings), from episodes run with two reference policies",
        "(`softgrip_env/experiments/task_pages.py` says which) and from the shipped trained baselines",
        "(`baselines/baselines.json`); `tests/test_task_pages.py` makes it again and compares. Units are",
        "those of the tables (SI).",
        "",
        "| task | summary |",
        "| --- | --- |",
    ]
    for env_id in ENV_IDS:
        head.append(f"| [`{env_id}`](#{_anchor(env_id)}) | {_summary(env_id)} |")
    return "\n".join(head + [""] + [task_section(env_id, episodes, runs.get(env_id)) for env_id in ENV_IDS])


def _anchor(env_id: str) -> str:
    """GitHub's heading anchor of ``## `env_id` ``."""
    return "".join(c for c in env_id.lower() if c.isalnum() or c in "-_ ").replace(" ", "-")
