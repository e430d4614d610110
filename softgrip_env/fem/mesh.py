"""Structured quadratic hexahedral mesh of the ribbed finger (symmetry half model), with its bases.

Construction
------------
1. The tensor grid of :meth:`FingerGeometry.grid_lines` (lines on every wall, chamber and tunnel
   boundary, on ``y = 0`` and on the tip's mid-height), restricted to ``y >= 0``, is refined per
   interval into ``max(n_min, ceil(length / max_cell))`` equal cells, so every 1 mm wall keeps at
   least one element across it and no cell is cut by a material boundary.
2. Cells are labelled by :meth:`FingerGeometry.classify` at their centres; only SOLID cells
   become elements. The elements must form one face-connected body (checked).
3. The hexahedra get their quadratic (27-node) geometry: mid-edge, mid-face and centre nodes
   are placed on the straight grid, then *every* node, corner or not, is mapped by
   :meth:`FingerGeometry.morph_s` (the distal cap stretched onto the 30 mm arc) and into the
   finger frame ``(x, y, z) = (-h, y, -s)``. The isoparametric Q2 map thus follows the arc.
4. The displacement field is the triquadratic Lagrange element (Q2, "hex27", default) or the
   20-node serendipity element ("hex20") on that geometry, with 3 x 3 x 3 Gauss points
   (``intorder=4``; scikit-fem's default for Q2 would be 7^3 points) and 3 x 3 points on faces.

Why Q2: trilinear hexes lock in the 1 mm walls of nearly incompressible rubber. Measured on this
finger at 10 kPa on the default grid (calibration/README.md): trilinear hexes give a tip
displacement 77 % too small; Q2 with one element across each wall, with the volumetric energy on
the reduced 2 x 2 x 2 rule (:mod:`softgrip_env.fem.assembly`), is converged to well under 2 %
against a mesh with every interval, walls included, split in two.

Boundary faces are sorted into the clamp (``s = 0``, bonded to the mounting plate), the symmetry
plane (``y = 0``), the chamber faces (SOLID against CAVITY: the follower pressure acts there) and
the outer skin (SOLID against OUTSIDE: contact candidates, and the surface that the MuJoCo model's
deformation measure is compared with).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from softgrip_env.geometry.finger import CAVITY, OUTSIDE, SOLID, FingerGeometry

INTORDER = 4
"""Quadrature order passed to scikit-fem: 3 Gauss points per direction (exact to degree 5)."""

INTORDER_REDUCED = 3
"""Reduced order for the volumetric energy under selective integration: 2 points per direction."""


@dataclass(frozen=True)
class MeshLevel:
    """Refinement of the layout grid.

    Attributes:
        max_cell_m: largest cell per axis (s, y, h) (m).
        min_cells: least number of cells across every grid interval, walls included
            (dimensionless count).
    """

    max_cell_m: tuple[float, float, float]
    min_cells: int = 1


MESH_LEVELS = {
    "coarse": MeshLevel(max_cell_m=(3.0e-3, 5.0e-3, 10.0e-3), min_cells=1),
    "default": MeshLevel(max_cell_m=(1.5e-3, 3.0e-3, 4.0e-3), min_cells=1),
    "fine": MeshLevel(max_cell_m=(1.5e-3, 3.0e-3, 4.0e-3), min_cells=2),
}
"""The mesh levels of ``softgrip fem-sweep --mesh``: ``fine`` splits every interval of the
default mesh, walls included, into at least two elements."""

ELEMENTS = ("hex27", "hex20", "hex8")
"""Displacement elements: triquadratic Lagrange (27 nodes, default), serendipity (20 nodes), or
trilinear (8 nodes; it locks in the thin walls and is offered only to measure that)."""


def refine_intervals(lines: np.ndarray, max_cell_m: float, min_cells: int) -> np.ndarray:
    """Split each interval of ``lines`` into ``max(min_cells, ceil(len / max_cell_m))`` equal parts.

    Args:
        lines: sorted grid coordinates (m).
        max_cell_m: largest cell (m).
        min_cells: least number of parts per interval (dimensionless count).
    """
    out = [lines[:1]]
    for a, b in zip(lines[:-1], lines[1:], strict=True):
        n = max(min_cells, int(math.ceil((b - a) / max_cell_m - 1e-9)))
        out.append(np.linspace(a, b, n + 1)[1:])
    return np.concatenate(out)


@dataclass(frozen=True, eq=False)
class FacetSet:
    """Quadrature data on a set of boundary faces (reference configuration, finger frame, SI).

    Attributes:
        phi: shape-function values, (n_faces, n_qp, n_dof_el) (dimensionless).
        grad: shape-function gradients d phi / dX, (n_faces, n_qp, n_dof_el, 3) (1/m).
        normal: outward unit normals N, (n_faces, n_qp, 3) (dimensionless).
        da: reference area weights dA0, (n_faces, n_qp) (m^2).
        x_ref: reference positions X of the quadrature points, (n_faces, n_qp, 3) (m).
        dofs: node indices of the element that owns each face, (n_faces, n_dof_el).
        nodes: node indices lying on these faces (sorted, unique).
        facets: scikit-fem facet indices of these faces.
        face_dofs: the element nodes lying on each face (the only ones whose shape functions are
            non-zero there), (n_faces, n_face_nodes): 9 for hex27, 8 for hex20, 4 for hex8.
        phi_face: ``phi`` restricted to those nodes, (n_faces, n_qp, n_face_nodes).
        grad_face: ``grad`` restricted to those nodes, (n_faces, n_qp, n_face_nodes, 3) (1/m).
    """

    phi: np.ndarray
    grad: np.ndarray
    normal: np.ndarray
    da: np.ndarray
    x_ref: np.ndarray
    dofs: np.ndarray
    nodes: np.ndarray
    facets: np.ndarray
    face_dofs: np.ndarray
    phi_face: np.ndarray
    grad_face: np.ndarray

    @property
    def n_faces(self) -> int:
        """Number of faces (dimensionless count)."""
        return self.phi.shape[0]


@dataclass(frozen=True, eq=False)
class FingerMesh:
    """The half-model finger mesh and everything the solver needs from scikit-fem.

    Attributes:
        geometry: the finger.
        level: mesh level name.
        element: ``"hex27"`` or ``"hex20"``.
        lines_m: refined grid lines (s, y, h) in material coordinates (m).
        skfem_mesh: the quadratic-geometry ``skfem.MeshHex2``.
        nodes_m: reference node positions in the finger frame, (n_nodes, 3) (m).
        grad: shape-function gradients at the Gauss points, (n_el, n_qp, n_dof_el, 3) (1/m).
        dv: Gauss weights times |det dX/dxi|, (n_el, n_qp) (m^3).
        element_nodes: node indices of each element, (n_el, n_dof_el).
        qp_ref: reference Gauss points in [0, 1]^3, (3, n_qp) (dimensionless).
        grad_vol: shape-function gradients at the reduced 2 x 2 x 2 Gauss points,
            (n_el, 8, n_dof_el, 3) (1/m), for selective integration of the volumetric energy.
        dv_vol: weights at the reduced points, (n_el, 8) (m^3).
        qp_ref_vol: reduced Gauss points in [0, 1]^3, (3, 8) (dimensionless).
        node_ref: reference node coordinates in [0, 1]^3, (n_dof_el, 3) (dimensionless).
        cavity: the chamber faces.
        outer: the outer skin faces, without the clamp and the symmetry plane.
        clamp_nodes: nodes on the clamped root face ``s = 0``.
        symmetry_nodes: nodes on the symmetry plane ``y = 0``.
        tip_node: the node at the tip material point ``(s, y, h) = (L, 0, H/2)``.
        mirror_weight: 1 for nodes on the symmetry plane, 2 otherwise: the multiplicity of each
            node in the full finger (dimensionless).
        surface_nodes: outer-skin nodes of the full-model surface (outer faces and clamp face).
        rib_gap_pairs: facing node pairs across the open gaps between ribs, (n, 2): node on the
            distal face of a rib and the node with the same (y, h) on the next rib's proximal face.
        rib_gap_axis: for each pair, the pair of nodes at the same y on the bridge top, which
            sets the local finger axis across the gap, (n, 2).
    """

    geometry: FingerGeometry
    level: str
    element: str
    lines_m: tuple[np.ndarray, np.ndarray, np.ndarray]
    skfem_mesh: object
    nodes_m: np.ndarray
    grad: np.ndarray
    dv: np.ndarray
    element_nodes: np.ndarray
    qp_ref: np.ndarray
    grad_vol: np.ndarray
    dv_vol: np.ndarray
    qp_ref_vol: np.ndarray
    node_ref: np.ndarray
    cavity: FacetSet
    outer: FacetSet
    clamp_nodes: np.ndarray
    symmetry_nodes: np.ndarray
    tip_node: int
    mirror_weight: np.ndarray
    surface_nodes: np.ndarray
    rib_gap_pairs: np.ndarray
    rib_gap_axis: np.ndarray

    @property
    def n_nodes(self) -> int:
        """Number of nodes (dimensionless count)."""
        return self.nodes_m.shape[0]

    @property
    def n_dofs(self) -> int:
        """Number of displacement degrees of freedom, 3 per node (dimensionless count)."""
        return 3 * self.n_nodes

    @property
    def n_elements(self) -> int:
        """Number of hexahedra (dimensionless count)."""
        return self.element_nodes.shape[0]

    def fixed_dofs(self) -> np.ndarray:
        """Constrained dofs: all components on the clamp, ``u_y`` on the symmetry plane."""
        clamp = (3 * self.clamp_nodes[:, None] + np.arange(3)).ravel()
        sym = 3 * self.symmetry_nodes + 1
        return np.unique(np.concatenate([clamp, sym]))

    def free_dofs(self) -> np.ndarray:
        """Unconstrained dofs, sorted."""
        mask = np.ones(self.n_dofs, dtype=bool)
        mask[self.fixed_dofs()] = False
        return np.nonzero(mask)[0]

    def reduced_to_full(self) -> np.ndarray:
        """Matrix (n_qp, 8) interpolating values at the reduced points to the full Gauss points
        (the trilinear interpolant through the 2 x 2 x 2 points)."""
        out = np.ones((self.qp_ref.shape[1], self.qp_ref_vol.shape[1]))
        for d in range(3):
            g = np.unique(np.round(self.qp_ref_vol[d], 12))
            idx = np.searchsorted(g, np.round(self.qp_ref_vol[d], 12))
            x = self.qp_ref[d]
            lag = np.stack([(x - g[1]) / (g[0] - g[1]), (x - g[0]) / (g[1] - g[0])], axis=1)
            out *= lag[:, idx]
        return out

    def stress_extrapolation(self) -> np.ndarray:
        """Matrix (n_dof_el, n_qp) that extrapolates Gauss-point values to the element's nodes.

        It is the triquadratic Lagrange interpolant through the 3 x 3 x 3 Gauss points evaluated
        at the nodes: exact for fields that are triquadratic over the element.
        """
        out = np.ones((self.node_ref.shape[0], self.qp_ref.shape[1]))
        for d in range(3):
            g = np.unique(np.round(self.qp_ref[d], 12))
            if g.size != 3:
                raise RuntimeError("expected a 3-point Gauss rule per direction")
            idx = np.searchsorted(g, np.round(self.qp_ref[d], 12))
            xi = self.node_ref[:, d]
            lag = np.ones((xi.size, 3))
            for m in range(3):
                for n in range(3):
                    if n != m:
                        lag[:, m] *= (xi - g[n]) / (g[m] - g[n])
            out *= lag[:, idx]
        return out


def _element_class(element: str):
    from skfem import ElementHex1, ElementHex2, ElementHexS2  # the fem extra

    if element == "hex27":
        return ElementHex2
    if element == "hex20":
        return ElementHexS2
    if element == "hex8":
        return ElementHex1
    raise ValueError(f"element={element!r} is invalid: valid values are {ELEMENTS}")


_INVERSE_MAP_TOL = 1e-9
"""Tolerance of scikit-fem's Newton inversion of the isoparametric map (reference coordinates).
Its default, 1e-12 summed over a face's points, is at round-off level for sub-millimetre elements
in metres and fails on the fine mesh; 1e-9 still places the points to about 1e-12 m."""


def _facet_set(mesh2, elem, facets: np.ndarray) -> FacetSet:
    from skfem import FacetBasis  # the fem extra

    mapping = mesh2._mapping()  # cached by the mesh; the override below is idempotent
    inverse = type(mapping).invF
    mapping.invF = lambda x, tind=None: inverse(mapping, x, tind=tind, newton_tol=_INVERSE_MAP_TOL)
    fb = FacetBasis(mesh2, elem, mapping=mapping, facets=facets, intorder=INTORDER)
    nd = fb.Nbfun
    phi = np.stack([np.asarray(fb.basis[a][0]) for a in range(nd)], axis=-1)
    grad = np.stack([fb.basis[a][0].grad for a in range(nd)], axis=0)  # (nd, 3, nf, nq)
    grad = np.ascontiguousarray(grad.transpose(2, 3, 0, 1))
    normal = np.ascontiguousarray(np.asarray(fb.normals).transpose(1, 2, 0))
    x_ref = np.ascontiguousarray(np.asarray(fb.global_coordinates()).transpose(1, 2, 0))
    dofs = np.ascontiguousarray(fb.element_dofs.T)
    on_face = np.abs(phi).max(axis=1) > 1e-10  # (nf, nd)
    nodes = np.unique(dofs[on_face])
    counts = on_face.sum(axis=1)
    if phi.shape[0] and not np.all(counts == counts[0]):
        raise RuntimeError("faces with different numbers of nodes")
    m = int(counts[0]) if phi.shape[0] else 0
    local = np.nonzero(on_face)[1].reshape(-1, m) if phi.shape[0] else np.zeros((0, 0), dtype=int)
    face_dofs = np.take_along_axis(dofs, local, axis=1)
    phi_face = np.take_along_axis(phi, local[:, None, :], axis=2)
    grad_face = np.take_along_axis(grad, local[:, None, :, None], axis=2)
    return FacetSet(
        phi=np.ascontiguousarray(phi),
        grad=grad,
        normal=normal,
        da=np.ascontiguousarray(fb.dx),
        x_ref=x_ref,
        dofs=dofs,
        nodes=nodes,
        facets=np.asarray(facets),
        face_dofs=np.ascontiguousarray(face_dofs),
        phi_face=np.ascontiguousarray(phi_face),
        grad_face=np.ascontiguousarray(grad_face),
    )


def _check_connected(mesh1) -> None:

    f2t = mesh1.f2t
    inner = f2t[1] >= 0
    a, b = f2t[0, inner], f2t[1, inner]
    n = mesh1.t.shape[1]
    graph = coo_matrix((np.ones(a.size), (a, b)), shape=(n, n))
    n_comp, _ = connected_components(graph, directed=False)
    if n_comp != 1:
        raise RuntimeError(f"the finger mesh has {n_comp} face-connected parts; it must have one")


def build_finger_mesh(geometry: FingerGeometry, level: str = "default", element: str = "hex27") -> FingerMesh:
    """Mesh the symmetry half (``y >= 0``) of the finger.

    Args:
        geometry: the finger.
        level: ``"coarse"``, ``"default"`` or ``"fine"`` (see :data:`MESH_LEVELS`).
        element: ``"hex27"`` or ``"hex20"``.

    Returns:
        A :class:`FingerMesh`.
    """
    from skfem import CellBasis, MeshHex1, MeshHex2  # the fem extra

    if level not in MESH_LEVELS:
        raise ValueError(f"level={level!r} is invalid: valid values are {tuple(MESH_LEVELS)}")
    elem_cls = _element_class(element)
    lev = MESH_LEVELS[level]
    s0, y0, h0 = geometry.grid_lines()
    y0 = y0[y0 >= -1e-12]
    lines = tuple(
        refine_intervals(v, size, lev.min_cells) for v, size in zip((s0, y0, h0), lev.max_cell_m, strict=True)
    )
    s, y, h = lines
    # material-coordinate grid (s, y, h) used as scikit-fem's (x, y, z); scikit-fem integrates
    # with |det J|, so the orientation-reversing map to the finger frame below is harmless.
    grid = MeshHex1.init_tensor(s, y, h)
    centres = grid.p[:, grid.t].mean(axis=1)
    labels = geometry.classify(centres[0], centres[1], centres[2])
    mesh1 = grid.restrict(np.nonzero(labels == SOLID)[0])
    _check_connected(mesh1)

    # ---- boundary faces by kind (axis-aligned in material coordinates)
    bfacets = mesh1.boundary_facets()
    fp = mesh1.p[:, mesh1.facets[:, bfacets]]  # (3, 4, nb)
    spread = fp.max(axis=1) - fp.min(axis=1)
    axis = np.argmin(spread, axis=0)
    fc = fp.mean(axis=1)
    ec = mesh1.p[:, mesh1.t[:, mesh1.f2t[0, bfacets]]].mean(axis=1)
    cols = np.arange(bfacets.size)
    sign = np.sign(fc[axis, cols] - ec[axis, cols])
    tol = 1e-9
    is_clamp = (axis == 0) & (np.abs(fc[0]) < tol)
    is_sym = (axis == 1) & (np.abs(fc[1]) < tol)
    probe = fc.copy()
    probe[axis, cols] += sign * 1e-7
    probe_label = geometry.classify(probe[0], probe[1], probe[2])
    is_cavity = ~is_clamp & ~is_sym & (probe_label == CAVITY)
    is_outer = ~is_clamp & ~is_sym & (probe_label == OUTSIDE)
    if not np.all(is_clamp | is_sym | is_cavity | is_outer):
        raise RuntimeError("a boundary face of the finger mesh could not be classified")

    # ---- quadratic geometry with the tip morph applied to every node
    mesh2 = MeshHex2.from_mesh(mesh1)
    sm, ym, hm = mesh2.doflocs
    x_ff = FingerGeometry.material_to_finger_frame(geometry.morph_s(sm, hm), ym, hm)  # (N, 3)
    mesh2 = replace(mesh2, doflocs=np.ascontiguousarray(x_ff.T))

    elem = elem_cls()
    cb = CellBasis(mesh2, elem, intorder=INTORDER)
    nd = cb.Nbfun
    grad = np.stack([cb.basis[a][0].grad for a in range(nd)], axis=0)  # (nd, 3, nel, nq)
    grad = np.ascontiguousarray(grad.transpose(2, 3, 0, 1))
    nodes_m = np.ascontiguousarray(np.asarray(cb.doflocs).T)
    cbv = CellBasis(mesh2, elem, intorder=INTORDER_REDUCED)
    grad_vol = np.stack([cbv.basis[a][0].grad for a in range(nd)], axis=0)
    grad_vol = np.ascontiguousarray(grad_vol.transpose(2, 3, 0, 1))
    element_nodes = np.ascontiguousarray(cb.element_dofs.T)

    cavity = _facet_set(mesh2, elem, bfacets[is_cavity])
    outer = _facet_set(mesh2, elem, bfacets[is_outer])
    clamp = _facet_set(mesh2, elem, bfacets[is_clamp])

    # nodes on planes: reference positions (the morph leaves s = 0 and y = 0 in place)
    clamp_nodes = np.nonzero(np.abs(nodes_m[:, 2]) < tol)[0]
    symmetry_nodes = np.nonzero(np.abs(nodes_m[:, 1]) < tol)[0]
    tip = geometry.tip_point_m
    dist = np.linalg.norm(nodes_m - tip, axis=1)
    tip_node = int(np.argmin(dist))
    if dist[tip_node] > 1e-9:
        raise RuntimeError(f"no mesh node at the tip material point (nearest {dist[tip_node]:.3g} m away)")
    weight = np.full(nodes_m.shape[0], 2.0)
    weight[symmetry_nodes] = 1.0
    surface = np.union1d(outer.nodes, clamp.nodes)
    pairs, axis_pairs = _rib_gap_pairs(geometry, nodes_m, outer.nodes)
    return FingerMesh(
        geometry=geometry,
        level=level,
        element=element,
        lines_m=lines,
        skfem_mesh=mesh2,
        nodes_m=nodes_m,
        grad=grad,
        dv=np.ascontiguousarray(cb.dx),
        element_nodes=element_nodes,
        qp_ref=np.asarray(cb.X),
        grad_vol=grad_vol,
        dv_vol=np.ascontiguousarray(cbv.dx),
        qp_ref_vol=np.asarray(cbv.X),
        node_ref=np.asarray(elem.doflocs, dtype=float),
        cavity=cavity,
        outer=outer,
        clamp_nodes=clamp_nodes,
        symmetry_nodes=symmetry_nodes,
        tip_node=tip_node,
        mirror_weight=weight,
        surface_nodes=surface,
        rib_gap_pairs=pairs,
        rib_gap_axis=axis_pairs,
    )


def _rib_gap_pairs(geometry: FingerGeometry, nodes_m: np.ndarray, skin_nodes: np.ndarray):
    """Node pairs facing each other across the open gaps between neighbouring ribs.

    For each pair also the pair of nodes at the bottom of the gap with the same ``y`` (on the
    tunnel bridge where it runs, else on the base), whose current positions give the local
    finger axis across the gap.
    """
    x = nodes_m[skin_nodes]
    s_node, y_node, h_node = -x[:, 2], x[:, 1], -x[:, 0]
    t = geometry.wall_thickness_m
    bridge_top = geometry.base_thickness_m + geometry.tunnel_height_m + t
    bridge_half = geometry.tunnel_width_m / 2 + t
    pairs, axis = [], []
    for s0 in geometry.rib_starts_m[:-1]:
        s_a = s0 + geometry.rib_length_m
        s_b = s_a + geometry.rib_gap_m
        on_a = np.nonzero(np.abs(s_node - s_a) < 1e-9)[0]
        for k in on_a:
            yy, hh = y_node[k], h_node[k]
            h_bottom = bridge_top if yy <= bridge_half + 1e-9 else geometry.base_thickness_m
            if hh <= h_bottom + 1e-9:
                continue
            m = _node_at(s_node, y_node, h_node, skin_nodes, s_b, yy, hh)
            a0 = _node_at(s_node, y_node, h_node, skin_nodes, s_a, yy, h_bottom)
            b0 = _node_at(s_node, y_node, h_node, skin_nodes, s_b, yy, h_bottom)
            if m is None or a0 is None or b0 is None:
                continue
            pairs.append((int(skin_nodes[k]), m))
            axis.append((a0, b0))
    return np.array(pairs, dtype=np.int64).reshape(-1, 2), np.array(axis, dtype=np.int64).reshape(-1, 2)


def _node_at(s_node, y_node, h_node, nodes, s, y, h):
    hit = np.nonzero((np.abs(s_node - s) < 1e-9) & (np.abs(y_node - y) < 1e-9) & (np.abs(h_node - h) < 1e-9))[0]
    return int(nodes[hit[0]]) if hit.size else None
