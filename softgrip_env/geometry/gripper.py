"""The three-finger gripper layout around the ball: mounting plate, finger placement, ball, base plate.

World frame: ``z`` up, the gripper axis is the ``z`` axis, and the lower face of the mounting
plate (where the finger roots are bonded) is at ``z = mount_height_m``. Finger ``i`` sits at
azimuth ``finger_azimuths_rad[i]``; its finger frame (see :mod:`softgrip_env.geometry.finger`)
has its origin on the mounting face at radius ``radial_spacing_m`` and its ``x`` axis pointing
at the gripper axis, so the strain-limiting (inner) face lies ``radial_spacing_m`` from the
axis, as the paper's radial spacing RS is defined (ball centre to the nearest finger face).

The paper does not give the ball's height relative to the fingertips; ``ball_center_depth_m``
(mounting face to ball centre) is identified with the FEM so that the stated contact onsets
are reproduced (``calibration/README.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from softgrip_env import ranges
from softgrip_env.checks import check_int, fmt, range_text
from softgrip_env.geometry.finger import FingerGeometry

STEEL_DENSITY_KG_M3 = 7850.0
"""Structural steel, as in the paper's ball (Ansys library value)."""


@dataclass(frozen=True, kw_only=True)
class GripperGeometry:
    """Layout of the gripper and the ball. Lengths in metres, densities in kg/m^3.

    Attributes:
        finger: geometry shared by the three fingers.
        n_fingers: number of fingers, evenly spaced in azimuth (dimensionless count).
        radial_spacing_m: gripper axis to each finger's inner (strain-limiting) face (m).
        ball_diameter_m: diameter of the ball (m).
        ball_density_kg_m3: density of the ball (kg/m^3).
        ball_center_depth_m: vertical distance from the mounting face down to the ball centre
            when the ball rests on the base plate (m). The default, 46 mm, is identified with
            the FEM so that the paper's contact onsets and deformation are reproduced
            (calibration/README.md); the fingertips then reach 16 mm below the ball's equator.
        mount_height_m: height of the mounting face above the world origin (m).
        mount_thickness_m: thickness of the mounting plate (m).
        base_plate_thickness_m: thickness of the base plate under the ball (m).
        base_plate_half_size_m: half the side of the square base plate (m).
    """

    finger: FingerGeometry = field(default_factory=FingerGeometry)
    n_fingers: int = 3
    radial_spacing_m: float = 0.030
    ball_diameter_m: float = 0.050
    ball_density_kg_m3: float = STEEL_DENSITY_KG_M3
    ball_center_depth_m: float = 0.046
    mount_height_m: float = 0.20
    mount_thickness_m: float = 0.006
    base_plate_thickness_m: float = 0.010
    base_plate_half_size_m: float = 0.10

    def __post_init__(self) -> None:
        # Each field against its physical range (softgrip_env.ranges), stored as a plain float/int,
        # then against the fields it depends on.
        if not isinstance(self.finger, FingerGeometry):
            raise ValueError(f"finger={self.finger!r} is invalid: it must be a FingerGeometry")

        def put(name: str, value: float | int) -> None:
            object.__setattr__(self, name, value)

        put("n_fingers", check_int("n_fingers", self.n_fingers, 2, 8))
        for name in ("radial_spacing_m", "ball_diameter_m", "ball_center_depth_m"):
            put(name, ranges.GRIPPER_SIZE_M.check(name, getattr(self, name)))
        put("ball_density_kg_m3", ranges.BALL_DENSITY_KG_M3.check("ball_density_kg_m3", self.ball_density_kg_m3))
        for name in ("mount_height_m", "mount_thickness_m", "base_plate_thickness_m", "base_plate_half_size_m"):
            put(name, ranges.SCENE_SIZE_M.check(name, getattr(self, name)))
        r_ball = self.ball_radius_m
        # Neighbouring fingers overlap when their inner-face corners, at half-width w/2 and
        # radius RS, subtend more than the angular pitch.
        min_rs = self.finger.width_m / 2 / math.tan(math.pi / self.n_fingers)
        if not self.radial_spacing_m > min_rs:
            raise ValueError(
                f"radial_spacing_m={self.radial_spacing_m!r} makes neighbouring fingers overlap: valid range is "
                f"{range_text(min_rs, ranges.GRIPPER_SIZE_M.hi, lo_open=True, unit='m')} for "
                f"n_fingers={self.n_fingers} and width_m={self.finger.width_m!r}"
            )
        if not self.radial_spacing_m > r_ball:
            raise ValueError(
                f"radial_spacing_m={self.radial_spacing_m!r} is at or below the ball radius: valid range is "
                f"{range_text(r_ball, ranges.GRIPPER_SIZE_M.hi, lo_open=True, unit='m')} for "
                f"ball_diameter_m={self.ball_diameter_m!r}, or a ball_diameter_m below "
                f"{fmt(2 * self.radial_spacing_m)} m"
            )
        if not self.base_plate_half_size_m > r_ball:
            raise ValueError(
                f"base_plate_half_size_m={self.base_plate_half_size_m!r} is smaller than the ball radius: "
                f"valid range is {range_text(r_ball, ranges.SCENE_SIZE_M.hi, lo_open=True, unit='m')} for "
                f"ball_diameter_m={self.ball_diameter_m!r}"
            )
        deepest = self.mount_height_m - r_ball - self.base_plate_thickness_m
        if not deepest > r_ball:
            h, t, d, top = (
                self.mount_height_m,
                self.base_plate_thickness_m,
                self.ball_diameter_m,
                ranges.SCENE_SIZE_M.hi,
            )
            options = [
                f"{name} {range_text(lo, hi, lo_open=True, hi_open=name != 'mount_height_m', unit='m')}"
                for name, lo, hi in (
                    ("mount_height_m", d + t, top),
                    ("base_plate_thickness_m", 0.0, h - d),
                    ("ball_diameter_m", 0.0, h - t),
                )
                if lo < hi
            ]
            raise ValueError(
                f"mount_height_m={h!r} leaves no room under the mounting plate for the ball (ball_diameter_m="
                f"{d!r}) on the base plate (base_plate_thickness_m={t!r}): valid ranges with the other fields "
                "kept: " + (", or ".join(options) or "none; make the ball and the base plate smaller")
            )
        if not r_ball < self.ball_center_depth_m < deepest:
            where = "into the mounting plate" if self.ball_center_depth_m <= r_ball else "below the world floor"
            raise ValueError(
                f"ball_center_depth_m={self.ball_center_depth_m!r} puts the ball {where}: valid range is "
                f"{range_text(r_ball, deepest, lo_open=True, hi_open=True, unit='m')} for "
                f"ball_diameter_m={self.ball_diameter_m!r}, mount_height_m={self.mount_height_m!r} and "
                f"base_plate_thickness_m={self.base_plate_thickness_m!r}"
            )

    # ------------------------------------------------------------------ derived
    @property
    def ball_radius_m(self) -> float:
        """Ball radius (m)."""
        return self.ball_diameter_m / 2

    @property
    def ball_mass_kg(self) -> float:
        """Mass of the solid ball (kg): 0.514 kg for the paper's 50 mm steel ball."""
        return self.ball_density_kg_m3 * 4.0 / 3.0 * math.pi * self.ball_radius_m**3

    @property
    def clearance_ratio(self) -> float:
        """The paper's clearance ratio CR = 1 - DO / (2 RS) (dimensionless)."""
        return 1.0 - self.ball_diameter_m / (2.0 * self.radial_spacing_m)

    @property
    def finger_azimuths_rad(self) -> np.ndarray:
        """Azimuth of each finger about the gripper axis (rad), finger 0 on +x."""
        return 2.0 * math.pi * np.arange(self.n_fingers) / self.n_fingers

    @property
    def ball_center_m(self) -> np.ndarray:
        """Ball centre in the world frame when resting on the base plate (m)."""
        return np.array([0.0, 0.0, self.mount_height_m - self.ball_center_depth_m])

    @property
    def base_plate_top_m(self) -> float:
        """Height of the base plate's upper face (m)."""
        return self.mount_height_m - self.ball_center_depth_m - self.ball_radius_m

    def finger_root_m(self, i: int) -> np.ndarray:
        """World position of finger ``i``'s frame origin (root of the inner face) (m)."""
        a = self.finger_azimuths_rad[i]
        return np.array([self.radial_spacing_m * math.cos(a), self.radial_spacing_m * math.sin(a), self.mount_height_m])

    def finger_rotation(self, i: int) -> np.ndarray:
        """Rotation matrix from finger ``i``'s frame to the world frame (columns = finger axes)."""
        a = self.finger_azimuths_rad[i]
        x = np.array([-math.cos(a), -math.sin(a), 0.0])  # towards the axis
        z = np.array([0.0, 0.0, 1.0])
        y = np.cross(z, x)
        return np.stack([x, y, z], axis=1)

    def finger_quat(self, i: int) -> np.ndarray:
        """Unit quaternion (w, x, y, z) of :meth:`finger_rotation` (a yaw of azimuth + pi)."""
        yaw = self.finger_azimuths_rad[i] + math.pi
        return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])

    def ball_offset_in_finger_frame_m(self) -> np.ndarray:
        """Ball centre in any finger's frame (m): ``(radial_spacing_m, 0, -ball_center_depth_m)``.

        The FEM places its rigid sphere here; the three fingers see the same offset.
        """
        return np.array([self.radial_spacing_m, 0.0, -self.ball_center_depth_m])
