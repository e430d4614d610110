"""Provenance of every file the package writes: one record, one writer.

:func:`provenance` is what a results folder's ``manifest.json``, a fitted actuation file, a fitted
fingertip-pad file and the benchmark JSON all carry: the package version, the Python and MuJoCo
versions, and the commit of the source tree (None outside a git checkout). Versions are read from
the installed distributions' metadata, so asking for them imports nothing (MuJoCo included: the
FEM's outputs can carry them without loading it).
"""

from __future__ import annotations

import importlib.metadata
import platform
import subprocess
from pathlib import Path
from typing import Any

from softgrip_env._version import __version__


def source_commit() -> str | None:
    """Commit of the source tree this package runs from, or None outside a git checkout."""
    try:
        result = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=Path(__file__).resolve().parent,
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return result.stdout.strip() or None


def distribution_version(name: str) -> str | None:
    """Installed version of distribution ``name`` (e.g. ``"mujoco"``), None if it is not installed."""
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return None


def provenance(**extra: Any) -> dict[str, Any]:
    """The provenance record: ``package_version``, ``python_version``, ``mujoco_version``, ``git_commit``,
    then ``extra`` (which may add keys but not replace these)."""
    record: dict[str, Any] = {
        "package_version": __version__,
        "python_version": platform.python_version(),
        "mujoco_version": distribution_version("mujoco"),
        "git_commit": source_commit(),
    }
    clash = set(record) & set(extra)
    if clash:
        raise ValueError(f"provenance extra keys {sorted(clash)} would replace the record's own")
    record.update(extra)
    return record
