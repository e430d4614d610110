"""Frictionless penalty self-contact between the facing rib walls across the open gaps.

Which surfaces
--------------
A PneuNet bends because each inflated chamber balloons into the open gap and pushes on its
neighbour. The surfaces that can touch are therefore the two walls that face each other across
each gap: the distal outer face of rib ``k`` and the proximal outer face of rib ``k + 1`` (7 gaps
for the default 8 ribs). Nothing else can: the chamber's own inner walls move apart under
pressure, the tunnel is pressurised, the rib tops and the outer sides face open space, and the
first and last ribs sit directly on the solid caps (no gap). The gap floors (the base and the
tunnel bridge) are not included: a wall that bulges into the gap moves along the finger, and the
floor between the walls is reached only after the two walls have met.

Formulation
-----------
Gauss point to surface, two-pass: every Gauss point of one wall is projected onto the facing
wall's current biquadratic (9-node) faces, and then the roles swap; each pass carries half the
weight, so neither wall is the "master". For a point ``x_s`` (on the slave face, shape functions
``psi_b``) and the master surface ``x_m(xi) = sum_a N_a(xi) x_a`` the closest point ``xi*``
minimises ``f(xi, q) = |x_s - x_m(xi)|^2 / 2`` over the face (Newton in the two face
coordinates), with ``d = x_s - x_m(xi*)`` and the signed gap ``g = d . n`` (``n`` the master's
outward normal). Where ``g < 0`` (overlap) the penalty energy is::

    Pi = (eps / 2) g^2 dA0 / 2 = (eps / 2) phi(q) dA0,     phi(q) = min_xi f(xi, q) = g^2 / 2

so the residual and the tangent are the gradient and the Hessian of a *minimum-value function*,
which are exact and symmetric (``q`` are the 18 nodes' positions; ``s = (psi, -N)``)::

    d phi / dq   = B^T d                                       B = s (x) I_3
    d2 phi / dq2 = B^T B - G H^-1 G^T
    H_ab = x_m,a . x_m,b - d . x_m,ab                         (the projection's Hessian, 2 x 2)
    G_a  = -B^T x_m,a - C_a^T d,   C_a = (0, N_,a) (x) I_3    (d2 f / dq dxi_a)

This is the envelope theorem plus the implicit-function derivative of ``xi*``: the search is
redone at every evaluation (the walls slide as the finger bends) and the tangent accounts for the
sliding. The energy is C1 across ``g = 0`` (``phi`` and its gradient vanish there), so the
energy line search of :mod:`softgrip_env.fem.solver` applies unchanged.

Penalty
-------
``eps = factor * E0 / t_wall`` (Pa/m), the wall's through-thickness stiffness scale; the default
factor 10 leaves a remaining overlap of ``p_c / eps``, about 1.4 um per 100 kPa of contact
pressure with the identified silicone (0.14 % of the 1 mm wall), checked at every converged step
by the tests and reported per step (``self_contact_overlap_max_mm``).

Sparsity: each (slave face, master face) pair whose reference in-plane boxes lie within
``window_m`` of each other is a pseudo-element of the tangent's pattern, fixed at set-up. A point
whose closest face is outside its slave face's window is not searched there; the window (4 mm by
default, on top of the faces' own size) is twice what the walls slide relative to each other:
nodes that faced each other at rest have moved apart along the walls by up to 2.0 mm at 60 kPa
(1.3 mm at 30 kPa; physical free finger, coarse mesh).

Search
------
Two choices make the penalty energy discontinuous, and a discontinuity stalls Newton's line
search once the residual is small (found on the physical RS 40 mm static-ball sweep at 47.5-50
kPa: a plateau at |R|/|f| = 5.5e-6 with every other point settled):

* only the ``candidate_faces`` master faces whose current centres are nearest the slave face's
  centre are searched, so a face that drops out of that list as the walls slide takes its points'
  contact with it, overlap and all (there, 4 candidates missed 2 of 328 overlapping points, 0.6 %
  of the penalty energy; 6, 9 or all 26 of the window found the same 328);
* a point counts only where its projection lies on a face (``0 <= xi, eta <= 1``). Behind a
  concave kink between two faces (the C0 seam of two biquadratic faces) an overlapping point
  projects just outside both, by a distance of order ``|g|`` times the kink angle, and drops out
  (there, a 1.8 um overlap at 2e-5 outside one face and 1e-9 outside the other).

:data:`SEARCHES` names the settings: ``"nearest-4"`` (4 candidates, a 1e-9 edge tolerance: the
shipped physical sweeps were solved with it) and ``"robust"`` (9 candidates, the 3 x 3 faces
around the slave face, and an edge tolerance of 0.02 of a face, over which the projection onto the
face's own biquadratic extension is kept: the residual and the exact tangent are those of that
extension, so the energy stays continuous across the seam). A point that slides past the wall's
physical edge still drops out (beyond the tolerance).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from softgrip_env.fem.mesh import FacetSet, FingerMesh

DEFAULT_SELF_CONTACT_PENALTY_FACTOR = 10.0
"""Default self-contact penalty as a multiple of E0 / wall thickness (dimensionless)."""

DEFAULT_WINDOW_M = 4.0e-3
"""Reference in-plane distance within which a facing face is a contact candidate (m)."""

_PROJECTION_ITERATIONS = 12
NEAREST_FACES = 4
"""Candidate faces searched per slave face by default: those of its window whose current centres
are nearest (a slave face's points lie within one face size of each other, so their closest points
lie on the nearest few faces of the facing wall)."""
_INSIDE_TOL = 1e-9

SEARCHES: dict[str, tuple[int, float]] = {"nearest-4": (NEAREST_FACES, _INSIDE_TOL), "robust": (9, 0.02)}
"""Named contact searches: (candidate faces, edge tolerance in face coordinates); see "Search"."""
DEFAULT_SEARCH = "nearest-4"


def _lagrange(t: np.ndarray):
    """Quadratic Lagrange basis on [0, 1] (nodes 0, 1/2, 1): values, first and second derivatives."""
    v = np.stack([2 * (t - 0.5) * (t - 1), -4 * t * (t - 1), 2 * t * (t - 0.5)], axis=-1)
    d = np.stack([4 * t - 3, -8 * t + 4, 4 * t - 1], axis=-1)
    dd = np.broadcast_to(np.array([4.0, -8.0, 4.0]), v.shape)
    return v, d, dd


def face_basis(xi: np.ndarray, eta: np.ndarray):
    """Biquadratic shape functions of a 9-node face in grid order (3 i + j), at (xi, eta).

    Returns:
        ``(N, N_xi, N_eta, N_xixi, N_xieta, N_etaeta)``, each of shape ``xi.shape + (9,)``.
    """
    a, da, dda = _lagrange(xi)
    b, db, ddb = _lagrange(eta)

    def outer(p, q):
        return (p[..., :, None] * q[..., None, :]).reshape(*p.shape[:-1], 9)

    return outer(a, b), outer(da, b), outer(a, db), outer(dda, b), outer(da, db), outer(a, ddb)


@dataclass(frozen=True, eq=False)
class WallPairs:
    """The facing rib walls of one mesh and the candidate face pairs across each gap.

    Attributes:
        faces: the outer faces (the wall faces index into them).
        grid_nodes: nodes of every outer face in 3 x 3 grid order (n_outer, 9), -1 for faces that
            are not wall faces.
        normal_sign: +1 or -1 per outer face: the sign that turns ``x_xi x x_eta`` into the
            outward normal.
        slave: outer-face index of the slave face of each candidate pair (n_pairs,).
        master: outer-face index of the master face of each pair (n_pairs,).
        pair_nodes: the pair's 18 nodes, slave face (``faces.face_dofs`` order) then master face
            (grid order), (n_pairs, 18).
        slave_pairs: for each wall face, its candidate pairs as slave, padded with -1, (n_outer, K).
        n_gaps: number of gaps between ribs (dimensionless count).
    """

    faces: FacetSet
    grid_nodes: np.ndarray
    normal_sign: np.ndarray
    slave: np.ndarray
    master: np.ndarray
    pair_nodes: np.ndarray
    slave_pairs: np.ndarray
    n_gaps: int

    @property
    def wall_faces(self) -> np.ndarray:
        """Outer-face indices that lie on a facing rib wall."""
        return np.nonzero(self.grid_nodes[:, 0] >= 0)[0]


def _grid_order(nodes_xyz: np.ndarray, axis: int) -> np.ndarray:
    """Permutation putting the 9 nodes of an axis-aligned face (normal along ``axis``) in grid order."""
    plane = [a for a in range(3) if a != axis]
    # xi along the first in-plane axis of (y, x) so that the order does not depend on the axis number
    p1, p2 = (1, 0) if axis == 2 else (plane[0], plane[1])
    u = np.unique(np.round(nodes_xyz[:, p1], 10))
    v = np.unique(np.round(nodes_xyz[:, p2], 10))
    if u.size != 3 or v.size != 3:
        raise RuntimeError("a rib-wall face is not a 3 x 3 node grid (self-contact needs hex27 faces)")
    i = np.searchsorted(u, np.round(nodes_xyz[:, p1], 10))
    j = np.searchsorted(v, np.round(nodes_xyz[:, p2], 10))
    perm = np.empty(9, dtype=np.int64)
    perm[3 * i + j] = np.arange(9)
    return perm


def build_wall_pairs(mesh: FingerMesh, *, window_m: float = DEFAULT_WINDOW_M) -> WallPairs:
    """Find the facing rib walls of ``mesh`` and their candidate face pairs.

    Raises:
        ValueError: the mesh's element is not hex27, or ``window_m`` is not > 0.
    """
    if mesh.element != "hex27":
        raise ValueError(f"element={mesh.element!r} is invalid for self-contact: valid values are ('hex27',)")
    geo = mesh.geometry
    faces = mesh.outer
    s_centre = -faces.x_ref.mean(axis=1)[:, 2]
    nz = faces.normal[:, 0, 2]
    side = np.full(faces.n_faces, -1, dtype=np.int64)  # 2 k: distal wall of rib k; 2 k + 1: proximal of rib k + 1
    starts = geo.rib_starts_m
    for k in range(geo.n_ribs - 1):
        s_a = starts[k] + geo.rib_length_m
        s_b = starts[k + 1]
        # outward normal of the distal wall of rib k is +s = -z; of the proximal wall of rib k + 1, +z
        side[(np.abs(s_centre - s_a) < 1e-9) & (nz < -0.999)] = 2 * k
        side[(np.abs(s_centre - s_b) < 1e-9) & (nz > 0.999)] = 2 * k + 1
    return pair_facing_faces(faces, mesh.nodes_m, side, window_m=window_m)


def pair_facing_faces(
    faces: FacetSet, nodes_m: np.ndarray, side: np.ndarray, *, window_m: float = DEFAULT_WINDOW_M
) -> WallPairs:
    """Candidate pairs between facing planar 9-node faces whose normals are along +-z.

    Args:
        faces: the boundary faces.
        nodes_m: reference node positions (n_nodes, 3) (m).
        side: per face, ``2 k`` or ``2 k + 1`` for the two surfaces of contact zone ``k``
            (each touches only the other), -1 for faces that take no part.
        window_m: reference in-plane (x, y) distance within which two faces are candidates (m).
    """
    if not (np.isfinite(window_m) and window_m > 0):
        raise ValueError(f"window_m={window_m!r} is invalid: valid range is (0, inf)")
    n_out = faces.n_faces
    grid_nodes = np.full((n_out, 9), -1, dtype=np.int64)
    sign = np.ones(n_out)
    _, n_xi, n_eta, *_ = face_basis(np.array(0.5), np.array(0.5))
    for f in np.nonzero(side >= 0)[0]:
        nodes = faces.face_dofs[f]
        if nodes.size != 9:
            raise ValueError("self-contact needs 9-node (hex27) faces")
        g = nodes[_grid_order(nodes_m[nodes], 2)]
        grid_nodes[f] = g
        x = nodes_m[g]
        sign[f] = 1.0 if np.dot(np.cross(n_xi @ x, n_eta @ x), faces.normal[f, 0]) > 0 else -1.0
    lo = np.full((n_out, 2), np.inf)
    hi = np.full((n_out, 2), -np.inf)
    walls = np.nonzero(side >= 0)[0]
    xy = nodes_m[grid_nodes[walls]][..., :2]
    lo[walls], hi[walls] = xy.min(axis=1), xy.max(axis=1)
    slave, master = [], []
    n_zones = int(side.max()) // 2 + 1 if walls.size else 0
    for k in range(n_zones):
        a = np.nonzero(side == 2 * k)[0]
        b = np.nonzero(side == 2 * k + 1)[0]
        if a.size == 0 or b.size == 0:
            continue
        for sl, ms in ((a, b), (b, a)):
            gap = np.maximum(lo[sl][:, None, :] - hi[ms][None, :, :], lo[ms][None, :, :] - hi[sl][:, None, :])
            i, j = np.nonzero(np.all(gap <= window_m, axis=-1))
            slave.append(sl[i])
            master.append(ms[j])
    slave = np.concatenate(slave) if slave else np.zeros(0, dtype=np.int64)
    master = np.concatenate(master) if master else np.zeros(0, dtype=np.int64)
    pair_nodes = np.concatenate([faces.face_dofs[slave], grid_nodes[master]], axis=1)
    counts = np.bincount(slave, minlength=n_out)
    k_max = int(counts.max()) if counts.size else 0
    slave_pairs = np.full((n_out, max(k_max, 1)), -1, dtype=np.int64)
    pos = np.zeros(n_out, dtype=np.int64)
    for p in np.argsort(slave, kind="stable"):
        f = slave[p]
        slave_pairs[f, pos[f]] = p
        pos[f] += 1
    return WallPairs(
        faces=faces,
        grid_nodes=grid_nodes,
        normal_sign=sign,
        slave=slave,
        master=master,
        pair_nodes=pair_nodes,
        slave_pairs=slave_pairs,
        n_gaps=n_zones,
    )


@dataclass(frozen=True)
class SelfContactLaw:
    """Frictionless penalty self-contact of the rib walls.

    Attributes:
        penalty_pa_m: eps (Pa/m = N/m^3).
        search: a named contact search of :data:`SEARCHES` (see the module docstring).
    """

    penalty_pa_m: float
    search: str = DEFAULT_SEARCH

    def __post_init__(self) -> None:
        v = self.penalty_pa_m
        if not (isinstance(v, int | float) and np.isfinite(v) and v > 0):
            raise ValueError(f"penalty_pa_m={v!r} is invalid: valid range is (0, inf)")
        if self.search not in SEARCHES:
            raise ValueError(f"search={self.search!r} is invalid: valid values are {tuple(SEARCHES)}")


@dataclass
class SelfContactEval:
    """Self-contact at one state (half model, SI).

    Attributes:
        r_pair: residual per active point's pair, (n_act, 54) (N).
        k_pair: tangent per active point, (n_act, 54, 54) (N/m), or None.
        pairs: pair index of each active point (n_act,).
        overlap_max_m: largest overlap over the active points (m); 0 without contact.
        pressure_max_pa: largest contact pressure ``eps |g|`` (Pa).
        force_n: summed magnitude of the normal contact forces on the half model (N), counted once
            per pass and halved (the load one wall puts on the other).
        n_active: number of active points (dimensionless count).
        energy_j: penalty energy (J).
    """

    r_pair: np.ndarray
    k_pair: np.ndarray | None
    pairs: np.ndarray
    overlap_max_m: float
    pressure_max_pa: float
    force_n: float
    n_active: int
    energy_j: float

    @property
    def active(self) -> bool:
        """True when any wall point overlaps its facing wall."""
        return self.pairs.size > 0


def _project(points: np.ndarray, xm: np.ndarray, edge_tolerance: float = _INSIDE_TOL):
    """Closest points on biquadratic faces: ``points`` (P, 3), face nodes ``xm`` (P, 9, 3).

    Newton on the two face coordinates from the face centre, stopped when every step is below
    1e-12 (faces of a few mm: well under a nanometre). Returns (xi, eta, inside mask): inside
    where both coordinates lie within ``edge_tolerance`` of [0, 1].
    """
    xi = np.full(points.shape[0], 0.5)
    eta = np.full(points.shape[0], 0.5)
    for _ in range(_PROJECTION_ITERATIONS):
        n, nx, ne, nxx, nxe, nee = face_basis(xi, eta)
        basis = np.stack([n, nx, ne, nxx, nxe, nee], axis=1)  # (P, 6, 9)
        geo = np.matmul(basis, xm)  # (P, 6, 3): x, x_xi, x_eta, x_xixi, x_xieta, x_etaeta
        d = points - geo[:, 0]
        tx, te = geo[:, 1], geo[:, 2]
        gx = -np.einsum("pi,pi->p", d, tx)
        ge = -np.einsum("pi,pi->p", d, te)
        dd = np.einsum("pi,pki->pk", d, geo[:, 3:])
        hxx = np.einsum("pi,pi->p", tx, tx) - dd[:, 0]
        hxe = np.einsum("pi,pi->p", tx, te) - dd[:, 1]
        hee = np.einsum("pi,pi->p", te, te) - dd[:, 2]
        det = hxx * hee - hxe * hxe
        det = np.where(np.abs(det) > 0, det, 1.0)
        dxi = -(hee * gx - hxe * ge) / det
        deta = -(-hxe * gx + hxx * ge) / det
        xi = np.clip(xi + dxi, -0.5, 1.5)
        eta = np.clip(eta + deta, -0.5, 1.5)
        # points pinned at the clip bounds project far outside the face: they are not contacts
        pinned = (np.abs(xi - 0.5) >= 1.0) | (np.abs(eta - 0.5) >= 1.0)
        if np.all(((np.abs(dxi) < 1e-12) & (np.abs(deta) < 1e-12)) | pinned):
            break
    tol = edge_tolerance
    inside = (xi >= -tol) & (xi <= 1 + tol) & (eta >= -tol) & (eta <= 1 + tol)
    return xi, eta, inside


def evaluate(law: SelfContactLaw, walls: WallPairs, u_nodes: np.ndarray, nodes_m: np.ndarray, *, tangent: bool):
    """Residual, tangent and statistics of the rib-wall self-contact at displacement ``u_nodes``.

    Args:
        law: the penalty.
        walls: the facing walls and candidate pairs.
        u_nodes: nodal displacements (n_nodes, 3) (m).
        nodes_m: reference node positions (n_nodes, 3) (m).
        tangent: also compute the tangent.

    Returns:
        A :class:`SelfContactEval`.
    """
    faces = walls.faces
    wf = walls.wall_faces
    x_nodes = nodes_m + u_nodes
    # slave points: every Gauss point of every wall face
    xs = faces.x_ref[wf] + np.matmul(faces.phi[wf], u_nodes[faces.dofs[wf]])  # (nw, nq, 3)
    nw, nq, _ = xs.shape
    cand_all = walls.slave_pairs[wf]  # (nw, K_all)
    n_candidates, edge_tolerance = SEARCHES[law.search]
    # search the n_candidates candidate faces whose current centres are nearest each slave face's
    centre_m = x_nodes[walls.grid_nodes[walls.master[np.maximum(cand_all, 0)], 4]]  # (nw, K_all, 3)
    dist_c = np.linalg.norm(centre_m - xs.mean(axis=1)[:, None, :], axis=-1)
    dist_c = np.where(cand_all >= 0, dist_c, np.inf)
    kk = min(n_candidates, cand_all.shape[1])
    pick = np.argsort(dist_c, axis=1)[:, :kk]
    cand = np.take_along_axis(cand_all, pick, axis=1)
    valid = np.isfinite(np.take_along_axis(dist_c, pick, axis=1))
    pts = np.broadcast_to(xs[:, :, None, :], (nw, nq, kk, 3)).reshape(-1, 3)
    pair_of = np.broadcast_to(cand[:, None, :], (nw, nq, kk)).reshape(-1)
    ok = np.broadcast_to(valid[:, None, :], (nw, nq, kk)).reshape(-1)
    safe_pair = np.where(ok, pair_of, 0)
    mfaces = walls.master[safe_pair]
    xm = x_nodes[walls.grid_nodes[mfaces]]  # (P, 9, 3)
    xi, eta, inside = _project(pts, xm, edge_tolerance)
    n, nx, ne, *_ = face_basis(xi, eta)
    xproj = np.einsum("pa,pai->pi", n, xm)
    d = pts - xproj
    dist = np.linalg.norm(d, axis=-1)
    score = np.where(ok & inside, dist, np.inf).reshape(nw, nq, kk)
    best = np.argmin(score, axis=-1)  # (nw, nq)
    has = np.isfinite(np.take_along_axis(score, best[..., None], axis=-1)[..., 0])
    flat = (np.arange(nw * nq) * kk + best.reshape(-1)).reshape(nw, nq)
    sel = flat[has]
    slave_face = np.broadcast_to(wf[:, None], (nw, nq))[has]
    slave_q = np.broadcast_to(np.arange(nq)[None, :], (nw, nq))[has]
    # signed gap along the master's outward normal
    tx = np.einsum("pa,pai->pi", nx[sel], xm[sel])
    te = np.einsum("pa,pai->pi", ne[sel], xm[sel])
    nrm = np.cross(tx, te) * walls.normal_sign[mfaces[sel]][:, None]
    nrm /= np.linalg.norm(nrm, axis=-1, keepdims=True)
    g = np.einsum("pi,pi->p", d[sel], nrm)
    act = g < 0
    sel, slave_face, slave_q, g = sel[act], slave_face[act], slave_q[act], g[act]
    eps = law.penalty_pa_m
    w = 0.5 * eps * faces.da[slave_face, slave_q]  # two passes, half weight each
    if sel.size == 0:
        return SelfContactEval(
            r_pair=np.zeros((0, 54)),
            k_pair=np.zeros((0, 54, 54)) if tangent else None,
            pairs=np.zeros(0, dtype=np.int64),
            overlap_max_m=0.0,
            pressure_max_pa=0.0,
            force_n=0.0,
            n_active=0,
            energy_j=0.0,
        )
    dd = d[sel]
    psi = faces.phi_face[slave_face, slave_q]  # (A, 9) slave shape values, face_dofs order
    s = np.concatenate([psi, -n[sel]], axis=1)  # (A, 18)
    r = (w[:, None, None] * s[:, :, None] * dd[:, None, :]).reshape(-1, 54)
    k = None
    if tangent:
        xms = xm[sel]
        _, _, _, nxx, nxe, nee = face_basis(xi[sel], eta[sel])
        t1 = tx[act]
        t2 = te[act]
        h11 = np.einsum("pi,pi->p", t1, t1) - np.einsum("pi,pai,pa->p", dd, xms, nxx[..., :])
        h22 = np.einsum("pi,pi->p", t2, t2) - np.einsum("pi,pai,pa->p", dd, xms, nee)
        h12 = np.einsum("pi,pi->p", t1, t2) - np.einsum("pi,pai,pa->p", dd, xms, nxe)
        det = h11 * h22 - h12 * h12
        hinv = np.stack([np.stack([h22, -h12], -1), np.stack([-h12, h11], -1)], -2) / det[:, None, None]
        na = nx[sel]
        nb = ne[sel]
        zeros = np.zeros_like(psi)
        c1 = np.concatenate([zeros, na], axis=1)  # (A, 18)
        c2 = np.concatenate([zeros, nb], axis=1)
        g1 = -(s[:, :, None] * t1[:, None, :] + c1[:, :, None] * dd[:, None, :]).reshape(-1, 54)
        g2 = -(s[:, :, None] * t2[:, None, :] + c2[:, :, None] * dd[:, None, :]).reshape(-1, 54)
        gm = np.stack([g1, g2], axis=-1)  # (A, 54, 2)
        btb = np.einsum("pa,pb,ij->paibj", s, s, np.eye(3)).reshape(-1, 54, 54)
        k = w[:, None, None] * (btb - np.einsum("pmx,pxy,pny->pmn", gm, hinv, gm, optimize=True))
    pairs = pair_of[sel]
    pn = eps * (-g)
    return SelfContactEval(
        r_pair=r,
        k_pair=k,
        pairs=pairs,
        overlap_max_m=float((-g).max()),
        pressure_max_pa=float(pn.max()),
        force_n=float(np.sum(pn * 0.5 * faces.da[slave_face, slave_q])),
        n_active=int(sel.size),
        energy_j=float(np.sum(w * g * g) / 2.0),
    )
