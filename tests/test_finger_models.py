"""Every registered finger model honours the finger-model interface (softgrip_env.mjcf.finger_models).

The tests run over the registry, so a new model is checked by adding it there.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from softgrip_env.calibration.fit import FitConfig, SweepCase, fit_actuation, sweeps_from_simulation
from softgrip_env.envs.base import DEFAULT_CTRL_DT_S
from softgrip_env.geometry.gripper import GripperGeometry
from softgrip_env.mjcf import names
from softgrip_env.mjcf.actuation import ActuationParams, default_actuation
from softgrip_env.mjcf.builder import SCENES, build_model, build_spec
from softgrip_env.mjcf.finger_models import registry
from softgrip_env.mjcf.fingers import surface_samples
from softgrip_env.mjcf.queries import GripperQueries

MODELS = registry.names()
SETTLE_S = 3.0
"""Time to settle a free finger under a constant pressure (s): 60 time constants of the 50 ms
pressure lag, and the first bending mode is damped at 0.7 of critical."""


def _settled_bend_rad(model: mujoco.MjModel, pressure_pa: float) -> np.ndarray:
    data = mujoco.MjData(model)
    q = GripperQueries(model)
    data.ctrl[q.pressure_actuator_ids] = pressure_pa
    mujoco.mj_step(model, data, nstep=math.ceil(SETTLE_S / model.opt.timestep))
    return q.bend_angles_rad(data)


def test_the_registry_refuses_an_unknown_model_naming_the_valid_ones():
    with pytest.raises(ValueError, match=r"finger_model='plate' is invalid: valid values are \("):
        registry.get("plate")
    with pytest.raises(ValueError, match="finger_model='plate'"):
        build_model(finger_model="plate")


@pytest.mark.parametrize("finger_model", MODELS)
def test_model_is_registered_under_its_own_name_and_its_timestep_divides_the_control_period(finger_model):
    """The tasks step n whole physics steps per 20 ms control period at the model's default step."""
    model = registry.get(finger_model)
    assert model.name == finger_model
    ratio = DEFAULT_CTRL_DT_S / model.default_timestep_s
    assert abs(ratio - round(ratio)) < 1e-9


@pytest.mark.parametrize("finger_model", MODELS)
def test_default_fitted_file_is_for_the_model(finger_model):
    assert default_actuation(finger_model).finger_model == finger_model


@pytest.mark.parametrize("finger_model", MODELS)
@pytest.mark.parametrize("scene", SCENES)
def test_every_finger_has_the_interface_elements_and_the_models_solver_settings(finger_model, scene):
    """Each finger has its pressure actuator on its bend tendon and a tip site; the model's step and
    tolerance are the compiled options."""
    m = build_model(finger_model=finger_model, scene=scene)
    fm = registry.get(finger_model)
    assert (m.opt.timestep, m.opt.tolerance) == (fm.default_timestep_s, fm.solver_tolerance)
    for i in range(GripperGeometry().n_fingers):
        act = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, names.pressure_actuator(i))
        tendon = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, names.bend_tendon(i))
        assert act >= 0 and tendon >= 0 and m.actuator_trnid[act, 0] == tendon
        assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, names.tip_site(i)) >= 0


@pytest.mark.parametrize("finger_model", MODELS)
def test_tip_body_carries_the_tip_site(finger_model):
    spec = build_spec(finger_model=finger_model, scene="free")
    fm = registry.get(finger_model)
    for i in range(GripperGeometry().n_fingers):
        body = fm.tip_body(spec, i)
        assert body is not None and names.tip_site(i) in [s.name for s in body.sites]


@pytest.mark.parametrize("finger_model", MODELS)
def test_surface_segments_put_the_samples_where_they_are_at_rest(finger_model):
    """At qpos0 the segments carry the surface samples to their own positions in the finger frame
    (to 1 nm: round-off of the frame transforms)."""
    m = build_model(finger_model=finger_model, scene="free")
    q = GripperQueries(m)
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    expected = np.concatenate(surface_samples(q.gripper.finger, q.slice_bounds_m))
    for points in q.surface_points_finger_frame_m(d):
        np.testing.assert_allclose(np.sort(points, axis=0), np.sort(expected, axis=0), atol=1e-9)


@pytest.mark.parametrize("finger_model", MODELS)
def test_bend_tendon_length_is_the_tip_rotation(finger_model):
    """The bend tendon's length, which the affine gain multiplies, is the tip's rotation about the
    finger's -y axis (rad), to 1e-6 rad (the rod's edge constraints are soft at that level)."""
    m = build_model(finger_model=finger_model, scene="free")
    d = mujoco.MjData(m)
    q = GripperQueries(m)
    d.ctrl[q.pressure_actuator_ids] = 40e3
    mujoco.mj_step(m, d, nstep=math.ceil(SETTLE_S / m.opt.timestep))
    for i in range(q.n_fingers):
        r_root = d.site_xmat[q.root_site_ids[i]].reshape(3, 3)
        r_tip = d.site_xmat[q.tip_site_ids[i]].reshape(3, 3)
        rel = r_root.T @ r_tip  # rotation about the finger's y axis
        angle = math.atan2(-rel[0, 2], rel[0, 0])  # about -y, positive closing
        assert q.bend_angles_rad(d)[i] == pytest.approx(angle, abs=1e-6)


@pytest.mark.parametrize("finger_model", MODELS)
def test_gain_and_time_constant_setters_act_like_a_rebuild(finger_model):
    """Writing a doubled moment gain and a new time constant into the compiled model settles to the
    same bend as building with those values (to 1e-9 rad: the same arithmetic)."""
    p = ActuationParams(finger_model=finger_model)
    changed = p.replace(moment_per_pressure_m3=2 * p.moment_per_pressure_m3, pressure_time_constant_s=0.02)
    m = build_model(finger_model=finger_model, scene="free", actuation=p)
    ids = GripperQueries(m).pressure_actuator_ids
    fm = registry.get(finger_model)
    fm.set_moment_gains(m, ids, changed.moment_per_pressure_m3, changed.moment_gain_per_rad_m3)
    fm.set_pressure_time_constant(m, ids, changed.pressure_time_constant_s)
    rebuilt = build_model(finger_model=finger_model, scene="free", actuation=changed)
    np.testing.assert_allclose(_settled_bend_rad(m, 20e3), _settled_bend_rad(rebuilt, 20e3), atol=1e-9)


@pytest.mark.parametrize("finger_model", MODELS)
def test_stiffness_scaling_halves_the_linear_bend_or_is_refused(finger_model):
    """With a linear gain (g1 = 0) the free bend is M L / EI, so twice the stiffness halves it (within
    1 %: the fingers' own weight, whose moment turns with the 0.11 rad bend, adds a small nonlinear
    part; measured 0.2 % for the chain). A model whose stiffness is compiled data refuses with a
    ValueError."""
    p = ActuationParams(finger_model=finger_model)
    m = build_model(finger_model=finger_model, scene="free", actuation=p)
    fm = registry.get(finger_model)
    if not fm.stiffness_in_compiled_model:
        with pytest.raises(ValueError, match="cannot be changed in a compiled model"):
            fm.scale_bending_stiffness(m, 0, 2.0)
        return
    before = _settled_bend_rad(m, 10e3)
    for i in range(GripperGeometry().n_fingers):
        fm.scale_bending_stiffness(m, i, 2.0)
    after = _settled_bend_rad(m, 10e3)
    np.testing.assert_allclose(after, before / 2.0, rtol=0.01)


@pytest.mark.parametrize("finger_model", MODELS)
def test_a_fit_configuration_without_fields_fits_the_models_own_fields(finger_model):
    """FitConfig's default fields are the model's fit_fields, each an ActuationParams field the fit has a
    box for (fit_actuation accepts them: one iteration on a four-pressure free sweep of the model, as
    many points as fields; fewer are refused)."""
    cfg = FitConfig(finger_model=finger_model, max_iter=1)
    assert cfg.fit_fields == registry.get(finger_model).fit_fields
    params = ActuationParams(finger_model=finger_model)
    sweeps = sweeps_from_simulation(params, [SweepCase(spacing_m=None, pressure_pa=np.array([15e3, 30e3, 45e3, 60e3]))])
    result = fit_actuation(sweeps, params, cfg, progress=False)
    assert result.params.finger_model == finger_model
