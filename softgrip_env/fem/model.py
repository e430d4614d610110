"""The discrete finger problem: residual and tangent of the half model on its free dofs.

Total residual (N) and its tangent (N/m), free dofs only::

    R(u; p) = f_int(u) - f_pressure(u; p) - f_contact(u) - f_gravity
    K(u; p) = dR/du = K_material + K_pressure + K_contact

Boundary conditions are homogeneous and eliminated: every component is fixed on the root face
``s = 0`` (bonded to the mounting plate) and ``u_y = 0`` on the symmetry plane ``y = 0``.
Without friction ``R`` is the gradient of ``Pi(u) = sum W dV - p V_chamber(u) + Pi_contact(u)
- f_gravity . u`` (the chamber is closed), which the energy line search of
:mod:`softgrip_env.fem.solver` uses.

Contacts, each optional: the rigid ball (bonded in place, or free to translate), the rigid base
plate (a plane under the ball, touched by the finger skin), and the frictionless self-contact of
the facing rib walls (:mod:`softgrip_env.fem.self_contact`).

The free ball. By the gripper's n-fold symmetry about its axis (identical fingers at equal
angles, one ball on the axis), the fingers' horizontal forces on the ball cancel, so the ball
can only move along the axis: its one extra unknown is the vertical displacement ``w`` of its
centre (finger-frame z, which is the gripper's vertical). The half model of one finger then
stands for ``2 n`` identical halves, and the ball's equation, scaled by ``1 / (2 n)`` so that
the system stays the gradient of ``Pi / (2 n)``, is::

    R_w = sum_q t_z dA0 + (W - k_plate <-w>_+) / (2 n) = 0

(``t`` the traction on this half finger, ``W`` the ball's weight when gravity is on, and the
plate a stiff one-sided spring under the ball). Without gravity, before any finger touches it,
the ball has no stiffness; the tangent then carries the plate's ``k_plate / (2 n)`` on its
diagonal (the residual is unchanged, so the solution is too).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from softgrip_env.fem import contact as contact_mod
from softgrip_env.fem import self_contact as self_contact_mod
from softgrip_env.fem.assembly import (
    CellKernel,
    Scatter,
    SparsePattern,
    vector_dofs,
)
from softgrip_env.fem.loads import gravity_load, pressure_force, pressure_force_and_stiffness
from softgrip_env.fem.mesh import FingerMesh
from softgrip_env.materials import Yeoh


@dataclass
class Evaluation:
    """The problem at one state.

    Attributes:
        valid: False when an element is inverted (det F <= 0) somewhere; nothing else is set.
        residual: R on the free dofs (N).
        load_norm: norm of the pressure load on the free dofs, the residual's scale (N).
        k_data: CSR data of K (N/m), when a tangent was requested: the upper-triangle pattern
            when ``symmetric``, else the full pattern.
        symmetric: True when K is symmetric by construction (no friction term active) and
            ``k_data`` holds its upper triangle.
        contact: the contact evaluation, or None without a ball.
        min_j: smallest det F over all Gauss points, full and reduced (dimensionless).
        F: deformation gradients at the Gauss points (n_el, n_qp, 3, 3), when available.
        plate: the base-plate contact evaluation, or None.
        self_contact: the rib walls' self-contact evaluation, or None.
        ball_disp_m: the free ball's vertical displacement (m); 0 for a bonded ball.
        ball_plate_force_n: the plate's support force under the free ball (N).
        ball_shift_m: the ball's translation the contact was evaluated with (3,) (m), None for none.
    """

    valid: bool
    residual: np.ndarray | None = None
    load_norm: float = 0.0
    k_data: np.ndarray | None = None
    symmetric: bool = True
    contact: contact_mod.ContactEval | None = None
    min_j: float = float("nan")
    F: np.ndarray | None = None
    plate: contact_mod.ContactEval | None = None
    self_contact: self_contact_mod.SelfContactEval | None = None
    ball_disp_m: float = 0.0
    ball_plate_force_n: float = 0.0
    ball_shift_m: np.ndarray | None = None


@dataclass
class ContactHistory:
    """Friction history of the rigid contacts (None where a contact is absent).

    Attributes:
        ball: anchors of the finger-ball contact.
        plate: anchors of the finger-plate contact.
    """

    ball: contact_mod.ContactState | None = None
    plate: contact_mod.ContactState | None = None


@dataclass(frozen=True)
class FreeBall:
    """The ball free to move along the gripper axis (see the module docstring).

    Attributes:
        weight_n: the ball's weight (N); 0 without gravity.
        plate_stiffness_n_m: stiffness of the one-sided plate support under the ball (N/m).
        n_fingers: fingers around the ball (dimensionless count).
    """

    weight_n: float
    plate_stiffness_n_m: float
    n_fingers: int = 3

    def __post_init__(self) -> None:
        if not (np.isfinite(self.weight_n) and self.weight_n >= 0):
            raise ValueError(f"weight_n={self.weight_n!r} is invalid: valid range is [0, inf)")
        if not (np.isfinite(self.plate_stiffness_n_m) and self.plate_stiffness_n_m > 0):
            raise ValueError(f"plate_stiffness_n_m={self.plate_stiffness_n_m!r} is invalid: valid range is (0, inf)")


class FingerModel:
    """Residual and tangent of the meshed finger under chamber pressure, with optional contacts.

    Args:
        mesh: the half-model mesh.
        material: the Yeoh law.
        contact_law: rigid-sphere contact (the ball), or None for free bending.
        selective_volumetric: integrate the volumetric energy with the reduced 2 x 2 x 2 rule
            (default) instead of the full 3 x 3 x 3 rule.
        free_ball: make the ball's vertical position an unknown (needs ``contact_law``).
        plate_law: rigid-plane contact of the finger skin with the base plate, or None.
        self_contact_law: rib-wall self-contact, or None.
        gravity_m_s2: gravity in the finger frame (3,) (m/s^2) for the finger's own weight (a dead
            load), or None.
    """

    def __init__(
        self,
        mesh: FingerMesh,
        material: Yeoh,
        contact_law: contact_mod.SphereContactLaw | None = None,
        *,
        selective_volumetric: bool = True,
        free_ball: FreeBall | None = None,
        plate_law: contact_mod.PlaneContactLaw | None = None,
        self_contact_law: self_contact_mod.SelfContactLaw | None = None,
        gravity_m_s2: np.ndarray | None = None,
    ):
        if free_ball is not None and contact_law is None:
            raise ValueError("free_ball needs a ball: contact_law is None")
        self.mesh = mesh
        self.material = material
        self.contact_law = contact_law
        self.free_ball = free_ball
        self.ball_offset_m = np.zeros(3)
        """Prescribed translation of a bonded ball from its position (finger frame, m): the load
        parameter of a pull-out (``softgrip_env.fem.pull_out``); zero otherwise. A free ball's
        translation is an unknown instead."""
        self.plate_law = plate_law
        self.self_contact_law = self_contact_law
        n_nodes_dofs = mesh.n_dofs
        self.ball_dof = n_nodes_dofs if free_ball is not None else None
        n = n_nodes_dofs + (1 if free_ball is not None else 0)
        self.n_dofs = n
        free = mesh.free_dofs()
        self.free = np.concatenate([free, [self.ball_dof]]) if free_ball is not None else free
        edofs = vector_dofs(mesh.element_nodes)
        skin_dofs = vector_dofs(mesh.outer.face_dofs)
        if free_ball is not None:
            skin_dofs = np.concatenate([skin_dofs, np.full((skin_dofs.shape[0], 1), self.ball_dof)], axis=1)
        extra = []
        if free_ball is not None:
            extra.append(skin_dofs)
        self.walls = None
        if self_contact_law is not None:
            self.walls = self_contact_mod.build_wall_pairs(mesh)
            extra.append(vector_dofs(self.walls.pair_nodes))
        self.pattern = SparsePattern.build(edofs, self.free, n, tuple(extra))
        self.cells = Scatter(self.pattern, edofs, n)
        if selective_volumetric:
            self.kernel = CellKernel(mesh.grad, mesh.dv, mesh.grad_vol, mesh.dv_vol)
        else:
            self.kernel = CellKernel(mesh.grad, mesh.dv)
        self.chamber = Scatter(self.pattern, vector_dofs(mesh.cavity.face_dofs), n)
        has_skin = contact_law is not None or plate_law is not None
        self.skin = Scatter(self.pattern, skin_dofs, n) if contact_law is not None else None
        self.skin_fixed = (
            Scatter(self.pattern, vector_dofs(mesh.outer.face_dofs), n)
            if has_skin and (free_ball is not None or contact_law is None)
            else self.skin
        )
        self.walls_scatter = (
            Scatter(self.pattern, vector_dofs(self.walls.pair_nodes), n) if self.walls is not None else None
        )
        self.gravity_m_s2 = None if gravity_m_s2 is None else np.asarray(gravity_m_s2, dtype=float).reshape(3)
        self.gravity_force = None
        if self.gravity_m_s2 is not None:
            f = np.zeros(n)
            f[:n_nodes_dofs] = gravity_load(mesh, material.density_kg_m3, self.gravity_m_s2)
            self.gravity_force = f

    @property
    def n_free(self) -> int:
        """Number of free dofs (dimensionless count)."""
        return int(self.free.size)

    def nodal(self, u_free: np.ndarray) -> np.ndarray:
        """Nodal displacements (n_nodes, 3) (m) from the free-dof vector."""
        u = np.zeros(self.n_dofs)
        u[self.free] = u_free
        return u[: self.mesh.n_dofs].reshape(-1, 3)

    def ball_disp_m(self, u_free: np.ndarray) -> float:
        """Vertical displacement of the free ball's centre (m); 0 for a bonded ball or none."""
        return float(u_free[-1]) if self.free_ball is not None else 0.0

    def initial_contact_state(self) -> ContactHistory | None:
        """Friction history at zero load, or None without rigid contacts."""
        if self.contact_law is None and self.plate_law is None:
            return None
        return ContactHistory(
            ball=contact_mod.initial_state(self.mesh.outer) if self.contact_law is not None else None,
            plate=contact_mod.initial_state(self.mesh.outer) if self.plate_law is not None else None,
        )

    def committed_contact_state(self, ev: Evaluation) -> ContactHistory | None:
        """The friction history after an increment converged at the state of ``ev``."""
        if self.contact_law is None and self.plate_law is None:
            return None
        ball = plate = None
        if self.contact_law is not None and ev.contact is not None:
            ball = contact_mod.committed_state(self.contact_law, self.mesh.outer, ev.contact, ev.ball_shift_m)
        if self.plate_law is not None and ev.plate is not None:
            plate = contact_mod.committed_state(self.plate_law, self.mesh.outer, ev.plate)
        return ContactHistory(ball=ball, plate=plate)

    def evaluate(
        self,
        u_free: np.ndarray,
        pressure_pa: float,
        contact_state: ContactHistory | None,
        *,
        tangent: bool,
        full_storage: bool = False,
    ) -> Evaluation:
        """Residual (and tangent) at displacement ``u_free`` and pressure ``pressure_pa``.

        Args:
            u_free: displacements on the free dofs (m).
            pressure_pa: chamber pressure (Pa).
            contact_state: friction history (None without rigid contacts).
            tangent: also assemble K.
            full_storage: store the full K even when it is symmetric.
        """
        m = self.mesh
        un = self.nodal(u_free)
        u_e = un[m.element_nodes]
        # trial states of the line search may invert elements: they are rejected below, so the
        # NaNs of J^(-2/3) there need no warning
        with np.errstate(invalid="ignore", divide="ignore"):
            if tangent:
                k_e, r_e, F, min_j = self.kernel.tangent_and_force(self.material, u_e)
            else:
                r_e, F, min_j = self.kernel.internal_force(self.material, u_e)
        if not (min_j > 0) or not np.all(np.isfinite(r_e)):
            return Evaluation(valid=False, min_j=min_j)
        hist = contact_state if contact_state is not None else ContactHistory()
        w_ball = self.ball_disp_m(u_free)
        shift = self._ball_shift_m(w_ball)
        ev_c = ev_p = ev_s = None
        symmetric = True
        if self.contact_law is not None:
            ev_c = contact_mod.evaluate(self.contact_law, m.outer, hist.ball, un, tangent=tangent, ball_disp_m=shift)
            symmetric &= not (ev_c.active and self.contact_law.friction_coefficient > 0)
        if self.plate_law is not None:
            ev_p = contact_mod.evaluate(self.plate_law, m.outer, hist.plate, un, tangent=tangent)
            symmetric &= not (ev_p.active and self.plate_law.friction_coefficient > 0)
        upper = symmetric and not full_storage
        r = self.cells.vector(r_e)
        k_data = self.cells.matrix_data(k_e, upper=upper) if tangent else None
        if tangent:
            r_p, k_p = pressure_force_and_stiffness(m.cavity, un, pressure_pa)
            k_data += self.chamber.matrix_data(k_p, upper=upper)
        else:
            r_p = pressure_force(m.cavity, un, pressure_pa)
        fp = self.chamber.vector(r_p)
        r += fp
        if ev_c is not None and ev_c.active:
            if self.free_ball is not None:
                r_f = np.concatenate([ev_c.r_f, ev_c.ball_residual_n[:, 2:3]], axis=1)
                r += self.skin.vector(r_f, rows=ev_c.faces)
                if tangent:
                    nf, m3 = ev_c.k_f.shape[:2]
                    k_f = np.zeros((nf, m3 + 1, m3 + 1))
                    k_f[:, :m3, :m3] = ev_c.k_f
                    k_f[:, :m3, m3] = ev_c.k_fc[:, :, 2]
                    k_f[:, m3, :m3] = ev_c.k_cf[:, 2, :]
                    k_f[:, m3, m3] = ev_c.k_cc[:, 2, 2]
                    k_data += self.skin.matrix_data(k_f, rows=ev_c.faces, upper=upper)
            else:
                r += self.skin.vector(ev_c.r_f, rows=ev_c.faces)
                if tangent:
                    k_data += self.skin.matrix_data(ev_c.k_f, rows=ev_c.faces, upper=upper)
        if ev_p is not None and ev_p.active:
            r += self.skin_fixed.vector(ev_p.r_f, rows=ev_p.faces)
            if tangent:
                k_data += self.skin_fixed.matrix_data(ev_p.k_f, rows=ev_p.faces, upper=upper)
        if self.self_contact_law is not None:
            ev_s = self_contact_mod.evaluate(self.self_contact_law, self.walls, un, m.nodes_m, tangent=tangent)
            if ev_s.active:
                r += self.walls_scatter.vector(ev_s.r_pair, rows=ev_s.pairs)
                if tangent:
                    k_data += self.walls_scatter.matrix_data(ev_s.k_pair, rows=ev_s.pairs, upper=upper)
        plate_force = 0.0
        if self.free_ball is not None:
            fb = self.free_ball
            share = 1.0 / (2 * fb.n_fingers)
            sink = max(-w_ball, 0.0)
            plate_force = fb.plate_stiffness_n_m * sink
            r[self.ball_dof] += share * (fb.weight_n - plate_force)
            if tangent:
                k_ball = fb.plate_stiffness_n_m if (sink > 0 or not (ev_c is not None and ev_c.active)) else 0.0
                if k_ball:
                    diag = self.pattern.free_index[self.ball_dof]
                    self._add_diagonal(k_data, diag, share * k_ball, upper)
        if self.gravity_force is not None:
            r -= self.gravity_force
        res = r[self.free]
        return Evaluation(
            valid=bool(np.all(np.isfinite(res))),
            residual=res,
            load_norm=float(np.linalg.norm(fp[self.free])),
            k_data=k_data,
            symmetric=upper,
            contact=ev_c,
            min_j=min_j,
            F=F,
            plate=ev_p,
            self_contact=ev_s,
            ball_disp_m=w_ball,
            ball_plate_force_n=plate_force,
            ball_shift_m=shift,
        )

    def _ball_shift_m(self, w_ball_m: float) -> np.ndarray | None:
        """The ball's translation from its reference position (m), None when it has none: the free
        ball's vertical unknown, or a bonded ball's prescribed ``ball_offset_m``."""
        if self.free_ball is not None:
            return np.array([0.0, 0.0, w_ball_m])
        if np.any(self.ball_offset_m):
            return self.ball_offset_m.copy()
        return None

    def _add_diagonal(self, k_data: np.ndarray, row: int, value: float, upper: bool) -> None:
        """Add ``value`` to the diagonal entry of reduced row ``row`` in CSR data."""
        pat = self.pattern
        if upper:
            lo, hi = pat.upper_indptr[row], pat.upper_indptr[row + 1]
            k = lo + int(np.nonzero(pat.upper_indices[lo:hi] == row)[0][0])
        else:
            lo, hi = pat.indptr[row], pat.indptr[row + 1]
            k = lo + int(np.nonzero(pat.indices[lo:hi] == row)[0][0])
        k_data[k] += value

    def matrix(self, ev: Evaluation):
        """The CSR tangent of an evaluation (upper triangle when ``ev.symmetric``)."""
        return self.pattern.upper_matrix(ev.k_data) if ev.symmetric else self.pattern.matrix(ev.k_data)
