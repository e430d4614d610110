"""Benchmark the finger models while grasping: physics steps per second and real-time factor.

Every registered finger model (chain, rod, flex) runs side by side in one process, interleaved
over several rounds, in the lifting scene at RS 30 mm holding a lifted ball at 60 kPa (the state a
grasping policy spends its time in). The ball is the LiftingBall task's 50 mm foam ball: the
FEM-calibrated fingers cannot carry the paper's 514 g steel ball against gravity. The median over
rounds is reported, with the load average, and a check that the default timestep gives the same
quasi-static tip deflection and grasp as half of it.

    python scripts/bench_sim.py --out outputs/bench_sim.json
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import mujoco

from softgrip_env.geometry import GripperGeometry
from softgrip_env.io_utils import atomic_write_json
from softgrip_env.mjcf.builder import DEFAULT_TIMESTEP_S, build_model
from softgrip_env.mjcf.control import LiftSchedule, set_chamber_pressures, set_mount_lift, warning_counts
from softgrip_env.mjcf.finger_models import registry
from softgrip_env.mjcf.queries import GripperQueries
from softgrip_env.provenance import machine, provenance

GRASP_AND_LIFT = LiftSchedule(pressure_pa=60e3, close_s=1.0, settle_s=1.0, lift_m=0.03, lift_s=2.0, profile="linear")
"""60 kPa in 1 s, the mount up 30 mm from 2 s to 4 s."""

BALL_DENSITY_KG_M3 = 100.0
"""The LiftingBall task's default 50 mm foam ball (softgrip_env.envs.lifting_ball)."""


def _grasped_state(finger_model: str, timestep_s: float | None = None):
    g = GripperGeometry(radial_spacing_m=0.030, ball_density_kg_m3=BALL_DENSITY_KG_M3)
    m = build_model(g, finger_model=finger_model, scene="lifting_ball", timestep_s=timestep_s)
    d = mujoco.MjData(m)
    q = GripperQueries(m)
    for k in range(int(round(4.0 / m.opt.timestep))):
        t = k * m.opt.timestep
        set_chamber_pressures(m, d, GRASP_AND_LIFT.pressure_at(t), q)
        set_mount_lift(m, d, GRASP_AND_LIFT.lift_at(t), q)
        mujoco.mj_step(m, d)
    return m, d, q


def _time_steps(m, d, n_steps: int) -> float:
    t0 = time.perf_counter()
    for _ in range(n_steps):
        mujoco.mj_step(m, d)
    return time.perf_counter() - t0


def _free_tip_mm(finger_model: str, timestep_s: float, pressure_pa: float) -> float:
    m = build_model(finger_model=finger_model, scene="free", timestep_s=timestep_s)
    d = mujoco.MjData(m)
    q = GripperQueries(m)
    mujoco.mj_forward(m, d)
    rest = q.tip_positions_finger_frame_m(d)[0]
    set_chamber_pressures(m, d, pressure_pa, q)
    for _ in range(int(round(1.5 / timestep_s))):
        mujoco.mj_step(m, d)
    return float((q.tip_positions_finger_frame_m(d)[0] - rest)[0] * 1e3)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("outputs/bench_sim.json"))
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--steps", type=int, default=2000, help="physics steps per model per round")
    args = ap.parse_args()

    models = {fm: _grasped_state(fm) for fm in registry.names()}
    samples: dict[str, list[float]] = {fm: [] for fm in models}
    for _ in range(args.rounds):
        for fm, (m, d, _q) in models.items():
            samples[fm].append(args.steps / _time_steps(m, d, args.steps))
    result = {
        **provenance(),
        "machine": machine(),
        "load_average_1_5_15": list(os.getloadavg()),
        "rounds": args.rounds,
        "steps_per_round": args.steps,
        "scene": (
            f"lifting_ball, RS 30 mm, 50 mm ball of {BALL_DENSITY_KG_M3:g} kg/m^3 lifted 30 mm and held at 60 kPa"
        ),
        "models": {},
    }
    for fm, (m, d, q) in models.items():
        sps = statistics.median(samples[fm])
        forces, pen = q.contact_forces_n(d)
        dt = m.opt.timestep
        half = {p: (_free_tip_mm(fm, dt, p * 1e3), _free_tip_mm(fm, dt / 2, p * 1e3)) for p in (20, 60)}
        result["models"][fm] = {
            "ball_height_above_plate_mm": q.object_height_above_plate_m(d) * 1e3,
            "timestep_s": dt,
            "steps_per_s_median": sps,
            "steps_per_s_all": samples[fm],
            "real_time_factor_median": sps * dt,
            "nv": int(m.nv),
            "contacts_while_grasping": int(d.ncon),
            "contact_force_per_finger_n": forces.tolist(),
            "penetration_mm": pen * 1e3,
            "warnings": warning_counts(d),
            "free_tip_dx_mm_at_default_and_half_timestep": {f"{p}_kpa": v for p, v in half.items()},
        }
        print(
            f"{fm:5s} dt={dt * 1e3:.0f} ms  {sps:8.0f} steps/s  x{sps * dt:6.1f} real time  "
            f"tip(20/60 kPa) {half[20][0]:.3f}/{half[60][0]:.3f} mm vs half-dt {half[20][1]:.3f}/{half[60][1]:.3f}"
        )
    result["default_timesteps_s"] = DEFAULT_TIMESTEP_S
    atomic_write_json(args.out, result)
    print(args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
