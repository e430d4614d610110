"""The FEM self-weight record and the droop residual that the chain fit adds from it."""

from __future__ import annotations

import json

import numpy as np
import pytest

from softgrip_env import paths
from softgrip_env.calibration.data import SweepFormatError, read_self_weight, read_sweep
from softgrip_env.calibration.fit import FitConfig, SimulatedSweep, _residual_scales, residual_vector
from softgrip_env.geometry.finger import FingerGeometry
from softgrip_env.mjcf.actuation import default_actuation
from softgrip_env.mjcf.finger_models import registry
from softgrip_env.sweep_format import SELF_WEIGHT_FILE

SHIPPED = paths.sweeps_dir() / SELF_WEIGHT_FILE


def test_the_shipped_self_weight_record_is_what_the_fem_gives_now():
    """Solved again on its mesh level with today's FEM, material and geometry, the hanging finger's
    tip moves as the shipped record says, to 1e-9 relative (Newton converged to |R|/|f| 1e-8 from
    the same start: the same iterations give the same bits up to BLAS summation order)."""
    from softgrip_env.fem.mesh import build_finger_mesh
    from softgrip_env.fem.model import FingerModel
    from softgrip_env.fem.self_weight import solve_self_weight
    from softgrip_env.materials import KE_575_U

    doc = json.loads(SHIPPED.read_text())
    assert doc["config"]["mesh_level"] == "default"
    res = solve_self_weight(FingerModel(build_finger_mesh(FingerGeometry(), "default"), KE_575_U))
    np.testing.assert_allclose(res.tip_disp_m, doc["tip_disp_m"], rtol=1e-9, atol=1e-15)


def test_the_finger_hangs_inward_and_stretches():
    """The record's physics: the eccentric weight curls the finger towards the gripper axis (dx > 0)
    and its weight stretches it (dz < 0), by about a millimetre and a quarter of one."""
    tip = read_self_weight(SHIPPED).tip_disp_m
    assert 0.5e-3 < tip[0] < 2e-3 and -0.5e-3 < tip[2] < 0 and tip[1] == 0.0


@pytest.mark.parametrize(
    "edit, match",
    [
        (lambda d: d.update(format="something else"), "format='something else' is not"),
        (lambda d: d.update(tip_disp_m=[0.001, 0.0]), "tip_disp_m=.* is invalid"),
        (lambda d: d.update(tip_disp_m=[0.946, 0.0, -0.244]), "tip_disp_m=.* is invalid: valid values are 3 finite"),
    ],
)
def test_a_malformed_self_weight_record_is_refused_by_name(tmp_path, edit, match):
    doc = json.loads(SHIPPED.read_text())
    edit(doc)
    path = tmp_path / "self_weight.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(SweepFormatError, match=match):
        read_self_weight(path)


def test_the_droop_rows_are_the_weighted_droop_error_in_tip_units():
    """residual_vector with a self-weight target: the sweeps' rows unchanged, then two rows,
    ``droop_weight * (model - FEM) / tip scale`` for dx and dz, from the extra simulated entry."""
    sweeps = [read_sweep(paths.sweeps_dir() / "free.csv")]
    target = read_self_weight(SHIPPED)
    cfg = FitConfig(finger_model="chain")
    sim = SimulatedSweep(tip_disp_m=sweeps[0].tip_disp_m + 1e-4, contact_force_n=np.zeros(len(sweeps[0].pressure_pa)))
    droop = SimulatedSweep(tip_disp_m=np.array([[1.2e-3, 0.0, -0.3e-3]]), contact_force_n=np.zeros(1))
    plain = residual_vector(sweeps, [sim], cfg)
    with_droop = residual_vector(sweeps, [sim, droop], cfg, self_weight=target)
    tip_scale, _ = _residual_scales(sweeps, cfg)
    np.testing.assert_array_equal(with_droop[:-2], plain)
    expected = cfg.droop_weight * (np.array([1.2e-3, -0.3e-3]) - target.tip_disp_m[[0, 2]]) / tip_scale
    np.testing.assert_allclose(with_droop[-2:], expected, rtol=1e-12)


def test_the_shipped_chain_fit_records_the_droop_it_matched():
    """The chain's default fitted file names the record (file and SHA-256) and its model droops
    within 20 % of it (issue 12's bar), as the file records."""
    doc = json.loads((paths.fitted_dir() / registry.get("chain").default_fitted_file).read_text())
    target = read_self_weight(SHIPPED)
    assert doc["self_weight"]["file"] == SHIPPED.name and doc["self_weight"]["sha256"] == target.sha256
    model = np.array([doc["self_weight"]["model_tip_mm"]["dx"], doc["self_weight"]["model_tip_mm"]["dz"]])
    fem = target.tip_disp_m[[0, 2]] * 1e3
    assert np.linalg.norm(model) == pytest.approx(np.linalg.norm(fem), rel=0.20)
    assert doc["fit"]["droop_weight"] == FitConfig().droop_weight
    assert default_actuation("chain").source == f"fitted: {registry.get('chain').default_fitted_file}"


def test_calibrate_refuses_a_malformed_self_weight_record_before_fitting(tmp_path):
    """``softgrip calibrate --self-weight`` reads the record before any simulation: a record of the
    wrong format is refused naming the flag, and no fitted file is written."""
    import argparse

    from softgrip_env.calibration import command

    bad = tmp_path / "self_weight.json"
    bad.write_text(json.dumps({"format": "not a record", "tip_disp_m": [0.001, 0.0, -0.0002]}))
    out = tmp_path / "fit.json"
    args = argparse.Namespace(
        sweep=[paths.sweeps_dir() / "free.csv"], finger_model="chain", out=out, fields="", initial=None, self_weight=bad
    )
    with pytest.raises(ValueError, match="--self-weight: .*format='not a record'.*no fitted file was written"):
        command.run_from_args(args)
    assert not out.exists()
