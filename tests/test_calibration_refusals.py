"""Data the calibration cannot fit honestly, and fitted files that are not complete, are refused.

Each test states one silent wrong answer of issue 15 and checks that it is now an error (or a
warning where a documented default applies), and that no fitted file is written.
"""

from __future__ import annotations

import argparse
import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from softgrip_env import paths
from softgrip_env.calibration import command, fit
from softgrip_env.calibration.data import Sweep, read_sweep
from softgrip_env.calibration.fit import CalibrationRefused, FitConfig, fit_actuation
from softgrip_env.calibration.surrogates import QUANTITIES, StressSurrogates, SurrogateFileWarning, surrogates_for
from softgrip_env.mjcf.actuation import (
    REQUIRED_FILE_PARAMS,
    ActuationFileWarning,
    ActuationParams,
    load_actuation_file,
)

# A free sweep in kPa and mm, as the sweep CSV format has it (tip moving towards the axis and up).
SWEEP_KPA = "pressure_kpa,tip_dx_mm,tip_dz_mm\n15,3.0,0.7\n30,6.5,2.0\n45,11.0,4.0\n60,15.0,6.0\n"
# The same sweep with its pressures written in Pa under the kPa header: the unit slip of issue 15.
SWEEP_PA = "pressure_kpa,tip_dx_mm,tip_dz_mm\n15000,3.0,0.7\n30000,6.5,2.0\n45000,11.0,4.0\n60000,15.0,6.0\n"

# Soft and strong enough to blow up: MuJoCo warns "Nan, Inf or huge value in QACC" within the
# first hold (the same set tests/test_experiments.py uses for a diverging study).
DIVERGING = {"moment_per_pressure_m3": 1e-3, "bending_stiffness_n_m2": 1e-4, "damping_ratio": 0.0}


def _write(tmp_path: Path, text: str, name: str = "sweep.csv") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _free_sweep(n_rows: int) -> Sweep:
    p = np.linspace(20e3, 60e3, n_rows)
    tip = np.stack([0.25e-6 * p, np.zeros(n_rows), 0.1e-6 * p], axis=1)
    return Sweep(path=Path("free.csv"), case="free", spacing_m=None, pressure_pa=p, tip_disp_m=tip, columns={})


def _run_calibrate(tmp_path: Path, sweep: Path, initial: Path | None = None) -> tuple[int | None, str]:
    """Run ``softgrip calibrate`` in process; returns (exit code or None when it raised, message)."""
    args = argparse.Namespace(
        sweep=[sweep], finger_model="chain", out=tmp_path / "fit.json", fields="", initial=initial, self_weight=None
    )
    try:
        return command.run_from_args(args), ""
    except CalibrationRefused as exc:
        return None, str(exc)


def test_a_sweep_written_in_pa_is_refused_before_any_simulation_and_nothing_is_written(tmp_path):
    """Pressures of 20 000 to 60 000 "kPa" lie far outside the 60 kPa actuation range: every command
    would be clamped at the maximum. The fit refuses, naming the file and the likely unit slip."""
    code, message = _run_calibrate(tmp_path, _write(tmp_path, SWEEP_PA))
    assert code != 0
    assert "sweep.csv" in message and "outside the actuation range" in message and "in Pa" in message
    assert not (tmp_path / "fit.json").exists() and not (tmp_path / "fit.png").exists()


def test_a_sweep_just_above_the_actuation_range_is_refused_without_the_unit_hint(tmp_path):
    """A sweep to 80 kPa for a model bounded at 60 kPa is refused too; at 1.3 times the bound it is no
    unit slip, so the message does not suggest one."""
    sweep = read_sweep(_write(tmp_path, SWEEP_KPA.replace("60,15.0", "80,15.0")))
    with pytest.raises(CalibrationRefused, match=r"up to 80 kPa lie outside the actuation range \(0, 60\] kPa") as info:
        fit_actuation([sweep], ActuationParams(), FitConfig(), progress=False)
    assert "in Pa" not in str(info.value)


def test_a_sweep_within_the_actuation_range_passes_the_refusal_checks():
    """The same checks pass a sweep that fits the range and has as many points as parameters (the
    refusals above are not refusing everything)."""
    fit.check_fittable([_free_sweep(4)], ActuationParams(), fit.FIT_FIELDS)


def test_a_one_row_sweep_cannot_fit_four_parameters():
    """One pressure point gives two residuals (tip dx, dz) for four parameters: refused, naming both counts."""
    with pytest.raises(CalibrationRefused, match=r"1 pressure point\(s\) .* cannot fit 4 parameters"):
        fit_actuation([_free_sweep(1)], ActuationParams(), FitConfig(), progress=False)


def test_a_fit_whose_initial_simulation_diverges_is_refused_and_nothing_is_written(tmp_path):
    """A start that MuJoCo cannot simulate (QACC blows up) is refused with the divergence named, and
    the calibrate command writes neither the fitted file nor its plot."""
    data = json.loads((paths.fitted_dir() / "chain_v3.json").read_text())
    data["params"].update(DIVERGING)
    initial = tmp_path / "initial.json"
    initial.write_text(json.dumps(data))
    code, message = _run_calibrate(tmp_path, _write(tmp_path, SWEEP_KPA), initial=initial)
    assert code != 0
    assert "diverged" in message and "BADQACC" in message and "initial parameters" in message
    assert not (tmp_path / "fit.json").exists() and not (tmp_path / "fit.png").exists()


def test_a_fit_that_ends_on_a_diverging_parameter_set_is_refused(monkeypatch):
    """MuJoCo resets a diverged simulation to rest, which gives finite residuals that can look like a
    fit. Whatever point the least squares ends on, a diverging final simulation is refused. (The
    solver is replaced by one that ends on the diverging set, which a real fit can reach only by
    chance; the check under test is the same for any end point.)"""
    bad = ActuationParams(**DIVERGING)
    monkeypatch.setattr(fit, "_least_squares", lambda *args, **kwargs: (bad, [], []))
    with pytest.raises(CalibrationRefused, match=r"at the fitted parameters .* diverged"):
        fit_actuation([_free_sweep(4)], ActuationParams(), FitConfig(max_iter=1), progress=False)


def _shipped_params() -> dict:
    return dict(json.loads((paths.fitted_dir() / "chain_v3.json").read_text())["params"])


def test_an_actuation_file_with_empty_params_is_an_error_listing_the_required_keys(tmp_path):
    """``{"params": {}}`` used to build the physical estimate; now it names every required key."""
    path = _write(tmp_path, json.dumps({"params": {}}), "act.json")
    with pytest.raises(ValueError, match="lacks the required key") as info:
        load_actuation_file(path)
    assert str(path) in str(info.value) and all(k in str(info.value) for k in REQUIRED_FILE_PARAMS)


@pytest.mark.parametrize("key", REQUIRED_FILE_PARAMS)
def test_an_actuation_file_missing_a_fitted_quantity_is_an_error_naming_it(tmp_path, key):
    params = _shipped_params()
    del params[key]
    with pytest.raises(ValueError, match=f"lacks the required key\\(s\\) \\['{key}'\\]"):
        load_actuation_file(_write(tmp_path, json.dumps({"params": params}), "act.json"))


def test_an_actuation_file_missing_defaulted_keys_warns_naming_them_and_uses_the_defaults(tmp_path):
    """Contact softness and friction have documented defaults: a file without them loads with those
    defaults, and the warning names each key left out."""
    params = _shipped_params()
    for key in ("friction", "contact_width_m"):
        del params[key]
    with pytest.warns(ActuationFileWarning, match=r"leaves out \['contact_width_m', 'friction'\]"):
        loaded = load_actuation_file(_write(tmp_path, json.dumps({"params": params}), "act.json"))
    assert loaded.friction == ActuationParams.friction and loaded.contact_width_m == ActuationParams.contact_width_m
    assert loaded.bending_stiffness_n_m2 == params["bending_stiffness_n_m2"]


def test_a_complete_shipped_actuation_file_loads_without_a_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        loaded = load_actuation_file(paths.fitted_dir() / "chain_v3.json")
    # the file predates the chain's hinge layout: leaving it out means the layout it was fitted with
    assert loaded.to_dict() == {**_shipped_params(), "hinge_layout": "segment_start"}


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"format": "softgrip_env fitted actuation v9"}, "format="),
        ({"params": {**_shipped_params(), "friction": True}}, "friction=True is invalid: it must be a real number"),
    ],
)
def test_an_actuation_file_with_a_wrong_format_or_a_bool_value_is_refused(tmp_path, change, match):
    """A bool is not 1.0: ``"friction": true`` is refused, naming the field, as is an unknown format."""
    data = {"params": _shipped_params(), **change}
    with pytest.raises(ValueError, match=match):
        load_actuation_file(_write(tmp_path, json.dumps(data), "act.json"))


def test_a_binary_actuation_file_is_a_value_error_naming_the_file(tmp_path):
    path = tmp_path / "act.json"
    path.write_bytes(bytes(range(256)))
    with pytest.raises(ValueError, match="act.json: cannot be read as JSON"):
        load_actuation_file(path)


def _surrogates() -> dict:
    return json.loads((paths.fitted_dir() / "chain_v3.json").read_text())["surrogates"]


def test_surrogates_missing_a_quantity_are_an_error_naming_it():
    data = _surrogates()
    del data["coefficients"]["ball_stress_max_pa"]
    with pytest.raises(ValueError, match=r"lack the quantities \['ball_stress_max_pa'\]"):
        StressSurrogates.from_dict(data)


def test_surrogates_with_reordered_features_are_refused():
    """Coefficients are read by position: features in another order would swap them silently."""
    data = _surrogates()
    data["features"]["finger_vm_avg_pa"] = ["p2", "p", "f", "fp"]
    with pytest.raises(ValueError, match=r"'finger_vm_avg_pa': features must be \['p', 'p2', 'f', 'fp'\]"):
        StressSurrogates.from_dict(data)


def test_surrogates_with_a_bool_or_nan_coefficient_are_refused():
    for bad in (True, float("nan")):
        data = _surrogates()
        data["coefficients"]["finger_vm_max_pa"][2] = bad
        with pytest.raises(ValueError, match="'finger_vm_max_pa' coefficient 2"):
            StressSurrogates.from_dict(data)


def test_surrogates_without_fit_error_warn_and_keep_the_coefficients():
    data = _surrogates()
    del data["fit_error"]
    with pytest.warns(SurrogateFileWarning, match="fit_error"):
        s = StressSurrogates.from_dict(data)
    assert s.fit_error == {} and set(s.coefficients) == set(QUANTITIES)


def test_a_broken_surrogates_object_in_an_actuation_file_names_the_file(tmp_path):
    data = json.loads((paths.fitted_dir() / "chain_v3.json").read_text())
    data["surrogates"]["coefficients"]["finger_vm_avg_pa"] = [1.0]
    path = _write(tmp_path, json.dumps(data), "act.json")
    with pytest.raises(ValueError, match=r"act.json: surrogate 'finger_vm_avg_pa' has 1 coefficients"):
        surrogates_for(path, "chain")


def test_a_fit_with_gravity_simulates_the_hanging_fingers_inward_sag_like_the_fem():
    """FitConfig(gravity=True), for sweeps of the physical load case: at 5 kPa the fitted chain's tip
    moves further inward with gravity than without (+dx), as the FEM's does (3.69 mm physical against
    2.87 mm in the paper's case: the base layer's weight bends the hanging finger towards the axis)."""
    from softgrip_env.calibration.fit import FitConfig, SweepCase, SweepSimulator
    from softgrip_env.mjcf.actuation import default_actuation

    params = default_actuation("chain")
    case = [SweepCase(spacing_m=None, pressure_pa=np.array([5e3]))]
    tips = {}
    for gravity in (False, True):
        cfg = FitConfig(finger_model="chain", gravity=gravity)
        sim = SweepSimulator("chain", case, hold_s=cfg.hold_s, gravity=cfg.gravity)
        tips[gravity] = sim.run([params])[0][0].tip_disp_m[0, 0]
    assert tips[True] > tips[False] + 0.1e-3  # 0.1 mm: well above the staircase's settling noise
    with pytest.raises(ValueError, match="gravity"):
        FitConfig(gravity="yes")
