"""The model's contact sensors as GripperQueries reads them, and the batch pressure staircase."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from softgrip_env.geometry.gripper import GripperGeometry
from softgrip_env.mjcf.builder import build_model
from softgrip_env.mjcf.control import SimulationUnstable
from softgrip_env.mjcf.finger_models import registry
from softgrip_env.mjcf.queries import GripperQueries
from softgrip_env.mjcf.staircase import pressure_staircase

GRIP_PRESSURE_PA = 60e3
"""Well past contact onset at RS 30 mm (20 kPa in the FEM and the fitted fingers)."""
SETTLE_S = 1.0


def _gripping(finger_model: str = "chain") -> tuple[mujoco.MjModel, mujoco.MjData, GripperQueries]:
    model = build_model(GripperGeometry(radial_spacing_m=0.030), finger_model=finger_model, scene="static_ball")
    data = mujoco.MjData(model)
    q = GripperQueries(model)
    data.ctrl[q.pressure_actuator_ids] = GRIP_PRESSURE_PA
    mujoco.mj_step(model, data, nstep=math.ceil(SETTLE_S / model.opt.timestep))
    mujoco.mj_forward(model, data)
    return model, data, q


@pytest.mark.parametrize("finger_model", registry.names())
def test_net_contact_force_sensor_equals_the_sum_of_the_fingers_contact_forces(finger_model):
    """The builder's contact sensor of finger i reads the vector sum, in the world frame, of the forces of
    finger i's contacts with the ball (independently: mj_contactForce rotated out of each contact frame);
    to 1e-9 N, round-off."""
    model, data, q = _gripping(finger_model)
    expected = np.zeros((q.n_fingers, 3))
    f6 = np.zeros(6)
    for k in range(data.ncon):
        c = data.contact[k]
        i = q.finger_of_contact(c)
        if i < 0:
            continue
        mujoco.mj_contactForce(model, data, k, f6)
        frame = c.frame.reshape(3, 3)  # rows: normal, tangents
        sign = -1.0 if c.geom[0] == q.ball_geom_id else 1.0  # force on the ball, from the finger
        expected[i] += sign * frame.T @ f6[:3]
    assert (np.linalg.norm(expected, axis=1) > 0.05).all()  # every finger presses
    np.testing.assert_allclose(q.net_contact_forces_n(data.sensordata), np.linalg.norm(expected, axis=1), atol=1e-9)
    assert q.contact_found(data.sensordata).all()


def test_clearance_is_infinite_out_of_contact_and_the_contact_distance_in_contact():
    """With no detection margin on the ball, an open finger's gap sensor finds nothing (inf); a pressing
    finger's reads its deepest contact's distance (a penetration, < 0)."""
    model = build_model(finger_model="chain", scene="static_ball")
    data = mujoco.MjData(model)
    q = GripperQueries(model)
    mujoco.mj_forward(model, data)
    assert np.isinf(q.clearance_m(data.sensordata)).all()
    model, data, q = _gripping()
    deepest = np.full(q.n_fingers, np.inf)
    for k in range(data.ncon):
        i = q.finger_of_contact(data.contact[k])
        if i >= 0:
            deepest[i] = min(deepest[i], float(data.contact[k].dist))
    np.testing.assert_allclose(q.clearance_m(data.sensordata), deepest, atol=1e-12)
    assert (deepest < 0).all()


def test_free_scene_has_no_contact_sensors_and_says_so():
    q = GripperQueries(build_model(finger_model="chain", scene="free"))
    with pytest.raises(ValueError, match="build a scene with a ball"):
        q.net_contact_forces_n(np.zeros(4))


def test_staircase_settles_each_level_like_a_single_simulation():
    """Each level of the batch staircase is the state a plain mj_step loop reaches holding the same
    pressures for the same time (to 1e-12 m: the batch runs the same arithmetic)."""
    model = build_model(finger_model="chain", scene="free")
    q = GripperQueries(model)
    pressures, hold_s = (10e3, 30e3), 0.2
    batch_tips = [
        np.array(level.state.site_xpos[0, q.tip_site_ids])
        for level in pressure_staircase([model], pressures, hold_s=hold_s)
    ]
    data = mujoco.MjData(model)
    for p, tips in zip(pressures, batch_tips, strict=True):
        data.ctrl[q.pressure_actuator_ids] = p
        mujoco.mj_step(model, data, nstep=round(hold_s / model.opt.timestep))
        mujoco.mj_forward(model, data)
        np.testing.assert_allclose(q.tip_positions_m(data), tips, atol=1e-12)


def test_staircase_reports_a_non_finite_command_as_divergence_naming_the_case():
    """A NaN pressure makes MuJoCo raise BADCTRL; the staircase raises SimulationUnstable naming the case
    (BADCTRL is one of the divergence warnings every check uses)."""
    model = build_model(finger_model="chain", scene="free")
    levels = pressure_staircase([model], [float("nan")], hold_s=0.02, describe=lambda k, p: f"case {k} at {p} Pa")
    with pytest.raises(SimulationUnstable, match=r"case 0 at nan Pa diverged \(warnings: \['mjWARN_BADCTRL'\]"):
        list(levels)
