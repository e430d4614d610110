"""The finger under its own weight: a dead body-force load at zero chamber pressure.

The pressure sweeps leave gravity out, as the paper's static analyses do. Hanging from the mounting
plate, the finger is loaded along its length by its weight, and since its mass centroid lies
outboard of the strain-limiting base, that load also bends it. This module solves the same half
model for that load alone, so the fast MuJoCo fingers' zero-pressure droop can be checked against
the FEM rather than against a beam formula.

The body force ``rho g`` is a dead load (it does not follow the deformation), with nodal forces
``f_a = integral rho g phi_a dV`` (N) from the element's own shape functions and Gauss rule, and
the equilibrium ``f_int(u) = f_gravity`` is solved by Newton's method on the free dofs (the load is
small: a few iterations).

:func:`write_self_weight_file` writes the result as a JSON record; the shipped one,
``calibration/fem_sweeps/self_weight.json`` (default mesh, the paper's material), is the droop
that the chain fit matches (``softgrip_env.calibration.data.read_self_weight``).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from softgrip_env.fem.loads import gravity_load
from softgrip_env.fem.model import FingerModel
from softgrip_env.geometry.finger import FingerGeometry
from softgrip_env.materials import Yeoh
from softgrip_env.sweep_format import SELF_WEIGHT_FORMAT
from softgrip_env.units import GRAVITY_M_S2


@dataclass(frozen=True)
class SelfWeightResult:
    """The hanging finger at zero pressure under its own weight.

    Attributes:
        tip_disp_m: displacement of the tip material point in the finger frame (x towards the
            gripper axis, z up: the finger hangs along -z), (3,) (m).
        max_disp_m: largest nodal displacement magnitude (m).
        weight_n: weight of the full finger (both halves) (N).
        newton_iterations: Newton iterations to converge (dimensionless count).
        residual_ratio: final |R| / |f_gravity| on the free dofs (dimensionless).
        n_dofs: dofs of the half model (dimensionless count).
        wall_s: wall time of the solve (s).
    """

    tip_disp_m: np.ndarray
    max_disp_m: float
    weight_n: float
    newton_iterations: int
    residual_ratio: float
    n_dofs: int
    wall_s: float


def solve_self_weight(
    model: FingerModel,
    *,
    gravity_m_s2: np.ndarray | None = None,
    density_kg_m3: float | None = None,
    residual_rtol: float = 1e-8,
    max_iterations: int = 10,
    solver: str = "auto",
) -> SelfWeightResult:
    """Equilibrium of the finger under gravity alone (zero chamber pressure, no ball).

    Args:
        model: the finger problem; with a contact law the ball stays in place (it is far from the
            hanging finger at zero pressure, so it exerts nothing).
        gravity_m_s2: gravity in the finger frame, (3,) (m/s^2); default ``(0, 0, -9.81)``, the
            finger hanging from the mount.
        density_kg_m3: mass density (kg/m^3); default the material's.
        residual_rtol: convergence on |R| / |f_gravity| (dimensionless).
        max_iterations: Newton iteration cap (dimensionless count).
        solver: linear solver backend (see :func:`softgrip_env.fem.linear_solvers.make_linear_solver`).

    Raises:
        RuntimeError: Newton did not converge, or an element inverted.
    """
    # the FEM's solver side (scikit-fem, the fem extra) loads only when used
    from softgrip_env.fem.linear_solvers import make_linear_solver

    t0 = time.perf_counter()
    g = np.array([0.0, 0.0, -GRAVITY_M_S2]) if gravity_m_s2 is None else np.asarray(gravity_m_s2, float)
    rho = model.material.density_kg_m3 if density_kg_m3 is None else density_kg_m3
    mesh = model.mesh
    f_full = gravity_load(mesh, rho, g)
    f = f_full[model.free]
    scale = float(np.linalg.norm(f))
    # the half model carries half of the finger's weight (on the symmetry plane too)
    weight_n = 2.0 * float(np.linalg.norm(f_full.reshape(-1, 3).sum(axis=0)))
    linear = make_linear_solver(solver)
    u = np.zeros(model.n_free)
    contact = model.initial_contact_state()
    ratio = float("inf")
    iterations = 0
    try:
        for iterations in range(max_iterations + 1):
            ev = model.evaluate(u, 0.0, contact, tangent=iterations < max_iterations)
            if not ev.valid:
                raise RuntimeError("self-weight solve: an element inverted")
            r = ev.residual - f
            ratio = float(np.linalg.norm(r) / scale)
            if ratio <= residual_rtol:
                break
            if iterations == max_iterations:
                raise RuntimeError(
                    f"self-weight solve: no convergence in {max_iterations} iterations (|R|/|f| = {ratio:.3g})"
                )
            du = linear.solve(model.matrix(ev), -r, symmetric_upper=ev.symmetric)
            u = u + du
    finally:
        linear.release()
    un = model.nodal(u)
    return SelfWeightResult(
        tip_disp_m=un[mesh.tip_node].copy(),
        max_disp_m=float(np.linalg.norm(un, axis=1).max()),
        weight_n=weight_n,
        newton_iterations=iterations,
        residual_ratio=ratio,
        n_dofs=mesh.n_dofs,
        wall_s=time.perf_counter() - t0,
    )


def self_weight_document(
    result: SelfWeightResult, *, geometry: FingerGeometry, material: Yeoh, mesh_level: str
) -> dict[str, Any]:
    """A JSON-ready record of ``result``: the hanging finger's tip displacement (SI) with what was
    solved (finger geometry, material, mesh level) and the provenance record."""
    # imported here: the FEM's file helpers load only where files are written
    from softgrip_env.fem.sweep_files import FEM_DISTRIBUTIONS, fem_source_state
    from softgrip_env.provenance import provenance

    return {
        "format": SELF_WEIGHT_FORMAT,
        "description": (
            "FEM half model of one finger hanging from the mount at zero chamber pressure under its own "
            "weight (dead load, no ball); the tip material point's displacement in the finger frame "
            "(x towards the gripper axis, z up)"
        ),
        "config": {
            "geometry": dataclasses.asdict(geometry),
            "material": dataclasses.asdict(material),
            "mesh_level": mesh_level,
            "gravity_m_s2": GRAVITY_M_S2,
        },
        "tip_disp_m": [float(v) for v in result.tip_disp_m],
        "max_disp_m": result.max_disp_m,
        "weight_n": result.weight_n,
        "newton_iterations": result.newton_iterations,
        "residual_ratio": result.residual_ratio,
        "n_dofs": result.n_dofs,
        "wall_s": result.wall_s,
        **provenance(source=fem_source_state(), distributions=FEM_DISTRIBUTIONS),
    }


def write_self_weight_file(path: str | Path, *, geometry: FingerGeometry, material: Yeoh, mesh_level: str) -> dict:
    """Solve the hanging finger on ``mesh_level`` and write its record to ``path`` atomically; the record."""
    from softgrip_env.fem.mesh import build_finger_mesh
    from softgrip_env.io_utils import atomic_write_json

    result = solve_self_weight(FingerModel(build_finger_mesh(geometry, mesh_level), material))
    doc = self_weight_document(result, geometry=geometry, material=material, mesh_level=mesh_level)
    atomic_write_json(Path(path), doc)
    return doc
