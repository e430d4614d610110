"""``softgrip design-study DESIGN.toml ... --out DIR``: run a design study and write its folder.

The folder gets ``design_study.csv`` (:mod:`softgrip_env.designs.table`), the two plots and
``manifest.json``, put in place together at the end (:class:`softgrip_env.io_utils.OutputFolder`);
the task cache, ``DIR/cache`` unless ``--cache`` names another, is filled while the study runs
and survives a kill, so running the same command again computes only what is missing. The
engine is Ray when it is installed (the ``cluster`` extra), else sequential; ``--address``
joins a Ray cluster instead of starting a local instance.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

from softgrip_env.designs.cache import DiskCache
from softgrip_env.designs.cli_types import kpa_list, mass_kg, object_arg, positive_int
from softgrip_env.designs.design import load_design
from softgrip_env.designs.engines import ENGINES, default_engine_name, make_engine
from softgrip_env.designs.evaluate import EvaluationConfig
from softgrip_env.designs.study import (
    DEFAULT_FEM_PRESSURES_PA,
    StudyConfig,
    run_study,
    write_outputs,
)
from softgrip_env.io_utils import OutputFolder, check_writable_dir
from softgrip_env.mjcf.finger_models import registry

DESIGN_STUDY_FILES = (
    "design_study.csv",
    "design_free_ball.csv",
    "capacity_vs_pressure.png",
    "pareto_capacity_stress.png",
    "manifest.json",
)
"""The output set of ``softgrip design-study`` (``design_free_ball.csv`` with ``--free-ball-sweeps`` only)."""
CACHE_DIR = "cache"
"""The task cache's folder inside ``--out`` (kept across runs)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("designs", type=Path, nargs="+", metavar="DESIGN", help="design files (.toml or .json)")
    parser.add_argument("--out", type=Path, required=True, help="output folder (table, plots, manifest, cache)")
    parser.add_argument(
        "--engine",
        choices=ENGINES,
        default=None,
        help="where the tasks run (default: ray when installed, else sequential)",
    )
    parser.add_argument("--address", default=None, help="Ray cluster to join (default: start a local instance)")
    parser.add_argument(
        "--num-cpus", type=positive_int, default=None, help="cores of the local Ray instance (default: all)"
    )
    parser.add_argument("--cache", type=Path, default=None, help=f"task cache folder (default: OUT/{CACHE_DIR})")
    parser.add_argument("--finger-model", choices=registry.names(), default=registry.DEFAULT_FINGER_MODEL)
    parser.add_argument(
        "--fem-pressures-kpa",
        type=kpa_list,
        default=DEFAULT_FEM_PRESSURES_PA,
        help="pressures of every FEM sweep, kPa (default: 20,40,60)",
    )
    parser.add_argument(
        "--pressures-kpa",
        type=kpa_list,
        default=EvaluationConfig().pressures_pa,
        help="pressures at which capacity and stresses are evaluated, kPa (default: 20,40,60)",
    )
    parser.add_argument(
        "--object",
        type=object_arg,
        action="append",
        default=None,
        help="object to grip, in mm: sphere:D, cylinder:DxH, box:AxBxC (repeatable; default: sphere:50)",
    )
    parser.add_argument(
        "--ball-sweeps",
        action="store_true",
        help="also sweep the FEM against the 50 mm ball at each spacing (fits the stiffness and contact stresses)",
    )
    parser.add_argument(
        "--free-ball-sweeps",
        action="store_true",
        help="also solve the paper's lifting case in the FEM at each spacing (the ball unbonded on the plate): "
        "whether and how far the fingers lift it, in design_free_ball.csv",
    )
    parser.add_argument(
        "--max-mass-kg",
        type=mass_kg,
        default=EvaluationConfig().max_mass_kg,
        help="upper end of the capacity bisection, kg (default: 2)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bars")


def run_from_args(args: argparse.Namespace) -> int:
    """Run the study; bad input raises ``ValueError`` (status 2), I/O failures ``OSError`` (status 1)."""
    engine_name = args.engine or default_engine_name()
    if args.address is not None and engine_name != "ray":
        raise ValueError(f"--address={args.address} needs --engine ray (the sequential engine runs in this process)")
    if args.num_cpus is not None and (engine_name != "ray" or args.address is not None):
        raise ValueError("--num-cpus sizes the local Ray instance: it needs --engine ray and no --address")
    designs = tuple(load_design(p) for p in args.designs)
    config = StudyConfig(
        designs=designs,
        finger_model=args.finger_model,
        fem_pressures_pa=args.fem_pressures_kpa,
        ball_sweeps=args.ball_sweeps,
        free_ball_sweeps=args.free_ball_sweeps,
        evaluation=EvaluationConfig(pressures_pa=args.pressures_kpa, max_mass_kg=args.max_mass_kg),
    )
    if args.object:  # else the study's default object
        config = replace(config, objects=tuple(args.object))
    out = check_writable_dir(args.out, "--out")
    keep = () if args.cache is not None else (CACHE_DIR,)
    cache_dir = check_writable_dir(args.cache, "--cache") if args.cache is not None else out / CACHE_DIR
    folder = OutputFolder(out, DESIGN_STUDY_FILES, keep=keep, command="softgrip design-study")
    engine = make_engine(engine_name, address=args.address, num_cpus=args.num_cpus, progress=not args.quiet)
    try:
        with folder as stage:
            cache = DiskCache(cache_dir)
            result = run_study(config, engine, cache)
            write_outputs(result, config, stage)
    finally:
        engine.close()
    print(
        json.dumps(
            {
                "out": str(out),
                "rows": len(result.rows),
                "free_ball_rows": len(result.free_ball_rows),
                "engine": result.engine,
                "stages": result.stages,
                "wall_s": round(result.wall_s, 2),
            },
            indent=2,
        )
    )
    return 0
