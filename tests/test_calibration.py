"""Calibration: sweep files are validated, and the fit recovers known parameters."""

from __future__ import annotations

import hashlib
import itertools
import subprocess
import sys

import numpy as np
import pytest

from softgrip_env.calibration import fit
from softgrip_env.calibration.data import SweepFormatError, read_sweep
from softgrip_env.calibration.fit import (
    FIT_FIELDS,
    FitConfig,
    SweepCase,
    SweepSimulator,
    fit_actuation,
    sweeps_from_simulation,
)
from softgrip_env.calibration.surrogates import FEATURES, StressSurrogates
from softgrip_env.geometry.gripper import GripperGeometry
from softgrip_env.mjcf import names
from softgrip_env.mjcf.actuation import ActuationParams

GOOD = "pressure_kpa,tip_dx_mm,tip_dy_mm,tip_dz_mm\n5,1.0,0,-0.2\n10,2.1,0,-0.5\n15,3.3,0,-0.8\n"


def _write(tmp_path, text, name="sweep.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_minimal_user_sweep_is_read_in_si_units(tmp_path):
    """A user's sweep needs only pressure and tip columns; values come back in Pa and m."""
    s = read_sweep(_write(tmp_path, GOOD))
    assert s.case == "free" and s.spacing_m is None
    assert s.pressure_pa == pytest.approx([5e3, 10e3, 15e3])
    assert s.tip_disp_m[1] == pytest.approx([2.1e-3, 0.0, -0.5e-3])


@pytest.mark.parametrize(
    ("text", "where"),
    [
        (GOOD.replace("tip_dz_mm", "tip_z"), r"line 1: missing column\(s\) \['tip_dz_mm'\]"),
        (GOOD.replace("10,2.1", "10,two"), r"line 3, column 'tip_dx_mm': 'two' is not a number"),
        (GOOD.replace("15,3.3", "10,3.3"), r"line 4, column 'pressure_kpa': duplicated pressure"),
        (GOOD.replace("15,3.3", "7,3.3"), r"line 4, column 'pressure_kpa': decreasing pressure"),
        (GOOD.replace("2.1", "nan"), r"line 3, column 'tip_dx_mm': 'nan' is not a finite number"),
        (
            "case,spacing_mm,"
            + GOOD.replace("\n5", "\nball,,5").replace("\n10", "\nball,30,10").replace("\n15", "\nball,30,15"),
            r"line 2, column 'spacing_mm'",
        ),
    ],
)
def test_malformed_sweep_error_names_file_line_and_column(tmp_path, text, where):
    path = _write(tmp_path, text)
    with pytest.raises(SweepFormatError, match=where) as info:
        read_sweep(path)
    assert str(path) in str(info.value)


def test_calibrate_command_writes_no_fitted_file_for_a_malformed_sweep(tmp_path):
    bad = _write(tmp_path, GOOD.replace("10,2.1", "10,two"))
    out = tmp_path / "fit.json"
    proc = subprocess.run(
        [sys.executable, "-m", "softgrip_env.cli", "calibrate", "--sweep", str(bad), "--out", str(out)],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert "line 3, column 'tip_dx_mm'" in proc.stderr
    assert not out.exists() and not out.with_suffix(".png").exists()


def test_calibrate_command_refuses_to_overwrite_a_fitted_file(tmp_path):
    """Fitted files never change once written: a new fit must go to a new file."""
    out = tmp_path / "fit.json"
    out.write_text("{}")
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "softgrip_env.cli",
            "calibrate",
            "--sweep",
            str(_write(tmp_path, GOOD)),
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2 and "never change" in proc.stderr
    assert out.read_text() == "{}"


def _synthetic_cases():
    p = np.arange(10, 61, 10) * 1e3
    return [SweepCase(spacing_m=None, pressure_pa=p)] + [SweepCase(spacing_m=s, pressure_pa=p) for s in (0.030, 0.035)]


def _truth(finger_model):
    return ActuationParams(
        finger_model=finger_model,
        bending_stiffness_n_m2=0.030,
        moment_per_pressure_m3=3.5e-6,
        moment_gain_per_rad_m3=1.0e-6,
        neutral_axis_depth_m=0.0035,
    )


def _recover(finger_model):
    truth = _truth(finger_model)
    sweeps = sweeps_from_simulation(truth, _synthetic_cases())
    result = fit_actuation(
        sweeps, ActuationParams(finger_model=finger_model), FitConfig(finger_model=finger_model), progress=False
    )
    for f in FIT_FIELDS:
        assert getattr(result.params, f) == pytest.approx(getattr(truth, f), rel=0.01), f
    return result


def test_fit_recovers_the_parameters_that_made_a_synthetic_chain_sweep_within_1_percent():
    """Sweeps simulated with known stiffness, gains and axis depth (free + two ball spacings) are
    fitted from the physical estimate; every parameter comes back within 1 %."""
    _recover("chain")


def test_fit_recovers_the_parameters_that_made_a_synthetic_rod_sweep_within_1_percent():
    _recover("rod")


def test_sweep_hash_is_that_of_the_files_bytes_whatever_its_line_endings(tmp_path):
    """A CRLF file is hashed as stored, not as read back with LF line endings."""
    path = tmp_path / "crlf.csv"
    path.write_bytes(GOOD.replace("\n", "\r\n").encode())
    assert read_sweep(path).sha256 == hashlib.sha256(path.read_bytes()).hexdigest()


def test_unknown_surrogate_quantity_is_named_with_the_valid_ones():
    with pytest.raises(ValueError, match=r"'finger_vm_p99_pa' is unknown: valid quantities are \[") as info:
        StressSurrogates.from_dict({"coefficients": {"finger_vm_p99_pa": [1.0]}})
    assert all(q in str(info.value) for q in FEATURES)


def test_fit_box_keeps_the_gain_below_its_pole_at_every_corner():
    """The fit's normalised gain is a fraction of the pole EI / (L p_max) at the stage start's
    stiffness, and a trial that softens the finger holds the gain below its own pole, so every
    corner of the box, the softest stiffness with the largest gain included, builds."""
    start = ActuationParams()
    lo, hi = fit._bounds(FIT_FIELDS)
    length_m = GripperGeometry().finger.length_m
    for corner in itertools.product(*zip(lo, hi, strict=True)):
        p = fit._from_x(np.array(corner), FIT_FIELDS, start, length_m)
        assert p.moment_gain_per_rad_m3 < p.moment_gain_limit_per_rad_m3(length_m)


def test_a_start_outside_the_fit_box_is_clipped_with_a_warning_and_recorded():
    """A start below the axis depth's box is moved onto the box, warned about and listed in the result."""
    lowest_m = fit._BOUNDS["neutral_axis_depth_m"][1]
    sweeps = sweeps_from_simulation(ActuationParams(), [SweepCase(spacing_m=None, pressure_pa=np.array([20e3, 40e3]))])
    cfg = FitConfig(fit_fields=("neutral_axis_depth_m",), max_iter=1)
    initial = ActuationParams(neutral_axis_depth_m=0.5 * lowest_m)
    with pytest.warns(RuntimeWarning, match="neutral_axis_depth_m"):
        result = fit_actuation(sweeps, initial, cfg, progress=False)
    assert [(c["field"], c["value"], c["clipped_to"]) for c in result.start_clipped] == [
        ("neutral_axis_depth_m", 0.5 * lowest_m, pytest.approx(lowest_m, rel=1e-12))
    ]


def test_simulator_writes_the_gains_into_every_fingers_actuator():
    """Four fingers: a parameter set that reuses a cached build gets its gain on all four actuators."""
    g = GripperGeometry(n_fingers=4)
    sim = SweepSimulator("chain", [SweepCase(spacing_m=None, pressure_pa=np.array([20e3]))], gripper=g)
    first = ActuationParams()
    sim._models(first)
    second = first.replace(moment_per_pressure_m3=2.0 * first.moment_per_pressure_m3)
    (model,) = sim._models(second)
    for i in range(g.n_fingers):
        assert model.actuator(names.pressure_actuator(i)).gainprm[0] == second.moment_per_pressure_m3
