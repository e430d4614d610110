"""What the finger models share: collision bits, silicone density, ribbed-mesh slices, surface
samples, the collision-geom attributes and the pressure actuator.

The models themselves live in :mod:`softgrip_env.mjcf.finger_models` (one module each, listed in
its registry). All of them need ``integrator="discrete"`` (flex elasticity requires it, and it
folds hinge springs into the implicit metric so that hinged links are stable at large steps).
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import TYPE_CHECKING

import mujoco
import numpy as np
import trimesh

from softgrip_env.geometry.finger import FingerGeometry, ribbed_mesh
from softgrip_env.materials import KE_575_U_DENSITY_KG_M3
from softgrip_env.mjcf import names

if TYPE_CHECKING:  # annotations only: ActuationParams checks model names against the registry
    from softgrip_env.mjcf.actuation import ActuationParams

FINGER_CONTYPE = 2
"""Collision bit of finger geoms: they touch objects and plates, never each other or the mount."""
FINGER_CONAFFINITY = 0

SILICONE_DENSITY_KG_M3 = KE_575_U_DENSITY_KG_M3
"""Density of the fingers' KE-575-U silicone (kg/m^3), :data:`softgrip_env.materials.KE_575_U_DENSITY_KG_M3`."""


def max_n_links(finger: FingerGeometry) -> int:
    """Most segments (chain links, rod edges) ``finger`` allows: the last one must reach past the start
    of the arched end, so that its collision box, which ends where the arch meets the inner face, has a
    length."""
    arch_m = finger.length_m - float(finger.tip_end_s_m(0.0))
    return math.ceil(finger.length_m / arch_m) - 1


def uniform_slice_bounds_m(finger: FingerGeometry, n_slices: int) -> tuple[float, ...]:
    """Arc lengths (m) that cut ``finger`` into ``n_slices`` equal slices: ``j L / n``, j = 0..n."""
    ell = finger.length_m / n_slices
    return tuple(j * ell for j in range(n_slices + 1))


@lru_cache(maxsize=16)
def surface_samples(finger: FingerGeometry, bounds_m: tuple[float, ...]) -> tuple[np.ndarray, ...]:
    """Area-uniform sample points on the finger's outer and chamber surfaces, per slice (m).

    The slices lie between consecutive arc lengths ``bounds_m`` (m, from 0 to the finger's length;
    :func:`uniform_slice_bounds_m` for equal ones). ``SURFACE_SAMPLES_PER_FINGER`` points in all,
    spread over the slices in proportion to their surface area, with a fixed seed: the fast models'
    analogue of the FEM's surface nodes for the deformation measures.
    """
    meshes = [ribbed_mesh(finger, s_range_m=(a, b)) for a, b in zip(bounds_m[:-1], bounds_m[1:], strict=True)]
    areas = np.array([m.area for m in meshes])
    counts = np.maximum(1, np.round(SURFACE_SAMPLES_PER_FINGER * areas / areas.sum()).astype(int))
    return tuple(
        np.asarray(trimesh.sample.sample_surface(m, int(c), seed=j)[0])
        for j, (m, c) in enumerate(zip(meshes, counts, strict=True))
    )


SURFACE_SAMPLES_PER_FINGER = 600
"""Surface points per finger for the deformation measures (more changes the averages by < 1 %)."""


def link_slices(finger: FingerGeometry, n_links: int) -> tuple:
    """Ribbed-mesh slices of ``n_links`` equal links and their mass properties, in the finger frame
    (:func:`segment_slices` of :func:`uniform_slice_bounds_m`)."""
    return segment_slices(finger, uniform_slice_bounds_m(finger, n_links))


@lru_cache(maxsize=16)
def segment_slices(finger: FingerGeometry, bounds_m: tuple[float, ...]) -> tuple:
    """Ribbed-mesh slices between consecutive arc lengths ``bounds_m`` (m), each as (vertices,
    faces, mass, centre of mass, inertia about it) in the finger frame, SI (cached)."""
    out = []
    for a, b in zip(bounds_m[:-1], bounds_m[1:], strict=True):
        mesh = ribbed_mesh(finger, s_range_m=(a, b))
        mesh.density = SILICONE_DENSITY_KG_M3
        out.append(
            (
                mesh.vertices.copy(),
                mesh.faces.copy(),
                float(mesh.mass),
                mesh.center_mass.copy(),
                mesh.moment_inertia.copy(),
            )
        )
    return tuple(out)


def collision_geom_attrs(params: ActuationParams) -> dict:
    """Attributes every finger collision geom shares: collision bits, contact parameters (condim 4,
    torsional and rolling friction), priority over the object's, hidden group, massless."""
    return dict(
        contype=FINGER_CONTYPE,
        conaffinity=FINGER_CONAFFINITY,
        condim=4,
        friction=[params.friction, 0.005, 0.0001],
        solref=list(params.solref),
        solimp=list(params.solimp),
        priority=1,
        group=3,
        density=0,
        rgba=[0.9, 0.5, 0.2, 0.3],
    )


def add_section_box(
    body: mujoco.MjsBody, finger: FingerGeometry, params: ActuationParams, *, name: str, length_m: float, x_m: float
) -> None:
    """A collision box over the finger's cross-section on ``body``, ``length_m`` long from the body's
    frame towards the tip, its inner face at ``x_m - H/2`` of the body frame (the finger's inner face
    when ``x_m`` is the frame's depth below it). Boxes keep finger-object collisions analytic."""
    body.add_geom(
        name=name,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[finger.height_m / 2, finger.width_m / 2, length_m / 2],
        pos=[x_m - finger.height_m / 2, 0, -length_m / 2],
        **collision_geom_attrs(params),
    )


def add_slice_visual(body: mujoco.MjsBody, *, name: str, mesh_name: str, origin_m: np.ndarray) -> None:
    """The visual geom of a ribbed slice mesh (finger-frame vertices) on ``body``, whose frame sits at
    ``origin_m`` of the finger frame: no collisions, no mass."""
    body.add_geom(
        name=name,
        type=mujoco.mjtGeom.mjGEOM_MESH,
        meshname=mesh_name,
        pos=-origin_m,
        contype=0,
        conaffinity=0,
        group=1,
        density=0,
        material="silicone",
    )


def add_tip_cap_and_drive(
    spec: mujoco.MjSpec,
    cap_body: mujoco.MjsBody,
    i: int,
    finger: FingerGeometry,
    params: ActuationParams,
    *,
    box_name: str,
    box_length_m: float,
    box_x_m: float,
    visual_name: str,
    mesh_name: str,
    origin_m: np.ndarray,
) -> None:
    """The rigid tip cap of a soft-bodied finger (the rod's and the flex's) and the finger's drive.

    On ``cap_body``: a collision box that spans the finger's section like the chain's last link (so the
    tip block, not only the soft body, meets the object), ``box_length_m`` long, its inner face at
    ``box_x_m - H/2`` and its base at the cap frame; and the cap's visual mesh ``mesh_name``, placed at
    ``-origin_m``. Then finger ``i``'s bend tendon on its hinge 0 (the cap's bend: its length is the tip
    angle) and its pressure actuator on that tendon.
    """
    add_section_box(cap_body, finger, params, name=box_name, length_m=box_length_m, x_m=box_x_m)
    add_slice_visual(cap_body, name=visual_name, mesh_name=mesh_name, origin_m=origin_m)
    tendon = spec.add_tendon(name=names.bend_tendon(i))
    tendon.wrap_joint(names.hinge(i, 0), 1.0)
    add_pressure_actuator(spec, i, params)


def add_pressure_actuator(spec: mujoco.MjSpec, i: int, params: ActuationParams) -> None:
    """One ``general`` actuator on finger ``i``'s bend tendon: ctrl = chamber pressure (Pa).

    Both models' bend tendons have length in radians (the chain's summed hinge angles, the rod's
    tip-cap hinge angle), so the moment coefficients are the affine gain as they stand.
    """
    act = spec.add_actuator(name=names.pressure_actuator(i), target=names.bend_tendon(i))
    act.trntype = mujoco.mjtTrn.mjTRN_TENDON
    act.dyntype = mujoco.mjtDyn.mjDYN_FILTER
    act.dynprm = [params.pressure_time_constant_s] + [0.0] * 9
    act.gaintype = mujoco.mjtGain.mjGAIN_AFFINE
    act.gainprm = [params.moment_per_pressure_m3, params.moment_gain_per_rad_m3, 0.0] + [0.0] * 7
    act.biastype = mujoco.mjtBias.mjBIAS_NONE
    act.ctrllimited = 1
    act.ctrlrange = [0.0, params.max_pressure_pa]
    act.ctrlspec = int(mujoco.mjtCtrlInput.mjINPUT_PRESSURE)
