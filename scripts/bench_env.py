"""Benchmark the SoftGrip tasks: the env's own share of a step beside the raw physics, and steps per second.

For each task the bare env (``gym.make(...).unwrapped``) is stepped with a fixed sequence of
uniformly random actions in blocks of ``--block`` steps, and each block is replayed at once as raw
physics: a copy of ``MjData`` taken at the block's start, the same controls (the pressures, and the
mount's integrated speed command; computed before the timing starts) copied into it row by row, and
``mujoco.mj_step`` over the same substeps, the same model (it ends in the env's state to the last
bit, which the JSON counts per block). The two timings of a block run back to back on the same
states, so a change of the machine's load hits both; the env's own share of a block is ``1 - physics / env``,
and the JSON reports its median over the blocks (with the quartiles), the median times per step
(wall clock, ``time.perf_counter``) and steps per second. Episodes end outside the timed blocks
(a reset between blocks; a block stops early when an episode ends in it). The same is done for the
env made with ``gym.make`` (Gymnasium's wrappers included), reported beside it.

With ``--vector``, ``SyncVectorEnv`` and ``AsyncVectorEnv`` (forked workers) of ``--workers``
copies are timed too (all copies' steps counted).

The batched vector envs (``gym.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point",
n_threads=T)``, ``softgrip_env/envs/vector.py``) are timed beside the raw physics of the same N
worlds, for every N of ``--batched-n`` (1, 8, 64) and T of ``--batched-threads`` (1, 2) (``--no-batched``
skips them), for every id of ``BATCHED_ENV_IDS`` (every registered task; ``--batched-ids`` picks some).
Every control step is timed twice, back to back, so that the machine's load hits both
alike: the env's ``step`` call, and then its raw physics: a second ``mujoco.batch.Batch`` of the same
model(s) and thread count, given (outside the timings) the env batch's state rows and warning counters
of the step's start and the controls the env wrote, steps ``n_substeps`` (one ``Batch.step`` call, no
bound outputs, no env work); it must end in the env's state to the last bit (counted per step). The
ratio raw / env is taken over blocks of ``--batched-block`` steps (median and quartiles). A step that
resets worlds cannot be replayed (the reset is env work) and is left out of the ratio; the steps per
second over the whole run, resets included, are reported beside it.

    MUJOCO_GL=disable .venv/bin/python scripts/bench_env.py --out outputs/bench_env.json
"""

from __future__ import annotations

import argparse
import copy
import os
import statistics
import sys
import time
from pathlib import Path
from typing import Any

CASES: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("StaticBall-v0", "SoftGrip/StaticBall-v0", {}),
    ("StaticBall-v0 no stress_info", "SoftGrip/StaticBall-v0", {"stress_info": False}),
    ("LiftingBall-v0", "SoftGrip/LiftingBall-v0", {}),
    ("Grasp-v0", "SoftGrip/Grasp-v0", {}),
)
"""(label, env id, gym.make kwargs) of each benchmarked configuration (default 50 Hz control, chain fingers)."""

VECTOR_LABELS = ("StaticBall-v0", "LiftingBall-v0", "Grasp-v0")
"""Configurations also run vectorised (``--vector``)."""

TARGET_OWN_SHARE = 0.35
"""The env's own work should stay below this share of a step (issue 14)."""
TARGET_BATCHED_SHARE = 0.8
"""The batched vector env should reach this fraction of the raw batch physics' throughput at N = 64 on one
thread (issue 14)."""


def _actions(shape: tuple[int, ...], n: int, seed: int):
    import numpy as np

    return np.random.default_rng(seed).uniform(-1.0, 1.0, size=(n, *shape)).astype(np.float32)


def _blocks(env, actions, block: int, seed: int) -> dict[str, list[float]]:
    """Time ``env.step`` and the raw physics replay of each block of ``block`` actions (s per step)."""
    import mujoco
    import numpy as np

    from softgrip_env.mjcf.builder import MOUNT_LIFT_RANGE_M

    u = env.unwrapped
    n_p = u.action_structure["chamber_pressure"]
    ids, lift_id = u.queries.pressure_actuator_ids, u.queries.mount_lift_id
    lo, hi = (float(v) for v in u.model.actuator_ctrlrange[lift_id]) if lift_id >= 0 else MOUNT_LIFT_RANGE_M
    lift_step_m = u.lift_speed_m_s * u.ctrl_dt_s if lift_id >= 0 else 0.0  # as the env rounds it
    out: dict[str, list[float]] = {"env_s": [], "physics_s": [], "own_share": [], "replay_identical": []}
    env.reset(seed=seed)
    for b in range(0, len(actions), block):
        chunk = actions[b : b + block]
        data, target = copy.copy(u.data), u._mount_target_m
        n = 0
        start = time.perf_counter()
        for a in chunk:
            _, _, terminated, truncated, _ = env.step(a)
            n += 1
            if terminated or truncated:
                break
        t_env = time.perf_counter() - start
        controls = np.repeat(data.ctrl[None, :], n, axis=0)  # the same controls, computed outside the timing
        for k, a in enumerate(chunk[:n].astype(np.float64)):  # the env computes its commands in float64
            controls[k, ids] = (a[:n_p] + 1.0) * (0.5 * u.max_pressure_pa)
            if lift_id >= 0:  # the mount's speed command, integrated as the env does
                target = min(max(target + float(a[n_p]) * lift_step_m, lo), hi)
                controls[k, lift_id] = target
        ctrl, model, substeps = data.ctrl, u.model, u.n_substeps
        start = time.perf_counter()
        for row in controls:
            ctrl[:] = row
            mujoco.mj_step(model, data, nstep=substeps)
        t_physics = time.perf_counter() - start
        out["replay_identical"].append(float(np.array_equal(data.qpos, u.data.qpos)))  # the same physics, checked
        if n >= block // 2:  # a block cut short by an episode end times too few steps to count
            out["env_s"].append(t_env / n)
            out["physics_s"].append(t_physics / n)
            out["own_share"].append(1.0 - t_physics / t_env)
        if terminated or truncated or n < len(chunk):
            env.reset()
    return out


def _single(env_id: str, kwargs: dict[str, Any], n_steps: int, block: int, seed: int) -> dict[str, Any]:
    """The env's own share and times per step, bare and with Gymnasium's wrappers."""
    import gymnasium as gym

    out: dict[str, Any] = {}
    for label, wrapped in (("bare", False), ("gym_make", True)):
        made = gym.make(env_id, **kwargs)
        env = made if wrapped else made.unwrapped
        actions = _actions(env.action_space.shape, n_steps, seed)
        _blocks(env, actions[: 2 * block], block, seed)  # warm-up (first-step checks of the wrappers, caches)
        runs = _blocks(env, actions, block, seed)
        share = sorted(runs["own_share"])
        out[label] = {
            "blocks": len(share),
            "physics_replay_identical_blocks": [int(sum(runs["replay_identical"])), len(runs["replay_identical"])],
            "own_share_median": statistics.median(share),
            "own_share_quartiles": [share[len(share) // 4], share[(3 * len(share)) // 4]],
            "env_us_per_step_median": statistics.median(runs["env_s"]) * 1e6,
            "physics_us_per_step_median": statistics.median(runs["physics_s"]) * 1e6,
            "env_steps_per_s": 1.0 / statistics.median(runs["env_s"]),
            "physics_steps_per_s": 1.0 / statistics.median(runs["physics_s"]),
        }
        made.close()
    return out


def _vector(env_id: str, kwargs: dict[str, Any], n_steps: int, seed: int, workers: int, kind: str) -> dict[str, float]:
    """Env steps per second (all copies) of a Sync or Async vector env of ``workers`` copies."""
    import gymnasium as gym

    fns = [lambda: gym.make(env_id, **kwargs) for _ in range(workers)]
    envs = gym.vector.SyncVectorEnv(fns) if kind == "sync" else gym.vector.AsyncVectorEnv(fns, context="fork")
    try:
        actions = _actions(envs.action_space.shape, n_steps // workers, seed)
        envs.reset(seed=seed)
        for a in actions[:20]:
            envs.step(a)
        start = time.perf_counter()
        for a in actions:
            envs.step(a)
        elapsed = time.perf_counter() - start
    finally:
        envs.close()
    return {"steps_per_s": len(actions) * workers / elapsed}


def _batched(env_id: str, num_envs: int, n_threads: int, n_steps: int, block: int, seed: int) -> dict[str, Any]:
    """The batched vector env beside the raw batch physics of the same worlds (module docstring)."""
    import gymnasium as gym
    import numpy as np
    from mujoco import batch

    envs = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", n_threads=n_threads)
    u = envs.unwrapped
    b = u._batch
    raw = batch.Batch(u.worlds[0].model, nsim=num_envs, nthread=n_threads)
    if u.PER_WORLD_MODELS:
        raw.set_models([w.model for w in u.worlds])
    ctrl, raw_ctrl = b.bind("ctrl"), raw.bind("ctrl")
    qpos, raw_qpos = b.bind("qpos"), raw.bind("qpos")
    actions = _actions(envs.action_space.shape, n_steps + 10, seed)
    envs.reset(seed=seed)
    for a in actions[:10]:  # warm-up
        envs.step(a)
    ratios, env_s, raw_s, identical, left_out = [], [], [], [], 0
    total_env_s, nsub = 0.0, u.n_substeps
    block_env, block_raw, block_n = 0.0, 0.0, 0
    for a in actions[10:]:
        if u._autoreset.any():  # this step resets worlds (env work that the physics replay cannot repeat)
            start = time.perf_counter()
            envs.step(a)
            total_env_s += time.perf_counter() - start
            left_out += 1
            continue
        raw.state[:] = b.state  # outside the timings: the replay starts from the env's state
        raw.warning[:] = b.warning
        start = time.perf_counter()
        envs.step(a)
        t_env = time.perf_counter() - start
        raw_ctrl[:] = ctrl  # the controls the env wrote for this step
        start = time.perf_counter()
        raw.step(nstep=nsub)
        t_raw = time.perf_counter() - start
        identical.append(bool(np.array_equal(raw_qpos, qpos)))
        total_env_s += t_env
        block_env, block_raw, block_n = block_env + t_env, block_raw + t_raw, block_n + 1
        if block_n == block:
            env_s.append(block_env / block)
            raw_s.append(block_raw / block)
            ratios.append(block_raw / block_env)
            block_env, block_raw, block_n = 0.0, 0.0, 0
    envs.close()
    if not ratios:
        raise RuntimeError(f"{env_id} N={num_envs}: fewer steps than one block without resets; raise --batched-steps")
    return {
        "num_envs": num_envs,
        "n_threads": n_threads,
        "batch_threads": int(b.nthread),
        "blocks": len(ratios),
        "steps_left_out_for_resets": left_out,
        "raw_replay_identical_steps": [int(sum(identical)), len(identical)],
        "throughput_vs_raw_median": statistics.median(ratios),
        "throughput_vs_raw_quartiles": [sorted(ratios)[len(ratios) // 4], sorted(ratios)[(3 * len(ratios)) // 4]],
        "env_us_per_step_median": statistics.median(env_s) * 1e6,
        "raw_us_per_step_median": statistics.median(raw_s) * 1e6,
        "env_world_steps_per_s": num_envs / statistics.median(env_s),
        "raw_world_steps_per_s": num_envs / statistics.median(raw_s),
        "env_world_steps_per_s_with_resets": num_envs * (len(actions) - 10) / total_env_s,
    }


def _summary(values: list[float]) -> dict[str, Any]:
    return {"median": statistics.median(values), "min": min(values), "max": max(values), "all": values}


def run(
    n_steps: int,
    block: int,
    workers: int,
    seed: int,
    vector: bool,
    batched: tuple[tuple[int, ...], tuple[int, ...], int, int] | None = None,
    single: bool = True,
    batched_ids: tuple[str, ...] | None = None,
) -> dict[str, Any]:
    """Run every case; return the JSON document. ``batched``: (N values, thread counts, steps, block)
    of the batched vector env runs, or None to skip them; ``batched_ids``: the ids they run (None: all of
    ``BATCHED_ENV_IDS``)."""
    os.environ.setdefault("MUJOCO_GL", "disable")  # nothing renders here
    import softgrip_env  # noqa: F401  (registers the tasks)
    from softgrip_env.envs.registration import BATCHED_ENV_IDS
    from softgrip_env.provenance import machine, provenance

    loads = [os.getloadavg()]
    results = []
    for label, env_id, kwargs in CASES if single else ():
        entry: dict[str, Any] = {"label": label, "env_id": env_id, "kwargs": kwargs, "mode": "single", "n_envs": 1}
        entry.update(_single(env_id, kwargs, n_steps, block, seed))
        entry["own_share_below_target"] = entry["bare"]["own_share_median"] < TARGET_OWN_SHARE
        results.append(entry)
        if vector and label in VECTOR_LABELS:
            for kind in ("sync", "async"):
                v = _vector(env_id, kwargs, n_steps, seed, workers, kind)
                results.append(
                    {"label": label, "env_id": env_id, "kwargs": kwargs, "mode": kind, "n_envs": workers, **v}
                )
        loads.append(os.getloadavg())
    batched_results = []
    if batched is not None:
        sizes, threads, b_steps, b_block = batched
        for env_id in BATCHED_ENV_IDS if batched_ids is None else batched_ids:
            label = env_id.removeprefix("SoftGrip/")
            for n_threads in threads:
                for num_envs in sizes:
                    entry = {"label": label, "env_id": env_id, "mode": "batched"}
                    entry.update(_batched(env_id, num_envs, n_threads, b_steps, b_block, seed))
                    entry["target_met_at_64_one_thread"] = (
                        entry["throughput_vs_raw_median"] >= TARGET_BATCHED_SHARE
                        if num_envs == 64 and n_threads == 1
                        else None
                    )
                    batched_results.append(entry)
            loads.append(os.getloadavg())
    return {
        "benchmark": "softgrip_env: the env's own share of a step beside raw mj_step, and steps per second",
        "config": {
            "steps": n_steps,
            "block": block,
            "workers": workers,
            "seed": seed,
            "control_hz": 50,
            "target_own_share": TARGET_OWN_SHARE,
            "finger_model": "chain (default)",
            "batched": None
            if batched is None
            else {
                "num_envs": list(batched[0]),
                "n_threads": list(batched[1]),
                "steps": batched[2],
                "block": batched[3],
                "env_ids": list(BATCHED_ENV_IDS if batched_ids is None else batched_ids),
            },
            "target_batched_vs_raw": TARGET_BATCHED_SHARE,
        },
        **provenance(distributions=("gymnasium", "numpy")),
        "machine": machine(),
        "load_average_1_5_15": {"before": loads[0], "after_each_case": loads[1:]},
        "results": results,
        "batched": batched_results,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="outputs/bench_env.json", help="JSON file to write")
    parser.add_argument("--steps", type=int, default=6000, help="env steps per case (count)")
    parser.add_argument("--block", type=int, default=100, help="steps per timed block (count)")
    parser.add_argument("--workers", type=int, default=2, help="copies in the vector envs (count)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--vector", action="store_true", help="also time Sync and Async vector envs")
    parser.add_argument(
        "--batched", action=argparse.BooleanOptionalAction, default=True, help="time the batched vector envs"
    )
    parser.add_argument("--batched-n", type=int, nargs="+", default=[1, 8, 64], help="worlds per batch (count)")
    parser.add_argument("--batched-threads", type=int, nargs="+", default=[1, 2], help="batch threads (count)")
    parser.add_argument("--batched-steps", type=int, default=300, help="control steps per batched case (count)")
    parser.add_argument("--batched-block", type=int, default=20, help="control steps per batched block (count)")
    parser.add_argument(
        "--batched-ids", nargs="+", default=None, help="ids of the batched runs (default: every batched id)"
    )
    parser.add_argument("--only-batched", action="store_true", help="skip the single-env and Sync/Async cases")
    args = parser.parse_args(argv)
    if args.batched_ids is not None:
        os.environ.setdefault("MUJOCO_GL", "disable")  # before anything imports mujoco: nothing renders here
        from softgrip_env.envs.registration import BATCHED_ENV_IDS

        unknown = sorted(set(args.batched_ids) - set(BATCHED_ENV_IDS))
        if unknown:
            parser.error(f"--batched-ids {unknown} are invalid: valid ids are {list(BATCHED_ENV_IDS)}")
    for label in ("batched_steps", "batched_block"):
        if getattr(args, label) < 1:
            parser.error(f"--{label.replace('_', '-')}={getattr(args, label)} is invalid: valid range is integers >= 1")
    for label in ("batched_n", "batched_threads"):
        if min(getattr(args, label)) < 1:
            parser.error(f"--{label.replace('_', '-')}={getattr(args, label)} is invalid: valid range is integers >= 1")
    for label in ("steps", "block", "workers"):
        if getattr(args, label) < 1:
            parser.error(f"--{label}={getattr(args, label)} is invalid: valid range is integers >= 1")
    if args.steps < 4 * args.block:
        parser.error(f"--steps={args.steps} is invalid: valid range is integers >= 4 x --block ({4 * args.block})")
    batched = (
        (tuple(args.batched_n), tuple(args.batched_threads), args.batched_steps, args.batched_block)
        if args.batched
        else None
    )
    doc = run(
        args.steps,
        args.block,
        args.workers,
        args.seed,
        vector=args.vector,
        batched=batched,
        single=not args.only_batched,
        batched_ids=None if args.batched_ids is None else tuple(args.batched_ids),
    )
    from softgrip_env.io_utils import atomic_write_json

    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_json(out, doc)
    for e in doc["results"]:
        if e["mode"] == "single":
            for kind in ("bare", "gym_make"):
                r = e[kind]
                print(
                    f"{e['label']:30s} {kind:8s} own share {100 * r['own_share_median']:5.1f} % "
                    f"[{100 * r['own_share_quartiles'][0]:.1f}-{100 * r['own_share_quartiles'][1]:.1f}]  "
                    f"env {r['env_us_per_step_median']:6.1f} us/step  physics {r['physics_us_per_step_median']:6.1f}"
                )
        else:
            print(f"{e['label']:30s} {e['mode']:8s} x{e['n_envs']} {e['steps_per_s']:8.0f} steps/s")
    for e in doc["batched"]:
        print(
            f"{e['label']:30s} batched  N={e['num_envs']:<3d} threads={e['n_threads']}  "
            f"env {e['env_world_steps_per_s']:8.0f} world steps/s  raw {e['raw_world_steps_per_s']:8.0f}  "
            f"ratio {e['throughput_vs_raw_median']:.3f} ({e['blocks']} blocks, replay identical "
            f"{e['raw_replay_identical_steps'][0]}/{e['raw_replay_identical_steps'][1]} steps)"
        )
    print(f"load average before {doc['load_average_1_5_15']['before']}, wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
