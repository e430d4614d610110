"""The ball pulled up out of a grasp: the FEM's prescribed ball translation, the shipped record, and
the MuJoCo fingers' response to the same load."""

from __future__ import annotations

import csv
import json
from dataclasses import replace

import numpy as np
import pytest

from softgrip_env import paths
from softgrip_env.experiments import pull_out as mj_pull
from softgrip_env.experiments.validation import pull_out_path, report_markdown, run_validation
from softgrip_env.mjcf.actuation import default_actuation

SHIPPED = pull_out_path()


def test_a_prescribed_ball_translation_is_the_ball_moved_when_there_is_no_friction():
    """Frictionless, a bonded ball translated by ``ball_offset_m`` loads the finger exactly as the same
    ball placed there: residual equal to 1e-12 relative (the same arithmetic up to one addition)."""
    from softgrip_env.fem.contact import SphereContactLaw
    from softgrip_env.fem.mesh import build_finger_mesh
    from softgrip_env.fem.model import FingerModel
    from softgrip_env.geometry.finger import FingerGeometry
    from softgrip_env.materials import KE_575_U

    mesh = build_finger_mesh(FingerGeometry(), "coarse")
    # a ball placed so that it overlaps the straight finger's inner face by 0.2 mm near the tip
    centre = np.array([0.025 - 0.0002, 0.0, -0.05])
    law = SphereContactLaw(
        center_m=centre,
        radius_m=0.025,
        normal_penalty_pa_m=3.5e10,
        tangential_penalty_pa_m=3.5e10,
        friction_coefficient=0.0,
    )
    lift = np.array([0.0, 0.0, 0.4e-3])
    moved = FingerModel(mesh, KE_575_U, replace(law, center_m=centre + lift))
    offset = FingerModel(mesh, KE_575_U, law)
    offset.ball_offset_m = lift
    u = np.zeros(offset.n_free)
    a = moved.evaluate(u, 10e3, moved.initial_contact_state(), tangent=False)
    b = offset.evaluate(u, 10e3, offset.initial_contact_state(), tangent=False)
    assert a.contact.active and b.contact.active
    np.testing.assert_allclose(b.residual, a.residual, rtol=1e-12, atol=1e-12 * np.abs(a.residual).max())


def _rows():
    with SHIPPED.open(newline="") as fh:
        return list(csv.DictReader(fh))


def test_the_shipped_grasp_is_the_static_ball_sweeps_40_kpa_state():
    """The record closes the grasp along the static-ball sweep's own 5 kPa steps, so its first row
    (lift 0) is that sweep's 40 kPa row: tip and contact force to the sweep CSV's 7 significant
    figures (5e-7 relative)."""
    grasp = _rows()[0]
    with (paths.sweeps_dir() / "ball_rs30.csv").open(newline="") as fh:
        (sweep,) = [r for r in csv.DictReader(fh) if float(r["pressure_kpa"]) == 40.0]
    assert float(grasp["lift_mm"]) == 0.0 and float(grasp["pressure_kpa"]) == 40.0
    for a, b in (("tip_dx_mm", "tip_dx_mm"), ("tip_dz_mm", "tip_dz_mm"), ("contact_force_n", "contact_force_n")):
        assert float(grasp[a]) == pytest.approx(float(sweep[b]), rel=5e-7), a


def test_friction_holds_the_ball_against_the_pull_in_the_fem():
    """Once the ball moves up, the finger is dragged up (contact force on it has fz > 0) while it
    keeps pressing inward (fx < 0, the force of the ball pushing it out), at every lift; the
    holding force is a Coulomb force, so it cannot exceed mu times the contact force's magnitude."""
    mu = json.loads(SHIPPED.with_suffix(".json").read_text())["config"]["grasp"]["friction_coefficient"]
    for r in _rows()[1:]:
        fz, fx, f = float(r["contact_fz_n"]), float(r["contact_fx_n"]), float(r["contact_force_n"])
        assert 0.0 < fz <= mu * f and fx < 0.0, r


def test_a_malformed_record_is_refused(tmp_path):
    path = tmp_path / "pull.csv"
    path.write_text(SHIPPED.read_text())
    side = json.loads(SHIPPED.with_suffix(".json").read_text())
    side["format"] = "something else"
    path.with_suffix(".json").write_text(json.dumps(side))
    with pytest.raises(ValueError, match="format='something else' is not"):
        mj_pull.read_pull_out(path)


def test_mujoco_fingers_hold_a_pulled_ball_by_a_force_that_grows_with_the_pull_speed(monkeypatch):
    """MuJoCo's soft contacts let a sticking contact slip slowly (its documented slow slippage), so the
    fingers' holding force is a rate-dependent drag rather than the FEM's Coulomb limit: pulled ten
    times faster, the chain holds the ball more than twice as hard (measured 0.009 against 0.030 N
    at 2 mm). The inward force, set by the pressure, stays within 10 % of the FEM's."""
    record = mj_pull.read_pull_out(SHIPPED)
    slow = mj_pull.simulate_pull_out(record, default_actuation("chain"))
    monkeypatch.setattr(mj_pull, "PULL_SPEED_M_S", 10 * mj_pull.PULL_SPEED_M_S)
    fast = mj_pull.simulate_pull_out(record, default_actuation("chain"))
    assert fast[-1, 2] > 2.0 * slow[-1, 2] > 0.0
    assert slow[1:, 0] == pytest.approx(record.contact_force_n[1:, 0], rel=0.10)


def test_the_validation_reports_the_pull_out_for_every_model_with_its_verdict():
    """The report's pull-out table holds every model, and a verdict that follows from its numbers."""
    result = run_validation(finger_models=("chain", "rod"))
    assert [r["finger_model"] for r in result["pull_out"]] == ["chain", "rod"]
    for r in result["pull_out"]:
        fem, mod = np.array(r["contact_fz_n"]["fem"]), np.array(r["contact_fz_n"]["model"])
        tol = np.maximum(0.10 * np.abs(fem), 0.01)
        assert r["contact_force"]["pass"] == bool(np.all(np.abs(mod - fem) <= tol))
        assert r["peak_pull_force_n"]["fem"] == pytest.approx(fem.max())
    text = report_markdown(result)
    assert "ball pulled up out of a 40 kPa grasp" in text and SHIPPED.name not in result["missing_sweeps"]


def test_lifts_are_validated_by_name():
    from softgrip_env.fem.pull_out import PullOutConfig, shipped_pull_out_config

    grasp = shipped_pull_out_config("coarse").grasp
    with pytest.raises(ValueError, match=r"lifts_m=\(0.002, 0.001\) is invalid"):
        PullOutConfig(grasp, lifts_m=(0.002, 0.001))
    with pytest.raises(ValueError, match="lifts_m=.* is invalid"):
        PullOutConfig(grasp, lifts_m=(0.02,))
