"""The fluid-filled fingertip pad: it builds everywhere, is named, touches the ball, follows the fitted
law in the plate rig and in the grasp, stiffens with initial pressure, and refuses bad inputs."""

from __future__ import annotations

import dataclasses
import json
import math
import re

import mujoco
import numpy as np
import pytest

from softgrip_env.calibration.fingertip_pad_files import (
    SHIPPED_INITIAL_PRESSURES_PA,
    fitted_pad_name,
    fitted_pad_path,
    load_fitted_pad,
)
from softgrip_env.calibration.fingertip_pad_fit import (
    PadFitConfig,
    PadFitError,
    PlateRig,
    analytic_deflections_m,
    fit_fingertip_pad,
)
from softgrip_env.cli import main as cli_main
from softgrip_env.geometry.gripper import GripperGeometry
from softgrip_env.mjcf import names
from softgrip_env.mjcf.builder import DEFAULT_TIMESTEP_S, SCENES, build_model, build_spec
from softgrip_env.mjcf.control import set_chamber_pressures
from softgrip_env.mjcf.finger_models.chain import DEFAULT_N_LINKS
from softgrip_env.mjcf.fingers import FINGER_CONAFFINITY, FINGER_CONTYPE
from softgrip_env.mjcf.fingertip_pad import (
    FingertipPad,
    add_fingertip_pads,
    contact_inverse_weight,
    load_fingertip_pad,
)
from softgrip_env.mjcf.names import pad_geom, pad_visual, rod_cap_body
from softgrip_env.mjcf.queries import GripperQueries
from softgrip_env.units import MM

FINGER_MODELS = ("chain", "rod")
GRASP_PRESSURE_PA = 50e3
HOLD_S = 2.0
MAX_INVERSE_WEIGHT_DRIFT = 0.075
"""Bound on the pad contact's inverse-weight drift from qpos0 to a grasp (see the grasp-force test)."""


@pytest.fixture(scope="module")
def pad() -> FingertipPad:
    return load_fitted_pad(10e3)


def _fitted_doc(p1_pa: float) -> dict:
    return json.loads(fitted_pad_path(p1_pa).read_text())


def _config_from_doc(doc: dict) -> PadFitConfig:
    a = doc["analytic_model"]
    return PadFitConfig(
        initial_pressure_pa=a["initial_pressure_pa"],
        radius_m=a["radius_m"],
        wall_thickness_m=a["wall_thickness_m"],
        length_m=a["length_m"],
        young_modulus_pa=a["young_modulus_pa"],
        max_load_n=doc["load_range_n"][1],
        n_loads=doc["n_loads"],
        timestep_s=doc["rig"]["timestep_s"],
    )


def _pad_ball_contacts(model, data, queries):
    """(finger, normal force N, penetration m, contact index) of every pad-ball contact."""
    pads = {mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, pad_geom(i)): i for i in range(queries.n_fingers)}
    out, f6 = [], np.zeros(6)
    for k in range(data.ncon):
        g1, g2 = data.contact[k].geom
        other = g2 if g1 == queries.ball_geom_id else g1 if g2 == queries.ball_geom_id else -1
        if other in pads:
            mujoco.mj_contactForce(model, data, k, f6)
            out.append((pads[other], f6[0], -data.contact[k].dist, k))
    return out


def _hold(model, pressure_pa: float):
    data = mujoco.MjData(model)
    q = GripperQueries(model)
    set_chamber_pressures(model, data, pressure_pa, q)
    for _ in range(int(round(HOLD_S / model.opt.timestep))):
        mujoco.mj_step(model, data)
    return data, q


@pytest.mark.parametrize("finger_model", FINGER_MODELS)
@pytest.mark.parametrize("scene", SCENES)
def test_pad_compiles_in_every_model_and_scene_with_named_pad_geoms(finger_model, scene, pad):
    """Every finger carries a named pad ellipsoid with the finger's collision bits, priority 1 and
    the pad's solimp; no geom is unnamed."""
    m = build_model(finger_model=finger_model, scene=scene, fingertip_pad=pad)
    for i in range(GripperGeometry().n_fingers):
        g = m.geom(pad_geom(i))
        assert g.type[0] == mujoco.mjtGeom.mjGEOM_ELLIPSOID
        assert (g.contype[0], g.conaffinity[0], g.priority[0]) == (FINGER_CONTYPE, FINGER_CONAFFINITY, 1)
        np.testing.assert_allclose(g.solimp, pad.solimp, rtol=1e-12)
        assert m.geom(pad_visual(i)).contype[0] == 0
    assert all(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, k) for k in range(m.ngeom))


@pytest.mark.parametrize("finger_model", FINGER_MODELS)
def test_pad_mass_is_added_to_the_tip_body(finger_model, pad):
    """The tip body gets heavier by exactly the pad's fluid and wall mass."""
    tip = names.link_body(0, DEFAULT_N_LINKS - 1) if finger_model == "chain" else rod_cap_body(0)
    bare = build_model(finger_model=finger_model, scene="free")
    padded = build_model(finger_model=finger_model, scene="free", fingertip_pad=pad)
    added = padded.body(tip).mass[0] - bare.body(tip).mass[0]
    assert added == pytest.approx(pad.mass_kg, rel=1e-12)


@pytest.mark.parametrize("finger_model", FINGER_MODELS)
def test_pads_clear_the_ball_with_the_fingers_open(finger_model):
    """At zero chamber pressure the thickest shipped pad (highest initial pressure) does not touch
    the ball at the closest paper spacing, RS 30 mm (the default)."""
    thickest = load_fitted_pad(max(SHIPPED_INITIAL_PRESSURES_PA))
    m = build_model(finger_model=finger_model, scene="static_ball", fingertip_pad=thickest)
    data, q = _hold(m, 0.0)
    assert _pad_ball_contacts(m, data, q) == []


@pytest.mark.parametrize("finger_model", FINGER_MODELS)
def test_every_pad_presses_the_ball_when_the_fingers_close(finger_model, pad):
    """Static ball, 50 kPa: each finger's pad touches the ball with a positive normal force."""
    m = build_model(finger_model=finger_model, scene="static_ball", fingertip_pad=pad)
    data, q = _hold(m, GRASP_PRESSURE_PA)
    contacts = _pad_ball_contacts(m, data, q)
    assert sorted(i for i, *_ in contacts) == list(range(q.n_fingers))
    assert all(force > 0.0 for _, force, *_ in contacts)


@pytest.mark.parametrize("finger_model", FINGER_MODELS)
def test_grasp_force_follows_the_fitted_law_up_to_the_inverse_weight_drift(finger_model, pad):
    """In the 50 kPa static grasp the pad-ball force equals the fitted law at the contact's
    penetration, scaled by MuJoCo's inverse weight at qpos0 (where the builder measured it) over
    the one in the grasp (measured here), within 0.2 % for the grasp not being exactly at rest
    after 2 s. The inverse weight's drift from qpos0 must stay below 7.5 %: calibration/fingertip_pad.md
    measures at most 5.0 % (rod, 60 kPa, 20 kPa pad), and a larger one would mean the qpos0
    measurement no longer stands for the grasp."""
    m = build_model(finger_model=finger_model, scene="static_ball", fingertip_pad=pad)
    data, q = _hold(m, GRASP_PRESSURE_PA)
    for i, force, pen, k in _pad_ball_contacts(m, data, q):
        weight_qpos0 = -m.geom(pad_geom(i)).solref[0] / pad.contact_stiffness_n_per_m
        drift = contact_inverse_weight(m, data, k) / weight_qpos0 - 1.0
        assert abs(drift) < MAX_INVERSE_WEIGHT_DRIFT
        law = float(pad.static_force_n(pen))
        assert force == pytest.approx(law / (1.0 + drift), rel=2e-3)


PAD_MAX_ABS_ERROR_M = 5e-6
"""Bound on |MuJoCo - analytic| pad deflection at every fitted load: 0.4 % of the 1.3-1.4 mm
deflection at the full 20 N load and 1/150 of the pad's 0.75 mm wall, so the law is followed to well
below the size of anything it is asked to resolve (calibration/fingertip_pad.md measures 4.4 um at
most, 0 kPa pad at 0.035 N)."""
PAD_MAX_REL_ERROR = 0.02
"""Bound on the relative deflection error from the second fitted load (0.14 N) up: a fifth of the
validation's 10 % contact-force threshold, so the pad law uses little of the grasp's force budget.
At the smallest load (0.035 N, deflection 0.02-0.14 mm) only the absolute bound applies: there a few
micrometres are several percent (calibration/fingertip_pad.md measures 1.1 % at most from 0.14 N on)."""


@pytest.mark.parametrize("p1_pa", SHIPPED_INITIAL_PRESSURES_PA)
def test_fitted_law_reproduces_the_analytic_deflection_within_fixed_bounds(p1_pa):
    """Re-simulating the plate rig with the shipped law gives deflections within 5 um of the analytic
    model (recomputed here) at every fitted load, and within 2 % from 0.14 N up (bounds above, fixed
    rather than read from the file, so a worse refit fails)."""
    doc = _fitted_doc(p1_pa)
    pad = load_fingertip_pad(fitted_pad_path(p1_pa))
    cfg = _config_from_doc(doc)
    loads = np.array([row["load_n"] for row in doc["table"]])
    analytic = analytic_deflections_m(cfg, loads)
    rig = PlateRig(pad, loads, timestep_s=cfg.timestep_s)
    simulated = rig.equilibrium_penetrations_m(pad, analytic)
    err = simulated - analytic
    assert np.abs(err).max() <= PAD_MAX_ABS_ERROR_M, (p1_pa, np.abs(err).max())
    above = loads >= 0.1
    assert above.sum() == len(loads) - 1  # every load but the smallest, 0.035 N
    rel = np.abs(err[above] / analytic[above])
    assert rel.max() <= PAD_MAX_REL_ERROR, (p1_pa, rel.max())


def test_rig_refuses_a_contact_that_involves_no_pad(pad):
    """A contact the rig cannot assign to one of its pads raises PadFitError rather than being
    counted into a pad's force (here the rig is told it has no pad geoms)."""
    loads = np.array([1.0, 2.0])
    rig = PlateRig(pad, loads, timestep_s=DEFAULT_TIMESTEP_S["chain"])
    rig._pad_of_geom = {}
    with pytest.raises(PadFitError, match="not between one pad and the plate"):
        rig.equilibrium_penetrations_m(pad, np.full(len(loads), 0.5 * pad.radius_m))


def test_higher_initial_pressure_gives_a_stiffer_pad():
    """The paper's trend in MuJoCo: at every fitted load within the paper's load range, the shipped
    pads' rig deflection falls as the initial pressure rises. The paper's range, 0.5 N/mm on its
    R = 10 mm finger, is scaled to the pad by R (the model is scale-free at fixed t/R) and times the
    pad's length; above it the analytic model itself reverses the trend (calibration/fingertip_pad.md)."""
    pressures = sorted(SHIPPED_INITIAL_PRESSURES_PA)
    shape = load_fitted_pad(pressures[0])
    paper_max_load_n = 0.5 / MM * (shape.radius_m / (10.0 * MM)) * shape.length_m
    loads = np.array([row["load_n"] for row in _fitted_doc(pressures[0])["table"]])
    loads = loads[loads <= paper_max_load_n]
    deflections = []
    for p1 in pressures:
        pad = load_fitted_pad(p1)
        rig = PlateRig(pad, loads, timestep_s=_fitted_doc(p1)["rig"]["timestep_s"])
        deflections.append(rig.equilibrium_penetrations_m(pad, np.full(len(loads), 0.5 * pad.radius_m)))
    assert np.all(np.diff(np.array(deflections), axis=0) < 0.0)


def test_shipped_files_are_named_by_their_initial_pressure():
    """Each shipped file holds the pad for the pressure written in its name (kPa, read back from the name)."""
    for p1 in SHIPPED_INITIAL_PRESSURES_PA:
        name = fitted_pad_path(p1).name
        match = re.fullmatch(r"fingertip_pad_(\d+(?:\.\d+)?)kpa\.json", name)
        assert match is not None, name
        assert float(match.group(1)) * 1e3 == pytest.approx(p1, rel=1e-12)  # the name's kPa, in Pa
        assert load_fitted_pad(p1).initial_pressure_pa == p1


_GOOD = {
    "initial_pressure_pa": 10e3,
    "young_modulus_pa": 1e6,
    "inflated_depth_m": 4.0e-3,
    "fluid_area_m2": 24e-6,
    "contact_stiffness_n_per_m": 700.0,
    "impedance_min": 0.6,
    "impedance_max": 0.95,
    "impedance_width_m": 1e-3,
    "impedance_midpoint": 0.5,
    "impedance_power": 2.0,
}


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("radius_m", 0.0),
        ("radius_m", -1e-3),
        ("radius_m", math.nan),
        ("wall_thickness_m", 0.0),
        ("wall_thickness_m", 3.75e-3),
        ("length_m", -0.02),
        ("initial_pressure_pa", -1.0),
        ("initial_pressure_pa", 1e6),
        ("young_modulus_pa", 0.0),
        ("inflated_depth_m", 1e-3),
        ("fluid_area_m2", 1e-6),
        ("contact_stiffness_n_per_m", 0.0),
        ("contact_stiffness_n_per_m", math.inf),
        ("impedance_min", 0.0),
        ("impedance_max", 1.0),
        ("impedance_width_m", 0.0),
        ("impedance_midpoint", 1.0),
        ("impedance_power", 0.5),
        ("damping_ratio", 0.0),
        ("fluid_density_kg_m3", -1.0),
    ],
)
def test_bad_pad_values_raise_value_error_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        FingertipPad(**{**_GOOD, field: value})


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("initial_pressure_pa", -5.0),
        ("radius_m", 0.0),
        ("wall_thickness_m", 5e-3),
        ("max_load_n", 0.0),
        ("max_load_n", 30.0),
        ("n_loads", 3),
        ("timestep_s", math.nan),
    ],
)
def test_bad_fit_config_raises_value_error_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        PadFitConfig(**{field: value})


@pytest.mark.parametrize(("field", "value"), [("radius_m", 5e-3), ("length_m", 0.03)])
def test_pad_that_does_not_fit_the_tip_raises_value_error_naming_the_field(field, value):
    """A pad longer than the finger's width, or wider than the tip segment's inner face, is refused."""
    big = FingertipPad(**{**_GOOD, "wall_thickness_m": 1e-3, "inflated_depth_m": 6e-3, "fluid_area_m2": 60e-6})
    big = dataclasses.replace(big, **{field: value})
    spec = build_spec(finger_model="chain", scene="free")
    with pytest.raises(ValueError, match=field):
        add_fingertip_pads(spec, GripperGeometry(), big, finger_model="chain")


def test_load_fingertip_pad_refuses_a_file_that_is_not_a_pad(tmp_path):
    path = tmp_path / "other.json"
    path.write_text(json.dumps({"format": "something else", "pad": {}}))
    with pytest.raises(ValueError, match="not a"):
        load_fingertip_pad(path)


def test_fit_command_never_overwrites_an_existing_file(tmp_path):
    """An existing target makes the command fail before fitting, leaving the file as it was."""
    target = tmp_path / fitted_pad_name(10e3)
    target.write_text("keep")
    rc = cli_main(["fit-fingertip-pad", "--initial-pressure-kpa", "10", "--out-dir", str(tmp_path)])
    assert rc == 2 and target.read_text() == "keep"


def test_fit_on_a_coarse_load_set_matches_the_analytic_curve_to_a_micrometre():
    """A fresh fit end to end (6 loads, 10 kPa) lands within 1 um of the analytic deflections,
    the accuracy calibration/fingertip_pad.md reports for the pads with initial pressure (under
    0.1 % of the 1.36 mm deflection at the top load)."""
    result = fit_fingertip_pad(PadFitConfig(n_loads=6, max_iter=30))
    assert result.error_summary()["max_abs_m"] < 1e-6


@pytest.mark.parametrize("field", ["young_modulus_pa", "wall_thickness_m"])
def test_a_subnormal_pad_value_is_refused_by_its_own_field_with_a_non_empty_range(field):
    """5e-324 (the smallest float) once made the initial-pressure bound underflow to the empty
    range [0, 0) and blamed initial_pressure_pa; it is refused by the field itself."""
    import dataclasses

    from softgrip_env.calibration.fingertip_pad_files import fitted_pad_path
    from softgrip_env.mjcf.fingertip_pad import load_fingertip_pad

    pad = load_fingertip_pad(fitted_pad_path(10e3))
    with pytest.raises(ValueError, match=rf"^{field}=5e-324 is invalid: valid range is \[") as info:
        dataclasses.replace(pad, **{field: 5e-324})
    assert "[0, 0)" not in str(info.value)
