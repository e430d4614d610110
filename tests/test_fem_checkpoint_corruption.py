"""A corrupt FEM checkpoint is reported with its path, set aside, and the sweep starts over.

``tests/test_fem_solver.py`` runs a whole sweep over a truncated checkpoint and one of another
mesh; these tests cover the other kinds of damage of issue 15 (an empty file, a bad CRC, unreadable
metadata, non-finite values) directly on the loader, without a solve: a loader that returns None
makes :func:`softgrip_env.fem.sweep_runner.run_pressure_sweep` start from the initial state.
"""

from __future__ import annotations

import io
import json
import zipfile

import numpy as np
import pytest

from softgrip_env.fem import checkpoint
from softgrip_env.fem.checkpoint import CorruptCheckpointWarning
from softgrip_env.fem.solver import SolverState
from softgrip_env.fem.sweep_config import SweepConfig

N_FREE = 12
"""Free dofs of the stand-in state (the loader only checks shapes against what it is told)."""
CONTACT_SHAPE = (4, 9, 3)
CONFIG = SweepConfig(mesh="coarse", pressures_pa=(5e3, 10e3))


def _saved(tmp_path, config: SweepConfig = CONFIG, u_free: np.ndarray | None = None):
    path = checkpoint.checkpoint_path_for(tmp_path / "sweep.csv")
    u = np.linspace(0.0, 1e-3, N_FREE) if u_free is None else u_free
    state = SolverState(pressure_pa=5e3, u_free=u, contact=None, increment_pa=2e3)
    checkpoint.save_checkpoint(path, config, state, [])
    return path


def _load(path):
    return checkpoint.load_checkpoint(path, CONFIG, N_FREE, CONTACT_SHAPE)


def _flip_a_byte_of(path, member: str) -> None:
    """Change one byte inside ``member``'s data of the (uncompressed) npz, so its CRC-32 fails."""
    raw = bytearray(path.read_bytes())
    with zipfile.ZipFile(io.BytesIO(bytes(raw))) as zf:
        info = zf.getinfo(member)
    # local header: 30 bytes + name + extra field, then the data; flip the last data byte
    name_len = int.from_bytes(raw[info.header_offset + 26 : info.header_offset + 28], "little")
    extra_len = int.from_bytes(raw[info.header_offset + 28 : info.header_offset + 30], "little")
    end = info.header_offset + 30 + name_len + extra_len + info.compress_size - 1
    raw[end] ^= 0xFF
    path.write_bytes(bytes(raw))


def _empty(path) -> None:
    path.write_bytes(b"")


def _bad_crc(path) -> None:
    _flip_a_byte_of(path, "u_free.npy")


def _meta_not_json(path) -> None:
    arrays = dict(np.load(path))
    arrays["meta"] = np.frombuffer(b"\x00\xff not json", dtype=np.uint8)
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    path.write_bytes(buf.getvalue())


def _meta_without_steps(path) -> None:
    arrays = dict(np.load(path))
    meta = json.loads(bytes(arrays["meta"]).decode())
    del meta["steps"]
    arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    path.write_bytes(buf.getvalue())


@pytest.mark.parametrize("damage", [_empty, _bad_crc, _meta_not_json, _meta_without_steps], ids=lambda f: f.__name__)
def test_a_damaged_checkpoint_is_named_moved_aside_and_not_resumed(tmp_path, damage):
    """Zero bytes, a bad CRC, metadata that is not JSON or lacks its steps: the warning names the file
    and the cause, the file is renamed ``<name>.corrupt`` (so the next run does not trip on it), and
    the loader returns None, which starts the sweep over."""
    path = _saved(tmp_path)
    damage(path)
    with pytest.warns(CorruptCheckpointWarning, match="sweep.csv.checkpoint.npz could not be read") as record:
        assert _load(path) is None
    assert str(path) in str(record[0].message) and "starting the sweep over" in str(record[0].message)
    assert not path.exists() and path.with_name(path.name + ".corrupt").exists()


def test_a_checkpoint_with_non_finite_displacements_is_set_aside(tmp_path):
    """A NaN in the saved displacements would poison every later Newton step."""
    u = np.linspace(0.0, 1e-3, N_FREE)
    u[3] = np.nan
    path = _saved(tmp_path, u_free=u)
    with pytest.warns(CorruptCheckpointWarning, match="non-finite"):
        assert _load(path) is None
    assert path.with_name(path.name + ".corrupt").exists()


def test_an_intact_checkpoint_resumes_and_one_of_another_configuration_is_left_alone(tmp_path, recwarn):
    """The corruption check refuses only damage: an intact checkpoint gives its state back, and one
    written for another configuration is ignored without a warning and kept where it is."""
    path = _saved(tmp_path)
    state, steps = _load(path)
    assert state.pressure_pa == 5e3 and steps == [] and state.u_free.shape == (N_FREE,)
    other = _saved(tmp_path, config=SweepConfig(mesh="coarse", pressures_pa=(5e3, 20e3)))
    assert _load(other) is None
    assert other.exists() and not other.with_name(other.name + ".corrupt").exists()
    assert not [w for w in recwarn if issubclass(w.category, CorruptCheckpointWarning)]


def test_a_damaged_checkpoint_that_cannot_be_moved_aside_is_an_os_error_naming_it(tmp_path, monkeypatch):
    """Where the folder refuses the rename (read-only, say), the error names the checkpoint, both
    causes and the way out, instead of a bare traceback from the rename."""
    path = _saved(tmp_path)
    _empty(path)

    def refuse(src, dst):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(checkpoint.os, "replace", refuse)
    with pytest.raises(OSError, match=r"sweep.csv.checkpoint.npz could not be read \(EOFError.*Permission denied"):
        _load(path)
