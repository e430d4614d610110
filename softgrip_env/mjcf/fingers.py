"""The two reduced finger models, added to an ``MjSpec`` behind one interface.

``chain`` (default)
    ``n_links`` rigid links on hinge joints whose axes lie on the strain-limiting side, at
    ``neutral_axis_depth_m`` below the inner face. Hinge stiffness ``EI / link_length`` makes
    the chain a discretised Euler-Bernoulli beam; the damping is set from the first bending
    mode. A fixed tendon sums the hinge angles (its length is the total bend angle), and one
    ``general`` actuator on it (``input="pressure"``, ``dyntype="filter"``, ``gaintype="affine"``)
    applies the same moment ``(g0 + g1 * theta) * p`` at every hinge, as a chamber pressure does
    along the finger. Each link carries its slice of the ribbed mesh as its visual and collides
    as a box over the finger's cross-section; the last box ends where the arched end meets the
    inner face, so the arc's bulge carries no contact.

``rod``
    A 1D ``flexcomp`` elastic rod (MuJoCo 4's discrete elastic rod) along the neutral axis,
    clamped at the root, with stiff edge equality constraints. Its section is a circle of radius
    ``neutral_axis_depth_m`` (so its contact surface is the finger's inner face), and its
    Young's modulus is set so that ``E pi a^4 / 4`` equals ``bending_stiffness_n_m2``. Its last
    edge belongs to a rigid tip cap hinged on the second-to-last vertex, which carries the tip's
    ribbed mesh, a collision box like the chain's last link, and the tip site, so these follow
    the tip's rotation. The pressure acts as a couple on the cap's hinge through a fixed tendon
    on that hinge (gain 1: its length is the tip's bend angle, rad).

Both models need ``integrator="discrete"`` (flex elasticity requires it, and it folds the hinge
springs into the implicit metric so the chain is stable at large steps).
"""

from __future__ import annotations

import math
from functools import lru_cache

import mujoco
import numpy as np

from softgrip_env.geometry.finger import FingerGeometry, ribbed_mesh
from softgrip_env.geometry.gripper import GripperGeometry
from softgrip_env.materials import KE_575_U_DENSITY_KG_M3
from softgrip_env.mjcf import names
from softgrip_env.mjcf.actuation import ActuationParams

FINGER_CONTYPE = 2
"""Collision bit of finger geoms: they touch objects and plates, never each other or the mount."""
FINGER_CONAFFINITY = 0

DEFAULT_N_LINKS = 6
"""Links in the chain finger. Six reproduce the FEM's free tip curve within the calibration
tolerance; each extra link costs about 8 % of the step time (scripts/bench_sim.py)."""

DEFAULT_N_ROD_EDGES = 6
"""Edges in the rod finger (the last one is the rigid tip cap); each extra edge costs about
15 % of the step time (scripts/bench_sim.py)."""

SILICONE_DENSITY_KG_M3 = KE_575_U_DENSITY_KG_M3
"""Density of the fingers' KE-575-U silicone (kg/m^3), :data:`softgrip_env.materials.KE_575_U_DENSITY_KG_M3`."""


def max_n_links(finger: FingerGeometry) -> int:
    """Most chain links ``finger`` allows: the last link must reach past the start of the arched end,
    so that its collision box, which ends where the arch meets the inner face, has a length."""
    arch_m = finger.length_m - float(finger.tip_end_s_m(0.0))
    return math.ceil(finger.length_m / arch_m) - 1


def check_n_links(n_links: object, finger: FingerGeometry) -> None:
    """Raise ``ValueError`` unless ``n_links`` is an integer in ``1..max_n_links(finger)``."""
    hi = max_n_links(finger)
    if not (isinstance(n_links, int) and not isinstance(n_links, bool) and 1 <= n_links <= hi):
        raise ValueError(f"n_links={n_links!r} is invalid: valid range is integers 1..{hi}")


@lru_cache(maxsize=16)
def surface_samples(finger: FingerGeometry, n_links: int) -> tuple[np.ndarray, ...]:
    """Area-uniform sample points on the finger's outer and chamber surfaces, per slice (m).

    ``SURFACE_SAMPLES_PER_FINGER`` points in all, spread over the slices in proportion to their
    surface area, with a fixed seed: the fast models' analogue of the FEM's surface nodes for
    the deformation measures.
    """
    import trimesh

    ell = finger.length_m / n_links
    meshes = [ribbed_mesh(finger, s_range_m=(j * ell, (j + 1) * ell)) for j in range(n_links)]
    areas = np.array([m.area for m in meshes])
    counts = np.maximum(1, np.round(SURFACE_SAMPLES_PER_FINGER * areas / areas.sum()).astype(int))
    return tuple(
        np.asarray(trimesh.sample.sample_surface(m, int(c), seed=j)[0])
        for j, (m, c) in enumerate(zip(meshes, counts, strict=True))
    )


SURFACE_SAMPLES_PER_FINGER = 600
"""Surface points per finger for the deformation measures (more changes the averages by < 1 %)."""


@lru_cache(maxsize=16)
def _link_slices(finger: FingerGeometry, n_links: int) -> tuple:
    """Ribbed-mesh slices of the links, their mass properties, in the finger frame (cached)."""
    out = []
    ell = finger.length_m / n_links
    for j in range(n_links):
        mesh = ribbed_mesh(finger, s_range_m=(j * ell, (j + 1) * ell))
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


def _collision_geom_attrs(params: ActuationParams) -> dict:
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


def _first_mode_damping(stiffness_n_m_rad: float, n_links: int, mass_kg: float, length_m: float, ratio: float) -> float:
    """Hinge damping (N m s/rad) giving ``ratio`` of critical damping in the first bending mode.

    With all hinges bent equally (total angle Theta), the potential energy is
    ``k Theta^2 / (2 N)`` and a constant-curvature finger's kinetic energy is about
    ``(m L^2 / 20) Theta_dot^2 / 2``; hinge damping ``c`` dissipates like ``c / N`` on Theta.
    """
    k_eff = stiffness_n_m_rad / n_links
    inertia_eff = mass_kg * length_m**2 / 20.0
    return 2.0 * ratio * n_links * math.sqrt(k_eff * inertia_eff)


def add_chain_finger(
    spec: mujoco.MjSpec,
    finger_body: mujoco.MjsBody,
    i: int,
    gripper: GripperGeometry,
    params: ActuationParams,
    *,
    n_links: int = DEFAULT_N_LINKS,
) -> None:
    """Add finger ``i`` as a hinge chain under ``finger_body`` (whose frame is the finger frame)."""
    g = gripper.finger
    check_n_links(n_links, g)
    ell = g.length_m / n_links
    a = params.neutral_axis_depth_m
    slices = _link_slices(g, n_links)
    mass = sum(s[2] for s in slices)
    k = params.bending_stiffness_n_m2 / ell
    c = _first_mode_damping(k, n_links, mass, g.length_m, params.damping_ratio)
    parent = finger_body
    tendon = spec.add_tendon(name=names.bend_tendon(i))
    for j in range(n_links):
        s0 = j * ell
        # link frame: on the hinge axis at (x, z) = (-a, -s0) of the finger frame
        origin = np.array([-a, 0.0, -s0])
        rel = origin if j == 0 else np.array([0.0, 0.0, -ell])
        body = parent.add_body(name=names.link_body(i, j), pos=rel)
        _verts, _faces, m_j, com, inertia = slices[j]
        body.explicitinertial = True
        body.mass = m_j
        body.ipos = com - origin
        body.fullinertia = [
            inertia[0, 0],
            inertia[1, 1],
            inertia[2, 2],
            inertia[0, 1],
            inertia[0, 2],
            inertia[1, 2],
        ]
        body.add_joint(
            name=names.hinge(i, j),
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=[0, -1, 0],
            stiffness=[k, 0, 0],
            damping=c,
            armature=1e-7,
        )
        tendon.wrap_joint(names.hinge(i, j), 1.0)
        body.add_geom(
            name=names.link_visual(i, j),
            type=mujoco.mjtGeom.mjGEOM_MESH,
            meshname=names.link_mesh(j),
            pos=-origin,
            contype=0,
            conaffinity=0,
            group=1,
            density=0,
            material="silicone",
        )
        geom_kw = dict(
            name=names.link_geom(i, j),
            **_collision_geom_attrs(params),
        )
        # box over the link's cross-section, x from the inner face (0) to the rib tops (-H). The
        # last box ends where the arched end meets the inner face, so the inner face, which is
        # what touches the object, is exact; the arc's bulge at mid-height (2.7 mm for the
        # default finger) carries no contact. Boxes keep finger-object collisions analytic.
        s_end = ell if j < n_links - 1 else float(g.tip_end_s_m(0.0)) - s0
        body.add_geom(
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[g.height_m / 2, g.width_m / 2, s_end / 2],
            pos=[a - g.height_m / 2, 0, -s_end / 2],
            **geom_kw,
        )
        if j == n_links - 1:
            body.add_site(
                name=names.tip_site(i),
                pos=g.tip_point_m - origin,
                size=[0.0015, 0, 0],
                rgba=[0.1, 0.8, 0.1, 1],
            )
        parent = body
    _add_pressure_actuator(spec, i, params)


def add_link_meshes(spec: mujoco.MjSpec, finger: FingerGeometry, n_links: int = DEFAULT_N_LINKS) -> None:
    """Add the ribbed slice meshes (finger-frame vertices) shared by the chain fingers."""
    for j, (verts, faces, *_rest) in enumerate(_link_slices(finger, n_links)):
        spec.add_mesh(name=names.link_mesh(j), uservert=verts.ravel().tolist(), userface=faces.ravel().tolist())


def _add_pressure_actuator(spec: mujoco.MjSpec, i: int, params: ActuationParams) -> None:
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
    slices = _link_slices(g, n_edges)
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
    spec.body(names.rod_cap_body(i)).add_geom(
        name=names.link_geom(i, n_edges - 1),
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[g.height_m / 2, g.width_m / 2, s_len / 2],
        pos=[a - g.height_m / 2, 0, -s_len / 2],
        **_collision_geom_attrs(params),
    )
    spec.body(names.rod_cap_body(i)).add_geom(
        name=names.rod_cap_visual(i),
        type=mujoco.mjtGeom.mjGEOM_MESH,
        meshname=names.ROD_CAP_MESH,
        pos=-origin,
        contype=0,
        conaffinity=0,
        group=1,
        density=0,
        material="silicone",
    )
    tendon = spec.add_tendon(name=names.bend_tendon(i))
    tendon.wrap_joint(names.hinge(i, 0), 1.0)
    _add_pressure_actuator(spec, i, params)
