"""Property-based bad-input suite over the public dataclasses, the env keyword arguments and actions.

The claims (issue 15, "validation that matches physics"):

* a number field takes any real number type, numpy scalars included, and stores a plain float
  (int for counts); it refuses a bool, NaN and infinity;
* every value either builds an object whose field holds exactly that value inside the field's
  documented physical range (``softgrip_env.ranges``), or raises a ``ValueError`` that names the
  field that was changed and prints only non-empty ranges;
* unit slips (mm for m, Pa for kPa) are caught;
* env keyword arguments and actions follow the same rules.

Hypothesis runs with modest ``max_examples`` and no deadline, so the file takes a few seconds.
"""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from softgrip_env import ranges, units
from softgrip_env.calibration.fingertip_pad_files import load_fitted_pad
from softgrip_env.calibration.fit import FitConfig
from softgrip_env.checks import InvalidTypeError, check_int, check_real
from softgrip_env.envs.lifting_ball import LiftingBallEnv
from softgrip_env.envs.static_ball import StaticBallEnv
from softgrip_env.fem.sweep_config import SweepConfig
from softgrip_env.geometry.finger import FingerGeometry
from softgrip_env.geometry.gripper import GripperGeometry
from softgrip_env.materials import KE_575_U, Yeoh, drucker_stability, nominal_stress_pa
from softgrip_env.mjcf.actuation import ActuationParams
from softgrip_env.mjcf.control import LiftSchedule
from softgrip_env.mjcf.fingertip_pad import FingertipPad

PROPERTY = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
"""Hypothesis settings of this file: enough examples to reach every branch of the checks in a few
seconds; no deadline, because a few examples build a MuJoCo model."""

YEOH_BASE = {"c10_pa": KE_575_U.c10_pa, "d1_per_pa": KE_575_U.d1_per_pa}
"""The fields a Yeoh solid has no default for."""

CLASSES = {
    "FingerGeometry": (FingerGeometry, {}),
    "GripperGeometry": (GripperGeometry, {}),
    "Yeoh": (Yeoh, YEOH_BASE),
    "ActuationParams": (ActuationParams, {}),
    "SweepConfig": (SweepConfig, {"radial_spacing_m": 0.030, "ball_center_depth_m": 0.046, "mesh": "coarse"}),
    "FitConfig": (FitConfig, {}),
    "LiftSchedule": (LiftSchedule, {"pressure_pa": 30e3}),
    "FingertipPad": (FingertipPad, {k: v for k, v in dataclasses.asdict(load_fitted_pad()).items()}),
}
"""Each public physical dataclass with the keyword arguments that make its defaults complete."""


def _numeric_fields(cls: type, base: dict) -> list[tuple[str, object]]:
    out = []
    for f in dataclasses.fields(cls):
        default = base.get(f.name, f.default)
        if isinstance(default, int | float) and not isinstance(default, bool):
            out.append((f.name, default))
    return out


FIELDS = [
    pytest.param(label, name, default, id=f"{label}.{name}")
    for label, (cls, base) in CLASSES.items()
    for name, default in _numeric_fields(cls, base)
]
"""Every numeric field of every class, with its default value."""

UNIT_SLIPS = [
    pytest.param(label, name, default, factor, id=f"{label}.{name} {slip}")
    for label, (cls, base) in CLASSES.items()
    for name, default in _numeric_fields(cls, base)
    for suffix, factor, slip in (("_m", 1e3, "in mm"), ("c10_pa", 1e-6, "in MPa"), ("d1_per_pa", 1e6, "in 1/MPa"))
    if name.endswith(suffix) and not name.endswith("_per_m")
]
"""The slips a user makes: a length in mm where metres are meant, and the Yeoh constants of an
Ansys material table, which is in MPa (C10 in MPa, D1 in 1/MPa)."""


RANGE = re.compile(r"[\[(](-?[\d.e+-]+|-?inf), (-?[\d.e+-]+|inf)[\])]")
"""A printed range ``[lo, hi]`` / ``(lo, hi)``."""


def _build(label: str, **changes):
    cls, base = CLASSES[label]
    return cls(**{**base, **changes})


def _assert_good_message(message: str, field: str) -> None:
    """The message names the changed field and every range it prints is non-empty."""
    assert field in message, message
    for lo, hi in RANGE.findall(message):
        assert float(lo) < float(hi), f"empty range ({lo}, {hi}) in: {message}"


# ---------------------------------------------------------------------- the checks themselves
@PROPERTY
@given(
    lo=st.floats(-1e6, 1e6),
    width=st.floats(1e-6, 1e6),
    frac=st.floats(0.0, 1.0),
    kind=st.sampled_from([float, np.float64, np.float32, int, np.int64]),
)
def test_check_real_accepts_every_real_type_inside_the_range_and_returns_a_plain_float(lo, width, frac, kind):
    hi = lo + width
    value = kind(lo + frac * width) if kind in (float, np.float64, np.float32) else kind(round(lo + frac * width))
    v = float(value)
    if not lo <= v <= hi:  # rounding to float32 or to an integer can leave the range
        with pytest.raises(ValueError, match="valid range is"):
            check_real("x", value, lo, hi)
        return
    out = check_real("x", value, lo, hi)
    assert type(out) is float and out == v


@PROPERTY
@given(value=st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-(10**12), 10**12)))
def test_check_real_refuses_what_lies_outside_and_prints_the_range_it_checked(value):
    lo, hi = 0.001, 0.5
    v = float(value)
    if math.isfinite(v) and lo < v <= hi:
        assert check_real("length_m", value, lo, hi, lo_open=True, unit="m") == v
        return
    with pytest.raises(ValueError) as info:
        check_real("length_m", value, lo, hi, lo_open=True, unit="m")
    assert str(info.value).startswith(f"length_m={value!r} is invalid") and "(0.001, 0.5] m" in str(info.value)


@pytest.mark.parametrize("value", [True, False, np.True_, "0.03", None, 1j, [0.03]])
def test_check_real_refuses_non_numbers_with_an_error_that_is_both_type_and_value_error(value):
    """A bool is not 1.0; the error is a TypeError (what the envs document) and a ValueError (what
    the command line turns into a one-line message)."""
    with pytest.raises(InvalidTypeError, match="must be a real number"):
        check_real("x", value, 0.0, 1.0)
    assert issubclass(InvalidTypeError, TypeError) and issubclass(InvalidTypeError, ValueError)


def test_check_int_takes_numpy_integers_and_refuses_bools_and_integral_floats():
    assert check_int("n_ribs", np.int64(8), 1, 100) == 8 and type(check_int("n_ribs", np.int32(8), 1, 100)) is int
    for bad in (True, 8.0, np.float64(8.0)):
        with pytest.raises(InvalidTypeError, match="n_ribs"):
            check_int("n_ribs", bad, 1, 100)


def test_an_empty_range_is_reported_as_such_never_printed_as_a_valid_range():
    """A range emptied by other fields is a defect of the caller: the message says it is empty, and
    never "valid range is (0, 0)"."""
    with pytest.raises(ValueError, match=r"its valid range \(0, 0\] is empty$") as info:
        check_real("x", 1.0, 0.0, 0.0, lo_open=True)
    assert "valid range is" not in str(info.value)


# ---------------------------------------------------------------------- the dataclasses
@pytest.mark.parametrize(("label", "name", "default"), FIELDS)
@pytest.mark.parametrize("flag", [True, False, np.True_])
def test_a_bool_is_refused_in_every_number_field(label, name, default, flag):
    with pytest.raises(ValueError, match=f"^{name}={flag!r} is invalid: it must be") as info:
        _build(label, **{name: flag})
    _assert_good_message(str(info.value), name)


@pytest.mark.parametrize(("label", "name", "default"), FIELDS)
def test_numpy_scalars_of_the_defaults_are_accepted_and_stored_as_plain_python_numbers(label, name, default):
    """``np.float32(0.062)``, ``np.float64`` and ``np.int64(8)`` give the same object as the plain
    value would (float32 rounding included), with a plain float or int in the field."""
    kinds = (np.int64, np.int32) if isinstance(default, int) else (np.float64, np.float32)
    for kind in kinds:
        obj = _build(label, **{name: kind(default)})
        stored = getattr(obj, name)
        assert type(stored) is type(default) and stored == type(default)(kind(default))
        assert obj == _build(label, **{name: type(default)(kind(default))})


@pytest.mark.parametrize(("label", "name", "default", "factor"), UNIT_SLIPS)
def test_a_unit_slip_is_caught(label, name, default, factor):
    """A length given in mm (the default times 1000) or a Yeoh constant given in Ansys's MPa units
    lies outside the field's range (or breaks a check that depends on it), and the error names it."""
    with pytest.raises(ValueError) as info:
        _build(label, **{name: default * factor})
    _assert_good_message(str(info.value), name)


ANY_NUMBER = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-1.0, max_value=1.0),
    st.floats(min_value=1e-7, max_value=1e-1),
    st.integers(-(10**6), 10**6),
)
"""Values of every scale and sign, with NaN and infinities, dense where the physical ranges lie."""


@pytest.mark.parametrize("label", list(CLASSES))
@PROPERTY
@given(data=st.data())
def test_any_single_field_value_builds_a_valid_object_or_names_the_field_and_a_non_empty_range(label, data):
    cls, base = CLASSES[label]
    name, default = data.draw(st.sampled_from(_numeric_fields(cls, base)), label="field")
    value = data.draw(ANY_NUMBER, label="value")
    if isinstance(default, int):
        value = int(value) if isinstance(value, int) or (isinstance(value, float) and value.is_integer()) else value
    try:
        obj = _build(label, **{name: value})
    except ValueError as exc:
        _assert_good_message(str(exc), name)
        return
    stored = getattr(obj, name)
    assert type(stored) is type(default) and math.isfinite(stored) and stored == value


@pytest.mark.parametrize("label", list(CLASSES))
@PROPERTY
@given(data=st.data())
def test_any_two_field_values_build_a_valid_object_or_name_one_of_them_and_a_non_empty_range(label, data):
    """Cross-checks between fields (a wall against the width, the ball against the spacing...) name a
    field that was changed, and their ranges stay non-empty whatever the other field holds."""
    cls, base = CLASSES[label]
    numeric = _numeric_fields(cls, base)
    picks = data.draw(st.lists(st.sampled_from(numeric), min_size=2, max_size=2, unique_by=lambda f: f[0]))
    changes = {}
    for name, default in picks:
        # around the default: where the cross-checks bite
        scale = data.draw(st.floats(1e-3, 1e3), label=f"{name} scale")
        changes[name] = round(default * scale) if isinstance(default, int) else default * scale
    try:
        obj = _build(label, **changes)
    except ValueError as exc:
        message = str(exc)
        assert any(name in message for name in changes), message
        for lo, hi in RANGE.findall(message):
            assert float(lo) < float(hi), f"empty range ({lo}, {hi}) in: {message}"
        return
    for name, value in changes.items():
        assert getattr(obj, name) == value


@PROPERTY
@given(value=st.floats(1e-9, 0.999))
def test_a_ball_lighter_than_any_foam_is_refused_before_mujoco_sees_it(value):
    """A tiny density used to surface as MuJoCo's "mass and inertia of moving bodies" error; it is
    refused by name with the density range."""
    with pytest.raises(ValueError, match=r"ball_density_kg_m3=.* valid range is \[1, 25000\] kg/m\^3"):
        GripperGeometry(ball_density_kg_m3=value)


def test_a_radial_spacing_given_in_millimetres_is_refused_with_the_unit_named():
    with pytest.raises(ValueError, match=r"radial_spacing_m=30 is invalid: .*given in mm\? 30 mm is 0.03 m"):
        GripperGeometry(radial_spacing_m=30)


def test_a_finger_taller_than_its_tip_arc_names_both_fields_and_both_ranges():
    """Raising ``height_m`` past twice the tip radius used to blame only ``tip_arc_radius_m``."""
    with pytest.raises(ValueError, match=r"tip_arc_radius_m=0.03 is smaller than half of height_m=0.08") as info:
        FingerGeometry(height_m=0.08)
    assert "height_m to at most 0.06 m" in str(info.value)
    _assert_good_message(str(info.value), "height_m")


def test_a_finger_too_short_for_its_ribs_prints_non_empty_ranges_only():
    """A 10 mm finger has no room for 8 ribs: no rib length fits, so the message offers the lengths
    and rib counts that do instead of "valid range is (0, 0)"."""
    with pytest.raises(ValueError, match="the ribs do not fit") as info:
        FingerGeometry(length_m=0.01)
    assert "n_ribs integers 1..1" in str(info.value) and "rib_chamber_length_m (" not in str(info.value)
    _assert_good_message(str(info.value), "length_m")


SOFT = Yeoh.from_poisson_ratio(c10_pa=2e3)
"""A gel with mu0 = 4 kPa: its sweeps may not exceed 40 kPa."""


@PROPERTY
@given(pressure_pa=st.floats(40e3 * (1 + 1e-9), 1e6))
def test_sweep_pressures_beyond_the_materials_range_are_refused(pressure_pa):
    """A pressure above ten times the initial shear modulus would stretch the walls past breaking: no
    load case but a unit slip; the message names the pressure's index and the shear modulus."""
    assert ranges.max_sweep_pressure_pa(SOFT.initial_shear_modulus_pa) == pytest.approx(40e3)
    with pytest.raises(ValueError, match=r"pressures_pa\[1\]=.* valid range is \(0, 40000\] Pa .*shear modulus"):
        SweepConfig(material=SOFT, pressures_pa=(5e3, pressure_pa))
    assert SweepConfig(material=SOFT, pressures_pa=(5e3, 40e3)).pressures_pa[-1] == 40e3


@PROPERTY
@given(pressure_kpa=st.floats(1e3 * (1 + 1e-9), 1e9))
def test_sweep_pressures_above_1_mpa_are_refused_for_any_material(pressure_kpa):
    """``--pressures-kpa 1000000`` used to run on; beyond 1 MPa gauge no soft actuator survives."""
    with pytest.raises(ValueError, match=r"pressures_pa\[0\]=.* valid range is \(0, 1e\+06\] Pa"):
        SweepConfig(pressures_pa=(pressure_kpa * units.KPA,))


@pytest.mark.parametrize("name", ["ball_center_depth_m", "ball_diameter_m"])
def test_a_nan_ball_size_is_refused_for_the_free_case_too(name):
    """Free bending has no ball, but a NaN there is still a bad input, not something to ignore."""
    with pytest.raises(ValueError, match=f"{name}=nan is invalid: it must be a finite number"):
        SweepConfig(**{name: float("nan")})


# ---------------------------------------------------------------------- env keyword arguments
@PROPERTY
@given(
    value=st.one_of(
        st.booleans(),
        st.text(max_size=4),
        st.none(),
        st.floats(allow_nan=True, allow_infinity=True).filter(lambda v: not 0.0250001 < v <= 0.5),
    )
)
def test_env_radial_spacing_out_of_range_or_not_a_number_is_refused_by_name(value):
    """Refused before any model is built: a TypeError for a non-number (a bool included), a
    ValueError naming the argument and its range for a number outside it."""
    with pytest.raises((TypeError, ValueError), match="radial_spacing_m") as info:
        StaticBallEnv(radial_spacing_m=value)
    _assert_good_message(str(info.value), "radial_spacing_m")


@pytest.mark.parametrize(
    "kwargs",
    [
        {"radial_spacing_m": np.float32(0.035)},
        {"radial_spacing_m": np.float64(0.035), "ctrl_dt_s": np.float64(0.02), "sim_dt_s": np.float32(0.002)},
        {"width": np.int64(64), "height": np.int32(48)},
    ],
    ids=["float32 spacing", "float64 timing", "numpy ints for frame size"],
)
def test_env_accepts_numpy_scalars_and_stores_plain_numbers(kwargs):
    env = StaticBallEnv(**kwargs)
    try:
        assert type(env.gripper.radial_spacing_m) is float and type(env.ctrl_dt_s) is float
        assert type(env.width) is int and type(env.height) is int
        for key, value in kwargs.items():
            got = env.gripper.radial_spacing_m if key == "radial_spacing_m" else getattr(env, key)
            assert got == pytest.approx(float(value), rel=1e-7)  # float32 inputs round at 6e-8
    finally:
        env.close()


@PROPERTY
@given(value=st.floats(allow_nan=True, allow_infinity=True).filter(lambda v: not 1.0 <= v <= 25e3))
def test_lifting_ball_density_outside_its_range_is_refused_by_name(value):
    with pytest.raises(ValueError, match=r"ball_density_kg_m3=.* valid range is \[1, 25000\] kg/m\^3"):
        LiftingBallEnv(ball_density_kg_m3=value)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"ctrl_dt_s": 20}, r"ctrl_dt_s=20.0 is invalid: valid range is \(0, 1\] s .*given in ms\? 20 ms is 0.02 s"),
        ({"ctrl_dt_s": 1.0, "sim_dt_s": 0.5}, r"sim_dt_s=0.5 is invalid: valid range is \[1e-06, 0.1\] s"),
    ],
    ids=["control period in ms", "physics step of half a second"],
)
def test_env_periods_outside_their_physical_range_are_refused_with_the_unit(kwargs, match):
    with pytest.raises(ValueError, match=match):
        StaticBallEnv(**kwargs)


@pytest.mark.parametrize("name", ["ctrl_dt_s", "sim_dt_s", "width"])
def test_env_refuses_a_bool_where_a_number_is_meant(name):
    with pytest.raises(TypeError, match=f"{name}=True"):
        StaticBallEnv(**{name: True})


# ---------------------------------------------------------------------- actions
@pytest.fixture(scope="module")
def env():
    e = StaticBallEnv()
    yield e
    e.close()


def _first_step(env: StaticBallEnv, action) -> np.ndarray:
    env.reset(seed=0)
    obs, *_ = env.step(action)
    return obs


ACTION = st.lists(st.floats(-10.0, 10.0), min_size=3, max_size=3)


@PROPERTY
@given(values=ACTION, kind=st.sampled_from(["list", "float32", "float64", "tuple"]))
def test_any_finite_action_steps_as_its_clipped_value_in_every_container(env, values, kind):
    """Actions outside [-1, 1] are clipped, not refused or rescaled, and lists, tuples, float32 and
    float64 arrays of the same numbers give the same step (float32 rounding aside: the clipped
    float32 values are what both runs get)."""
    action = {"list": list, "tuple": tuple, "float32": np.float32, "float64": np.float64}[kind]
    a = np.asarray(values, dtype=np.float32) if kind == "float32" else np.asarray(values, dtype=np.float64)
    given_action = list(a) if kind == "list" else tuple(a) if kind == "tuple" else a.astype(action)
    obs = _first_step(env, given_action)
    reference = _first_step(env, np.clip(a.astype(np.float64), -1.0, 1.0))
    assert np.array_equal(obs, reference)
    assert env.observation_space.contains(obs)


@PROPERTY
@given(values=ACTION, k=st.integers(0, 2), bad=st.sampled_from([math.nan, math.inf, -math.inf]))
def test_an_action_with_nan_or_infinity_is_refused(env, values, k, bad):
    values[k] = bad
    env.reset(seed=0)
    with pytest.raises(ValueError, match="NaN or infinity"):
        env.step(np.asarray(values))


@pytest.mark.parametrize(
    "action",
    [np.array([True, False, True]), [True, 0.5, 0.5], np.zeros(2), np.zeros((3, 1)), "0.5", [0.1, "x", 0.2]],
    ids=["bool array", "bool in list", "short", "column", "string", "text element"],
)
def test_an_action_of_booleans_text_or_the_wrong_shape_is_refused(env, action):
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(action)


# ---------------------------------------------------------------------- stretches
@PROPERTY
@given(stretch=st.floats(20.0, 1e300, exclude_min=True), k=st.integers(0, 3))
def test_a_stretch_beyond_any_elastomer_is_refused_naming_its_index(stretch, k):
    """``material-curves --max-stretch 1e9`` used to print stresses of -1e46 kPa: a stretch above 20
    (no silicone survives 10) is refused, and the message names the element."""
    lam = np.linspace(1.0, 2.0, 4)
    lam[k] = stretch
    with pytest.raises(ValueError, match=rf"stretch\[{k}\]=.* valid range is \(0, 20\]"):
        nominal_stress_pa(KE_575_U, "uniaxial", lam)
    with pytest.raises(ValueError, match=r"stretch_range\[1\]=.* valid range is \(1, 20\]"):
        drucker_stability(KE_575_U, stretch_range=(0.1, stretch), n_points=5)


def test_stretches_inside_the_range_give_the_same_stresses_in_every_container():
    """A list, a float32 array and a float64 array of the same stretches give the same stresses."""
    lam = [0.5, 1.0, 2.0, 10.0]
    ref = nominal_stress_pa(KE_575_U, "uniaxial", np.asarray(lam))
    assert np.array_equal(nominal_stress_pa(KE_575_U, "uniaxial", lam), ref)
    got32 = nominal_stress_pa(KE_575_U, "uniaxial", np.asarray(lam, dtype=np.float32))
    assert np.array_equal(got32, ref)  # these stretches are exact in float32
