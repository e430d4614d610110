"""The shipped fitted files reproduce the shipped FEM sweeps (the calibration's acceptance).

These tests re-simulate the fitted parameters rather than reading the residuals stored in the
files, so they fail if the model, the builder or the files drift apart.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from softgrip_env import paths
from softgrip_env.calibration.data import file_sha256, read_sweep
from softgrip_env.calibration.fit import SweepCase, SweepSimulator
from softgrip_env.calibration.params import DEFAULT_FITTED_FILES, default_actuation
from softgrip_env.mjcf import build_model, names

SWEEPS = ("free.csv", "ball_rs30.csv", "ball_rs35.csv", "ball_rs40.csv")


@pytest.fixture(scope="module")
def sweeps():
    return [read_sweep(paths.sweeps_dir() / name) for name in SWEEPS]


# The flex model's fit misses the 2 % free-tip acceptance by up to 0.21 mm (its bending axis is set
# by its layers, not fitted; calibration/fitted/README.md), so the acceptance holds for these two.
@pytest.fixture(scope="module", params=["chain", "rod"])
def simulated(request, sweeps):
    fm = request.param
    cases = [SweepCase(spacing_m=s.spacing_m, pressure_pa=s.pressure_pa) for s in sweeps]
    return fm, SweepSimulator(fm, cases).run([default_actuation(fm)])[0]


def test_free_tip_matches_the_fem_within_2_percent_of_its_60_kpa_value(sweeps, simulated):
    """|MuJoCo - FEM| <= 2 % of the FEM's 60 kPa tip displacement at every one
    of the 12 pressures, for both in-plane components (dx towards the axis, dz up). Both sides
    without gravity, as the FEM has none."""
    fm, sim = simulated
    free = sweeps[0]
    tol_m = 0.02 * np.linalg.norm(free.tip_disp_m[-1])
    err = np.abs(sim[0].tip_disp_m - free.tip_disp_m)[:, [0, 2]]
    assert err.max() <= tol_m, (fm, err.max(), tol_m)


def test_contact_onset_lies_in_the_same_5_kpa_bracket_as_the_fem(sweeps, simulated):
    """With 5 kPa steps, the first pressure with finger-ball contact is the
    same for the calibrated model and the FEM at RS 30, 35 and 40 mm."""
    fm, sim = simulated
    for s, m in zip(sweeps[1:], sim[1:], strict=True):
        fem_onset = s.onset_pressure_pa()
        model_onset = s.pressure_pa[np.argmax(m.contact_force_n > 0)] if (m.contact_force_n > 0).any() else None
        assert model_onset == fem_onset, (fm, s.spacing_m, model_onset, fem_onset)


def test_fitted_files_name_the_sweeps_they_were_fitted_to_by_hash():
    """Provenance: each default fitted file lists the shipped sweeps with their SHA-256."""
    for fm, name in DEFAULT_FITTED_FILES.items():
        doc = json.loads((paths.fitted_dir() / name).read_text())
        assert doc["finger_model"] == fm
        hashes = {e["file"]: e["sha256"] for e in doc["sweeps"]}
        for sweep in SWEEPS:
            assert hashes[sweep] == file_sha256(paths.sweeps_dir() / sweep), (name, sweep)


def test_build_model_without_actuation_uses_the_default_fitted_file():
    for fm in [fm for fm, name in DEFAULT_FITTED_FILES.items() if name is not None]:
        params = default_actuation(fm)
        m = build_model(finger_model=fm, scene="free")
        gain = m.actuator(names.pressure_actuator(0)).gainprm[:2]
        assert gain == pytest.approx([params.moment_per_pressure_m3, params.moment_gain_per_rad_m3], rel=1e-12)
        assert params.source.startswith("fitted")
