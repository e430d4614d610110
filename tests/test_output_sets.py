"""Output sets are complete or absent: kills, Ctrl-C, a full disk and unwritable targets.

The fault tests run the real ``softgrip`` command in a subprocess over a folder holding an
older set, signal it while its staging folder exists, and check that the target still holds the
old set byte for byte, that the next run removes the killed run's litter, and (where the next run
finishes) that the new set is complete. The in-process tests cover the staging machinery's other
paths: a simulated full disk and read-only file system, the fallback commit, and the repair of
runs killed while moving files in.
"""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from softgrip_env import cli, io_utils
from softgrip_env.experiments import paper_lift_command
from softgrip_env.experiments.free_ball_outputs import PAPER_LIFT_FILES
from softgrip_env.experiments.study_outputs import STUDY_FILES

REPO = Path(__file__).resolve().parents[1]
WAIT_S = 120.0
"""Longest wait for a subprocess to reach the point where it is signalled (s): generous for a
loaded 2-core CI machine; a healthy run gets there in a few seconds."""


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _stages(parent: Path, name: str) -> set[str]:
    return {p.name for p in parent.iterdir() if p.name.startswith(f".{name}{io_utils.STAGE_TAG}")}


def _litter(parent: Path) -> list[str]:
    return sorted(p.name for p in parent.rglob("*") if io_utils.STAGE_TAG in p.name)


def _as_foreground_job() -> None:
    """In the child, before exec: SIGINT at its default, as a shell starts a foreground command. A test
    suite started as a background job (``cmd &`` in a script) inherits SIGINT ignored, and the command
    would then never see the Ctrl-C these tests send."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(argv: list[str], log: Path) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(REPO), MKL_NUM_THREADS="1", OMP_NUM_THREADS="1")
    env.pop(cli.DEBUG_ENV, None)
    with log.open("w") as fh:
        return subprocess.Popen(
            [sys.executable, "-m", "softgrip_env.cli", *argv],
            stdout=fh,
            stderr=fh,
            env=env,
            preexec_fn=_as_foreground_job,
        )


def _wait_for(condition, proc: subprocess.Popen, log: Path) -> None:
    t_end = time.monotonic() + WAIT_S
    while not condition():
        assert proc.poll() is None, f"the command ended (status {proc.returncode}) first:\n{log.read_text()}"
        assert time.monotonic() < t_end, f"timed out waiting:\n{log.read_text()}"
        time.sleep(0.02)


def _signal_mid_run(proc: subprocess.Popen, sig: int, log: Path) -> int:
    """Send ``sig`` to a command that is still running and return its exit status."""
    assert proc.poll() is None, f"the command ended before the signal:\n{log.read_text()}"
    proc.send_signal(sig)
    return proc.wait(timeout=WAIT_S)


def _old_set(folder: Path, names) -> dict[str, bytes]:
    folder.mkdir(parents=True)
    for name in names:
        (folder / name).write_bytes(f"old {name}\n".encode())
    return _snapshot(folder)


def test_lift_killed_mid_run_keeps_the_old_set_and_the_next_run_writes_a_complete_new_one(tmp_path):
    """SIGKILL while the lift runs leaves the old set untouched (only the hidden stage is left);
    the next run removes that stage and puts a complete new set in place (every file the
    manifest lists is there and none of the old bytes remain)."""
    target = tmp_path / "lift"
    old = _old_set(target, [n for n in PAPER_LIFT_FILES if not n.endswith((".mp4", ".gif"))])
    argv = ["lift", "--no-video", "--out", str(target)]
    log = tmp_path / "killed.log"
    proc = _start(argv, log)
    _wait_for(lambda: _stages(tmp_path, "lift"), proc, log)
    time.sleep(0.3)  # into the simulation or the plots
    assert _signal_mid_run(proc, signal.SIGKILL, log) == -signal.SIGKILL
    assert _snapshot(target) == old
    assert _litter(tmp_path)  # the killed run's stage, which the next run must remove

    done = subprocess.run(
        [sys.executable, "-m", "softgrip_env.cli", *argv],
        capture_output=True,
        text=True,
        env=dict(os.environ, PYTHONPATH=str(REPO)),
    )
    assert done.returncode == 0, done.stderr
    assert _litter(tmp_path) == []
    new = _snapshot(target)
    manifest = json.loads(new["manifest.json"])
    assert set(manifest["files"]) == set(new)
    assert all(new[name] != old.get(name) for name in new)
    assert json.loads(new["lift.json"])["load_cases"]["no_gravity"]["mujoco"]["lifted"] is True  # README


def test_study_killed_then_interrupted_keeps_the_old_set_and_leaves_no_litter(tmp_path):
    """SIGKILL during the static-ball study leaves the old set and a stale stage; the next run
    removes the stale stage, and Ctrl-C (SIGINT) of that run ends it with status 130 and one line,
    removing its own stage: the old set is still there, byte for byte, with no litter."""
    target = tmp_path / "study"
    old = _old_set(target, [n for n in STUDY_FILES if "." in n])
    argv = ["study", "static-ball", "--out", str(target)]
    log = tmp_path / "killed.log"
    proc = _start(argv, log)
    _wait_for(lambda: _stages(tmp_path, "study"), proc, log)
    time.sleep(0.3)
    assert _signal_mid_run(proc, signal.SIGKILL, log) == -signal.SIGKILL
    stale = _stages(tmp_path, "study")
    assert stale and _snapshot(target) == old

    log = tmp_path / "interrupted.log"
    proc = _start(argv, log)
    _wait_for(lambda: _stages(tmp_path, "study") - stale and not (_stages(tmp_path, "study") & stale), proc, log)
    assert _signal_mid_run(proc, signal.SIGINT, log) == 130
    lines = log.read_text().strip().splitlines()
    assert lines[-1].startswith("softgrip study: interrupted") and "Traceback" not in log.read_text()
    assert _litter(tmp_path) == []
    assert _snapshot(target) == old


def test_fem_sweep_killed_and_interrupted_keeps_the_old_pair_and_its_checkpoint(tmp_path):
    """fem-sweep (coarse mesh, two pressures) killed after its first pressure leaves the old CSV
    and JSON untouched and the checkpoint in place; an interrupted rerun (status 130) removes the
    stale stage and its own and keeps the checkpoint byte for byte, so a later run resumes (that a
    resumed sweep matches an uninterrupted one bit for bit is test_fem_solver's, and the command's
    commit of a finished pair is test_fem_commands')."""
    folder = tmp_path / "sweeps"
    old = _old_set(folder, ["free.csv", "free.json"])
    argv = ["fem-sweep", "--mesh", "coarse", "--pressures-kpa", "0.2,0.4", "--out", str(folder / "free.csv"), "--quiet"]
    ckpt = folder / "free.csv.checkpoint.npz"
    log = tmp_path / "killed.log"
    proc = _start(argv, log)
    _wait_for(ckpt.exists, proc, log)
    assert _signal_mid_run(proc, signal.SIGKILL, log) == -signal.SIGKILL
    saved = ckpt.read_bytes()
    stale = _stages(folder, "free.csv")
    assert stale and {k: v for k, v in _snapshot(folder).items() if k in old} == old

    log = tmp_path / "interrupted.log"
    proc = _start(argv, log)
    _wait_for(lambda: _stages(folder, "free.csv") - stale and not (_stages(folder, "free.csv") & stale), proc, log)
    assert _signal_mid_run(proc, signal.SIGINT, log) == 130
    assert "Traceback" not in log.read_text()
    assert _litter(folder) == [] and ckpt.read_bytes() == saved
    assert {k: v for k, v in _snapshot(folder).items() if k in old} == old


def _material_curves(out: Path, max_stretch: str) -> int:
    return cli.main(["material-curves", "--out", str(out), "--max-stretch", max_stretch])


def test_a_full_disk_midway_through_a_set_leaves_the_old_set_and_names_the_file(tmp_path, monkeypatch, capsys):
    """ENOSPC on the second file's fsync (where a full disk surfaces) ends material-curves with
    status 1 and one line naming the file it was writing and the cause; the old set is
    untouched and the stage is gone."""
    target = tmp_path / "material"
    assert _material_curves(target, "2") == 0
    old = _snapshot(target)
    capsys.readouterr()
    calls = []
    real_fsync = os.fsync

    def fsync(fd: int) -> None:
        calls.append(fd)
        if len(calls) == 2:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real_fsync(fd)

    monkeypatch.setattr(os, "fsync", fsync)
    assert _material_curves(target, "3") == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and os.strerror(errno.ENOSPC) in err
    assert str(target / "material_curves.csv") in err  # the second file written, by its final name
    assert _snapshot(target) == old
    assert _litter(tmp_path) == []


@pytest.mark.parametrize("how", ["read-only file system", "no write permission"])
def test_an_unwritable_target_is_refused_before_the_run_starts(tmp_path, monkeypatch, capsys, how):
    """A target on a read-only file system (the probe file fails with EROFS, as it does for root)
    or without write permission (os.access says no) ends lift with status 1 and one line naming
    the folder and the cause, before the simulation starts."""
    target = tmp_path / "lift"
    real_mkstemp, real_access = tempfile.mkstemp, os.access

    def mkstemp(*args, **kwargs):
        if str(kwargs.get("prefix", "")).startswith(".softgrip-probe-"):
            raise OSError(errno.EROFS, os.strerror(errno.EROFS))
        return real_mkstemp(*args, **kwargs)

    def access(path, mode, **kwargs):
        return False if Path(path) == tmp_path else real_access(path, mode, **kwargs)

    if how == "read-only file system":
        monkeypatch.setattr(tempfile, "mkstemp", mkstemp)
        cause = os.strerror(errno.EROFS)
    else:
        monkeypatch.setattr(os, "access", access)
        cause = os.strerror(errno.EACCES)

    def reproduce(*args, **kwargs):
        raise AssertionError("the lift ran although its output folder cannot be written")

    monkeypatch.setattr(paper_lift_command, "reproduce_paper_lift", reproduce)
    assert cli.main(["lift", "--no-video", "--out", str(target)]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and cause in err and str(tmp_path) in err
    assert list(tmp_path.iterdir()) == []


def test_the_fallback_commit_replaces_the_set_and_a_kill_between_its_renames_is_repaired(tmp_path, monkeypatch):
    """Without the atomic folder exchange the set is replaced by two renames; a run killed between
    them (the old set renamed aside, no target) gets the old set back on the next run."""
    monkeypatch.setattr(io_utils, "_exchange", lambda a, b: False)
    target = tmp_path / "out"
    _old_set(target, ["a.txt", "b.txt"])
    with io_utils.OutputFolder(target, ["a.txt", "b.txt"]) as stage:
        (stage / "a.txt").write_text("new a")
    assert _snapshot(target) == {"a.txt": b"new a"} and _litter(tmp_path) == []

    aside = tmp_path / f".out.old{io_utils.STAGE_TAG}killed"
    os.rename(target, aside)  # the state a kill between the two renames leaves
    folder = io_utils.OutputFolder(target, ["a.txt", "b.txt"])
    folder.prepare()
    folder.abort()
    assert _snapshot(target) == {"a.txt": b"new a"} and _litter(tmp_path) == []


def test_a_killed_file_set_is_finished_if_it_was_complete_and_dropped_if_not(tmp_path):
    """OutputFiles: a stale stage marked complete (killed while moving files in) is moved in by
    the next run; an unmarked one (killed while writing) is removed and touches no file."""
    folder = tmp_path / "sweeps"
    folder.mkdir()
    (folder / "free.csv").write_text("old csv")
    (folder / "free.json").write_text("new json")  # moved in before the kill
    marked = folder / f".free.csv{io_utils.STAGE_TAG}marked"
    marked.mkdir()
    (marked / ".complete").write_text("")
    (marked / "free.csv").write_text("new csv")
    unmarked = folder / f".free.csv{io_utils.STAGE_TAG}unmarked"
    unmarked.mkdir()
    (unmarked / "free.csv").write_text("half-written csv")
    files = io_utils.OutputFiles(folder, "free.csv")
    files.prepare()
    files.abort()
    assert _snapshot(folder) == {"free.csv": b"new csv", "free.json": b"new json"}


def test_the_stage_of_a_running_command_is_not_taken_for_litter(tmp_path):
    """A second run on the same target removes stale stages but not the one a live run holds."""
    target = tmp_path / "out"
    first = io_utils.OutputFolder(target, ["a.txt"])
    live = first.prepare()
    dead = tmp_path / f".out{io_utils.STAGE_TAG}dead"
    dead.mkdir()
    second = io_utils.OutputFolder(target, ["a.txt"])
    second.prepare()
    assert live.is_dir() and not dead.exists()
    second.abort()
    first.abort()
    assert _litter(tmp_path) == []


def test_a_kept_work_folder_survives_into_the_new_set(tmp_path):
    """A folder the command fills in place (the FEM backend's sweeps and checkpoints) is carried
    into the new set unchanged, and the old set's other files are replaced."""
    target = tmp_path / "study"
    (target / "fem_sweeps").mkdir(parents=True)
    (target / "fem_sweeps" / "ball_rs30.csv.checkpoint.npz").write_bytes(b"checkpoint")
    (target / "results.csv").write_text("old")
    with io_utils.OutputFolder(target, ["results.csv"], keep=["fem_sweeps"]) as stage:
        (stage / "results.csv").write_text("new")
    assert _snapshot(target) == {
        "fem_sweeps/ball_rs30.csv.checkpoint.npz": b"checkpoint",
        "results.csv": b"new",
    }
    assert _litter(tmp_path) == []
