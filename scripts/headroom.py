"""Measure the headroom of the tasks with headroom: success rates of the open-loop 60 kPa ramp-then-lift
and of each task's better scripted policy over seeded episodes, written as JSON.

Episodes use seeds 0 .. N-1 for both policies, so they meet the same objects, goals, limits and
disturbances; an episode succeeds when ``info["is_success"]`` holds at some step
(``softgrip_env.experiments.headroom``). The JSON gives per task and policy the successes, the rate,
its 95 % Wilson interval, and for the open loop the probability of at most that many successes if
its true rate were 50 %.

    MUJOCO_GL=disable .venv/bin/python scripts/headroom.py --episodes 100 --out outputs/headroom/headroom.json
"""

from __future__ import annotations

import argparse
import os
import sys
import time


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=100, help="seeded episodes per task and policy (count)")
    parser.add_argument("--env-id", action="append", help="a task with headroom (repeatable; default: all three)")
    parser.add_argument("--out", default="outputs/headroom/headroom.json", help="JSON file to write")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes={args.episodes} is invalid: valid range is integers >= 1")
    os.environ.setdefault("MUJOCO_GL", "disable")  # nothing renders; before anything imports mujoco

    from softgrip_env.experiments.headroom import HEADROOM_IDS, OPEN_LOOP_PRESSURE_PA, measure_headroom
    from softgrip_env.io_utils import atomic_write_json, check_writable_file
    from softgrip_env.provenance import provenance
    from softgrip_env.units import KPA

    env_ids = tuple(args.env_id) if args.env_id else HEADROOM_IDS
    unknown = sorted(set(env_ids) - set(HEADROOM_IDS))
    if unknown:
        parser.error(f"--env-id {unknown} is invalid: valid ids are {list(HEADROOM_IDS)}")
    out = check_writable_file(args.out)
    start = time.perf_counter()
    tasks = measure_headroom(env_ids, args.episodes)
    result = {
        "open_loop_pressure_kpa": OPEN_LOOP_PRESSURE_PA / KPA,
        "episodes_per_policy": args.episodes,
        "seeds": f"0..{args.episodes - 1}",
        "tasks": tasks,
        "wall_s": time.perf_counter() - start,
        "provenance": provenance(),
    }
    atomic_write_json(out, result)
    for env_id, row in tasks.items():
        print(
            f"{env_id}: open loop {row['open_loop']['successes']}/{args.episodes}, "
            f"better {row['better']['successes']}/{args.episodes}"
        )
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
