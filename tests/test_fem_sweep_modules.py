"""The sweep's former module, ``softgrip_env.fem.sweep``, still serves code written against it.

The sweep was split into config, runner, checkpoint, result and files modules; the old path is
kept as a re-export for one release. Without a solve (a few milliseconds).
"""

from __future__ import annotations

import importlib

import pytest

from softgrip_env.fem import checkpoint, solver, sweep_config, sweep_files, sweep_result, sweep_runner

OLD_PUBLIC_NAMES = {
    # name in softgrip_env.fem.sweep before the split -> the module that owns it now
    "BALL_MODES": sweep_config,
    "CSV_COLUMNS": sweep_files,
    "DEFAULT_BALL_PLATE_STIFFNESS_N_M": sweep_config,
    "DEFAULT_FRICTION_COEFFICIENT": sweep_config,
    "DEFAULT_PENALTY_FACTOR": sweep_config,
    "DEFAULT_PRESSURES_PA": sweep_config,
    "FORMAT_VERSION": sweep_files,
    "LOAD_CASES": sweep_config,
    "CorruptCheckpointWarning": checkpoint,
    "NonConvergenceError": solver,
    "StepRecord": sweep_result,
    "SweepConfig": sweep_config,
    "SweepResult": sweep_result,
    "checkpoint_path_for": checkpoint,
    "run_and_write": sweep_runner,
    "run_pressure_sweep": sweep_runner,
}
"""Every public name the module had (its ``__all__`` and the names other code imported from it),
but ``git_info`` and ``package_versions``, which :mod:`softgrip_env.provenance` replaced."""


@pytest.mark.parametrize("name", sorted(OLD_PUBLIC_NAMES))
def test_old_import_path_names_the_same_object_as_its_new_module(name):
    """``from softgrip_env.fem.sweep import X`` gives the owner's object itself, not a copy, so
    ``isinstance`` checks, ``pytest.warns`` and monkeypatching through either path agree."""
    old = importlib.import_module("softgrip_env.fem.sweep")
    assert getattr(old, name) is getattr(OLD_PUBLIC_NAMES[name], name)


def test_package_lazy_names_resolve_to_the_new_modules():
    """``softgrip_env.fem.SweepConfig`` and friends come from the modules that own them."""
    import softgrip_env.fem as fem

    for name in ("SweepConfig", "SweepResult", "run_pressure_sweep", "run_and_write", "CSV_COLUMNS"):
        assert getattr(fem, name) is getattr(OLD_PUBLIC_NAMES[name], name)
