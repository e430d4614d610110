"""The paper's lifting-ball case as the paper ran it: the ball free on the plate, the mount fixed.

Cost: about 8 s (four short chain and rod runs without video). ``softgrip lift`` itself is run end to
end in test_commands_end_to_end.py.
"""

from __future__ import annotations

import csv

import mujoco
import numpy as np
import pytest

from softgrip_env import units
from softgrip_env.experiments.free_ball import FreeBallConfig, fem_reference, fem_sweep_path, run_free_ball
from softgrip_env.mjcf import names
from softgrip_env.mjcf.builder import build_model


def _short(**kw) -> FreeBallConfig:
    return FreeBallConfig(render=False, ramp_s=0.8, hold_s=1.0, **kw)


def test_the_free_ball_scene_has_no_mount_joint_and_a_free_ball():
    m = build_model(scene="free_ball")
    mount = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, names.MOUNT)
    ball = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, names.BALL)
    assert m.body_jntnum[mount] == 0 and mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, names.MOUNT_LIFT) < 0
    assert m.body_jntnum[ball] == 1 and m.jnt_type[m.body_jntadr[ball]] == mujoco.mjtJoint.mjJNT_FREE


@pytest.mark.parametrize("finger_model", ["chain", "rod"])
def test_a_resting_steel_ball_sinks_less_than_50_um_into_the_plate(finger_model):
    """The stiff plate contact of the scene: under its 5 N weight the ball settles less than 0.05 mm
    into the plate (MuJoCo's default impedance lets it sink 0.37 mm, more than the fingers lift it)."""
    res = run_free_ball(_short(finger_model=finger_model, gravity=True, pressure_pa=0.0), progress=False)
    assert 0.0 < res.seated_sink_m < 0.05 * units.MM


@pytest.mark.parametrize("finger_model", ["chain", "rod"])
def test_without_gravity_only_the_fingers_move_the_ball_and_they_lift_it_at_20_kpa(finger_model):
    """The paper's static case at 20 kPa, RS 30 mm: the ball does not move before a finger touches it,
    and at the end the plate carries nothing and the ball has risen."""
    res = run_free_ball(_short(finger_model=finger_model), progress=False)
    untouched = res.contact_force_n.sum(axis=1) == 0.0
    assert untouched[0] and np.all(np.abs(res.ball_disp_m[untouched]) < 1e-9)  # 1 nm: round-off of a free body
    assert res.summary["lifted"] and res.summary["ball_rise_mm"] > 0.0
    assert res.summary["ball_plate_force_n"] == 0.0


def test_with_gravity_the_plate_and_the_fingers_carry_the_balls_weight():
    """Static equilibrium at the end of the hold (the ball creeps at under 10 um/s, the soft-friction
    creep the builder's impratio keeps small): the plate's normal force
    plus the fingers' vertical contact forces on the ball equal its weight within 0.1 % (the ball's
    remaining acceleration and the solver's tolerance are far below that)."""
    res = run_free_ball(_short(gravity=True, pressure_pa=40e3), progress=False)
    m = build_model(scene="free_ball")
    weight = float(m.body_mass[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, names.BALL)]) * 9.81
    assert res.final_ball_speed_m_s < 1e-5
    assert res.fingers_lift_force_n[-1] > 0.0  # at 40 kPa the fingers reach under the equator
    assert res.ball_plate_force_n[-1] + res.fingers_lift_force_n[-1] == pytest.approx(weight, rel=1e-3)


def test_the_fem_reference_between_two_sweep_rows_is_their_linear_interpolation():
    path = fem_sweep_path(0.030, gravity=False)
    with path.open(newline="") as fh:
        rows = {float(r["pressure_kpa"]): r for r in csv.DictReader(fh)}
    mid = fem_reference(FreeBallConfig(pressure_pa=22.5e3, render=False))
    expected = 0.5 * (float(rows[20.0]["ball_rise_mm"]) + float(rows[25.0]["ball_rise_mm"]))
    assert mid["ball_rise_mm"] == pytest.approx(expected, rel=1e-12)
    assert mid["pressure_note"].startswith("interpolated")
