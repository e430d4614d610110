"""Analytical model of the fluid-filled semi-cylindrical fingertip of Subramaniam and Marappan (2014).

Source: P. Subramaniam, R. Marappan, "Fluid Filled Hyper Elastic Robot Finger Model With and Without
Initial Pressure for Object Manipulation", Section II. The
paper numbers only two equations, (1) and (2); the others are cited here by the symbol they define, in
the order they appear in Section II: [Delta-l], [phi], [OO1], [A1], [t1], [A-deform], [F_N], [Ft] and
[balance].

All quantities are SI (m, N, Pa, rad); forces are per unit length of finger (N/m), as in the paper's
"unit length" treatment, so areas are cross-section areas (m^2).

Geometry
--------
The cross-section is a semicircle of mean radius ``R`` hanging below a rigid flat cover ``LM`` (the
diameter, length 2R), wall thickness ``t``, filled with an incompressible fluid. By symmetry one
quarter is analysed: axis ``x`` horizontal from the symmetry line, ``y`` up, the cover at ``y = 0``,
the fixed wall end ``M = (R, 0)`` and the cover centre ``O = (0, 0)``. The unstretched quarter wall is
``l = pi R / 2``. The wall is linear elastic with Young's modulus ``E`` (tension per unit length
``Ft = t E (l_current - l) / l``, [Ft]; the paper calls the material hyperelastic but uses this linear
law, with ``E`` read as a secant modulus).

Initial pressure state (paper, Fig. 1)
--------------------------------------
A gauge pressure ``p1`` inflates the wall into a circular arc of radius ``R1`` about ``O1``, a point
``OO1`` below ``O``, still through ``M``. With ``phi`` the angle ``M O1 M1`` (``M1`` level with
``O1``)::

    R1 = R / cos(phi),   OO1 = R tan(phi)                                  [OO1]
    l1 = R1 (pi/2 + phi)                                                   (2)
    A1 = R1^2 (pi/2 + phi) / 2 + OO1 R / 2                                 [A1]
    t1 = l t / l1                                                          [t1]

(the paper writes [A1] with ``phi`` in degrees, ``pi R1^2 (90 + phi)/360``; it is the sector about
``O1`` plus the triangle ``O O1 M``). The cover carries ``W1 = 2 p1 R`` and each end reacts
``W1/2 = p1 R`` vertically. The paper then elongates the wall by the vertical reaction,
``Delta-l = (W1/2) l / (t E)`` [Delta-l], and with (1) ``l1 = l + Delta-l`` and (2) obtains [phi]::

    l/R + p1 l/(t E) = (pi/2 + phi) / cos(phi)                  (as printed)

*Reading used here.* The paper also states that the tangential force ``Ft1`` at ``M`` acts at the angle
``phi`` to the vertical. The force that stretches the wall is that tangential force,
``Ft1 = (W1/2) / cos(phi) = p1 R1`` (which is also Laplace's law for the arc), so [Delta-l] is taken as
``Ft1 l / (t E)`` and [phi] becomes::

    (l/R) cos(phi) + p1 l/(t E) = pi/2 + phi                  (solved for phi with brentq)

The two versions differ by the factor ``cos(phi)`` in the tension (0.990 at ``p1 = 0.02 MPa`` with the
default ``E``). Only this reading makes the loaded state below reproduce the initial state exactly at
zero deflection (``p_r = p1`` and zero applied load at ``b = 0``); with the printed one the unloaded
finger would already carry a small negative load. The left side grows with ``phi`` and a root exists
for ``0 <= p1 < 2 t E / R``, which is the valid pressure range.

Loaded state (paper, Fig. 2)
----------------------------
The finger is pressed on a rigid flat plate by a load ``W2`` per unit length; the cover moves down by
the vertical deflection ``b``. The plate lies at depth ``H = R1 + OO1 - b`` below the cover. The wall is
flat on the plate from the axis to the contact edge ``N = (w, -H)`` (``w`` is the semi contact width)
and is a circular arc of radius ``R2`` from ``N`` to ``M``, tangent to the plate at ``N`` (the paper:
"tangential to the bottom plate at the contact point"), so its centre is ``C = (w, R2 - H)``. Passing
through ``M`` fixes::

    R2 = ((R - w)^2 + H^2) / (2 H),   2 alpha = atan2(R - w, R2 - H)

with ``2 alpha`` the angle the arc ``MN`` subtends at ``C``. The deformed quarter area is [A-deform]::

    A = w H + (R - w) H / 2 + R2^2 (2 alpha - sin(2 alpha)) / 2

*Reading used here.* The paper prints the last term as ``R2^2 (alpha - sin(alpha)) / 2`` while calling
``2 alpha`` the subtended angle. That term is the circular segment between the chord ``MN`` and the
arc, whose area is ``R2^2 (2 alpha - sin 2 alpha) / 2`` for a subtended angle ``2 alpha``; only this
version returns the undeformed area at ``b = 0`` (``pi R^2 / 4`` without initial pressure), so the
printed ``alpha`` is read as the full subtended angle. Incompressibility gives ``A(w; b) = A1``, solved
for ``w`` with brentq (``A`` rises monotonically with ``w``); ``w`` is limited to ``[0, R]``, which
bounds the deflection by the ``b`` at which ``w`` reaches ``R``.

Wall: frictionless contact keeps the tension uniform, so the stretched quarter length is
``l2 = w + 2 alpha R2``, the tension ``Ft = t E (l2 - l) / l`` [Ft] (total elongation from the
stress-free wall, area ``t x 1``), the thickness ``t2 = l t / l2`` and the reported wall stress
``sigma = Ft / t2`` (true stress in the thinned wall, which is why the paper introduces ``t2``).

Fluid pressure: the fluid pushes on the free wall with ``F_N = p_r MN`` normal to the chord ``MN``
[F_N], and each end reacts ``F_N / 2``. The paper balances "the component of this force along a line
tangent to the free wall at the tip" against ``Ft``. *Reading used here:* the end is in equilibrium
along the direction of ``F_N / 2``; the tangent at ``M`` makes the angle ``theta = pi/2 - alpha`` with
that direction (the paper's "angle between the direction of pressure force and outer wall tensile
force"), so ``Ft cos(theta) = F_N / 2 = p_r R2 sin(alpha)``, i.e. ``p_r = Ft / R2`` (Laplace's law for
the arc). Projecting the reaction on the tangent instead (``Ft = (F_N/2) cos theta``) would not give
this exact static balance.

Force balance [balance]: the paper equates ``W/2`` with ``Ft cos(90 deg - 2 theta) + p_r w``. Here
``cos(90 deg - 2 theta) = sin(2 alpha)`` (the same for ``theta = alpha`` or ``pi/2 - alpha``, so that
ambiguity does not matter) is the vertical component of the wall tension at ``M``; both terms are taken
as resisting the load (positive). *Reading used here:* ``W`` is the total downward load, the initial
thrust ``W1 = 2 p1 R`` plus the applied ``W2`` (the paper calls ``W1`` "the total force acting on the
finger" and ``W`` "the total downward load"), so the applied load is::

    W2 = 2 (Ft sin(2 alpha) + p_r w) - 2 p1 R                       (ForceBalance.PAPER, default)

which is zero at ``b = 0``. Since ``R - w = R2 sin(2 alpha)`` and ``p_r = Ft/R2``, this equals
``2 R (p_r - p1)``: the load is carried by the rise of the fluid pressure over the whole cover width.
A thin membrane without bending stiffness would instead pass the fluid pressure straight to the plate,
``W2 = 2 p_r w`` (plate reaction over the contact width); this alternative is available as
``ForceBalance.MEMBRANE`` for comparison. It is much softer at small loads without initial pressure
and does not give the near-linear stress growth the paper reports (Fig. 7); the paper's balance does.

The paper searches ``b`` "minimising the difference" of the balance by iteration; here the applied
load is a monotonic function of ``b`` and the balance is solved with brentq on ``[0, b_max]``. A load
beyond the value at ``b_max`` (contact over the whole width) is outside the model and raises
``ValueError``; a root finder that does not converge raises :class:`FluidFingerSolveError`.

What the model reproduces, and where it departs
------------------------------------------------
With the defaults it gives the paper's trends: at equal load, a higher initial pressure narrows the
contact and reduces the deflection, and raises the wall stress; without initial pressure the stress
grows about linearly with load (``sigma = W2 R2 / (2 R t2)``, slightly sublinear as ``R2`` shrinks).
With initial pressure the stress here grows about linearly too, from the initial ``Ft1 / t1``; the
paper reports an "exponential" rise, which this linear-wall model does not produce.

Against the plane-strain FEM of the same finger (``softgrip_env.fem.plane_strain_fingertip``, wall of
equal plane-strain modulus; ``softgrip_env.experiments.fingertip_validation``) the semi contact width
agrees within 15 % from about 0.1-0.12 N/mm up to 0.5 N/mm for all four initial pressures, the model
reading 1-10 % narrower at the top of the range. Below about 0.1 N/mm the model overestimates the
width (by up to a factor 2.8 at 0.02 N/mm without initial pressure): there the 2 mm wall
(``t / R = 0.2``) carries the load by bending, which a membrane cannot, and without initial pressure
the membrane has no stiffness at first contact (``W2 ~ b^2``).

Young's modulus
---------------
The paper gives no modulus. The default ``E = 1.0 MPa`` is a soft moulding silicone: Gent's relation
between Shore A hardness and Young's modulus (A. N. Gent, Rubber Chem. Technol. 31 (1958) 896-906),
``E = 0.0981 (56 + 7.62336 S) / (0.137505 (254 - 2.54 S))`` MPa, gives 1.0 MPa at Shore 27A and
0.73-1.69 MPa over Shore 20A-40A, the usual range for liquid-moulded silicone fingers. It agrees in order
with the small-strain modulus 6 C10 = 0.66 MPa of the Yeoh constants C10 = 0.11 MPa used for
Elastosil M4601 (Shore 28A) in soft-actuator FEM (Polygerinos et al., Adv. Eng. Mater. 17 (2015)
1072). The wall law is linear, so for the paper's balance every state depends on ``E`` only through
``p1 / E`` and ``W2 / E``: results for another silicone follow by scaling.

Default load range: 0 to 0.5 N/mm (0 to 15 N on the 30 mm finger). Over it the wall strain stays below
about 15 % (linear law adequate) and the contact width below 0.6 R; the model itself runs up to
contact over the whole width (about 3.4 N/mm with the defaults).
"""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Iterable

from scipy.optimize import brentq

from softgrip_env.units import MM

DEFAULT_YOUNG_MODULUS_PA = 1.0e6
"""Default wall Young's modulus (Pa): Shore 27A silicone by Gent's relation (module docstring)."""

_AREA_RTOL = 1e-10  # relative fluid-area error accepted from the contact-width solve (target 1e-9)
_BALANCE_RTOL = 1e-9  # force-balance residual accepted from the deflection solve, relative to the total load
_MAXITER = 200


class FluidFingerSolveError(RuntimeError):
    """A root finder of the fluid-finger model did not converge or missed its tolerance."""


class ForceBalance(enum.StrEnum):
    """Which vertical force balance closes the loaded state (see the module docstring)."""

    PAPER = "paper"
    """``W1 + W2 = 2 (Ft sin 2 alpha + p_r w)``, the paper's [balance] with ``W = W1 + W2``."""

    MEMBRANE = "membrane"
    """``W2 = 2 p_r w``, plate reaction of a thin membrane without bending stiffness."""


def _check_finite(name: str, value: float) -> None:
    if not math.isfinite(value):
        raise ValueError(f"{name}={value!r} must be a finite number")


@dataclasses.dataclass(frozen=True, kw_only=True)
class FluidFinger:
    """Semi-cylindrical fluid-filled finger: geometry and wall material, SI units.

    Attributes:
        radius_m: mean radius ``R`` of the semicircular wall (m).
        wall_thickness_m: wall thickness ``t`` (m), in ``(0, radius_m)``.
        length_m: finger length ``L`` (m); the model works per unit length, ``L`` only converts
            loads per unit length to total forces.
        young_modulus_pa: wall Young's modulus ``E`` (Pa).
    """

    radius_m: float = 10.0 * MM
    wall_thickness_m: float = 2.0 * MM
    length_m: float = 30.0 * MM
    young_modulus_pa: float = DEFAULT_YOUNG_MODULUS_PA

    def __post_init__(self) -> None:
        for name in ("radius_m", "wall_thickness_m", "length_m", "young_modulus_pa"):
            _check_finite(name, getattr(self, name))
        if self.radius_m <= 0.0:
            raise ValueError(f"radius_m={self.radius_m!r} is outside the valid range (0, inf)")
        if not 0.0 < self.wall_thickness_m < self.radius_m:
            raise ValueError(
                f"wall_thickness_m={self.wall_thickness_m!r} is outside the valid range (0, radius_m={self.radius_m!r})"
            )
        if self.length_m <= 0.0:
            raise ValueError(f"length_m={self.length_m!r} is outside the valid range (0, inf)")
        if self.young_modulus_pa <= 0.0:
            raise ValueError(f"young_modulus_pa={self.young_modulus_pa!r} is outside the valid range (0, inf)")

    @property
    def quarter_wall_length_m(self) -> float:
        """Unstretched wall length of one quarter, ``l = pi R / 2`` (m)."""
        return 0.5 * math.pi * self.radius_m

    @property
    def membrane_stiffness_n_per_m(self) -> float:
        """Wall tension per unit strain, ``t E`` (N/m)."""
        return self.wall_thickness_m * self.young_modulus_pa

    @property
    def max_initial_pressure_pa(self) -> float:
        """Supremum of the initial gauge pressures the [phi] equation can solve, ``2 t E / R`` (Pa)."""
        return 2.0 * self.membrane_stiffness_n_per_m / self.radius_m

    def wall_tension_n_per_m(self, quarter_wall_length_m: float) -> float:
        """Linear-elastic wall tension [Ft] for a stretched quarter length.

        Args:
            quarter_wall_length_m: current length of one quarter of the wall (m).

        Returns:
            Tension per unit finger length, ``t E (l_current - l) / l`` (N/m).
        """
        l0 = self.quarter_wall_length_m
        return self.membrane_stiffness_n_per_m * (quarter_wall_length_m - l0) / l0

    def total_force_n(self, load_n_per_m: float) -> float:
        """Total force on the finger for a load per unit length.

        Args:
            load_n_per_m: load per unit finger length (N/m).

        Returns:
            ``load_n_per_m * length_m`` (N).
        """
        return load_n_per_m * self.length_m


@dataclasses.dataclass(frozen=True, kw_only=True)
class InitialState:
    """Inflated, unloaded finger (paper Fig. 1), quarter section.

    Attributes:
        initial_pressure_pa: gauge pressure ``p1`` (Pa).
        phi_rad: angle ``M O1 M1`` (rad).
        radius_m: arc radius ``R1`` (m).
        centre_shift_m: downward shift ``OO1`` of the arc centre (m).
        wall_length_m: stretched quarter wall length ``l1`` (m).
        wall_thickness_m: thinned wall thickness ``t1`` (m).
        wall_tension_n_per_m: tangential wall force ``Ft1 = p1 R1`` (N/m).
        quarter_area_m2: fluid area of the quarter ``A1`` (m^2).
    """

    initial_pressure_pa: float
    phi_rad: float
    radius_m: float
    centre_shift_m: float
    wall_length_m: float
    wall_thickness_m: float
    wall_tension_n_per_m: float
    quarter_area_m2: float

    @property
    def depth_m(self) -> float:
        """Depth of the lowest wall point below the cover, ``R1 + OO1`` (m)."""
        return self.radius_m + self.centre_shift_m

    @property
    def wall_stress_pa(self) -> float:
        """Wall stress ``Ft1 / t1`` (Pa)."""
        return self.wall_tension_n_per_m / self.wall_thickness_m


@dataclasses.dataclass(frozen=True, kw_only=True)
class LoadedState:
    """Finger pressed on a flat plate (paper Fig. 2), quarter section.

    Attributes:
        load_n_per_m: applied normal load ``W2`` per unit finger length (N/m).
        vertical_deflection_m: cover displacement ``b`` towards the plate (m).
        semi_contact_width_m: half width ``w`` of the flat contact (m).
        arc_radius_m: radius ``R2`` of the free wall arc (m).
        arc_half_angle_rad: ``alpha``, half the angle the free arc subtends at its centre (rad).
        fluid_pressure_pa: gauge fluid pressure ``p_r`` (Pa).
        wall_tension_n_per_m: wall tension ``Ft`` (N/m).
        wall_length_m: stretched quarter wall length ``l2`` (m).
        wall_thickness_m: thinned wall thickness ``t2`` (m).
        quarter_area_m2: fluid area of the quarter (m^2), equal to ``initial.quarter_area_m2``.
        force_balance: the balance used to compute ``load_n_per_m``.
        initial: the initial state this loaded state started from.
    """

    load_n_per_m: float
    vertical_deflection_m: float
    semi_contact_width_m: float
    arc_radius_m: float
    arc_half_angle_rad: float
    fluid_pressure_pa: float
    wall_tension_n_per_m: float
    wall_length_m: float
    wall_thickness_m: float
    quarter_area_m2: float
    force_balance: ForceBalance
    initial: InitialState

    @property
    def initial_pressure_pa(self) -> float:
        """Initial gauge pressure ``p1`` (Pa)."""
        return self.initial.initial_pressure_pa

    @property
    def depth_m(self) -> float:
        """Depth of the plate below the cover, ``H = R1 + OO1 - b`` (m)."""
        return self.initial.depth_m - self.vertical_deflection_m

    @property
    def wall_stress_pa(self) -> float:
        """Wall stress ``Ft / t2`` (Pa)."""
        return self.wall_tension_n_per_m / self.wall_thickness_m

    @property
    def theta_rad(self) -> float:
        """Paper's ``theta``: angle from the end reaction ``F_N/2`` to the tip tangent, ``pi/2 - alpha``.

        Returns:
            The angle (rad).
        """
        return 0.5 * math.pi - self.arc_half_angle_rad

    @property
    def arc_centre_m(self) -> tuple[float, float]:
        """Centre ``C`` of the free arc, ``(w, R2 - H)`` in the quarter frame (m)."""
        return (self.semi_contact_width_m, self.arc_radius_m - self.depth_m)


def _brentq(f, a: float, b: float, *, xtol: float, what: str) -> float:
    """brentq with convergence checked; raises FluidFingerSolveError instead of returning a guess."""
    try:
        root, info = brentq(f, a, b, xtol=xtol, maxiter=_MAXITER, full_output=True, disp=False)
    except ValueError as exc:  # no sign change on the bracket
        raise FluidFingerSolveError(f"{what}: no root bracketed in [{a!r}, {b!r}] ({exc})") from exc
    if not info.converged:
        raise FluidFingerSolveError(f"{what}: brentq did not converge ({info.flag}) after {info.iterations} iterations")
    return root


def _check_initial_pressure(finger: FluidFinger, initial_pressure_pa: float) -> None:
    _check_finite("initial_pressure_pa", initial_pressure_pa)
    p_max = finger.max_initial_pressure_pa
    if not 0.0 <= initial_pressure_pa < p_max:
        raise ValueError(
            f"initial_pressure_pa={initial_pressure_pa!r} is outside the valid range [0, {p_max!r}) "
            "(gauge pressure; the upper bound 2 t E / R is where the [phi] equation has no root)"
        )


def solve_initial_state(finger: FluidFinger, initial_pressure_pa: float) -> InitialState:
    """Inflate the finger to an initial gauge pressure (paper Fig. 1, equations (1), (2), [phi]).

    Args:
        finger: geometry and wall material (SI).
        initial_pressure_pa: initial gauge fluid pressure ``p1`` (Pa), in ``[0, 2 t E / R)``.

    Returns:
        The inflated state (``phi``, ``R1``, ``OO1``, ``l1``, ``t1``, ``Ft1``, ``A1``).

    Raises:
        ValueError: if the pressure is negative, not finite or too high for a solution.
        FluidFingerSolveError: if the root finder fails.
    """
    _check_initial_pressure(finger, initial_pressure_pa)
    r = finger.radius_m
    l0 = finger.quarter_wall_length_m
    strain_term = initial_pressure_pa * l0 / finger.membrane_stiffness_n_per_m  # p1 l / (t E)

    def phi_residual(phi: float) -> float:  # [phi] with the tangential tension Ft1 = p1 R1
        return 0.5 * math.pi + phi - (l0 / r) * math.cos(phi) - strain_term

    if initial_pressure_pa == 0.0:
        phi = 0.0  # exact root; residual(0) = 0 would sit on the bracket end
    else:
        phi = _brentq(phi_residual, 0.0, 0.5 * math.pi, xtol=1e-15, what="initial-pressure angle phi")
    radius1 = r / math.cos(phi)
    shift = r * math.tan(phi)
    length1 = radius1 * (0.5 * math.pi + phi)
    return InitialState(
        initial_pressure_pa=initial_pressure_pa,
        phi_rad=phi,
        radius_m=radius1,
        centre_shift_m=shift,
        wall_length_m=length1,
        wall_thickness_m=l0 * finger.wall_thickness_m / length1,
        wall_tension_n_per_m=finger.wall_tension_n_per_m(length1),
        quarter_area_m2=0.5 * radius1**2 * (0.5 * math.pi + phi) + 0.5 * shift * r,
    )


def _arc(radius_m: float, semi_width_m: float, depth_m: float) -> tuple[float, float]:
    """Radius ``R2`` and subtended angle ``2 alpha`` of the arc tangent to the plate at N, through M."""
    dx = radius_m - semi_width_m
    r2 = (dx * dx + depth_m * depth_m) / (2.0 * depth_m)
    return r2, math.atan2(dx, r2 - depth_m)


def _deformed_area_m2(radius_m: float, semi_width_m: float, depth_m: float) -> float:
    """[A-deform], with the segment of subtended angle ``2 alpha`` (module docstring)."""
    r2, two_alpha = _arc(radius_m, semi_width_m, depth_m)
    return (
        semi_width_m * depth_m
        + 0.5 * (radius_m - semi_width_m) * depth_m
        + 0.5 * r2 * r2 * (two_alpha - math.sin(two_alpha))
    )


def _max_deflection_m(finger: FluidFinger, initial: InitialState) -> float:
    # At w = R the free arc is a semicircle of diameter H on the chord x = R:
    # A = R H + pi H^2 / 8 = A1 gives the smallest depth the fluid area allows.
    r = finger.radius_m
    a1 = initial.quarter_area_m2
    depth_min = (-r + math.sqrt(r * r + 0.5 * math.pi * a1)) / (0.25 * math.pi)
    return initial.depth_m - depth_min


def max_deflection_m(finger: FluidFinger, initial_pressure_pa: float) -> float:
    """Largest vertical deflection the model admits: contact over the whole width (``w = R``).

    Args:
        finger: geometry and wall material (SI).
        initial_pressure_pa: initial gauge fluid pressure ``p1`` (Pa).

    Returns:
        The deflection ``b`` at which the semi contact width reaches the radius (m).
    """
    return _max_deflection_m(finger, solve_initial_state(finger, initial_pressure_pa))


def _state_at_deflection(
    finger: FluidFinger, initial: InitialState, deflection_m: float, force_balance: ForceBalance
) -> LoadedState:
    r = finger.radius_m
    depth = initial.depth_m - deflection_m
    a1 = initial.quarter_area_m2

    def area_residual(w: float) -> float:
        return _deformed_area_m2(r, w, depth) - a1

    if area_residual(0.0) >= 0.0:
        w = 0.0  # only at b = 0 (to rounding): the undeformed arc already holds the fluid
    elif area_residual(r) <= 0.0:
        w = r  # only at b = b_max (to rounding): contact over the whole width
    else:
        w = _brentq(area_residual, 0.0, r, xtol=1e-17, what=f"contact width at b={deflection_m!r} m")
    area = _deformed_area_m2(r, w, depth)
    if abs(area - a1) > _AREA_RTOL * a1:
        raise FluidFingerSolveError(
            f"fluid area not conserved at b={deflection_m!r} m: relative error {(area - a1) / a1:.3e}"
        )
    r2, two_alpha = _arc(r, w, depth)
    length2 = w + two_alpha * r2
    tension = finger.wall_tension_n_per_m(length2)
    pressure = tension / r2  # tip balance read as Ft cos(theta) = F_N / 2 (Laplace)
    if force_balance is ForceBalance.PAPER:
        total = 2.0 * (tension * math.sin(two_alpha) + pressure * w)  # [balance]: W = W1 + W2
        load = total - 2.0 * initial.initial_pressure_pa * r
    else:
        load = 2.0 * pressure * w
    return LoadedState(
        load_n_per_m=load,
        vertical_deflection_m=deflection_m,
        semi_contact_width_m=w,
        arc_radius_m=r2,
        arc_half_angle_rad=0.5 * two_alpha,
        fluid_pressure_pa=pressure,
        wall_tension_n_per_m=tension,
        wall_length_m=length2,
        wall_thickness_m=finger.quarter_wall_length_m * finger.wall_thickness_m / length2,
        quarter_area_m2=area,
        force_balance=ForceBalance(force_balance),
        initial=initial,
    )


def state_at_deflection(
    finger: FluidFinger,
    *,
    initial_pressure_pa: float,
    vertical_deflection_m: float,
    force_balance: ForceBalance = ForceBalance.PAPER,
) -> LoadedState:
    """Loaded state for a prescribed vertical deflection (the load follows from the balance).

    Args:
        finger: geometry and wall material (SI).
        initial_pressure_pa: initial gauge fluid pressure ``p1`` (Pa).
        vertical_deflection_m: cover displacement ``b`` towards the plate (m), in ``[0, b_max]``.
        force_balance: vertical balance that gives the load (dimensionless choice).

    Returns:
        The loaded state, its ``load_n_per_m`` being the load that holds this deflection.

    Raises:
        ValueError: for a deflection outside ``[0, b_max]`` or a bad pressure.
        FluidFingerSolveError: if the contact-width solve fails.
    """
    initial = solve_initial_state(finger, initial_pressure_pa)
    _check_finite("vertical_deflection_m", vertical_deflection_m)
    b_max = _max_deflection_m(finger, initial)
    if not 0.0 <= vertical_deflection_m <= b_max:
        raise ValueError(f"vertical_deflection_m={vertical_deflection_m!r} is outside the valid range [0, {b_max!r}]")
    return _state_at_deflection(finger, initial, vertical_deflection_m, ForceBalance(force_balance))


def _solve_loaded(
    finger: FluidFinger, initial: InitialState, load_n_per_m: float, force_balance: ForceBalance
) -> LoadedState:
    _check_finite("load_n_per_m", load_n_per_m)
    if load_n_per_m < 0.0:
        raise ValueError(f"load_n_per_m={load_n_per_m!r} is outside the valid range [0, inf)")
    unloaded = _state_at_deflection(finger, initial, 0.0, force_balance)
    if load_n_per_m == 0.0 or load_n_per_m <= unloaded.load_n_per_m:
        # b = 0 is the exact solution at zero load; the unloaded balance is zero only to rounding.
        return dataclasses.replace(unloaded, load_n_per_m=load_n_per_m)
    b_hi = _max_deflection_m(finger, initial) * (1.0 - 1e-9)  # keep w strictly below R
    w_max = _state_at_deflection(finger, initial, b_hi, force_balance).load_n_per_m
    if load_n_per_m > w_max:
        raise ValueError(
            f"load_n_per_m={load_n_per_m!r} is outside the valid range [0, {w_max!r}] for this finger "
            f"at initial_pressure_pa={initial.initial_pressure_pa!r} (contact over the whole width)"
        )

    def balance_residual(b: float) -> float:
        return _state_at_deflection(finger, initial, b, force_balance).load_n_per_m - load_n_per_m

    b = _brentq(balance_residual, 0.0, b_hi, xtol=1e-16, what=f"deflection for load {load_n_per_m!r} N/m")
    state = _state_at_deflection(finger, initial, b, force_balance)
    # The paper's balance is on the total load W1 + W2; its residual is judged against that total
    # (at tiny W2 the applied load is a small difference of the two sides).
    balanced_n_per_m = load_n_per_m
    if force_balance is ForceBalance.PAPER:
        balanced_n_per_m += 2.0 * initial.initial_pressure_pa * finger.radius_m
    if abs(state.load_n_per_m - load_n_per_m) > _BALANCE_RTOL * balanced_n_per_m:
        raise FluidFingerSolveError(
            f"force balance missed at load {load_n_per_m!r} N/m: model load {state.load_n_per_m!r} N/m"
        )
    return state


def solve_loaded_state(
    finger: FluidFinger,
    *,
    initial_pressure_pa: float,
    load_n_per_m: float,
    force_balance: ForceBalance = ForceBalance.PAPER,
) -> LoadedState:
    """Equilibrium under a normal load: search the deflection ``b`` for force balance at constant area.

    Args:
        finger: geometry and wall material (SI).
        initial_pressure_pa: initial gauge fluid pressure ``p1`` (Pa), in ``[0, 2 t E / R)``.
        load_n_per_m: applied normal load ``W2`` per unit finger length (N/m), ``>= 0``.
        force_balance: vertical balance closing the problem (dimensionless choice).

    Returns:
        The loaded state, with ``load_n_per_m`` equal to the request to 1e-9 relative.

    Raises:
        ValueError: for a negative or non-finite load or pressure, or a load above the model's
            capacity (contact over the whole width).
        FluidFingerSolveError: if a root finder fails.
    """
    initial = solve_initial_state(finger, initial_pressure_pa)
    return _solve_loaded(finger, initial, load_n_per_m, ForceBalance(force_balance))


def solve_load_sweep(
    finger: FluidFinger,
    *,
    initial_pressure_pa: float,
    loads_n_per_m: Iterable[float],
    force_balance: ForceBalance = ForceBalance.PAPER,
) -> tuple[LoadedState, ...]:
    """Solve the loaded state for several loads at one initial pressure.

    Args:
        finger: geometry and wall material (SI).
        initial_pressure_pa: initial gauge fluid pressure ``p1`` (Pa).
        loads_n_per_m: applied normal loads per unit finger length (N/m), each ``>= 0``.
        force_balance: vertical balance closing the problem (dimensionless choice).

    Returns:
        One loaded state per load, in the given order.

    Raises:
        ValueError: for a bad load or pressure (see :func:`solve_loaded_state`).
        FluidFingerSolveError: if a root finder fails.
    """
    initial = solve_initial_state(finger, initial_pressure_pa)
    balance = ForceBalance(force_balance)
    return tuple(_solve_loaded(finger, initial, float(load), balance) for load in loads_n_per_m)
