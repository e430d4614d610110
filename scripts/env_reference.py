"""Record a reference trajectory of every SoftGrip task, or compare two recordings bit for bit.

``record`` steps each task (made with ``gym.make``, so with its time limit) with a fixed, seeded
sequence of uniformly random actions, resetting at every episode end, and stores observations,
rewards, episode flags and the numeric ``info`` values in an ``.npz`` file. It also stores the
physics state at the start of each step's last physics substep (``act``, ``qpos``, ``qvel``; it
wraps ``mujoco.mj_step`` to split the substeps, which changes no result: ``nstep=n`` is a loop of
single steps), the time instant at which MuJoCo computes positions, contact forces and sensors.

``compare OLD NEW`` checks that NEW reproduces OLD: rewards, flags and every observation part
identical to the last bit, except the parts that an observation-timing change moves to the start of
the last substep (chamber pressure, mount height, object velocity), which must then equal, to the
last bit, what OLD's own recorded state at that instant gives; ``info`` values are compared the same
way and the largest difference of any that changed is reported. It prints a JSON summary and exits
1 when a check fails.

    MUJOCO_GL=disable .venv/bin/python scripts/env_reference.py record --out outputs/reference/old.npz
    MUJOCO_GL=disable .venv/bin/python scripts/env_reference.py compare outputs/reference/old.npz new.npz
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

TASKS = ("SoftGrip/StaticBall-v0", "SoftGrip/LiftingBall-v0", "SoftGrip/Grasp-v0")

RETIMED_PARTS = ("chamber_pressure_fraction", "object_vel_m_s", "mount_height_m")
"""Observation parts read after the integration before the observations were made time-consistent."""


def _record_task(env_id: str, n_steps: int, seed: int) -> dict[str, Any]:
    import gymnasium as gym
    import mujoco
    import numpy as np

    env = gym.make(env_id)
    u = env.unwrapped
    pre: dict[str, list] = {"act": [], "qpos": [], "qvel": []}
    last: dict[str, Any] = {}
    original = mujoco.mj_step

    def stepping(m, d, nstep=1):  # the state before the last substep of the env's own steps
        if d is not u.data:
            return original(m, d, nstep=nstep)
        if nstep > 1:
            original(m, d, nstep=nstep - 1)
        last.update(act=d.act.copy(), qpos=d.qpos.copy(), qvel=d.qvel.copy())  # the last call's counts
        return original(m, d, nstep=1)

    mujoco.mj_step = stepping
    try:
        actions = np.random.default_rng(seed).uniform(-1.0, 1.0, size=(n_steps, *env.action_space.shape))
        actions = actions.astype(np.float32)
        obs, info = env.reset(seed=seed)
        rows: dict[str, list] = {"obs": [], "reward": [], "terminated": [], "truncated": [], "reset": []}
        infos: list[dict[str, Any]] = []
        for a in actions:
            last.clear()
            obs, reward, terminated, truncated, info = env.step(a)
            for key in pre:
                pre[key].append(last[key])
            rows["obs"].append(obs)
            rows["reward"].append(reward)
            rows["terminated"].append(terminated)
            rows["truncated"].append(truncated)
            infos.append(info)
            rows["reset"].append(terminated or truncated)
            if terminated or truncated:
                env.reset()
    finally:
        mujoco.mj_step = original
    out = {k: np.asarray(v) for k, v in rows.items()}
    out.update({f"pre_{k}": np.asarray(v) for k, v in pre.items()})
    keys = sorted(set().union(*infos))
    for key in keys:
        values = [info.get(key) for info in infos]
        if all(isinstance(v, int | float | bool | np.ndarray | np.number | np.bool_) for v in values):
            out[f"info_{key}"] = np.asarray(values, dtype=np.float64)
    layout = {
        "structure": u.observation_structure,
        "p_act_adr": [int(i) for i in u._p_act_adr],
        "inv_max_pressure": u._inv_max_pressure,
        "obj_dof": int(u._obj_dof),
        "slide_qpos": int(getattr(u, "_slide_qpos", -1)),
        "slide_dof": int(getattr(u, "_slide_dof", -1)),
        "has_lift": bool(u.HAS_LIFT),
    }
    out["layout"] = np.asarray(json.dumps(layout))
    env.close()
    return out


def record(path: Path, n_steps: int, seed: int) -> None:
    import numpy as np

    import softgrip_env  # noqa: F401  (registers the tasks)

    arrays: dict[str, Any] = {}
    for env_id in TASKS:
        for key, value in _record_task(env_id, n_steps, seed).items():
            arrays[f"{env_id}|{key}"] = value
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez(tmp, **arrays)
    tmp.replace(path)


def _retimed(old: dict[str, Any], layout: dict[str, Any]) -> dict[str, Any]:
    """OLD's observation parts recomputed from its state at the start of the last substep."""
    import numpy as np

    act, qpos, qvel = old["pre_act"], old["pre_qpos"], old["pre_qvel"]
    parts = {"chamber_pressure_fraction": act[:, layout["p_act_adr"]] * layout["inv_max_pressure"]}
    dof = layout["obj_dof"]
    vel = qvel[:, dof : dof + 3] if dof >= 0 else np.zeros((len(act), 3))
    if layout["has_lift"]:
        vel = vel - np.stack([np.zeros(len(act)), np.zeros(len(act)), qvel[:, layout["slide_dof"]]], axis=1)
        parts["mount_height_m"] = qpos[:, [layout["slide_qpos"]]]
    else:
        parts["mount_height_m"] = np.zeros((len(act), 1))
    parts["object_vel_m_s"] = vel
    return parts


def compare(old_path: Path, new_path: Path) -> dict[str, Any]:
    import numpy as np

    from softgrip_env.envs.base import OBSERVATION_BOUNDS

    old_all, new_all = np.load(old_path), np.load(new_path)
    report: dict[str, Any] = {"ok": True, "tasks": {}}
    for env_id in TASKS:

        def get(store, key, env_id=env_id):
            return store[f"{env_id}|{key}"]

        old = {k.split("|", 1)[1]: old_all[k] for k in old_all.files if k.startswith(env_id + "|")}
        layout = json.loads(str(old["layout"]))
        task: dict[str, Any] = {"steps": int(len(old["reward"]))}
        checks: dict[str, bool] = {}
        for key in ("reward", "terminated", "truncated", "reset"):
            checks[key] = bool(np.array_equal(get(old_all, key), get(new_all, key)))
        retimed = _retimed(old, layout)
        offset = 0
        for name, size in layout["structure"].items():
            o_old = get(old_all, "obs")[:, offset : offset + size]
            o_new = get(new_all, "obs")[:, offset : offset + size]
            if name in RETIMED_PARTS:
                lo, hi = OBSERVATION_BOUNDS[name]
                expected = np.clip(retimed[name], lo, hi)
                checks[f"obs.{name} = old state at the last substep's start"] = bool(np.array_equal(expected, o_new))
                task[f"obs.{name} max change from old"] = float(np.abs(o_old - o_new).max())
            else:
                checks[f"obs.{name} unchanged"] = bool(np.array_equal(o_old, o_new))
            offset += size
        info_keys = sorted(k for k in old if k.startswith("info_"))
        changed = {}
        for key in info_keys:
            new_key = f"{env_id}|{key}"
            if new_key not in new_all.files:
                checks[f"{key} present"] = False
                continue
            a, b = old[key], new_all[new_key]
            if key == "info_chamber_pressure_pa":
                checks[f"{key} = old state at the last substep's start"] = bool(
                    np.array_equal(old["pre_act"][:, layout["p_act_adr"]], b)
                )
            elif not np.array_equal(a, b):
                changed[key] = float(np.nanmax(np.abs(a - b) / np.maximum(np.abs(a), 1e-300)))
        task["info values that changed (max relative change)"] = changed
        task["checks"] = checks
        task["ok"] = all(checks.values())
        report["ok"] = report["ok"] and task["ok"]
        report["tasks"][env_id] = task
    return report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    rec = sub.add_parser("record", help="record every task's reference trajectory")
    rec.add_argument("--out", type=Path, required=True, help=".npz file to write")
    rec.add_argument("--steps", type=int, default=1200, help="env steps per task (count)")
    rec.add_argument("--seed", type=int, default=0)
    cmp = sub.add_parser("compare", help="compare two recordings")
    cmp.add_argument("old", type=Path)
    cmp.add_argument("new", type=Path)
    args = parser.parse_args(argv)
    os.environ.setdefault("MUJOCO_GL", "disable")
    if args.command == "record":
        if args.steps < 1:
            parser.error(f"--steps={args.steps} is invalid: valid range is integers >= 1")
        record(args.out, args.steps, args.seed)
        print(f"wrote {args.out}")
        return 0
    report = compare(args.old, args.new)
    print(json.dumps(report, indent=2))
    return 0 if report["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
