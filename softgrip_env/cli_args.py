"""Command-line values checked as they are parsed, in the flag's own unit (kPa, mm, s, dimensionless).

Each helper returns an ``argparse`` ``type=`` callable. A bad value ends the command with status
2 and one line naming the flag, the value as typed and the valid range in the flag's unit, e.g.
``softgrip lift: error: argument --pressure-kpa: -5 is outside the valid range [0, 100] kPa``.
The ranges come from the library's own limits where it has them (the actuation's pressure
ceiling, the default gripper's geometry: :func:`spacing_range_m`, :func:`ball_depth_range_m`).
:func:`check_flag` applies the same message to a range known only after parsing (the
``max_pressure_pa`` of the actuation file a run chose).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable, Iterator
from contextlib import contextmanager

from softgrip_env.geometry.gripper import GripperGeometry

ELASTOMER_YOUNG_MODULUS_RANGE_PA = (1e4, 1e8)
"""Young's moduli a fingertip wall may have (Pa): 10 kPa (the softest gels) to 100 MPa (hard
polyurethane); a modulus typed in Pa for MPa lands far above it."""

__all__ = [
    "ELASTOMER_YOUNG_MODULUS_RANGE_PA",
    "ball_depth_range_m",
    "check_flag",
    "text_file_flag",
    "integer",
    "number",
    "range_text",
    "spacing_range_m",
]


def range_text(lo: float, hi: float, unit: str, *, lo_open: bool = False, hi_open: bool = False) -> str:
    """``[lo, hi] unit`` with open ends shown as parentheses (``unit`` may be empty)."""
    text = f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
    return f"{text} {unit}" if unit else text


def _inside(v: float, lo: float, hi: float, lo_open: bool, hi_open: bool) -> bool:
    return math.isfinite(v) and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)


def number(
    lo: float, hi: float, unit: str = "", *, lo_open: bool = False, hi_open: bool = False
) -> Callable[[str], float]:
    """A ``type=`` for a finite number in ``[lo, hi]`` given in ``unit`` (NaN and inf are refused)."""

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            v = math.nan
        if not _inside(v, lo, hi, lo_open, hi_open):
            rng = range_text(lo, hi, unit, lo_open=lo_open, hi_open=hi_open)
            raise argparse.ArgumentTypeError(f"{text} is outside the valid range {rng}")
        return v

    parse.__name__ = "number"
    return parse


def integer(lo: int, hi: int) -> Callable[[str], int]:
    """A ``type=`` for a whole number in ``lo..hi``."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text} is not a whole number in {lo}..{hi}") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"{text} is outside the valid range {lo}..{hi}")
        return v

    parse.__name__ = "integer"
    return parse


def check_flag(
    flag: str, value: float, lo: float, hi: float, unit: str, *, why: str = "", lo_open: bool = False
) -> None:
    """Raise ``ValueError`` naming ``flag`` unless ``value`` (in ``unit``) lies in ``[lo, hi]``."""
    if not _inside(float(value), lo, hi, lo_open, False):
        rng = range_text(lo, hi, unit, lo_open=lo_open)
        raise ValueError(f"argument {flag}: {value:g} is outside the valid range {rng}" + (f" ({why})" if why else ""))


def spacing_range_m() -> tuple[float, float]:
    """Radial spacings RS the default gripper can have (m), lower end open.

    Above the ball's radius (:class:`~softgrip_env.geometry.gripper.GripperGeometry` refuses less)
    and up to the base plate's half size: further out the fingers no longer stand over the
    plate the scenes are built on, and a spacing typed in metres for millimetres lands there.
    """

    g = GripperGeometry()
    return g.ball_radius_m, g.base_plate_half_size_m


def ball_depth_range_m() -> tuple[float, float]:
    """Mounting face to ball centre depths of the default gripper (m), both ends open: the ball
    clear of the mounting plate and the base plate above the world floor (as GripperGeometry checks)."""

    g = GripperGeometry()
    return g.ball_radius_m, g.mount_height_m - g.ball_radius_m - g.base_plate_thickness_m


@contextmanager
def text_file_flag(flag: str, path: object, kind: str = "JSON") -> Iterator[None]:
    """Name ``flag`` when the file it gave is not UTF-8 text: a ``UnicodeDecodeError`` raised inside
    (directly, or as the cause of a reader's ``ValueError``) becomes one ``ValueError`` naming the
    flag, the file and what it should have been."""
    try:
        yield
    except UnicodeDecodeError as exc:
        raise ValueError(f"{flag}={path}: not a UTF-8 {kind} text file ({exc.reason})") from None
    except ValueError as exc:
        cause = exc.__cause__
        if isinstance(cause, UnicodeDecodeError):
            raise ValueError(f"{flag}={path}: not a UTF-8 {kind} text file ({cause.reason})") from None
        raise
