"""The ``chain`` finger model (the default): rigid links on hinge joints.

``n_links`` rigid links on hinge joints whose axes lie on the strain-limiting side, at
``neutral_axis_depth_m`` below the inner face. Each hinge's stiffness, ``EI`` over the length of
finger it stands for, makes the chain a discretised Euler-Bernoulli beam; the damping is set from
the first bending mode. Where the hinges sit is the parameters' ``hinge_layout``
(:data:`HINGE_LAYOUTS`):

* ``"chamber_midpoint"`` (the default): the bending is spread over the chambered span, from the
  end of the solid proximal cap to the start of the solid distal cap (2 to 56 mm of the default
  finger), where the pressure acts and the ribbed section bends. Hinge ``j`` sits at the middle of
  the ``j``-th of ``n`` equal parts of that span (the midpoint rule for the beam's bending
  integrals), with stiffness ``EI`` over the part's length. The finger from the root to the first
  hinge is a piece fixed to the mount, and the last link carries the solid distal cap. Under a
  uniform moment (the pressure's) the tip angle and the sideways deflection over the span are the
  beam's; under the finger's own eccentric weight, a moment growing linearly towards the root, the
  span deflects by ``sum_k (k - 1/2)^2 = 71.5`` part lengths cubed (six links) against the beam's
  ``n^3 / 3 = 72``.
* ``"segment_start"``: ``n`` equal links over the whole length, hinge ``j`` at the start of link
  ``j``, ``s = j L / n``, with stiffness ``EI`` over the link's length. The tip angle is the
  beam's, but the lever arms to the tip are half a link too long: a uniform moment deflects the tip
  by ``sum_k k = 21`` link lengths squared against the beam's ``18``, the weight by
  ``sum_k k^2 = 91`` against ``72`` (26 % more droop than a beam of the same EI), and the solid
  distal cap bends like the ribs. The chain fits before ``chain_v5.json`` (and the v0 tasks, which
  keep them) use it.

A fixed tendon sums the hinge angles (its length is the total bend angle), and one ``general``
actuator on it (``input="pressure"``, ``dyntype="filter"``, ``gaintype="affine"``) applies the
same moment ``(g0 + g1 * theta) * p`` at every hinge, as a chamber pressure does along the finger. Each link
carries its slice of the ribbed mesh as its visual and collides as a box over the finger's
cross-section; the last box ends where the arched end meets the inner face, so the arc's bulge
carries no contact.

The bending stiffness lives in the compiled model (hinge stiffness and damping), so a fit or a task
can change it without a rebuild (:meth:`ChainFinger.scale_bending_stiffness`).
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
    add_pressure_actuator,
    add_section_box,
    add_slice_visual,
    max_n_links,
    segment_slices,
    uniform_slice_bounds_m,
)

if TYPE_CHECKING:  # annotations only: ActuationParams checks model names against the registry
    from softgrip_env.mjcf.actuation import ActuationParams

DEFAULT_N_LINKS = 6
"""Links in the chain finger. Six reproduce the FEM's free tip curve within the calibration
tolerance; each extra link costs about 8 % of the step time (scripts/bench_sim.py)."""


HINGE_LAYOUTS = ("chamber_midpoint", "segment_start")
"""Where the chain's hinges sit in their segments (module docstring), the default first."""

LEGACY_HINGE_LAYOUT = "segment_start"
"""The layout of chain fits made before the layout was a parameter (a chain file without it)."""


def check_n_links(n_links: object, finger: FingerGeometry) -> None:
    """Raise ``ValueError`` unless ``n_links`` is an integer in ``1..max_n_links(finger)`` (with either
    layout the last hinge lies before the arched end meets the inner face: with
    ``"chamber_midpoint"`` it lies inside the chambered span, which ends before the arch)."""
    hi = max_n_links(finger)
    if not (isinstance(n_links, int) and not isinstance(n_links, bool) and 1 <= n_links <= hi):
        raise ValueError(f"n_links={n_links!r} is invalid: valid range is integers 1..{hi}")


def chain_slice_bounds_m(finger: FingerGeometry, n_links: int, hinge_layout: str) -> tuple[float, ...]:
    """Arc lengths (m) between which the chain's rigid pieces lie, root to tip.

    ``"segment_start"``: the ``n_links + 1`` bounds of ``n_links`` equal links, one slice per link.
    ``"chamber_midpoint"``: ``0``, the hinges (module docstring) and ``L``: ``n_links + 1`` slices,
    the first fixed to the mount, then one per link.

    Raises:
        ValueError: an unknown ``hinge_layout``.
    """
    if hinge_layout not in HINGE_LAYOUTS:
        raise ValueError(f"hinge_layout={hinge_layout!r} is invalid: valid values are {list(HINGE_LAYOUTS)}")
    if hinge_layout == "segment_start":
        return uniform_slice_bounds_m(finger, n_links)
    start, span = _bending_span_m(finger, hinge_layout)
    ell = span / n_links
    return (0.0,) + tuple(start + (j + 0.5) * ell for j in range(n_links)) + (finger.length_m,)


def _bending_span_m(finger: FingerGeometry, hinge_layout: str) -> tuple[float, float]:
    """Where the chain's bending is spread: (start, length) in arc length (m)."""
    if hinge_layout == "chamber_midpoint":
        return finger.proximal_cap_m, finger.distal_cap_start_m - finger.proximal_cap_m
    return 0.0, finger.length_m


def hinge_spacing_m(finger: FingerGeometry, n_links: int, hinge_layout: str) -> float:
    """The length of finger each hinge stands for (m): its stiffness is ``EI`` over it."""
    return _bending_span_m(finger, hinge_layout)[1] / n_links


def _first_mode_damping(stiffness_n_m_rad: float, n_links: int, mass_kg: float, length_m: float, ratio: float) -> float:
    """Hinge damping (N m s/rad) giving ``ratio`` of critical damping in the first bending mode.

    With all hinges bent equally (total angle Theta), the potential energy is
    ``k Theta^2 / (2 N)`` and a constant-curvature finger's kinetic energy is about
    ``(m L^2 / 20) Theta_dot^2 / 2``; hinge damping ``c`` dissipates like ``c / N`` on Theta.
    """
    k_eff = stiffness_n_m_rad / n_links
    inertia_eff = mass_kg * length_m**2 / 20.0
    return 2.0 * ratio * n_links * math.sqrt(k_eff * inertia_eff)


def _layout(params: ActuationParams) -> str:
    """The chain's hinge layout (``ActuationParams`` resolves None to the default for the chain)."""
    if params.hinge_layout is None:
        raise ValueError(f"hinge_layout=None is invalid for a chain finger: valid values are {list(HINGE_LAYOUTS)}")
    return params.hinge_layout


def _inertial(
    body: mujoco.MjsBody, mass_kg: float, com_m: np.ndarray, inertia: np.ndarray, origin_m: np.ndarray
) -> None:
    """Give ``body`` (frame at ``origin_m`` of the finger frame) a slice's mass properties."""
    body.explicitinertial = True
    body.mass = mass_kg
    body.ipos = com_m - origin_m
    body.fullinertia = [inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2]]


def add_chain_finger(
    spec: mujoco.MjSpec,
    finger_body: mujoco.MjsBody,
    i: int,
    gripper: GripperGeometry,
    params: ActuationParams,
    *,
    n_links: int = DEFAULT_N_LINKS,
) -> None:
    """Add finger ``i`` as a hinge chain under ``finger_body`` (whose frame is the finger frame).

    Its hinges sit where ``params.hinge_layout`` puts them (module docstring); with
    ``"chamber_midpoint"`` the finger up to the first hinge is a body fixed to ``finger_body``.
    """
    g = gripper.finger
    layout = _layout(params)
    check_n_links(n_links, g)
    ell = hinge_spacing_m(g, n_links, layout)
    a = params.neutral_axis_depth_m
    bounds = chain_slice_bounds_m(g, n_links, layout)
    slices = segment_slices(g, bounds)
    mass = sum(s[2] for s in slices)
    k = params.bending_stiffness_n_m2 / ell
    c = _first_mode_damping(k, n_links, mass, g.length_m, params.damping_ratio)
    first_link = len(slices) - n_links  # 1 where a root piece is fixed to the mount
    add_link_meshes(spec, g, bounds)
    if first_link:
        origin = np.array([-a, 0.0, 0.0])
        root = finger_body.add_body(name=names.chain_root_body(i), pos=origin)
        _verts, _faces, m_r, com, inertia = slices[0]
        _inertial(root, m_r, com, inertia, origin)
        add_slice_visual(root, name=names.chain_root_visual(i), mesh_name=names.link_mesh(0), origin_m=origin)
        add_section_box(root, g, params, name=names.chain_root_geom(i), length_m=bounds[1], x_m=a)
    parent = finger_body
    tendon = spec.add_tendon(name=names.bend_tendon(i))
    for j in range(n_links):
        piece = first_link + j
        s0, s1 = bounds[piece], bounds[piece + 1]
        # link frame: on the hinge axis at (x, z) = (-a, -s0) of the finger frame
        origin = np.array([-a, 0.0, -s0])
        rel = origin if j == 0 else np.array([0.0, 0.0, -(s0 - bounds[piece - 1])])
        body = parent.add_body(name=names.link_body(i, j), pos=rel)
        _verts, _faces, m_j, com, inertia = slices[piece]
        _inertial(body, m_j, com, inertia, origin)
        body.add_joint(
            name=names.hinge(i, j),
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=[0, -1, 0],
            stiffness=[k, 0, 0],
            damping=c,
            armature=1e-7,
        )
        tendon.wrap_joint(names.hinge(i, j), 1.0)
        # The last box ends where the arched end meets the inner face, so the inner face, which is
        # what touches the object, is exact; the arc's bulge at mid-height (2.7 mm for the default
        # finger) carries no contact.
        s_end = s1 - s0 if j < n_links - 1 else float(g.tip_end_s_m(0.0)) - s0
        add_slice_visual(body, name=names.link_visual(i, j), mesh_name=names.link_mesh(piece), origin_m=origin)
        add_section_box(body, g, params, name=names.link_geom(i, j), length_m=s_end, x_m=a)
        if j == n_links - 1:
            body.add_site(
                name=names.tip_site(i),
                pos=g.tip_point_m - origin,
                size=[0.0015, 0, 0],
                rgba=[0.1, 0.8, 0.1, 1],
            )
        parent = body
    add_pressure_actuator(spec, i, params)


def add_link_meshes(spec: mujoco.MjSpec, finger: FingerGeometry, bounds_m: tuple[float, ...]) -> None:
    """Add the ribbed slice meshes (finger-frame vertices) between ``bounds_m``, shared by the chain
    fingers: once per spec (the first finger adds them)."""
    if spec.mesh(names.link_mesh(0)) is not None:
        return
    for j, (verts, faces, *_rest) in enumerate(segment_slices(finger, bounds_m)):
        spec.add_mesh(name=names.link_mesh(j), uservert=verts.ravel().tolist(), userface=faces.ravel().tolist())


def hinge_joint_ids(model: mujoco.MjModel, i: int) -> np.ndarray:
    """Ids of finger ``i``'s hinge joints in a compiled chain model, root first."""
    ids: list[int] = []
    while (j := mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, names.hinge(i, len(ids)))) >= 0:
        ids.append(j)
    if not ids:
        raise ValueError(f"the model has no hinge joints of finger {i}: it is not a chain finger model")
    return np.array(ids, dtype=int)


class ChainFinger(FingerModel):
    """Hinged rigid links (module docstring)."""

    name = "chain"
    summary = "hinged rigid links (default)"
    default_timestep_s = 0.010
    """The discrete integrator treats the hinge springs implicitly; scripts/bench_sim.py checks that
    the free tip curve and the grasp do not change between this and smaller steps. It divides the
    Gymnasium tasks' 20 ms control period."""
    solver_tolerance = 1e-8
    default_fitted_file = "chain_v5.json"
    stiffness_in_compiled_model = True
    fits_self_weight = True
    """Its links carry their slices' masses at their centroids, outboard of the hinges, so it droops
    under the same eccentric weight as the FEM finger."""

    def n_segments(self, n_links: int | None, finger: FingerGeometry) -> int:
        n = DEFAULT_N_LINKS if n_links is None else n_links
        check_n_links(n, finger)
        return n

    def slice_bounds_m(self, finger: FingerGeometry, n_segments: int, params: ActuationParams) -> tuple[float, ...]:
        return chain_slice_bounds_m(finger, n_segments, _layout(params))

    def add_finger(
        self,
        spec: mujoco.MjSpec,
        finger_body: mujoco.MjsBody,
        i: int,
        gripper: GripperGeometry,
        params: ActuationParams,
        n_segments: int,
    ) -> None:
        add_chain_finger(spec, finger_body, i, gripper, params, n_links=n_segments)

    def tip_body(self, spec: mujoco.MjSpec, i: int) -> mujoco.MjsBody | None:
        j = 0
        while spec.body(names.link_body(i, j + 1)) is not None:
            j += 1
        return spec.body(names.link_body(i, j))

    def surface_segments(
        self,
        model: mujoco.MjModel,
        i: int,
        finger: FingerGeometry,
        n_segments: int,
        samples: Sequence[np.ndarray],
        rest_position: RestPosition,
    ) -> list[Segment]:
        bid = lambda n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n)  # noqa: E731
        bodies = [bid(names.link_body(i, j)) for j in range(n_segments)]
        if len(samples) == n_segments + 1:  # chamber_midpoint: the first slice is fixed to the mount
            bodies.insert(0, bid(names.chain_root_body(i)))
        return [Segment("body", b, -1, points - rest_position(b, i)) for b, points in zip(bodies, samples, strict=True)]

    def scale_bending_stiffness(self, model: mujoco.MjModel, i: int, factor: float) -> None:
        # hinge stiffness is EI / link length and the damping follows sqrt(stiffness)
        # (_first_mode_damping), so both scale from the model's values
        joints = hinge_joint_ids(model, i)
        model.jnt_stiffness[joints] *= factor
        model.dof_damping[model.jnt_dofadr[joints]] *= math.sqrt(factor)


MODEL = ChainFinger()
