"""Train stable-baselines3 PPO on SoftGrip tasks and write learning curves (CSV + PNG) and their budget.

Stated hyperparameters (SB3's PPO defaults except where set here): ``n_steps`` 1024, ``batch_size``
64, ``learning_rate`` 3e-4, ``gamma`` 0.99, one env, ``MlpPolicy`` (``MultiInputPolicy`` for a Dict
observation), seed 0 unless given. Every finished training episode is a row of the curve: the
timestep it ended at, its return and, where the task defines one, whether it succeeded. Written
atomically to ``--out`` (default ``docs/baselines``): ``<task>.csv``, ``<task>.png`` and
``baselines.json`` (hyperparameters, budget, seed, wall time, final mean return and success rate of the
last 10 episodes, versions).

    python scripts/train_baselines.py --timesteps 20000 --env-id SoftGrip/LiftingBall-v0

Needs the ``rl`` and ``plot`` extras.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "disable")  # nothing renders here


def _train(env_id: str, timesteps: int, seed: int) -> dict:
    import gymnasium as gym
    from stable_baselines3 import PPO

    import softgrip_env  # noqa: F401  (registers the tasks)

    env = gym.make(env_id)
    rows: list[tuple[int, float, float]] = []
    state = {"ret": 0.0, "t": 0}

    class Recorder(gym.Wrapper):
        def step(self, action):
            obs, reward, terminated, truncated, info = self.env.step(action)
            state["ret"] += float(reward)
            state["t"] += 1
            if terminated or truncated:
                success = float(info["is_success"]) if "is_success" in info else float("nan")
                rows.append((state["t"], state["ret"], success))
                state["ret"] = 0.0
            return obs, reward, terminated, truncated, info

    wrapped = Recorder(env)
    policy = "MultiInputPolicy" if isinstance(env.observation_space, gym.spaces.Dict) else "MlpPolicy"
    hyper = {"n_steps": 1024, "batch_size": 64, "learning_rate": 3e-4, "gamma": 0.99}
    model = PPO(policy, wrapped, seed=seed, verbose=0, device="cpu", **hyper)
    t0 = time.perf_counter()
    model.learn(total_timesteps=timesteps)
    wall = time.perf_counter() - t0
    env.close()
    last = rows[-10:]
    succ = [s for *_, s in last if s == s]
    return {
        "env_id": env_id,
        "policy": policy,
        "hyperparameters": hyper,
        "timesteps": timesteps,
        "seed": seed,
        "wall_s": wall,
        "episodes": len(rows),
        "last10_mean_return": sum(r for _, r, _ in last) / len(last) if last else None,
        "last10_success_rate": sum(succ) / len(succ) if succ else None,
        "rows": rows,
    }


def _write(out: Path, result: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from softgrip_env.io_utils import atomic_save_png, atomic_write_text

    name = result["env_id"].split("/")[-1]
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
    ax.set_title(f"PPO on {result['env_id']} (seed {result['seed']}, {result['timesteps']} steps)")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    atomic_save_png(fig, out / f"{name}.png")
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env-id", action="append", default=None, help="task id (repeatable; default: all)")
    parser.add_argument("--timesteps", type=int, default=20000, help="training budget per task (env steps)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] / "docs" / "baselines")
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
    for env_id in ids:
        result = _train(env_id, args.timesteps, args.seed)
        _write(args.out, result)
        summary = {k: v for k, v in result.items() if k != "rows"}
        index["runs"][env_id] = summary
        print(
            f"{env_id}: {result['episodes']} episodes in {result['wall_s']:.0f} s; last 10: mean return "
            f"{summary['last10_mean_return']}, success rate {summary['last10_success_rate']}"
        )
    index.update({"provenance": provenance(), "machine": machine()})
    atomic_write_json(index_path, index)
    return 0


if __name__ == "__main__":
    sys.exit(main())
