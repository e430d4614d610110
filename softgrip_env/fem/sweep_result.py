"""What a finished FEM pressure sweep holds: :class:`StepRecord` per pressure, :class:`SweepResult` per run.

:func:`softgrip_env.fem.sweep_runner.run_pressure_sweep` makes a :class:`SweepResult`; its CSV
rows, CSV text and JSON sidecar are made by :mod:`softgrip_env.fem.sweep_files` (the methods here
call it), and its VTU export by :mod:`softgrip_env.fem.outputs`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from softgrip_env.fem import sweep_files
from softgrip_env.fem.outputs import StepOutputs
from softgrip_env.fem.sweep_config import SweepConfig
from softgrip_env.provenance import SourceState

__all__ = ["StepRecord", "SweepResult"]


@dataclass
class StepRecord:
    """One converged pressure of a sweep.

    Attributes:
        outputs: the physical quantities.
        newton_iterations: linear solves used from the previous pressure (dimensionless count).
        increments: load increments used (dimensionless count).
        wall_s: wall time of the step (s).
        residual_ratios: |R|/|f| history of each increment (dimensionless).
    """

    outputs: StepOutputs
    newton_iterations: int
    increments: int
    wall_s: float
    residual_ratios: list[list[float]] = field(default_factory=list)


@dataclass
class SweepResult:
    """Rows and provenance of a finished sweep.

    Attributes:
        config: the configuration.
        steps: one record per pressure, ascending.
        mesh_info: element and dof counts.
        solver_backend: linear solver used.
        setup_s: meshing and assembly set-up time (s).
        total_s: wall time of the whole run, set-up included (s).
        assembly_s: time in residual/tangent assembly (s).
        linear_solve_s: time in factorisation and solves (s).
        resumed_from_pa: pressure the run resumed from (Pa), or None.
        fields: nodal displacements (n_nodes, 3) per pressure (m) when requested.
        mesh: the mesh (kept for VTU export and field post-processing).
        final_u_nodes: nodal displacements at the last pressure (n_nodes, 3) (m).
        final_vm_nodes_pa: nodal von Mises stress at the last pressure (n_nodes,) (Pa).
        final_evaluation: the converged evaluation at the last pressure (contacts included).
        source: the source commit and whether the FEM sources had uncommitted changes, taken when
            the run started (the code that produced the numbers), or None.
    """

    config: SweepConfig
    steps: list[StepRecord]
    mesh_info: dict
    solver_backend: str
    setup_s: float
    total_s: float
    assembly_s: float
    linear_solve_s: float
    resumed_from_pa: float | None = None
    fields: list[np.ndarray] | None = None
    mesh: object = None
    final_u_nodes: np.ndarray | None = None
    final_vm_nodes_pa: np.ndarray | None = None
    final_evaluation: object = None
    source: SourceState | None = None

    def csv_rows(self) -> list[dict]:
        """The CSV rows as dictionaries (edge units: mm, kPa, N); see :func:`sweep_files.csv_rows`."""
        return sweep_files.csv_rows(self)

    def to_csv_text(self) -> str:
        """The sweep CSV as text; see :func:`sweep_files.csv_text`."""
        return sweep_files.csv_text(self)

    def provenance(self) -> dict:
        """The JSON sidecar content (relative paths only); see :func:`sweep_files.sidecar_document`."""
        return sweep_files.sidecar_document(self)

    def write(self, csv_path: str | os.PathLike) -> tuple[Path, Path]:
        """Write the CSV and its JSON sidecar atomically (sidecar first, then the CSV).

        Returns:
            ``(csv_path, json_path)``.
        """
        return sweep_files.write_sweep_files(self, csv_path)

    def write_vtu(self, path: str | os.PathLike) -> None:
        """Write the last pressure's displacement and nodal von Mises fields as VTU (ParaView)."""
        # the FEM's solver side (scikit-fem, the fem extra) loads only when used
        from softgrip_env.fem.outputs import write_vtu

        if self.final_u_nodes is None or self.mesh is None:
            raise ValueError("write_vtu needs a result that solved at least one pressure in this run")
        extra = {} if self.final_vm_nodes_pa is None else {"von_mises_pa": self.final_vm_nodes_pa}
        write_vtu(path, self.mesh, self.final_u_nodes, extra)
