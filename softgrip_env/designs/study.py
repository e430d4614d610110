"""A design study: every design through the stages ``sweep`` -> ``fit`` -> ``evaluate``, on an engine, cached.

:func:`run_study` builds each stage's tasks from the results of the stage before, reads back the
tasks the cache already holds, runs the rest on the engine and stores each result as it
finishes, then assembles the table (:mod:`softgrip_env.designs.table`). The tasks and their keys:

=========  =========================================  ==========================================
stage      one task per                               key inputs (with the design's hash)
=========  =========================================  ==========================================
sweep      design x (free, and each spacing with      spacing (None: free), FEM pressures, the
           ``ball_sweeps``; each spacing with         ball's mode where it is free; the design's
           ``free_ball_sweeps``: the ball unbonded)   ``fem_hash`` (finger, material, mesh:
                                                      designs that differ in layout only share
                                                      their sweeps)
fit        design                                     finger model, the keys of its sweeps
evaluate   design x spacing x object                  the fit's key, spacing, object, settings
=========  =========================================  ==========================================

The results depend only on the tasks' inputs, never on the engine or the order in which tasks
finish: the same study gives the same table sequentially, on a local Ray instance and on a cluster.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from softgrip_env import units
from softgrip_env.calibration.surrogates import StressSurrogates
from softgrip_env.checks import check_real
from softgrip_env.designs import fem_adapter
from softgrip_env.designs.cache import STAGES, DiskCache, task_key
from softgrip_env.designs.design import Design, design_from_dict
from softgrip_env.designs.engines import RayEngine, SequentialEngine, Task, TaskFn, timed
from softgrip_env.designs.evaluate import EvaluationConfig, ObjectShape, evaluate_case
from softgrip_env.designs.fitting import fit_design
from softgrip_env.designs.table import FREE_BALL_COLUMNS, free_ball_rows, study_rows, write_manifest, write_table
from softgrip_env.mjcf.actuation import ActuationParams
from softgrip_env.mjcf.finger_models import registry

SPHERE_50_MM = ObjectShape(shape="sphere", size_m=(0.05, 0.05, 0.05))
"""The paper's ball as an object: the default object of a study."""

DEFAULT_FEM_PRESSURES_PA = (20e3, 40e3, 60e3)
"""FEM sweep pressures of a study (Pa): three points over the paper's range, enough for the fit's gains."""

_SWEEP_MEMORY_BYTES = {"coarse": 1 * 2**30, "default": 3 * 2**30, "fine": 8 * 2**30}
"""Memory a Ray sweep task reserves per mesh level (bytes). A scheduling reservation, so that a node
does not take more sweeps than its memory holds; these are generous round numbers for the hex27 half
model (about 30k, 55k and 150k dofs), not measured peaks."""
_FIT_MEMORY_BYTES = 1 * 2**30
_EVALUATE_MEMORY_BYTES = 512 * 2**20


@dataclass(frozen=True, kw_only=True)
class StudyConfig:
    """What a study computes.

    Attributes:
        designs: the designs (distinct content hashes).
        objects: the objects gripped at every spacing.
        finger_model: the fast finger model fitted and evaluated (``registry.names()``).
        fem_pressures_pa: pressures of every FEM sweep (Pa), ascending.
        ball_sweeps: also sweep against the 50 mm ball at each spacing (fits the stiffness and
            the contact stress surrogates; four times the FEM work of a three-spacing design).
        free_ball_sweeps: also solve the paper's lifting case at each spacing: the 50 mm ball
            resting unbonded on the base plate (no fit uses it; the study reports, per spacing and
            FEM pressure, whether and how far the FEM fingers lift the ball, in its own table).
        evaluation: the ``evaluate`` stage's settings.
    """

    designs: tuple[Design, ...]
    objects: tuple[ObjectShape, ...] = (SPHERE_50_MM,)
    finger_model: str = registry.DEFAULT_FINGER_MODEL
    fem_pressures_pa: tuple[float, ...] = DEFAULT_FEM_PRESSURES_PA
    ball_sweeps: bool = False
    free_ball_sweeps: bool = False
    evaluation: EvaluationConfig = field(default_factory=EvaluationConfig)

    def __post_init__(self) -> None:
        if not self.designs:
            raise ValueError("designs=() is invalid: give at least one design")
        hashes = [d.content_hash for d in self.designs]
        dup = [h for h in hashes if hashes.count(h) > 1]
        if dup:
            names = [d.name for d in self.designs if d.content_hash == dup[0]]
            raise ValueError(f"designs {names} are the same design (content hash {dup[0]}): give each once")
        if not self.objects:
            raise ValueError("objects=() is invalid: give at least one object")
        registry.check_name(self.finger_model)
        p = tuple(
            check_real(f"fem_pressures_pa[{k}]", v, 0.0, 100e3, unit="Pa", lo_open=True)
            for k, v in enumerate(self.fem_pressures_pa)
        )
        if not p or any(b <= a for a, b in zip(p, p[1:], strict=False)):
            raise ValueError(f"fem_pressures_pa={self.fem_pressures_pa!r} is invalid: non-empty, strictly ascending")
        object.__setattr__(self, "fem_pressures_pa", p)
        for d in self.designs:
            try:
                fem_adapter.check_sweepable(d, p)
            except ValueError as exc:
                raise ValueError(f"design {d.name!r}: the FEM refuses its sweeps: {exc}") from exc


def coarse_designs() -> tuple[Design, ...]:
    """Two small designs whose whole study takes seconds: a 35 mm, 4-rib finger of a soft silicone
    (C10 = 300 kPa) with 1.0 and 1.5 mm walls, coarse trilinear mesh, the paper's load case, spacings
    28 and 32 mm. hex8 elements lock in thin walls (:data:`softgrip_env.fem.mesh.ELEMENTS`): these
    designs measure the machinery (engines, cache, benchmarks), not a finger."""
    return tuple(
        design_from_dict(
            {
                "name": f"coarse wall {wall:g} mm",
                "finger": {"length_mm": 35.0, "n_ribs": 4, "wall_thickness_mm": wall},
                "material": {"c10_kpa": 300.0},
                "gripper": {"spacings_mm": [28.0, 32.0], "ball_center_depth_mm": 35.0},
                "fem": {"mesh": "coarse", "element": "hex8", "load_case": "paper"},
            }
        )
        for wall in (1.0, 1.5)
    )


def coarse_study() -> StudyConfig:
    """The small study of :func:`coarse_designs`: free sweeps at 10, 20, 30 kPa, the 50 mm sphere,
    capacity at 20 and 40 kPa (2 sweeps, 2 fits, 4 evaluations)."""
    return StudyConfig(
        designs=coarse_designs(),
        fem_pressures_pa=(10e3, 20e3, 30e3),
        evaluation=EvaluationConfig(pressures_pa=(20e3, 40e3)),
    )


@dataclass
class StudyResult:
    """The table and what it cost.

    Attributes:
        rows: one per design x spacing x object x pressure (:mod:`softgrip_env.designs.table`).
        free_ball_rows: with ``free_ball_sweeps``, one per design x spacing x FEM pressure: the FEM's
            lifting case (:func:`softgrip_env.designs.table.free_ball_rows`); else empty.
        stages: per stage: ``tasks``, ``cache_hits``, ``computed``, ``wall_s``.
        engine: the engine's description.
        wall_s: the whole study (s).
    """

    rows: list[dict[str, Any]]
    stages: dict[str, dict[str, Any]]
    engine: dict[str, Any]
    wall_s: float
    free_ball_rows: list[dict[str, Any]] = field(default_factory=list)


def execute_task(task: Task) -> dict[str, Any]:
    """Run one task (in whatever process the engine chose); its result is JSON-ready."""
    p = task.payload
    if task.stage == "sweep":
        return fem_adapter.run_sweep(p["design"], p["spacing_m"], p["pressures_pa"], p.get("ball", "bonded"))
    if task.stage == "fit":
        return fit_design(p["design"], p["sweep_csvs"], p["finger_model"])
    if task.stage == "evaluate":
        fit = p["fit"]
        surrogates = None if fit["surrogates"] is None else StressSurrogates.from_dict(fit["surrogates"])
        return evaluate_case(
            p["design"],
            p["spacing_m"],
            p["object"],
            ActuationParams.from_dict(fit["params"]),
            surrogates,
            contact_surrogates=bool(fit["contact_surrogates"]),
            cfg=p["evaluation"],
        )
    raise ValueError(f"task.stage={task.stage!r} is invalid: valid values are {STAGES}")


def _spacing_label(spacing_m: float | None) -> str:
    return "free" if spacing_m is None else f"RS {spacing_m / units.MM:g} mm"


def _sweep_task(design: Design, spacing_m: float | None, pressures: list[float], ball: str = "bonded") -> Task:
    inputs: dict[str, Any] = {"spacing_m": spacing_m, "pressures_pa": pressures}
    if ball != "bonded":  # the bonded sweeps keep the keys they had before the free ball was offered
        inputs["ball"] = ball
    label = f"{design.name} {_spacing_label(spacing_m)}" + (", free ball" if ball == "free" else "")
    return Task(
        stage="sweep",
        key=task_key("sweep", design.fem_hash, inputs),
        label=label,
        payload={"design": design, "spacing_m": spacing_m, "pressures_pa": tuple(pressures), "ball": ball},
        num_cpus=1.0,
        memory_bytes=_SWEEP_MEMORY_BYTES[design.mesh],
    )


def sweep_tasks(config: StudyConfig) -> dict[str, list[Task]]:
    """Per design hash, the sweep tasks its fit uses: the free sweep first, then one per spacing with
    ``ball_sweeps``."""
    pressures = list(config.fem_pressures_pa)
    return {
        d.content_hash: [_sweep_task(d, s, pressures) for s in (None, *(d.spacings_m if config.ball_sweeps else ()))]
        for d in config.designs
    }


def free_ball_tasks(config: StudyConfig) -> dict[str, list[Task]]:
    """Per design hash, its free-ball sweeps (one per spacing) with ``free_ball_sweeps``, else none."""
    pressures = list(config.fem_pressures_pa)
    return {
        d.content_hash: [_sweep_task(d, s, pressures, "free") for s in d.spacings_m] if config.free_ball_sweeps else []
        for d in config.designs
    }


def run_study(
    config: StudyConfig,
    engine: SequentialEngine | RayEngine,
    cache: DiskCache,
    *,
    task_fn: TaskFn = execute_task,
    on_stage: Callable[[str, dict[str, Any]], None] | None = None,
) -> StudyResult:
    """Run every stage of ``config`` on ``engine`` through ``cache`` (module docstring).

    Args:
        config: the study.
        engine: where the tasks run.
        cache: finished tasks; hits are not recomputed.
        task_fn: the function that runs a task (:func:`execute_task`; tests wrap it).
        on_stage: called after each stage with its name and statistics.
    """
    t_study = time.perf_counter()
    results: dict[str, dict[str, Any]] = {}
    stages: dict[str, dict[str, Any]] = {}

    def on_done(task: Task, result: dict[str, Any]) -> None:
        cache.put(task.stage, task.key, task.label, result)
        results[task.key] = result

    def run_stage(stage: str, tasks: list[Task]) -> None:
        todo = []
        hits = 0
        for t in tasks:
            found = cache.get(stage, t.key)
            if found is None:
                todo.append(t)
            else:
                results[t.key] = found
                hits += 1
        wall = timed(engine, todo, task_fn, on_done, f"design study: {stage}")
        stages[stage] = {"tasks": len(tasks), "cache_hits": hits, "computed": len(todo), "wall_s": wall}
        if on_stage is not None:
            on_stage(stage, stages[stage])

    sweeps = sweep_tasks(config)
    free_balls = free_ball_tasks(config)
    run_stage("sweep", [t for ts in sweeps.values() for t in ts] + [t for ts in free_balls.values() for t in ts])

    fits: dict[str, Task] = {}
    for d in config.designs:
        mine = sweeps[d.content_hash]
        fits[d.content_hash] = Task(
            stage="fit",
            key=task_key("fit", d.content_hash, {"finger_model": config.finger_model, "sweeps": [t.key for t in mine]}),
            label=d.name,
            payload={
                "design": d,
                "sweep_csvs": [results[t.key]["csv"] for t in mine],
                "finger_model": config.finger_model,
            },
            num_cpus=1.0,
            memory_bytes=_FIT_MEMORY_BYTES,
        )
    run_stage("fit", list(fits.values()))

    evals: list[tuple[Design, float, ObjectShape, Task]] = []
    cfg = config.evaluation
    for d in config.designs:
        fit_task = fits[d.content_hash]
        for s in d.spacings_m:
            for obj in config.objects:
                inputs = {
                    "fit": fit_task.key,
                    "spacing_m": s,
                    "object": {"shape": obj.shape, "size_m": list(obj.size_m)},
                    "evaluation": cfg.to_dict(),
                }
                task = Task(
                    stage="evaluate",
                    key=task_key("evaluate", d.content_hash, inputs),
                    label=f"{d.name} {_spacing_label(s)} {obj.label}",
                    payload={
                        "design": d,
                        "spacing_m": s,
                        "object": obj,
                        "fit": results[fit_task.key],
                        "evaluation": cfg,
                    },
                    num_cpus=1.0,
                    memory_bytes=_EVALUATE_MEMORY_BYTES,
                )
                evals.append((d, s, obj, task))
    run_stage("evaluate", [t for *_, t in evals])

    rows = study_rows(
        [(d, s, obj, results[fits[d.content_hash].key], results[t.key]) for d, s, obj, t in evals],
        finger_model=config.finger_model,
    )
    lifting = free_ball_rows(
        [(d, t.payload["spacing_m"], results[t.key]["csv"]) for d in config.designs for t in free_balls[d.content_hash]]
    )
    return StudyResult(
        rows=rows,
        stages=stages,
        engine=engine.describe(),
        wall_s=time.perf_counter() - t_study,
        free_ball_rows=lifting,
    )


def write_outputs(result: StudyResult, config: StudyConfig, out_dir: Path, *, plots: bool = True) -> list[Path]:
    """Write ``design_study.csv`` (and ``design_free_ball.csv`` with free-ball sweeps), ``manifest.json`` and
    (with ``plots``) the two plots into ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    written = [write_table(out_dir / "design_study.csv", result.rows)]
    if result.free_ball_rows:
        written.append(write_table(out_dir / "design_free_ball.csv", result.free_ball_rows, FREE_BALL_COLUMNS))
    if plots:
        from softgrip_env.designs.plots import plot_capacity, plot_pareto  # matplotlib: the plot extra

        written.append(plot_capacity(result.rows, out_dir / "capacity_vs_pressure.png"))
        written.append(plot_pareto(result.rows, out_dir / "pareto_capacity_stress.png"))
    written.append(write_manifest(out_dir / "manifest.json", result, config))
    return written
