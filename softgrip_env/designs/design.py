"""A gripper design as data: a TOML or JSON file, validated, with a content hash of its canonical form.

File format (``softgrip-design/1``; lengths in mm, pressures and Yeoh constants in kPa, as at the
package's other edges; every key optional unless marked)::

    name = "thin-walls"                 # a label; not part of the hash
    format = "softgrip-design/1"

    [finger]                            # FingerGeometry fields, in mm; missing ones take its defaults
    length_mm = 62.0
    width_mm = 20.0
    height_mm = 25.0
    wall_thickness_mm = 1.0
    base_thickness_mm = 5.0
    n_ribs = 8
    rib_pitch_mm = 7.0                  # rib start to rib start; or rib_chamber_length_mm, not both
    rib_gap_mm = 2.0
    tip_arc_radius_mm = 30.0
    proximal_cap_mm = 2.0
    tunnel_width_mm = 4.0
    tunnel_height_mm = 2.0

    [material]                          # a named set ...
    name = "KE-575-U"
    # ... or Yeoh constants: c10_kpa (required), c20_kpa, c30_kpa, poisson_ratio, density_kg_m3

    [gripper]
    n_fingers = 3
    spacings_mm = [30.0, 35.0]          # required: radial spacings RS to study, ascending
    ball_center_depth_mm = 46.0         # mounting face to the 50 mm ball's centre; sets the plate height

    [fem]
    mesh = "default"                    # "coarse", "default" or "fine"
    element = "hex27"                   # "hex27", "hex20" or "hex8" (hex8 locks: for tests only)
    load_case = "physical"              # "physical" or "paper"

The finger has no fillet (its layout is a union of boxes, :mod:`softgrip_env.geometry.finger`);
``tip_arc_radius_mm`` is the arched end face. The rib pitch is ``rib_chamber_length + 2 wall +
gap``; a file gives either the pitch or the chamber length.

Canonical form and hash: the design resolved to SI (every field of the finger, every Yeoh
constant, the layout and the mesh), each real rounded to 12 significant digits so that ``62`` and
``62.0`` or a pitch and the chamber length it implies give the same bits, serialised as JSON with
sorted keys; :attr:`Design.content_hash` is the first 16 hex digits of its SHA-256. Key order,
file format (TOML or JSON), omitted defaults and the name do not change it.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from softgrip_env import ranges, units
from softgrip_env.checks import InvalidTypeError, check_int, check_real
from softgrip_env.geometry.finger import FingerGeometry
from softgrip_env.geometry.gripper import GripperGeometry
from softgrip_env.materials import DEFAULT_POISSON_RATIO, KE_575_U, KE_575_U_DENSITY_KG_M3, Yeoh

FORMAT = "softgrip-design/1"
"""Identifier of the design file format."""

MATERIALS: dict[str, Yeoh] = {"KE-575-U": KE_575_U}
"""Named material sets a design may name (:mod:`softgrip_env.materials`)."""

MESH_LEVELS = ("coarse", "default", "fine")
"""FEM mesh levels (:data:`softgrip_env.fem.mesh.MESH_LEVELS`)."""
ELEMENTS = ("hex27", "hex20", "hex8")
"""FEM elements (:data:`softgrip_env.fem.mesh.ELEMENTS`)."""
LOAD_CASES = ("physical", "paper")
"""FEM load cases (ARCHITECTURE decision 7): ``physical`` is the reference, ``paper`` the paper's set-up."""

_FINGER_LENGTHS = {
    "length_mm": ("length_m", ranges.FINGER_LENGTH_M),
    "width_mm": ("width_m", ranges.FINGER_SECTION_M),
    "height_mm": ("height_m", ranges.FINGER_SECTION_M),
    "tip_arc_radius_mm": ("tip_arc_radius_m", ranges.TIP_ARC_RADIUS_M),
    "wall_thickness_mm": ("wall_thickness_m", ranges.FINGER_FEATURE_M),
    "base_thickness_mm": ("base_thickness_m", ranges.FINGER_FEATURE_M),
    "rib_chamber_length_mm": ("rib_chamber_length_m", ranges.FINGER_FEATURE_M),
    "rib_gap_mm": ("rib_gap_m", ranges.FINGER_FEATURE_M),
    "proximal_cap_mm": ("proximal_cap_m", ranges.FINGER_FEATURE_M),
    "tunnel_width_mm": ("tunnel_width_m", ranges.FINGER_FEATURE_M),
    "tunnel_height_mm": ("tunnel_height_m", ranges.FINGER_FEATURE_M),
}
FINGER_LENGTH_KEYS = tuple(_FINGER_LENGTHS)
"""The finger's length fields in a design file (mm)."""
_FINGER_KEYS = (*_FINGER_LENGTHS, "n_ribs", "rib_pitch_mm")
_MATERIAL_KEYS = ("name", "c10_kpa", "c20_kpa", "c30_kpa", "poisson_ratio", "density_kg_m3")
_GRIPPER_KEYS = ("n_fingers", "spacings_mm", "ball_center_depth_mm")
_FEM_KEYS = ("mesh", "element", "load_case")
_TOP_KEYS = ("name", "format", "finger", "material", "gripper", "fem")

N_FINGERS = (2, 8)
"""Finger counts the gripper layout takes (:class:`~softgrip_env.geometry.gripper.GripperGeometry`)."""

DESIGN_BALL_DIAMETER_M = GripperGeometry().ball_diameter_m
"""The ball of the FEM ball sweeps and of the layout check (m): the paper's 50 mm steel ball."""


class DesignError(ValueError):
    """A design file that cannot be read or is invalid; the message names the file and the parameter."""


def _canon(v: float) -> float:
    """A real rounded to 12 significant digits (sub-nanometre for lengths): the canonical bits."""
    return float(f"{float(v):.12g}")


@dataclass(frozen=True, kw_only=True)
class Design:
    """One gripper design, in SI (see the module docstring for the file it comes from).

    Attributes:
        name: a label (not part of the hash).
        finger: the finger geometry shared by every finger.
        material: the silicone.
        material_name: the named set, or None for constants given in the file.
        n_fingers: fingers, evenly spaced in azimuth (dimensionless count).
        spacings_m: radial spacings RS to study, ascending (m).
        ball_center_depth_m: mounting face to the 50 mm ball's centre; the base plate's top lies
            one ball radius below it (m).
        mesh: FEM mesh level.
        element: FEM element.
        load_case: FEM load case.
    """

    name: str
    finger: FingerGeometry
    material: Yeoh
    material_name: str | None
    n_fingers: int
    spacings_m: tuple[float, ...]
    ball_center_depth_m: float
    mesh: str
    element: str
    load_case: str

    def canonical(self) -> dict[str, Any]:
        """The hashed form: every quantity in SI, reals rounded to 12 significant digits."""

        def reals(d: Mapping[str, Any]) -> dict[str, Any]:
            return {k: (v if isinstance(v, int) else _canon(v)) for k, v in d.items()}

        return {
            "format": FORMAT,
            "finger": reals(dataclasses.asdict(self.finger)),
            "material": reals(dataclasses.asdict(self.material)),
            "gripper": {
                "n_fingers": self.n_fingers,
                "spacings_m": [_canon(s) for s in self.spacings_m],
                "ball_center_depth_m": _canon(self.ball_center_depth_m),
            },
            "fem": {"mesh": self.mesh, "element": self.element, "load_case": self.load_case},
        }

    @property
    def content_hash(self) -> str:
        """First 16 hex digits of the SHA-256 of :meth:`canonical` as sorted, compact JSON."""
        text = json.dumps(self.canonical(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    @property
    def fem_hash(self) -> str:
        """Hash of the part of the design an FEM sweep depends on: finger, material, ball depth, mesh
        and load case (not the finger count or the spacings), so designs that differ only in layout
        share their sweeps (a ball sweep's spacing is a key input of its own)."""
        c = self.canonical()
        fem = {
            "format": FORMAT,
            "finger": c["finger"],
            "material": c["material"],
            "ball_center_depth_m": c["gripper"]["ball_center_depth_m"],
            "fem": c["fem"],
        }
        text = json.dumps(fem, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def gripper(self, spacing_m: float) -> GripperGeometry:
        """The layout at one spacing with the design's 50 mm ball (m)."""
        return GripperGeometry(
            finger=self.finger,
            n_fingers=self.n_fingers,
            radial_spacing_m=spacing_m,
            ball_center_depth_m=self.ball_center_depth_m,
        )

    def to_file_dict(self) -> dict[str, Any]:
        """The design as a file would give it (mm, kPa): ``design_from_dict`` of it is this design."""
        finger: dict[str, Any] = {
            key: getattr(self.finger, field) / units.MM for key, (field, _rng) in _FINGER_LENGTHS.items()
        }
        finger["n_ribs"] = self.finger.n_ribs
        if self.material_name is not None:
            material: dict[str, Any] = {"name": self.material_name}
        else:
            material = {
                "c10_kpa": self.material.c10_pa / units.KPA,
                "c20_kpa": self.material.c20_pa / units.KPA,
                "c30_kpa": self.material.c30_pa / units.KPA,
                "poisson_ratio": self.material.initial_poisson_ratio,
                "density_kg_m3": self.material.density_kg_m3,
            }
        return {
            "format": FORMAT,
            "name": self.name,
            "finger": finger,
            "material": material,
            "gripper": {
                "n_fingers": self.n_fingers,
                "spacings_mm": [s / units.MM for s in self.spacings_m],
                "ball_center_depth_mm": self.ball_center_depth_m / units.MM,
            },
            "fem": {"mesh": self.mesh, "element": self.element, "load_case": self.load_case},
        }


def _table(data: Mapping[str, Any], key: str, valid: tuple[str, ...], where: str) -> dict[str, Any]:
    value = data.get(key, {})
    if not isinstance(value, Mapping):
        raise DesignError(f"{where}: [{key}]={value!r} is invalid: it must be a table of {list(valid)}")
    unknown = [k for k in value if k not in valid]
    if unknown:
        raise DesignError(
            f"{where}: [{key}] {unknown[0]}={value[unknown[0]]!r} is unknown: valid keys are {list(valid)}"
        )
    return dict(value)


def _mm(where: str, section: str, key: str, value: Any, rng: ranges.PhysicalRange) -> float:
    """A length given in mm, checked against its SI range read in mm; returns metres."""
    v = check_real(
        f"{where}: [{section}] {key}",
        value,
        rng.lo / units.MM,
        rng.hi / units.MM,
        unit="mm",
        lo_open=rng.lo_open,
        hi_open=rng.hi_open,
        reason=rng.reason,
    )
    return _canon(v * units.MM)


def _finger(raw: dict[str, Any], where: str) -> FingerGeometry:
    kwargs: dict[str, Any] = {}
    for key, (field, rng) in _FINGER_LENGTHS.items():
        if key in raw:
            kwargs[field] = _mm(where, "finger", key, raw[key], rng)
    if "n_ribs" in raw:
        kwargs["n_ribs"] = check_int(f"{where}: [finger] n_ribs", raw["n_ribs"], *ranges.N_RIBS)
    if "rib_pitch_mm" in raw:
        if "rib_chamber_length_mm" in raw:
            raise DesignError(
                f"{where}: [finger] rib_pitch_mm={raw['rib_pitch_mm']!r} and rib_chamber_length_mm="
                f"{raw['rib_chamber_length_mm']!r} are both given: give one (pitch = chamber + 2 walls + gap)"
            )
        default = FingerGeometry()
        wall = kwargs.get("wall_thickness_m", default.wall_thickness_m)
        gap = kwargs.get("rib_gap_m", default.rib_gap_m)
        least = (2 * wall + gap) / units.MM
        pitch = _mm(where, "finger", "rib_pitch_mm", raw["rib_pitch_mm"], ranges.FINGER_FEATURE_M)
        if not pitch / units.MM > least:
            raise DesignError(
                f"{where}: [finger] rib_pitch_mm={raw['rib_pitch_mm']!r} is invalid: valid range is "
                f"({least:.6g}, {ranges.FINGER_FEATURE_M.hi / units.MM:g}] mm: more than two walls of "
                f"{wall / units.MM:g} mm and the gap of {gap / units.MM:g} mm"
            )
        kwargs["rib_chamber_length_m"] = _canon(pitch - gap - 2 * wall)
    try:
        return FingerGeometry(**kwargs)
    except ValueError as exc:
        raise DesignError(f"{where}: [finger] (SI names, the file gives them in mm): {exc}") from exc


def _material(data: Mapping[str, Any], where: str) -> tuple[Yeoh, str | None]:
    value = data.get("material", {"name": "KE-575-U"})
    if isinstance(value, str):
        value = {"name": value}
    raw = _table({"material": value}, "material", _MATERIAL_KEYS, where)
    if "name" in raw:
        others = [k for k in raw if k != "name"]
        if others:
            raise DesignError(
                f"{where}: [material] name={raw['name']!r} with {others[0]}={raw[others[0]]!r}: give a named set "
                "or Yeoh constants, not both"
            )
        if raw["name"] not in MATERIALS:
            raise DesignError(f"{where}: [material] name={raw['name']!r} is unknown: valid names are {list(MATERIALS)}")
        return MATERIALS[raw["name"]], str(raw["name"])
    if "c10_kpa" not in raw:
        raise DesignError(
            f"{where}: [material] needs name (one of {list(MATERIALS)}) or c10_kpa (with optional c20_kpa, "
            "c30_kpa, poisson_ratio, density_kg_m3)"
        )

    def kpa(key: str, rng: ranges.PhysicalRange) -> float:
        v = check_real(
            f"{where}: [material] {key}", raw.get(key, 0.0), rng.lo / units.KPA, rng.hi / units.KPA, unit="kPa"
        )
        return _canon(v * units.KPA)

    constants = {
        "c10_pa": kpa("c10_kpa", ranges.YEOH_C10_PA),
        "c20_pa": kpa("c20_kpa", ranges.YEOH_CN0_PA),
        "c30_pa": kpa("c30_kpa", ranges.YEOH_CN0_PA),
    }
    try:
        material = Yeoh.from_poisson_ratio(
            **constants,
            poisson_ratio=raw.get("poisson_ratio", DEFAULT_POISSON_RATIO),
            density_kg_m3=raw.get("density_kg_m3", KE_575_U_DENSITY_KG_M3),
        )
    except ValueError as exc:
        raise DesignError(f"{where}: [material] (poisson_ratio, density_kg_m3 or the D1 they give): {exc}") from exc
    return material, None


def design_from_dict(data: Any, *, source: str = "design", default_name: str = "design") -> Design:
    """Validate a parsed design file (module docstring) and resolve it to SI.

    Args:
        data: the parsed TOML or JSON object.
        source: where it came from, for messages (the file's path).
        default_name: the name when the file gives none.

    Raises:
        DesignError: an unknown key, a value of the wrong type or outside its range (named with its
            section, in the file's unit, with the valid range), or fields that do not fit together.
    """
    where = source
    if not isinstance(data, Mapping):
        raise DesignError(f"{where}: the design must be a table (object), got {type(data).__name__}")
    unknown = [k for k in data if k not in _TOP_KEYS]
    if unknown:
        raise DesignError(f"{where}: {unknown[0]}={data[unknown[0]]!r} is unknown: valid keys are {list(_TOP_KEYS)}")
    fmt = data.get("format", FORMAT)
    if fmt != FORMAT:
        raise DesignError(f"{where}: format={fmt!r} is invalid: valid value is {FORMAT!r}")
    name = data.get("name", default_name)
    if not isinstance(name, str) or not name.strip():
        raise DesignError(f"{where}: name={name!r} is invalid: it must be a non-empty string")
    try:
        finger = _finger(_table(data, "finger", _FINGER_KEYS, where), where)
        material, material_name = _material(data, where)
        grip = _table(data, "gripper", _GRIPPER_KEYS, where)
        n_fingers = check_int(f"{where}: [gripper] n_fingers", grip.get("n_fingers", 3), *N_FINGERS)
        depth_m = _mm(
            where,
            "gripper",
            "ball_center_depth_mm",
            grip.get("ball_center_depth_mm", GripperGeometry().ball_center_depth_m / units.MM),
            ranges.GRIPPER_SIZE_M,
        )
        if "spacings_mm" not in grip:
            raise DesignError(f"{where}: [gripper] spacings_mm is missing: give the radial spacings to study (mm)")
        raw_spacings = grip["spacings_mm"]
        if isinstance(raw_spacings, str) or not isinstance(raw_spacings, list | tuple) or not raw_spacings:
            raise DesignError(f"{where}: [gripper] spacings_mm={raw_spacings!r} is invalid: a non-empty list of mm")
        spacings = tuple(
            _mm(where, "gripper", f"spacings_mm[{k}]", s, ranges.GRIPPER_SIZE_M) for k, s in enumerate(raw_spacings)
        )
        if any(b <= a for a, b in zip(spacings, spacings[1:], strict=False)):
            raise DesignError(f"{where}: [gripper] spacings_mm={list(raw_spacings)!r} is invalid: strictly ascending")
        fem = _table(data, "fem", _FEM_KEYS, where)
        choices = {
            "mesh": (MESH_LEVELS, "default"),
            "element": (ELEMENTS, "hex27"),
            "load_case": (LOAD_CASES, "physical"),
        }
        fem_values = {}
        for key, (valid, default) in choices.items():
            v = fem.get(key, default)
            if v not in valid:
                raise DesignError(f"{where}: [fem] {key}={v!r} is invalid: valid values are {list(valid)}")
            fem_values[key] = v
        design = Design(
            name=name.strip(),
            finger=finger,
            material=material,
            material_name=material_name,
            n_fingers=n_fingers,
            spacings_m=spacings,
            ball_center_depth_m=depth_m,
            **fem_values,
        )
        for k, s in enumerate(spacings):
            try:
                design.gripper(s)
            except ValueError as exc:
                raise DesignError(f"{where}: [gripper] spacings_mm[{k}]={raw_spacings[k]!r} (SI names): {exc}") from exc
    except DesignError:
        raise
    except InvalidTypeError as exc:
        raise DesignError(str(exc)) from exc
    except ValueError as exc:
        raise DesignError(str(exc)) from exc
    return design


def load_design(path: str | Path) -> Design:
    """Read and validate a design file: ``.toml`` (stdlib ``tomllib``) or ``.json``.

    Raises:
        DesignError: unreadable, not TOML/JSON, or invalid (:func:`design_from_dict`).
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise DesignError(f"{path}: cannot be read ({exc.strerror or exc})") from exc
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise DesignError(f"{path}: not a UTF-8 text file ({exc.reason})") from None
    suffix = path.suffix.lower()
    try:
        if suffix == ".toml":
            data: Any = tomllib.loads(text)
        elif suffix == ".json":
            data = json.loads(text)
        else:
            raise DesignError(f"{path}: unknown design file type {suffix!r}: valid are '.toml', '.json'")
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as exc:
        raise DesignError(f"{path}: not valid {suffix[1:].upper()}: {exc}") from None
    return design_from_dict(data, source=str(path), default_name=path.stem)
