"""argparse types of the design commands: each checks a flag's value in its own unit (kPa, mm, kg)
and names the valid range, as :mod:`softgrip_env.cli_args` does for the other commands."""

from __future__ import annotations

import argparse

from softgrip_env import units
from softgrip_env.designs.evaluate import ObjectShape

_PRESSURE_RANGE_KPA = (0.0, 100.0)
"""Pressures a study takes (kPa): above 0 and up to the actuation's largest configurable bound."""


def kpa_list(text: str) -> tuple[float, ...]:
    """A ``type=`` for comma-separated pressures in kPa, each in (0, 100], strictly ascending; returns Pa."""
    lo, hi = _PRESSURE_RANGE_KPA
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a comma-separated list of pressures in kPa") from None
    if not values:
        raise argparse.ArgumentTypeError(f"{text!r} holds no pressure: give e.g. 20,40,60 (kPa)")
    for v in values:
        if not lo < v <= hi:
            raise argparse.ArgumentTypeError(f"{v:g} is outside the valid range ({lo:g}, {hi:g}] kPa")
    if any(b <= a for a, b in zip(values, values[1:], strict=False)):
        raise argparse.ArgumentTypeError(f"{text!r} is invalid: the pressures must be strictly ascending")
    return tuple(v * units.KPA for v in values)


def object_arg(text: str) -> ObjectShape:
    try:
        return ObjectShape.parse(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text} is not a whole number in 1..1024") from None
    if not 1 <= v <= 1024:
        raise argparse.ArgumentTypeError(f"{text} is outside the valid range 1..1024")
    return v


def mass_kg(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        v = float("nan")
    if not 0.001 < v <= 100.0:
        raise argparse.ArgumentTypeError(f"{text} is outside the valid range (0.001, 100] kg")
    return v
