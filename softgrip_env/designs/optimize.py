"""The design optimiser: Optuna's TPE search over finger fields for the largest grip capacity under a stress limit.

The objective is the grip capacity (kg) of the design at one spacing, object and pressure
(the ``evaluate`` stage of :mod:`softgrip_env.designs.study`), the constraint that the peak finger
von Mises stress there stays at or below ``max_stress_pa`` (Optuna's constrained TPE,
``Trial.set_constraint``; a trial whose stress exceeds the limit is infeasible and never the best).
Every trial is a design: the base design with the searched finger fields replaced, on the search
mesh (coarse by default). Trials are asked ``batch`` at a time and their designs run as one
study, so an engine with several workers solves them in parallel, and every stage goes through
the study's cache (a repeated design, or a rerun, is read back). A trial whose fields do not make
a valid finger (the ribs do not fit...) is pruned with the reason. The base design itself is the
first trial, so the search always knows where it started.

After the search, the best feasible design and the base design are evaluated again on the
confirmation mesh (the default mesh by default): that is the FEM's confirmation, and the result
reports both designs' numbers on both meshes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from softgrip_env import units
from softgrip_env.checks import check_int, check_real
from softgrip_env.designs.cache import DiskCache
from softgrip_env.designs.design import FINGER_LENGTH_KEYS, MESH_LEVELS, Design, DesignError, design_from_dict
from softgrip_env.designs.engines import RayEngine, SequentialEngine
from softgrip_env.designs.evaluate import EvaluationConfig, ObjectShape
from softgrip_env.designs.study import DEFAULT_FEM_PRESSURES_PA, StudyConfig, run_study
from softgrip_env.mjcf.finger_models import registry

SEARCHABLE = (*FINGER_LENGTH_KEYS, "rib_pitch_mm", "n_ribs")
"""Finger fields of the design file the optimiser can search (mm; ``n_ribs`` an integer)."""


@dataclass(frozen=True)
class SearchParam:
    """One searched field: its design-file name and bounds (mm, or a count for ``n_ribs``)."""

    name: str
    lo: float
    hi: float

    def __post_init__(self) -> None:
        if self.name not in SEARCHABLE:
            raise ValueError(f"search parameter {self.name!r} is unknown: valid names are {list(SEARCHABLE)}")
        lo: float
        hi: float
        if self.is_integer:
            lo, hi = (
                check_int(f"{self.name} lower bound", self.lo, 1),
                check_int(f"{self.name} upper bound", self.hi, 1),
            )
        else:
            lo = check_real(f"{self.name} lower bound", self.lo, 0.0, 500.0, unit="mm", lo_open=True)
            hi = check_real(f"{self.name} upper bound", self.hi, 0.0, 500.0, unit="mm", lo_open=True)
        if not lo < hi:
            raise ValueError(
                f"search parameter {self.name}={self.lo}:{self.hi} is invalid: the lower bound must be below the upper"
            )
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)

    @property
    def is_integer(self) -> bool:
        return self.name == "n_ribs"

    @classmethod
    def parse(cls, text: str) -> SearchParam:
        """``wall_thickness_mm=0.8:1.5`` or ``n_ribs=6:9``."""
        name, _, bounds = text.partition("=")
        lo_text, _, hi_text = bounds.partition(":")
        try:
            kind = int if name.strip() == "n_ribs" else float
            lo, hi = kind(lo_text), kind(hi_text)
        except ValueError:
            raise ValueError(
                f"search parameter {text!r} is invalid: write NAME=LO:HI, e.g. wall_thickness_mm=0.8:1.5"
            ) from None
        return cls(name.strip(), lo, hi)


@dataclass(frozen=True, kw_only=True)
class OptimizeConfig:
    """What the optimiser searches and for what (SI, except the search bounds, in the file's mm).

    Attributes:
        base: the design the trials change (its spacings are replaced by ``spacing_m``).
        params: the searched fields.
        spacing_m: radial spacing (m).
        obj: the object to lift.
        pressure_pa: chamber pressure (Pa).
        max_stress_pa: limit on the peak finger von Mises stress (Pa).
        n_trials: trials of the search, the base design included (dimensionless count).
        batch: trials run together as one study (dimensionless count).
        seed: the sampler's seed.
        search_mesh: mesh level of the search.
        confirm_mesh: mesh level of the confirmation.
        ball_sweeps: sweep against the ball too (fits the stiffness: needed for capacities that
            differ between designs for more than their moment; see :mod:`softgrip_env.designs.fitting`).
        fem_pressures_pa: FEM sweep pressures (Pa).
        finger_model: the fitted fast finger model.
        max_mass_kg: upper end of the capacity bisection (kg).
    """

    base: Design
    params: tuple[SearchParam, ...]
    spacing_m: float = 0.030
    obj: ObjectShape = field(default_factory=lambda: ObjectShape(shape="sphere", size_m=(0.05, 0.05, 0.05)))
    pressure_pa: float = 40e3
    max_stress_pa: float = 1.5e6
    n_trials: int = 12
    batch: int = 2
    seed: int = 0
    search_mesh: str = "coarse"
    confirm_mesh: str = "default"
    ball_sweeps: bool = True
    fem_pressures_pa: tuple[float, ...] = DEFAULT_FEM_PRESSURES_PA
    finger_model: str = registry.DEFAULT_FINGER_MODEL
    max_mass_kg: float = 2.0

    def __post_init__(self) -> None:
        if not self.params:
            raise ValueError("params=() is invalid: give at least one field to search")
        names = [p.name for p in self.params]
        if len(set(names)) != len(names):
            raise ValueError(f"params {names} name a field twice")
        if "rib_pitch_mm" in names and "rib_chamber_length_mm" in names:
            raise ValueError("search rib_pitch_mm or rib_chamber_length_mm, not both (the pitch sets the chamber)")
        object.__setattr__(self, "n_trials", check_int("n_trials", self.n_trials, 1, 10_000))
        object.__setattr__(self, "batch", check_int("batch", self.batch, 1, 1024))
        check_real("max_stress_pa", self.max_stress_pa, 0.0, 1e9, unit="Pa", lo_open=True)
        for name in ("search_mesh", "confirm_mesh"):
            if getattr(self, name) not in MESH_LEVELS:
                raise ValueError(f"{name}={getattr(self, name)!r} is invalid: valid values are {list(MESH_LEVELS)}")
        self.design_with({}, self.search_mesh, "base")  # the base must be valid at this spacing

    def design_with(self, values: dict[str, float | int], mesh: str, name: str) -> Design:
        """The base design with these finger fields, this mesh and the one spacing."""
        doc = self.base.to_file_dict()
        finger = dict(doc["finger"])
        if "rib_pitch_mm" in values:
            finger.pop("rib_chamber_length_mm", None)
        finger.update(values)
        doc["finger"] = finger
        doc["name"] = name
        doc["gripper"] = {**doc["gripper"], "spacings_mm": [self.spacing_m / units.MM]}
        doc["fem"] = {**doc["fem"], "mesh": mesh}
        return design_from_dict(doc, source=f"trial {name}")

    def study(self, designs: tuple[Design, ...]) -> StudyConfig:
        return StudyConfig(
            designs=designs,
            objects=(self.obj,),
            finger_model=self.finger_model,
            fem_pressures_pa=self.fem_pressures_pa,
            ball_sweeps=self.ball_sweeps,
            evaluation=EvaluationConfig(pressures_pa=(self.pressure_pa,), max_mass_kg=self.max_mass_kg),
        )

    def base_values(self) -> dict[str, float | int]:
        """The searched fields' values in the base design (mm, or the rib count)."""
        doc = self.base.to_file_dict()["finger"]
        out: dict[str, float | int] = {}
        for p in self.params:
            if p.name == "rib_pitch_mm":
                out[p.name] = self.base.finger.rib_pitch_m / units.MM
            else:
                out[p.name] = doc[p.name]
        return out


def evaluate_designs(
    cfg: OptimizeConfig, designs: list[Design], engine: SequentialEngine | RayEngine, cache: DiskCache
) -> dict[str, dict[str, Any]]:
    """Capacity (kg), peak finger stress (Pa) and contact onset (Pa) per design hash, from one study."""
    unique = list({d.content_hash: d for d in designs}.values())
    result = run_study(cfg.study(tuple(unique)), engine, cache)
    out = {}
    for r in result.rows:
        stress = r["finger_vm_max_kpa"]
        out[r["design_hash"]] = {
            "capacity_kg": r["capacity_kg"] if r["applicable"] else 0.0,
            "capacity_censored": bool(r["capacity_censored"]),
            "finger_vm_max_pa": None if stress is None else stress * units.KPA,
            "contact_onset_pa": None if r["contact_onset_kpa"] is None else r["contact_onset_kpa"] * units.KPA,
        }
    return out


@dataclass
class OptimizeResult:
    """The trials and the confirmation.

    Attributes:
        trials: per trial: number, values, state, design hash, capacity, stress, feasible.
        best: the best feasible trial (a row of ``trials``), or None.
        confirmation: per design (``"best"``, ``"base"``) and mesh level: the evaluation, and the
            design hashes; empty without a feasible trial.
    """

    trials: list[dict[str, Any]]
    best: dict[str, Any] | None
    confirmation: dict[str, Any]


def optimize(
    cfg: OptimizeConfig, engine: SequentialEngine | RayEngine, cache: DiskCache, *, progress: bool = False
) -> OptimizeResult:
    """Run the search and the confirmation (module docstring). Needs Optuna (the ``cluster`` extra)."""
    import optuna  # optuna: the cluster extra

    if not progress:
        optuna.logging.set_verbosity(optuna.logging.WARNING)
    limit = cfg.max_stress_pa

    sampler = optuna.samplers.TPESampler(seed=cfg.seed)
    study = optuna.create_study(direction="maximize", sampler=sampler)
    study.enqueue_trial(cfg.base_values())
    rows: list[dict[str, Any]] = []
    while len(study.trials) < cfg.n_trials:
        asked = [study.ask() for _ in range(min(cfg.batch, cfg.n_trials - len(study.trials)))]
        pending: list[tuple[Any, dict[str, float | int], Design]] = []
        for trial in asked:
            values: dict[str, float | int] = {}
            for p in cfg.params:
                if p.is_integer:
                    values[p.name] = trial.suggest_int(p.name, int(p.lo), int(p.hi))
                else:
                    values[p.name] = trial.suggest_float(p.name, p.lo, p.hi)
            try:
                design = cfg.design_with(values, cfg.search_mesh, f"trial {trial.number}")
            except DesignError as exc:
                trial.set_user_attr("pruned_because", str(exc))
                study.tell(trial, state=optuna.trial.TrialState.PRUNED)
                rows.append({"trial": trial.number, "values": values, "state": "pruned", "reason": str(exc)})
                continue
            pending.append((trial, values, design))
        if not pending:
            continue
        found = evaluate_designs(cfg, [d for *_, d in pending], engine, cache)
        for trial, values, design in pending:
            ev = found[design.content_hash]
            stress = ev["finger_vm_max_pa"]
            excess = math.inf if stress is None else stress - limit
            # Optuna's constraint: feasible when <= 0 (the constrained TPE then prefers feasible trials)
            trial.set_constraint("finger_stress_excess_pa", float(excess) if math.isfinite(excess) else 1e12)
            study.tell(trial, ev["capacity_kg"])
            rows.append(
                {
                    "trial": trial.number,
                    "values": values,
                    "state": "complete",
                    "design_hash": design.content_hash,
                    **ev,
                    "feasible": excess <= 0,
                }
            )
    feasible = [r for r in rows if r.get("feasible")]
    best = max(feasible, key=lambda r: (r["capacity_kg"], -r["finger_vm_max_pa"]), default=None)
    confirmation: dict[str, Any] = {}
    if best is not None:
        base_values = cfg.base_values()
        for mesh in dict.fromkeys((cfg.search_mesh, cfg.confirm_mesh)):
            designs = {
                "best": cfg.design_with(best["values"], mesh, "best"),
                "base": cfg.design_with(base_values, mesh, "base"),
            }
            found = evaluate_designs(cfg, list(designs.values()), engine, cache)
            confirmation[mesh] = {
                k: {
                    "design_hash": d.content_hash,
                    **found[d.content_hash],
                    "feasible": found[d.content_hash]["finger_vm_max_pa"] is not None
                    and found[d.content_hash]["finger_vm_max_pa"] <= limit,
                }
                for k, d in designs.items()
            }
    return OptimizeResult(trials=rows, best=best, confirmation=confirmation)
