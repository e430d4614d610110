"""A short stable-baselines3 PPO run on LiftingBall-v0 completes (the ``rl`` extra)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "ppo_smoke.py"


def test_ppo_trains_for_a_few_hundred_steps_on_lifting_ball_and_predicts_valid_actions():
    """256 environment steps of PPO (2 rollouts of 128) run without error and the trained policy's
    action lies in the action space. Not a learning test: 256 steps teach nothing. It runs in a
    subprocess without a GL backend: torch's triton and OSMesa's llvmpipe clash in one process."""
    pytest.importorskip("stable_baselines3", reason="needs the rl extra")
    env = dict(os.environ, MUJOCO_GL="disable")
    proc = subprocess.run(
        [sys.executable, str(SCRIPT), "--env-id", "SoftGrip/LiftingBall-v0", "--timesteps", "256"],
        capture_output=True,
        text=True,
        timeout=600,
        env=env,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    assert summary["num_timesteps"] == 256 and summary["action_in_space"]
