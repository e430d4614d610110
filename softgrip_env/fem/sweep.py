"""Deprecated: the former home of the FEM pressure sweep, kept as a re-export for one release.

The sweep is now four modules: :mod:`~softgrip_env.fem.sweep_config` (:class:`SweepConfig`, the
load cases, the fingerprint), :mod:`~softgrip_env.fem.sweep_runner` (:func:`run_pressure_sweep`,
:func:`run_and_write`), :mod:`~softgrip_env.fem.checkpoint` (save, resume, corrupt files set
aside) and :mod:`~softgrip_env.fem.sweep_files` (the CSV and its JSON sidecar), with the result
types in :mod:`~softgrip_env.fem.sweep_result`. Import from those; this module only names their
public objects under the old path (the same objects, not copies) and goes in the next release.
``git_info`` and ``package_versions`` are gone: every written file's provenance is now
:func:`softgrip_env.provenance.provenance`.
"""

from __future__ import annotations

from softgrip_env.fem.checkpoint import CorruptCheckpointWarning, checkpoint_path_for
from softgrip_env.fem.solver import NonConvergenceError
from softgrip_env.fem.sweep_config import (
    BALL_MODES,
    DEFAULT_BALL_PLATE_STIFFNESS_N_M,
    DEFAULT_FRICTION_COEFFICIENT,
    DEFAULT_PENALTY_FACTOR,
    DEFAULT_PRESSURES_PA,
    LOAD_CASES,
    SweepConfig,
)
from softgrip_env.fem.sweep_files import CSV_COLUMNS, FORMAT_VERSION
from softgrip_env.fem.sweep_result import StepRecord, SweepResult
from softgrip_env.fem.sweep_runner import run_and_write, run_pressure_sweep

__all__ = [
    "BALL_MODES",
    "CSV_COLUMNS",
    "DEFAULT_BALL_PLATE_STIFFNESS_N_M",
    "DEFAULT_FRICTION_COEFFICIENT",
    "DEFAULT_PENALTY_FACTOR",
    "DEFAULT_PRESSURES_PA",
    "FORMAT_VERSION",
    "LOAD_CASES",
    "CorruptCheckpointWarning",
    "NonConvergenceError",
    "StepRecord",
    "SweepConfig",
    "SweepResult",
    "checkpoint_path_for",
    "run_and_write",
    "run_pressure_sweep",
]
