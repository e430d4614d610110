"""Plane-strain FEM of the fluid-filled semi-cylindrical fingertip pressed on a rigid flat plate.

An independent check of :mod:`softgrip_env.analytical.fluid_finger` (Subramaniam and Marappan 2014):
the same finger cross-section, but with a thick hyperelastic wall instead of a
membrane, and with the statics left to the finite elements instead of the paper's force balance.
SI units throughout (m, N, Pa); forces are per unit length of finger (N/m), as in the paper.

Model
-----
* Domain: one quarter of the cross-section (symmetry about the vertical axis), the wall annulus
  ``R - t/2 <= r <= R + t/2``, ``-90 deg <= theta <= 0`` (``theta`` from the horizontal cover line,
  the cover at ``y = 0``). Structured mesh of ``n_radial x n_theta`` biquadratic quadrilaterals
  (scikit-fem ``ElementQuad2`` on a ``MeshQuad2``, 3 x 3 Gauss points), isoparametric, so the wall
  surfaces are smooth quadratic arcs; the angular size grows from the bottom (where the contact
  forms) to the cover by ``bottom_refinement``.
* Boundary conditions: the wall end at the cover (``theta = 0``) is clamped (bonded to the rigid
  cover); ``u_x = 0`` on the symmetry axis (``theta = -90 deg``).
* Wall: total-Lagrangian hyperelasticity with the project's :class:`~softgrip_env.materials.Yeoh`
  law in plane strain (``F33 = 1``). Energy ``Pi_w(u) = int W(F) dA0``; internal force
  ``f_a = int P : grad(N_a) dA0``; tangent ``K_ab = int grad(N_a) : A : grad(N_b) dA0`` with
  ``P = dW/dF`` and ``A = dP/dF`` taken from the in-plane block of the 3D tensors.
* Fluid: incompressible, as a constraint on the area it encloses. The cavity is bounded by the
  inner wall surface, the cover and the symmetry axis; the last two contribute nothing to
  ``A = 1/2 closed-integral (x dy - y dx)`` (there ``x = 0`` or ``y = 0``, and the wall's end points
  stay on them), so with ``x = X + u`` on the inner surface and ``T`` its unit tangent in the
  reference configuration (counter-clockwise about the cavity)::

      A(u)   = 1/2 int (x cross F T) dS0
      dA/du_a = 1/2 int (N_a cross F T + x cross dN_a/dS0) dS0
      d2A/du_a du_b = 1/2 int (N_a cross dN_b/dS0 + N_b cross dN_a/dS0) dS0

  exact for the discrete geometry (``x cross F T`` is a polynomial integrated by Gauss points).
* Initial pressure: a prescribed gauge pressure ``p1`` does the conservative work ``p1 A(u)``:
  ``R = f_int - p1 dA/du = 0`` (tangent ``K - p1 d2A/du2``), solved in pressure increments. The
  enclosed area of that state, ``A1``, is the fluid's from then on.
* Loading: the rigid plate ``y = y_touch + b`` rises by the vertical deflection ``b`` from the lowest
  outer-surface point of the inflated state (equivalent to the cover moving down by ``b``). The fluid
  pressure ``p`` becomes the Lagrange multiplier of ``A(u) = A1``; the plate is a penalty on the
  penetration ``d = y_plate - y`` of the outer surface: contact pressure ``k s(d)``, with ``s`` the
  softplus ``d0 ln(1 + exp(d / d0))``, i.e. ``<d>_+`` rounded over ``d0`` (2e-9 m by default) so that
  Newton does not cycle on points entering and leaving the contact; its potential ``Pi_c`` has the
  gradient ``-int k s(d) dy/du dS0``. Stationarity of
  ``Pi_w + Pi_c - p (A - A1)`` gives the symmetric saddle-point (KKT) system::

      [ K + K_c - p d2A   -dA/du ] [du]     [ f_int + f_c - p dA/du ]
      [ -dA/du^T             0   ] [dp] = - [ A1 - A(u)            ]

  solved by Newton's method with sparse LU (``scipy.sparse.linalg.splu``), a backtracking line
  search on the residual norm and adaptive deflection steps (halved when Newton fails, grown after
  quick convergence). The deflection is prescribed, not the load: the contact is then stable at
  every step, and the load ``W`` (both halves) is the plate reaction ``2 int k s(d) dS0``.
* Outputs per converged step: ``b``, ``W``, the semi contact width ``w`` (edge where the contact
  pressure falls below 1 % of its peak, located on 10 samples of the outer surface per element), the
  fluid pressure ``p`` and the enclosed area.

Assembly is vectorised numpy over all elements and Gauss points at once (einsum kernels on the
basis gradients scikit-fem provides, then one COO scatter); there is no Python loop over elements.
The mesh is small (about 10^3 unknowns), so SuperLU is fast.

Newton's method is written out here rather than taken from ``scipy.optimize``: the scipy root
finders for systems work with dense Jacobians, whereas this one is sparse and saddle-shaped. Failure
to converge raises :class:`FEMConvergenceError`, never returns a number.

Material default: a neo-Hookean Yeoh (``C20 = C30 = 0``, initial Poisson ratio 0.49) whose
plane-strain wall modulus ``E' = E0 / (1 - nu0^2) = 4 C10 / (1 - nu0)`` is 1 MPa, the analytical
model's default ``E`` (:func:`yeoh_with_plane_strain_modulus`). A long finger's wall
stretches in plane strain, so ``E'`` is the modulus the membrane law ``Ft = t E dl / l`` stands for;
matching it makes the wall stretch stiffness the same in both models, so that they differ only in
the membrane idealisation (no bending stiffness, no thickness) and in the force balance.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from softgrip_env.materials import Yeoh
from softgrip_env.units import MM

DEFAULT_POISSON_RATIO = 0.49
"""Initial Poisson ratio of the default wall material (dimensionless), as the project's 3D FEM uses."""

DEFAULT_PLANE_STRAIN_MODULUS_PA = 1.0e6
"""Plane-strain modulus of the default wall (Pa): the analytical fingertip model's default ``E``."""


class FEMConvergenceError(RuntimeError):
    """The Newton solve of the plane-strain fingertip failed, even with the smallest allowed step."""


def yeoh_with_plane_strain_modulus(modulus_pa: float, *, poisson_ratio: float = DEFAULT_POISSON_RATIO) -> Yeoh:
    """Neo-Hookean Yeoh solid whose initial plane-strain modulus ``E / (1 - nu^2)`` is given.

    Args:
        modulus_pa: plane-strain modulus ``E' = 2 mu0 / (1 - nu0)`` (Pa), > 0.
        poisson_ratio: initial Poisson ratio ``nu0`` (dimensionless), in (-1, 0.5).

    Returns:
        ``Yeoh`` with ``C10 = E' (1 - nu0) / 4``, ``C20 = C30 = 0`` and ``D1`` from ``nu0``.
    """
    if not (math.isfinite(modulus_pa) and modulus_pa > 0.0):
        raise ValueError(f"modulus_pa={modulus_pa!r} is outside the valid range (0, inf)")
    return Yeoh.from_poisson_ratio(c10_pa=0.25 * modulus_pa * (1.0 - poisson_ratio), poisson_ratio=poisson_ratio)


def plane_strain_modulus_pa(material: Yeoh) -> float:
    """Initial plane-strain modulus ``E0 / (1 - nu0^2)`` of a material (Pa).

    Args:
        material: the wall material.

    Returns:
        The modulus for in-plane uniaxial stress with no out-of-plane strain (Pa).
    """
    nu = material.initial_poisson_ratio
    return material.initial_youngs_modulus_pa / (1.0 - nu * nu)


def _default_material() -> Yeoh:
    return yeoh_with_plane_strain_modulus(DEFAULT_PLANE_STRAIN_MODULUS_PA)


@dataclasses.dataclass(frozen=True, kw_only=True)
class PlaneStrainFingertipConfig:
    """Geometry, material, mesh and solver settings of the plane-strain fingertip FEM.

    Attributes:
        radius_m: mean wall radius ``R`` (m).
        wall_thickness_m: wall thickness ``t`` (m), in ``(0, radius_m)``.
        material: wall material (Yeoh, SI); default has plane-strain modulus 1 MPa.
        n_theta: elements along the quarter arc (count), >= 4.
        n_radial: elements across the wall (count), >= 1.
        bottom_refinement: ratio of the angular element size at the cover to that at the bottom,
            where the contact forms (dimensionless), >= 1; sizes vary linearly in between.
        contact_stiffness_pa_per_m: plate penalty ``k`` (Pa/m); None gives ``1000 E' n_radial / t``
            (penetration about 5e-8 m at the contact pressures of the default load range).
        contact_smoothing_m: smoothing length ``d0`` of the penalty (m); None gives ``0.002 E' / k``,
            the penetration at a contact pressure of 0.002 E' (2e-9 m by default).
        initial_deflection_step_m: first plate step, grown by 1.5 after quick convergence (m).
        max_deflection_step_m: largest plate step between solutions (m), > 0.
        min_deflection_step_m: smallest plate step before giving up (m), in (0, max step].
        n_pressure_steps: initial increments of the inflation (count), >= 1.
        max_newton_iterations: Newton iterations allowed per step (count), >= 1.
    """

    radius_m: float = 10.0 * MM
    wall_thickness_m: float = 2.0 * MM
    material: Yeoh = dataclasses.field(default_factory=_default_material)
    n_theta: int = 48
    n_radial: int = 2
    bottom_refinement: float = 3.0
    contact_stiffness_pa_per_m: float | None = None
    contact_smoothing_m: float | None = None
    initial_deflection_step_m: float = 0.01 * MM
    max_deflection_step_m: float = 0.1 * MM
    min_deflection_step_m: float = 1e-4 * MM
    n_pressure_steps: int = 4
    max_newton_iterations: int = 25

    def __post_init__(self) -> None:
        positive = (
            "radius_m",
            "wall_thickness_m",
            "initial_deflection_step_m",
            "max_deflection_step_m",
            "min_deflection_step_m",
        )
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name}={value!r} is outside the valid range (0, inf)")
        if not self.wall_thickness_m < self.radius_m:
            raise ValueError(
                f"wall_thickness_m={self.wall_thickness_m!r} is outside the valid range (0, radius_m={self.radius_m!r})"
            )
        if self.min_deflection_step_m > self.max_deflection_step_m:
            raise ValueError(
                f"min_deflection_step_m={self.min_deflection_step_m!r} is outside the valid range "
                f"(0, max_deflection_step_m={self.max_deflection_step_m!r}]"
            )
        if not (math.isfinite(self.bottom_refinement) and self.bottom_refinement >= 1.0):
            raise ValueError(f"bottom_refinement={self.bottom_refinement!r} is outside the valid range [1, inf)")
        for name, low in (
            ("n_theta", 4),
            ("n_radial", 1),
            ("n_pressure_steps", 1),
            ("max_newton_iterations", 1),
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ValueError(f"{name}={value!r} is outside the valid range: an integer >= {low}")
        for name in ("contact_stiffness_pa_per_m", "contact_smoothing_m"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name}={value!r} is outside the valid range (0, inf)")

    @property
    def inner_radius_m(self) -> float:
        """Inner (cavity) radius ``R - t/2`` (m)."""
        return self.radius_m - 0.5 * self.wall_thickness_m

    @property
    def outer_radius_m(self) -> float:
        """Outer (contact) radius ``R + t/2`` (m)."""
        return self.radius_m + 0.5 * self.wall_thickness_m

    @property
    def penalty_pa_per_m(self) -> float:
        """The contact penalty in use (Pa/m)."""
        if self.contact_stiffness_pa_per_m is not None:
            return self.contact_stiffness_pa_per_m
        return 1.0e3 * plane_strain_modulus_pa(self.material) * self.n_radial / self.wall_thickness_m

    @property
    def smoothing_m(self) -> float:
        """The penalty's smoothing length in use (m)."""
        if self.contact_smoothing_m is not None:
            return self.contact_smoothing_m
        return 0.002 * plane_strain_modulus_pa(self.material) / self.penalty_pa_per_m


@dataclasses.dataclass(frozen=True, kw_only=True, eq=False)
class FingertipFEMResult:
    """Converged loading steps of :func:`solve_fingertip_fem`, first entry the inflated unloaded state.

    Attributes:
        config: the FEM configuration.
        initial_pressure_pa: initial gauge pressure ``p1`` (Pa).
        reference_area_m2: cavity area of the quarter before inflation (m^2).
        initial_area_m2: cavity area after inflation, conserved under load (m^2).
        vertical_deflection_m: plate displacement ``b`` per step, shape ``(S,)`` (m).
        load_n_per_m: plate reaction of the whole finger per unit length, shape ``(S,)`` (N/m).
        semi_contact_width_m: semi contact width on the outer surface, shape ``(S,)`` (m).
        fluid_pressure_pa: gauge fluid pressure (the Lagrange multiplier), shape ``(S,)`` (Pa).
        fluid_area_m2: enclosed cavity area of the quarter, shape ``(S,)`` (m^2).
        max_penetration_m: largest penalty penetration into the plate, shape ``(S,)`` (m).
        newton_iterations: Newton iterations of each step, shape ``(S,)`` (count).
        plate_y_m: plate height of each step, shape ``(S,)`` (m).
        final_dofs_m: global displacement vector of the last step (m), for
            :class:`PlaneStrainFingertip` queries.
        displacement_m: vertex displacement of the last step, shape ``(2, n_vertices)`` (m).
        reference_nodes_m: reference vertex coordinates of the mesh, shape ``(2, n_vertices)`` (m).
    """

    config: PlaneStrainFingertipConfig
    initial_pressure_pa: float
    reference_area_m2: float
    initial_area_m2: float
    vertical_deflection_m: np.ndarray
    load_n_per_m: np.ndarray
    semi_contact_width_m: np.ndarray
    fluid_pressure_pa: np.ndarray
    fluid_area_m2: np.ndarray
    max_penetration_m: np.ndarray
    newton_iterations: np.ndarray
    plate_y_m: np.ndarray
    final_dofs_m: np.ndarray
    displacement_m: np.ndarray
    reference_nodes_m: np.ndarray


class PlaneStrainFingertip:
    """Mesh, bases and vectorised kernels of the quarter fingertip; the solve state is passed in.

    Args:
        config: geometry, material, mesh and solver settings.
    """

    def __init__(self, config: PlaneStrainFingertipConfig) -> None:
        from skfem import Basis, ElementQuad2, ElementVector, FacetBasis, MeshQuad, MeshQuad2  # [fem] extra

        self.config = config
        r_in, r_out = config.inner_radius_m, config.outer_radius_m
        # Angular spacing grows linearly from the bottom to the cover by ``bottom_refinement``:
        # theta(s) = -pi/2 + pi/2 (a s + (1 - a) s^2), s in [0, 1], with a = 2 / (1 + ratio).
        s = np.linspace(0.0, 1.0, config.n_theta + 1)
        a = 2.0 / (1.0 + config.bottom_refinement)
        polar = MeshQuad.init_tensor(
            np.linspace(r_in, r_out, config.n_radial + 1),
            -0.5 * math.pi + 0.5 * math.pi * (a * s + (1.0 - a) * s * s),
        )
        # Map all nine nodes of each element from (r, theta) to (x, y): the element edges on the inner
        # and outer surfaces become quadratic arcs instead of chords, so the outer surface has no
        # kinks at element corners (a polygonal surface meets the plate vertex by vertex).
        r, theta = MeshQuad2.from_mesh(polar).doflocs
        mesh = MeshQuad2(doflocs=np.vstack([r * np.cos(theta), r * np.sin(theta)]), t=polar.t)
        self.mesh = mesh
        element = ElementVector(ElementQuad2())
        self.basis = Basis(mesh, element, intorder=4)
        tol = 1e-9 * config.radius_m

        def radius(x):
            return np.hypot(x[0], x[1])

        # facets_satisfying tests the midpoint of each facet's end vertices, which lies inside the
        # circle: compare radii with a fraction of the radial element size, not a round-off tolerance.
        radial_tol = 0.25 * config.wall_thickness_m / config.n_radial
        inner = mesh.facets_satisfying(lambda x: radius(x) < r_in + radial_tol, boundaries_only=True)
        outer = mesh.facets_satisfying(lambda x: radius(x) > r_out - radial_tol, boundaries_only=True)
        clamp = mesh.facets_satisfying(lambda x: np.abs(x[1]) < tol, boundaries_only=True)
        axis = mesh.facets_satisfying(lambda x: np.abs(x[0]) < tol, boundaries_only=True)
        self.inner_basis = FacetBasis(mesh, element, facets=inner, intorder=4)
        self.outer_basis = FacetBasis(mesh, element, facets=outer, intorder=4)
        self.n_dofs = self.basis.N

        fixed = np.union1d(self.basis.get_dofs(clamp).all(), self.basis.get_dofs(axis).all("u^1"))
        self.fixed_dofs = fixed
        self.clamp_y_dofs = self.basis.get_dofs(clamp).all("u^2")
        self.free_dofs = np.setdiff1d(np.arange(self.n_dofs), fixed)

        # Volume kernel data: local basis gradients (a, i, J, e, q), element dofs (a, e), weights (e, q).
        self._grads = np.stack([self.basis.basis[a][0].grad for a in range(self.basis.Nbfun)])
        self._edofs = self.basis.element_dofs
        self._dx = self.basis.dx
        # Inner-surface data for the area: values (a, i, e, q), tangential derivatives (a, i, e, q).
        ib = self.inner_basis
        normal = ib.normals
        tangent = np.stack([normal[1], -normal[0]])  # counter-clockwise about the cavity
        self._t_ref = tangent
        self._x_inner = np.asarray(ib.global_coordinates())
        self._inner_vals = np.stack([np.asarray(ib.basis[a][0]) for a in range(ib.Nbfun)])
        self._inner_dvals = np.einsum(
            "aiJeq,Jeq->aieq", np.stack([ib.basis[a][0].grad for a in range(ib.Nbfun)]), tangent
        )
        self._inner_edofs = ib.element_dofs
        self._inner_dx = ib.dx
        # Outer-surface data for the contact: vertical basis values (a, e, q).
        ob = self.outer_basis
        self._y_outer = np.asarray(ob.global_coordinates())[1]
        self._outer_vals_y = np.stack([np.asarray(ob.basis[a][0])[1] for a in range(ob.Nbfun)])
        self._outer_edofs = ob.element_dofs
        self._outer_dx = ob.dx
        # Dense samples of the outer surface (10 per facet), ordered from the axis upwards.
        probe = FacetBasis(mesh, element, facets=outer, intorder=19)
        self._probe_x = np.asarray(probe.global_coordinates())
        self._probe_vals = np.stack([np.asarray(probe.basis[a][0]) for a in range(probe.Nbfun)])
        self._probe_edofs = probe.element_dofs
        self._probe_order = np.argsort(np.arctan2(self._probe_x[1], self._probe_x[0]).ravel())
        self._nodal_dofs = self.basis.nodal_dofs

        rows = np.repeat(self._edofs[:, None, :], self._edofs.shape[0], axis=1)
        self._k_rows = rows.ravel()
        self._k_cols = np.swapaxes(rows, 0, 1).ravel()

    # ----------------------------------------------------------------------------------------- kernels
    def _deformation_gradient(self, u: np.ndarray) -> np.ndarray:
        grad_u = np.einsum("ae,aiJeq->eqiJ", u[self._edofs], self._grads)
        F = np.zeros(grad_u.shape[:2] + (3, 3))
        F[..., :2, :2] = grad_u + np.eye(2)
        F[..., 2, 2] = 1.0
        return F

    def wall_energy_j_per_m(self, u: np.ndarray) -> float:
        """Strain energy of the quarter wall per unit finger length (J/m).

        Args:
            u: global displacement vector (m).
        """
        w = self.config.material.strain_energy_density_j_m3(self._deformation_gradient(u))
        return float(np.sum(w * self._dx))

    def wall_force_and_tangent(self, u: np.ndarray, *, tangent: bool = True):
        """Internal force vector (N/m) and, optionally, its sparse tangent (N/m^2) of the wall.

        Args:
            u: global displacement vector (m).
            tangent: also assemble the tangent stiffness.

        Returns:
            ``(f, K)`` with ``K`` None when ``tangent`` is False.
        """
        P3, A3 = self.config.material.first_piola_and_tangent_pa(self._deformation_gradient(u), tangent=tangent)
        P = P3[..., :2, :2]
        f_loc = np.einsum("eqiJ,aiJeq,eq->ae", P, self._grads, self._dx)
        f = np.bincount(self._edofs.ravel(), weights=f_loc.ravel(), minlength=self.n_dofs)
        if not tangent:
            return f, None
        A = A3[..., :2, :2, :2, :2]
        ag = np.einsum("eqiJkL,bkLeq,eq->eqiJb", A, self._grads, self._dx)
        k_loc = np.einsum("aiJeq,eqiJb->abe", self._grads, ag)
        K = sp.coo_matrix((k_loc.ravel(), (self._k_rows, self._k_cols)), shape=(self.n_dofs,) * 2).tocsr()
        return f, K

    def fluid_area(self, u: np.ndarray, *, derivatives: bool = True, hessian: bool = True):
        """Enclosed cavity area of the quarter, its gradient and Hessian.

        Args:
            u: global displacement vector (m).
            derivatives: also return the gradient (m) and sparse Hessian (dimensionless).
            hessian: with ``derivatives``, assemble the Hessian too (None otherwise).

        Returns:
            ``A`` (m^2), or ``(A, dA/du, d2A/du2)`` when ``derivatives`` is True.
        """
        ue = u[self._inner_edofs]
        x = self._x_inner + np.einsum("ae,aieq->ieq", ue, self._inner_vals)
        t = self._t_ref + np.einsum("ae,aieq->ieq", ue, self._inner_dvals)
        dx = self._inner_dx
        area = 0.5 * float(np.sum((x[0] * t[1] - x[1] * t[0]) * dx))
        if not derivatives:
            return area
        v, dv = self._inner_vals, self._inner_dvals
        g_loc = 0.5 * np.einsum("aeq,eq->ae", v[:, 0] * t[1] - v[:, 1] * t[0] + x[0] * dv[:, 1] - x[1] * dv[:, 0], dx)
        g = np.bincount(self._inner_edofs.ravel(), weights=g_loc.ravel(), minlength=self.n_dofs)
        if not hessian:
            return area, g, None
        cross = np.einsum("aeq,beq,eq->abe", v[:, 0], dv[:, 1], dx) - np.einsum(
            "aeq,beq,eq->abe", v[:, 1], dv[:, 0], dx
        )
        h_loc = 0.5 * (cross + np.swapaxes(cross, 0, 1))
        rows = np.repeat(self._inner_edofs[:, None, :], self._inner_edofs.shape[0], axis=1)
        H = sp.coo_matrix(
            (h_loc.ravel(), (rows.ravel(), np.swapaxes(rows, 0, 1).ravel())), shape=(self.n_dofs,) * 2
        ).tocsr()
        return area, g, H

    def pressure_load(self, u: np.ndarray, pressure_pa: float) -> np.ndarray:
        """Nodal forces of the fluid pressure on the deformed inner surface (N/m).

        ``f_a = p int N_a (t_y, -t_x) dS0`` with ``t = F T`` the stretched tangent, i.e. ``p`` times the
        outward normal of the cavity per unit deformed length. Integrating ``dA/du`` by parts gives
        this plus end terms at the axis and clamp nodes, whose dofs are fixed: the two agree on the
        free dofs, but only this one gives the support reactions.

        Args:
            u: global displacement vector (m).
            pressure_pa: fluid gauge pressure (Pa).
        """
        ue = u[self._inner_edofs]
        t = self._t_ref + np.einsum("ae,aieq->ieq", ue, self._inner_dvals)
        v = self._inner_vals
        f_loc = pressure_pa * np.einsum("aeq,eq->ae", v[:, 0] * t[1] - v[:, 1] * t[0], self._inner_dx)
        return np.bincount(self._inner_edofs.ravel(), weights=f_loc.ravel(), minlength=self.n_dofs)

    def contact(self, u: np.ndarray, plate_y_m: float, *, tangent: bool = True):
        """Plate penalty: force vector (N/m), tangent (N/m^2) and plate reaction of the quarter (N/m).

        The contact pressure is ``k s(d)`` with ``d = y_plate - y`` the penetration and
        ``s(d) = d0 ln(1 + exp(d / d0))`` a softplus of smoothing length ``d0``: the penalty ``k <d>_+``
        with its kink rounded over ``d0``, so that Newton's method does not cycle on points entering
        and leaving the contact.

        Args:
            u: global displacement vector (m).
            plate_y_m: height of the plate surface (m).
            tangent: also assemble the tangent.

        Returns:
            ``(f_c, K_c, reaction_n_per_m, max_penetration_m)``; ``K_c`` None when not requested.
        """
        k, d0 = self.config.penalty_pa_per_m, self.config.smoothing_m
        ue = u[self._outer_edofs]
        penetration = plate_y_m - (self._y_outer + np.einsum("ae,aeq->eq", ue, self._outer_vals_y))
        pressure = k * d0 * np.logaddexp(0.0, penetration / d0)
        dx = self._outer_dx
        reaction = float(np.sum(pressure * dx))
        f_loc = -np.einsum("aeq,eq->ae", self._outer_vals_y, pressure * dx)
        ydofs = self._outer_edofs
        f = np.bincount(ydofs.ravel(), weights=f_loc.ravel(), minlength=self.n_dofs)
        max_penetration = float(max(penetration.max(), 0.0))
        if not tangent:
            return f, None, reaction, max_penetration
        slope = k * 0.5 * (1.0 + np.tanh(0.5 * penetration / d0))  # k * sigmoid(d / d0), overflow-free
        k_loc = np.einsum("aeq,beq,eq->abe", self._outer_vals_y, self._outer_vals_y, slope * dx)
        rows = np.repeat(ydofs[:, None, :], ydofs.shape[0], axis=1)
        K = sp.coo_matrix(
            (k_loc.ravel(), (rows.ravel(), np.swapaxes(rows, 0, 1).ravel())), shape=(self.n_dofs,) * 2
        ).tocsr()
        return f, K, reaction, max_penetration

    def surface_profile_m(self, u: np.ndarray) -> np.ndarray:
        """Deformed outer surface sampled densely from the axis to the cover, shape ``(2, n)`` (m).

        Args:
            u: global displacement vector (m).
        """
        ue = u[self._probe_edofs]
        x = self._probe_x + np.einsum("ae,aieq->ieq", ue, self._probe_vals)
        return x.reshape(2, -1)[:, self._probe_order]

    def semi_contact_width_m(self, u: np.ndarray, plate_y_m: float) -> float:
        """Half width of the contact on the outer surface (m).

        The contact zone is where the contact pressure is at least 1 % of its largest value; its edge
        is where the penetration falls below that of the threshold, interpolated between surface
        samples (10 per element). With no plate displacement this still finds the few-micrometre
        patch under the smoothed pressure's tail; :func:`solve_fingertip_fem` reports zero there.
        Beyond the edge the gap grows quadratically, so the threshold moves the edge out by about
        ``sqrt(2 rho g)`` for a threshold gap ``g`` of a few smoothing lengths (``rho`` the free
        surface's radius of curvature): about 0.01 mm by default.

        Args:
            u: global displacement vector (m).
            plate_y_m: height of the plate surface (m).
        """
        k, d0 = self.config.penalty_pa_per_m, self.config.smoothing_m
        x, y = self.surface_profile_m(u)
        penetration = plate_y_m - y
        pressure = k * d0 * np.logaddexp(0.0, penetration / d0)
        threshold = 0.01 * pressure.max()
        # penetration at which the softplus pressure equals the threshold (negative in its tail)
        d_edge = d0 * np.log(np.expm1(threshold / (k * d0)))
        inside = np.flatnonzero(penetration >= d_edge)
        last = int(inside[-1])
        if last == x.size - 1:
            return float(x[last])
        p0, p1 = penetration[last], penetration[last + 1]
        return float(x[last] + (x[last + 1] - x[last]) * (p0 - d_edge) / (p0 - p1))

    def nodal_displacement_m(self, u: np.ndarray) -> np.ndarray:
        """Displacement at the mesh vertices, shape ``(2, n_nodes)`` (m).

        Args:
            u: global displacement vector (m).
        """
        return u[self._nodal_dofs]

    def clamp_pull_n_per_m(self, u: np.ndarray, pressure_pa: float, plate_y_m: float | None) -> float:
        """Downward force the wall exerts on the cover through the clamp, quarter model (N/m).

        The cover holds the wall with the residual ``f_int + f_c - f_p`` of the clamped dofs
        (:meth:`pressure_load` for ``f_p``); the wall pulls the cover with the opposite force, whose
        downward component this returns.

        Args:
            u: global displacement vector (m).
            pressure_pa: fluid gauge pressure (Pa).
            plate_y_m: plate height (m), or None without the plate.
        """
        f, _ = self.wall_force_and_tangent(u, tangent=False)
        r = f - self.pressure_load(u, pressure_pa)
        if plate_y_m is not None:
            r = r + self.contact(u, plate_y_m, tangent=False)[0]
        return float(np.sum(r[self.clamp_y_dofs]))


# --------------------------------------------------------------------------------------- Newton solver
def _force_scale(model: PlaneStrainFingertip) -> float:
    return model.config.material.initial_shear_modulus_pa * model.config.wall_thickness_m


def _newton(residual, jacobian, z0: np.ndarray, *, scale: np.ndarray, tol: np.ndarray, max_iter: int):
    """Newton with sparse LU and residual-norm backtracking; returns (z, iterations) or raises.

    ``residual(z)`` gives the residual vector, ``jacobian(z)`` its sparse Jacobian; ``scale`` weights
    the residual entries into one norm for the line search, ``tol`` is the per-entry convergence bound.
    """
    z = z0.copy()
    r = residual(z)
    for iteration in range(max_iter + 1):
        if np.all(np.abs(r) <= tol):
            return z, iteration
        if iteration == max_iter:
            break
        try:
            dz = splu(jacobian(z).tocsc()).solve(-r)
        except RuntimeError as exc:  # singular factor
            raise FEMConvergenceError(f"singular Newton matrix ({exc})") from exc
        norm0 = np.linalg.norm(r * scale)
        alpha = 1.0
        for _ in range(12):
            r_new = residual(z + alpha * dz)
            if np.all(np.isfinite(r_new)) and np.linalg.norm(r_new * scale) < (1.0 - 1e-4 * alpha) * norm0:
                break
            alpha *= 0.5
        else:
            raise FEMConvergenceError("line search found no decrease of the residual")
        z, r = z + alpha * dz, r_new
    raise FEMConvergenceError(f"Newton did not converge in {max_iter} iterations")


def _inflate(model: PlaneStrainFingertip, pressure_pa: float) -> tuple[np.ndarray, int]:
    free = model.free_dofs
    n = model.n_dofs
    u = np.zeros(n)
    iterations = 0
    if pressure_pa == 0.0:
        return u, 0
    tol = np.full(free.size, 1e-9 * _force_scale(model))

    def _expand(z):
        full = np.zeros(n)
        full[free] = z
        return full

    for p in np.linspace(0.0, pressure_pa, model.config.n_pressure_steps + 1)[1:]:

        def residual(z, p=p):
            full = _expand(z)
            f, _ = model.wall_force_and_tangent(full, tangent=False)
            _, g, _ = model.fluid_area(full, hessian=False)
            return (f - p * g)[free]

        def jacobian(z, p=p):
            full = _expand(z)
            _, K = model.wall_force_and_tangent(full)
            _, _, H = model.fluid_area(full)
            return (K - p * H)[free][:, free]

        z, its = _newton(
            residual,
            jacobian,
            u[free],
            scale=np.ones(free.size),
            tol=tol,
            max_iter=model.config.max_newton_iterations,
        )
        u[free] = z
        iterations += its
    return u, iterations


def solve_fingertip_fem(
    config: PlaneStrainFingertipConfig,
    *,
    initial_pressure_pa: float,
    max_load_n_per_m: float,
    max_deflection_m: float | None = None,
) -> FingertipFEMResult:
    """Inflate the quarter fingertip to ``p1``, seal it, and raise the plate until the load is reached.

    Args:
        config: geometry, material, mesh and solver settings.
        initial_pressure_pa: initial gauge pressure ``p1`` (Pa), >= 0.
        max_load_n_per_m: stop after the first step whose plate load (whole finger) reaches this (N/m).
        max_deflection_m: also stop at this plate displacement (m); None means the wall radius.

    Returns:
        All converged steps, starting with the unloaded inflated state.

    Raises:
        ValueError: for a negative or non-finite pressure or load.
        FEMConvergenceError: if Newton fails even at the smallest deflection step.
    """
    if not (math.isfinite(initial_pressure_pa) and initial_pressure_pa >= 0.0):
        raise ValueError(f"initial_pressure_pa={initial_pressure_pa!r} is outside the valid range [0, inf)")
    if not (math.isfinite(max_load_n_per_m) and max_load_n_per_m > 0.0):
        raise ValueError(f"max_load_n_per_m={max_load_n_per_m!r} is outside the valid range (0, inf)")
    b_stop = config.radius_m if max_deflection_m is None else max_deflection_m
    if not (math.isfinite(b_stop) and b_stop > 0.0):
        raise ValueError(f"max_deflection_m={max_deflection_m!r} is outside the valid range (0, inf)")

    model = PlaneStrainFingertip(config)
    reference_area = model.fluid_area(np.zeros(model.n_dofs), derivatives=False)
    u, its0 = _inflate(model, initial_pressure_pa)
    area1 = model.fluid_area(u, derivatives=False)
    y_touch = float(model.surface_profile_m(u)[1].min())
    free, n = model.free_dofs, model.n_dofs
    n_free = free.size
    force_tol = 1e-9 * _force_scale(model)
    tol = np.concatenate([np.full(n_free, force_tol), [1e-12 * area1]])
    scale = np.concatenate([np.ones(n_free), [config.material.initial_shear_modulus_pa / config.radius_m]])

    def expand(z):
        full = np.zeros(n)
        full[free] = z[:-1]
        return full

    def kkt(b):
        """Residual and Jacobian of the sealed, loaded finger at plate displacement b."""
        plate_y = y_touch + b

        def residual(z):
            full = expand(z)
            f, _ = model.wall_force_and_tangent(full, tangent=False)
            area, g, _ = model.fluid_area(full, hessian=False)
            fc, _, _, _ = model.contact(full, plate_y, tangent=False)
            return np.concatenate([(f + fc - z[-1] * g)[free], [area1 - area]])

        def jacobian(z):
            full = expand(z)
            _, K = model.wall_force_and_tangent(full)
            _, g, H = model.fluid_area(full)
            _, Kc, _, _ = model.contact(full, plate_y)
            gf = g[free][:, None]
            return sp.bmat([[(K + Kc - z[-1] * H)[free][:, free], -gf], [-gf.T, None]], format="csc")

        return residual, jacobian

    def record(z, b, its):
        full = expand(z)
        plate_y = y_touch + b
        _, _, reaction, penetration = model.contact(full, plate_y, tangent=False)
        steps.append(
            (
                b,
                2.0 * reaction,
                model.semi_contact_width_m(full, plate_y) if b > 0.0 else 0.0,
                z[-1],
                model.fluid_area(full, derivatives=False),
                penetration,
                its,
            )
        )
        return full

    steps: list[tuple] = []
    z = np.concatenate([u[free], [initial_pressure_pa]])
    last_u = record(z, 0.0, its0)
    b, step = 0.0, min(config.initial_deflection_step_m, config.max_deflection_step_m)
    previous = (z, 0.0)
    while steps[-1][1] < max_load_n_per_m and b < b_stop:
        b_new = min(b + step, b_stop)
        z_prev, b_prev = previous
        guess = z if b == b_prev else z + (z - z_prev) * (b_new - b) / (b - b_prev)  # linear predictor
        try:
            z_new, its = _newton(*kkt(b_new), guess, scale=scale, tol=tol, max_iter=config.max_newton_iterations)
        except FEMConvergenceError:
            try:  # without the predictor, which can overshoot at contact changes
                z_new, its = _newton(*kkt(b_new), z, scale=scale, tol=tol, max_iter=config.max_newton_iterations)
            except FEMConvergenceError as exc:
                step *= 0.5
                if step < config.min_deflection_step_m:
                    raise FEMConvergenceError(
                        f"plate step below min_deflection_step_m={config.min_deflection_step_m!r} at "
                        f"b={b!r} m, p1={initial_pressure_pa!r} Pa: {exc}"
                    ) from exc
                continue
        previous = (z, b)
        z, b = z_new, b_new
        last_u = record(z, b, its)
        if its <= 4:
            step = min(1.5 * step, config.max_deflection_step_m)

    columns = [np.array(c) for c in zip(*steps, strict=True)]
    return FingertipFEMResult(
        config=config,
        initial_pressure_pa=initial_pressure_pa,
        reference_area_m2=reference_area,
        initial_area_m2=area1,
        vertical_deflection_m=columns[0],
        load_n_per_m=columns[1],
        semi_contact_width_m=columns[2],
        fluid_pressure_pa=columns[3],
        fluid_area_m2=columns[4],
        max_penetration_m=columns[5],
        newton_iterations=columns[6].astype(int),
        plate_y_m=y_touch + columns[0],
        final_dofs_m=last_u,
        displacement_m=model.nodal_displacement_m(last_u),
        reference_nodes_m=model.mesh.doflocs[:, : model.mesh.nvertices].copy(),
    )
