"""``softgrip rebuild``: the shipped derived data are current, and the pipeline notices when an
input moves.

Cost: about 10 s for the checks on the shipped tree (the asset stage regenerates the MJCF),
and about 30 s for the chain refit, which is the claim that the shipped fit is reproducible.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from softgrip_env.pipeline.command import all_stages, source_root
from softgrip_env.pipeline.fits import FitsStage, compare_fitted, fit_targets, next_version_name, refit
from softgrip_env.pipeline.runner import BLOCKED, CURRENT, MISSING, NEEDS_CHANGE, STALE, Tree, run
from softgrip_env.pipeline.task_constants import TaskConstantsStage, one_significant_figure
from softgrip_env.sweep_format import SELF_WEIGHT_FILE

ROOT = source_root()


@pytest.fixture(scope="module")
def shipped_report():
    return run(Tree(ROOT, progress=False), all_stages(), make=False)


def test_every_shipped_derived_file_is_current(shipped_report):
    """Fits, assets, task constants and result pages are what the code makes from the shipped sweeps
    now (regenerate with `softgrip rebuild`)."""
    bad = [(i.name, i.status, i.reason) for i in shipped_report if not i.ok]
    assert not bad


def _copy_tree(tmp_path: Path) -> Tree:
    """A tree with the shipped calibration data (the stages that read sweeps and fits need no more)."""
    shutil.copytree(ROOT / "calibration", tmp_path / "calibration")
    return Tree(tmp_path, progress=False, log=lambda _msg: None)


def test_a_sweep_that_is_not_there_is_reported_missing_not_current(tmp_path):
    """A shipped sweep's files removed (as on a checkout where a sweep has not been solved yet):
    the sweeps stage reports it missing, and nothing else."""
    tree = _copy_tree(tmp_path)
    for suffix in (".csv", ".json"):
        (tree.sweeps / "physical" / f"free_ball_rs40{suffix}").unlink()
    report = run(tree, all_stages()[:1], make=False)
    status = {i.name: i.status for i in report}
    assert status["calibration/fem_sweeps/physical/free_ball_rs40.csv"] == MISSING
    assert [name for name, st in status.items() if st != CURRENT] == [
        "calibration/fem_sweeps/physical/free_ball_rs40.csv"
    ]


def test_a_changed_sweep_makes_the_fits_that_use_it_stale(tmp_path):
    tree = _copy_tree(tmp_path)
    path = tree.sweeps / "ball_rs35.csv"
    lines = path.read_text().splitlines(keepends=True)
    lines[3] = lines[3].replace(",", ", ", 1)  # one more byte in one row: another file
    path.write_text("".join(lines))
    for item in FitsStage().check(tree):
        assert item.status == STALE and "ball_rs35.csv changed" in item.reason, item


def test_a_stale_sweep_blocks_the_fits_downstream(tmp_path):
    tree = _copy_tree(tmp_path)
    sidecar = tree.sweeps / "free.json"
    doc = json.loads(sidecar.read_text())
    doc["fingerprint"] = "0" * 16
    sidecar.write_text(json.dumps(doc))
    for item in FitsStage().check(tree):
        assert item.status == BLOCKED and "free.csv" in item.reason, item


def test_a_task_constant_that_the_data_no_longer_give_needs_a_code_change(tmp_path):
    """Halving the FEM's contact force at RS 30 mm moves the StaticBall target force off its code value."""
    tree = _copy_tree(tmp_path)
    path = tree.sweeps / "ball_rs30.csv"
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    k = header.index("contact_force_n")
    for j in range(1, len(lines)):
        cells = lines[j].split(",")
        cells[k] = repr(float(cells[k]) / 2)
        lines[j] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    status = {i.name: i for i in TaskConstantsStage().check(tree)}
    item = status["static_ball.DEFAULT_TARGET_FORCE_N"]
    assert item.status == NEEDS_CHANGE and "StaticBall" in item.reason
    assert status["calibration/derived/task_constants.json"].status == STALE


@pytest.mark.parametrize(
    "x, down, expected",
    [(0.2984, False, 0.3), (107.76, True, 100.0), (324.9, True, 300.0), (0.96, False, 1.0), (999.0, True, 900.0)],
)
def test_one_significant_figure(x, down, expected):
    assert one_significant_figure(x, down=down) == expected


def test_next_version_name_skips_existing_versions(tmp_path):
    (tmp_path / "chain_v4.json").write_text("{}")
    assert next_version_name(tmp_path, "chain_v3.json") == "chain_v5.json"


def test_the_shipped_chain_fit_is_reproduced_bit_for_bit_by_fitting_it_again(tmp_path):
    """The fit is deterministic: fitting the chain to the shipped sweeps gives the shipped file,
    every parameter, residual, onset and surrogate coefficient equal to the last bit (only the
    provenance and the fit's wall time differ)."""
    tree = Tree(ROOT, progress=False)
    target = next(t for t in fit_targets() if t.finger_model == "chain")
    new = refit(tree, target, tmp_path / target.file_name)
    shipped = json.loads((tree.fitted / target.file_name).read_text())
    assert compare_fitted(new, shipped) == []


def test_a_changed_self_weight_record_makes_only_the_chain_fit_stale(tmp_path):
    """The chain fit matches the FEM self-weight droop (its model's fits_self_weight); the rod and
    flex fits do not read the record, so a change to it leaves them current."""
    tree = _copy_tree(tmp_path)
    path = tree.sweeps / SELF_WEIGHT_FILE
    path.write_text(path.read_text().replace('"description"', '"description" ', 1))
    status = {i.name: i for i in FitsStage().check(tree)}
    chain = status["calibration/fitted/chain_v5.json"]
    assert chain.status == STALE and "self_weight.json changed" in chain.reason
    assert [i.status for n, i in status.items() if n != "calibration/fitted/chain_v5.json"] == [CURRENT, CURRENT]
