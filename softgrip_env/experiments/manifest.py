"""The ``manifest.json`` every experiment output folder gets: config, versions, commit, wall time."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from softgrip_env.io_utils import atomic_write_json
from softgrip_env.provenance import provenance, source_commit

__all__ = ["manifest", "source_commit", "write_manifest"]


def _jsonable(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {k: _jsonable(v) for k, v in dataclasses.asdict(value).items()}
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    if hasattr(value, "tolist"):
        return value.tolist()
    return value


def manifest(study: str, config: Any, wall_time_s: float, files: list[str], **extra: Any) -> dict[str, Any]:
    """The manifest document of one study run (config in SI, as its dataclass fields)."""
    doc = {
        "study": study,
        "config": _jsonable(config),
        "config_units": "SI (m, kg, s, N, Pa, rad)",
        **provenance(),
        "wall_time_s": wall_time_s,
        "files": files,
    }
    doc.update(_jsonable(extra))
    return doc


def write_manifest(
    out_dir: str | Path, study: str, config: Any, wall_time_s: float, files: list[str], **extra: Any
) -> Path:
    """Write ``out_dir/manifest.json`` atomically."""
    return atomic_write_json(Path(out_dir) / "manifest.json", manifest(study, config, wall_time_s, files, **extra))
