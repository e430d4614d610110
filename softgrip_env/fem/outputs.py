"""Per-step quantities of the finger (full-model values from the half model) and VTU export.

Definitions (all in the finger frame, SI):

* tip displacement: displacement of the node at the tip material point
  ``(s, y, h) = (L, 0, H/2)``, the point the MuJoCo site ``finger<i>_tip`` follows.
* total deformation: ``|u|`` at a node. The average and maximum run over *all* nodes of the
  quadratic mesh (corner, mid-edge, mid-face and centre nodes), as a node average in Ansys does.
  The half model stands for the full finger by mirror symmetry: nodes off the symmetry plane
  count twice, nodes on it once.
* surface deformation: the same average over the nodes of the outer skin only (outer faces and
  the clamped root face, not the chamber faces): the like-for-like comparison for the MuJoCo
  model, whose deformation measure is built from surface points.
* von Mises stress, three measures:

  - ``vm_avg``: the volume average over the integration points, ``sum vm_q dV0_q / sum dV0_q``
    (reference volume; the rubber is nearly incompressible): what "average stress in the
    finger" means physically, independent of how nodes are spaced.
  - ``vm_max``: the Ansys-style maximum of the *node-averaged* field: the Cauchy stress tensor at
    the 27 Gauss points of each element is extrapolated to the element's nodes with the
    triquadratic interpolant through the Gauss points, the tensors from all elements sharing a
    node are averaged, and the von Mises value is taken of that average (Ansys's "averaged"
    nodal results work the same way). On sharp re-entrant corners it grows with refinement.
  - ``vm_p99``: the 99th percentile of the integration-point von Mises stress by volume (1 % of
    the silicone is more stressed): a peak measure that does not hinge on one corner node.
  - ``vm_node_mean``: the mean of the nodal field over all nodes (mirror-weighted), the former
    "average"; kept because an Ansys node average is what a user comparing with such results
    has; it weights the thin walls' many nodes heavily (about a third above ``vm_avg``).
* rib gap: the open gaps between neighbouring ribs narrow as the chambers balloon. For node pairs
  facing each other across a gap, the signed distance along the local finger axis (set by the
  gap's bottom nodes) is tracked; its minimum ``min_rib_gap`` turns negative when neighbouring
  ribs would interpenetrate. Self-contact of the ribs is not modelled (nor in the paper's Ansys
  set-up, which lists only finger-plate and finger-ball contacts); this flags where it matters.
* self-contact: the largest remaining overlap of the facing rib walls, the largest wall contact
  pressure and the normal load one wall puts on the other, summed over the gaps (full finger).
* free ball: the vertical displacement of its centre (``ball_rise``, up positive) and the force
  the base plate carries; the rigid ball's average displacement (the mean displacement of its
  material points) is its rise.
* contact force: the resultant of the contact tractions on the finger; the full finger carries
  twice the half model's ``x`` and ``z`` components, and ``y`` cancels by symmetry.
* contact pressure: the penalty normal pressure ``eps_n <R - r>_+`` at the face Gauss points.
* ball stress: the FEM ball is rigid and has no stress field of its own, so two measures built
  from the contact tractions stand in for the paper's ball von Mises (see calibration/README.md):
  ``ball_stress_max = HERTZ_VON_MISES_FACTOR * max contact pressure`` (for a Hertzian pressure
  peak ``p0`` on an elastic steel sphere, nu = 0.3, the largest von Mises stress is 0.62 p0,
  just below the surface), and ``ball_stress_avg = (n_fingers * |F_n|) / (4 pi R^2)``, the
  normal traction of all fingers spread over the ball's surface, the counterpart of a node
  average over a ball that is unloaded almost everywhere.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from softgrip_env.fem.contact import ContactEval
from softgrip_env.fem.mesh import FingerMesh
from softgrip_env.io_utils import AtomicOutput
from softgrip_env.materials import Yeoh, von_mises_pa

HERTZ_VON_MISES_FACTOR = 0.62
"""Peak von Mises stress over peak pressure below a Hertzian contact, nu = 0.3 (dimensionless);
K. L. Johnson, Contact Mechanics (1985), section 4.2."""


def nodal_cauchy_stress_pa(mesh: FingerMesh, sigma_points: np.ndarray) -> np.ndarray:
    """Averaged nodal Cauchy stress (n_nodes, 3, 3) (Pa) from Gauss-point stresses.

    Args:
        mesh: the mesh.
        sigma_points: Cauchy stress at the full Gauss points, (n_el, n_qp, 3, 3) (Pa).
    """
    ext = mesh.stress_extrapolation()  # (nd, nq)
    at_nodes = np.einsum("aq,eqij->eaij", ext, sigma_points)  # (e, nd, 3, 3)
    idx = mesh.element_nodes.ravel()
    count = np.bincount(idx, minlength=mesh.n_nodes).astype(float)
    out = np.empty((mesh.n_nodes, 3, 3))
    flat = at_nodes.reshape(-1, 3, 3)
    for i in range(3):
        for j in range(3):
            out[:, i, j] = np.bincount(idx, weights=flat[:, i, j], minlength=mesh.n_nodes)
    return out / count[:, None, None]


def gauss_cauchy_stress_pa(mesh: FingerMesh, material: Yeoh, kernel, u_nodes: np.ndarray) -> np.ndarray:
    """Cauchy stress at the full Gauss points (n_el, n_qp, 3, 3) (Pa), consistent with the kernel's
    integration (pressure from the reduced points under selective integration)."""
    # the FEM's solver side (scikit-fem, the fem extra) loads only when used
    from softgrip_env.fem.assembly import cauchy_stress_at_points

    return cauchy_stress_at_points(material, u_nodes[mesh.element_nodes], kernel, mesh.reduced_to_full())


@dataclass(frozen=True)
class StepOutputs:
    """Full-model quantities at one converged pressure (SI, finger frame).

    Attributes:
        pressure_pa: chamber pressure (Pa).
        tip_displacement_m: tip material point displacement (3,) (m).
        avg_total_deformation_m: node average of |u| (m).
        max_total_deformation_m: node maximum of |u| (m).
        avg_surface_deformation_m: outer-skin node average of |u| (m).
        vm_avg_pa: volume average of the integration-point von Mises stress (Pa).
        vm_max_pa: node maximum of the node-averaged von Mises stress (Pa).
        contact_force_n: contact force on the finger (3,) (N).
        contact_pressure_max_pa: largest contact pressure (Pa).
        contact_area_m2: reference area in contact, full finger (m^2).
        ball_stress_avg_pa: see the module docstring (Pa).
        ball_stress_max_pa: see the module docstring (Pa).
        in_contact: True when any point touches the ball.
        min_j: smallest det F (dimensionless).
        min_rib_gap_m: smallest signed gap between facing rib walls (m); < 0 means overlap.
        vm_p99_pa: 99th volume percentile of the integration-point von Mises stress (Pa).
        vm_node_mean_pa: node mean of the node-averaged von Mises stress (Pa).
        self_contact_overlap_max_m: largest remaining rib-wall overlap (m).
        self_contact_pressure_max_pa: largest rib-wall contact pressure (Pa).
        self_contact_force_n: normal load between facing walls, all gaps, full finger (N).
        ball_rise_m: vertical displacement of the free ball's centre, up positive (m).
        ball_plate_force_n: force of the base plate on the free ball, whole gripper (N).
        plate_contact_force_n: vertical force of the base plate on one full finger (N).
    """

    pressure_pa: float
    tip_displacement_m: np.ndarray
    avg_total_deformation_m: float
    max_total_deformation_m: float
    avg_surface_deformation_m: float
    vm_avg_pa: float
    vm_max_pa: float
    contact_force_n: np.ndarray
    contact_pressure_max_pa: float
    contact_area_m2: float
    ball_stress_avg_pa: float
    ball_stress_max_pa: float
    in_contact: bool
    min_j: float
    min_rib_gap_m: float = float("nan")
    vm_p99_pa: float = float("nan")
    vm_node_mean_pa: float = float("nan")
    self_contact_overlap_max_m: float = 0.0
    self_contact_pressure_max_pa: float = 0.0
    self_contact_force_n: float = 0.0
    ball_rise_m: float = 0.0
    ball_plate_force_n: float = 0.0
    plate_contact_force_n: float = 0.0


def step_outputs(
    mesh: FingerMesh,
    material: Yeoh,
    kernel,
    u_nodes: np.ndarray,
    min_j: float,
    pressure_pa: float,
    contact: ContactEval | None,
    *,
    ball_radius_m: float,
    n_fingers: int = 3,
    evaluation=None,
) -> StepOutputs:
    """Evaluate the reported quantities at a converged state.

    Args:
        mesh: the mesh.
        material: the Yeoh law.
        kernel: the cell kernel the state was solved with (:class:`~softgrip_env.fem.assembly.CellKernel`).
        u_nodes: nodal displacements (n_nodes, 3) (m).
        min_j: smallest det F of the state (dimensionless).
        pressure_pa: the state's pressure (Pa).
        contact: the contact evaluation at the state, or None without a ball.
        ball_radius_m: ball radius (m), for the ball-stress measure.
        n_fingers: fingers gripping the ball (dimensionless count).
        evaluation: the converged :class:`~softgrip_env.fem.model.Evaluation` (self-contact,
            plate and free-ball results), or None.
    """
    w = mesh.mirror_weight
    mag = np.linalg.norm(u_nodes, axis=1)
    avg = float(np.sum(w * mag) / np.sum(w))
    surf = mesh.surface_nodes
    avg_surf = float(np.sum(w[surf] * mag[surf]) / np.sum(w[surf]))
    sigma = gauss_cauchy_stress_pa(mesh, material, kernel, u_nodes)
    vm = von_mises_pa(nodal_cauchy_stress_pa(mesh, sigma))
    vm_q = von_mises_pa(sigma).ravel()
    dv = mesh.dv.ravel()
    vm_vol = float(np.sum(vm_q * dv) / np.sum(dv))
    vm_p99 = weighted_percentile(vm_q, dv, 0.99)
    if contact is not None and contact.active:
        half = contact.force_n
        force = np.array([2.0 * half[0], 0.0, 2.0 * half[2]])
        p_max = float(contact.pressure_pa.max())
        area = 2.0 * contact.area_m2
        fn = 2.0 * float(np.sum(contact.pressure_pa * mesh.outer.da))  # total normal load, full finger
        ball_avg = n_fingers * fn / (4.0 * np.pi * ball_radius_m**2)
        in_contact = True
    else:
        force = np.zeros(3)
        p_max = area = ball_avg = 0.0
        in_contact = False
    extra = {}
    ev = evaluation
    if ev is not None:
        if ev.self_contact is not None:
            sc = ev.self_contact
            extra["self_contact_overlap_max_m"] = sc.overlap_max_m
            extra["self_contact_pressure_max_pa"] = sc.pressure_max_pa
            extra["self_contact_force_n"] = 2.0 * sc.force_n
        extra["ball_rise_m"] = float(ev.ball_disp_m)
        extra["ball_plate_force_n"] = float(ev.ball_plate_force_n)
        if ev.plate is not None and ev.plate.active:
            extra["plate_contact_force_n"] = 2.0 * float(ev.plate.force_n[2])
    return StepOutputs(
        **extra,
        vm_p99_pa=vm_p99,
        vm_node_mean_pa=float(np.sum(w * vm) / np.sum(w)),
        min_rib_gap_m=min_rib_gap_m(mesh, u_nodes),
        pressure_pa=float(pressure_pa),
        tip_displacement_m=u_nodes[mesh.tip_node].copy(),
        avg_total_deformation_m=avg,
        max_total_deformation_m=float(mag.max()),
        avg_surface_deformation_m=avg_surf,
        vm_avg_pa=vm_vol,
        vm_max_pa=float(vm.max()),
        contact_force_n=force,
        contact_pressure_max_pa=p_max,
        contact_area_m2=area,
        ball_stress_avg_pa=ball_avg,
        ball_stress_max_pa=HERTZ_VON_MISES_FACTOR * p_max,
        in_contact=in_contact,
        min_j=float(min_j),
    )


def weighted_percentile(values: np.ndarray, weights: np.ndarray, q: float) -> float:
    """The ``q`` quantile (0..1) of ``values`` under ``weights``: the smallest value below which
    at least a fraction ``q`` of the total weight lies."""
    order = np.argsort(values)
    cum = np.cumsum(weights[order])
    k = int(np.searchsorted(cum, q * cum[-1]))
    return float(values[order][min(k, values.size - 1)])


def min_rib_gap_m(mesh: FingerMesh, u_nodes: np.ndarray) -> float:
    """Smallest signed distance between facing rib walls across the open gaps (m).

    Args:
        mesh: the mesh (with its facing node pairs).
        u_nodes: nodal displacements (n_nodes, 3) (m).
    """
    if mesh.rib_gap_pairs.size == 0:
        return float("nan")
    x = mesh.nodes_m + u_nodes
    axis = x[mesh.rib_gap_axis[:, 1]] - x[mesh.rib_gap_axis[:, 0]]
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    d = x[mesh.rib_gap_pairs[:, 1]] - x[mesh.rib_gap_pairs[:, 0]]
    return float(np.min(np.einsum("ij,ij->i", d, axis)))


def _linear_cells(mesh: FingerMesh) -> tuple[str, np.ndarray]:
    """Linear hexahedra for visualisation: 8 sub-hexes per Q2 element, the corner hex for Q20."""
    ref = np.round(mesh.node_ref * 2).astype(int)  # reference coordinates in {0, 1, 2}
    lookup = {tuple(r): k for k, r in enumerate(ref)}
    vtk_order = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)]
    if mesh.element == "hex27":
        local = []
        for ox in (0, 1):
            for oy in (0, 1):
                for oz in (0, 1):
                    local.append([lookup[(ox + a, oy + b, oz + c)] for a, b, c in vtk_order])
    else:
        local = [[lookup[(2 * a, 2 * b, 2 * c)] for a, b, c in vtk_order]]
    local = np.array(local)  # (n_sub, 8)
    cells = mesh.element_nodes[:, local].reshape(-1, 8)
    return "hexahedron", cells


def write_vtu(
    path,
    mesh: FingerMesh,
    u_nodes: np.ndarray,
    point_data: dict[str, np.ndarray] | None = None,
) -> None:
    """Write the half-model mesh with fields as a VTU file (ParaView), atomically.

    Args:
        path: output file (``.vtu``).
        mesh: the mesh (reference positions, m).
        u_nodes: nodal displacements (n_nodes, 3) (m), stored as ``displacement_m``.
        point_data: further nodal fields, SI, keyed by name.
    """
    import meshio  # the fem extra

    kind, cells = _linear_cells(mesh)
    data = {"displacement_m": np.asarray(u_nodes, dtype=float)}
    data.update(point_data or {})
    m = meshio.Mesh(points=mesh.nodes_m, cells=[(kind, cells)], point_data=data)
    with AtomicOutput(path) as tmp:
        meshio.write(tmp, m, file_format="vtu")
