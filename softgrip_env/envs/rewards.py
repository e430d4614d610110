"""Shaping functions of the gripper tasks' reward terms: pure functions whose arguments carry units.

Every function returns a dimensionless score; the tasks weight them in their ``reward_weights``
mapping (see :class:`softgrip_env.envs.base.SoftGripEnv`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def saturating_ramp(value: float, full_at: float) -> float:
    """``clip(value / full_at, 0, 1)``: 0 at or below zero, rising linearly to 1 at ``full_at``.

    Args:
        value: the quantity, in the unit of ``full_at``.
        full_at: where the score reaches 1 (same unit as ``value``, > 0).

    Returns:
        The score (dimensionless, in [0, 1]).

    Raises:
        ValueError: ``full_at`` is not positive.
    """
    if not full_at > 0.0:
        raise ValueError(f"full_at={full_at!r} is invalid: it must be > 0")
    # min(max(x, 0.0), 1.0) for every float (NaN and -0.0 included), without the two calls (a per-step cost)
    x = value / full_at
    x = 0.0 if x < 0.0 else x
    return 1.0 if x > 1.0 else x


def balanced_grip(forces_n: Sequence[float] | np.ndarray, target_force_n: float) -> float:
    """Grip score: the weakest finger's normal force as a fraction of the target, capped at 1.

    It is 1 only when every finger presses on the object with at least ``target_force_n``, and 0
    as soon as one finger does not touch it, so it rewards a grip balanced over all fingers
    rather than one finger pushing hard.

    Args:
        forces_n: normal contact force of each finger on the object (N).
        target_force_n: force per finger at which the score saturates (N, > 0).

    Returns:
        ``min_i clip(F_i / target, 0, 1)`` (dimensionless, in [0, 1]).
    """
    values = forces_n.tolist() if isinstance(forces_n, np.ndarray) else forces_n  # a few values: Python's min
    return saturating_ramp(min(values), target_force_n)


def mean_pressure_fraction(pressure_cmd_pa: Sequence[float] | np.ndarray, max_pressure_pa: float) -> float:
    """Mean commanded chamber pressure as a fraction of the command range.

    Args:
        pressure_cmd_pa: commanded pressure of each chamber (Pa).
        max_pressure_pa: top of the command range (Pa, > 0).

    Returns:
        ``mean(p) / p_max`` (dimensionless, in [0, 1] for valid commands).
    """
    # a few values: Python's sum adds them in numpy's order, with less overhead
    values = pressure_cmd_pa.tolist() if isinstance(pressure_cmd_pa, np.ndarray) else list(pressure_cmd_pa)
    return sum(values) / (len(values) * max_pressure_pa)
