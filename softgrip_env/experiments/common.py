"""What the experiments share: the actuation's pressure bound, the net contact force, batch divergence.

* :func:`max_pressure_pa` is the top of the chamber pressure command of a run's actuation (Pa).
  MuJoCo clamps a control above its ``ctrlrange`` without a word, so every study checks its
  pressures against it first (:func:`check_pressure_pa`).
* :func:`contact_sensor_adrs` and :func:`net_contact_forces_n` read the builder's contact sensors:
  the magnitude of the net force of each finger on the object, normal and friction together (N).
  That is the force the stress surrogates were fitted on (``calibration.surrogates``).
* :func:`check_batch_stable` turns a diverged simulation of a ``mujoco.batch.Batch`` (a
  BADQACC/BADQVEL/BADQPOS warning, after which MuJoCo resets it, or a non-finite state) into
  :class:`~softgrip_env.mjcf.control.SimulationUnstable` naming the case.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np

from softgrip_env.mjcf import names
from softgrip_env.mjcf.builder import resolve_actuation
from softgrip_env.mjcf.control import SimulationUnstable


def max_pressure_pa(actuation_file: str | Path | None, finger_model: str) -> float:
    """``max_pressure_pa`` of the actuation a run builds its model with (Pa).

    Raises:
        ValueError: the file cannot be read, or it is for another finger model.
    """
    return float(resolve_actuation(actuation_file, finger_model).max_pressure_pa)


def check_pressure_pa(name: str, value: float, limit_pa: float, *, allow_zero: bool = True) -> None:
    """Raise ``ValueError`` naming ``name`` unless ``value`` (Pa) lies in ``[0, limit_pa]`` (``(0, ...]``
    when ``allow_zero`` is False)."""
    v = float(value)
    ok = math.isfinite(v) and (v >= 0.0 if allow_zero else v > 0.0) and v <= limit_pa
    if not ok:
        bracket = "[" if allow_zero else "("
        raise ValueError(
            f"{name}={value!r} Pa is invalid: valid range is {bracket}0, {limit_pa:g}] Pa "
            "(max_pressure_pa of the actuation)"
        )


def contact_sensor_adrs(model, n_fingers: int) -> np.ndarray:
    """``sensordata`` address of the contact sensor (``found, fx, fy, fz``) of fingers ``0 .. n_fingers - 1``."""
    adrs = []
    for i in range(n_fingers):
        sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, names.contact_sensor(i))
        if sid < 0:
            raise ValueError(f"the model has no contact sensor {names.contact_sensor(i)!r}: build a scene with a ball")
        adrs.append(int(model.sensor_adr[sid]))
    return np.array(adrs, dtype=int)


def net_contact_forces_n(sensordata: np.ndarray, adrs: np.ndarray) -> np.ndarray:
    """Magnitude of each finger's net contact force on the object (N); ``sensordata`` is ``(..., nsensordata)``."""
    sd = np.asarray(sensordata)
    xyz = np.stack([sd[..., a + 1 : a + 4] for a in adrs], axis=-2)
    return np.linalg.norm(xyz, axis=-1)


def contact_found(sensordata: np.ndarray, adrs: np.ndarray) -> np.ndarray:
    """Whether each finger touches the object (the sensors' contact count > 0), shape ``(..., n_fingers)``."""
    sd = np.asarray(sensordata)
    return np.stack([sd[..., a] > 0 for a in adrs], axis=-1)


def _divergence_warnings():
    return (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQVEL, mujoco.mjtWarning.mjWARN_BADQPOS)


def check_batch_stable(b, qpos: np.ndarray, qvel: np.ndarray, describe: Callable[[int], str]) -> None:
    """Raise ``SimulationUnstable`` if a simulation of batch ``b`` diverged.

    Args:
        b: the ``mujoco.batch.Batch``; its ``warning`` counters (``nsim x mjNWARNING x 2``) are read.
        qpos, qvel: the batch's bound ``qpos`` and ``qvel`` (``nsim x ...``).
        describe: simulation index -> the case it runs, for the message.
    """
    kinds = _divergence_warnings()
    counts = np.asarray(b.warning)[:, [int(w) for w in kinds], 1]
    nonfinite = ~(np.isfinite(np.asarray(qpos)).all(axis=1) & np.isfinite(np.asarray(qvel)).all(axis=1))
    bad = np.flatnonzero((counts > 0).any(axis=1) | nonfinite)
    if bad.size == 0:
        return
    k = int(bad[0])
    warned = [w.name for w, c in zip(kinds, counts[k], strict=True) if c > 0]
    others = f"; {bad.size - 1} other case(s) of the batch diverged too" if bad.size > 1 else ""
    raise SimulationUnstable(
        f"{describe(k)} diverged (warnings: {warned or 'none'}; non-finite state: {bool(nonfinite[k])}){others}"
    )


def raise_batch_error(exc, describe: Callable[[int], str]) -> None:
    """Re-raise a ``mujoco.batch.SimulationError`` as ``SimulationUnstable`` naming the first failed case."""
    ids = list(getattr(exc, "ids", []))
    where = describe(int(ids[0])) if ids else "a case"
    raise SimulationUnstable(f"{where}: MuJoCo raised an error ({exc})") from exc
