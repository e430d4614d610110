"""The 3D flex finger (softgrip_env.mjcf.finger_models.flex): what it adds to the generic finger-model
tests (tests/test_finger_models.py), which it passes as well.

Cost: about 4 s in all (three-finger flex scenes run 150-400 steps/s on one core).
"""

from __future__ import annotations

import math

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import softgrip_env  # noqa: F401  (registers the tasks)
from softgrip_env.calibration.fingertip_pad_files import load_fitted_pad
from softgrip_env.geometry.finger import FingerGeometry
from softgrip_env.mjcf import names
from softgrip_env.mjcf.actuation import ActuationParams
from softgrip_env.mjcf.builder import build_model
from softgrip_env.mjcf.finger_models import flex
from softgrip_env.mjcf.queries import GripperQueries


def test_free_flex_finger_bends_like_a_beam_of_the_stiffness_its_modulus_was_set_from():
    """Under a linear gain and no gravity the cap turns by M Lc / EI, the clamped beam's tip angle
    under a tip couple (Euler-Bernoulli), where Lc is the flex part's length and EI the composite
    stiffness the two layers' moduli were set from. Within 5 %: the quadratic lattices (3 cells
    along the length, one through each layer) bend to 0.963 of the beam value (measured, module
    docstring), and at a 0.05 rad bend the beam's small-rotation error is below 0.1 %."""
    params = ActuationParams(finger_model="flex", moment_gain_per_rad_m3=0.0)
    m = build_model(finger_model="flex", scene="free", actuation=params)
    m.opt.gravity[:] = 0.0
    d = mujoco.MjData(m)
    q = GripperQueries(m)
    pressure_pa = 5e3
    d.ctrl[q.pressure_actuator_ids] = pressure_pa
    # 2 s: 40 pressure time constants, and the first bending mode is damped at 0.7 of critical
    mujoco.mj_step(m, d, nstep=math.ceil(2.0 / m.opt.timestep))
    moment_n_m = params.moment_per_pressure_m3 * pressure_pa
    expected_rad = moment_n_m * flex.bending_length_m(FingerGeometry()) / params.bending_stiffness_n_m2
    np.testing.assert_allclose(q.bend_angles_rad(d), expected_rad, rtol=0.05)


def test_a_ball_pressed_on_the_flex_is_that_fingers_contact():
    """The flex itself is the contact surface: a ball pushed 1 mm into finger 0's inner face at
    mid-span touches the flex (no geom there), and the queries and the builder's contact sensor give
    the force to finger 0 and none to the others."""
    m = build_model(finger_model="flex", scene="free_ball")
    m.opt.gravity[:] = 0.0
    d = mujoco.MjData(m)
    q = GripperQueries(m)
    mujoco.mj_kinematics(m, d)
    fb = q.finger_body_ids[0]
    radius_m = q.gripper.ball_radius_m
    # inner face at x = 0 of the finger frame; the ball's centre radius - 1 mm in front of it
    centre = d.xpos[fb] + d.xmat[fb].reshape(3, 3) @ np.array([radius_m - 1e-3, 0.0, -0.03])
    adr = m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, names.BALL_FREEJOINT)]
    d.qpos[adr : adr + 3] = centre
    mujoco.mj_step(m, d, nstep=3)
    fingers = [q.finger_of_contact(d.contact[k]) for k in range(d.ncon)]
    assert d.ncon > 0 and all(d.contact[k].flex.max() >= 0 for k in range(d.ncon))
    assert set(fingers) == {0}
    forces, _pen = q.contact_forces_n(d)
    sensed = q.net_contact_forces_n(d.sensordata)
    assert forces[0] > 0.0 and sensed[0] > 0.0
    assert forces[1:].tolist() == [0.0, 0.0] and sensed[1:].tolist() == [0.0, 0.0]


def test_the_flex_cap_refuses_a_fingertip_pad_wider_than_its_flat_face():
    """The cap's flat inner face ends where the arched end begins, 3.3 mm past the flex part: the
    builder refuses the shipped 10 kPa pad (radius 3.75 mm) by name instead of hanging it over the
    arch."""
    finger = FingerGeometry()
    flat_m = float(finger.tip_end_s_m(0.0)) - flex.bending_length_m(finger)
    pad = load_fitted_pad(10e3)
    assert pad.radius_m > flat_m / 2
    with pytest.raises(ValueError, match=r"radius_m=.* is invalid: valid range is \(0, "):
        build_model(finger_model="flex", scene="free", fingertip_pad=pad)


@pytest.mark.parametrize("env_id", ["SoftGrip/StaticBall-v0", "SoftGrip/LiftingBall-v0"])
def test_tasks_with_flex_fingers_step_seeded_random_actions_without_divergence(env_id):
    """50 control steps (1 s) of seeded uniform random actions, pressure and mount commands over their
    whole range, keep the flex fingers' simulation finite and free of MuJoCo's divergence warnings."""
    env = gym.make(env_id, finger_model="flex")
    env.action_space.seed(0)
    obs, _ = env.reset(seed=0)
    for _ in range(50):
        obs, _reward, _terminated, truncated, info = env.step(env.action_space.sample())
        assert not info["sim_unstable"]
    assert np.isfinite(obs).all() and not truncated
    env.close()
