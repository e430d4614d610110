"""The ``rod`` finger model: a 1D flex elastic rod with a rigid tip cap.

A 1D ``flexcomp`` elastic rod (MuJoCo 4's discrete elastic rod) along the neutral axis, clamped at
the root, with stiff edge equality constraints. Its section is a circle of radius
``neutral_axis_depth_m`` (so its contact surface is the finger's inner face), and its Young's
modulus is set so that ``E pi a^4 / 4`` equals ``bending_stiffness_n_m2``. Its last edge belongs to
a rigid tip cap hinged on the second-to-last vertex, which carries the tip's ribbed mesh, a
collision box like the chain's last link, and the tip site, so these follow the tip's rotation. The
pressure acts as a couple on the cap's hinge through a fixed tendon on that hinge (gain 1: its
length is the tip's bend angle, rad).

The rod's bending stiffness is compiled into packed per-edge flex data: a new stiffness needs a new
build (``stiffness_in_compiled_model = False``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from softgrip_env.geometry.finger import FingerGeometry
from softgrip_env.geometry.gripper import GripperGeometry
from softgrip_env.mjcf import names
from softgrip_env.mjcf.finger_models.base import FingerModel, RestPosition, Segment
from softgrip_env.mjcf.fingers import (
    FINGER_CONAFFINITY,
    FINGER_CONTYPE,
    SILICONE_DENSITY_KG_M3,
    add_tip_cap_and_drive,
    link_slices,
    max_n_links,
)

if TYPE_CHECKING:  # annotations only: ActuationParams checks model names against the registry
    from softgrip_env.mjcf.actuation import ActuationParams

DEFAULT_N_ROD_EDGES = 6
"""Edges in the rod finger (the last one is the rigid tip cap); each extra edge costs about
15 % of the step time (scripts/bench_sim.py)."""


def _local(name: str, i: int) -> str:
    """``name`` (from :mod:`~softgrip_env.mjcf.names`) without finger ``i``'s prefix: its name in the
    throwaway rod spec, which gets the prefix back when it is attached."""
    prefix = names.finger_prefix(i)
    if not name.startswith(prefix):
        raise ValueError(f"element name {name!r} does not start with finger {i}'s prefix {prefix!r}")
    return name[len(prefix) :]


def _rod_child_spec(
    i: int,
    points_m: np.ndarray,
    mass_kg: float,
    young_pa: float,
    damping_s: float,
    section_attrs: str,
    flex_attrs: str,
    params: ActuationParams,
) -> mujoco.MjSpec:
    """A throwaway spec holding one clamped flexcomp rod (MjSpec has no flexcomp element of its own)."""
    pts = " ".join(f"{x:.9g} {y:.9g} {z:.9g}" for x, y, z in points_m)
    elements = " ".join(f"{k} {k + 1}" for k in range(len(points_m) - 1))
    fr = params.friction
    solref = " ".join(f"{v:.9g}" for v in params.solref)
    solimp = " ".join(f"{v:.9g}" for v in params.solimp)
    base, flex = _local(names.rod_base_body(i), i), _local(names.rod_flex(i), i)
    xml = f"""<mujoco><worldbody><body name="{base}">
  <flexcomp name="{flex}" type="direct" dim="1" mass="{mass_kg:.9g}" point="{pts}" element="{elements}" {flex_attrs}
            rgba="0.93 0.93 0.88 1">
    <elasticity young="{young_pa:.9g}" poisson="0.45" damping="{damping_s:.9g}" {section_attrs}/>
    <edge equality="true" solref="0.001 1"/>
    <contact selfcollide="none" contype="{FINGER_CONTYPE}" conaffinity="{FINGER_CONAFFINITY}" condim="4"
             friction="{fr:.9g} 0.005 0.0001" solref="{solref}" solimp="{solimp}" priority="1"/>
    <pin id="0 1"/>
  </flexcomp>
</body></worldbody></mujoco>"""
    return mujoco.MjSpec.from_string(xml)


def add_rod_finger(
    spec: mujoco.MjSpec,
    finger_body: mujoco.MjsBody,
    i: int,
    gripper: GripperGeometry,
    params: ActuationParams,
    *,
    n_edges: int = DEFAULT_N_ROD_EDGES,
) -> None:
    """Add finger ``i`` as a 1D flex rod whose last edge is a rigid tip cap, under ``finger_body``.

    The rod runs along the neutral axis (``x = -neutral_axis_depth_m``) from one clamped edge
    inside the mount (``s = -edge``) to the tip (``s = L``), with a circular section of radius
    ``neutral_axis_depth_m``: its contact surface is then the finger's inner face. Its last
    edge belongs to a rigid cap body hinged on the second-to-last vertex, so the cap turns with
    that edge; it carries the tip's ribbed mesh and the tip site, which therefore follow the
    tip's rotation. The pressure moment acts on the cap's hinge: a follower couple on the last
    edge, which the rod carries to the clamp as a uniform bending moment. The bend tendon's
    length is the cap's hinge angle (rad), the tip's bend angle.
    """
    g = gripper.finger
    a = params.neutral_axis_depth_m
    if not 0.0 < a < g.height_m / 2:
        raise ValueError(f"neutral_axis_depth_m={a} is invalid for the rod model: valid range is (0, {g.height_m / 2})")
    if not (isinstance(n_edges, int) and not isinstance(n_edges, bool) and 2 <= n_edges <= max_n_links(g)):
        raise ValueError(f"n_edges={n_edges!r} is invalid: valid range is integers 2..{max_n_links(g)}")
    edge = g.length_m / n_edges
    prefix = names.finger_prefix(i)
    slices = link_slices(g, n_edges)
    cap_verts, cap_faces, cap_mass, cap_com, cap_inertia = slices[-1]
    rod_mass = sum(s[2] for s in slices[:-1])
    # points at s = -edge (clamped inside the mount), 0, edge, ..., L
    s_points = edge * np.arange(-1, n_edges + 1)
    points = np.stack([np.full_like(s_points, -a), np.zeros_like(s_points), -s_points], axis=1)
    n_points = len(points)
    second_moment_m4 = math.pi * a**4 / 4.0
    young = params.bending_stiffness_n_m2 / second_moment_m4
    omega1 = math.sqrt(20.0 * params.bending_stiffness_n_m2 / ((rod_mass + cap_mass) * g.length_m**3))
    damping_s = 2.0 * params.damping_ratio / omega1  # stiffness-proportional damping of mode 1
    # flexcomp gives every point mass/n_points; the free vertex bodies 2..n_points-2 carry the rod's mass
    flex_mass = rod_mass / (n_points - 3) * n_points
    child = _rod_child_spec(i, points, flex_mass, young, damping_s, 'section="circle"', f'radius="{a:.9g}"', params)
    # In the throwaway spec, move the last vertex from its point body onto a rigid cap hinged
    # on the previous vertex, then drop the point body (names get the finger prefix on attach).
    origin = points[-2]
    cap_name = _local(names.rod_cap_body(i), i)
    cap = child.body(_local(names.rod_vertex_body(i, n_points - 2), i)).add_body(name=cap_name)
    cap.explicitinertial = True
    cap.mass = cap_mass
    cap.ipos = cap_com - origin
    cap.fullinertia = [
        cap_inertia[0, 0],
        cap_inertia[1, 1],
        cap_inertia[2, 2],
        cap_inertia[0, 1],
        cap_inertia[0, 2],
        cap_inertia[1, 2],
    ]
    cap.add_joint(name=_local(names.hinge(i, 0), i), type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, -1, 0], armature=1e-7)
    flex = child.flexes[0]
    vertbody = list(flex.vertbody)
    vertbody[-1] = cap_name
    flex.vertbody = vertbody
    vert = np.array(flex.vert, dtype=float).reshape(-1, 3)
    vert[-1] = points[-1] - origin
    flex.vert = vert.ravel().tolist()
    child.delete(child.body(_local(names.rod_vertex_body(i, n_points - 1), i)))
    tip = _local(names.tip_site(i), i)
    cap.add_site(name=tip, pos=g.tip_point_m - origin, size=[0.0015, 0, 0], rgba=[0.1, 0.8, 0.1, 1])
    # flexcomp leaves its vertex slide joints and its edge equality unnamed; name them so every
    # element has a name
    for eq in child.equalities:
        eq.name = _local(names.rod_edge_equality(i), i)
    for k in range(2, n_points - 1):
        for joint, axis in zip(child.body(_local(names.rod_vertex_body(i, k), i)).joints, "xyz", strict=True):
            joint.name = _local(names.rod_vertex_joint(i, k, axis), i)
    frame = finger_body.add_frame()
    frame.attach_body(child.body(_local(names.rod_base_body(i), i)), prefix, "")
    # attach_body carries only the rod's subtree: recreate the per-edge twist bodies at world level
    twist_prefix = f"{_local(names.rod_flex(i), i)}_twist"  # flexcomp names them <flex>_twist...
    for b in child.worldbody.bodies:
        if b.name.startswith(twist_prefix):
            # Each twist joint turns one edge's material frame about the rod axis. flexcomp gives
            # it the thin rod's polar inertia; the finger's own section (W x H) is what twists,
            # so use rho * J_polar * edge, which also keeps the effective-metric solve well
            # conditioned. ipos of 1e-12 m rather than 0: MjSpec.to_xml drops an explicit
            # <inertial> whose pos is zero, and the generated XML must keep these bodies.
            polar = SILICONE_DENSITY_KG_M3 * edge * g.width_m * g.height_m * (g.width_m**2 + g.height_m**2) / 12
            nb = spec.worldbody.add_body(
                name=prefix + b.name,
                mass=b.mass,
                inertia=[polar, polar, polar],
                ipos=[0.0, 0.0, 1e-12],
                explicitinertial=True,
            )
            for j in b.joints:
                nb.add_joint(name=prefix + j.name, type=j.type, axis=j.axis)
    if spec.mesh(names.ROD_CAP_MESH) is None:
        spec.add_mesh(name=names.ROD_CAP_MESH, uservert=cap_verts.ravel().tolist(), userface=cap_faces.ravel().tolist())
    # the cap's collision box spans the finger's section like the chain's last link, so the tip
    # block, not only the thin rod, meets the object
    s_len = float(g.tip_end_s_m(0.0)) - (g.length_m - edge)
    add_tip_cap_and_drive(
        spec, spec.body(names.rod_cap_body(i)), i, g, params, box_name=names.link_geom(i, n_edges - 1),
        box_length_m=s_len, box_x_m=a, visual_name=names.rod_cap_visual(i), mesh_name=names.ROD_CAP_MESH,
        origin_m=origin,
    )  # fmt: skip


class RodFinger(FingerModel):
    """1D flex rod with a rigid tip cap (module docstring)."""

    name = "rod"
    summary = "1D flex elastic rod"
    default_timestep_s = 0.010
    """It ran at 8 ms before; at 10 ms its free tip curve, grasp force and penetration agree with
    8 ms to 1 um, 0.001 N and 0.01 mm, and step loads of 0 to 60 kPa in every scene stay stable.
    It divides the Gymnasium tasks' 20 ms control period."""
    solver_tolerance = 1e-5
    """Under ``discrete`` the rod's M + K solve for the smooth acceleration also converges on it;
    with the FEM-calibrated rod (a thin, stiff rod: radius 1.6 mm) it can run out of iterations at
    residuals near 1e-6 under violent commands (random pressure and mount steps) and report
    mjWARN_INERTIA; at 1e-5 it does not."""
    default_fitted_file = "rod_v4.json"
    stiffness_in_compiled_model = False
    # fits_self_weight stays False: the rod's point masses sit on its axis, so only its tip cap's
    # weight is eccentric and it droops about half as much as the FEM finger whatever its
    # stiffness; fitting the droop would only soften it against the contact forces.

    def n_segments(self, n_links: int | None, finger: FingerGeometry) -> int:
        if n_links is not None:
            raise ValueError(
                f"n_links={n_links!r} is invalid for finger_model={self.name!r}: valid value is None (n_links sets "
                f"the chain's links; the rod has {DEFAULT_N_ROD_EDGES} edges)"
            )
        return DEFAULT_N_ROD_EDGES

    def add_finger(
        self,
        spec: mujoco.MjSpec,
        finger_body: mujoco.MjsBody,
        i: int,
        gripper: GripperGeometry,
        params: ActuationParams,
        n_segments: int,
    ) -> None:
        add_rod_finger(spec, finger_body, i, gripper, params, n_edges=n_segments)

    def tip_body(self, spec: mujoco.MjSpec, i: int) -> mujoco.MjsBody | None:
        return spec.body(names.rod_cap_body(i))

    def surface_segments(
        self,
        model: mujoco.MjModel,
        i: int,
        finger: FingerGeometry,
        n_segments: int,
        samples: Sequence[np.ndarray],
        rest_position: RestPosition,
    ) -> list[Segment]:
        # rod points: 0 and 1 pinned to the base body (s = -edge, 0), 2..n point bodies, n+1 on the cap
        bid = lambda n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n)  # noqa: E731
        base, cap = bid(names.rod_base_body(i)), bid(names.rod_cap_body(i))
        depth = -float(rest_position(cap, i)[0])
        n = n_segments
        segments = []
        for k in range(n - 1):  # edge k spans s in [k, k+1] * edge, from point k+1 to k+2
            a = base if k == 0 else bid(names.rod_vertex_body(i, k + 1))
            b = bid(names.rod_vertex_body(i, k + 2))
            a_rest = np.array([-depth, 0.0, -k * finger.length_m / n])
            off = a_rest if k == 0 else np.zeros(3)
            segments.append(Segment("edge", a, b, samples[k] - a_rest, off))
        segments.append(Segment("body", cap, -1, samples[-1] - rest_position(cap, i)))
        return segments


MODEL = RodFinger()
