"""Every written file names where and when it was made in one record, and old files stay readable.

Fast: no solve, no simulation (about a second, most of it the git calls).
"""

from __future__ import annotations

import calendar
import importlib.metadata
import json
import platform
import re
import time
from pathlib import Path

import pytest

from softgrip_env._version import __version__
from softgrip_env.experiments.manifest import manifest
from softgrip_env.fem.sweep_config import SweepConfig
from softgrip_env.fem.sweep_files import FEM_DISTRIBUTIONS, FORMAT_VERSION, sidecar_document
from softgrip_env.fem.sweep_result import SweepResult
from softgrip_env.provenance import RECORD_KEYS, SourceState, provenance, read_provenance

CALIBRATION = Path(__file__).resolve().parents[1] / "calibration"

CLOCK_SLACK_S = 120.0
"""A record made during the test is stamped within this of the test's own clock: the stamp is to
the second, and a loaded 2-core CI machine can stall a process for tens of seconds."""


def _empty_sweep_result(source: SourceState | None = None) -> SweepResult:
    """A sweep result with no converged pressure: enough for its sidecar, no solve needed."""
    return SweepResult(
        config=SweepConfig(mesh="coarse", pressures_pa=(5e3,)),
        steps=[],
        mesh_info={},
        solver_backend="none",
        setup_s=0.0,
        total_s=0.0,
        assembly_s=0.0,
        linear_solve_s=0.0,
        source=source,
    )


def _written_documents() -> dict[str, dict]:
    return {
        "manifest.json": manifest("study", {"x_m": 1.0}, 0.5, ["a.csv"]),
        "sweep sidecar": sidecar_document(_empty_sweep_result()),
    }


@pytest.mark.parametrize("name", ["manifest.json", "sweep sidecar"])
def test_every_writer_puts_the_one_record_at_the_top_of_its_document(name):
    """The manifest and the FEM sweep sidecar carry the same provenance fields under the same
    names (the fitted files and benchmarks build theirs with the same call)."""
    doc = _written_documents()[name]
    assert [k for k in doc if k in RECORD_KEYS] == list(RECORD_KEYS)  # all of them, in one order
    record = read_provenance(doc)
    assert record["package_version"] == __version__
    assert record["python_version"] == platform.python_version()
    assert record["mujoco_version"] == importlib.metadata.version("mujoco")
    assert record["git_commit"] is None or re.fullmatch(r"[0-9a-f]{40}", record["git_commit"])


def test_the_record_is_stamped_now_in_utc_to_the_second():
    """``created_utc`` is ISO 8601 UTC (``...Z``) and names the moment the record was made."""
    before = time.time()
    stamp = provenance()["created_utc"]
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", stamp)
    made = calendar.timegm(time.strptime(stamp, "%Y-%m-%dT%H:%M:%SZ"))
    assert before - CLOCK_SLACK_S <= made <= time.time() + CLOCK_SLACK_S


def test_the_sweep_sidecar_records_the_source_state_of_the_run_and_the_fem_stack():
    """A sweep's sidecar names the commit and the source-change flag taken when its run started
    (not when the file is written) and the numerical libraries' versions."""
    doc = sidecar_document(_empty_sweep_result(SourceState("0" * 40, True, ("softgrip_env/fem",))))
    assert doc["format"] == FORMAT_VERSION
    assert doc["git_commit"] == "0" * 40 and doc["sources_modified"] is True
    assert tuple(doc["versions"]) == FEM_DISTRIBUTIONS
    assert doc["versions"]["numpy"]  # installed wherever the FEM runs
    outside_a_checkout = sidecar_document(_empty_sweep_result(SourceState(None, None, ("softgrip_env/fem",))))
    assert outside_a_checkout["git_commit"] is None and outside_a_checkout["sources_modified"] is None


def test_extra_keys_may_add_to_the_record_but_not_replace_it():
    """A writer's own keys sit beside the record; one that reuses a record name is refused, naming it."""
    assert provenance(study="x")["study"] == "x"
    with pytest.raises(ValueError, match="git_commit"):
        provenance(git_commit="abc")


def test_files_written_before_the_one_record_are_read_under_its_names():
    """The FEM sidecar's ``versions.python`` / ``versions.softgrip_env`` / ``git`` and the fitted
    pad's ``fitted_at_utc`` are read as the record's fields; the sidecar's library versions stay
    under ``versions`` without the two that moved."""
    sidecar_v1 = {
        "format": "softgrip-fem-sweep/1",
        "versions": {"python": "3.11.7", "softgrip_env": "0.1.0", "numpy": "2.4.6"},
        "git": {"commit": "d9f9a979fa0e0b39a680463178d4e544ba87ee64", "fem_sources_modified": True},
        "created_utc": "2026-12-17T09:17:03Z",
    }
    assert read_provenance(sidecar_v1) == {
        "package_version": "0.1.0",
        "python_version": "3.11.7",
        "mujoco_version": None,
        "git_commit": "d9f9a979fa0e0b39a680463178d4e544ba87ee64",
        "created_utc": "2026-12-17T09:17:03Z",
        "sources_modified": True,
        "versions": {"numpy": "2.4.6"},
    }
    pad_v1 = {"package_version": "0.1.0", "fitted_at_utc": "2026-12-13T03:50:26+00:00"}
    assert read_provenance(pad_v1)["created_utc"] == "2026-12-13T03:50:26+00:00"


def test_every_shipped_sweep_and_fitted_file_names_its_package_version_through_the_reader():
    """Data integrity: the shipped sweep sidecars (old format) name the commit they were made at,
    and every shipped fitted file the package version, read through :func:`read_provenance`."""
    sidecars = sorted((CALIBRATION / "fem_sweeps").rglob("*.json"))
    fitted = sorted((CALIBRATION / "fitted").glob("*.json"))
    assert len(sidecars) >= 14 and len(fitted) >= 6  # two load cases of seven sweeps; chain, rod, pads
    for path in sidecars:
        record = read_provenance(json.loads(path.read_text()))
        assert re.fullmatch(r"[0-9a-f]{40}", record["git_commit"] or ""), path.name
        assert record["package_version"] and record["created_utc"], path.name
    for path in fitted:
        assert read_provenance(json.loads(path.read_text()))["package_version"], path.name
