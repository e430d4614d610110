"""Follower pressure on the chamber faces and its consistent load stiffness.

The chamber pressure ``p`` (Pa, gauge) pushes on the current faces: the traction on the silicone
is ``-p n da`` with ``n`` the current normal pointing out of the silicone (into the chamber).
Pulled back with Nanson's formula ``n da = J F^-T N dA0`` (``N`` the reference normal)::

    f_ext,ai = -p sum_q phi_a m_i dA0,     m = J F^-T N                          (N)

The residual is ``R = f_int - f_ext``, so the pressure adds ``+p phi_a m_i dA0``. With
``G = F^-T``, ``g = G N`` and ``h_b = G grad_X phi_b``, the derivative of the cofactor,
``d(J G_iJ)/dF_kL = J (G_iJ G_kL - G_iL G_kJ)``, gives the load stiffness::

    dR_ai/du_bk = p sum_q phi_a J (g_i h_bk - h_bi g_k) dA0                      (N/m)

F is evaluated at the face points from the owning element's nodes; its tangential part, which
alone enters ``m``, depends only on the face's nodes. For a node off the face ``grad phi_b`` is
normal to it there, so ``h_b`` is parallel to ``g`` and its stiffness term vanishes: forces and
stiffness are assembled over the face's nodes only (9 of the 27 of a Q2 element).

The chamber is closed (the inlet is not modelled, and the symmetry plane closes the half model),
so the load is conservative, with potential ``-p V_chamber``, and its assembled stiffness is
symmetric on the free dofs (checked to round-off in the tests).

The finger's own weight is a dead body force ``rho g`` with nodal forces
``f_a = integral rho g phi_a dV`` (:func:`gravity_load`), potential ``-f . u``.
"""

from __future__ import annotations

import numpy as np

from softgrip_env.fem.assembly import deformation_gradient
from softgrip_env.fem.mesh import FacetSet, FingerMesh


def _face_kinematics(faces: FacetSet, u_nodes: np.ndarray):
    u_e = u_nodes[faces.dofs]  # (nf, nd, 3)
    F = deformation_gradient(u_e, faces.grad)  # (nf, nq, 3, 3)
    j = np.linalg.det(F)
    g_mat = np.swapaxes(np.linalg.inv(F), -1, -2)  # F^-T
    g = np.einsum("fqij,fqj->fqi", g_mat, faces.normal)
    return F, j, g_mat, g


def pressure_force(faces: FacetSet, u_nodes: np.ndarray, pressure_pa: float) -> np.ndarray:
    """Residual contribution ``-f_ext`` of the follower pressure per face, (n_faces, 3 n_face_nodes)
    (N), ordered like ``faces.face_dofs``.

    Args:
        faces: the chamber faces.
        u_nodes: nodal displacements, (n_nodes, 3) (m).
        pressure_pa: chamber gauge pressure (Pa).
    """
    _, j, _, g = _face_kinematics(faces, u_nodes)
    m = (j * faces.da)[..., None] * g  # (nf, nq, 3)
    r = np.einsum("fqa,fqi->fai", faces.phi_face, m) * pressure_pa
    return r.reshape(r.shape[0], -1)


def pressure_force_and_stiffness(
    faces: FacetSet, u_nodes: np.ndarray, pressure_pa: float
) -> tuple[np.ndarray, np.ndarray]:
    """Residual contribution and its derivative, per face.

    Returns:
        ``(r_f, k_f)`` of shapes (n_faces, 3 m) (N) and (n_faces, 3 m, 3 m) (N/m), over the m
        nodes of each face (``faces.face_dofs``).
    """
    _, j, g_mat, g = _face_kinematics(faces, u_nodes)
    nf, nq, nd = faces.phi_face.shape
    w = j * faces.da  # (nf, nq)
    m = w[..., None] * g
    r = (np.einsum("fqa,fqi->fai", faces.phi_face, m) * pressure_pa).reshape(nf, 3 * nd)
    h = np.einsum("fqkl,fqbl->fqbk", g_mat, faces.grad_face)  # (nf, nq, m, 3)
    pw = faces.phi_face * (pressure_pa * w)[..., None]  # (nf, nq, m)
    # K[a, i, b, k] = sum_q pw_a (g_i h_bk - h_bi g_k)
    t1 = np.einsum("fqa,fqi,fqbk->faibk", pw, g, h, optimize=True)
    k = t1 - t1.transpose(0, 1, 4, 3, 2)
    return r, k.reshape(nf, 3 * nd, 3 * nd)


def chamber_volume_m3(faces: FacetSet, u_nodes: np.ndarray) -> float:
    """Current volume of the (half) chamber, ``-(1/3) sum x . n da`` over its faces (m^3).

    The normals point out of the silicone, i.e. into the chamber, hence the sign. The symmetry
    plane closes the surface and contributes nothing (``x . n = y = 0`` there).
    """
    _, j, _, g = _face_kinematics(faces, u_nodes)
    x = faces.x_ref + np.einsum("fqa,fai->fqi", faces.phi, u_nodes[faces.dofs])
    return float(-np.sum(np.einsum("fqi,fqi->fq", x, g) * j * faces.da) / 3.0)


def gravity_load(mesh: FingerMesh, density_kg_m3: float, gravity_m_s2: np.ndarray) -> np.ndarray:
    """Consistent nodal body-force load on every dof of the half model, (n_dofs,) (N).

    Args:
        mesh: the half-model mesh.
        density_kg_m3: mass density (kg/m^3), > 0.
        gravity_m_s2: gravitational acceleration in the finger frame, (3,) (m/s^2).
    """
    if not density_kg_m3 > 0:
        raise ValueError(f"density_kg_m3={density_kg_m3!r} is invalid: valid range is > 0")
    g = np.asarray(gravity_m_s2, dtype=float).reshape(3)
    from skfem import CellBasis  # the fem extra

    from softgrip_env.fem.mesh import INTORDER, _element_class  # scikit-fem is loaded lazily

    basis = CellBasis(mesh.skfem_mesh, _element_class(mesh.element)(), intorder=INTORDER)
    # integral of phi_a over each element: the shape-function values times the Gauss weights
    phi = np.stack([np.asarray(basis.basis[a][0]) for a in range(basis.Nbfun)], axis=-1)  # (nel, nq, nd)
    w_e = np.einsum("eqa,eq->ea", phi, np.asarray(basis.dx))  # (nel, nd) (m^3)
    f = np.zeros((mesh.n_nodes, 3))
    np.add.at(f, mesh.element_nodes, density_kg_m3 * w_e[..., None] * g)
    return f.reshape(-1)
