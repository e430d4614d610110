"""``softgrip design-optimize BASE.toml --param NAME=LO:HI ... --out DIR``: search finger designs with Optuna.

Maximises the grip capacity of the object at one spacing and pressure subject to the peak finger
stress limit (:mod:`softgrip_env.designs.optimize`), on the coarse mesh, then confirms the best
design and the base design on the default mesh. Writes ``optimize.json`` (configuration, every
trial, the best, the confirmation) and ``trials.csv``; the task cache (``DIR/cache`` unless
``--cache``) makes a rerun read back every trial it has solved. Needs Optuna (the ``cluster`` extra).
"""

from __future__ import annotations

import argparse
import csv
import io
import json
from pathlib import Path

from softgrip_env import units
from softgrip_env.designs.cache import DiskCache
from softgrip_env.designs.cli_types import kpa_list, mass_kg, object_arg, positive_int
from softgrip_env.designs.command import CACHE_DIR
from softgrip_env.designs.design import MESH_LEVELS, load_design
from softgrip_env.designs.engines import ENGINES, default_engine_name, make_engine
from softgrip_env.designs.optimize import OptimizeConfig, SearchParam, optimize
from softgrip_env.designs.study import DEFAULT_FEM_PRESSURES_PA
from softgrip_env.io_utils import OutputFolder, atomic_write_json, atomic_write_text, check_writable_dir
from softgrip_env.mjcf.finger_models import registry

OPTIMIZE_FILES = ("optimize.json", "trials.csv")
"""The output set of ``softgrip design-optimize``."""


def _param(text: str) -> SearchParam:
    try:
        return SearchParam.parse(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _number(lo: float, hi: float, unit: str):
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            v = float("nan")
        if not lo < v <= hi:
            raise argparse.ArgumentTypeError(f"{text} is outside the valid range ({lo:g}, {hi:g}] {unit}")
        return v

    return parse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("base", type=Path, metavar="BASE", help="the design the search starts from (.toml/.json)")
    parser.add_argument(
        "--param",
        type=_param,
        action="append",
        required=True,
        help="a finger field to search, NAME=LO:HI in mm (n_ribs: a count), e.g. wall_thickness_mm=0.8:1.5",
    )
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument("--spacing-mm", type=_number(0.0, 500.0, "mm"), default=30.0, help="radial spacing (mm)")
    parser.add_argument("--object", type=object_arg, default=None, help="object, as design-study (default sphere:50)")
    parser.add_argument("--pressure-kpa", type=_number(0.0, 100.0, "kPa"), default=40.0, help="chamber pressure (kPa)")
    parser.add_argument(
        "--max-stress-kpa", type=_number(0.0, 1e6, "kPa"), required=True, help="peak finger von Mises limit (kPa)"
    )
    parser.add_argument("--trials", type=positive_int, default=12, help="trials, the base design included")
    parser.add_argument("--batch", type=positive_int, default=2, help="trials solved together (parallel on Ray)")
    parser.add_argument("--seed", type=int, default=0, help="the sampler's seed")
    parser.add_argument("--search-mesh", choices=MESH_LEVELS, default="coarse")
    parser.add_argument("--confirm-mesh", choices=MESH_LEVELS, default="default")
    parser.add_argument(
        "--free-sweeps-only",
        action="store_true",
        help="no ball sweeps: the stiffness is then not fitted (faster; capacities differ only through the moment)",
    )
    parser.add_argument(
        "--fem-pressures-kpa", type=kpa_list, default=DEFAULT_FEM_PRESSURES_PA, help="FEM sweep pressures, kPa"
    )
    parser.add_argument("--max-mass-kg", type=mass_kg, default=2.0, help="upper end of the capacity bisection, kg")
    parser.add_argument("--finger-model", choices=registry.names(), default=registry.DEFAULT_FINGER_MODEL)
    parser.add_argument("--engine", choices=ENGINES, default=None, help="default: ray when installed")
    parser.add_argument("--address", default=None, help="Ray cluster to join")
    parser.add_argument("--num-cpus", type=positive_int, default=None, help="cores of the local Ray instance")
    parser.add_argument("--cache", type=Path, default=None, help=f"task cache folder (default: OUT/{CACHE_DIR})")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")


def trials_csv(trials: list[dict]) -> str:
    """One row per trial: number, state, searched values, capacity (kg), stress (kPa), feasible."""
    names = sorted({k for t in trials for k in t["values"]})
    cols = ["trial", "state", *names, "capacity_kg", "capacity_censored", "finger_vm_max_kpa", "feasible", "reason"]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for t in trials:
        stress = t.get("finger_vm_max_pa")
        cells = {
            **{k: t["values"].get(k) for k in names},
            "trial": t["trial"],
            "state": t["state"],
            "capacity_kg": t.get("capacity_kg"),
            "capacity_censored": None if "capacity_censored" not in t else int(t["capacity_censored"]),
            "finger_vm_max_kpa": None if stress is None else stress / units.KPA,
            "feasible": None if "feasible" not in t else int(t["feasible"]),
            "reason": t.get("reason"),
        }
        w.writerow(
            ["" if cells[c] is None else (repr(cells[c]) if isinstance(cells[c], float) else cells[c]) for c in cols]
        )
    return buf.getvalue()


def run_from_args(args: argparse.Namespace) -> int:
    engine_name = args.engine or default_engine_name()
    if args.address is not None and engine_name != "ray":
        raise ValueError(f"--address={args.address} needs --engine ray (the sequential engine runs in this process)")
    import optuna  # noqa: F401  (the cluster extra: reported before anything is computed)

    base = load_design(args.base)
    kwargs = {} if args.object is None else {"obj": args.object}
    cfg = OptimizeConfig(
        base=base,
        params=tuple(args.param),
        spacing_m=args.spacing_mm * units.MM,
        pressure_pa=args.pressure_kpa * units.KPA,
        max_stress_pa=args.max_stress_kpa * units.KPA,
        n_trials=args.trials,
        batch=args.batch,
        seed=args.seed,
        search_mesh=args.search_mesh,
        confirm_mesh=args.confirm_mesh,
        ball_sweeps=not args.free_sweeps_only,
        fem_pressures_pa=args.fem_pressures_kpa,
        finger_model=args.finger_model,
        max_mass_kg=args.max_mass_kg,
        **kwargs,
    )
    out = check_writable_dir(args.out, "--out")
    keep = () if args.cache is not None else (CACHE_DIR,)
    cache_dir = check_writable_dir(args.cache, "--cache") if args.cache is not None else out / CACHE_DIR
    engine = make_engine(engine_name, address=args.address, num_cpus=args.num_cpus, progress=not args.quiet)
    try:
        with OutputFolder(out, OPTIMIZE_FILES, keep=keep, command="softgrip design-optimize") as stage:
            result = optimize(cfg, engine, DiskCache(cache_dir), progress=not args.quiet)
            doc = {
                "format": "softgrip-design-optimize/1",
                "base": base.to_file_dict(),
                "base_hash": base.content_hash,
                "search": {p.name: [p.lo, p.hi] for p in cfg.params},
                "objective": f"maximise capacity_kg of {cfg.obj.label} at RS {args.spacing_mm:g} mm and "
                f"{args.pressure_kpa:g} kPa subject to finger_vm_max <= {args.max_stress_kpa:g} kPa",
                "search_mesh": cfg.search_mesh,
                "confirm_mesh": cfg.confirm_mesh,
                "ball_sweeps": cfg.ball_sweeps,
                "n_trials": cfg.n_trials,
                "seed": cfg.seed,
                "engine": engine.describe(),
                "trials": result.trials,
                "best": result.best,
                "confirmation": result.confirmation,
            }
            atomic_write_json(stage / "optimize.json", doc)
            atomic_write_text(stage / "trials.csv", trials_csv(result.trials))
    finally:
        engine.close()
    print(json.dumps({"out": str(out), "best": result.best, "confirmation": result.confirmation}, indent=2))
    return 0
