"""The physical ranges of the package's inputs, each bound with its reason, in SI units.

Every range is wide enough for any soft pneumatic gripper one would simulate with this package and
narrow enough that the common unit slips land outside it: a length in mm where metres are meant
(``radial_spacing_m=30`` is a 30 m gripper), a pressure in kPa or Pa where the other is meant, a
modulus in MPa where Pa are meant, a time step in ms where seconds are meant. The dataclasses
check their fields against these ranges with :func:`softgrip_env.checks.check_real` (through
:meth:`PhysicalRange.check`) and then against each other (a wall thinner than half the width, a
ball that fits between the fingers...), with the other field named in the message.

======================  =====================  ==========================================================
quantity                range                  reason
======================  =====================  ==========================================================
finger length           [5 mm, 0.5 m]          from micro-grippers to arm-sized soft fingers
finger width, height    [2 mm, 0.2 m]          a moulded section with room for a chamber; < 0.2 m
finger feature          (0, 0.1 m]             walls, base, ribs, gaps, caps, tunnel: parts of a finger
tip arc radius          (0, 1 m]               beyond 1 m the end face is flat (sagitta < 0.1 mm)
rib count               1..100                 at least one chamber; 100 ribs of 1 mm walls fill 0.5 m
gripper size            (0, 0.5 m]             radial spacing, ball diameter and depth: a hand-sized tool
scene size              (0, 5 m]               mounting height, plates: a table-top scene
ball density            [1, 25000] kg/m^3      aerogel and light foams (~1) to osmium (22590)
silicone density        [100, 5000] kg/m^3     foamed to heavily filled elastomers; g/cm^3 is caught
Yeoh C10                [100 Pa, 100 MPa]      soft gels (~0.2 kPa shear) to hard rubber; MPa is caught
Yeoh C20, C30           [-100 MPa, 100 MPa]    the same scale as C10, either sign
Yeoh D1                 (0, 1e-3] 1/Pa         K0 = 2/D1 above 2 kPa; an Ansys 1/MPa value is caught
Yeoh D2, D3             [0, 1e-3] 1/Pa         the same scale as D1; 0 leaves the term out
Poisson ratio           (-1, 0.5)              the thermodynamic bounds of an isotropic solid
gauge pressure          (0, 1 MPa]             soft actuators burst far below 1 MPa; Pa under kPa caught
FEM sweep pressure      (0, 10 mu0]            the walls would be stretched past breaking (below)
stretch                 (0, 20]                no elastomer stretches beyond ~10 (800 % elongation)
control period          (0, 1 s]               a controller slower than 1 Hz does not grip a ball
physics step            [1 us, 0.1 s]          1 us: 1e6 steps per simulated second; 0.1 s: no contact
======================  =====================  ==========================================================

The FEM sweep's bound depends on the material (:func:`max_sweep_pressure_pa`). The reduced
finger models' own parameters (stiffness, gains, contact softness, the pressure bound of 1 to
100 kPa) are bounded beside them, in :mod:`softgrip_env.mjcf.actuation`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from softgrip_env.checks import check_real


@dataclass(frozen=True)
class PhysicalRange:
    """A valid range of one kind of quantity, in SI units, with the reason for its bounds."""

    lo: float
    hi: float
    unit: str
    reason: str
    lo_open: bool = False
    hi_open: bool = False

    def check(
        self,
        name: str,
        value: Any,
        *,
        lo: float | None = None,
        hi: float | None = None,
        lo_open: bool = True,
        hi_open: bool = True,
        reason: str = "",
    ) -> float:
        """``value`` as a float after :func:`~softgrip_env.checks.check_real` against this range.

        Args:
            name: the field.
            value: what was given.
            lo: a tighter lower bound set by other fields; None (or a looser one): this range's.
            hi: a tighter upper bound set by other fields; None (or a looser one): this range's.
            lo_open: whether the tighter lower bound is excluded.
            hi_open: whether the tighter upper bound is excluded.
            reason: what sets the tighter bounds (the other fields), for the message.
        """
        v = check_real(
            name,
            value,
            self.lo,
            self.hi,
            unit=self.unit,
            lo_open=self.lo_open,
            hi_open=self.hi_open,
            reason=self.reason,
        )
        if lo is None and hi is None:
            return v
        lo_v, lo_x = (self.lo, self.lo_open) if lo is None or lo < self.lo else (lo, lo_open)
        hi_v, hi_x = (self.hi, self.hi_open) if hi is None or hi > self.hi else (hi, hi_open)
        return check_real(
            name, value, lo_v, hi_v, unit=self.unit, lo_open=lo_x, hi_open=hi_x, reason=reason, unit_hint=False
        )


FINGER_LENGTH_M = PhysicalRange(0.005, 0.5, "m", "from micro-grippers to arm-sized soft fingers")
FINGER_SECTION_M = PhysicalRange(0.002, 0.2, "m", "a moulded finger section with room for a chamber")
FINGER_FEATURE_M = PhysicalRange(0.0, 0.1, "m", "a wall, rib, gap, cap or tunnel of a finger", lo_open=True)
TIP_ARC_RADIUS_M = PhysicalRange(0.0, 1.0, "m", "beyond 1 m the end face is flat", lo_open=True)
N_RIBS = (1, 100)
"""Rib count: at least one chamber; 100 ribs of 1 mm walls already fill a 0.5 m finger."""
GRIPPER_SIZE_M = PhysicalRange(0.0, 0.5, "m", "a hand-sized gripper and its object", lo_open=True)
SCENE_SIZE_M = PhysicalRange(0.0, 5.0, "m", "a table-top scene", lo_open=True)
BALL_DENSITY_KG_M3 = PhysicalRange(1.0, 25e3, "kg/m^3", "light foams and aerogels to osmium")
SILICONE_DENSITY_KG_M3 = PhysicalRange(100.0, 5e3, "kg/m^3", "foamed to heavily filled elastomers")
YEOH_C10_PA = PhysicalRange(100.0, 100e6, "Pa", "C10 = mu0/2, soft gels to hard rubber")
YEOH_CN0_PA = PhysicalRange(-100e6, 100e6, "Pa", "the same scale as C10, either sign")
YEOH_D1_PER_PA = PhysicalRange(0.0, 1e-3, "1/Pa", "K0 = 2/D1 above 2 kPa", lo_open=True)
YEOH_DN_PER_PA = PhysicalRange(0.0, 1e-3, "1/Pa", "the same scale as D1; 0 leaves the term out")
POISSON_RATIO = PhysicalRange(-1.0, 0.5, "", "the bounds of an isotropic solid", lo_open=True, hi_open=True)
GAUGE_PRESSURE_PA = PhysicalRange(0.0, 1e6, "Pa", "soft pneumatic actuators burst far below 1 MPa", lo_open=True)
STRETCH = PhysicalRange(0.0, 20.0, "", "no elastomer stretches beyond about 10", lo_open=True)
CTRL_DT_S = PhysicalRange(0.0, 1.0, "s", "a controller slower than 1 Hz does not grip", lo_open=True)
SIM_DT_S = PhysicalRange(1e-6, 0.1, "s", "1e6 steps per simulated second at most; contacts need < 0.1 s")

BREAK_STRETCH = 10.0
"""Stretch beyond which every silicone elastomer has broken (Ecoflex 00-10: 800 % elongation)."""


def max_sweep_pressure_pa(initial_shear_modulus_pa: float) -> float:
    """Largest chamber pressure an FEM sweep of a material with this ``mu0`` (Pa) may ask for (Pa).

    The membrane stress of a chamber wall is at least the pressure (every chamber is wider than
    twice its wall), and a neo-Hookean wall reaches the nominal stress ``mu0 (lam - lam^-2)`` at a
    stretch ``lam``: above ``BREAK_STRETCH * mu0`` the walls would be stretched past the break of
    any silicone, so such a pressure is a unit slip, not a load case. It is also capped at the
    gauge-pressure range, 1 MPa.
    """
    return min(GAUGE_PRESSURE_PA.hi, BREAK_STRETCH * float(initial_shear_modulus_pa))
