"""Checkpoints of a running FEM pressure sweep: the converged state after each pressure, and resuming.

:func:`save_checkpoint` writes the solver state and the steps so far to one ``.npz`` file
(atomically, the arrays plus a JSON ``meta`` record carrying the configuration's fingerprint);
:func:`load_checkpoint` gives them back for the same configuration, None for another, and sets an
unreadable file aside (:class:`CorruptCheckpointWarning`) so that the sweep starts over. The file
sits next to the sweep's CSV while it runs (:func:`checkpoint_path_for`).
"""

from __future__ import annotations

import dataclasses
import io
import json
import os
import warnings
from pathlib import Path

import numpy as np

from softgrip_env.fem.contact import ContactState
from softgrip_env.fem.model import ContactHistory
from softgrip_env.fem.outputs import StepOutputs
from softgrip_env.fem.solver import SolverState
from softgrip_env.fem.sweep_config import SweepConfig
from softgrip_env.fem.sweep_result import StepRecord
from softgrip_env.io_utils import atomic_write_bytes

__all__ = ["CorruptCheckpointWarning", "checkpoint_path_for", "load_checkpoint", "save_checkpoint"]


def checkpoint_path_for(csv_path: str | os.PathLike) -> Path:
    """The checkpoint file kept next to an output CSV while a sweep runs."""
    p = Path(csv_path)
    return p.with_name(p.name + ".checkpoint.npz")


def save_checkpoint(path: Path, config: SweepConfig, state: SolverState, steps: list[StepRecord]) -> None:
    meta = {
        "fingerprint": config.fingerprint(),
        "pressure_pa": state.pressure_pa,
        "previous_pressure_pa": state.previous_pressure_pa,
        "increment_pa": state.increment_pa,
        "steps": [
            {
                "outputs": {
                    k: (v.tolist() if isinstance(v, np.ndarray) else v)
                    for k, v in dataclasses.asdict(st.outputs).items()
                },
                "newton_iterations": st.newton_iterations,
                "increments": st.increments,
                "wall_s": st.wall_s,
                "residual_ratios": st.residual_ratios,
            }
            for st in steps
        ],
    }
    arrays = {"u_free": state.u_free, "meta": np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)}
    if state.previous_u_free is not None:
        arrays["previous_u_free"] = state.previous_u_free
    if state.contact is not None:
        if state.contact.ball is not None:
            arrays["anchor_m"] = state.contact.ball.anchor_m
        if state.contact.plate is not None:
            arrays["plate_anchor_m"] = state.contact.plate.anchor_m
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    atomic_write_bytes(path, buf.getvalue())


class CorruptCheckpointWarning(UserWarning):
    """A checkpoint could not be read; it was set aside and the sweep starts over."""


def load_checkpoint(path: Path, config: SweepConfig, n_free: int, contact_shape: tuple[int, ...]):
    """The state and steps saved in ``path`` for ``config``, or None.

    None when there is no checkpoint or it belongs to another configuration. A checkpoint that
    cannot be read (truncated, empty, bad CRC, wrong shapes for this mesh) is renamed to
    ``<name>.corrupt`` with a :class:`CorruptCheckpointWarning` naming it and the cause, so
    that the rerun starts over instead of failing until the file is removed by hand.
    """
    if not path.exists():
        return None
    try:
        with np.load(path) as data:
            meta = json.loads(bytes(data["meta"]).decode())
            if meta["fingerprint"] != config.fingerprint():
                return None
            u = data["u_free"].copy()
            prev = data["previous_u_free"].copy() if "previous_u_free" in data else None
            anchor = data["anchor_m"].copy() if "anchor_m" in data else None
            plate_anchor = data["plate_anchor_m"].copy() if "plate_anchor_m" in data else None
        for name, a, shape in (
            ("u_free", u, (n_free,)),
            ("previous_u_free", prev, (n_free,)),
            ("anchor_m", anchor, contact_shape),
            ("plate_anchor_m", plate_anchor, contact_shape),
        ):
            if a is not None and (a.shape != shape or not np.all(np.isfinite(a))):
                raise ValueError(f"{name} has shape {a.shape} or non-finite values; expected {shape}")
        steps = []
        for st in meta["steps"]:
            o = dict(st["outputs"])
            o["tip_displacement_m"] = np.asarray(o["tip_displacement_m"])
            o["contact_force_n"] = np.asarray(o["contact_force_n"])
            steps.append(
                StepRecord(
                    outputs=StepOutputs(**o),
                    newton_iterations=st["newton_iterations"],
                    increments=st["increments"],
                    wall_s=st["wall_s"],
                    residual_ratios=st["residual_ratios"],
                )
            )
        pressure = float(meta["pressure_pa"])
    except Exception as exc:  # any unreadable content: zip, npy, JSON, keys, types, shapes
        aside = path.with_name(path.name + ".corrupt")
        try:
            os.replace(path, aside)
        except OSError as move_exc:
            raise OSError(
                f"FEM checkpoint {path} could not be read ({type(exc).__name__}: {exc}) nor moved aside to "
                f"{aside} ({move_exc.strerror or move_exc}); remove it, or run without resuming"
            ) from exc
        warnings.warn(
            f"FEM checkpoint {path} could not be read ({type(exc).__name__}: {exc}); moved to {aside}, "
            "starting the sweep over",
            CorruptCheckpointWarning,
            stacklevel=3,
        )
        return None
    contact = None
    if anchor is not None or plate_anchor is not None:

        def _state(a):
            return None if a is None else ContactState(anchor_m=a, sliding=np.zeros(a.shape[:2], dtype=bool))

        contact = ContactHistory(ball=_state(anchor), plate=_state(plate_anchor))
    state = SolverState(
        pressure_pa=pressure,
        u_free=u,
        contact=contact,
        previous_pressure_pa=meta["previous_pressure_pa"],
        previous_u_free=prev,
        increment_pa=meta["increment_pa"],
    )
    return state, steps
