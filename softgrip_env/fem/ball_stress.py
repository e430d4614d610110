"""Stress in the steel ball: a linear elastic sphere loaded by the fingers' contact tractions.

The finger FEM treats the ball as rigid (steel is some 30,000 times stiffer than the silicone),
so it yields the tractions the fingers put on the ball but no stress inside it. The paper
reports the ball's von Mises stress (Jo & Ngu 2024), so this module solves the ball itself:

* a sphere of the ball's radius, quadratic tetrahedra (scikit-fem ``MeshTet.init_ball``,
  refined ``nrefs`` times, its boundary nodes on the sphere), linear elasticity, small strain,
  steel E = 200 GPa, nu = 0.3;
* the loads: the contact tractions of the finger FEM at its skin Gauss points, reversed (what
  the finger pushes on the ball), each a point force ``-t dA0`` at its current contact point,
  mirrored across the finger's symmetry plane and rotated to each of the n fingers, applied
  as consistent nodal loads of the quadratic shape functions at that point (moved radially just
  inside the faceted mesh surface, less than 1 % of R);
* the support: ``"bonded"`` (the static-ball case, the ball bonded to the base plate) clamps
  the nodes of a small cap at the bottom (within ``bond_radius_m`` of the lowest point);
  ``"contact"`` (the free ball) applies the base plate's force on the lowest node and the
  weight as a body force, and removes the rigid-body modes with a minimal 3-2-1 support whose
  reactions are checked to vanish (the loads are in equilibrium from the finger FEM).

Reported, as the paper reports them: the maximum of the node-averaged von Mises field (each
element's mean stress tensor averaged over the elements around a vertex, von Mises of that) and
its node average; also the
volume average and the ball's mean nodal displacement (its deformation part of the "average
displacement"). The peak under a finger's contact patch depends on how finely the ball mesh
resolves the patch (a few mm across at these loads); the node average does not.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

STEEL_YOUNGS_MODULUS_PA = 200e9
"""Young's modulus of the steel ball (Pa)."""

STEEL_POISSON_RATIO = 0.3
"""Poisson's ratio of the steel ball (dimensionless)."""


@dataclass(frozen=True)
class BallStress:
    """Stress and deformation of the elastic ball (SI).

    Attributes:
        vm_max_pa: maximum of the node-averaged von Mises stress (Pa).
        vm_node_avg_pa: mean of the node-averaged von Mises stress over the nodes (Pa).
        vm_volume_avg_pa: volume average of the element von Mises stress (Pa).
        disp_avg_m: mean nodal displacement magnitude (m), relative to the support.
        n_nodes: nodes of the ball mesh (dimensionless count).
        reaction_n: force carried by the support (3,) (N); for ``"contact"`` it measures how far
            the loads are from equilibrium.
    """

    vm_max_pa: float
    vm_node_avg_pa: float
    vm_volume_avg_pa: float
    disp_avg_m: float
    n_nodes: int
    reaction_n: np.ndarray


def _check(name: str, value: float, lo: float = 0.0) -> None:
    if isinstance(value, bool) or not (np.isfinite(value) and value > lo):
        raise ValueError(f"{name}={value!r} is invalid: valid range is ({lo}, inf)")


def solve_ball_stress(
    radius_m: float,
    points_m: np.ndarray,
    forces_n: np.ndarray,
    *,
    support: str = "bonded",
    plate_force_n: float = 0.0,
    weight_n: float = 0.0,
    nrefs: int = 3,
    bond_radius_m: float | None = None,
    youngs_pa: float = STEEL_YOUNGS_MODULUS_PA,
    poisson: float = STEEL_POISSON_RATIO,
) -> BallStress:
    """Solve the elastic ball under point forces on its surface.

    Args:
        radius_m: ball radius (m).
        points_m: load points relative to the ball centre, (n, 3) (m), z up.
        forces_n: forces on the ball at those points, (n, 3) (N).
        support: ``"bonded"`` (bottom cap clamped) or ``"contact"`` (plate force at the bottom).
        plate_force_n: with ``"contact"``, the base plate's upward force on the ball (N).
        weight_n: with ``"contact"``, the ball's weight, applied as a uniform body force (N).
        nrefs: refinements of the ball mesh (3: 4,096 tetrahedra; 4: 32,768).
        bond_radius_m: radius of the clamped cap for ``"bonded"`` (m); default R / 5.
        youngs_pa: Young's modulus (Pa).
        poisson: Poisson's ratio (dimensionless).

    Raises:
        ValueError: invalid arguments, named.
    """
    from skfem import Basis, ElementTetP2, ElementVector, LinearForm, MeshTet, asm, condense  # the fem extra
    from skfem.models.elasticity import lame_parameters, linear_elasticity  # the fem extra

    _check("radius_m", radius_m)
    _check("youngs_pa", youngs_pa)
    if isinstance(poisson, bool) or not (np.isfinite(poisson) and 0.0 <= poisson < 0.5):
        raise ValueError(f"poisson={poisson!r} is invalid: valid range is [0, 0.5)")
    if support not in ("bonded", "contact"):
        raise ValueError(f"support={support!r} is invalid: valid values are ('bonded', 'contact')")
    if not (isinstance(nrefs, int) and not isinstance(nrefs, bool) and 1 <= nrefs <= 5):
        raise ValueError(f"nrefs={nrefs!r} is invalid: valid range is integers 1..5")
    pts = np.asarray(points_m, dtype=float).reshape(-1, 3)
    frc = np.asarray(forces_n, dtype=float).reshape(-1, 3)
    if pts.shape != frc.shape or not (np.all(np.isfinite(pts)) and np.all(np.isfinite(frc))):
        raise ValueError("points_m and forces_n must be finite arrays of the same shape (n, 3)")

    mesh = MeshTet.init_ball(nrefs=nrefs).scaled(radius_m)
    basis = Basis(mesh, ElementVector(ElementTetP2()), intorder=2)  # exact for the P2 stiffness
    lam, mu = lame_parameters(youngs_pa, poisson)
    K = asm(linear_elasticity(lam, mu), basis)
    f = np.zeros(basis.N)
    if pts.shape[0]:
        # move the points radially inside the faceted surface (boundary facet centroids lie
        # deepest: 0.6 % of R below the sphere at nrefs 3, 0.15 % at nrefs 4)
        bf = mesh.facets[:, mesh.boundary_facets()]
        depth = np.linalg.norm(mesh.p[:, bf].mean(axis=1), axis=0).min() / radius_m
        inside = pts / np.maximum(np.linalg.norm(pts, axis=1, keepdims=True) / radius_m, 1e-12) * (0.999 * depth)
        P = basis.probes(inside.T).tocsr()  # (3 n, N): component-major rows
        n = pts.shape[0]
        for c in range(3):
            f += P[c * n : (c + 1) * n].T @ frc[:, c]
    dofs = basis.nodal_dofs  # (3, n_nodes)
    x_nodes = mesh.p
    bottom = int(np.argmin(x_nodes[2]))
    if support == "bonded":
        r_bond = radius_m / 5 if bond_radius_m is None else bond_radius_m
        _check("bond_radius_m", r_bond)
        near = np.linalg.norm(basis.doflocs - x_nodes[:, [bottom]], axis=0) <= r_bond
        fixed = np.nonzero(near)[0]
    else:
        if isinstance(plate_force_n, bool) or not (np.isfinite(plate_force_n) and plate_force_n >= 0):
            raise ValueError(f"plate_force_n={plate_force_n!r} is invalid: valid range is [0, inf)")
        if isinstance(weight_n, bool) or not (np.isfinite(weight_n) and weight_n >= 0):
            raise ValueError(f"weight_n={weight_n!r} is invalid: valid range is [0, inf)")
        f[dofs[2, bottom]] += plate_force_n
        if weight_n:
            volume = 4.0 / 3.0 * np.pi * radius_m**3

            @LinearForm
            def body(v, w):
                return -weight_n / volume * v[2]

            f += asm(body, basis)
        # 3-2-1 support: the bottom node in x, y, z; the top node in x, y; an equator node in y
        top = int(np.argmax(x_nodes[2]))
        east = int(np.argmax(x_nodes[0]))
        fixed = np.array([dofs[0, bottom], dofs[1, bottom], dofs[2, bottom], dofs[0, top], dofs[1, top], dofs[1, east]])
    # the FEM's solver side (scikit-fem, the fem extra) loads only when used
    from softgrip_env.fem.linear_solvers import make_linear_solver

    u = np.zeros(basis.N)
    k_free, f_free = condense(K, f, D=fixed)[:2]
    linear = make_linear_solver("auto")
    try:
        u_free = linear.solve(k_free.tocsr(), f_free, symmetric_upper=False)
    finally:
        linear.release()
    free = np.setdiff1d(np.arange(basis.N), fixed)
    u[free] = u_free
    reaction = K @ u - f
    react = np.array([reaction[fixed][np.isin(fixed, dofs[c])].sum() for c in range(3)])
    vm_nodes, vm_vol = _von_mises(mesh, basis, u, lam, mu)
    disp = np.linalg.norm(u[dofs].T, axis=1)
    return BallStress(
        vm_max_pa=float(vm_nodes.max()),
        vm_node_avg_pa=float(vm_nodes.mean()),
        vm_volume_avg_pa=vm_vol,
        disp_avg_m=float(disp.mean()),
        n_nodes=int(x_nodes.shape[1]),
        reaction_n=react,
    )


def _von_mises(mesh, basis, u: np.ndarray, lam: float, mu: float) -> tuple[np.ndarray, float]:
    """Node-averaged von Mises (P1 projection at the mesh vertices) and the volume average (Pa)."""
    from skfem import Basis, ElementTetP1  # the fem extra

    grad = basis.interpolate(u).grad  # (3, 3, nel, nq): d u_i / d x_j
    eps = 0.5 * (grad + np.swapaxes(grad, 0, 1))
    tr = np.einsum("iiek->ek", eps)
    sig = 2 * mu * eps + lam * tr[None, None] * np.eye(3)[:, :, None, None]
    s = sig - np.einsum("iiek->ek", sig)[None, None] / 3.0 * np.eye(3)[:, :, None, None]
    vm_q = np.sqrt(1.5 * np.einsum("ijek,ijek->ek", s, s))  # (nel, nq)
    dx = basis.dx
    vol_avg = float(np.sum(vm_q * dx) / np.sum(dx))
    # node average: element-mean stress tensors averaged over the elements around each vertex
    sig_e = np.einsum("ijek,ek->eij", sig, dx) / dx.sum(axis=1)[:, None, None]
    p1 = Basis(mesh, ElementTetP1())
    t = p1.element_dofs  # (4, nel)
    count = np.bincount(t.ravel(), minlength=mesh.p.shape[1]).astype(float)
    nodal = np.zeros((mesh.p.shape[1], 3, 3))
    for k in range(t.shape[0]):
        np.add.at(nodal, t[k], sig_e)
    nodal /= count[:, None, None]
    dev = nodal - np.trace(nodal, axis1=1, axis2=2)[:, None, None] / 3.0 * np.eye(3)
    return np.sqrt(1.5 * np.einsum("nij,nij->n", dev, dev)), vol_avg


def ball_loads_from_contact(gripper, faces, contact, ball_rise_m: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The fingers' point loads on the ball from one finger's half-model contact state.

    The half model's contact tractions (on the finger) are reversed, mirrored across the finger's
    symmetry plane and rotated to each of the gripper's fingers.

    Args:
        gripper: the :class:`~softgrip_env.geometry.gripper.GripperGeometry`.
        faces: the outer faces the contact was evaluated on.
        contact: the converged :class:`~softgrip_env.fem.contact.ContactEval` (with tractions).
        ball_rise_m: the free ball's vertical displacement (m).

    Returns:
        ``(points_m, forces_n)`` relative to the ball centre, in the gripper frame (z up), (n, 3).
    """
    act = contact.pressure_pa > 0
    centre = gripper.ball_offset_in_finger_frame_m() + np.array([0.0, 0.0, ball_rise_m])
    p_half = contact.x_m[act] - centre
    f_half = -contact.traction_pa[act] * faces.da[act][:, None]
    mirror = np.array([1.0, -1.0, 1.0])
    p_f = np.concatenate([p_half, p_half * mirror])
    f_f = np.concatenate([f_half, f_half * mirror])
    pts, frc = [], []
    for i in range(gripper.n_fingers):
        rot = gripper.finger_rotation(i)
        pts.append(p_f @ rot.T)
        frc.append(f_f @ rot.T)
    return np.concatenate(pts), np.concatenate(frc)
