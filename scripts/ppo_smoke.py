"""Smoke run of stable-baselines3 PPO on a SoftGrip task: trains a few hundred steps and checks the policy's actions.

Needs the ``rl`` extra (stable-baselines3 and torch). With ``--render-every K`` the env renders a
frame every K steps while PPO trains (under the caller's ``MUJOCO_GL``, e.g. the README's
``osmesa``), and ``--import-first`` chooses whether torch or softgrip_env (and the first rendered
frame) comes first in the process: both orders must work (``softgrip_env._llvm_preload`` explains the
OSMesa/EGL + triton crash this guards against). Without ``--render-every`` the script sets
``MUJOCO_GL=disable`` unless the caller chose a backend.

    MUJOCO_GL=osmesa .venv/bin/python scripts/ppo_smoke.py --env-id SoftGrip/LiftingBall-v0 --timesteps 256 \
        --render-every 32 --import-first softgrip_env
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env-id", default="SoftGrip/LiftingBall-v0")
    parser.add_argument("--timesteps", type=int, default=256, help="environment steps to train (count)")
    parser.add_argument("--n-steps", type=int, default=128, help="rollout length per update (count)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--render-every", type=int, default=0, help="render a frame every K env steps (0: never)")
    parser.add_argument(
        "--import-first",
        choices=("softgrip_env", "torch"),
        default="softgrip_env",
        help="import softgrip_env (and render a first frame) before torch, or torch before softgrip_env",
    )
    args = parser.parse_args(argv)
    if args.render_every < 0:
        parser.error(f"--render-every={args.render_every} is invalid: valid range is integers >= 0")
    if not args.render_every:
        os.environ.setdefault("MUJOCO_GL", "disable")  # before anything imports mujoco

    if args.import_first == "torch":
        import torch._dynamo  # noqa: F401  (what stable-baselines3 imports when it builds its optimizer)

    import gymnasium as gym
    import numpy as np

    import softgrip_env  # noqa: F401  (registers the tasks)

    env = (
        gym.make(args.env_id, render_mode="rgb_array", width=64, height=64)
        if args.render_every
        else gym.make(args.env_id)
    )
    frames = _FrameCounter(env, args.render_every) if args.render_every else None
    if frames is not None:
        env.reset(seed=args.seed)
        frames.check(env.render())  # a GL context and Mesa's libraries exist before torch loads

    import stable_baselines3 as sb3

    if frames is not None:
        env = frames.wrap(gym)
    start = time.perf_counter()
    model = sb3.PPO(
        "MlpPolicy", env, n_steps=args.n_steps, batch_size=64, n_epochs=1, seed=args.seed, device="cpu", verbose=0
    )
    model.learn(total_timesteps=args.timesteps)
    obs, _ = env.reset(seed=args.seed)
    action, _ = model.predict(obs, deterministic=True)
    ok = bool(env.action_space.contains(np.asarray(action, dtype=np.float32)))
    print(
        json.dumps(
            {
                "env_id": args.env_id,
                "num_timesteps": int(model.num_timesteps),
                "wall_s": round(time.perf_counter() - start, 3),
                "action_in_space": ok,
                "frames_rendered": 0 if frames is None else frames.count,
                "mujoco_gl": os.environ.get("MUJOCO_GL", ""),
                "import_first": args.import_first,
            }
        )
    )
    env.close()
    return 0 if ok and model.num_timesteps >= args.timesteps else 1


class _FrameCounter:
    """Renders every ``every`` steps of the wrapped env and counts the frames, each checked to be a
    non-blank (height, width, 3) uint8 image."""

    def __init__(self, env, every: int) -> None:
        self.env, self.every, self.count = env, every, 0

    def check(self, frame) -> None:
        import numpy as np

        if frame is None or frame.ndim != 3 or frame.dtype != np.uint8 or int(frame.max()) == 0:
            raise RuntimeError(f"render() gave no image: {None if frame is None else (frame.shape, frame.dtype)}")
        self.count += 1

    def wrap(self, gym):
        counter = self

        class Rendering(gym.Wrapper):
            steps = 0

            def step(self, action):
                out = self.env.step(action)
                self.steps += 1
                if self.steps % counter.every == 0:
                    counter.check(self.env.render())
                return out

        return Rendering(self.env)


if __name__ == "__main__":
    sys.exit(main())
