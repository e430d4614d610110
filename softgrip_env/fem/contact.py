"""Frictional penalty contact between the finger's outer skin and a rigid sphere or plane.

At every Gauss point of the outer faces (reference weight ``dA0``), with current position
``x = X + u``, sphere centre ``c`` and radius ``R``::

    r = |x - c|,  n = (x - c) / r,  P = I - n n^T                (n points out of the sphere)
    penetration d = <R - r>_+,    normal pressure p_n = eps_n d           (Pa)

Coulomb friction, regularised by a tangential penalty ``eps_t`` (elastic stick) with a return
map onto the cone ``|t_T| <= mu p_n``. Each point keeps an anchor ``x_a`` (a fixed point in
space, since the sphere does not move) that is updated only when a load increment converges::

    g_T = P (x - x_a),  trial t_T = -eps_t g_T
    stick if |trial| <= mu p_n:  t_T = -eps_t g_T
    slip otherwise:              t_T = -mu p_n g_T / |g_T|

The traction on the finger is ``t = p_n n + t_T``; it is an external load, so it enters the
residual ``R = f_int - f_ext`` as ``R_a -= sum_q phi_a t dA0`` and the tangent as
``K_ab -= sum_q phi_a phi_b (dt/dx) dA0`` with::

    dt/dx = -eps_n n n^T + (p_n / r) P + dt_T/dx
    dg_T/dx = P - (n g_T^T + (n . (x - x_a)) P) / r
    stick: dt_T/dx = -eps_t dg_T/dx
    slip:  dt_T/dx = -mu [ -eps_n (g_T/|g_T|) n^T + p_n (I - e e^T) dg_T/dx / |g_T| ],  e = g_T/|g_T|

This tangent is exact (checked against finite differences in the tests). Friction makes it
non-symmetric; without friction the normal part is the Hessian of ``(eps_n / 2) d^2`` and
symmetric. On commit, points out of contact reset their anchor to their current position,
sticking points keep it, and slipping points move it so that the trial traction sits on the
cone: ``x_a = x - (mu p_n / eps_t) g_T / |g_T|``.

The same law serves a rigid plane (the base plate): ``d = <-(x - x_0) . n>_+`` with a constant
``n`` and ``P``, so the curvature terms ``1 / r`` above vanish (``dt/dx = -eps_n n n^T + dt_T/dx``
and ``dg_T/dx = P``).

A sphere may translate (the free ball): with its displacement ``c`` the law depends on ``x - c``
only, and the anchors move with the ball (stored at the ball's reference position, used as
``x_a + c``). The ball's residual is then the sum of the tractions on the finger,
``R_c = sum_q t dA0``, with the coupling blocks ``dR_a/dc = +sum_q phi_a dt/dx dA0``,
``dR_c/dx_b = sum_q phi_b dt/dx dA0`` and ``dR_c/dc = -sum_q dt/dx dA0`` (all exact).

Choices: the contact pressure acts on the reference area (the usual simple penalty form); the
default normal penalty is ``5 E0 / t_wall`` (with the identified silicone 3.5e10 N/m^3, a
penetration of order 10 um at the contact pressures reached), and ``eps_t = eps_n``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from softgrip_env.fem.mesh import FacetSet


def _check_penalty_law(law, positive: tuple[str, ...]) -> None:
    """The named fields of a contact law must be finite and > 0, its friction coefficient >= 0."""
    for name in positive:
        v = getattr(law, name)
        if not (np.isfinite(v) and v > 0):
            raise ValueError(f"{name}={v!r} is invalid: valid range is (0, inf)")
    mu = law.friction_coefficient
    if not (np.isfinite(mu) and mu >= 0):
        raise ValueError(f"friction_coefficient={mu!r} is invalid: valid range is [0, inf)")


@dataclass(frozen=True)
class SphereContactLaw:
    """Penalty Coulomb contact with a rigid sphere.

    Attributes:
        center_m: sphere centre in the finger frame (m).
        radius_m: sphere radius (m).
        normal_penalty_pa_m: eps_n (Pa/m = N/m^3).
        tangential_penalty_pa_m: eps_t (Pa/m).
        friction_coefficient: Coulomb mu (dimensionless); 0 gives frictionless contact.
    """

    center_m: np.ndarray
    radius_m: float
    normal_penalty_pa_m: float
    tangential_penalty_pa_m: float
    friction_coefficient: float

    def __post_init__(self) -> None:
        _check_penalty_law(self, ("radius_m", "normal_penalty_pa_m", "tangential_penalty_pa_m"))


@dataclass(frozen=True)
class PlaneContactLaw:
    """Penalty Coulomb contact with a fixed rigid plane (the base plate's top face).

    Attributes:
        point_m: a point of the plane in the finger frame (m).
        normal: unit normal pointing out of the plate (towards the finger), (3,).
        normal_penalty_pa_m: eps_n (Pa/m = N/m^3).
        tangential_penalty_pa_m: eps_t (Pa/m).
        friction_coefficient: Coulomb mu (dimensionless).
    """

    point_m: np.ndarray
    normal: np.ndarray
    normal_penalty_pa_m: float
    tangential_penalty_pa_m: float
    friction_coefficient: float

    def __post_init__(self) -> None:
        n = np.asarray(self.normal, dtype=float).reshape(3)
        if not (np.all(np.isfinite(n)) and abs(np.linalg.norm(n) - 1.0) < 1e-9):
            raise ValueError(f"normal={self.normal!r} is invalid: it must be a finite unit vector")
        object.__setattr__(self, "normal", n)
        object.__setattr__(self, "point_m", np.asarray(self.point_m, dtype=float).reshape(3))
        _check_penalty_law(self, ("normal_penalty_pa_m", "tangential_penalty_pa_m"))


RigidContactLaw = SphereContactLaw | PlaneContactLaw
"""A rigid obstacle the finger skin can touch."""


@dataclass
class ContactState:
    """History of the friction law: one anchor per outer-face Gauss point (m)."""

    anchor_m: np.ndarray
    sliding: np.ndarray = field(default=None)  # type: ignore[assignment]


@dataclass
class ContactEval:
    """Contact quantities at one displacement state (half model, finger frame, SI).

    Attributes:
        r_f: residual contribution per face with active points, over the face's nodes
            (``faces.face_dofs``), (n_act, 3 m) (N).
        k_f: tangent per active face, (n_act, 3 m, 3 m) (N/m), or None.
        faces: indices of the faces with at least one active point.
        force_n: total contact force on the (half) finger, (3,) (N).
        pressure_pa: normal pressure at every point, (n_faces, n_qp) (Pa).
        area_m2: reference area in contact (m^2).
        slip: boolean mask of slipping points, (n_faces, n_qp).
        x_m: current point positions, (n_faces, n_qp, 3) (m).
        g_t: tangential gap per point, (n_faces, n_qp, 3) (m).
        ball_residual_n: with a translating sphere, each active face's share of
            ``R_c = sum t dA0``, (n_act, 3) (N); else None.
        k_fc: with a translating sphere, ``dR_face / dc`` per active face, (n_act, 3 m, 3) (N/m).
        k_cf: ``dR_c / du_face`` per active face, (n_act, 3, 3 m) (N/m).
        k_cc: each active face's share of ``dR_c / dc``, (n_act, 3, 3) (N/m).
        traction_pa: traction on the finger at every point, (n_faces, n_qp, 3) (Pa); zero where
            a point is out of contact.
    """

    r_f: np.ndarray
    k_f: np.ndarray | None
    faces: np.ndarray
    force_n: np.ndarray
    pressure_pa: np.ndarray
    area_m2: float
    slip: np.ndarray
    x_m: np.ndarray
    g_t: np.ndarray
    ball_residual_n: np.ndarray | None = None
    k_fc: np.ndarray | None = None
    k_cf: np.ndarray | None = None
    k_cc: np.ndarray | None = None
    traction_pa: np.ndarray | None = None

    @property
    def active(self) -> bool:
        """True when any point penetrates the sphere."""
        return self.faces.size > 0


def initial_state(faces: FacetSet) -> ContactState:
    """Anchors at the reference positions (nothing is in contact at zero pressure)."""
    return ContactState(anchor_m=faces.x_ref.copy(), sliding=np.zeros(faces.da.shape, dtype=bool))


def point_positions_m(faces: FacetSet, u_nodes: np.ndarray) -> np.ndarray:
    """Current positions of the face Gauss points, (n_faces, n_qp, 3) (m)."""
    return faces.x_ref + np.matmul(faces.phi, u_nodes[faces.dofs])


def _gap(law: RigidContactLaw, x: np.ndarray, shift: np.ndarray):
    """Penetration, unit normal out of the obstacle and curvature 1/r at points ``x`` (m)."""
    if isinstance(law, PlaneContactLaw):
        pen = -np.einsum("...i,i->...", x - law.point_m, law.normal)
        n = np.broadcast_to(law.normal, x.shape)
        return pen, n, np.zeros(pen.shape)
    d = x - (law.center_m + shift)
    r = np.linalg.norm(d, axis=-1)
    return law.radius_m - r, d / np.where(r > 0, r, 1.0)[..., None], 1.0 / np.where(r > 0, r, np.inf)


def evaluate(
    law: RigidContactLaw,
    faces: FacetSet,
    state: ContactState,
    u_nodes: np.ndarray,
    *,
    tangent: bool,
    ball_disp_m: np.ndarray | None = None,
) -> ContactEval:
    """Residual, tangent and resultants of the contact at displacement ``u_nodes``.

    Args:
        law: the contact law (sphere or plane).
        faces: the outer faces (contact candidates).
        state: the friction history (anchors) of the last converged increment.
        u_nodes: nodal displacements, (n_nodes, 3) (m).
        tangent: also compute the tangent.
        ball_disp_m: displacement of a translating sphere (3,) (m); its residual and coupling
            blocks are then returned too. None for a fixed obstacle.
    """
    moving = ball_disp_m is not None
    if moving and not isinstance(law, SphereContactLaw):
        raise ValueError("ball_disp_m applies to a sphere only")
    shift = np.zeros(3) if ball_disp_m is None else np.asarray(ball_disp_m, dtype=float).reshape(3)
    x = point_positions_m(faces, u_nodes)
    pen, n_all, curv_all = _gap(law, x, shift)
    act = pen > 0
    pressure = np.where(act, law.normal_penalty_pa_m * pen, 0.0)
    nf, nq, nd = faces.phi_face.shape
    fidx = np.nonzero(act.any(axis=1))[0]
    g_t_all = np.zeros_like(x)
    slip_all = np.zeros(act.shape, dtype=bool)
    if fidx.size == 0:
        return ContactEval(
            r_f=np.zeros((0, 3 * nd)),
            k_f=np.zeros((0, 3 * nd, 3 * nd)) if tangent else None,
            faces=fidx,
            force_n=np.zeros(3),
            pressure_pa=pressure,
            area_m2=0.0,
            slip=slip_all,
            x_m=x,
            g_t=g_t_all,
            ball_residual_n=np.zeros((0, 3)) if moving else None,
            k_fc=np.zeros((0, 3 * nd, 3)) if (moving and tangent) else None,
            k_cf=np.zeros((0, 3, 3 * nd)) if (moving and tangent) else None,
            k_cc=np.zeros((0, 3, 3)) if (moving and tangent) else None,
            traction_pa=np.zeros_like(x),
        )
    xa = x[fidx]
    n = n_all[fidx]
    curv = curv_all[fidx]
    a = act[fidx]
    pn = pressure[fidx]
    da = faces.da[fidx] * a  # inactive points carry no weight
    eye = np.eye(3)
    P = eye - n[..., :, None] * n[..., None, :]
    mu = law.friction_coefficient
    et = law.tangential_penalty_pa_m
    en = law.normal_penalty_pa_m
    v = xa - (state.anchor_m[fidx] + shift)
    gt = np.einsum("fqij,fqj->fqi", P, v)
    gnorm = np.linalg.norm(gt, axis=-1)
    if mu > 0:
        slip = a & (et * gnorm > mu * pn)
        safe = np.where(gnorm > 0, gnorm, 1.0)
        e = gt / safe[..., None]
        t_t = np.where(slip[..., None], -mu * pn[..., None] * e, -et * gt)
    else:
        slip = np.zeros_like(a)
        t_t = np.zeros_like(gt)
        e = np.zeros_like(gt)
        safe = np.ones_like(gnorm)
    t = pn[..., None] * n + t_t  # traction on the finger (Pa)
    phi = faces.phi_face[fidx]
    r_f = -np.einsum("fqa,fqi->fai", phi * da[..., None], t).reshape(fidx.size, 3 * nd)
    force = np.einsum("fq,fqi->i", da, t)
    g_t_all[fidx] = gt
    slip_all[fidx] = slip
    k_f = k_fc = k_cf = k_cc = None
    if tangent:
        dtdx = -en * n[..., :, None] * n[..., None, :] + (pn * curv)[..., None, None] * P
        if mu > 0:
            nv = np.einsum("fqi,fqi->fq", n, v)
            dgt = P - curv[..., None, None] * (n[..., :, None] * gt[..., None, :] + nv[..., None, None] * P)
            stick_t = -et * dgt
            proj = eye - e[..., :, None] * e[..., None, :]
            slip_t = -mu * (
                -en * e[..., :, None] * n[..., None, :] + (pn / safe)[..., None, None] * np.matmul(proj, dgt)
            )
            dtdx = dtdx + np.where(slip[..., None, None], slip_t, stick_t)
        # K[a, i, b, k] = -sum_q phi_a phi_b dt_i/dx_k dA0
        w = phi * da[..., None]
        k = -np.einsum("fqa,fqb,fqik->faibk", w, phi, dtdx, optimize=True)
        k_f = k.reshape(fidx.size, 3 * nd, 3 * nd)
        if moving:
            wt = da[..., None, None] * dtdx  # (f, q, 3, 3)
            k_fc = np.einsum("fqa,fqik->faik", phi, wt, optimize=True).reshape(fidx.size, 3 * nd, 3)
            k_cf = np.einsum("fqb,fqik->fibk", phi, wt, optimize=True).reshape(fidx.size, 3, 3 * nd)
            k_cc = -wt.sum(axis=1)
    return ContactEval(
        r_f=r_f,
        k_f=k_f,
        faces=fidx,
        force_n=force,
        pressure_pa=pressure,
        area_m2=float(np.sum(faces.da[act])),
        slip=slip_all,
        x_m=x,
        g_t=g_t_all,
        ball_residual_n=np.einsum("fq,fqi->fi", da, t) if moving else None,
        k_fc=k_fc,
        k_cf=k_cf,
        k_cc=k_cc,
        traction_pa=_scatter_traction(x.shape, fidx, t * a[..., None]),
    )


def _scatter_traction(shape, fidx: np.ndarray, t: np.ndarray) -> np.ndarray:
    out = np.zeros(shape)
    out[fidx] = t
    return out


def committed_state(
    law: RigidContactLaw, faces: FacetSet, ev: ContactEval, ball_disp_m: np.ndarray | None = None
) -> ContactState:
    """The friction history after an increment converged at the state evaluated in ``ev``.

    With a translating sphere, ``ball_disp_m`` is its displacement at that state: the anchors are
    stored at the ball's reference position (the current anchor minus ``ball_disp_m``).
    """
    anchor = ev.x_m.copy()
    act = ev.pressure_pa > 0
    if law.friction_coefficient > 0:
        stick = act & ~ev.slip
        # sticking points keep their anchor: x - x_a's tangential part is g_T; recover x_a so
        # that P (x - x_a) = g_T with the normal part of (x - x_a) irrelevant
        anchor[stick] = ev.x_m[stick] - ev.g_t[stick]
        gn = np.linalg.norm(ev.g_t[ev.slip], axis=-1)
        scale = law.friction_coefficient * ev.pressure_pa[ev.slip] / law.tangential_penalty_pa_m
        anchor[ev.slip] = ev.x_m[ev.slip] - (scale / np.where(gn > 0, gn, 1.0))[:, None] * ev.g_t[ev.slip]
    if ball_disp_m is not None:
        anchor = anchor - np.asarray(ball_disp_m, dtype=float).reshape(3)
    return ContactState(anchor_m=anchor, sliding=ev.slip.copy())
