"""Checks of numeric inputs: a real or an integer in a valid range, with a message that names the field.

Every public dataclass and keyword argument that takes a number goes through :func:`check_real` or
:func:`check_int`:

* ``bool`` (and ``numpy.bool_``) is refused where a number is meant: ``True`` is not ``1.0``;
* any ``numbers.Real`` (``numbers.Integral`` for counts) is accepted, numpy scalars included
  (``np.float32(0.062)``, ``np.int64(8)``), and stored as a plain ``float`` (``int``);
* NaN and infinity are refused;
* the message names the field, its value, its unit and a non-empty valid range, and when the
  value would lie in the range in an edge unit (mm for m, kPa for Pa...) it says so, because that
  is the usual slip.

A wrongly typed value raises :class:`InvalidTypeError`, which is both a ``TypeError`` (what the
envs document for wrong types) and a ``ValueError`` (what the command line turns into a one-line
message). The physical ranges themselves are tabulated in :mod:`softgrip_env.ranges`.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np

from softgrip_env import units


class InvalidTypeError(TypeError, ValueError):
    """A value of the wrong type (a bool, a string, None...) where a number is meant."""


_EDGE_UNITS: dict[str, tuple[tuple[str, float], ...]] = {
    "m": (("mm", units.MM),),
    "Pa": (("kPa", units.KPA), ("MPa", units.MPA)),
    "s": (("ms", 1e-3),),
    "rad": (("degrees", units.DEG),),
}
"""Edge units a value in an SI unit is most often mistaken for (name, size in the SI unit)."""


def fmt(value: float) -> str:
    """A bound as people read it: ``0.03``, ``1e+05``, ``inf``."""
    return f"{value:.6g}"


def range_text(lo: float, hi: float, *, lo_open: bool = False, hi_open: bool = False, unit: str = "") -> str:
    """``[lo, hi] unit`` with the brackets showing open and closed ends (``inf`` ends are open)."""
    left = "(" if lo_open or lo == -math.inf else "["
    right = ")" if hi_open or hi == math.inf else "]"
    return f"{left}{fmt(lo)}, {fmt(hi)}{right}" + (f" {unit}" if unit else "")


def _inside(v: float, lo: float, hi: float, lo_open: bool, hi_open: bool) -> bool:
    return (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)


def _unit_hint(v: float, lo: float, hi: float, lo_open: bool, hi_open: bool, unit: str) -> str:
    if not (hi > 0 and v > 10 * hi):
        # a unit slip is a factor of 1000 or so; a value just above the range is no slip
        return ""
    for name, size in _EDGE_UNITS.get(unit, ()):
        if _inside(v * size, lo, hi, lo_open, hi_open):
            return f"; was it given in {name}? {fmt(v)} {name} is {fmt(v * size)} {unit}"
    return ""


def _is_bool(value: Any) -> bool:
    return isinstance(value, bool | np.bool_)


def is_real(value: Any) -> bool:
    """Whether ``value`` is a real number as :func:`check_real` takes it: any ``numbers.Real`` but a bool."""
    return isinstance(value, numbers.Real) and not _is_bool(value)


def is_integer(value: Any) -> bool:
    """Whether ``value`` is an integer as :func:`check_int` takes it: any ``numbers.Integral`` but a bool."""
    return isinstance(value, numbers.Integral) and not _is_bool(value)


def check_real(
    name: str,
    value: Any,
    lo: float = -math.inf,
    hi: float = math.inf,
    *,
    unit: str = "",
    lo_open: bool = False,
    hi_open: bool = False,
    reason: str = "",
    unit_hint: bool = True,
) -> float:
    """``value`` as a plain float, after checking that it is a finite real number in the range.

    Args:
        name: the field or argument, as the user spells it.
        value: what was given.
        lo: lower bound, in ``unit``.
        hi: upper bound, in ``unit``.
        unit: the SI unit of the value ("m", "Pa"...) or "" for a dimensionless one.
        lo_open: exclude ``lo`` itself.
        hi_open: exclude ``hi`` itself.
        reason: why the range is what it is, appended to the message (e.g. the field it depends on).
        unit_hint: when the value lies in the range once read in an edge unit (mm for m...), say
            so; off for bounds set by other fields, where the value itself is plausible.

    Returns:
        ``float(value)``.

    Raises:
        InvalidTypeError: a bool or anything that is not a ``numbers.Real``.
        ValueError: NaN, infinity or a value outside the range; also an empty range, which is a
            defect of the caller (the message then says so instead of printing an empty range).
    """
    lo, hi = float(lo), float(hi)
    if not (lo < hi or (lo == hi and not lo_open and not hi_open)):
        empty = range_text(lo, hi, lo_open=lo_open, hi_open=hi_open)
        why = f" ({reason})" if reason else ""
        raise ValueError(f"{name}={value!r} cannot be checked: its valid range {empty} is empty{why}")
    shown = range_text(lo, hi, lo_open=lo_open, hi_open=hi_open, unit=unit)
    why = f" ({reason})" if reason else ""
    if not is_real(value):
        raise InvalidTypeError(f"{name}={value!r} is invalid: it must be a real number, valid range is {shown}{why}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name}={value!r} is invalid: it must be a finite number, valid range is {shown}{why}")
    if not _inside(v, lo, hi, lo_open, hi_open):
        hint = _unit_hint(v, lo, hi, lo_open, hi_open, unit) if unit_hint else ""
        raise ValueError(f"{name}={value!r} is invalid: valid range is {shown}{why}{hint}")
    return v


def check_int(name: str, value: Any, lo: int, hi: int | None = None, *, reason: str = "") -> int:
    """``value`` as a plain int, after checking that it is an integer in ``lo..hi``.

    Args:
        name: the field or argument.
        value: what was given; any ``numbers.Integral`` but a bool (``np.int64(8)`` included).
        lo: smallest valid value.
        hi: largest valid value; None for no upper bound.
        reason: why the range is what it is, appended to the message.

    Raises:
        InvalidTypeError: a bool, a float (``8.0`` included) or anything else that is not an integer.
        ValueError: a value outside ``lo..hi``, or an empty range (a defect of the caller).
    """
    if hi is not None and hi < lo:
        why = f" ({reason})" if reason else ""
        raise ValueError(f"{name}={value!r} cannot be checked: its valid range {lo}..{hi} is empty{why}")
    shown = f"integers {lo}.." + ("" if hi is None else f"{hi}")
    why = f" ({reason})" if reason else ""
    if not is_integer(value):
        raise InvalidTypeError(f"{name}={value!r} is invalid: it must be an integer, valid range is {shown}{why}")
    v = int(value)
    if v < lo or (hi is not None and v > hi):
        raise ValueError(f"{name}={value!r} is invalid: valid range is {shown}{why}")
    return v


def check_bool(name: str, value: Any) -> bool:
    """``value`` as a plain bool; ``numpy.bool_`` is accepted, numbers and strings are not.

    Raises:
        InvalidTypeError: anything but a bool.
    """
    if not _is_bool(value):
        raise InvalidTypeError(f"{name}={value!r} is invalid: valid values are True, False")
    return bool(value)


def check_reals(
    name: str,
    values: Any,
    lo: float,
    hi: float,
    *,
    unit: str = "",
    lo_open: bool = False,
    hi_open: bool = False,
    reason: str = "",
) -> np.ndarray:
    """An array of finite reals in the range, as float64; the message names the first bad element.

    Args:
        name: the field or argument.
        values: a real number or an array-like of them (no bools).
        lo, hi, unit, lo_open, hi_open, reason: as :func:`check_real`.

    Raises:
        InvalidTypeError: booleans or anything that is not numeric.
        ValueError: a non-finite element or one outside the range.
    """
    arr = np.asarray(values)
    if arr.dtype == np.bool_ or not (np.issubdtype(arr.dtype, np.integer) or np.issubdtype(arr.dtype, np.floating)):
        raise InvalidTypeError(f"{name}={values!r} is invalid: it must hold real numbers")
    out = arr.astype(float)
    flat = out.ravel()
    above_lo = flat > lo if lo_open else flat >= lo
    below_hi = flat < hi if hi_open else flat <= hi
    bad = np.flatnonzero(~(np.isfinite(flat) & above_lo & below_hi))
    if bad.size:
        k = int(bad[0])
        where = "" if arr.ndim == 0 else f"[{k}]" if arr.ndim == 1 else f" (element {k})"
        check_real(f"{name}{where}", float(flat[k]), lo, hi, unit=unit, lo_open=lo_open, hi_open=hi_open, reason=reason)
    return out
