"""Graspable objects of the Grasp task: their description, the distribution they are drawn from, and
how one is written into a compiled model in place.

An object is one primitive geom (sphere, upright cylinder or box) on the object body
(``names.BALL`` / ``names.BALL_GEOM``, kept so that :class:`~softgrip_env.mjcf.queries.GripperQueries`
finds it), with uniform density. :func:`apply_object` edits the compiled model's fields (geom type
and size, bounding radius and box, body mass and inertia, friction) and the caller then runs
``mujoco.mj_setConst`` so the derived constants (inverse weights, subtree masses) follow.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

SHAPES = ("sphere", "cylinder", "box")
"""Object shapes: a sphere, a cylinder standing on one end, a box standing on one face."""

_GEOM_TYPES = {
    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
    "box": mujoco.mjtGeom.mjGEOM_BOX,
}

SPHERE_GEOM_TYPE, CYLINDER_GEOM_TYPE, BOX_GEOM_TYPE = (int(t) for t in _GEOM_TYPES.values())
"""The object shapes' MuJoCo geom type codes as Python ints: comparing an int with MuJoCo's enum members costs about a
microsecond each (a per-step cost in the tasks); with ints, tens of nanoseconds."""


@dataclass(frozen=True, kw_only=True)
class ObjectSpec:
    """One object and where it stands. Lengths in metres, angles in radians.

    Attributes:
        shape: ``"sphere"``, ``"cylinder"`` (axis vertical) or ``"box"`` (faces upright).
        size_m: full extents (x, y, z) in the object's frame (m): a sphere's are
            (d, d, d), an upright cylinder's (d, d, h), a box's its three sides.
        density_kg_m3: uniform density (kg/m^3).
        friction: Coulomb friction coefficient between the fingers and the object, and between
            the object and the base plate (dimensionless).
        offset_m: horizontal offset of the object's centre from the gripper axis (x, y) (m).
        depth_offset_m: how much lower than the paper's base plate (its top face
            ``ball_center_depth_m`` + 25 mm, the 50 mm ball's radius, below the mounting face) the
            plate the object stands on is (m; positive is lower).
        yaw_rad: rotation of the object about the vertical axis (rad).
    """

    shape: str
    size_m: tuple[float, float, float]
    density_kg_m3: float
    friction: float
    offset_m: tuple[float, float] = (0.0, 0.0)
    depth_offset_m: float = 0.0
    yaw_rad: float = 0.0

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise ValueError(f"shape={self.shape!r} is invalid: valid values are {SHAPES}")
        size = tuple(float(s) for s in self.size_m)
        if len(size) != 3 or not all(math.isfinite(s) and 0.0 < s <= 0.2 for s in size):
            raise ValueError(f"size_m={self.size_m!r} is invalid: three extents in (0, 0.2] m")
        if self.shape == "sphere" and not size[0] == size[1] == size[2]:
            raise ValueError(f"size_m={self.size_m!r} is invalid for a sphere: all three extents equal its diameter")
        if self.shape == "cylinder" and size[0] != size[1]:
            raise ValueError(f"size_m={self.size_m!r} is invalid for a cylinder: x and y extents equal its diameter")
        object.__setattr__(self, "size_m", size)
        offset = tuple(float(v) for v in self.offset_m)
        if len(offset) != 2 or not all(math.isfinite(v) for v in offset):
            raise ValueError(f"offset_m={self.offset_m!r} is invalid: two finite horizontal offsets (x, y) in m")
        object.__setattr__(self, "offset_m", offset)
        for label, value, unit in (("depth_offset_m", self.depth_offset_m, "m"), ("yaw_rad", self.yaw_rad, "rad")):
            if not math.isfinite(float(value)):
                raise ValueError(f"{label}={value!r} is invalid: valid range is finite numbers ({unit})")
            object.__setattr__(self, label, float(value))
        for label, value, lo, hi in (
            ("density_kg_m3", self.density_kg_m3, 1.0, 25000.0),
            ("friction", self.friction, 0.01, 5.0),
        ):
            if not (math.isfinite(value) and lo <= value <= hi):
                raise ValueError(f"{label}={value!r} is invalid: valid range is [{lo}, {hi}]")

    @property
    def half_extents_m(self) -> np.ndarray:
        """Half extents (x, y, z) in the object frame (m)."""
        return np.asarray(self.size_m) / 2.0

    @property
    def volume_m3(self) -> float:
        """Volume (m^3)."""
        a, b, c = self.size_m
        if self.shape == "sphere":
            return math.pi / 6.0 * a**3
        if self.shape == "cylinder":
            return math.pi / 4.0 * a * a * c
        return a * b * c

    @property
    def mass_kg(self) -> float:
        """Mass (kg)."""
        return self.density_kg_m3 * self.volume_m3

    @property
    def principal_inertia_kg_m2(self) -> np.ndarray:
        """Principal moments of inertia about the centre, along the object axes (kg m^2)."""
        m = self.mass_kg
        a, b, c = self.size_m
        if self.shape == "sphere":
            return np.full(3, 0.1 * m * a * a)  # 2/5 m r^2
        if self.shape == "cylinder":
            r2 = a * a / 4.0
            side = m * (3.0 * r2 + c * c) / 12.0
            return np.array([side, side, 0.5 * m * r2])
        return m / 12.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])

    @property
    def geom_size_m(self) -> np.ndarray:
        """MuJoCo ``geom_size`` (m): sphere (r, 0, 0), cylinder (r, h/2, 0), box half extents."""
        h = self.half_extents_m
        if self.shape == "sphere":
            return np.array([h[0], 0.0, 0.0])
        if self.shape == "cylinder":
            return np.array([h[0], h[2], 0.0])
        return h

    @property
    def bounding_radius_m(self) -> float:
        """Radius of the sphere around the centre that contains the object (m)."""
        h = self.half_extents_m
        return float(h[0]) if self.shape == "sphere" else float(np.linalg.norm(h))

    @property
    def max_horizontal_radius_m(self) -> float:
        """Largest distance of the footprint from the object's centre (m): r, or half the box diagonal."""
        h = self.half_extents_m
        return float(h[0]) if self.shape != "box" else float(math.hypot(h[0], h[1]))


_RANGE_FIELDS = (
    "sphere_diameter_m",
    "cylinder_diameter_m",
    "cylinder_height_m",
    "box_side_m",
    "box_height_m",
    "density_kg_m3",
    "friction",
    "depth_offset_m",
)


@dataclass(frozen=True, kw_only=True)
class ObjectDistribution:
    """The reset distribution of the Grasp task's object. Lengths in m, density in kg/m^3.

    Each range ``(lo, hi)`` is sampled uniformly and independently; the shape is drawn first with
    equal probability from ``shapes``. The box's horizontal sides stay at or below 42 mm so that
    its footprint (half diagonal <= 29.7 mm) fits the 60 mm circle of the largest sphere.

    Attributes:
        shapes: shapes to draw from (each equally likely).
        sphere_diameter_m: sphere diameter range (m).
        cylinder_diameter_m: cylinder diameter range (m).
        cylinder_height_m: cylinder height range (m).
        box_side_m: range of each of the box's two horizontal sides (m).
        box_height_m: box height range (m).
        density_kg_m3: density range (kg/m^3): light foams, balsa, cork and light woods, within
            what the FEM-calibrated grip carries (see ``GraspEnv``).
        friction: finger-object friction coefficient range (dimensionless).
        max_offset_m: the centre is placed uniformly in a disc of this radius around the axis (m).
        depth_offset_m: range of how much lower than the paper's base plate the object stands (m).
    """

    shapes: tuple[str, ...] = SHAPES
    sphere_diameter_m: tuple[float, float] = (0.030, 0.060)
    cylinder_diameter_m: tuple[float, float] = (0.030, 0.060)
    cylinder_height_m: tuple[float, float] = (0.030, 0.060)
    box_side_m: tuple[float, float] = (0.030, 0.042)
    box_height_m: tuple[float, float] = (0.030, 0.060)
    density_kg_m3: tuple[float, float] = (50.0, 300.0)
    friction: tuple[float, float] = (0.5, 1.0)
    max_offset_m: float = 0.002
    depth_offset_m: tuple[float, float] = (0.0, 0.003)

    def __post_init__(self) -> None:
        shapes = tuple(self.shapes)
        if not shapes or any(s not in SHAPES for s in shapes) or len(set(shapes)) != len(shapes):
            raise ValueError(f"shapes={self.shapes!r} is invalid: a non-empty subset of {SHAPES} without repeats")
        object.__setattr__(self, "shapes", shapes)
        for name in _RANGE_FIELDS:
            lo, hi = getattr(self, name)
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                raise ValueError(f"{name}={getattr(self, name)!r} is invalid: expected (lo, hi) with lo <= hi")
        if not (math.isfinite(self.max_offset_m) and self.max_offset_m >= 0.0):
            raise ValueError(f"max_offset_m={self.max_offset_m!r} is invalid: valid range is [0, inf) m")

    @property
    def max_horizontal_radius_m(self) -> float:
        """Largest footprint radius any drawn object can have, offset included (m)."""
        r = []
        if "sphere" in self.shapes:
            r.append(self.sphere_diameter_m[1] / 2)
        if "cylinder" in self.shapes:
            r.append(self.cylinder_diameter_m[1] / 2)
        if "box" in self.shapes:
            r.append(math.hypot(self.box_side_m[1], self.box_side_m[1]) / 2)
        return max(r) + self.max_offset_m

    def sample(self, rng: np.random.Generator) -> ObjectSpec:
        """Draw one object and its placement from ``rng`` (a fixed number of draws per call)."""
        u = rng.random(10)  # a fixed draw count: the stream does not depend on the shape drawn
        shape = self.shapes[min(int(u[0] * len(self.shapes)), len(self.shapes) - 1)]

        def lerp(rng_range: tuple[float, float], x: float) -> float:
            return rng_range[0] + (rng_range[1] - rng_range[0]) * x

        if shape == "sphere":
            d = lerp(self.sphere_diameter_m, u[1])
            size = (d, d, d)
        elif shape == "cylinder":
            d = lerp(self.cylinder_diameter_m, u[1])
            size = (d, d, lerp(self.cylinder_height_m, u[2]))
        else:
            size = (lerp(self.box_side_m, u[1]), lerp(self.box_side_m, u[2]), lerp(self.box_height_m, u[3]))
        radius = self.max_offset_m * math.sqrt(u[6])
        angle = 2.0 * math.pi * u[7]
        return ObjectSpec(
            shape=shape,
            size_m=size,
            density_kg_m3=lerp(self.density_kg_m3, u[4]),
            friction=lerp(self.friction, u[5]),
            offset_m=(radius * math.cos(angle), radius * math.sin(angle)),
            depth_offset_m=lerp(self.depth_offset_m, u[8]),
            yaw_rad=2.0 * math.pi * u[9],
        )


def apply_object(model: mujoco.MjModel, geom_id: int, body_id: int, obj: ObjectSpec) -> None:
    """Write ``obj``'s shape, size, mass, inertia and friction into ``model`` in place.

    The geom stays centred on its body with the body's axes; the caller must run
    ``mujoco.mj_setConst`` afterwards. Friction goes on the object geom (for its contact with the
    plate) and is also the finger-object friction: the finger geoms win contact parameter
    priority, so the caller sets theirs too.
    """
    model.geom_type[geom_id] = _GEOM_TYPES[obj.shape]
    model.geom_size[geom_id] = obj.geom_size_m
    model.geom_rbound[geom_id] = obj.bounding_radius_m
    model.geom_aabb[geom_id] = np.concatenate([np.zeros(3), obj.half_extents_m])
    model.geom_friction[geom_id, 0] = obj.friction
    model.body_mass[body_id] = obj.mass_kg
    model.body_inertia[body_id] = obj.principal_inertia_kg_m2
    model.body_ipos[body_id] = 0.0
    model.body_iquat[body_id] = (1.0, 0.0, 0.0, 0.0)


def lowest_point_below_centre_m(
    geom_type: int, geom_size: Sequence[float] | np.ndarray, xmat: Sequence[float] | np.ndarray
) -> float:
    """How far the lowest point of a posed sphere, cylinder or box lies below its centre (m).

    Args:
        geom_type: MuJoCo geom type (sphere, cylinder or box).
        geom_size: MuJoCo ``geom_size`` (m).
        xmat: the geom's world orientation, 9 values row-major (dimensionless).
    """
    kind = int(geom_type)
    if kind == SPHERE_GEOM_TYPE:
        return float(geom_size[0])
    zx, zy, zz = xmat[6], xmat[7], xmat[8]  # world z in the geom frame: third row of the rotation
    if kind == CYLINDER_GEOM_TYPE:
        return float(geom_size[0] * math.sqrt(max(0.0, 1.0 - zz * zz)) + geom_size[1] * abs(zz))
    if kind == BOX_GEOM_TYPE:
        return float(geom_size[0] * abs(zx) + geom_size[1] * abs(zy) + geom_size[2] * abs(zz))
    raise ValueError(f"geom type {geom_type} is not a sphere, cylinder or box")
