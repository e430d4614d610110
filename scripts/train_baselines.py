"""Train stable-baselines3 baselines on SoftGrip tasks; write learning curves (CSV + PNG), the trained
policies and their evaluated returns.

Algorithms (``--algo``, SB3's defaults except where set here), one env, seed 0 unless given:

* ``ppo``: PPO, ``n_steps`` 1024, ``batch_size`` 64, ``learning_rate`` 3e-4, ``gamma`` 0.99,
  ``MlpPolicy`` (``MultiInputPolicy`` for a Dict observation);
* ``sac``: SAC, ``learning_starts`` 1000, ``batch_size`` 256, ``learning_rate`` 3e-4, ``gamma`` 0.99,
  ``MlpPolicy``; on a goal-conditioned task (Dict observation with ``desired_goal``) the replay buffer is
  SB3's ``HerReplayBuffer`` (4 future goals per transition), which relabels goals with the task's
  ``compute_reward``.

Every finished training episode is a row of the curve: the timestep it ended at, its return and, where
the task defines one, whether it succeeded. After training, the deterministic policy is evaluated on the
task pages' protocol (:func:`softgrip_env.experiments.task_pages.episode_return`: seeds 0, 1, 2, each
episode run to its end) and its returns are stored beside the budget; ``docs/tasks.md`` shows them, and
``tests/test_baselines.py`` evaluates the shipped policies again and compares. Written atomically to
``--out`` (default ``docs/baselines``): ``<task>-<algo>.csv``, ``<task>-<algo>.png``, the policy
``<task>-<algo>.zip`` and ``baselines.json`` (per task and algorithm: hyperparameters, budget, seed,
wall time, the mean return and success rate of the last 10 training episodes, the evaluation; versions).

    python scripts/train_baselines.py --timesteps 20000 --env-id SoftGrip/LiftingBall-v0
    python scripts/train_baselines.py --evaluate-only   # re-evaluate the shipped policies (after a physics change)

Needs the ``rl`` and ``plot`` extras.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("MUJOCO_GL", "disable")  # nothing renders here

ALGOS = ("ppo", "sac")
HYPERPARAMETERS: dict[str, dict[str, Any]] = {
    "ppo": {"n_steps": 1024, "batch_size": 64, "learning_rate": 3e-4, "gamma": 0.99},
    "sac": {"learning_starts": 1000, "batch_size": 256, "learning_rate": 3e-4, "gamma": 0.99},
}
HER_GOALS = 4
"""Future goals relabelled per transition by the HER replay buffer (SB3's default)."""


def _algo_class(algo: str):
    from stable_baselines3 import PPO, SAC

    return {"ppo": PPO, "sac": SAC}[algo]


def _policy_name(env) -> str:
    import gymnasium as gym

    return "MultiInputPolicy" if isinstance(env.observation_space, gym.spaces.Dict) else "MlpPolicy"


def _is_goal_task(env) -> bool:
    import gymnasium as gym

    space = env.observation_space
    return isinstance(space, gym.spaces.Dict) and "desired_goal" in space.spaces


ACTION_NOISE_REL = 1e-6
"""Relative size of the action perturbation of the sensitivity check (far above float32 rounding)."""
NOISE_TRIALS = 3
"""Perturbed evaluations per policy (noise seeds 0, 1, 2)."""


def evaluate(model: Any, env_id: str) -> dict[str, Any]:
    """Returns and successes of ``model``'s deterministic policy on the task pages' seeded episodes, and
    how far they move when every action is perturbed by a relative ``ACTION_NOISE_REL`` (Gaussian;
    ``NOISE_TRIALS`` noise seeds): the spread that a last-bit difference of the policy's arithmetic on
    another CPU may cause, which ``tests/test_baselines.py`` allows."""
    import gymnasium as gym
    import numpy as np

    import softgrip_env  # noqa: F401  (registers the tasks)
    from softgrip_env.experiments.task_pages import EPISODES, episode_return

    def act(obs, _step):
        return model.predict(obs, deterministic=True)[0]

    env = gym.make(env_id)
    try:
        runs = [episode_return(env, act, seed) for seed in range(EPISODES)]
        changes, successes = [0.0], [sum(s for _, s in runs)]
        for trial in range(NOISE_TRIALS):
            rng = np.random.default_rng(trial)

            def noisy(obs, step, rng=rng):
                a = act(obs, step)
                return (a * (1.0 + ACTION_NOISE_REL * rng.standard_normal(a.shape))).astype(a.dtype)

            perturbed = [episode_return(env, noisy, seed) for seed in range(EPISODES)]
            changes += [abs(p - r) for (p, _), (r, _) in zip(perturbed, runs, strict=True)]
            successes.append(sum(s for _, s in perturbed))
    finally:
        env.close()
    return {
        "seeds": list(range(EPISODES)),
        "returns": [r for r, _ in runs],
        "successes": sum(s for _, s in runs),
        "sensitivity": {
            "action_noise_rel": ACTION_NOISE_REL,
            "trials": NOISE_TRIALS,
            "max_abs_return_change": max(changes),
            "successes_range": [min(successes), max(successes)],
        },
    }


def _train(env_id: str, algo: str, timesteps: int, seed: int, out: Path) -> dict:
    import gymnasium as gym

    import softgrip_env  # noqa: F401  (registers the tasks)

    env = gym.make(env_id)
    rows: list[tuple[int, float, float]] = []
    state = {"ret": 0.0, "t": 0}

    class Recorder(gym.Wrapper):
        def step(self, action):
            obs, reward, terminated, truncated, info = self.env.step(action)
            state["ret"] += float(reward)
            state["t"] += 1
            if state["t"] % max(1, timesteps // 10) == 0:  # progress, every tenth of the budget
                last = rows[-1][1] if rows else float("nan")
                print(
                    f"  {env_id} {algo}: {state['t']}/{timesteps} steps, {len(rows)} episodes, last return {last:.1f}",
                    file=sys.stderr,
                    flush=True,
                )
            if terminated or truncated:
                success = float(info["is_success"]) if "is_success" in info else float("nan")
                rows.append((state["t"], state["ret"], success))
                state["ret"] = 0.0
            return obs, reward, terminated, truncated, info

    wrapped = Recorder(env)
    policy = _policy_name(env)
    hyper = dict(HYPERPARAMETERS[algo])
    extra: dict[str, Any] = {}
    if algo == "sac" and _is_goal_task(env):
        from stable_baselines3 import HerReplayBuffer

        extra = {"replay_buffer_class": HerReplayBuffer, "replay_buffer_kwargs": {"n_sampled_goal": HER_GOALS}}
        hyper["her_future_goals"] = HER_GOALS
    model = _algo_class(algo)(policy, wrapped, seed=seed, verbose=0, device="cpu", **HYPERPARAMETERS[algo], **extra)
    t0 = time.perf_counter()
    model.learn(total_timesteps=timesteps)
    wall = time.perf_counter() - t0
    env.close()
    name = f"{env_id.split('/')[-1]}-{algo}"
    with tempfile.TemporaryDirectory(dir=out) as tmp:  # the policy, written whole or not at all
        path = Path(tmp) / f"{name}.zip"
        model.save(path, exclude=["replay_buffer"])
        path.replace(out / f"{name}.zip")
    last = rows[-10:]
    succ = [s for *_, s in last if s == s]
    return {
        "env_id": env_id,
        "algo": algo,
        "policy": policy,
        "hyperparameters": hyper,
        "timesteps": timesteps,
        "seed": seed,
        "wall_s": wall,
        "episodes": len(rows),
        "last10_mean_return": sum(r for _, r, _ in last) / len(last) if last else None,
        "last10_success_rate": sum(succ) / len(succ) if succ else None,
        "model_file": f"{name}.zip",
        "evaluation": evaluate(model, env_id),
        "rows": rows,
    }


LOAD_POLICY_ONLY = {"replay_buffer_class": None, "replay_buffer_kwargs": {}}
"""``custom_objects`` for SB3's ``load`` that load the policy alone: a HER replay buffer (not saved with
the policy) would need the training env to be rebuilt."""


def load_policy(out: Path, run: dict[str, Any]) -> Any:
    """The shipped policy of a ``baselines.json`` run (SB3's ``load``, on the CPU)."""
    return _algo_class(run["algo"]).load(out / run["model_file"], device="cpu", custom_objects=LOAD_POLICY_ONLY)


def _write(out: Path, result: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from softgrip_env.io_utils import atomic_save_png, atomic_write_text

    name = f"{result['env_id'].split('/')[-1]}-{result['algo']}"
    buf = io.StringIO()
    buf.write("timestep,episode_return,success\n")
    for t, r, s in result["rows"]:
        buf.write(f"{t},{r:.6g},{'' if s != s else int(s)}\n")
    atomic_write_text(out / f"{name}.csv", buf.getvalue())
    fig, ax = plt.subplots(figsize=(6, 3.6))
    ts = [t for t, _, _ in result["rows"]]
    ax.plot(ts, [r for _, r, _ in result["rows"]], ".", ms=3, alpha=0.6, label="episode return")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("episode return")
    ax.set_title(f"{result['algo'].upper()} on {result['env_id']} (seed {result['seed']}, {result['timesteps']} steps)")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    atomic_save_png(fig, out / f"{name}.png")
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env-id", action="append", default=None, help="task id (repeatable; default: all)")
    parser.add_argument("--algo", choices=ALGOS, default="ppo", help="algorithm")
    parser.add_argument("--timesteps", type=int, default=20000, help="training budget per task (env steps)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] / "docs" / "baselines")
    parser.add_argument(
        "--evaluate-only",
        action="store_true",
        help="evaluate the shipped policies of baselines.json again (no training) and rewrite their returns",
    )
    args = parser.parse_args(argv)
    if args.timesteps < 1:
        parser.error(f"--timesteps={args.timesteps} is invalid: valid range is integers >= 1")
    from softgrip_env.envs.registration import ENV_IDS
    from softgrip_env.io_utils import atomic_write_json
    from softgrip_env.provenance import machine, provenance

    ids = args.env_id or list(ENV_IDS)
    unknown = [i for i in ids if i not in ENV_IDS]
    if unknown:
        parser.error(f"--env-id={unknown[0]!r} is invalid: valid values are {list(ENV_IDS)}")
    args.out.mkdir(parents=True, exist_ok=True)
    index_path = args.out / "baselines.json"
    index = json.loads(index_path.read_text()) if index_path.exists() else {"runs": {}}
    if args.evaluate_only:
        for env_id, by_algo in index["runs"].items():
            if env_id not in ids:
                continue
            for algo, run in by_algo.items():
                run["evaluation"] = evaluate(load_policy(args.out, run), env_id)
                print(f"{env_id} {algo}: evaluation returns {run['evaluation']['returns']}")
        index["evaluation_provenance"] = provenance()
    else:
        for env_id in ids:
            result = _train(env_id, args.algo, args.timesteps, args.seed, args.out)
            _write(args.out, result)
            summary = {k: v for k, v in result.items() if k != "rows"}
            index["runs"].setdefault(env_id, {})[args.algo] = summary
            print(
                f"{env_id} {args.algo}: {result['episodes']} episodes in {result['wall_s']:.0f} s; last 10: mean "
                f"return {summary['last10_mean_return']}, success rate {summary['last10_success_rate']}; "
                f"evaluation returns {summary['evaluation']['returns']}"
            )
        index.update({"provenance": provenance(), "machine": machine()})
    index["runs"] = {k: index["runs"][k] for k in ENV_IDS if k in index["runs"]}  # the registry's order
    atomic_write_json(index_path, index)
    return 0


if __name__ == "__main__":
    sys.exit(main())
