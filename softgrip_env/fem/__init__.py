"""Embedded hyperelastic FEM of the ribbed finger: chamber-pressure sweeps, free and against the ball.

The public entry point is :func:`run_pressure_sweep` with a :class:`SweepConfig`; it returns a
:class:`SweepResult` that writes the sweep CSV and its provenance JSON. The submodules are
imported lazily, so ``import softgrip_env.fem`` (and the CLI glue in
:mod:`softgrip_env.fem.sweep_command`) works without the optional ``fem`` extra installed;
scikit-fem, meshio and pypardiso are loaded only when a mesh is built or a solve runs.

Modules: :mod:`~softgrip_env.fem.mesh` (Q2 hexahedral half model), :mod:`~softgrip_env.fem.assembly`
(total-Lagrangian Yeoh kernel, sparse pattern), :mod:`~softgrip_env.fem.loads` (follower
pressure), :mod:`~softgrip_env.fem.contact` (frictional penalty contact with the rigid ball),
:mod:`~softgrip_env.fem.model` (residual and tangent), :mod:`~softgrip_env.fem.solver` (Newton,
energy line search, load stepping), :mod:`~softgrip_env.fem.linear_solvers` (PARDISO and
fallbacks), :mod:`~softgrip_env.fem.outputs` (reported quantities, VTU),
:mod:`~softgrip_env.fem.sweep_config` (what a sweep solves, load cases, fingerprint),
:mod:`~softgrip_env.fem.sweep_runner` (the pressure loop), :mod:`~softgrip_env.fem.checkpoint`
(resuming a killed sweep), :mod:`~softgrip_env.fem.sweep_result` and
:mod:`~softgrip_env.fem.sweep_files` (the result, its CSV + JSON), and
:mod:`~softgrip_env.fem.identification` (the stiffness scale and ball height search).
"""

from __future__ import annotations

import importlib

_LAZY = {
    "SweepConfig": "softgrip_env.fem.sweep_config",
    "SweepResult": "softgrip_env.fem.sweep_result",
    "run_pressure_sweep": "softgrip_env.fem.sweep_runner",
    "run_and_write": "softgrip_env.fem.sweep_runner",
    "CSV_COLUMNS": "softgrip_env.fem.sweep_files",
    "DEFAULT_PRESSURES_PA": "softgrip_env.fem.sweep_config",
    "NonConvergenceError": "softgrip_env.fem.solver",
    "NewtonSettings": "softgrip_env.fem.solver",
    "build_finger_mesh": "softgrip_env.fem.mesh",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'softgrip_env.fem' has no attribute {name!r}")
