"""Provenance of every file the package writes: one record, one writer, one reader.

:func:`provenance` is the record that a results folder's ``manifest.json``, a fitted actuation
file, a fitted fingertip-pad file, an FEM sweep's JSON sidecar and the benchmark JSON files all
carry at the top level of their document, under the names of :data:`RECORD_KEYS`:

``package_version``, ``python_version``, ``mujoco_version``
    versions of this package, of Python and of MuJoCo (None where MuJoCo is not installed);
``git_commit``
    the commit of the source tree the package runs from (None outside a git checkout);
``created_utc``
    when the record was made, ISO 8601 in UTC to the second (``2026-12-17T09:17:03Z``).

and, where the writer asks for them, ``versions`` (further distributions, e.g. the FEM's
numerical stack) and ``sources_modified`` (whether the sources that determine the file's
numbers differ from the commit). Versions are read from the installed distributions' metadata,
so asking for them imports nothing (MuJoCo included: the FEM's outputs can carry them without
loading it). An input file is named by its :func:`file_sha256` (the fitted files' sweeps, the
derived task constants' inputs); the machine a benchmark ran on is :func:`machine`.

Files written before this record had the FEM sidecar's ``versions.python``,
``versions.softgrip_env``, ``git.commit`` and ``git.fem_sources_modified`` and the fitted pad's
``fitted_at_utc``; :func:`read_provenance` reads both forms.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import os
import platform
import subprocess
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from softgrip_env._version import __version__

__all__ = [
    "RECORD_KEYS",
    "SourceState",
    "distribution_version",
    "file_sha256",
    "machine",
    "provenance",
    "read_provenance",
    "source_commit",
    "source_state",
    "utc_timestamp",
]

RECORD_KEYS = ("package_version", "python_version", "mujoco_version", "git_commit", "created_utc")
"""The keys every provenance record has, in the order it is written."""

OPTIONAL_KEYS = ("sources_modified", "versions")
"""The keys a record has where its writer asks for them."""

_LEGACY_KEYS = {
    "package_version": (("versions", "softgrip_env"),),
    "python_version": (("versions", "python"),),
    "git_commit": (("git", "commit"),),
    "created_utc": (("fitted_at_utc",),),
    "sources_modified": (("git", "fem_sources_modified"),),
}
"""Where files written before the one record kept each field (a path of keys into the document)."""

_PACKAGE_ROOT = Path(__file__).resolve().parent
"""``softgrip_env/``; its parent is the source tree's root in a checkout."""


@dataclass(frozen=True)
class SourceState:
    """The source tree at one moment.

    Attributes:
        commit: ``git rev-parse HEAD`` of the tree the package runs from, or None outside a checkout.
        modified: whether :attr:`paths` have uncommitted changes; None when no paths were asked
            about or outside a checkout.
        paths: the paths checked for changes, relative to the tree's root (none: not checked).
    """

    commit: str | None
    modified: bool | None = None
    paths: tuple[str, ...] = ()


def source_state(paths: Iterable[str] = ()) -> SourceState:
    """The commit of the source tree this package runs from and, for ``paths`` (relative to the
    tree's root, e.g. ``"softgrip_env/fem"``), whether they differ from it."""
    paths = tuple(paths)
    root = _PACKAGE_ROOT.parent
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=10, check=True
        ).stdout.strip()
        if not paths:
            return SourceState(commit or None)
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--", *paths],
            cwd=root,
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return SourceState(None, None, paths)
    return SourceState(commit or None, bool(dirty), paths)


def source_commit() -> str | None:
    """Commit of the source tree this package runs from, or None outside a git checkout."""
    return source_state().commit


def distribution_version(name: str) -> str | None:
    """Installed version of distribution ``name`` (e.g. ``"mujoco"``), None if it is not installed."""
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return None


def file_sha256(path: str | os.PathLike) -> str:
    """SHA-256 of a file's bytes (hex): how a written file names an input file it was made from."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def utc_timestamp() -> str:
    """Now, ISO 8601 in UTC to the second: the form of ``created_utc``."""
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


def provenance(*, source: SourceState | None = None, distributions: Iterable[str] = (), **extra: Any) -> dict[str, Any]:
    """The provenance record, then ``extra`` (which may add keys but not replace the record's).

    Args:
        source: the source tree's state to record (e.g. taken when a long run started, so that
            the record names the code that ran); None takes it now, without checking for changes.
            One taken with paths gives the record ``sources_modified`` (None outside a checkout).
        distributions: further distributions whose versions go under ``versions`` (none: no
            ``versions`` key).
        **extra: more top-level keys.

    Raises:
        ValueError: ``extra`` names a key of the record.
    """
    state = source_state() if source is None else source
    record: dict[str, Any] = {
        "package_version": __version__,
        "python_version": platform.python_version(),
        "mujoco_version": distribution_version("mujoco"),
        "git_commit": state.commit,
        "created_utc": utc_timestamp(),
    }
    if state.paths:
        record["sources_modified"] = state.modified
    names = tuple(distributions)
    if names:
        record["versions"] = {name: distribution_version(name) for name in names}
    clash = (set(RECORD_KEYS) | set(OPTIONAL_KEYS)) & set(extra)
    if clash:
        raise ValueError(f"provenance extra keys {sorted(clash)} would replace the record's own")
    record.update(extra)
    return record


def read_provenance(doc: Mapping[str, Any]) -> dict[str, Any]:
    """The provenance record of a written document, in :data:`RECORD_KEYS` names.

    Reads the record as :func:`provenance` writes it and the older forms (see the module's
    docstring). A field the document does not hold is None (``created_utc`` of a fitted actuation
    file written before it was recorded, for instance); ``versions`` is the further distributions'
    versions (empty where none were recorded) and ``sources_modified`` is None where not recorded.
    """
    out: dict[str, Any] = {}
    for key in RECORD_KEYS + ("sources_modified",):
        value = doc.get(key)
        for path in _LEGACY_KEYS.get(key, ()) if value is None else ():
            node: Any = doc
            for part in path:
                node = node.get(part) if isinstance(node, Mapping) else None
            if node is not None:
                value = node
                break
        out[key] = value
    versions = doc.get("versions")
    legacy = {name for path in _LEGACY_KEYS.values() for head, *rest in path if head == "versions" for name in rest}
    out["versions"] = {k: v for k, v in versions.items() if k not in legacy} if isinstance(versions, Mapping) else {}
    return out


def machine() -> dict[str, Any]:
    """The machine a benchmark runs on: CPU count, the CPUs this process may use, platform, processor."""
    return {
        "cpu_count": os.cpu_count(),
        "affinity": sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
    }
