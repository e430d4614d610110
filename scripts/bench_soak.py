"""Soak benchmark: resident memory (RSS) over many env steps and over many ``gym.make`` / ``close`` cycles.

Two runs, each in this process, reporting RSS (``/proc/self/statm``, MB = 1e6 bytes) at regular
points:

* ``steps``: one env made with ``gym.make`` (so with its time limit) stepped ``--steps`` times with
  uniformly random actions, resetting at every episode end; RSS after a warm-up of
  ``--warmup-steps`` and then every ``--sample-every`` steps. The growth is the last sample minus
  the first.
* ``cycles``: ``--cycles`` times ``gym.make`` then a reset, ``--cycle-steps`` random steps, one
  ``render()`` when ``--render`` is given, and ``close``; RSS after every cycle. The growth
  reported is over the last half of the cycles (the first half includes one-off caches and the
  allocator reaching its working set) and over all of them.

The JSON (``--out``) holds the config, the machine, both series and the growths; the issue's target
is under 10 MB for 1e6 steps and for the last 100 of 200 cycles.

    MUJOCO_GL=disable .venv/bin/python scripts/bench_soak.py --steps 1000000 --cycles 200 --out outputs/bench_soak.json
"""

from __future__ import annotations

import argparse
import gc
import os
import sys
import time
from pathlib import Path
from typing import Any

_PAGE = os.sysconf("SC_PAGE_SIZE") if hasattr(os, "sysconf") else 4096


def rss_mb() -> float:
    """Resident set size of this process (MB, 1e6 bytes), from ``/proc/self/statm``."""
    with open("/proc/self/statm", encoding="ascii") as f:
        return int(f.read().split()[1]) * _PAGE / 1e6


def soak_steps(env_id: str, n_steps: int, warmup: int, sample_every: int, seed: int) -> dict[str, Any]:
    """RSS while one env takes ``n_steps`` random steps (resets included)."""
    import gymnasium as gym
    import numpy as np

    env = gym.make(env_id)
    rng = np.random.default_rng(seed)
    block = 4096
    env.action_space.seed(seed)
    env.reset(seed=seed)
    samples: list[tuple[int, float]] = []
    resets = 0
    start = time.perf_counter()
    done = 0
    while done < warmup + n_steps:
        actions = rng.uniform(-1.0, 1.0, size=(block, *env.action_space.shape)).astype(np.float32)
        for a in actions:
            _, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                env.reset()
                resets += 1
            done += 1
            if done >= warmup and (done - warmup) % sample_every == 0:
                samples.append((done - warmup, rss_mb()))
            if done >= warmup + n_steps:
                break
    elapsed = time.perf_counter() - start
    env.close()
    return {
        "env_id": env_id,
        "steps": n_steps,
        "warmup_steps": warmup,
        "resets": resets,
        "steps_per_s": (warmup + n_steps) / elapsed,
        "rss_mb": samples,
        "growth_mb": samples[-1][1] - samples[0][1],
    }


def soak_cycles(env_id: str, n_cycles: int, cycle_steps: int, render: bool, seed: int) -> dict[str, Any]:
    """RSS after each of ``n_cycles`` make / reset / step / (render) / close cycles."""
    import gymnasium as gym
    import numpy as np

    rng = np.random.default_rng(seed)
    series = [(0, rss_mb())]
    start = time.perf_counter()
    for k in range(1, n_cycles + 1):
        kwargs = {"render_mode": "rgb_array", "width": 64, "height": 64} if render else {}
        env = gym.make(env_id, **kwargs)
        env.reset(seed=seed + k)
        for a in rng.uniform(-1.0, 1.0, size=(cycle_steps, *env.action_space.shape)):
            env.step(a.astype(np.float32))
        if render:
            env.render()
        env.close()
        del env
        series.append((k, rss_mb()))
    elapsed = time.perf_counter() - start
    half = n_cycles // 2
    return {
        "env_id": env_id,
        "cycles": n_cycles,
        "steps_per_cycle": cycle_steps,
        "render": render,
        "s_per_cycle": elapsed / n_cycles,
        "rss_mb": series,
        "growth_mb_all": series[-1][1] - series[0][1],
        "growth_mb_last_half": series[-1][1] - series[half][1],
        "gc_objects_after": len(gc.get_objects()),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env-id", default="SoftGrip/LiftingBall-v0")
    parser.add_argument("--cycle-env-id", default=None, help="env id of the make/close cycles (default --env-id)")
    parser.add_argument("--steps", type=int, default=1_000_000, help="env steps of the step soak (count; 0 skips)")
    parser.add_argument("--warmup-steps", type=int, default=20_000, help="steps before the first sample (count)")
    parser.add_argument("--sample-every", type=int, default=20_000, help="steps between RSS samples (count)")
    parser.add_argument("--cycles", type=int, default=200, help="make/close cycles (count; 0 skips)")
    parser.add_argument("--cycle-steps", type=int, default=10, help="random steps in each cycle (count)")
    parser.add_argument("--render", action="store_true", help="render one frame in each cycle (needs MUJOCO_GL)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default="outputs/bench_soak.json", help="JSON file to write")
    args = parser.parse_args(argv)
    for label in ("steps", "warmup_steps", "cycles", "cycle_steps"):
        if getattr(args, label) < 0:
            parser.error(f"--{label.replace('_', '-')}={getattr(args, label)} is invalid: valid range is integers >= 0")
    if args.sample_every < 1 or (args.steps and args.steps % args.sample_every):
        parser.error(f"--sample-every={args.sample_every} is invalid: valid range is integers >= 1 that divide --steps")
    if not args.render:
        os.environ.setdefault("MUJOCO_GL", "disable")

    import softgrip_env  # noqa: F401  (registers the tasks)
    from softgrip_env.io_utils import atomic_write_json
    from softgrip_env.provenance import machine, provenance

    doc: dict[str, Any] = {
        "benchmark": "softgrip_env soak: RSS growth",
        "config": vars(args),
        **provenance(),
        "machine": machine(),
        "rss_mb_at_start": rss_mb(),
    }
    if args.cycles:
        doc["cycles"] = soak_cycles(
            args.cycle_env_id or args.env_id, args.cycles, args.cycle_steps, args.render, args.seed
        )
        c = doc["cycles"]
        print(
            f"cycles: {c['cycles']} x make/close, RSS growth {c['growth_mb_all']:.1f} MB "
            f"(last half {c['growth_mb_last_half']:.1f} MB)"
        )
    if args.steps:
        doc["steps"] = soak_steps(args.env_id, args.steps, args.warmup_steps, args.sample_every, args.seed)
        s = doc["steps"]
        print(f"steps: {s['steps']} at {s['steps_per_s']:.0f} steps/s, RSS growth {s['growth_mb']:.1f} MB")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_json(out, doc)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
