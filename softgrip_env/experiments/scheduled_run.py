"""One scripted MuJoCo run of the gripper: a control schedule stepped at the physics rate, the gripper's
measured quantities sampled at a fixed rate, the simulation checked for divergence at every sample.

The lifting-ball run (:mod:`softgrip_env.experiments.lifting_ball`) and the free-ball run
(:mod:`softgrip_env.experiments.free_ball`) are this loop; each sets its own controls and adds its own
quantities to the sampled rows.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import mujoco
import numpy as np
from tqdm import tqdm

from softgrip_env.mjcf.control import SimulationUnstable, check_stable
from softgrip_env.mjcf.queries import GripperQueries
from softgrip_env.render import FrameRenderer

COMMON_KEYS = ("t", "pcmd", "p", "f", "fnet", "d", "dmax", "davg")
"""Quantities every run samples: time from the schedule's start (s), commanded and filtered chamber
pressures (Pa), normal and net contact forces per finger (N), the ball's displacement from
``ball_ref_m`` (m), and the fingers' largest and mean surface deformation (m)."""


def run_schedule(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    q: GripperQueries,
    *,
    n_steps: int,
    every: int,
    t0_s: float,
    ball_ref_m: np.ndarray,
    controls: Callable[[float], None],
    pressure_at: Callable[[float], float],
    extra: Callable[[dict[str, list]], None] | None = None,
    extra_keys: Sequence[str] = (),
    renderer: FrameRenderer | None = None,
    cameras: Sequence[str] = (),
    desc: str = "run",
    what: str = "run",
    progress: bool = True,
) -> tuple[dict[str, np.ndarray], list[np.ndarray]]:
    """Step ``n_steps`` physics steps from the current state, sampling before the first and after every
    ``every``-th.

    Args:
        controls: sets the controls for the step starting at schedule time ``k * dt`` (s).
        pressure_at: the commanded chamber pressure at schedule time t (Pa).
        extra: appends the run's own quantities (``extra_keys``) to the rows at each sample.
        renderer: if given, a tiled frame of ``cameras`` is rendered at each sample (and the renderer
            is closed at the end).
        what: names the run in the error of a diverged simulation.

    Returns:
        ``(rows, frames)``: every sampled quantity as an array over the samples, and the frames.

    Raises:
        SimulationUnstable: the simulation diverged (named by ``what``).
    """
    dt = model.opt.timestep
    rows: dict[str, list] = {k: [] for k in (*COMMON_KEYS, *extra_keys)}
    frames: list[np.ndarray] = []

    def sample() -> None:
        forces, _pen = q.contact_forces_n(data)
        avg, mx = q.surface_deformation_m(data)
        t = data.time - t0_s
        rows["t"].append(t)
        rows["pcmd"].append(pressure_at(t))
        rows["p"].append(q.chamber_pressures_pa(data))
        rows["f"].append(forces)
        rows["fnet"].append(q.net_contact_forces_n(data.sensordata))
        rows["d"].append(data.xpos[q.ball_body_id] - ball_ref_m)
        rows["dmax"].append(float(mx.max()))
        rows["davg"].append(float(avg.mean()))
        if extra is not None:
            extra(rows)
        if renderer is not None:
            frames.append(renderer.rgb_tiled(data, cameras))

    try:
        sample()
        for k in tqdm(range(n_steps), desc=desc, unit="step", disable=not progress, mininterval=0.5):
            controls(k * dt)
            mujoco.mj_step(model, data)
            if (k + 1) % every == 0:
                check_stable(model, data)
                sample()
    except SimulationUnstable as exc:
        raise SimulationUnstable(f"{what}: {exc}") from exc
    finally:
        if renderer is not None:
            renderer.close()
    return {k: np.asarray(v) for k, v in rows.items()}, frames
