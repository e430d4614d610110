"""Sweep files (FEM or user data) and fitted-parameter files: reading and validating them.

Sweep CSV (format documented in ``calibration/README.md``): one row per pressure step, ascending,
with at least ``pressure_kpa``, ``tip_dx_mm``, ``tip_dz_mm`` (the tip material point's
displacement in the finger frame: x towards the gripper axis, z up). FEM sweeps written by
``softgrip fem-sweep`` carry all of :data:`FEM_COLUMNS`; a user's own data (an Ansys export, for
instance) needs only :data:`REQUIRED_COLUMNS`, plus ``spacing_mm`` and ``contact_force_n`` for
a ball case. Values are converted to SI on reading. Any defect raises :class:`SweepFormatError`
naming the file, the line and the column.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from softgrip_env import units
from softgrip_env.provenance import file_sha256
from softgrip_env.sweep_format import REQUIRED_COLUMNS, SELF_WEIGHT_FORMAT, SWEEP_COLUMNS

FEM_COLUMNS = SWEEP_COLUMNS
"""Columns every FEM sweep written by this package carries, in this order (extras may follow)."""

_UNIT = {"mm": units.MM, "kpa": units.KPA, "n": 1.0}


class SweepFormatError(ValueError):
    """A sweep file is malformed; the message names the file, the line and the column."""


@dataclass(frozen=True)
class Sweep:
    """One pressure sweep in SI units.

    Attributes:
        path: the file it came from.
        case: ``"free"`` or ``"ball"``.
        spacing_m: radial spacing of the ball case (m), None for free.
        pressure_pa: chamber pressures, ascending (Pa).
        tip_disp_m: tip displacement (dx, dy, dz) in the finger frame, shape (n, 3) (m).
        columns: every numeric column in SI, keyed by its name with the unit suffix replaced by
            the SI one (``contact_force_n``, ``finger_vm_avg_pa``, ``avg_total_deformation_m``...).
        sha256: hash of the file's bytes.
        friction_coefficient: the finger-ball Coulomb coefficient the FEM used
            (``config.friction_coefficient`` of the sidecar JSON that ``softgrip fem-sweep`` writes
            beside the CSV, dimensionless), or None for a file without one (a user's own data).
        ball_diameter_m: the ball's diameter (m) from the sidecar, None without one (the
            gripper's default ball).
        ball_center_depth_m: mounting face to ball centre (m) from the sidecar, None without one.
    """

    path: Path
    case: str
    spacing_m: float | None
    pressure_pa: np.ndarray
    tip_disp_m: np.ndarray
    columns: dict[str, np.ndarray] = field(repr=False)
    sha256: str = ""
    friction_coefficient: float | None = None
    ball_diameter_m: float | None = None
    ball_center_depth_m: float | None = None

    @property
    def contact_force_n(self) -> np.ndarray | None:
        """FEM finger-ball contact force magnitude per row (N), or None if the file has none."""
        return self.columns.get("contact_force_n")

    @property
    def in_contact(self) -> np.ndarray | None:
        v = self.columns.get("in_contact")
        return None if v is None else v.astype(bool)

    def onset_pressure_pa(self) -> float | None:
        """First pressure of the sweep with contact (Pa), None if no row is in contact."""
        c = self.in_contact
        if c is None and self.contact_force_n is not None:
            c = self.contact_force_n > 0
        if c is None or not c.any():
            return None
        return float(self.pressure_pa[np.argmax(c)])


def _si_name(column: str) -> tuple[str, float]:
    """``tip_dx_mm`` -> (``tip_dx_m``, 1e-3); ``finger_vm_avg_kpa`` -> (``finger_vm_avg_pa``, 1e3)."""
    for suffix, factor in _UNIT.items():
        if column.endswith("_" + suffix):
            si = {"mm": "m", "kpa": "pa", "n": "n"}[suffix]
            return column[: -len(suffix)] + si, factor
    return column, 1.0


def read_sweep(path: str | Path) -> Sweep:
    """Read and validate a sweep CSV.

    Raises:
        SweepFormatError: missing required column, text in a number field, NaN/inf, empty
            file, duplicated or non-ascending pressures, an unknown ``case``, a ball case
            without ``spacing_mm``; the message names file, line and column.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise SweepFormatError(f"{path}: cannot be read ({exc})") from exc
    reader = csv.reader(text.splitlines())
    try:
        header = [h.strip() for h in next(reader)]
    except StopIteration:
        raise SweepFormatError(f"{path}: line 1: empty file, expected a header with {REQUIRED_COLUMNS}") from None
    missing = [c for c in REQUIRED_COLUMNS if c not in header]
    if missing:
        raise SweepFormatError(f"{path}: line 1: missing column(s) {missing}; required: {list(REQUIRED_COLUMNS)}")
    if len(set(header)) != len(header):
        raise SweepFormatError(f"{path}: line 1: duplicated column names in {header}")
    numeric = [h for h in header if h != "case"]
    values: dict[str, list[float]] = {h: [] for h in numeric}
    cases: list[str] = []
    for lineno, row in enumerate(reader, start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != len(header):
            raise SweepFormatError(f"{path}: line {lineno}: {len(row)} fields, the header has {len(header)}")
        for name, cell in zip(header, row, strict=True):
            cell = cell.strip()
            if name == "case":
                if cell not in ("free", "ball"):
                    raise SweepFormatError(f"{path}: line {lineno}, column 'case': {cell!r} is not 'free' or 'ball'")
                cases.append(cell)
                continue
            if name == "spacing_mm" and cell == "":
                values[name].append(math.nan)
                continue
            try:
                v = float(cell)
            except ValueError:
                raise SweepFormatError(f"{path}: line {lineno}, column {name!r}: {cell!r} is not a number") from None
            if not math.isfinite(v):
                raise SweepFormatError(f"{path}: line {lineno}, column {name!r}: {cell!r} is not a finite number")
            values[name].append(v)
    n = len(values["pressure_kpa"])
    if n == 0:
        raise SweepFormatError(f"{path}: line 2: no data rows")
    p = np.array(values["pressure_kpa"])
    steps = np.diff(p)
    if np.any(steps <= 0):
        k = int(np.argmax(steps <= 0))
        kind = "duplicated" if steps[k] == 0 else "decreasing"
        raise SweepFormatError(
            f"{path}: line {k + 3}, column 'pressure_kpa': {kind} pressure {p[k + 1]} after {p[k]}; "
            "pressures must be strictly ascending"
        )
    if np.any(p < 0):
        k = int(np.argmax(p < 0))
        raise SweepFormatError(f"{path}: line {k + 2}, column 'pressure_kpa': negative pressure {p[k]}")
    case = (
        cases[0]
        if cases
        else ("ball" if "spacing_mm" in values and np.isfinite(values["spacing_mm"]).any() else "free")
    )
    if cases and any(c != case for c in cases):
        k = next(i for i, c in enumerate(cases) if c != case)
        raise SweepFormatError(
            f"{path}: line {k + 2}, column 'case': mixed cases in one sweep ({case!r}, {cases[k]!r})"
        )
    spacing = None
    if case == "ball":
        s = np.array(values.get("spacing_mm", [math.nan] * n))
        if not np.isfinite(s).all():
            k = int(np.argmax(~np.isfinite(s)))
            raise SweepFormatError(f"{path}: line {k + 2}, column 'spacing_mm': a ball case needs the radial spacing")
        if np.ptp(s) > 0:
            raise SweepFormatError(
                f"{path}: column 'spacing_mm': one sweep must have one spacing, found {sorted(set(s))}"
            )
        spacing = float(s[0]) * units.MM
    cols: dict[str, np.ndarray] = {}
    for name, vals in values.items():
        if name == "spacing_mm":
            continue
        si, factor = _si_name(name)
        cols[si] = np.asarray(vals, dtype=float) * factor
    dy = cols.get("tip_dy_m", np.zeros(n))
    tip = np.stack([cols["tip_dx_m"], dy, cols["tip_dz_m"]], axis=1)
    return Sweep(
        path=path,
        case=case,
        spacing_m=spacing,
        pressure_pa=cols["pressure_pa"],
        tip_disp_m=tip,
        columns=cols,
        sha256=file_sha256(path),
        **_sidecar_fields(path),
    )


def _sidecar_fields(path: Path) -> dict[str, float | None]:
    config = sidecar_config(path)
    return {
        "friction_coefficient": _sidecar_number(config, "friction_coefficient", path, positive=False),
        "ball_diameter_m": _sidecar_number(config, "ball_diameter_m", path, positive=True),
        "ball_center_depth_m": _sidecar_number(config, "ball_center_depth_m", path, positive=True),
    }


def sidecar_config(path: Path) -> dict[str, Any]:
    """The ``config`` object of the sidecar JSON that ``softgrip fem-sweep`` writes beside sweep CSV
    ``path``; empty where there is none (a user's own data).

    Raises:
        SweepFormatError: a sidecar that is not a JSON object with a ``config`` object.
    """
    sidecar = Path(path).with_suffix(".json")
    if not sidecar.is_file():
        return {}
    try:
        config = json.loads(sidecar.read_text()).get("config", {})
    except (json.JSONDecodeError, AttributeError) as exc:
        raise SweepFormatError(f"{sidecar}: not a sweep sidecar (JSON object with a 'config'): {exc}") from None
    if not isinstance(config, dict):
        raise SweepFormatError(f"{sidecar}: 'config' is {type(config).__name__}, not an object")
    return config


def _sidecar_number(config: dict[str, Any], key: str, path: Path, *, positive: bool) -> float | None:
    value = config.get(key)
    if value is None:
        return None
    ok = not isinstance(value, bool) and isinstance(value, int | float) and math.isfinite(value)
    if not ok or value < 0 or (positive and value == 0):
        valid = "numbers > 0" if positive else "numbers >= 0"
        raise SweepFormatError(
            f"{Path(path).with_suffix('.json')}: config.{key}={value!r} is invalid: valid range is {valid}"
        )
    return float(value)


def sidecar_friction_coefficient(path: Path) -> float | None:
    """``config.friction_coefficient`` of the sweep's sidecar (dimensionless), None where absent."""
    return _sidecar_number(sidecar_config(path), "friction_coefficient", path, positive=False)


MAX_SELF_WEIGHT_TIP_M = 0.05
"""Plausibility bound on a self-weight tip displacement component (m): a finger that droops more than
5 cm under its own weight is not a gripper finger, so a larger value is a unit slip."""


@dataclass(frozen=True)
class SelfWeightTarget:
    """The FEM finger's droop under its own weight at zero pressure: what a fit can match.

    Attributes:
        path: the record it was read from.
        tip_disp_m: tip displacement in the finger frame (x towards the gripper axis, z up), (3,) (m).
        sha256: the record's SHA-256 (hex), for the fitted file's provenance.
    """

    path: Path
    tip_disp_m: np.ndarray
    sha256: str


def read_self_weight(path: str | Path) -> SelfWeightTarget:
    """Read a self-weight record (a JSON object with ``"format"`` :data:`SELF_WEIGHT_FORMAT` and a
    3-element ``"tip_disp_m"`` in metres).

    Raises:
        SweepFormatError: the file is not such a record; the message names the file and the key.
    """
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise SweepFormatError(f"{path}: cannot be read as a JSON self-weight record ({exc})") from None
    if not isinstance(doc, dict) or doc.get("format") != SELF_WEIGHT_FORMAT:
        found = doc.get("format") if isinstance(doc, dict) else type(doc).__name__
        raise SweepFormatError(f"{path}: format={found!r} is not {SELF_WEIGHT_FORMAT!r}")
    tip = doc.get("tip_disp_m")
    ok = (
        isinstance(tip, list)
        and len(tip) == 3
        and all(not isinstance(v, bool) and isinstance(v, int | float) and math.isfinite(v) for v in tip)
        and all(abs(v) <= MAX_SELF_WEIGHT_TIP_M for v in tip)
    )
    if not ok:
        raise SweepFormatError(
            f"{path}: tip_disp_m={tip!r} is invalid: valid values are 3 finite numbers (m) of magnitude at most "
            f"{MAX_SELF_WEIGHT_TIP_M}"
        )
    return SelfWeightTarget(path=path, tip_disp_m=np.array(tip, dtype=float), sha256=file_sha256(path))
