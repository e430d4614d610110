"""What the experiments share: the actuation's pressure bound.

:func:`max_pressure_pa` is the top of the chamber pressure command of a run's actuation (Pa).
MuJoCo clamps a control above its ``ctrlrange`` without a word, so every study checks its
pressures against it first (:func:`check_pressure_pa`). The contact sensors are read through
:class:`~softgrip_env.mjcf.queries.GripperQueries` (``net_contact_forces_n``, ``contact_found``), and
a batch's divergence is checked by :mod:`softgrip_env.mjcf.staircase`.
"""

from __future__ import annotations

from pathlib import Path

from softgrip_env.checks import check_real
from softgrip_env.mjcf.builder import resolve_actuation


def max_pressure_pa(actuation_file: str | Path | None, finger_model: str) -> float:
    """``max_pressure_pa`` of the actuation a run builds its model with (Pa).

    Raises:
        ValueError: the file cannot be read, or it is for another finger model.
    """
    return float(resolve_actuation(actuation_file, finger_model).max_pressure_pa)


def check_pressure_pa(name: str, value: float, limit_pa: float, *, allow_zero: bool = True) -> None:
    """Raise ``ValueError`` naming ``name`` unless ``value`` (Pa) lies in ``[0, limit_pa]`` (``(0, ...]``
    when ``allow_zero`` is False); booleans are refused, numpy scalars accepted."""
    check_real(name, value, 0.0, limit_pa, unit="Pa", lo_open=not allow_zero, reason="max_pressure_pa of the actuation")
