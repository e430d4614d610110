"""Rib-wall self-contact of the FEM: the discrete operator's exact properties on small problems.

Each test checks one property: the contact tangent is the derivative of the contact residual
(finite differences), two flush blocks pressed together transmit a uniform pressure exactly (the
contact patch test), Newton converges quadratically once the contact set has settled, and the
penalty leaves the walls overlapping by less than 2 % of their thickness.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from softgrip_env.fem.assembly import vector_dofs
from softgrip_env.fem.linear_solvers import make_linear_solver
from softgrip_env.fem.mesh import _facet_set, build_finger_mesh
from softgrip_env.fem.model import FingerModel
from softgrip_env.fem.self_contact import SelfContactLaw, build_wall_pairs, evaluate, pair_facing_faces
from softgrip_env.fem.solver import NewtonSettings, NewtonSolver
from softgrip_env.geometry.finger import FingerGeometry
from softgrip_env.materials import KE_575_U

SMALL = FingerGeometry(length_m=0.02, n_ribs=2)
"""A 20 mm finger with two ribs and one gap between them (coarse mesh: 9 k dofs)."""

PENALTY = 10 * KE_575_U.initial_youngs_modulus_pa / SMALL.wall_thickness_m
"""The default self-contact penalty, 10 E0 / t_wall (Pa/m)."""


@pytest.fixture(scope="module")
def small_mesh():
    return build_finger_mesh(SMALL, "coarse", "hex27")


def _squeezed_walls(mesh, squeeze_m: float, rng) -> np.ndarray:
    """Displacements that push the facing walls of every gap into each other by up to
    ``squeeze_m`` near the rib tops, tilted and perturbed so that points slide over faces."""
    geo = mesh.geometry
    s = -mesh.nodes_m[:, 2]
    h = -mesh.nodes_m[:, 0]
    u = np.zeros((mesh.n_nodes, 3))
    bump = np.clip((h - geo.base_thickness_m) / (geo.height_m - geo.base_thickness_m), 0.0, 1.0)
    for k in range(geo.n_ribs - 1):
        s_a = geo.rib_starts_m[k] + geo.rib_length_m
        s_b = geo.rib_starts_m[k + 1]
        on_a = np.abs(s - s_a) < 1e-9
        on_b = np.abs(s - s_b) < 1e-9
        u[on_a, 2] -= (0.5 * geo.rib_gap_m + squeeze_m) * bump[on_a]
        u[on_b, 2] += 0.5 * geo.rib_gap_m * bump[on_b]
        u[on_a, 0] += 0.3 * squeeze_m * bump[on_a]
    u += 2e-6 * rng.standard_normal(u.shape)
    return u


def test_self_contact_tangent_is_the_derivative_of_its_residual(small_mesh):
    """With the walls overlapping up to 0.2 mm and sliding, K v of the self-contact term matches
    central differences of its residual to 1e-6 relative (FD truncation at h = 1e-10 m is about
    1e-9; the active set is the same at the perturbed states, checked)."""
    rng = np.random.default_rng(7)
    walls = build_wall_pairs(small_mesh)
    law = SelfContactLaw(PENALTY)
    u = _squeezed_walls(small_mesh, 2e-4, rng)
    ev = evaluate(law, walls, u, small_mesh.nodes_m, tangent=True)
    assert ev.n_active > 20
    dofs = vector_dofs(walls.pair_nodes)
    n = small_mesh.n_dofs

    def residual(uu):
        e = evaluate(law, walls, uu, small_mesh.nodes_m, tangent=False)
        return np.bincount(dofs[e.pairs].ravel(), weights=e.r_pair.ravel(), minlength=n), e.n_active

    v = rng.standard_normal(u.shape)
    h = 1e-10
    rp, n_p = residual(u + h * v)
    rm, n_m = residual(u - h * v)
    assert n_p == n_m == ev.n_active
    fd = (rp - rm) / (2 * h)
    vv = v.reshape(-1)[dofs[ev.pairs]]
    kv = np.bincount(dofs[ev.pairs].ravel(), weights=np.einsum("pij,pj->pi", ev.k_pair, vv).ravel(), minlength=n)
    assert np.linalg.norm(fd - kv) <= 1e-6 * np.linalg.norm(fd)


def test_self_contact_tangent_is_symmetric(small_mesh):
    """Frictionless contact is conservative: each point's tangent is the Hessian of its penalty
    energy, symmetric to round-off (1e-12 of its largest entry)."""
    rng = np.random.default_rng(8)
    ev = evaluate(
        SelfContactLaw(PENALTY),
        build_wall_pairs(small_mesh),
        _squeezed_walls(small_mesh, 1e-4, rng),
        small_mesh.nodes_m,
        tangent=True,
    )
    k = ev.k_pair
    assert np.abs(k - k.transpose(0, 2, 1)).max() <= 1e-12 * np.abs(k).max()


def _two_blocks(n_xy: int, gap_m: float):
    """Two unit-thickness Q2 blocks, 2 x 2 mm, one above the other with flush faces; returns
    node positions, the combined boundary faces, each face's side label (A's top 0, B's bottom
    1) and the node sets of each block."""
    from skfem import ElementHex2, MeshHex1, MeshHex2

    lines = np.linspace(0.0, 2e-3, n_xy + 1)
    nodes, faces, sides, blocks = [], [], [], []
    offset = 0
    for k, (z0, z1) in enumerate(((0.0, 1e-3), (1e-3 + gap_m, 2e-3 + gap_m))):
        m2 = MeshHex2.from_mesh(MeshHex1.init_tensor(lines, lines, np.array([z0, 0.5 * (z0 + z1), z1])))
        elem = ElementHex2()
        zb = z1 if k == 0 else z0
        facets = m2.facets_satisfying(lambda x, zb=zb: np.abs(x[2] - zb) < 1e-12, boundaries_only=True)
        fs = _facet_set(m2, elem, facets)
        shift = {"dofs": fs.dofs + offset, "face_dofs": fs.face_dofs + offset, "nodes": fs.nodes + offset}
        faces.append(dataclasses.replace(fs, **shift))
        sides.append(np.full(fs.n_faces, k))
        x = np.asarray(m2.doflocs).T
        blocks.append(np.arange(x.shape[0]) + offset)
        nodes.append(x)
        offset += x.shape[0]
    merged = {f.name: np.concatenate([getattr(a, f.name) for a in faces]) for f in dataclasses.fields(faces[0])}
    return np.concatenate(nodes), type(faces[0])(**merged), np.concatenate(sides), blocks


@pytest.mark.parametrize("lateral_stretch", [1.0, 1.04])
def test_flush_blocks_pressed_together_transmit_a_uniform_pressure_exactly(lateral_stretch):
    """Contact patch test: two blocks with matching faces, both under the same homogeneous
    deformation (lateral stretch, through-thickness compression) and overlapped by a uniform
    10 um. Every contact point carries the same pressure eps * 10 um, and the contact forces on
    every node of both faces are exactly the consistent nodal forces p * integral(phi_a dA0) of
    that uniform pressure, opposite on the two faces, with no tangential part (1e-10 relative)."""
    nodes, faces, side, blocks = _two_blocks(n_xy=3, gap_m=0.0)
    walls = pair_facing_faces(faces, nodes, side, window_m=2.5e-3)
    F = np.diag([lateral_stretch, lateral_stretch, 0.97])
    u = nodes @ (F - np.eye(3)).T
    overlap = 1e-5
    u[blocks[1], 2] -= overlap
    law = SelfContactLaw(PENALTY)
    ev = evaluate(law, walls, u, nodes, tangent=False)
    n_points = faces.da.size
    assert ev.n_active == n_points  # every point of both faces, one pass each
    p = PENALTY * overlap
    assert ev.pressure_max_pa == pytest.approx(p, rel=1e-10)
    dofs = vector_dofs(walls.pair_nodes)
    f = -np.bincount(dofs[ev.pairs].ravel(), weights=ev.r_pair.ravel(), minlength=nodes.size).reshape(-1, 3)
    consistent = np.zeros(nodes.shape[0])
    np.add.at(consistent, faces.face_dofs, np.einsum("fqa,fq->fa", faces.phi_face, faces.da))
    on_a = np.unique(faces.face_dofs[side == 0])
    on_b = np.unique(faces.face_dofs[side == 1])
    scale = p * consistent[on_a].max()
    assert np.abs(f[on_a, 2] + p * consistent[on_a]).max() <= 1e-10 * scale
    assert np.abs(f[on_b, 2] - p * consistent[on_b]).max() <= 1e-10 * scale
    assert np.abs(f[:, :2]).max() <= 1e-10 * scale


@pytest.fixture(scope="module")
def pressed_small_finger(small_mesh):
    """The small finger with self-contact solved to 40 kPa, with every increment's log."""
    law = SelfContactLaw(PENALTY)
    model = FingerModel(small_mesh, KE_575_U, self_contact_law=law)
    solver = NewtonSolver(model, make_linear_solver("auto"), NewtonSettings())
    state = solver.initial_state()
    steps = []
    for p in (10e3, 20e3, 30e3, 40e3):
        state, logs = solver.advance(state, p)
        steps.append((p, state.evaluation, logs))
    solver.linear_solver.release()
    return steps


def test_walls_overlap_less_than_two_percent_of_their_thickness(pressed_small_finger):
    """At every converged pressure the walls touch (self-contact active from 20 kPa) and the
    largest remaining overlap is below 2 % of the 1 mm wall."""
    active = [ev.self_contact.active for _, ev, _ in pressed_small_finger]
    assert all(active[1:])
    for _, ev, _ in pressed_small_finger:
        assert ev.self_contact.overlap_max_m < 0.02 * SMALL.wall_thickness_m


def test_newton_converges_quadratically_with_the_walls_in_contact(pressed_small_finger):
    """Once the contact set has settled, each Newton step squares the residual: over the last
    iterations of the 40 kPa increment, with |R|/|f| below 1e-3, log r_(k+1) / log r_k >= 1.6
    (quadratic is 2; a tangent that missed the contact's sliding terms converges linearly)."""
    _, ev, logs = pressed_small_finger[-1]
    assert ev.self_contact.active
    r = [x for x in logs[-1].residual_ratios if x < 1e-3]
    assert len(r) >= 2
    for a, b in zip(r[:-1], r[1:], strict=False):
        if b > 1e-13:  # below that the round-off floor of |R| sets the ratio
            assert np.log(b) / np.log(a) >= 1.6, logs[-1].residual_ratios


def test_an_overlapping_point_behind_a_concave_seam_stays_in_contact_under_the_robust_search():
    """Two flush blocks; the lower one's top face is folded into a shallow valley (slope 0.05)
    along a seam between two of its faces, and the upper block is pressed 10 um into it and
    shifted so that one column of its Gauss points sits over the seam. Those points project just
    outside both faces of the seam (by about 10 um x 0.05 = 0.5 um): the default search
    (``nearest-4``, a 1e-9 edge tolerance) drops them from the contact, overlap and all, which
    makes the penalty energy jump as a point crosses the seam; the robust search keeps every
    overlapping point. Shifting the upper block from 1 um before the seam to 1 um past it changes
    the robust energy by under 0.5 % (measured 0.15 %: the valley's slope), the default one's by
    more than 2 % (measured 3.8 %: a column of 9 of the 81 points dropped)."""
    nodes, faces, side, blocks = _two_blocks(n_xy=3, gap_m=0.0)
    walls = pair_facing_faces(faces, nodes, side, window_m=2.5e-3)
    seam_x = 2e-3 / 3
    top_a = np.unique(faces.face_dofs[side == 0])
    slope, overlap = 0.05, 1e-5
    gauss_x_b = faces.x_ref[side == 1][..., 0]
    # the upper block's Gauss point nearest the seam, moved onto it
    shift = seam_x - gauss_x_b.ravel()[np.argmin(np.abs(gauss_x_b.ravel() - seam_x))]

    def state(dx: float) -> np.ndarray:
        u = np.zeros_like(nodes)
        u[top_a, 2] = slope * np.abs(nodes[top_a, 0] - seam_x)
        u[blocks[1], 0] = shift + dx
        u[blocks[1], 2] = -overlap
        return u

    n_robust = {}
    for search in ("nearest-4", "robust"):
        ev = evaluate(SelfContactLaw(PENALTY, search=search), walls, state(0.0), nodes, tangent=False)
        n_robust[search] = ev.n_active
    # every point of the upper face overlaps the valley (it sits 10 um below the valley's bottom):
    # under the robust search all of them count in their pass
    n_upper = int(faces.da[side == 1].size)
    upper_active = n_robust["robust"] - int(faces.da[side == 0].size)
    assert upper_active >= n_upper
    assert n_robust["nearest-4"] < n_robust["robust"]

    def energy_change(search: str) -> float:
        e = [
            evaluate(SelfContactLaw(PENALTY, search=search), walls, state(dx), nodes, tangent=False).energy_j
            for dx in (-1e-6, 1e-6)
        ]
        return abs(e[1] - e[0]) / (0.5 * (e[0] + e[1]))

    assert energy_change("robust") <= 0.005
    assert energy_change("nearest-4") >= 0.02
