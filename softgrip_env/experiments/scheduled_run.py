"""One scripted MuJoCo run of the gripper: a control schedule stepped at the physics rate, the gripper's
measured quantities sampled at a fixed rate, the simulation checked for divergence at every sample.

The lifting-ball run (:mod:`softgrip_env.experiments.lifting_ball`) and the free-ball run
(:mod:`softgrip_env.experiments.free_ball`) are this loop; each sets its own controls and adds its own
quantities to the sampled rows.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Protocol

import mujoco
import numpy as np
from tqdm import tqdm

from softgrip_env.geometry import GripperGeometry
from softgrip_env.mjcf.builder import build_model
from softgrip_env.mjcf.control import SimulationUnstable, check_stable
from softgrip_env.mjcf.queries import GripperQueries
from softgrip_env.render import FrameRenderer


class RunConfig(Protocol):
    """What the loop reads of a run's configuration (``LiftConfig`` and ``FreeBallConfig`` have it)."""

    @property
    def finger_model(self) -> str: ...
    @property
    def actuation_file(self) -> str | None: ...
    @property
    def gravity(self) -> bool: ...
    @property
    def sample_hz(self) -> float: ...
    @property
    def render(self) -> bool: ...
    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    @property
    def cameras(self) -> tuple[str, ...]: ...
    def pressure_at(self, t_s: float) -> float: ...


def start_run(
    gripper: GripperGeometry, scene: str, config: RunConfig
) -> tuple[mujoco.MjModel, mujoco.MjData, GripperQueries]:
    """Build ``scene`` for ``gripper`` with the run's fingers (gravity off unless ``config.gravity``),
    compute its initial state and take it as the surface deformation's reference."""
    model = build_model(gripper, finger_model=config.finger_model, scene=scene, actuation=config.actuation_file)
    if not config.gravity:
        model.opt.gravity[:] = 0.0
    data = mujoco.MjData(model)
    q = GripperQueries(model)
    mujoco.mj_forward(model, data)
    q.set_reference_surface(data)
    return model, data, q


COMMON_KEYS = ("t", "pcmd", "p", "f", "fnet", "d", "dmax", "davg")
"""Quantities every run samples: time from the schedule's start (s), commanded and filtered chamber
pressures (Pa), normal and net contact forces per finger (N), the ball's displacement from
``ball_ref_m`` (m), and the fingers' largest and mean surface deformation (m)."""


def run_schedule(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    q: GripperQueries,
    config: RunConfig,
    *,
    duration_s: float,
    t0_s: float,
    ball_ref_m: np.ndarray,
    controls: Callable[[float], None],
    extra: Callable[[dict[str, list]], None],
    extra_keys: Sequence[str],
    what: str,
    progress: bool = True,
) -> tuple[dict[str, np.ndarray], list[np.ndarray]]:
    """Step ``duration_s`` of physics from the current state, sampling at ``config.sample_hz`` (before
    the first step and after every sampling period), rendering a tiled frame of ``config.cameras`` at each
    sample when ``config.render``.

    Args:
        t0_s: the simulation time at which the schedule starts (s).
        controls: sets the controls for the step starting at schedule time ``k * dt`` (s).
        extra: appends the run's own quantities (``extra_keys``) to the rows at each sample.
        what: names the run in progress and in the error of a diverged simulation.

    Returns:
        ``(rows, frames)``: every sampled quantity as an array over the samples, and the frames.

    Raises:
        SimulationUnstable: the simulation diverged (named by ``what``).
    """
    dt = model.opt.timestep
    n_steps = int(round(duration_s / dt))
    every = max(1, int(round(1.0 / (config.sample_hz * dt))))
    renderer = FrameRenderer(model, config.width, config.height) if config.render else None
    pressure_at, cameras = config.pressure_at, config.cameras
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
        extra(rows)
        if renderer is not None:
            frames.append(renderer.rgb_tiled(data, cameras))

    try:
        sample()
        for k in tqdm(range(n_steps), desc=what, unit="step", disable=not progress, mininterval=0.5):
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
