"""PPO trains on a rendering task under the README's ``MUJOCO_GL`` in either import order.

Each run is a fresh process (``scripts/ppo_smoke.py``): the crash this guards against happens when
a shared library is loaded, so it can only be seen in a process whose import order is the one
under test. Before the fix, the ``softgrip_env``-first order died with SIGSEGV (rc -11) under both
OSMesa and EGL (``softgrip_env._llvm_preload`` has the root cause).
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.rendering

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "ppo_smoke.py"

TIMESTEPS = 128
"""Two PPO updates of 64 steps: enough for stable-baselines3 to build its optimizer (which imports
torch._dynamo, and with it triton's LLVM) and to train after frames were rendered."""
RENDER_EVERY = 16
"""Frames rendered during training: one before torch loads, then one every 16 env steps."""


def _need_sb3() -> None:
    # CI installs the rl extra and sets REQUIRE_RENDERING=1: there the test must run, never skip
    if importlib.util.find_spec("stable_baselines3") is None and os.environ.get("REQUIRE_RENDERING") != "1":
        pytest.skip("needs the rl extra (stable-baselines3, torch)")


@pytest.mark.parametrize("import_first", ["softgrip_env", "torch"])
def test_ppo_trains_while_the_env_renders_whichever_of_torch_and_softgrip_env_is_imported_first(import_first):
    """With a GL backend loaded (a frame rendered before torch is imported, in the softgrip_env-first
    order), PPO builds its optimizer (importing torch._dynamo and triton), trains two updates while
    the env renders every 16 steps, and exits 0 with every frame a non-blank image."""
    _need_sb3()
    env = dict(os.environ)  # conftest chose the backend (osmesa in CI, as the README says)
    env.pop("PYOPENGL_PLATFORM", None)
    proc = subprocess.run(
        [
            sys.executable,
            str(SCRIPT),
            "--env-id",
            "SoftGrip/LiftingBall-v0",
            "--timesteps",
            str(TIMESTEPS),
            "--n-steps",
            "64",
            "--render-every",
            str(RENDER_EVERY),
            "--import-first",
            import_first,
        ],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    assert proc.returncode == 0, f"rc {proc.returncode}\n{proc.stdout[-2000:]}\n{proc.stderr[-4000:]}"
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    assert summary["num_timesteps"] == TIMESTEPS and summary["action_in_space"]
    # one frame before training, then one per RENDER_EVERY steps of the TIMESTEPS trained
    assert summary["frames_rendered"] == 1 + TIMESTEPS // RENDER_EVERY
    assert summary["mujoco_gl"] == env["MUJOCO_GL"]


def test_importing_mujoco_under_osmesa_before_softgrip_env_warns_that_torch_would_crash():
    """When Mesa's LLVM is already loaded (mujoco imported under OSMesa first) and triton is not, nothing
    can be fixed any more: importing softgrip_env warns once with the remedy instead of staying silent.
    Imported the other way round, triton's library is loaded first and there is no warning."""
    _need_sb3()
    env = dict(os.environ, MUJOCO_GL="osmesa")
    env.pop("PYOPENGL_PLATFORM", None)
    probe = (
        "import warnings, sys\n"
        "warnings.simplefilter('error')\n"  # the warning, if any, becomes the exit status
        "order = sys.argv[1].split(',')\n"
        "for name in order:\n"
        "    __import__(name)\n"
        "from softgrip_env import _llvm_preload\n"
        "print(_llvm_preload._state.get('result'))\n"
    )
    late = subprocess.run(
        [sys.executable, "-c", probe, "mujoco,softgrip_env"], capture_output=True, text=True, timeout=120, env=env
    )
    assert late.returncode != 0 and "will crash with SIGSEGV" in late.stderr, late.stderr[-2000:]
    early = subprocess.run(
        [sys.executable, "-c", probe, "softgrip_env,mujoco"], capture_output=True, text=True, timeout=120, env=env
    )
    assert early.returncode == 0, early.stderr[-2000:]
    assert early.stdout.strip() == "loaded"
