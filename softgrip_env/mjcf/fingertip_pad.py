"""Fluid-filled fingertip pad: a soft contact on each finger's tip fitted to the analytic fluid-finger model.

The pad is the semi-cylindrical, thin-walled, fluid-filled fingertip of Subramaniam and Marappan
(2014) (:mod:`softgrip_env.analytical.fluid_finger`) bonded with its flat cover on the inner
(strain-limiting, ``+x``) face of the finger's tip segment, its axis across the finger (``y``). In
MuJoCo it is a rigid ellipsoid whose contact softness (``solref``/``solimp``) reproduces the analytic
load-deflection curve; the fit is :mod:`softgrip_env.calibration.fingertip_pad_fit` and the fitted
pads are ``calibration/fitted/fingertip_pad_<p>kpa.json`` (read them with :func:`load_fingertip_pad`).

Size (defaults)
---------------
The paper's finger (R = 10 mm, t = 2 mm, 30 mm long) does not fit the gripper: it would stand 10 mm
proud of the inner face, twice the 5 mm between the inner face and the ball at the default radial
spacing of 30 mm, so the open fingers would already press the ball, and its 20 mm footprint is more
than twice the flat inner face of the tip segment (7.6 mm with 6 segments). The default pad keeps
the paper's proportion ``t / R = 0.2`` and is sized to the tip: ``R = 3.75 mm`` (its 7.5 mm footprint
fits on the tip segment's inner face), ``t = 0.75 mm`` and a length of 20 mm, the finger's width. The
analytic model is scale-free in this sense: at equal initial pressure, ``b / R`` and ``W2 / (E R)`` are
the same functions of each other for every ``R`` at fixed ``t / R``, so the default pad is the paper's
finger scaled by 0.375. Inflated to 0-20 kPa it stands 3.75-4.32 mm proud of the inner face, which
leaves 0.6-1.2 mm to the ball at RS 30 mm with the fingers open (at rest under gravity); the pads
touch the ball from 2-4 kPa chamber pressure on, where the bare fingers need 15 kPa.

Contact law
-----------
MuJoCo's soft contact, with ``solref = (-S, -B)`` (direct stiffness and damping) and
``solimp = (d0, dmax, width, midpoint, power)``, holds a static normal force

    ``F(r) = S d(r)^2 r / (dmax^2 (1 - d(r)) A)``

at penetration ``r``, where ``d(r)`` is the impedance (``d0`` at ``r = 0`` rising along MuJoCo's
sigmoid to ``dmax`` at ``r = width``) and ``A`` (1/kg) is the inverse weight MuJoCo uses for the
contact row (the regulariser is ``R = (1 - d) / d A``; the static force is ``aref / R``). ``A`` is not
a property of the pad: it is MuJoCo's diagonal approximation of the contact-space inverse inertia of
the bodies in contact, and under ``integrator="discrete"`` it includes the implicit hinge stiffness
and damping (``M + h D + h^2 K``), so it changes with the finger model, the timestep and the object.
The pad therefore stores the law in force terms, ``contact_stiffness_n_per_m = S / A`` (N/m):

    ``F(r) = K d(r)^2 r / (dmax^2 (1 - d(r)))``                      (:meth:`FingertipPad.static_force_n`)

and :func:`add_fingertip_pads` measures ``A`` of every pad in the model being built (a probe contact
at ``qpos0``, :func:`contact_inverse_weight`) and sets ``S = K A``, ``B = 2 zeta sqrt(S)`` with the
pad's damping ratio ``zeta`` (critical at 1 in MuJoCo's direct format). ``A`` is measured with the
scene's object as the partner (the ball, welded or free; a fixed probe in the ``free`` scene), so the
law holds for pad-object contacts; against the fixed base plate in the ``lifting_ball`` scene the pad
is stiffer by ``A_pad+ball / A_pad``. MuJoCo freezes ``A`` at ``qpos0`` but corrects it with the
configuration under ``discrete``: for the chain finger it grows by a few per cent as the finger bends
(``calibration/fingertip_pad.md`` gives the measured drift), for the rod it stays put.

Mass
----
The pad's mass is added to the tip body: the fluid (SAE-30 oil, the paper's fill, 880 kg/m^3) over
the inflated cross-section, the wall (silicone, :data:`softgrip_env.mjcf.fingers.SILICONE_DENSITY_KG_M3`)
``pi R t L`` (the wall's volume does not change as it stretches) and two semicircular end walls of
thickness ``t``: 0.64-0.73 g for the default pad at 0-20 kPa (0.69 g at 10 kPa), against 4.5 g for
the tip segment and 20 g for the finger. Its inertia is that of a uniform half-elliptic cylinder
(semi-axes: inflated depth and ``R``).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from softgrip_env import ranges
from softgrip_env.checks import check_real
from softgrip_env.geometry.gripper import GripperGeometry
from softgrip_env.mjcf import names
from softgrip_env.mjcf.finger_models import registry
from softgrip_env.mjcf.fingers import FINGER_CONAFFINITY, FINGER_CONTYPE, SILICONE_DENSITY_KG_M3
from softgrip_env.units import MM

FILE_FORMAT = "softgrip_env fitted fingertip pad v1"
"""``format`` of a fitted pad JSON file."""

SAE30_OIL_DENSITY_KG_M3 = 880.0
"""SAE-30 engine oil at 20 C (kg/m^3), the fluid of the paper's fingers."""

MIN_IMPEDANCE = 1e-4
MAX_IMPEDANCE = 0.9999
"""MuJoCo clamps the impedance to [mjMINIMP, mjMAXIMP] = [0.0001, 0.9999]."""

DEFAULT_RADIUS_M = 3.75 * MM
"""Default pad radius ``R`` (m): its 2R footprint fits the tip segment's 7.6 mm inner face (module docstring)."""

DEFAULT_WALL_THICKNESS_M = 0.75 * MM
"""Default wall thickness (m): the paper's ``t / R = 0.2``."""

DEFAULT_LENGTH_M = 20.0 * MM
"""Default pad length (m): the finger's width."""

PROBE_RADIUS_M = 5.0 * MM
"""Radius of the temporary sphere that touches each pad while its inverse weight is measured (m)."""


def _check_range(
    obj: Any, name: str, lo: float, hi: float, *, lo_open: bool = False, hi_open: bool = False, reason: str = ""
) -> None:
    """Check ``obj.name`` with :func:`softgrip_env.checks.check_real` and store it as a plain float."""
    value = check_real(name, getattr(obj, name), lo, hi, lo_open=lo_open, hi_open=hi_open, reason=reason)
    object.__setattr__(obj, name, value)


def mujoco_impedance(penetration_m: float | np.ndarray, solimp: tuple[float, ...]) -> np.ndarray:
    """MuJoCo's contact impedance ``d(r)`` for a penetration, as the engine computes it.

    Args:
        penetration_m: penetration depth ``r >= 0`` (m), scalar or array.
        solimp: ``(d0, dmax, width_m, midpoint, power)`` (dimensionless except the width, m).

    Returns:
        The impedance (dimensionless), clamped to ``[0.0001, 0.9999]`` like the engine's.
    """
    d0, dmax, width, mid, power = solimp
    r = np.abs(np.asarray(penetration_m, dtype=float))
    if d0 == dmax or width <= 0.0:
        d = np.full_like(r, 0.5 * (d0 + dmax))
    else:
        x = np.clip(r / width, 0.0, 1.0)
        if power == 1.0:
            y = x
        else:
            lower = x**power / mid ** (power - 1.0)
            upper = 1.0 - (1.0 - x) ** power / (1.0 - mid) ** (power - 1.0)
            y = np.where(x <= mid, lower, upper)
        d = d0 + y * (dmax - d0)
    return np.clip(d, MIN_IMPEDANCE, MAX_IMPEDANCE)


@dataclasses.dataclass(frozen=True, kw_only=True)
class FingertipPad:
    """A fluid-filled fingertip pad and its fitted MuJoCo contact law (SI units).

    Attributes:
        radius_m: mean radius ``R`` of the semicircular wall (m); the pad's footprint on the
            finger is ``2 R`` along the finger.
        wall_thickness_m: wall thickness ``t`` (m), in ``(0, radius_m)``.
        length_m: length of the semi-cylinder, across the finger (m).
        initial_pressure_pa: initial gauge fluid pressure ``p1`` the law was fitted at (Pa).
        young_modulus_pa: wall Young's modulus of the analytic model the law was fitted to (Pa).
        inflated_depth_m: depth of the inflated wall's lowest point below the cover,
            ``R1 + OO1`` of the analytic initial state (m); the ellipsoid stands this far proud of
            the inner face.
        fluid_area_m2: fluid cross-section of the inflated pad, ``2 A1`` (m^2).
        fluid_density_kg_m3: density of the fill (kg/m^3).
        wall_density_kg_m3: density of the wall (kg/m^3).
        contact_stiffness_n_per_m: ``K`` of the static law ``F = K d^2 r / (dmax^2 (1 - d))`` (N/m),
            MuJoCo's direct ``solref`` stiffness per unit inverse weight.
        impedance_min: ``solimp[0]``, impedance at zero penetration (dimensionless).
        impedance_max: ``solimp[1]``, impedance from ``impedance_width_m`` on (dimensionless).
        impedance_width_m: ``solimp[2]``, penetration over which the impedance rises (m).
        impedance_midpoint: ``solimp[3]``, inflection of the impedance sigmoid (fraction of the width).
        impedance_power: ``solimp[4]``, power of the impedance sigmoid (dimensionless, >= 1).
        damping_ratio: contact damping as a fraction of MuJoCo's critical ``2 sqrt(S)`` (dimensionless).
        source: where the law comes from (a fitted file name, or a description).
    """

    radius_m: float = DEFAULT_RADIUS_M
    wall_thickness_m: float = DEFAULT_WALL_THICKNESS_M
    length_m: float = DEFAULT_LENGTH_M
    initial_pressure_pa: float
    young_modulus_pa: float
    inflated_depth_m: float
    fluid_area_m2: float
    fluid_density_kg_m3: float = SAE30_OIL_DENSITY_KG_M3
    wall_density_kg_m3: float = SILICONE_DENSITY_KG_M3
    contact_stiffness_n_per_m: float
    impedance_min: float
    impedance_max: float
    impedance_width_m: float
    impedance_midpoint: float
    impedance_power: float
    damping_ratio: float = 1.0
    source: str = "unfitted"

    def __post_init__(self) -> None:
        # a pad on a finger: its sizes are those of a finger's parts (softgrip_env.ranges)
        # (a film thinner than 1 um is no moulded wall, and a pad under 10 um across holds no fluid;
        # the bounds also keep the ranges below from collapsing or underflowing to empty ones)
        r_max = ranges.FINGER_FEATURE_M.hi
        _check_range(self, "radius_m", 1e-5, r_max, reason=ranges.FINGER_FEATURE_M.reason)
        r = self.radius_m
        _check_range(self, "wall_thickness_m", 1e-6, r, hi_open=True, reason=f"thinner than radius_m={r!r}")
        _check_range(self, "length_m", 0.0, ranges.FINGER_SECTION_M.hi, lo_open=True, reason="across a finger")
        _check_range(
            self,
            "young_modulus_pa",
            6 * ranges.YEOH_C10_PA.lo,
            6 * ranges.YEOH_C10_PA.hi,
            reason="an elastomer, E = 6 C10",
        )
        p_max = 2.0 * self.wall_thickness_m * self.young_modulus_pa / r
        _check_range(
            self,
            "initial_pressure_pa",
            0.0,
            p_max,
            hi_open=True,
            reason=f"below 2 wall_thickness_m young_modulus_pa / radius_m = 2 x {self.wall_thickness_m!r} x "
            f"{self.young_modulus_pa!r} / {r!r}",
        )
        # The inflated arc passes through the cover's edges and bulges below the semicircle.
        _check_range(self, "inflated_depth_m", r * (1.0 - 1e-9), 10.0 * r, reason=f"1 to 10 times radius_m={r!r}")
        semicircle = 0.5 * math.pi * r**2
        _check_range(
            self,
            "fluid_area_m2",
            semicircle * (1.0 - 1e-9),
            100.0 * semicircle,
            reason=f"1 to 100 times the half disc of radius_m={r!r}",
        )
        _check_range(self, "fluid_density_kg_m3", 0.0, 25e3)
        _check_range(self, "wall_density_kg_m3", 0.0, 25e3)
        _check_range(self, "contact_stiffness_n_per_m", 0.0, math.inf, lo_open=True, hi_open=True)
        _check_range(self, "impedance_min", MIN_IMPEDANCE, MAX_IMPEDANCE)
        _check_range(self, "impedance_max", MIN_IMPEDANCE, MAX_IMPEDANCE)
        _check_range(self, "impedance_width_m", 0.0, 0.1, lo_open=True)
        _check_range(self, "impedance_midpoint", 0.0, 1.0, lo_open=True, hi_open=True)
        _check_range(self, "impedance_power", 1.0, 100.0)
        _check_range(self, "damping_ratio", 0.0, 10.0, lo_open=True)
        if not isinstance(self.source, str):
            raise ValueError(f"source={self.source!r} is invalid: it must be a string")

    # ------------------------------------------------------------------ contact law
    @property
    def solimp(self) -> tuple[float, float, float, float, float]:
        """MuJoCo ``solimp`` of the pad geoms."""
        return (
            self.impedance_min,
            self.impedance_max,
            self.impedance_width_m,
            self.impedance_midpoint,
            self.impedance_power,
        )

    def static_force_n(self, penetration_m: float | np.ndarray) -> np.ndarray:
        """Static normal force MuJoCo's soft contact holds at a penetration (module docstring).

        Args:
            penetration_m: penetration ``r >= 0`` of the pad into the object (m).

        Returns:
            ``K d(r)^2 r / (dmax^2 (1 - d(r)))`` (N), same shape as the input.
        """
        r = np.asarray(penetration_m, dtype=float)
        d = mujoco_impedance(r, self.solimp)
        return self.contact_stiffness_n_per_m * d * d * r / (self.impedance_max**2 * (1.0 - d))

    def solref(self, inverse_weight_per_kg: float) -> tuple[float, float]:
        """MuJoCo direct-format ``solref`` that gives this law for a contact row of a given inverse weight.

        Args:
            inverse_weight_per_kg: MuJoCo's inverse weight ``A`` of the contact row (1/kg), as
                :func:`contact_inverse_weight` measures it.

        Returns:
            ``(-S, -B)`` with ``S = K A`` (1/s^2) and ``B = 2 zeta sqrt(S)`` (1/s).
        """
        inverse_weight_per_kg = check_real("inverse_weight_per_kg", inverse_weight_per_kg, 0.0, 1e12, lo_open=True)
        stiffness = self.contact_stiffness_n_per_m * inverse_weight_per_kg
        return (-stiffness, -2.0 * self.damping_ratio * math.sqrt(stiffness))

    # ------------------------------------------------------------------ mass
    @property
    def fluid_mass_kg(self) -> float:
        """Mass of the fill over the inflated cross-section (kg)."""
        return self.fluid_area_m2 * self.length_m * self.fluid_density_kg_m3

    @property
    def wall_mass_kg(self) -> float:
        """Mass of the curved wall ``pi R t L`` and the two end walls ``fluid_area t`` (kg)."""
        curved = math.pi * self.radius_m * self.wall_thickness_m * self.length_m
        ends = 2.0 * self.fluid_area_m2 * self.wall_thickness_m
        return (curved + ends) * self.wall_density_kg_m3

    @property
    def mass_kg(self) -> float:
        """Total pad mass, fluid and wall (kg)."""
        return self.fluid_mass_kg + self.wall_mass_kg

    def inertia_about_centroid(self) -> tuple[float, np.ndarray]:
        """Centroid offset from the cover and the inertia of a uniform half-elliptic cylinder.

        Pad frame: ``x`` out of the cover (the depth, semi-axis ``inflated_depth_m``), ``y`` along the
        axis (``length_m``), ``z`` along the finger (semi-axis ``radius_m``).

        Returns:
            ``(x_c, I)``: the centroid's distance from the cover (m) and the 3x3 inertia about the
            centroid in the pad frame (kg m^2).
        """
        m, a, r, ell = self.mass_kg, self.inflated_depth_m, self.radius_m, self.length_m
        x_c = 4.0 * a / (3.0 * math.pi)
        x2 = a * a / 4.0 - x_c * x_c  # second moment of the half-ellipse about its centroid, per mass
        z2, y2 = r * r / 4.0, ell * ell / 12.0
        return x_c, m * np.diag([y2 + z2, x2 + z2, x2 + y2])

    # ------------------------------------------------------------------ files
    def to_dict(self) -> dict[str, Any]:
        """Field name -> value, SI, for JSON."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> FingertipPad:
        """Build from a mapping of field names; unknown keys raise ``ValueError``."""
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"unknown FingertipPad keys {sorted(unknown)}; valid keys are {sorted(known)}")
        return cls(**data)


def load_fingertip_pad(path: str | Path) -> FingertipPad:
    """Read a fitted pad file (``calibration/fitted/fingertip_pad_<p>kpa.json``).

    Raises:
        ValueError: the file cannot be read, is not a fitted pad file, or holds invalid values.
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"fingertip pad file {path}: cannot be read as JSON ({exc})") from exc
    if not isinstance(data, dict) or data.get("format") != FILE_FORMAT or not isinstance(data.get("pad"), dict):
        raise ValueError(f"fingertip pad file {path}: not a {FILE_FORMAT!r} file with a 'pad' object")
    try:
        return FingertipPad.from_dict(data["pad"])
    except (TypeError, ValueError) as exc:
        raise ValueError(f"fingertip pad file {path}: {exc}") from exc


# ---------------------------------------------------------------------- inverse weight
def contact_inverse_weight(model: mujoco.MjModel, data: mujoco.MjData, contact_id: int) -> float:
    """MuJoCo's inverse weight ``A`` (1/kg) of a contact's normal row, from the constraint data.

    At rest a soft contact holds ``F = aref / R`` with ``R = (1 - d) / d A`` and
    ``aref = -k r`` scaled by the integrator; ``A`` is recovered as ``K d^2 r / ((1 - d) F)`` from the
    row's stiffness ``K``, impedance ``d`` and penetration ``r`` (``mjData.efc_KBIP``, ``efc_pos``).
    Call it after ``mj_forward`` with the bodies at rest (``qvel = 0``) and the contact penetrating.

    Args:
        model: compiled model.
        data: data after ``mj_forward``.
        contact_id: index into ``data.contact``.

    Returns:
        The inverse weight (1/kg) for which :meth:`FingertipPad.solref` reproduces the static law.

    Raises:
        ValueError: the contact has no constraint row or does not penetrate.
    """
    c = data.contact[contact_id]
    adr = int(c.efc_address)
    if adr < 0:
        raise ValueError(f"contact {contact_id} has no constraint row (excluded or not active)")
    stiffness, _damping, imp, _imp_p = data.efc_KBIP[adr]
    r = -(float(data.efc_pos[adr]) - float(data.efc_margin[adr]))
    force = float(data.efc_aref[adr]) / float(data.efc_R[adr])
    if not (r > 0.0 and force > 0.0):
        raise ValueError(f"contact {contact_id} does not penetrate (r={r!r} m, static force {force!r} N)")
    return float(stiffness * imp * imp * r / ((1.0 - imp) * force))


# ---------------------------------------------------------------------- builder
def _tip_body(spec: mujoco.MjSpec, i: int, finger_model: str) -> mujoco.MjsBody:
    body = registry.get(finger_model).tip_body(spec, i)
    if body is None:
        raise ValueError(f"finger {i} has no tip body in this spec: add the {finger_model} fingers before the pads")
    return body


def _tip_box(body: mujoco.MjsBody) -> mujoco.MjsGeom:
    boxes = [g for g in body.geoms if g.type == mujoco.mjtGeom.mjGEOM_BOX and g.contype == FINGER_CONTYPE]
    if len(boxes) != 1:
        raise ValueError(f"tip body {body.name!r} has {len(boxes)} collision boxes, expected 1")
    return boxes[0]


def _add_mass(body: mujoco.MjsBody, pad: FingertipPad, cover_centre: np.ndarray, geom: mujoco.MjsGeom) -> None:
    """Add the pad's mass and inertia to the tip body (its explicit inertial, or the pad geom's mass)."""
    m_p = pad.mass_kg
    if m_p == 0.0:
        return
    if not body.explicitinertial:
        geom.mass = m_p
        return
    x_c, inertia_p = pad.inertia_about_centroid()
    c_p = cover_centre + np.array([x_c, 0.0, 0.0])
    m_b = float(body.mass)
    c_b = np.array(body.ipos, dtype=float)
    f = np.array(body.fullinertia, dtype=float)
    if np.all(np.isfinite(f)):
        inertia_b = np.array([[f[0], f[3], f[4]], [f[3], f[1], f[5]], [f[4], f[5], f[2]]])
    else:  # diagonal inertia in the frame iquat
        flat = np.zeros(9)
        mujoco.mju_quat2Mat(flat, np.array(body.iquat, dtype=float))
        rot = flat.reshape(3, 3)
        inertia_b = rot @ np.diag(np.array(body.inertia, dtype=float)) @ rot.T
    m = m_b + m_p
    c = (m_b * c_b + m_p * c_p) / m

    def shifted(mass: float, inertia: np.ndarray, offset: np.ndarray) -> np.ndarray:
        return inertia + mass * (offset @ offset * np.eye(3) - np.outer(offset, offset))

    total = shifted(m_b, inertia_b, c_b - c) + shifted(m_p, inertia_p, c_p - c)
    body.mass = m
    body.ipos = c
    body.iquat = [1.0, 0.0, 0.0, 0.0]
    body.fullinertia = [total[0, 0], total[1, 1], total[2, 2], total[0, 1], total[0, 2], total[1, 2]]


def add_fingertip_pads(spec: mujoco.MjSpec, gripper: GripperGeometry, pad: FingertipPad, *, finger_model: str) -> None:
    """Add a fingertip pad to every finger of a gripper spec (called by the builder after the fingers).

    Each finger's tip body (the last chain link, or the rod's tip cap) gets the collision ellipsoid
    ``finger<i>_pad`` (semi-axes: ``inflated_depth_m`` out of the inner face, ``length_m / 2`` across
    the finger, ``radius_m`` along it), centred on the inner face of the tip segment, with the
    finger geoms' collision bits, friction and condim, ``priority=1`` and the pad's ``solimp``; a
    visual twin ``finger<i>_pad_visual``; and the pad's mass. The ``solref`` is set from the pad's
    force law and the inverse weight measured with a probe contact (module docstring), which costs
    one extra compile of the spec.

    Args:
        spec: the gripper spec, its fingers already added.
        gripper: the layout the spec was built from.
        pad: the pad and its fitted contact law.
        finger_model: a registered finger model (:mod:`softgrip_env.mjcf.finger_models.registry`).

    Raises:
        TypeError: ``pad`` is not a :class:`FingertipPad`.
        ValueError: bad ``finger_model``, or the pad does not fit the tip segment's inner face.
        RuntimeError: the probe contact that measures the inverse weight did not form.
    """
    if not isinstance(pad, FingertipPad):
        raise TypeError(f"fingertip_pad={pad!r} must be a FingertipPad or None")
    registry.check_name(finger_model)
    width = gripper.finger.width_m
    if pad.length_m > width * (1.0 + 1e-9):
        raise ValueError(f"length_m={pad.length_m!r} is invalid: valid range is (0, {width!r}] (the finger width)")
    pads, crowns_finger = [], []
    for i in range(gripper.n_fingers):
        body = _tip_body(spec, i, finger_model)
        box = _tip_box(body)
        face_x = float(box.pos[0] + box.size[0])  # inner face, in the tip body frame
        half_face = float(box.size[2])  # the box spans the tip segment's flat inner face along z
        if pad.radius_m > half_face * (1.0 + 1e-9):
            raise ValueError(
                f"radius_m={pad.radius_m!r} is invalid: valid range is (0, {half_face!r}] (half the "
                f"{2 * half_face!r} m flat inner face of the tip segment)"
            )
        cover = np.array([face_x, 0.0, float(box.pos[2])])
        geom = body.add_geom(
            name=names.pad_geom(i),
            type=mujoco.mjtGeom.mjGEOM_ELLIPSOID,
            size=[pad.inflated_depth_m, pad.length_m / 2, pad.radius_m],
            pos=cover,
            contype=FINGER_CONTYPE,
            conaffinity=FINGER_CONAFFINITY,
            condim=box.condim,
            friction=list(box.friction),
            solimp=list(pad.solimp),
            solref=[-1.0, -2.0],  # replaced below, once the inverse weight is known
            priority=1,
            group=3,
            density=0,
            rgba=[0.2, 0.6, 0.9, 0.3],
        )
        body.add_geom(
            name=names.pad_visual(i),
            type=mujoco.mjtGeom.mjGEOM_ELLIPSOID,
            size=[pad.inflated_depth_m, pad.length_m / 2, pad.radius_m],
            pos=cover,
            contype=0,
            conaffinity=0,
            group=1,
            density=0,
            material="silicone" if spec.material("silicone") is not None else "",
        )
        _add_mass(body, pad, cover, geom)
        pads.append(geom)
        # at qpos0 the tip body is a translated copy of the finger frame whose inner face is x = 0
        # and whose hinge lies at s = tip_end - face length (see softgrip_env.mjcf.fingers)
        s_hinge = float(gripper.finger.tip_end_s_m(0.0)) - 2.0 * half_face
        crowns_finger.append(np.array([pad.inflated_depth_m, 0.0, -s_hinge + cover[2]]))
    weights = _probe_inverse_weights(spec, gripper, pad, crowns_finger)
    for geom, a in zip(pads, weights, strict=True):
        geom.solref = list(pad.solref(a))


def _probe_inverse_weights(
    spec: mujoco.MjSpec, gripper: GripperGeometry, pad: FingertipPad, crowns_finger: list[np.ndarray]
) -> list[float]:
    """Inverse weight of each pad's contact with the scene's object, measured at ``qpos0``.

    A sphere that touches each pad's crown is added to the ball's body (welded or free, so its
    inertia counts as the object's does), or to the world in a scene without a ball; the spec is
    compiled, the contacts are read at rest and the spheres are deleted again.
    """
    partner = spec.body(names.BALL)
    origin = np.zeros(3) if partner is None else np.array(partner.pos, dtype=float)
    if partner is None:
        partner = spec.worldbody
    depth = 0.5 * min(pad.impedance_width_m, pad.inflated_depth_m)
    probes = []
    for i, crown in enumerate(crowns_finger):
        rot = gripper.finger_rotation(i)
        centre = gripper.finger_root_m(i) + rot @ (crown + np.array([PROBE_RADIUS_M - depth, 0.0, 0.0]))
        probes.append(
            partner.add_geom(
                name=names.pad_probe_geom(i),
                type=mujoco.mjtGeom.mjGEOM_SPHERE,
                size=[PROBE_RADIUS_M, 0.0, 0.0],
                pos=centre - origin,
                contype=0,
                conaffinity=FINGER_CONTYPE,
                density=0,
                mass=0,
            )
        )
    try:
        model = spec.compile()
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        weights = []
        for i in range(len(crowns_finger)):
            g_pad = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, names.pad_geom(i))
            g_probe = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, names.pad_probe_geom(i))
            found = [k for k in range(data.ncon) if set(data.contact[k].geom) == {g_pad, g_probe}]
            if len(found) != 1:
                raise RuntimeError(
                    f"the probe contact with {names.pad_geom(i)!r} did not form ({len(found)} contacts): the tip body "
                    "is not where softgrip_env.mjcf.fingers puts it at qpos0"
                )
            weights.append(contact_inverse_weight(model, data, found[0]))
    finally:
        for p in probes:
            spec.delete(p)
    return weights
