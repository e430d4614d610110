"""``softgrip rebuild``: bring every file derived from the FEM up to date, in order, only where its
inputs changed.

    softgrip rebuild --dry-run        # what is current, stale or missing, and why
    softgrip rebuild                  # remake what is not current (FEM sweeps only with --run-fem)
    softgrip rebuild --check          # exit 1 unless everything is current and the shipped fits
                                      # are reproduced bit for bit by fitting them again

Exit status: 0 when everything is current; 1 when something is still not (a sweep that needs
``--run-fem``, a new fit or a task constant that needs a code change, a fit that does not
reproduce); 2 for bad flags.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

from softgrip_env import paths
from softgrip_env.io_utils import check_writable_dir
from softgrip_env.pipeline.assets import AssetsStage
from softgrip_env.pipeline.fits import FitsStage, compare_fitted, fit_targets, refit
from softgrip_env.pipeline.results import FemSummaryStage, ResultsStage
from softgrip_env.pipeline.runner import CURRENT, Item, Stage, Tree, format_report, run
from softgrip_env.pipeline.sweeps import SweepsStage
from softgrip_env.pipeline.task_constants import TaskConstantsStage


def all_stages() -> list[Stage]:
    """The stages in pipeline order."""
    return [SweepsStage(), FitsStage(), AssetsStage(), TaskConstantsStage(), FemSummaryStage(), ResultsStage()]


STAGE_NAMES = tuple(s.name for s in all_stages())


def source_root() -> Path:
    """The checkout the pipeline works on (it writes into ``calibration/``, ``assets/``, ``docs/``)."""
    root = paths.calibration_dir().parent
    if not (root / "pyproject.toml").is_file():
        raise ValueError(
            f"softgrip rebuild works on a source checkout; the data here ({root}) belongs to an installed package"
        )
    return root


def reproduce_fits(tree: Tree) -> list[Item]:
    """Fit every shipped default fit again into a temporary folder and compare with the shipped file."""

    items = []
    with tempfile.TemporaryDirectory(prefix="softgrip-refit-") as tmp:
        for target in fit_targets():
            shipped = tree.fitted / target.file_name
            new = refit(tree, target, Path(tmp) / target.file_name)
            diffs = compare_fitted(new, json.loads(shipped.read_text()))
            status = CURRENT if not diffs else "not reproduced"
            reason = "" if not diffs else f"differs in {', '.join(diffs[:5])}"
            items.append(Item("fits (refit)", tree.rel(shipped), status, reason))
    return items


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--dry-run", action="store_true", help="report what is not current; change nothing")
    parser.add_argument(
        "--check",
        action="store_true",
        help="change nothing; also fit the shipped fits again and compare them bit for bit (about five minutes, "
        "most of it the flex fit)",
    )
    parser.add_argument(
        "--only",
        default=None,
        help=f"comma-separated stages to run (default: all, in order: {', '.join(STAGE_NAMES)})",
    )
    parser.add_argument(
        "--run-fem", action="store_true", help="solve stale or missing FEM sweeps (minutes to hours on 2 cores)"
    )
    parser.add_argument("--all", action="store_true", help="list current files too")
    parser.add_argument("--root", type=Path, default=None, help="the source tree to work on (default: this checkout)")


def run_from_args(args: argparse.Namespace) -> int:
    stages = all_stages()
    if args.only:
        wanted = [s.strip() for s in args.only.split(",") if s.strip()]
        unknown = [w for w in wanted if w not in STAGE_NAMES]
        if unknown:
            raise ValueError(
                f"--only={args.only} names unknown stages {unknown}: valid stages are {', '.join(STAGE_NAMES)}"
            )
        stages = [s for s in stages if s.name in wanted]
    if args.root is not None and not (args.root / "calibration" / "fem_sweeps").is_dir():
        raise ValueError(f"--root={args.root} is not a source tree: it has no calibration/fem_sweeps folder")
    tree = Tree(args.root.resolve() if args.root is not None else source_root(), run_fem=args.run_fem)
    if not (args.dry_run or args.check):
        for folder in (tree.calibration, tree.assets, tree.root / "docs"):
            if folder.exists():
                check_writable_dir(folder, "--root")
    items = run(tree, stages, make=not (args.dry_run or args.check))
    if args.check and (args.only is None or "fits" in args.only):
        items += reproduce_fits(tree)
    print(format_report(items, all_items=args.all))
    bad = [i for i in items if not i.ok]
    print(f"{len(items) - len(bad)} of {len(items)} current" + (f"; {len(bad)} not" if bad else ""))
    return 1 if bad else 0
