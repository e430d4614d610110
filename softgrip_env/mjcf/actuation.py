"""ActuationParams: the numbers that turn chamber pressure into finger bending in the fast models.

Both finger models apply the chamber pressure ``p`` (Pa) as a bending moment through one
actuator per finger, with a first-order pressure lag ``tau dp_eff/dt = p_cmd - p_eff``:

``M = (g0 + g1 theta) p_eff``,   ``g0 = moment_per_pressure_m3``, ``g1 = moment_gain_per_rad_m3``,

where ``theta`` is the actuator's tendon length (rad): the total bend angle of the chain (the
sum of its hinge angles), or for the rod the hinge angle of its rigid tip cap (the tip's bend
angle). This is MuJoCo's ``gaintype="affine"`` gain, with gain 1 from the tendon to the joints.
The bending stiffness resists it: in the chain each of ``n_links`` hinges has stiffness
``bending_stiffness_n_m2`` over the length of finger it stands for (``hinge_layout``: the
chambered span or the whole length in equal parts, :mod:`softgrip_env.mjcf.finger_models.chain`);
in the rod it sets the Young's modulus ``E`` of the circular section of radius
``neutral_axis_depth_m`` (``E pi a^4 / 4 = bending_stiffness_n_m2``).

Where the affine gain diverges
------------------------------
With no other load the moment is the same along the finger, and both models bend by
``theta = M L / EI`` over the bending length ``L`` (the chain exactly: each of its ``n`` hinges
of stiffness ``EI n / L`` carries ``M``, ``L`` its chambered span or its whole length; the rod
for small bends, and it stiffens at large ones). With the affine moment this gives
``theta = g0 p L / (EI - g1 p L)``: the bend stays finite over the command range only if

``moment_gain_per_rad_m3 < bending_stiffness_n_m2 / (L * max_pressure_pa)``

(:meth:`ActuationParams.moment_gain_limit_per_rad_m3`). ``ActuationParams`` checks it for the
default finger length; the builder checks it again for the finger it builds. Both use the whole
finger length: where the chain bends over its shorter chambered span, the true pole lies higher,
so the check errs on the safe side.

Default values: a physical estimate, before calibration
----------------------------------------------------------
* ``moment_per_pressure_m3``: the pressure on a chamber's end wall acts on the chamber cross
  section ``A = (width - 2 t)(height - base - t) = 18 x 19 mm = 3.42e-4 m^2`` with its
  centroid ``e = base + (height - base - t)/2 - base/2 = 12.0 mm`` above the middle of the
  strain-limiting base (the neutral layer of a PneuNet bends about the base), so
  ``M/p = A e = 4.1e-6 N m/Pa``.
* ``bending_stiffness_n_m2``: chosen so that this moment bends the constant-curvature finger
  by the amount the paper's contact onsets imply: a free tip motion of about 15 mm towards
  the axis at 45 kPa (RS 40 mm: 15 mm gap, first contact between 40 and 45 kPa). For a
  uniform moment the tip deflection is ``delta ~ M L^2 / (2 EI)``, so
  ``EI = A e p L^2 / (2 delta) = 4.1e-6 * 45e3 * 0.062^2 / (2 * 0.015) = 0.024 N m^2``.
* ``moment_gain_per_rad_m3 = 0``: linear until a fit says otherwise.
* ``pressure_time_constant_s = 0.05``: the order of magnitude of filling a few cm^3 through a
  short tube; the paper's study is quasi-static, so only the settling time depends on it.
* ``damping_ratio = 0.7`` of the first bending mode.

``calibration/fitted/*.json`` files replace these with values fitted to the FEM sweeps.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

from softgrip_env import paths
from softgrip_env.checks import InvalidTypeError, check_real
from softgrip_env.geometry.finger import FingerGeometry
from softgrip_env.materials import SILICONE_STEEL_FRICTION_COEFFICIENT
from softgrip_env.mjcf.finger_models import registry
from softgrip_env.mjcf.finger_models.chain import HINGE_LAYOUTS, LEGACY_HINGE_LAYOUT

FINGER_MODELS = registry.names()
"""The registered finger models (:mod:`softgrip_env.mjcf.finger_models.registry`), the default first."""

CHAIN_MODEL = "chain"
"""The finger model with hinges along its length, the one ``hinge_layout`` applies to."""

DEFAULT_MAX_PRESSURE_PA = 60e3
"""Default upper bound of the chamber pressure command (Pa): the paper's range."""

MAX_PRESSURE_LIMIT_PA = 100e3
"""Largest configurable pressure bound (Pa): soft pneumatic fingers run below 100 kPa gauge."""

MIN_PRESSURE_LIMIT_PA = 1e3
"""Smallest configurable pressure bound (Pa): 1 kPa (10 cm of water) bends no soft finger, so a
smaller bound is a value in kPa given as Pa."""

DEFAULT_FINGER_LENGTH_M = FingerGeometry().length_m
"""Length of the default finger (m): the ``L`` that ``ActuationParams`` checks the gain pole with."""

MAX_MOMENT_GAIN_PER_RAD_M3 = 1e-3
"""Plausibility bound on the magnitude of ``moment_gain_per_rad_m3`` (m^3/rad), the same as on
``moment_per_pressure_m3``; the pole check (module docstring) bounds it tighter from above."""


_FIELD_RANGES: dict[str, tuple[float, float, str, bool]] = {
    "bending_stiffness_n_m2": (0.0, 100.0, "N m^2", True),
    "moment_per_pressure_m3": (0.0, 1e-3, "m^3", True),
    "moment_gain_per_rad_m3": (-MAX_MOMENT_GAIN_PER_RAD_M3, MAX_MOMENT_GAIN_PER_RAD_M3, "m^3/rad", False),
    "pressure_time_constant_s": (0.0, 10.0, "s", True),
    "damping_ratio": (0.0, 10.0, "", False),
    "neutral_axis_depth_m": (0.0, 0.025, "m", False),
    "contact_timeconst_s": (0.0, 1.0, "s", True),
    "contact_dampratio": (0.0, 10.0, "", True),
    "contact_dmin": (0.0, 0.9999, "", True),  # MuJoCo clamps solimp to mjMAXIMP = 0.9999
    "contact_dmax": (0.0, 1.0, "", False),
    "contact_width_m": (0.0, 0.1, "m", True),
    "friction": (0.0, 5.0, "", True),
    "max_pressure_pa": (MIN_PRESSURE_LIMIT_PA, MAX_PRESSURE_LIMIT_PA, "Pa", False),
}
"""Valid range of each numeric ``ActuationParams`` field: (lo, hi, unit, lo excluded). The upper
bounds are plausibility bounds ten or more times beyond any fitted value; ``max_pressure_pa`` is
bounded by :data:`MIN_PRESSURE_LIMIT_PA` and :data:`MAX_PRESSURE_LIMIT_PA`, so a bound given in kPa
where Pa are meant is caught."""


def moment_gain_pole_per_rad_m3(bending_stiffness_n_m2: float, finger_length_m: float, max_pressure_pa: float) -> float:
    """``moment_gain_per_rad_m3`` at which the affine gain diverges at full pressure (m^3/rad):
    ``bending_stiffness_n_m2 / (finger_length_m * max_pressure_pa)`` (module docstring)."""
    check_real("finger_length_m", finger_length_m, 0.0, lo_open=True, unit="m")
    return bending_stiffness_n_m2 / (finger_length_m * max_pressure_pa)


@dataclass(frozen=True, kw_only=True)
class ActuationParams:
    """Pressure-to-bending actuation, stiffness and contact of the reduced finger models (SI).

    Attributes:
        finger_model: which model these values are for: a name in :data:`FINGER_MODELS`.
        bending_stiffness_n_m2: flexural rigidity EI of the finger (N m^2).
        moment_per_pressure_m3: bending moment per chamber pressure at zero bend (N m/Pa = m^3).
        moment_gain_per_rad_m3: growth of that moment per radian of bend (m^3/rad).
        pressure_time_constant_s: first-order pressure lag (s).
        damping_ratio: damping of the first bending mode as a fraction of critical (dimensionless).
        neutral_axis_depth_m: depth of the bending axis below the strain-limiting face (m);
            the chain's hinges and the rod's centre line sit there.
        contact_timeconst_s: MuJoCo contact ``solref[0]`` for finger contacts (s).
        contact_dampratio: MuJoCo contact ``solref[1]`` (dimensionless).
        contact_dmin: MuJoCo ``solimp[0]`` (dimensionless, 0..1).
        contact_dmax: MuJoCo ``solimp[1]`` (dimensionless, 0..1).
        contact_width_m: MuJoCo ``solimp[2]``, the penetration over which impedance ramps (m).
        friction: Coulomb friction coefficient between finger and object (dimensionless); by
            default the FEM's (:data:`softgrip_env.materials.SILICONE_STEEL_FRICTION_COEFFICIENT`),
            and a fit sets it to that of the FEM sweeps it is fitted to.
        max_pressure_pa: upper bound of the pressure command (Pa).
        hinge_layout: where the chain's hinges sit in the segments they stand for, one of
            ``HINGE_LAYOUTS`` (:mod:`softgrip_env.mjcf.finger_models.chain`); None (the default)
            means ``"chamber_midpoint"`` for the chain. Only the chain has hinges along its length:
            for the other models it must be None, and it is left out of their ``to_dict``. A chain
            actuation file that leaves it out means ``"segment_start"``, the layout of every chain
            fit before ``chain_v5.json``.
        source: where the numbers come from (a fitted file, or "physical estimate").
    """

    finger_model: str = registry.DEFAULT_FINGER_MODEL
    bending_stiffness_n_m2: float = 0.024
    moment_per_pressure_m3: float = 4.1e-6
    moment_gain_per_rad_m3: float = 0.0
    pressure_time_constant_s: float = 0.05
    damping_ratio: float = 0.7
    neutral_axis_depth_m: float = 0.0025
    contact_timeconst_s: float = 0.02
    contact_dampratio: float = 1.0
    contact_dmin: float = 0.95
    contact_dmax: float = 0.99
    contact_width_m: float = 0.001
    friction: float = SILICONE_STEEL_FRICTION_COEFFICIENT
    max_pressure_pa: float = DEFAULT_MAX_PRESSURE_PA
    hinge_layout: str | None = None
    source: str = "physical estimate (softgrip_env.mjcf.actuation)"

    def __post_init__(self) -> None:
        registry.check_name(self.finger_model)
        if not isinstance(self.source, str):
            raise InvalidTypeError(f"source={self.source!r} is invalid: it must be a string")
        for name, (lo, hi, unit, lo_open) in _FIELD_RANGES.items():
            reason = ""
            if name == "contact_dmax":
                # solimp's impedance rises from dmin to dmax
                lo, lo_open, reason = self.contact_dmin, False, f"at least contact_dmin={self.contact_dmin!r}"
            value = check_real(name, getattr(self, name), lo, hi, unit=unit, lo_open=lo_open, reason=reason)
            object.__setattr__(self, name, value)
        self.check_moment_gain(DEFAULT_FINGER_LENGTH_M)
        layout = self.hinge_layout
        if self.finger_model == CHAIN_MODEL:
            if layout is None:
                object.__setattr__(self, "hinge_layout", HINGE_LAYOUTS[0])
            elif layout not in HINGE_LAYOUTS:
                raise ValueError(f"hinge_layout={layout!r} is invalid: valid values are {list(HINGE_LAYOUTS)}")
        elif layout is not None:
            raise ValueError(
                f"hinge_layout={layout!r} is invalid for finger_model={self.finger_model!r}: valid value is None "
                f"(only the {CHAIN_MODEL!r} model has hinges along its length)"
            )

    def moment_gain_limit_per_rad_m3(self, finger_length_m: float) -> float:
        """The pole of the affine gain for a finger of length ``finger_length_m`` (m), in m^3/rad
        (:func:`moment_gain_pole_per_rad_m3`): at or above it the bending stiffness no longer holds
        the moment's growth at full pressure."""
        return moment_gain_pole_per_rad_m3(self.bending_stiffness_n_m2, finger_length_m, self.max_pressure_pa)

    def check_moment_gain(self, finger_length_m: float) -> None:
        """Raise ``ValueError`` unless ``moment_gain_per_rad_m3`` lies below the gain's pole for a
        finger of length ``finger_length_m`` (m), so the bend stays finite up to ``max_pressure_pa``."""
        limit = self.moment_gain_limit_per_rad_m3(finger_length_m)
        if not self.moment_gain_per_rad_m3 < limit:
            raise ValueError(
                f"moment_gain_per_rad_m3={self.moment_gain_per_rad_m3!r} is invalid: valid range is "
                f"[{-MAX_MOMENT_GAIN_PER_RAD_M3}, {limit:.6g}) for bending_stiffness_n_m2="
                f"{self.bending_stiffness_n_m2!r}, max_pressure_pa={self.max_pressure_pa!r} and a finger "
                f"{finger_length_m!r} m long: at the upper end the bend diverges"
            )

    def replace(self, **changes: Any) -> ActuationParams:
        """A copy with some fields changed (validated)."""
        data = asdict(self)
        unknown = set(changes) - set(data)
        if unknown:
            raise TypeError(f"unknown ActuationParams field(s): {sorted(unknown)}")
        data.update(changes)
        return ActuationParams(**data)

    @property
    def solref(self) -> tuple[float, float]:
        """MuJoCo ``solref`` of finger contacts."""
        return (self.contact_timeconst_s, self.contact_dampratio)

    @property
    def solimp(self) -> tuple[float, float, float, float, float]:
        """MuJoCo ``solimp`` of finger contacts."""
        return (self.contact_dmin, self.contact_dmax, self.contact_width_m, 0.5, 2.0)

    def to_dict(self) -> dict[str, Any]:
        """Field name -> value, SI, for JSON (``hinge_layout`` only where it applies)."""
        data = asdict(self)
        if data["hinge_layout"] is None:
            del data["hinge_layout"]
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ActuationParams:
        """Build from a mapping of field names; unknown keys raise ``ValueError``."""
        names = {f.name for f in fields(cls)}
        unknown = set(data) - names
        if unknown:
            raise ValueError(f"unknown ActuationParams keys {sorted(unknown)}; valid keys are {sorted(names)}")
        return cls(**data)


FITTED_FILE_FORMAT = "softgrip_env fitted actuation v1"
"""The ``"format"`` of a fitted actuation file (written by ``softgrip calibrate``)."""

REQUIRED_FILE_PARAMS = (
    "finger_model",
    "bending_stiffness_n_m2",
    "moment_per_pressure_m3",
    "moment_gain_per_rad_m3",
    "neutral_axis_depth_m",
)
"""Keys an actuation file's ``"params"`` must have: the finger model and the quantities a
calibration fits (:attr:`~softgrip_env.mjcf.finger_models.base.FingerModel.fit_fields`). Without
them the file would silently build the physical estimate."""


class ActuationFileWarning(UserWarning):
    """An actuation file leaves out parameters that have a documented default; the warning names them."""


def load_actuation_file(path: str | Path) -> ActuationParams:
    """Read ``ActuationParams`` from a fitted-parameter JSON file (its ``"params"`` object).

    Schema: a JSON object whose ``"params"`` object holds every key of :data:`REQUIRED_FILE_PARAMS`;
    any other ``ActuationParams`` field it leaves out takes its documented default (the class
    attributes above: contact softness, friction, damping, pressure lag and bound) with an
    :class:`ActuationFileWarning` naming them, and ``"source"`` defaults to the file's name. A
    ``"format"``, where given, must be :data:`FITTED_FILE_FORMAT`.

    Raises:
        ValueError: the file cannot be read as JSON, is not a fitted-parameter file, lacks a
            required key, has an unknown key or an invalid value; the message names the file.
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"actuation file {path}: cannot be read as JSON ({exc})") from exc
    if not isinstance(data, dict) or not isinstance(data.get("params"), dict):
        raise ValueError(f"actuation file {path}: no 'params' object")
    if "format" in data and data["format"] != FITTED_FILE_FORMAT:
        raise ValueError(f"actuation file {path}: format={data['format']!r} is not {FITTED_FILE_FORMAT!r}")
    params = dict(data["params"])
    missing = [k for k in REQUIRED_FILE_PARAMS if k not in params]
    if missing:
        raise ValueError(
            f"actuation file {path}: 'params' lacks the required key(s) {missing}; required: "
            f"{list(REQUIRED_FILE_PARAMS)}"
        )
    if params.get("finger_model") == CHAIN_MODEL:
        # chain files written before the layout was a parameter were fitted with hinges at the
        # segments' starts
        params.setdefault("hinge_layout", LEGACY_HINGE_LAYOUT)
    implied = ("source", "hinge_layout")
    defaulted = [f.name for f in fields(ActuationParams) if f.name not in params and f.name not in implied]
    if defaulted:
        warnings.warn(
            f"actuation file {path}: 'params' leaves out {defaulted}; they take the documented defaults of "
            f"ActuationParams ({', '.join(f'{k}={getattr(ActuationParams, k)!r}' for k in defaulted)})",
            ActuationFileWarning,
            stacklevel=2,
        )
    params.setdefault("source", str(path.name))
    try:
        return ActuationParams.from_dict(params)
    except ValueError as exc:
        raise ValueError(f"actuation file {path}: {exc}") from exc


def default_actuation(finger_model: str) -> ActuationParams:
    """The default ``ActuationParams`` of ``finger_model``: its default fitted file
    (:attr:`~softgrip_env.mjcf.finger_models.base.FingerModel.default_fitted_file`), else the physical
    estimate.

    Raises:
        ValueError: an unknown finger model.
    """
    name = registry.get(finger_model).default_fitted_file
    if name is None:
        return ActuationParams(finger_model=finger_model)
    return load_actuation_file(paths.fitted_dir() / name)
