"""The study's disk cache: one JSON file per finished task, named by the content hash of its inputs.

A task's key (:func:`task_key`) is the SHA-256 of its stage, the design's content hash (for the
FEM sweeps the hash of the part of the design they depend on, :attr:`Design.fem_hash`), the stage's
other inputs (pressures, spacing, object, the keys of the tasks it reads, settings) and the
package version, so a changed input or a new release computes again and anything else is read
back. Files are written atomically (:func:`softgrip_env.io_utils.atomic_write_json`) by the
process that drives the study, as each task finishes: a study that is killed keeps every task
finished before the kill, and workers on other machines need no shared disk. The cache counts
its hits and writes per stage.
"""

from __future__ import annotations

import hashlib
import json
from collections import Counter
from pathlib import Path
from typing import Any

from softgrip_env._version import __version__
from softgrip_env.io_utils import atomic_write_json

STAGES = ("sweep", "fit", "evaluate")
"""The stages of a design study, in order."""


def task_key(stage: str, design_hash: str, inputs: dict[str, Any]) -> str:
    """The content hash of one task: 24 hex digits of SHA-256 (module docstring)."""
    if stage not in STAGES:
        raise ValueError(f"stage={stage!r} is invalid: valid values are {STAGES}")
    text = json.dumps(
        {"stage": stage, "design": design_hash, "inputs": inputs, "package_version": __version__},
        sort_keys=True,
        separators=(",", ":"),
    )
    return hashlib.sha256(text.encode()).hexdigest()[:24]


class DiskCache:
    """Finished tasks under ``root/<stage>/<key>.json``.

    Attributes:
        root: the cache folder.
        hits: tasks read back, per stage.
        writes: tasks stored, per stage.
    """

    def __init__(self, root: str | Path):
        self.root = Path(root)
        self.hits: Counter[str] = Counter()
        self.writes: Counter[str] = Counter()

    def path(self, stage: str, key: str) -> Path:
        return self.root / stage / f"{key}.json"

    def get(self, stage: str, key: str) -> dict[str, Any] | None:
        """The stored result, or None. A file that does not parse (a disk fault) counts as missing."""
        path = self.path(stage, key)
        try:
            doc = json.loads(path.read_text())
        except FileNotFoundError:
            return None
        except (OSError, ValueError):
            return None
        if not isinstance(doc, dict) or doc.get("key") != key or "result" not in doc:
            return None
        self.hits[stage] += 1
        return doc["result"]

    def put(self, stage: str, key: str, label: str, result: dict[str, Any]) -> None:
        """Store one finished task atomically."""
        path = self.path(stage, key)
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_json(path, {"key": key, "stage": stage, "task": label, "result": result})
        self.writes[stage] += 1
