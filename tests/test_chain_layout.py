"""The chain's hinge layout: where its hinges sit, what a layout-less (legacy) fitted file means, and
what the layout does to the beam it stands for."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

from softgrip_env import paths
from softgrip_env.geometry.finger import FingerGeometry
from softgrip_env.mjcf import names
from softgrip_env.mjcf.actuation import ActuationParams, default_actuation, load_actuation_file
from softgrip_env.mjcf.builder import build_model
from softgrip_env.mjcf.control import set_chamber_pressures
from softgrip_env.mjcf.finger_models.chain import DEFAULT_N_LINKS, HINGE_LAYOUTS, chain_slice_bounds_m
from softgrip_env.mjcf.queries import GripperQueries

FINGER = FingerGeometry()


def _hinge_arc_lengths_m(model: mujoco.MjModel, i: int = 0) -> np.ndarray:
    """Arc length of each of finger ``i``'s hinges below the finger frame's origin at qpos0 (m)."""
    d = mujoco.MjData(model)
    mujoco.mj_kinematics(model, d)
    fb = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, names.finger_body(i))
    R = d.xmat[fb].reshape(3, 3)
    out = []
    for j in range(DEFAULT_N_LINKS):
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, names.hinge(i, j))
        out.append(-(R.T @ (d.xanchor[jid] - d.xpos[fb]))[2])
    return np.array(out)


def test_default_chain_hinges_sit_at_the_midpoints_of_the_chambered_span():
    """Default layout: six hinges at the midpoints of six equal parts of the span from the proximal
    cap's end (2 mm) to the distal cap's start (56 mm): 6.5, 15.5, ..., 51.5 mm; exact to 1e-12 m
    (positions are sums of link offsets)."""
    m = build_model(finger_model="chain", scene="free", actuation=ActuationParams())
    part = (FINGER.distal_cap_start_m - FINGER.proximal_cap_m) / DEFAULT_N_LINKS
    expected = FINGER.proximal_cap_m + (np.arange(DEFAULT_N_LINKS) + 0.5) * part
    np.testing.assert_allclose(_hinge_arc_lengths_m(m), expected, atol=1e-12)


def test_a_chain_file_without_a_layout_keeps_the_hinges_at_its_links_starts():
    """chain_v3.json (the v0 tasks' file) predates the layout: it loads as "segment_start", hinges at
    j L / 6 and no root piece, so the v0 tasks' fingers are the ones they were defined with."""
    doc = json.loads((paths.fitted_dir() / "chain_v3.json").read_text())
    assert "hinge_layout" not in doc["params"]
    p = load_actuation_file(paths.fitted_dir() / "chain_v3.json")
    assert p.hinge_layout == "segment_start"
    m = build_model(finger_model="chain", scene="free", actuation=p)
    np.testing.assert_allclose(_hinge_arc_lengths_m(m), np.arange(DEFAULT_N_LINKS) * FINGER.length_m / 6, atol=1e-12)
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, names.chain_root_body(0)) == -1


@pytest.mark.parametrize("layout", HINGE_LAYOUTS)
def test_the_finger_mass_is_the_same_whatever_the_layout(layout):
    """The slices partition the ribbed mesh: the chain's bodies (root piece included) carry the
    finger's whole mass, to 1e-9 relative (mesh mass sums)."""
    from softgrip_env.geometry import ribbed_mesh
    from softgrip_env.mjcf.fingers import SILICONE_DENSITY_KG_M3

    m = build_model(finger_model="chain", scene="free", actuation=ActuationParams(hinge_layout=layout))
    fb = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, names.finger_body(0))
    in_finger = [b for b in range(m.nbody) if b != fb and _descends(m, b, fb)]
    assert m.body_mass[in_finger].sum() == pytest.approx(ribbed_mesh(FINGER).volume * SILICONE_DENSITY_KG_M3, rel=1e-9)


def _descends(m: mujoco.MjModel, b: int, ancestor: int) -> bool:
    while b > 0:
        if b == ancestor:
            return True
        b = m.body_parentid[b]
    return False


def test_midpoint_hinges_deflect_the_tip_like_a_beam_under_a_uniform_moment():
    """Small uniform moment, no gravity: a continuous beam over the span deflects ``M l^2 / (2 EI)``
    at the span's end and carries that on to the tip with the rigid distal cap; midpoint hinges
    give the beam's angle and deflection exactly at small bends (sum of (k - 1/2) = n^2 / 2), hinges
    at the links' starts 17 % more (21 against 18 link lengths squared). Tolerance 1 % relative:
    second-order terms of the 2.5 mrad bend and the settling."""
    small_pa = 500.0
    results = {}
    for layout in HINGE_LAYOUTS:
        p = ActuationParams(hinge_layout=layout, moment_gain_per_rad_m3=0.0)
        m = build_model(finger_model="chain", scene="free", actuation=p)
        m.opt.gravity[:] = 0.0
        d = mujoco.MjData(m)
        q = GripperQueries(m)
        mujoco.mj_forward(m, d)
        rest = q.tip_positions_finger_frame_m(d)
        set_chamber_pressures(m, d, small_pa, q)
        for _ in range(300):
            mujoco.mj_step(m, d)
        moment = p.moment_per_pressure_m3 * small_pa
        bounds = chain_slice_bounds_m(FINGER, DEFAULT_N_LINKS, layout)
        start = bounds[1] - 0.5 * (bounds[2] - bounds[1]) if layout == "chamber_midpoint" else 0.0
        span = FINGER.length_m - start if layout == "segment_start" else FINGER.distal_cap_start_m - start
        theta = moment * span / p.bending_stiffness_n_m2
        # beam over [start, start + span], then rigid to the tip (the tip point's depth below the
        # span's end is the rest of the finger)
        beam_dx = moment * span**2 / (2 * p.bending_stiffness_n_m2) + theta * (FINGER.length_m - start - span)
        results[layout] = (q.tip_positions_finger_frame_m(d) - rest)[0, 0] / beam_dx
    assert results["chamber_midpoint"] == pytest.approx(1.0, rel=0.01)
    assert results["segment_start"] == pytest.approx(21 / 18, rel=0.01)


def test_hinge_layout_is_validated_and_only_for_the_chain():
    with pytest.raises(ValueError, match=r"hinge_layout='middle' is invalid: valid values are"):
        ActuationParams(hinge_layout="middle")
    with pytest.raises(ValueError, match=r"hinge_layout='segment_start' is invalid for finger_model='rod'"):
        ActuationParams(finger_model="rod", hinge_layout="segment_start")
    assert "hinge_layout" not in ActuationParams(finger_model="rod").to_dict()
    assert ActuationParams().hinge_layout == HINGE_LAYOUTS[0]


def test_the_default_chain_fit_uses_the_default_layout():
    assert default_actuation("chain").hinge_layout == HINGE_LAYOUTS[0]
