"""The FEM pressure loop: solve a :class:`~softgrip_env.fem.sweep_config.SweepConfig` pressure by pressure.

:func:`run_pressure_sweep` meshes the finger, solves the pressures of a configuration in
ascending order (each one converged by :class:`softgrip_env.fem.solver.NewtonSolver` with its
own adaptive sub-steps), and returns a :class:`~softgrip_env.fem.sweep_result.SweepResult` with
one row per pressure. With a checkpoint path it saves the converged state after every pressure
(:mod:`softgrip_env.fem.checkpoint`) and, when started again with the same configuration,
resumes from the last converged pressure. A sweep that fails to converge raises
:class:`NonConvergenceError` naming the pressure reached; nothing but the checkpoint is written
then. :func:`run_and_write` runs a sweep beside its output CSV and writes the CSV and its sidecar
(:mod:`softgrip_env.fem.sweep_files`).
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np

from softgrip_env import units
from softgrip_env.fem.checkpoint import checkpoint_path_for, load_checkpoint, save_checkpoint
from softgrip_env.fem.linear_solvers import make_linear_solver
from softgrip_env.fem.mesh import MESH_LEVELS, build_finger_mesh
from softgrip_env.fem.model import FingerModel
from softgrip_env.fem.outputs import gauss_cauchy_stress_pa, nodal_cauchy_stress_pa, step_outputs
from softgrip_env.fem.solver import NewtonSolver, NonConvergenceError
from softgrip_env.fem.sweep_config import SweepConfig
from softgrip_env.fem.sweep_files import fem_source_state
from softgrip_env.fem.sweep_result import StepRecord, SweepResult
from softgrip_env.materials import von_mises_pa

__all__ = ["NonConvergenceError", "finger_problem", "run_and_write", "run_pressure_sweep"]


def finger_problem(config: SweepConfig) -> FingerModel:
    """The meshed finger problem that ``config`` describes: its mesh, material and contacts."""
    mesh = build_finger_mesh(config.geometry, config.mesh, config.element)
    return FingerModel(
        mesh,
        config.material,
        config.contact_law(),
        selective_volumetric=config.volumetric_integration == "reduced",
        free_ball=config.free_ball(),
        plate_law=config.plate_law(),
        self_contact_law=config.self_contact_law(),
        gravity_m_s2=config.gravity_m_s2(),
    )


def run_pressure_sweep(
    config: SweepConfig,
    *,
    checkpoint_path: str | os.PathLike | None = None,
    progress: bool = False,
    keep_fields: bool = False,
) -> SweepResult:
    """Solve the finger at every pressure of ``config``.

    Args:
        config: what to solve.
        checkpoint_path: save the state after each converged pressure here and resume from it
            when it matches ``config``; None disables checkpoints.
        progress: show a progress bar with per-step timing (tqdm, on stderr).
        keep_fields: keep the nodal displacement field of every pressure in the result.

    Returns:
        A :class:`SweepResult`.

    Raises:
        NonConvergenceError: Newton failed at the smallest increment; the message names the last
            converged pressure. The checkpoint (if any) keeps the progress made.
    """
    # tqdm.auto probes for a notebook front end (IPython) when imported: done when a sweep runs,
    # not when the FEM package is imported
    from tqdm.auto import tqdm

    t_start = time.perf_counter()
    source = fem_source_state()
    model = finger_problem(config)
    mesh, law = model.mesh, model.contact_law
    linear = make_linear_solver(config.solver)
    solver = NewtonSolver(model, linear, config.newton)
    setup_s = time.perf_counter() - t_start

    ckpt = Path(checkpoint_path) if checkpoint_path is not None else None
    state = solver.initial_state()
    steps: list[StepRecord] = []
    resumed = None
    if ckpt is not None:
        loaded = load_checkpoint(ckpt, config, model.n_free, mesh.outer.da.shape + (3,))
        if loaded is not None:
            state, steps = loaded
            resumed = state.pressure_pa
    fields: list[np.ndarray] | None = [] if keep_fields else None
    if keep_fields and steps:
        fields = None  # fields of checkpointed steps are not stored; do not return a partial list

    final_u = final_vm = final_ev = None
    todo = [p for p in config.pressures_pa if p > state.pressure_pa * (1 + 1e-12)]
    label = "free" if law is None else f"{config.case} RS {config.radial_spacing_m / units.MM:g} mm"
    label = f"{config.load_case}: {label}"
    bar = tqdm(
        total=len(config.pressures_pa),
        initial=len(config.pressures_pa) - len(todo),
        desc=f"fem-sweep {label}",
        unit="step",
        disable=not progress,
        file=sys.stderr,
    )
    try:
        for target in todo:
            t0 = time.perf_counter()
            state, logs = solver.advance(state, target)
            ev = state.evaluation
            u_nodes = model.nodal(state.u_free)
            out = step_outputs(
                mesh,
                config.material,
                model.kernel,
                u_nodes,
                ev.min_j,
                target,
                ev.contact,
                ball_radius_m=config.ball_diameter_m / 2,
                evaluation=ev,
            )
            wall = time.perf_counter() - t0
            rec = StepRecord(
                outputs=out,
                newton_iterations=sum(lg.iterations for lg in logs),
                increments=len(logs),
                wall_s=wall,
                residual_ratios=[lg.residual_ratios for lg in logs],
            )
            steps.append(rec)
            if fields is not None:
                fields.append(u_nodes)
            final_u = u_nodes
            final_ev = ev
            if ckpt is not None:
                save_checkpoint(ckpt, config, state, steps)
            bar.set_postfix_str(
                f"{target / units.KPA:g} kPa: {wall:.1f} s, {rec.newton_iterations} it, "
                f"tip dx {out.tip_displacement_m[0] / units.MM:.2f} mm"
                + (f", F {np.linalg.norm(out.contact_force_n):.3f} N" if out.in_contact else "")
            )
            bar.update(1)
    finally:
        bar.close()
        linear.release()
    if final_u is not None:
        sigma = gauss_cauchy_stress_pa(mesh, config.material, model.kernel, final_u)
        final_vm = von_mises_pa(nodal_cauchy_stress_pa(mesh, sigma))
    level = MESH_LEVELS[config.mesh]
    mesh_info = {
        "level": config.mesh,
        "element": config.element,
        "half_model": "y >= 0, symmetry plane y = 0",
        "max_cell_m": list(level.max_cell_m),
        "min_cells_per_interval": level.min_cells,
        "gauss_points_per_element": int(mesh.qp_ref.shape[1]),
        "n_elements": mesh.n_elements,
        "n_nodes": mesh.n_nodes,
        "n_dofs": mesh.n_dofs,
        "n_free_dofs": model.n_free,
        "n_chamber_faces": mesh.cavity.n_faces,
        "n_outer_faces": mesh.outer.n_faces,
        "tangent_nonzeros": model.pattern.nnz,
    }
    return SweepResult(
        config=config,
        steps=steps,
        mesh_info=mesh_info,
        solver_backend=linear.name,
        setup_s=setup_s,
        total_s=time.perf_counter() - t_start,
        assembly_s=solver.assembly_seconds,
        linear_solve_s=solver.linear_solve_seconds,
        resumed_from_pa=resumed,
        fields=fields,
        mesh=mesh,
        final_u_nodes=final_u,
        final_vm_nodes_pa=final_vm,
        final_evaluation=final_ev,
        source=source,
    )


def run_and_write(
    config: SweepConfig, csv_path: str | os.PathLike, *, progress: bool = True, resume: bool = True
) -> SweepResult:
    """Run a sweep with a checkpoint next to ``csv_path``, then write CSV + JSON and drop the checkpoint.

    Args:
        config: what to solve.
        csv_path: output CSV; the sidecar gets the same name with ``.json``.
        progress: show the progress bar.
        resume: continue from a matching checkpoint when one exists.

    Raises:
        NonConvergenceError: as :func:`run_pressure_sweep`; no CSV is written.
    """
    ckpt = checkpoint_path_for(csv_path)
    if not resume and ckpt.exists():
        ckpt.unlink()
    result = run_pressure_sweep(config, checkpoint_path=ckpt, progress=progress)
    result.write(csv_path)
    if ckpt.exists():
        ckpt.unlink()
    return result
