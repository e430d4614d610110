"""Total-Lagrangian hyperelastic element kernels and the sparse assembly pattern.

Kinematics and weak form (reference configuration, SI). With nodal displacements ``u_a`` and
shape functions ``phi_a`` of the element, at each Gauss point::

    F = I + sum_a u_a (x) grad_X phi_a                         (deformation gradient)
    Pi_int = sum_e sum_q W(F_q) dV_q                            (stored energy, J)
    R_ai   = dPi_int / du_ai = sum_q P_iJ(F_q) dphi_a/dX_J dV_q (internal force, N)
    K_aibk = dR_ai / du_bk = sum_q dphi_a/dX_J A_iJkL(F_q) dphi_b/dX_L dV_q   (N/m)

with ``P`` and ``A = dP/dF`` from :class:`softgrip_env.materials.Yeoh`.

The tangent kernel never forms the 81-component ``A`` per point. For a law ``W(I1bar, J)`` it
splits (``G = F^-T``, ``a, a'`` and ``b, b'`` the first and second derivatives of ``W`` in
``I1bar`` and ``J``, ``D = dI1bar/dF = J^(-2/3) (2 F - (2/3) I1 G)``)::

    A_iJkL = D_iJ (a' D - (2/3) a G)_kL + G_iJ ((b' J^2 + b J) G - (4/3) a J^(-2/3) F)_kL
             + ((2/3) a J^(-2/3) I1 - b J) G_iL G_kJ + 2 a J^(-2/3) d_ik d_JL

and contracts each piece with the gradients. With the per-point ``(n_node, 3)`` arrays
``Wf = grad_X phi F^T`` and ``Wg = grad_X phi G^T`` (so ``grad_X phi D^T = al Wf + be Wg`` with
``al = 2 J^(-2/3)`` and ``be = -(2/3) J^(-2/3) I1``)::

    K_aibk = sum_q dV [ Z_q^T C_q Z_q ]_(ai)(bk)            Z = (Wf, Wg), C a symmetric 2x2
           + sum_q dV c_x Wg[a, k] Wg[b, i]                 c_x = (2/3) a J^(-2/3) I1 - b J
           + d_ik sum_q dV 2 a J^(-2/3) (grad phi_a . grad phi_b)
    C_ff = a' al^2,  C_fg = a' al be - (2/3) a al,  C_gg = a' be^2 - (2/3) a be + b' J^2 + b J

Each sum over the Gauss points is one batched ``numpy.matmul`` per element (81 x 54 x 81,
81 x 27 x 81 and 27 x 81 x 27), so there is no Python loop over elements or points (elements
are processed in chunks only to bound memory). The residual is ``R_ai = sum_q dV (a (al Wf +
be Wg) + b J Wg)_ai``. :func:`tangent_reference` builds the same matrices from the full
``A = dP/dF`` of the material; the tests check the two against each other and against finite
differences of the residual.

Selective integration. By default the isochoric part of ``W`` is integrated with the full
3 x 3 x 3 rule and the volumetric part ``U(J)`` with the reduced 2 x 2 x 2 rule (two point sets
in :class:`CellKernel`; each one uses the formulas above with the other part's derivatives set
to zero). With K0/mu0 = 50, full integration of ``U`` over-constrains the volume of the single
Q2 element across each 1 mm wall; the reduced rule imposes 8 instead of 27 volume constraints per
element (the classical selective-reduced remedy, akin to a discontinuous trilinear pressure) and
makes the default mesh converged in tip displacement (calibration/README.md, mesh convergence).

Assembly scatters element matrices straight into the CSR arrays of the *reduced* system (free
dofs only) through an index map computed once (``numpy.bincount`` over precomputed positions),
so no COO matrix is formed per iteration. Pressure and contact terms live on faces of elements,
so their entries are a subset of the element pattern and reuse it.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from scipy import sparse

from softgrip_env.materials import Yeoh, det_and_inverse_transpose

_CHUNK_ELEMENTS = 96
"""Elements per batch in the tangent kernel (bounds the work arrays to some tens of MB)."""


def assembly_threads() -> int:
    """Threads for the tangent kernel: ``SOFTGRIP_FEM_THREADS``, else ``OMP_NUM_THREADS``, else the
    number of cores (dimensionless count)."""
    for name in ("SOFTGRIP_FEM_THREADS", "OMP_NUM_THREADS"):
        value = os.environ.get(name)
        if value:
            try:
                n = int(value)
            except ValueError:
                n = 0
            if n >= 1:
                return n
            if name == "SOFTGRIP_FEM_THREADS":  # OMP_NUM_THREADS may hold an OpenMP list ("2,1"): skip it
                raise ValueError(f"{name}={value!r} is invalid: valid values are integers >= 1")
    return max(1, os.cpu_count() or 1)


def _sorted_unique(a: np.ndarray) -> np.ndarray:
    """Sorted unique values (a plain sort; numpy's hash-based unique is slow on 10^7 int64 keys)."""
    a = np.sort(a, kind="stable" if a.size < 2 else None)
    keep = np.empty(a.size, dtype=bool)
    keep[:1] = True
    np.not_equal(a[1:], a[:-1], out=keep[1:])
    return a[keep]


def vector_dofs(nodes: np.ndarray) -> np.ndarray:
    """Vector dof indices ``3 * node + component`` of node arrays, shape (..., 3 * n)."""
    nodes = np.asarray(nodes)
    return (3 * nodes[..., :, None] + np.arange(3)).reshape(*nodes.shape[:-1], 3 * nodes.shape[-1])


@dataclass(frozen=True, eq=False)
class SparsePattern:
    """CSR structure of the reduced (free-dof) tangent and the maps that fill it.

    Attributes:
        n_free: number of free dofs (dimensionless count).
        free_index: reduced index of every global dof, -1 for constrained ones.
        indptr, indices: CSR structure, rows and columns in reduced numbering.
        upper: positions in the CSR data of the entries with column >= row.
        upper_transpose: for each upper entry (i, j), the position of (j, i).
        upper_indptr, upper_indices: CSR structure of the upper triangle.
    """

    n_free: int
    free_index: np.ndarray
    indptr: np.ndarray
    indices: np.ndarray
    upper: np.ndarray
    upper_transpose: np.ndarray
    upper_indptr: np.ndarray
    upper_indices: np.ndarray
    _keys: np.ndarray

    @property
    def nnz(self) -> int:
        """Stored entries of the full reduced matrix (dimensionless count)."""
        return self.indices.size

    @classmethod
    def build(
        cls,
        element_dofs: np.ndarray,
        free_dofs: np.ndarray,
        n_dofs: int,
        extra_dofs: tuple[np.ndarray, ...] = (),
    ) -> SparsePattern:
        """Pattern of all element dof pairs between free dofs.

        Args:
            element_dofs: vector dofs of each element, (n_el, n_edof).
            free_dofs: free global dofs, sorted.
            n_dofs: number of global dofs (dimensionless count).
            extra_dofs: further coupled dof sets (pseudo-elements, e.g. contact pairs), each
                (n, m) with its own width m.
        """
        free_index = np.full(n_dofs, -1, dtype=np.int64)
        free_index[free_dofs] = np.arange(free_dofs.size)
        n = int(free_dofs.size)
        keys = []
        for block in (element_dofs, *extra_dofs):
            r = free_index[np.asarray(block)]
            ok = (r[:, :, None] >= 0) & (r[:, None, :] >= 0)
            keys.append((r[:, :, None] * n + r[:, None, :])[ok])
        ukeys = _sorted_unique(np.concatenate(keys))
        rows = ukeys // n
        cols = ukeys % n
        indptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=n))]).astype(np.int64)
        upper = np.nonzero(cols >= rows)[0]
        upper_t = np.searchsorted(ukeys, cols[upper] * n + rows[upper])
        up_rows = rows[upper]
        up_indptr = np.concatenate([[0], np.cumsum(np.bincount(up_rows, minlength=n))]).astype(np.int64)
        return cls(
            n_free=n,
            free_index=free_index,
            indptr=indptr,
            indices=cols.astype(np.int32),
            upper=upper,
            upper_transpose=upper_t,
            upper_indptr=up_indptr,
            upper_indices=cols[upper].astype(np.int32),
            _keys=ukeys,
        )

    def scatter_map(self, element_dofs: np.ndarray) -> np.ndarray:
        """CSR data position of each entry of element matrices (n_el, n_edof, n_edof).

        Returns:
            int32 array of that shape; -1 marks entries in constrained rows or columns.
        """
        r = self.free_index[element_dofs]
        n = self.n_free
        out = np.full((r.shape[0], r.shape[1], r.shape[1]), -1, dtype=np.int32)
        for lo in range(0, r.shape[0], 256):
            rr = r[lo : lo + 256]
            ok = (rr[:, :, None] >= 0) & (rr[:, None, :] >= 0)
            k = (rr[:, :, None] * n + rr[:, None, :])[ok]
            p = np.searchsorted(self._keys, k)
            if np.any(self._keys[np.minimum(p, self._keys.size - 1)] != k):
                raise RuntimeError("element entries outside the sparsity pattern")
            block = out[lo : lo + 256]
            block[ok] = p
        return out

    def matrix(self, data: np.ndarray) -> sparse.csr_matrix:
        """The full reduced matrix from CSR data."""
        return sparse.csr_matrix((data, self.indices, self.indptr), shape=(self.n_free, self.n_free))

    def upper_matrix(self, upper_data: np.ndarray) -> sparse.csr_matrix:
        """The upper-triangle CSR matrix from data in the upper pattern."""
        return sparse.csr_matrix((upper_data, self.upper_indices, self.upper_indptr), shape=(self.n_free, self.n_free))

    def symmetric_upper(self, data: np.ndarray) -> sparse.csr_matrix:
        """Upper triangle of the symmetric part (K + K^T)/2, as CSR."""
        sym = 0.5 * (data[self.upper] + data[self.upper_transpose])
        return sparse.csr_matrix((sym, self.upper_indices, self.upper_indptr), shape=(self.n_free, self.n_free))

    def asymmetry(self, data: np.ndarray) -> float:
        """max |K - K^T| / max |K| over the stored entries (dimensionless)."""
        scale = np.abs(data).max()
        return float(np.abs(data[self.upper] - data[self.upper_transpose]).max() / scale) if scale > 0 else 0.0


class Scatter:
    """Adds element vectors and matrices of one family (cells or faces) into global arrays.

    Attributes:
        element_dofs: vector dofs per element, (n, n_edof).
        position: CSR data position (full pattern) per element-matrix entry, (n, n_edof,
            n_edof); -1 marks entries in constrained rows or columns.
        position_upper: the same in the upper-triangle pattern; -1 also for entries below the
            diagonal (a symmetric global matrix is fully described by its upper triangle).
    """

    def __init__(self, pattern: SparsePattern, element_dofs: np.ndarray, n_dofs: int):
        self.pattern = pattern
        self.element_dofs = np.ascontiguousarray(element_dofs)
        self.n_dofs = n_dofs
        self.position = pattern.scatter_map(self.element_dofs)
        up_of_full = np.full(pattern.nnz, -1, dtype=np.int32)
        up_of_full[pattern.upper] = np.arange(pattern.upper.size, dtype=np.int32)
        self.position_upper = np.where(self.position >= 0, up_of_full[np.maximum(self.position, 0)], -1).astype(
            np.int32
        )
        self._cache = {}
        for key, pos in (("full", self.position), ("upper", self.position_upper)):
            flat = pos.ravel()
            valid = flat >= 0
            self._cache[key] = (valid, flat[valid])

    def vector(self, r_e: np.ndarray, rows: np.ndarray | None = None) -> np.ndarray:
        """Global vector from element vectors (n or len(rows), n_edof)."""
        dofs = self.element_dofs if rows is None else self.element_dofs[rows]
        return np.bincount(dofs.ravel(), weights=r_e.ravel(), minlength=self.n_dofs)

    def matrix_data(self, k_e: np.ndarray, rows: np.ndarray | None = None, *, upper: bool = False) -> np.ndarray:
        """CSR data from element matrices (n or len(rows), n_edof, n_edof).

        Args:
            k_e: element matrices (N/m).
            rows: which elements ``k_e`` belongs to (all when None).
            upper: fill the upper-triangle pattern instead of the full one.
        """
        size = self.pattern.upper.size if upper else self.pattern.nnz
        if rows is None:
            valid, pos = self._cache["upper" if upper else "full"]
        else:
            p = (self.position_upper if upper else self.position)[rows].ravel()
            valid = p >= 0
            pos = p[valid]
        return np.bincount(pos, weights=k_e.ravel()[valid], minlength=size)


def deformation_gradient(u_e: np.ndarray, grad: np.ndarray) -> np.ndarray:
    """F = I + sum_a u_a (x) grad phi_a at every point.

    Args:
        u_e: nodal displacements per element, (n, n_node_el, 3) (m).
        grad: shape-function gradients, (n, n_qp, n_node_el, 3) (1/m).

    Returns:
        (n, n_qp, 3, 3) (dimensionless).
    """
    return np.eye(3) + np.matmul(np.swapaxes(u_e, 1, 2)[:, None], grad)


def _invariants(material: Yeoh, F: np.ndarray):
    j, g = det_and_inverse_transpose(F)
    i1 = np.einsum("...ij,...ij->...", F, F)
    jm23 = np.cbrt(j) ** -2
    a, a2 = material.isochoric_derivatives_pa(jm23 * i1 - 3.0)
    b, b2 = material.volumetric_derivatives_pa(j)
    return j, g, i1, jm23, a, a2, b, b2


PARTS = ("all", "iso", "vol")
"""Which part of W a set of points integrates: all of it, the isochoric part, or the volumetric part."""


def _coefficients(material: Yeoh, F: np.ndarray, part: str):
    j, gm, i1, jm23, a, a2, b, b2 = _invariants(material, F)
    if part == "iso":
        b = np.zeros_like(b)
        b2 = np.zeros_like(b2)
    elif part == "vol":
        a = np.zeros_like(a)
        a2 = np.zeros_like(a2)
    return j, gm, i1, jm23, a, a2, b, b2


class _PointSet:
    """Gradients and weights of one quadrature rule, with the part of W it integrates."""

    def __init__(self, grad: np.ndarray, dv: np.ndarray, part: str):
        self.grad = np.ascontiguousarray(grad)
        self.dv = np.ascontiguousarray(dv)
        self.part = part
        ne, nq, nd, _ = grad.shape
        self.shape = (ne, nq, nd)
        # layout (e, a, (q, J)) for the residual and the isotropic tangent term
        self.g_rows = np.ascontiguousarray(grad.transpose(0, 2, 1, 3).reshape(ne, nd, nq * 3))


class CellKernel:
    """Internal force and tangent of all hexahedra of a mesh.

    With ``grad_vol`` and ``dv_vol`` the kernel integrates selectively: the isochoric part of W
    with the full rule (``grad``, ``dv``, 3 x 3 x 3 points) and the volumetric part with the
    reduced rule (2 x 2 x 2 points), which relieves the volumetric locking of displacement-only
    hexahedra in the thin walls of a nearly incompressible solid (see :mod:`softgrip_env.fem.mesh`).

    Args:
        grad: shape-function gradients, (n_el, n_qp, n_node_el, 3) (1/m).
        dv: volume weights, (n_el, n_qp) (m^3).
        grad_vol: gradients at the reduced points, or None for full integration of all of W.
        dv_vol: weights at the reduced points (m^3).
    """

    def __init__(
        self, grad: np.ndarray, dv: np.ndarray, grad_vol: np.ndarray | None = None, dv_vol: np.ndarray | None = None
    ):
        if grad_vol is None:
            self.point_sets = [_PointSet(grad, dv, "all")]
        else:
            self.point_sets = [_PointSet(grad, dv, "iso"), _PointSet(grad_vol, dv_vol, "vol")]
        ne, nq, nd, _ = grad.shape
        self.shape = (ne, nq, nd)

    @property
    def selective(self) -> bool:
        """True when the volumetric part is integrated with the reduced rule."""
        return len(self.point_sets) == 2

    def internal_force(self, material: Yeoh, u_e: np.ndarray):
        """Element forces (n_el, 3 n_node) (N), F at the full points (n_el, n_qp, 3, 3) and the
        smallest det F over all points (dimensionless)."""
        ne, _, nd = self.shape
        r = np.zeros((ne, 3 * nd))
        F_full, min_j = None, np.inf
        for ps in self.point_sets:
            F = deformation_gradient(u_e, ps.grad)
            j, gm, i1, jm23, a, a2, b, b2 = _coefficients(material, F, ps.part)
            # P = a J^(-2/3) (2 F - (2/3) I1 G) + b J G, then R_ai = sum_q P_iJ dphi_a/dX_J dV
            ca = (a * jm23)[..., None, None]
            cg = (b * j - (2.0 / 3.0) * a * jm23 * i1)[..., None, None]
            P = 2.0 * ca * F + cg * gm
            nq = ps.shape[1]
            wp = (P * ps.dv[..., None, None]).swapaxes(2, 3).reshape(ne, nq * 3, 3)
            r += np.matmul(ps.g_rows, wp).reshape(ne, 3 * nd)
            min_j = min(min_j, float(j.min()))
            if F_full is None:
                F_full = F
        return r, F_full, min_j

    def tangent_and_force(self, material: Yeoh, u_e: np.ndarray):
        """Element tangents (n_el, 3n, 3n) (N/m), forces (n_el, 3n) (N), F at the full points
        (n_el, n_qp, 3, 3) and the smallest det F over all points."""
        ne, nq, nd = self.shape
        k_out = np.empty((ne, 3 * nd, 3 * nd))
        r_out = np.empty((ne, 3 * nd))
        F_out = np.empty((ne, nq, 3, 3))
        slices = [slice(lo, min(lo + _CHUNK_ELEMENTS, ne)) for lo in range(0, ne, _CHUNK_ELEMENTS)]

        def work(sl: slice) -> float:
            # each chunk writes only its own rows, so chunks can run in parallel threads
            # (numpy releases the GIL in the array operations)
            mj = np.inf
            for ips, ps in enumerate(self.point_sets):
                k, r, F, j_min = _tangent_chunk(material, ps, sl, u_e[sl])
                if ips == 0:
                    k_out[sl], r_out[sl], F_out[sl] = k, r, F
                else:
                    k_out[sl] += k
                    r_out[sl] += r
                mj = min(mj, j_min)
            return mj

        n_threads = assembly_threads()
        if n_threads > 1 and len(slices) > 1:
            with ThreadPoolExecutor(max_workers=n_threads) as pool:
                min_j = min(pool.map(work, slices))
        else:
            min_j = min(work(sl) for sl in slices)
        return k_out, r_out, F_out, float(min_j)


def _tangent_chunk(material: Yeoh, ps: _PointSet, sl: slice, u_e: np.ndarray):
    g, w = ps.grad[sl], ps.dv[sl]
    n, nq, nd, _ = g.shape
    F = deformation_gradient(u_e, g)
    j, gm, i1, jm23, a, a2, b, b2 = _coefficients(material, F, ps.part)
    wf = np.matmul(g, np.swapaxes(F, -1, -2))  # (n, q, a, i) = grad phi_a . F_i
    wg = np.matmul(g, np.swapaxes(gm, -1, -2))
    al = 2.0 * jm23
    be = -(2.0 / 3.0) * jm23 * i1
    # residual: P = a D + b J G  ->  grad phi P^T = a (al Wf + be Wg) + b J Wg
    cf = (a * al * w)[..., None, None]
    cg = ((a * be + b * j) * w)[..., None, None]
    r = (cf * wf + cg * wg).sum(axis=1).reshape(n, 3 * nd)
    c_ff = a2 * al * al
    c_fg = a2 * al * be - (2.0 / 3.0) * a * al
    c_gg = a2 * be * be - (2.0 / 3.0) * a * be + b2 * j * j + b * j
    wf2 = wf.reshape(n, nq, 3 * nd)
    wg2 = wg.reshape(n, nq, 3 * nd)
    if ps.part == "vol":
        k = np.matmul(np.swapaxes(wg2 * (c_gg * w)[..., None], 1, 2), wg2)
    else:
        z = np.concatenate([wf2, wg2], axis=1)  # (n, 2q, 3nd)
        zc = np.concatenate(
            [
                (c_ff * w)[..., None] * wf2 + (c_fg * w)[..., None] * wg2,
                (c_fg * w)[..., None] * wf2 + (c_gg * w)[..., None] * wg2,
            ],
            axis=1,
        )
        k = np.matmul(np.swapaxes(z, 1, 2), zc)  # (n, (a,i), (b,k))
    cx = ((2.0 / 3.0) * a * jm23 * i1 - b * j) * w
    q = np.matmul(np.swapaxes(wg2 * cx[..., None], 1, 2), wg2)  # [(a,k),(b,i)]
    k += q.reshape(n, nd, 3, nd, 3).transpose(0, 1, 4, 3, 2).reshape(n, 3 * nd, 3 * nd)
    if ps.part != "vol":
        # isotropic part: 2 a J^(-2/3) d_ik grad phi_a . grad phi_b
        ci = (2.0 * a * jm23 * w)[..., None, None]
        gw = (g * ci).transpose(0, 1, 3, 2).reshape(n, nq * 3, nd)
        lap = np.matmul(ps.g_rows[sl], gw)  # (n, a, b)
        k4 = k.reshape(n, nd, 3, nd, 3)
        for c in range(3):
            k4[:, :, c, :, c] += lap
    return k, r, F, float(j.min())


def cauchy_stress_at_points(
    material: Yeoh, u_e: np.ndarray, kernel: CellKernel, vol_to_full: np.ndarray | None = None
) -> np.ndarray:
    """Cauchy stress at the full Gauss points (n_el, n_qp, 3, 3) (Pa), consistent with the kernel.

    With selective integration the isochoric stress comes from the full points and the pressure
    ``dU/dJ`` from the reduced points, interpolated to the full points with ``vol_to_full``
    (n_qp_full, n_qp_reduced).
    """
    full = kernel.point_sets[0]
    F = deformation_gradient(u_e, full.grad)
    j, gm, i1, jm23, a, a2, b, b2 = _coefficients(material, F, full.part)
    D = jm23[..., None, None] * (2.0 * F - (2.0 / 3.0) * i1[..., None, None] * gm)
    sigma = np.einsum("...iJ,...kJ->...ik", a[..., None, None] * D, F) / j[..., None, None]
    if kernel.selective:
        red = kernel.point_sets[1]
        Fv = deformation_gradient(u_e, red.grad)
        jv, _ = det_and_inverse_transpose(Fv)
        bv, _ = material.volumetric_derivatives_pa(jv)
        p = np.einsum("qr,er->eq", vol_to_full, bv)
    else:
        p = b
    return sigma + p[..., None, None] * np.eye(3)


def tangent_reference(material: Yeoh, u_e: np.ndarray, grad: np.ndarray, dv: np.ndarray) -> np.ndarray:
    """Element tangents from the full material tangent ``A = dP/dF`` (slow; for tests).

    Returns:
        (n_el, 3n, 3n) (N/m), rows and columns ordered (node, component).
    """
    ne, nq, nd, _ = grad.shape
    F = deformation_gradient(u_e, grad)
    A = material.tangent_pa(F)
    k = np.einsum("eqaJ,eqiJkL,eqbL,eq->eaibk", grad, A, grad, dv, optimize=True)
    return k.reshape(ne, 3 * nd, 3 * nd)


def strain_energy_j(material: Yeoh, u_e: np.ndarray, grad: np.ndarray, dv: np.ndarray) -> float:
    """Stored energy of the (half) body (J)."""
    F = deformation_gradient(u_e, grad)
    return float(np.sum(material.strain_energy_density_j_m3(F) * dv))
