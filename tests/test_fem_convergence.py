"""Mesh convergence of the finger FEM (slow: the fine mesh has about 150 k dofs).

Run with ``pytest -m slow tests/test_fem_convergence.py`` (several minutes on 2 cores);
``scripts/fem_mesh_convergence.py`` prints the full table reported in calibration/README.md.
"""

from __future__ import annotations

import numpy as np
import pytest

from softgrip_env import units
from softgrip_env.fem.sweep_config import SweepConfig
from softgrip_env.fem.sweep_runner import run_pressure_sweep


@pytest.mark.slow
def test_tip_displacement_at_30kpa_changes_less_than_2_percent_from_default_to_fine_mesh():
    """The default mesh is converged in tip displacement: splitting every
    interval (walls included) into at least two elements changes |tip| at 30 kPa by < 2 %."""
    tips = {}
    for level in ("default", "fine"):
        res = run_pressure_sweep(SweepConfig(mesh=level, pressures_pa=(30 * units.KPA,)))
        tips[level] = np.linalg.norm(res.steps[-1].outputs.tip_displacement_m)
    assert abs(tips["default"] / tips["fine"] - 1) < 0.02
