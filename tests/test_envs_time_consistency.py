"""Every part of a step's observation describes one time instant: the start of the last physics substep."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import softgrip_env  # noqa: F401  (registers the tasks)
from softgrip_env.envs.base import OBSERVATION_BOUNDS
from softgrip_env.envs.registration import ENV_IDS
from softgrip_env.mjcf import names
from softgrip_env.mjcf.queries import GripperQueries

STEPS = 25
"""Control steps checked per task: the fingers close on the object and press (contact forces > 0)."""


def _expected_parts(env, data: mujoco.MjData) -> dict[str, np.ndarray]:
    """Each observation part computed independently from one MjData on which ``mj_forward`` has run,
    through GripperQueries (a loop over MuJoCo's contacts for the forces), clipped to its bounds."""
    u, q = env.unwrapped, GripperQueries(env.unwrapped.model)
    mount = data.xpos[q.mount_body_id]
    velocity = np.zeros(3)
    m = u.model
    free = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, names.BALL_FREEJOINT)
    if free >= 0:
        dof = int(m.jnt_dofadr[free])
        velocity = data.qvel[dof : dof + 3].copy()
        if u.HAS_LIFT:
            velocity[2] -= data.qvel[m.joint(names.MOUNT_SLIDE).dofadr[0]]
    parts = {
        "chamber_pressure_fraction": q.chamber_pressures_pa(data) / u.max_pressure_pa,
        "bend_angle_rad": q.bend_angles_rad(data),
        "tip_pos_m": (q.tip_positions_m(data) - mount).ravel(),
        "object_pos_m": data.xpos[q.ball_body_id] - mount,
        "object_vel_m_s": velocity,
        "contact_force_n": q.contact_forces_n(data)[0],
        "mount_height_m": np.array([q.mount_lift_m(data)]),
    }
    return {k: np.clip(v, *OBSERVATION_BOUNDS[k]) for k, v in parts.items()}


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_every_observation_part_is_of_the_instant_where_the_last_substep_starts(env_id):
    """Replaying each control step on a scratch MjData from the state before it (same controls), run to
    the start of its last substep and ``mj_forward``-ed there, gives every observation part of the env's
    step: pressures (act), bend angles, tip and object positions, object velocity, contact forces and
    mount height, to 1e-12 in their units (the same arithmetic on the same state; 1e-9 N for the forces,
    whose contact-loop reading sums in another order). The same parts taken at the end of the step (the
    state after the last integration) differ by far more (the pressures by over 1e-4 of p_max on some
    step), so the check tells the instants apart."""
    env = gym.make(env_id)
    u = env.unwrapped
    env.reset(seed=0)
    m = u.model
    scratch = mujoco.MjData(m)
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    state = np.empty(mujoco.mj_stateSize(m, spec))
    rng = np.random.default_rng(7)
    largest_end_gap = 0.0
    for k in range(STEPS):
        a = rng.uniform(0.2, 1.0, size=env.action_space.shape).astype(np.float32)
        if u.HAS_LIFT:
            a[-1] = 0.5 if k > 15 else 0.0  # close, then lift
        mujoco.mj_getState(m, u.data, state, spec)
        obs = env.step(a)[0]
        mujoco.mj_setState(m, scratch, state, spec)
        scratch.ctrl[:] = u.data.ctrl  # the controls the env wrote for this step
        if u.n_substeps > 1:
            mujoco.mj_step(m, scratch, nstep=u.n_substeps - 1)
        mujoco.mj_forward(m, scratch)
        parts = u.split_observation(obs)
        for name, expected in _expected_parts(env, scratch).items():
            atol = 1e-9 if name == "contact_force_n" else 1e-12
            np.testing.assert_allclose(parts[name], expected, rtol=0, atol=atol, err_msg=f"step {k}: {name}")
        mujoco.mj_step(m, scratch)  # to the end of the step
        mujoco.mj_forward(m, scratch)
        end = _expected_parts(env, scratch)["chamber_pressure_fraction"]
        largest_end_gap = max(largest_end_gap, float(np.abs(end - parts["chamber_pressure_fraction"]).max()))
    assert parts["contact_force_n"].max() > 0.0  # the check covered contact
    assert largest_end_gap > 1e-4  # the end of the step is another instant, and the check would see it
    env.close()
