"""How the package's modules import each other: the layer contracts, and what a plain import loads.

The layers of ARCHITECTURE.md are machine-checked contracts (``[tool.importlinter]`` in
pyproject.toml, run here by ``lint-imports``). What a given import loads at run time is not in the
static graph (the package root defers the task registration until gymnasium is imported, and the
public names until they are used), so those claims are checked in a fresh interpreter.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _fresh(code: str) -> str:
    """stdout of ``code`` run in a new interpreter (nothing imported yet)."""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    return proc.stdout.strip()


def test_the_layer_contracts_hold():
    """Every contract in pyproject.toml is kept: the layers, no FEM below the experiments, Gymnasium only
    in the tasks, a light bottom layer, and no import cycle between subpackages."""
    lint = Path(sys.executable).with_name("lint-imports")
    proc = subprocess.run([str(lint), "--no-cache"], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "0 broken" in proc.stdout


def test_importing_the_package_loads_neither_mujoco_nor_gymnasium_nor_the_fem():
    """``import softgrip_env`` stays light, so MUJOCO_GL can still be chosen after it."""
    out = _fresh(
        "import sys, softgrip_env; "
        "print(*(m in sys.modules for m in ('mujoco', 'gymnasium')), "
        "any(m.startswith('softgrip_env.fem') for m in sys.modules))"
    )
    assert out.split() == ["False", "False", "False"]


def test_fem_users_never_load_gymnasium_or_mujoco():
    """The FEM (and its command glue) needs neither Gymnasium nor MuJoCo."""
    out = _fresh(
        "import sys, softgrip_env.fem, softgrip_env.fem.sweep_command, softgrip_env.sweep_format; "
        "print(*(m in sys.modules for m in ('gymnasium', 'mujoco', 'softgrip_env.envs')))"
    )
    assert out.split() == ["False", "False", "False"]


def test_the_tasks_are_registered_whichever_of_softgrip_env_and_gymnasium_is_imported_first():
    ids = "print(sorted(k for k in gymnasium.registry if k.startswith('SoftGrip/')))"
    expected = str(
        sorted(
            f"SoftGrip/{name}-v0"
            for name in ("StaticBall", "LiftingBall", "Grasp", "PickPlace", "StressAwareGrasp", "DisturbedLift")
        )
    )
    assert _fresh(f"import softgrip_env, gymnasium; {ids}") == expected
    assert _fresh(f"import gymnasium, softgrip_env; {ids}") == expected
    assert _fresh(f"import softgrip_env; import gymnasium.spaces as spaces; import gymnasium; {ids}") == expected
