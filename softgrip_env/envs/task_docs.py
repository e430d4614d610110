"""The observation tables of the task docstrings, built from the observation parts they document.

A task class whose docstring holds the line ``<observation table>`` gets it replaced, by
:func:`with_observation_table`, with the Markdown table of its parts (name, size for the default
three fingers, what it is, type and unit), so the tables of tasks that share parts are written once.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypeVar

from softgrip_env.envs.base import ObservationTerm

MARKER = "<observation table>"
"""The docstring line that the table replaces."""
DEFAULT_N_FINGERS = 3
"""Fingers of the documented sizes (dimensionless count): the paper's gripper."""

PART_DOCS: dict[str, tuple[str, str]] = {
    "chamber_pressure_fraction": ("filtered chamber pressure of each finger over p_max", "dimensionless (0-1)"),
    "bend_angle_rad": ("bend of each finger (its bend tendon's length)", "angle (rad)"),
    "tip_pos_m": ("tip material point of each finger (x, y, z per finger)", "position (m)"),
    "object_pos_m": ("object centre", "position (m)"),
    "object_vel_m_s": ("object velocity relative to the mount", "velocity (m/s)"),
    "contact_force_n": ("normal contact force of each finger on the object", "force (N)"),
    "mount_height_m": ("mount height above its start", "position (m)"),
    "mount_target_m": ("the mount's target height (the integrated speed command)", "position (m)"),
    "stress_limit_fraction": (
        "peak stress of each finger, then the object's contact stress under each, over the limits",
        "dimensionless (0-10)",
    ),
}
"""What each observation part is, and its type and unit, as the tables show them."""

T = TypeVar("T", bound=type)


def observation_table(terms: Sequence[ObservationTerm], extra_rows: Sequence[tuple[str, int, str, str]] = ()) -> str:
    """The Markdown table of ``terms`` (then ``extra_rows``: name, size, what, type and unit), indented
    as a class docstring's body."""
    rows = [(t.name, t.size(DEFAULT_N_FINGERS), *PART_DOCS[t.name]) for t in terms] + list(extra_rows)
    lines = ["| Part | Size | Observation | Type (Unit) |", "|------|------|-------------|-------------|"]
    lines += [f"| `{name}` | {size} | {what} | {unit} |" for name, size, what, unit in rows]
    return "\n".join(f"    {line}" for line in lines)


def with_observation_table(terms: Sequence[ObservationTerm], extra_rows: Sequence[tuple[str, int, str, str]] = ()):
    """Class decorator: replace the docstring's ``<observation table>`` line with the table of ``terms``.

    Raises:
        ValueError: the class docstring has no such line.
    """

    def decorate(cls: T) -> T:
        doc = cls.__doc__ or ""
        line = f"    {MARKER}"
        if line not in doc:
            raise ValueError(f"{cls.__name__}'s docstring has no line {MARKER!r}")
        cls.__doc__ = doc.replace(line, observation_table(terms, extra_rows))
        return cls

    return decorate


__all__ = ["PART_DOCS", "observation_table", "with_observation_table"]
