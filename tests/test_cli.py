"""The softgrip command line."""

from __future__ import annotations

import subprocess
import sys

from softgrip_env.cli import COMMANDS


def test_help_lists_every_subcommand():
    out = subprocess.run([sys.executable, "-m", "softgrip_env.cli", "--help"], capture_output=True, text=True)
    assert out.returncode == 0
    for name in COMMANDS:
        assert name in out.stdout, name


def test_unknown_subcommand_fails_with_usage():
    out = subprocess.run([sys.executable, "-m", "softgrip_env.cli", "no-such-command"], capture_output=True, text=True)
    assert out.returncode == 2
    assert "invalid choice" in out.stderr
